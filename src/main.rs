//! The `oramg` command-line tool.

use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use oramg::json::ObjectWriter;
use oramg::mesh::mesh_stats;
use oramg::pipeline::run_sphere;
use oramg::ply::{read_ply, write_ply, PlyFormat};
use oramg::rigfile::beam_angles_from_json;
use oramg_core::rig::{Rig, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG};

const USAGE: &str = "\
oramg — overlap removal and mesh generation for a motor-turned 360° LiDAR

USAGE:
  oramg sphere [--beams N] [--columns N] [--donuts N] [--step-deg F]
               [--elevations thesis|FILE.json] [--radius-mm F]
               [-o FILE.ply] [--ascii] [--json]
      Builds the plan of the thesis rig, meshes its synthetic sphere and writes
      the mesh (default sphere.ply). Defaults: 16 beams, 1024 columns,
      6 donuts, 33.537° motor step, thesis elevations, radius 1000 mm.
  oramg stats FILE.ply [--json]
      Prints mesh statistics of a PLY file.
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
    let angles =
        beam_angles_from_json(&text).map_err(|e| failed(format!("{}: {e}", path.display())))?;
    let beams = angles.elevation_deg.len();
    if let Some(b) = o.beams {
        if b as usize != beams {
            return Err(failed(format!(
                "--beams {b} but {} lists {beams} elevations",
                path.display()
            )));
        }
    }
    let motor: Vec<f64> = (0..o.donuts).map(|k| f64::from(k) * o.step_deg).collect();
    let rig = angles
        .rig(o.columns, &motor)
        .map_err(|e| failed(format!("{}: {e}", path.display())))?;
    Ok(rig)
}

fn cmd_sphere(args: &mut Args) -> CliResult<()> {
    let o = parse_sphere(args)?;
    let rig = sphere_rig(&o)?;
    let run = run_sphere(&rig, o.radius_mm).map_err(failed)?;
    let t = Instant::now();
    let file = File::create(&o.output)
        .map_err(|e| failed(format!("cannot create {}: {e}", o.output.display())))?;
    write_ply(
        BufWriter::new(file),
        o.format,
        run.executor.vertices(),
        run.executor.triangles_out(),
        run.counts.triangles_coarse as usize,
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
            .num("step_deg", o.step_deg)
            .int("points_total", i64::from(c.points_total))
            .int("points_removed", i64::from(c.points_removed))
            .int("points_kept", i64::from(run.plan.header().points_kept()))
            .int("points_missing", i64::from(c.points_missing))
            .int("points_out_of_range", i64::from(c.points_out_of_range))
            .int("triangles_coarse", i64::from(c.triangles_coarse))
            .int("triangles_fine", i64::from(c.triangles_seam))
            .int("triangles_total", i64::from(c.triangles()))
            .int(
                "triangles_dropped_missing_vertex",
                i64::from(c.triangles_dropped_missing_vertex),
            )
            .int("seam_one_donut", run.seams_by_donuts[0] as i64)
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
