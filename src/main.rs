//! The `oramg` command-line tool.

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use oramg::io::metadata::{BeamTable, SensorInfo};
use oramg::io::pcap::read_udp;
use oramg::io::ply::{read_ply, write_ply, PlyFormat, VertexExtras};
use oramg::json::ObjectWriter;
use oramg::mesh::mesh_stats;
use oramg::pipeline::{run_rig_on, run_sphere_on, Backend};
use oramg::scan::frames_from_datagrams;
use oramg_core::rig::{Rig, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG};

const USAGE: &str = "\
oramg — overlap removal and mesh generation for a motor-turned 360° LiDAR

USAGE:
  oramg demo [-o FILE.ply] [--json] [--noise-mm F] [--seed N] [--backend B]
      Simulates an underground gallery scanned by the thesis rig (OS1-16,
      1024 columns, 6 donuts), encodes it as legacy Ouster packets, meshes it
      and compares the mesh with the ground truth. Writes gallery.ply.
  oramg sphere [--beams N] [--columns N] [--donuts N] [--step-deg F]
               [--elevations thesis|FILE.json] [--radius-mm F]
               [-o FILE.ply] [--ascii] [--json] [--backend B]
      Builds the plan of the thesis rig, meshes its synthetic sphere and writes
      the mesh (default sphere.ply). Defaults: 16 beams, 1024 columns,
      6 donuts, 33.537° motor step, thesis elevations, radius 1000 mm.
  oramg mesh --metadata M.json --pcap F.pcap [--donuts N]
             [--step-deg F | --motor-deg a,b,…] [-o FILE.ply] [--ascii]
             [--json] [--vertex-ids] [--max-range-ratio F]
             [--min-range-mm N] [--max-range-mm N] [--backend B]
      Meshes an Ouster recording: consecutive complete frames become donuts
      at the motor angles (default: every complete frame, 33.537° apart).
      Writes reflectivity per vertex, and donut/column/beam with --vertex-ids.
      --max-range-ratio: drop triangles whose ranges differ by more than this
      factor (default 1.5; 0 turns the test off).
  oramg verify --backend cuda [--data DIR] [--random N]
      Compares GPU and CPU outputs byte for byte (nine thesis configurations,
      random rigs, gallery frames, and the recordings in DIR) and prints a
      PASS/FAIL line per case (needs a build with --features cuda).
  oramg bench --backend cuda|cpu|auto [--runs N] [--json]
      Times the nine thesis configurations: on the GPU per stage (whole and
      streamed frames, device memory, bandwidth; needs --features cuda), on
      the CPU the plan build and a frame; both beside the thesis RTX 2070.
  oramg stats FILE.ply [--json]
      Prints mesh statistics of a PLY file.
  --backend cpu|cuda|auto   Where frames are meshed (default cpu; auto falls
                            back to the CPU and says so).
  oramg help | --help       This text.
  oramg --version           The version.
";

/// A command-line error: usage errors exit with 2, failures with 1.
enum CliError {
    Usage(String),
    Failed(String),
}

type CliResult<T> = Result<T, CliError>;

fn usage<T>(msg: impl Into<String>) -> CliResult<T> {
    Err(CliError::Usage(msg.into()))
}

fn failed(msg: impl std::fmt::Display) -> CliError {
    CliError::Failed(msg.to_string())
}

/// Splits `--key=value` and walks the arguments.
struct Args {
    items: Vec<String>,
    pos: usize,
}

impl Args {
    fn new(raw: impl Iterator<Item = String>) -> Self {
        let mut items = Vec::new();
        for a in raw {
            match a.split_once('=') {
                Some((k, v)) if k.starts_with("--") => {
                    items.push(k.to_owned());
                    items.push(v.to_owned());
                }
                _ => items.push(a),
            }
        }
        Args { items, pos: 0 }
    }
    fn next(&mut self) -> Option<String> {
        let v = self.items.get(self.pos).cloned();
        self.pos += 1;
        v
    }
    fn value(&mut self, flag: &str) -> CliResult<String> {
        match self.next() {
            Some(v) => Ok(v),
            None => usage(format!("{flag} needs a value")),
        }
    }
    fn parsed<T: std::str::FromStr>(&mut self, flag: &str) -> CliResult<T> {
        let v = self.value(flag)?;
        v.parse()
            .map_err(|_| CliError::Usage(format!("{flag}: '{v}' is not a valid value")))
    }
}

struct SphereOptions {
    beams: Option<u32>,
    columns: u32,
    donuts: u32,
    step_deg: f64,
    elevations: Option<PathBuf>,
    radius_mm: f64,
    output: PathBuf,
    format: PlyFormat,
    json: bool,
    backend: Backend,
}

fn parse_sphere(args: &mut Args) -> CliResult<SphereOptions> {
    let mut o = SphereOptions {
        beams: None,
        columns: 1024,
        donuts: THESIS_DONUTS,
        step_deg: THESIS_MOTOR_STEP_DEG,
        elevations: None,
        radius_mm: 1000.0,
        output: PathBuf::from("sphere.ply"),
        format: PlyFormat::BinaryLittleEndian,
        json: false,
        backend: Backend::Cpu,
    };
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "--beams" => o.beams = Some(args.parsed(&flag)?),
            "--columns" => o.columns = args.parsed(&flag)?,
            "--donuts" => o.donuts = args.parsed(&flag)?,
            "--step-deg" => o.step_deg = args.parsed(&flag)?,
            "--radius-mm" => o.radius_mm = args.parsed(&flag)?,
            "--elevations" => {
                let v = args.value(&flag)?;
                o.elevations = (v != "thesis").then(|| PathBuf::from(v));
            }
            "-o" | "--output" => o.output = PathBuf::from(args.value(&flag)?),
            "--ascii" => o.format = PlyFormat::Ascii,
            "--json" => o.json = true,
            "--backend" => o.backend = parse_backend(args)?,
            other => return usage(format!("sphere: unknown argument '{other}'")),
        }
    }
    if !o.step_deg.is_finite() {
        return usage("--step-deg must be a finite number");
    }
    Ok(o)
}

fn sphere_rig(o: &SphereOptions) -> CliResult<Rig> {
    let Some(path) = &o.elevations else {
        return Rig::thesis(o.beams.unwrap_or(16), o.columns, o.donuts, o.step_deg).map_err(failed);
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| failed(format!("cannot read {}: {e}", path.display())))?;
    let table =
        BeamTable::from_json(&text).map_err(|e| failed(format!("{}: {e}", path.display())))?;
    let beams = table.beams();
    if let Some(b) = o.beams {
        if b as usize != beams {
            return Err(failed(format!(
                "--beams {b} but {} lists {beams} elevations",
                path.display()
            )));
        }
    }
    let motor: Vec<f64> = (0..o.donuts).map(|k| f64::from(k) * o.step_deg).collect();
    let rig = table
        .rig(o.columns, &motor)
        .map_err(|e| failed(format!("{}: {e}", path.display())))?;
    Ok(rig)
}

/// The per-frame point and triangle lines of `mesh` and `demo`.
fn print_counts(c: &oramg_cpu_ref::FrameCounts) {
    println!(
        "points: {} total, {} removed as overlap, {} missing, {} out of range, {} vertices",
        c.points_total, c.points_removed, c.points_missing, c.points_out_of_range, c.vertices
    );
    println!(
        "triangles: {} coarse + {} fine = {}; dropped: {} missing vertex, {} depth discontinuity",
        c.triangles_coarse,
        c.triangles_seam,
        c.triangles(),
        c.triangles_dropped_missing_vertex,
        c.triangles_dropped_discontinuity
    );
}

/// The per-frame counts every meshing command reports.
fn write_counts(w: &mut ObjectWriter, run: &oramg::pipeline::MeshRun) {
    let c = run.counts;
    let h = run.plan.header();
    w.str("backend", run.backend)
        .int("points_total", i64::from(c.points_total))
        .int("points_removed", i64::from(c.points_removed))
        .int("points_kept", i64::from(h.points_kept()))
        .int("points_missing", i64::from(c.points_missing))
        .int("points_out_of_range", i64::from(c.points_out_of_range))
        .int("triangles_coarse", i64::from(c.triangles_coarse))
        .int("triangles_fine", i64::from(c.triangles_seam))
        .int("triangles_total", i64::from(c.triangles()))
        .int(
            "triangles_dropped_missing_vertex",
            i64::from(c.triangles_dropped_missing_vertex),
        )
        .int(
            "triangles_dropped_discontinuity",
            i64::from(c.triangles_dropped_discontinuity),
        )
        .int("seams_dropped_long", i64::from(h.seams_dropped_long()));
}

fn parse_backend(args: &mut Args) -> CliResult<Backend> {
    let v = args.value("--backend")?;
    v.parse().map_err(CliError::Usage)
}

fn cmd_sphere(args: &mut Args) -> CliResult<()> {
    let o = parse_sphere(args)?;
    let rig = sphere_rig(&o)?;
    let run = run_sphere_on(&rig, o.radius_mm, o.backend).map_err(failed)?;
    let t = Instant::now();
    let file = File::create(&o.output)
        .map_err(|e| failed(format!("cannot create {}: {e}", o.output.display())))?;
    write_ply(
        BufWriter::new(file),
        o.format,
        run.executor.vertices(),
        run.executor.triangles_out(),
        run.counts.triangles_coarse as usize,
        &VertexExtras::default(),
    )
    .map_err(|e| failed(format!("writing {}: {e}", o.output.display())))?;
    let write_ms = t.elapsed().as_secs_f64() * 1e3;

    let c = run.counts;
    let s = run.stats;
    let tm = run.times;
    if o.json {
        let mut timings = ObjectWriter::new();
        timings
            .num("plan", tm.plan_ms)
            .num("sphere", tm.sphere_ms)
            .num("points", tm.points_ms)
            .num("triangles", tm.triangles_ms)
            .num("stats", tm.stats_ms)
            .num("write", write_ms);
        let mut w = ObjectWriter::new();
        w.int("beams", i64::from(rig.beams))
            .int("columns", i64::from(rig.columns))
            .int("donuts", i64::from(rig.donuts()))
            .num("step_deg", o.step_deg);
        write_counts(&mut w, &run);
        w.int("seam_one_donut", run.seams_by_donuts[0] as i64)
            .int("seam_two_donut", run.seams_by_donuts[1] as i64)
            .int("seam_three_donut", run.seams_by_donuts[2] as i64);
        s.write_json(&mut w);
        w.str("output", &o.output.display().to_string())
            .raw("timings_ms", &timings.finish());
        println!("{}", w.finish());
    } else {
        println!(
            "rig: {} beams × {} columns × {} donuts, motor step {}°",
            rig.beams,
            rig.columns,
            rig.donuts(),
            o.step_deg
        );
        println!(
            "points: {} total, {} removed as overlap ({:.2}%), {} kept",
            c.points_total,
            c.points_removed,
            100.0 * f64::from(c.points_removed) / f64::from(c.points_total),
            run.plan.header().points_kept()
        );
        println!(
            "triangles: {} coarse + {} fine = {} (seams spanning 1/2/3 donuts: {}/{}/{})",
            c.triangles_coarse,
            c.triangles_seam,
            c.triangles(),
            run.seams_by_donuts[0],
            run.seams_by_donuts[1],
            run.seams_by_donuts[2]
        );
        print!("{}", s.summary());
        println!(
            "times: plan {:.3} ms, sphere {:.3} ms, points {:.3} ms, triangles {:.3} ms, stats {:.3} ms, write {:.3} ms",
            tm.plan_ms, tm.sphere_ms, tm.points_ms, tm.triangles_ms, tm.stats_ms, write_ms
        );
        println!("wrote {}", o.output.display());
    }
    Ok(())
}

struct MeshOptions {
    metadata: PathBuf,
    pcap: PathBuf,
    donuts: Option<u32>,
    step_deg: f64,
    motor_deg: Option<Vec<f64>>,
    output: PathBuf,
    format: PlyFormat,
    json: bool,
    vertex_ids: bool,
    max_range_ratio: Option<f64>,
    min_range_mm: Option<u32>,
    max_range_mm: Option<u32>,
    backend: Backend,
}

fn parse_mesh(args: &mut Args) -> CliResult<MeshOptions> {
    let (mut metadata, mut pcap) = (None, None);
    let mut o = MeshOptions {
        metadata: PathBuf::new(),
        pcap: PathBuf::new(),
        donuts: None,
        step_deg: THESIS_MOTOR_STEP_DEG,
        motor_deg: None,
        output: PathBuf::from("mesh.ply"),
        format: PlyFormat::BinaryLittleEndian,
        json: false,
        vertex_ids: false,
        max_range_ratio: None,
        min_range_mm: None,
        max_range_mm: None,
        backend: Backend::Cpu,
    };
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "--metadata" => metadata = Some(PathBuf::from(args.value(&flag)?)),
            "--pcap" => pcap = Some(PathBuf::from(args.value(&flag)?)),
            "--donuts" => o.donuts = Some(args.parsed(&flag)?),
            "--step-deg" => o.step_deg = args.parsed(&flag)?,
            "--motor-deg" => {
                let v = args.value(&flag)?;
                let angles: Result<Vec<f64>, _> = v.split(',').map(|a| a.trim().parse()).collect();
                match angles {
                    Ok(a) if !a.is_empty() => o.motor_deg = Some(a),
                    _ => return usage(format!("--motor-deg: '{v}' is not a list of angles")),
                }
            }
            "-o" | "--output" => o.output = PathBuf::from(args.value(&flag)?),
            "--ascii" => o.format = PlyFormat::Ascii,
            "--json" => o.json = true,
            "--vertex-ids" => o.vertex_ids = true,
            "--max-range-ratio" => o.max_range_ratio = Some(args.parsed(&flag)?),
            "--min-range-mm" => o.min_range_mm = Some(args.parsed(&flag)?),
            "--max-range-mm" => o.max_range_mm = Some(args.parsed(&flag)?),
            "--backend" => o.backend = parse_backend(args)?,
            other => return usage(format!("mesh: unknown argument '{other}'")),
        }
    }
    o.metadata = metadata.ok_or(CliError::Usage("mesh needs --metadata".into()))?;
    o.pcap = pcap.ok_or(CliError::Usage("mesh needs --pcap".into()))?;
    if o.motor_deg.is_some() && o.donuts.is_some() {
        return usage("give --donuts with --step-deg, or --motor-deg alone");
    }
    if o.max_range_ratio
        .is_some_and(|r| !(r == 0.0 || (1.0..=4000.0).contains(&r)))
    {
        return usage("--max-range-ratio must be 0 (off) or a factor of at least 1");
    }
    Ok(o)
}

fn cmd_mesh(args: &mut Args) -> CliResult<()> {
    let o = parse_mesh(args)?;
    let started = Instant::now();
    let text = std::fs::read_to_string(&o.metadata)
        .map_err(|e| failed(format!("cannot read {}: {e}", o.metadata.display())))?;
    let info = SensorInfo::from_json(&text)
        .map_err(|e| failed(format!("{}: {e}", o.metadata.display())))?;
    let file = File::open(&o.pcap)
        .map_err(|e| failed(format!("cannot open {}: {e}", o.pcap.display())))?;
    let (datagrams, pcap_stats) =
        read_udp(BufReader::new(file)).map_err(|e| failed(format!("{}: {e}", o.pcap.display())))?;
    let read_ms = started.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let show_progress = datagrams.len() > 20_000 && !o.json;
    let (frames, scan) = frames_from_datagrams(&info, &datagrams, |done, total| {
        if show_progress {
            eprint!("\rassembling frames: {:3}%", 100 * done / total.max(1));
            if done == total {
                eprintln!();
            }
        }
    })
    .map_err(failed)?;
    let assemble_ms = t.elapsed().as_secs_f64() * 1e3;
    let complete: Vec<_> = frames
        .iter()
        .filter(|f| f.columns_received == info.columns)
        .collect();
    let motor = match (&o.motor_deg, o.donuts) {
        (Some(m), _) => m.clone(),
        (None, Some(d)) => (0..d).map(|k| f64::from(k) * o.step_deg).collect(),
        (None, None) => (0..complete.len().max(1))
            .map(|k| k as f64 * o.step_deg)
            .collect(),
    };
    if complete.len() < motor.len() {
        return Err(failed(format!(
            "{} holds {} complete frame(s) of {} ({} columns each); {} donut(s) were asked for",
            o.pcap.display(),
            complete.len(),
            frames.len(),
            info.columns,
            motor.len()
        )));
    }
    let mut rig = info.rig(&motor).map_err(|e| failed(format!("rig: {e}")))?;
    if let Some(r) = o.max_range_ratio {
        rig.max_range_ratio_permille = (r * 1000.0).round() as u32;
    }
    if let Some(v) = o.min_range_mm {
        rig.min_range_mm = v;
    }
    if let Some(v) = o.max_range_mm {
        rig.max_range_mm = v;
    }
    rig.validate().map_err(|e| failed(format!("rig: {e}")))?;
    let ppd = info.columns as usize * info.beams() as usize;
    let mut ranges = Vec::with_capacity(ppd * motor.len());
    let mut reflectivity = Vec::with_capacity(ppd * motor.len());
    for f in complete.iter().take(motor.len()) {
        ranges.extend_from_slice(&f.ranges);
        reflectivity.extend_from_slice(&f.reflectivity);
    }
    let run = run_rig_on(&rig, &ranges, o.backend).map_err(failed)?;
    let shape = run.plan.header().shape();
    let vertices = run.executor.vertices();
    let mut vertex_reflectivity = vec![0u16; vertices.len()];
    let mut ids = vec![(0u8, 0u16, 0u8); vertices.len()];
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if v != oramg_core::plan::NO_VERTEX {
            vertex_reflectivity[v as usize] = reflectivity[p];
            let p = p as u32;
            ids[v as usize] = (
                shape.donut_of(p) as u8,
                shape.column_of(p) as u16,
                shape.beam_of(p) as u8,
            );
        }
    }
    let t = Instant::now();
    let out = File::create(&o.output)
        .map_err(|e| failed(format!("cannot create {}: {e}", o.output.display())))?;
    write_ply(
        BufWriter::new(out),
        o.format,
        vertices,
        run.executor.triangles_out(),
        run.counts.triangles_coarse as usize,
        &VertexExtras {
            reflectivity: Some(&vertex_reflectivity),
            ids: o.vertex_ids.then_some(&ids[..]),
        },
    )
    .map_err(|e| failed(format!("writing {}: {e}", o.output.display())))?;
    let write_ms = t.elapsed().as_secs_f64() * 1e3;
    let c = run.counts;
    let a = scan.assembler;
    if o.json {
        let mut timings = ObjectWriter::new();
        timings
            .num("read", read_ms)
            .num("assemble", assemble_ms)
            .num("plan", run.times.plan_ms)
            .num("points", run.times.points_ms)
            .num("triangles", run.times.triangles_ms)
            .num("stats", run.times.stats_ms)
            .num("write", write_ms);
        let mut w = ObjectWriter::new();
        w.str("sensor", info.prod_line.as_deref().unwrap_or("unknown"))
            .int("beams", i64::from(rig.beams))
            .int("columns", i64::from(rig.columns))
            .int("donuts", i64::from(rig.donuts()))
            .int("pcap_records", pcap_stats.records as i64)
            .int("pcap_datagrams", pcap_stats.datagrams as i64)
            .int("pcap_reassembled", pcap_stats.reassembled as i64)
            .int("datagrams_other_port", scan.datagrams_other_port as i64)
            .int("packets", i64::from(a.packets))
            .int("packets_rejected", i64::from(a.packets_rejected))
            .int("columns_placed", i64::from(a.columns_placed))
            .int("columns_bad_status", i64::from(a.columns_bad_status))
            .int(
                "columns_bad_measurement_id",
                i64::from(a.columns_bad_measurement_id),
            )
            .int("columns_duplicate", i64::from(a.columns_duplicate))
            .int("columns_out_of_order", i64::from(a.columns_out_of_order))
            .int(
                "columns_encoder_mismatch",
                i64::from(a.columns_encoder_mismatch),
            )
            .int("frame_id_jumps", i64::from(a.frame_id_jumps))
            .int("frames", i64::from(scan.frames))
            .int("frames_complete", i64::from(scan.frames_complete));
        write_counts(&mut w, &run);
        run.stats.write_json(&mut w);
        w.str("output", &o.output.display().to_string())
            .raw("timings_ms", &timings.finish());
        println!("{}", w.finish());
    } else {
        println!(
            "{}: {} beams × {} columns, {} of {} frame(s) complete, {} donut(s)",
            info.prod_line.as_deref().unwrap_or("sensor"),
            rig.beams,
            rig.columns,
            scan.frames_complete,
            scan.frames,
            rig.donuts()
        );
        println!(
            "packets: {} taken, {} rejected; columns: {} placed, {} bad status, {} bad id, {} duplicate",
            a.packets, a.packets_rejected, a.columns_placed, a.columns_bad_status,
            a.columns_bad_measurement_id, a.columns_duplicate
        );
        print_counts(&c);
        print!("{}", run.stats.summary());
        println!("wrote {}", o.output.display());
    }
    Ok(())
}

fn cmd_demo(args: &mut Args) -> CliResult<()> {
    let mut config = oramg::sim::gallery::GalleryConfig::default();
    let mut output = PathBuf::from("gallery.ply");
    let mut json = false;
    let mut backend = Backend::Cpu;
    while let Some(flag) = args.next() {
        match flag.as_str() {
            "-o" | "--output" => output = PathBuf::from(args.value(&flag)?),
            "--json" => json = true,
            "--backend" => backend = parse_backend(args)?,
            "--noise-mm" => config.noise_mm = args.parsed(&flag)?,
            "--seed" => config.seed = args.parsed(&flag)?,
            other => return usage(format!("demo: unknown argument '{other}'")),
        }
    }
    if !(config.noise_mm.is_finite() && (0.0..=1000.0).contains(&config.noise_mm)) {
        return usage("--noise-mm must be between 0 and 1000");
    }
    if !json {
        eprintln!("simulating the gallery (6 donuts × 16 beams × 1024 columns) …");
    }
    let run = oramg::sim::demo::run_demo_on(oramg::sim::demo::demo_rig(), &config, backend)
        .map_err(failed)?;
    let t = Instant::now();
    let file = File::create(&output)
        .map_err(|e| failed(format!("cannot create {}: {e}", output.display())))?;
    let m = &run.mesh;
    write_ply(
        BufWriter::new(file),
        PlyFormat::BinaryLittleEndian,
        m.executor.vertices(),
        m.executor.triangles_out(),
        m.counts.triangles_coarse as usize,
        &VertexExtras {
            reflectivity: Some(&run.reflectivity),
            ids: None,
        },
    )
    .map_err(|e| failed(format!("writing {}: {e}", output.display())))?;
    let write_ms = t.elapsed().as_secs_f64() * 1e3;
    let (c, g, tm) = (m.counts, run.truth, run.times);
    if json {
        let mut timings = ObjectWriter::new();
        timings
            .num("simulate", tm.simulate_ms)
            .num("encode", tm.encode_ms)
            .num("assemble", tm.assemble_ms)
            .num("plan", m.times.plan_ms)
            .num("points", m.times.points_ms)
            .num("triangles", m.times.triangles_ms)
            .num("stats", m.times.stats_ms)
            .num("compare", tm.compare_ms)
            .num("write", write_ms);
        let mut w = ObjectWriter::new();
        w.num("noise_mm", config.noise_mm)
            .int("packets", run.packets as i64)
            .int("columns_placed", i64::from(run.assembler.columns_placed))
            .int("wet_rays", i64::from(run.wet_rays))
            .int("base_rays", i64::from(run.base_rays));
        write_counts(&mut w, m);
        w.num("median_vertex_error_m", g.median_vertex_error_m)
            .num("p95_vertex_error_m", g.p95_vertex_error_m)
            .int(
                "triangles_over_edge_bound",
                g.triangles_over_edge_bound as i64,
            )
            .num("max_edge_per_range", g.max_edge_per_range)
            .num("edge_bound_per_range", g.edge_bound_per_range)
            .num("completeness_5cm", g.completeness)
            .int("completeness_samples", g.completeness_samples as i64);
        m.stats.write_json(&mut w);
        w.str("output", &output.display().to_string())
            .raw("timings_ms", &timings.finish());
        println!("{}", w.finish());
    } else {
        println!(
            "gallery: {} packets, {} columns; {} rays on wet patches, {} blocked by the motor base",
            run.packets, run.assembler.columns_placed, run.wet_rays, run.base_rays
        );
        print_counts(&c);
        println!(
            "ground truth: median vertex error {:.1} mm (noise {:.1} mm), p95 {:.1} mm; completeness (5 cm) {:.1}%; \
             longest edge {:.3} × range (bound {:.3})",
            g.median_vertex_error_m * 1e3,
            config.noise_mm,
            g.p95_vertex_error_m * 1e3,
            g.completeness * 100.0,
            g.max_edge_per_range,
            g.edge_bound_per_range
        );
        println!(
            "surface: area {:.2} m², {} boundary edges, {} non-manifold edges",
            m.stats.area_m2, m.stats.boundary_edges, m.stats.nonmanifold_edges
        );
        println!(
            "times: simulate {:.1} ms, encode {:.1} ms, assemble {:.2} ms, plan {:.2} ms, points {:.3} ms, triangles {:.3} ms, compare {:.1} ms, write {:.1} ms",
            tm.simulate_ms,
            tm.encode_ms,
            tm.assemble_ms,
            m.times.plan_ms,
            m.times.points_ms,
            m.times.triangles_ms,
            tm.compare_ms,
            write_ms
        );
        println!("wrote {}", output.display());
    }
    Ok(())
}

/// `--backend` (default `cuda`) and the other arguments, for verify and
/// bench.
fn backend_arg(args: &mut Args) -> CliResult<(Backend, Vec<String>)> {
    let mut backend = Backend::Cuda;
    let mut rest = Vec::new();
    while let Some(a) = args.next() {
        if a == "--backend" {
            backend = parse_backend(args)?;
        } else {
            rest.push(a);
        }
    }
    Ok((backend, rest))
}

#[cfg(not(feature = "cuda"))]
fn cmd_verify(args: &mut Args) -> CliResult<()> {
    let _ = backend_arg(args)?;
    Err(failed(
        "this oramg was built without the CUDA backend (rebuild with --features cuda)",
    ))
}

#[cfg(feature = "cuda")]
fn cmd_verify(args: &mut Args) -> CliResult<()> {
    let (backend, rest) = backend_arg(args)?;
    if backend == Backend::Cpu {
        return usage("verify compares the GPU with the CPU: use --backend cuda");
    }
    let mut rest = Args::new(rest.into_iter());
    let (mut data, mut random) = (None, 20usize);
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--data" => data = Some(PathBuf::from(rest.value("--data")?)),
            "--random" => random = rest.parsed("--random")?,
            other => return usage(format!("verify: unknown argument '{other}'")),
        }
    }
    let verdicts = oramg::gpu::verify_all(data.as_deref(), random);
    let failed_cases = verdicts.iter().filter(|v| !v.pass).count();
    for v in &verdicts {
        println!(
            "{} {}: {}",
            if v.pass { "PASS" } else { "FAIL" },
            v.case,
            v.detail
        );
    }
    println!(
        "{} passed, {} failed",
        verdicts.len() - failed_cases,
        failed_cases
    );
    if failed_cases > 0 {
        return Err(failed(format!("{failed_cases} case(s) differ")));
    }
    Ok(())
}

fn cmd_bench(args: &mut Args) -> CliResult<()> {
    let (backend, rest) = backend_arg(args)?;
    let mut rest = Args::new(rest.into_iter());
    let (mut runs, mut json) = (None, false);
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--runs" => runs = Some(rest.parsed::<usize>("--runs")?),
            "--json" => json = true,
            other => return usage(format!("bench: unknown argument '{other}'")),
        }
    }
    match backend {
        Backend::Cpu => cpu_bench(runs.unwrap_or(20), json),
        Backend::Cuda => gpu_bench(runs.unwrap_or(100), json),
        Backend::Auto if oramg_cuda::built_with_cuda() => {
            match gpu_bench(runs.unwrap_or(100), json) {
                Err(CliError::Failed(why)) => {
                    eprintln!("bench: no usable GPU ({why}); running on the CPU");
                    cpu_bench(runs.unwrap_or(20), json)
                }
                other => other,
            }
        }
        Backend::Auto => {
            eprintln!("bench: this oramg has no CUDA backend; running on the CPU");
            cpu_bench(runs.unwrap_or(20), json)
        }
    }
}

/// The CPU reference table: plan build and frame per configuration.
fn cpu_bench(runs: usize, json: bool) -> CliResult<()> {
    let rows = oramg::bench::bench_cpu(runs).map_err(failed)?;
    let thesis = oramg::bench::THESIS_RTX2070_MS;
    if json {
        let mut items = Vec::new();
        for (r, t) in rows.iter().zip(thesis) {
            let mut w = ObjectWriter::new();
            w.int("beams", i64::from(r.beams))
                .int("columns", i64::from(r.columns))
                .num("plan_ms", r.plan_ms)
                .num("frame_ms", r.frame_ms)
                .int("vertices", i64::from(r.vertices))
                .int("triangles", i64::from(r.triangles))
                .num("thesis_rtx2070_ms", t);
            items.push(w.finish());
        }
        let mut w = ObjectWriter::new();
        w.str("backend", "cpu")
            .int("runs", runs as i64)
            .raw("rows", &format!("[{}]", items.join(",")));
        println!("{}", w.finish());
        return Ok(());
    }
    println!("CPU reference, one thread; medians of {runs} runs; times in ms");
    println!(
        "| config | plan build (with fine mesh) | frame | vertices | triangles | thesis RTX 2070 | thesis ÷ frame |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (r, t) in rows.iter().zip(thesis) {
        println!(
            "| {}×{}×6 | {:.3} | {:.3} | {} | {} | {:.3} | {:.2}× |",
            r.beams,
            r.columns,
            r.plan_ms,
            r.frame_ms,
            r.vertices,
            r.triangles,
            t,
            t / r.frame_ms.max(1e-9)
        );
    }
    Ok(())
}

#[cfg(not(feature = "cuda"))]
fn gpu_bench(_runs: usize, _json: bool) -> CliResult<()> {
    Err(failed(
        "this oramg was built without the CUDA backend (rebuild with --features cuda); \
         for the CPU reference use --backend cpu",
    ))
}

/// The GPU table in the shape of thesis Table 7.
#[cfg(feature = "cuda")]
fn gpu_bench(runs: usize, json: bool) -> CliResult<()> {
    let (device, bw, rows) = oramg::gpu::bench(runs.max(3)).map_err(failed)?;
    if json {
        let mut items = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            let mut w = ObjectWriter::new();
            w.int("beams", i64::from(r.beams))
                .int("columns", i64::from(r.columns))
                .num("upload_ms", f64::from(r.device.upload_ms))
                .num("xyz_ms", f64::from(r.device.xyz_ms))
                .num("triangles_ms", f64::from(r.device.triangles_ms))
                .num("download_ms", f64::from(r.device.download_ms))
                .num("resident_ms", f64::from(r.device.resident_ms))
                .num("last_donut_ms", r.last_donut_ms)
                .num("end_to_end_ms", r.end_to_end_ms)
                .num("cpu_ms", r.cpu_ms)
                .num("thesis_rtx2070_ms", oramg::bench::THESIS_RTX2070_MS[i])
                .int("device_bytes", r.device_bytes as i64)
                .num("upload_bandwidth_fraction", r.upload_fraction)
                .num("resident_bandwidth_fraction", r.resident_fraction);
            items.push(w.finish());
        }
        let mut w = ObjectWriter::new();
        w.str("device", &device)
            .num("host_to_device_gbps", bw.host_to_device)
            .num("device_to_device_gbps", bw.device_to_device)
            .raw("rows", &format!("[{}]", items.join(",")));
        println!("{}", w.finish());
        return Ok(());
    }
    println!(
        "device: {device}; medians of {runs} frames; times in ms; measured copy bandwidth \
         {:.1} GB/s host→device (pinned), {:.0} GB/s device→device (read + write)",
        bw.host_to_device, bw.device_to_device
    );
    println!(
        "XYZ and triangles are fused kernels (test, scan, compaction); resident frame = both."
    );
    println!(
        "| config | upload | XYZ | triangles | download | resident frame | last donut → mesh | end to end | CPU ref | thesis RTX 2070 | speed-up (resident) | upload % BW | resident % BW | device MiB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (i, r) in rows.iter().enumerate() {
        let d = r.device;
        let thesis = oramg::bench::THESIS_RTX2070_MS[i];
        println!(
            "| {}×{}×6 | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} | {:.0}× | {:.0} % | {:.0} % | {:.1} |",
            r.beams,
            r.columns,
            d.upload_ms,
            d.xyz_ms,
            d.triangles_ms,
            d.download_ms,
            d.resident_ms,
            r.last_donut_ms,
            r.end_to_end_ms,
            r.cpu_ms,
            thesis,
            thesis / f64::from(d.resident_ms).max(1e-6),
            100.0 * r.upload_fraction,
            100.0 * r.resident_fraction,
            r.device_bytes as f64 / (1 << 20) as f64
        );
    }
    Ok(())
}

fn cmd_stats(args: &mut Args) -> CliResult<()> {
    let mut path = None;
    let mut json = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--json" => json = true,
            s if s.starts_with('-') => return usage(format!("stats: unknown argument '{s}'")),
            _ if path.is_some() => return usage("stats takes one PLY file"),
            _ => path = Some(PathBuf::from(a)),
        }
    }
    let Some(path) = path else {
        return usage("stats needs a PLY file");
    };
    let file =
        File::open(&path).map_err(|e| failed(format!("cannot open {}: {e}", path.display())))?;
    let mesh =
        read_ply(BufReader::new(file)).map_err(|e| failed(format!("{}: {e}", path.display())))?;
    let mut s = mesh_stats(&mesh.vertices, &mesh.triangles)
        .map_err(|e| failed(format!("{}: {e}", path.display())))?;
    if let Some(seam) = &mesh.seam {
        s = s.with_kinds(&mesh.vertices, &mesh.triangles, |k| seam[k]);
    }
    if json {
        let mut w = ObjectWriter::new();
        w.str("file", &path.display().to_string());
        s.write_json(&mut w);
        println!("{}", w.finish());
    } else {
        println!("{}:", path.display());
        print!("{}", s.summary());
    }
    Ok(())
}

fn run() -> CliResult<()> {
    let mut args = Args::new(std::env::args().skip(1));
    match args.next().as_deref() {
        Some("sphere") => cmd_sphere(&mut args),
        Some("stats") => cmd_stats(&mut args),
        Some("mesh") => cmd_mesh(&mut args),
        Some("demo") => cmd_demo(&mut args),
        Some("verify") => cmd_verify(&mut args),
        Some("bench") => cmd_bench(&mut args),
        Some("help" | "--help" | "-h") => {
            print!("{USAGE}");
            Ok(())
        }
        Some("--version" | "-V") => {
            println!("oramg {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Some(other) => usage(format!("unknown command '{other}'")),
        None => usage("no command given"),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(msg)) => {
            eprintln!("oramg: {msg}\n\n{USAGE}");
            ExitCode::from(2)
        }
        Err(CliError::Failed(msg)) => {
            eprintln!("oramg: error: {msg}");
            ExitCode::from(1)
        }
    }
}
