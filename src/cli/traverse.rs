//! `oramg traverse`: the stations of a traverse registered into one model
//! (issue 25): pairs, the pose graph, the slabs joined, sections and
//! volumes along the traverse.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use nalgebra::Isometry3;
use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
use oramg::io::import::read_mesh_file;
use oramg::io::metadata::SensorInfo;
use oramg::pipeline::run_rig;
use oramg::traverse::model::{build, ModelConfig};
use oramg::traverse::{fit_rigid, solve_cached, ChainConfig, PairCache, Station, TraverseConfig};
use serde::Serialize;

use super::args::{finite, positive};
use super::output::Stdout;
use super::progress::Progress;
use super::recording::{donuts_of_recording, RecordingInput};

/// Registers the stations of a traverse into one model.
///
/// Each station is a mesh (as `mesh` writes it, in its own frame) or a
/// recording (.pcap with --metadata: its donut frames, meshed as `mesh`
/// meshes them). Consecutive stations are registered by point-to-plane
/// ICP from the guess the traverse gives — the gallery traced from the
/// previous station for --spacing metres (or the distance between the
/// --positions), its heading there — with the slide along the gallery
/// searched for the walls' texture; where the geometry cannot fix a
/// direction (a straight, featureless tunnel along its axis) the pair
/// keeps the spacing there and says so. Stations the chain puts within
/// --overlap-m are registered too, and the pose graph of all the pairs is
/// optimised (a traverse that returns to its start closes its loop). Each
/// station's mesh is closed, cut to its slab of the traverse (between the
/// planes square to the traverse halfway to its neighbours) and the slabs
/// joined into -o; the report gives each station's pose and uncertainty,
/// each pair's quality, the volume per slab and in all, and the sections
/// every --step metres along the traverse.
#[derive(Debug, Args)]
pub struct TraverseArgs {
    /// The stations, in traverse order: meshes (.ply, .stl, .obj, .dxf,
    /// .glb) or recordings (.pcap, with --metadata)
    #[arg(value_name = "STATION", required = true, num_args = 1..)]
    stations: Vec<PathBuf>,
    /// The sensor's metadata for the recordings
    #[arg(long, value_name = "M.json")]
    metadata: Option<PathBuf>,
    /// The joined model; its extension picks the format
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: PathBuf,
    /// The spacing between consecutive stations along the gallery, metres
    /// (negative: the traverse runs against the first station's principal
    /// axis)
    #[arg(long, value_name = "M", value_parser = finite, allow_negative_numbers = true, default_value_t = 10.0, conflicts_with = "positions")]
    spacing: f64,
    /// Each station's position (total station), one `x,y,z` line per
    /// station in traverse order (a header line is skipped): the pairs'
    /// spacings, and the frame the model is written in (the best rigid
    /// fit of the traverse onto them; level only for a straight one)
    #[arg(long, value_name = "FILE.csv")]
    positions: Option<PathBuf>,
    /// Stations the chain puts within this distance of each other are
    /// registered too (0: consecutive pairs only), m
    #[arg(long, value_name = "M", default_value_t = 25.0, value_parser = finite)]
    overlap_m: f64,
    /// Section spacing along the traverse, m
    #[arg(long, value_name = "M", default_value_t = 0.5, value_parser = positive)]
    step: f64,
    /// Also write the report (poses, pairs, slabs, sections) as JSON here
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Also write the sections as CSV here
    #[arg(long, value_name = "FILE.csv")]
    sections: Option<PathBuf>,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Motor synchronisation of the recordings
    #[command(flatten)]
    motor_sync: super::motor_args::MotorArgs,
    /// The rig of the recordings
    #[command(flatten)]
    rig_args: super::rigargs::RigArgs,
}

/// A station of the report.
#[derive(Serialize)]
pub struct StationReport {
    file: String,
    /// The station's origin in the model's frame, m.
    position_m: [f64; 3],
    /// Its roll, pitch and yaw there, degrees.
    roll_pitch_yaw_deg: [f64; 3],
    /// Standard deviations of its position (m) and yaw (degrees), from
    /// the pose graph (station 0 held).
    sigma_position_m: [f64; 3],
    sigma_yaw_deg: f64,
    /// Distance to its given position, m (with --positions).
    #[serde(skip_serializing_if = "Option::is_none")]
    position_residual_m: Option<f64>,
    chainage_m: f64,
    slab_from_m: f64,
    slab_to_m: f64,
    slab_volume_m3: f64,
    /// Its registration onto the previous station.
    #[serde(skip_serializing_if = "Option::is_none")]
    pair: Option<PairReport>,
}

/// A pair of the report.
#[derive(Serialize)]
pub struct PairReport {
    from: usize,
    to: usize,
    /// Whether the pose graph uses it.
    used: bool,
    rmse_m: f64,
    pairs: usize,
    iterations: usize,
    converged: bool,
    /// The information per pair along each eigen-direction, ascending.
    information: [f64; 6],
    /// Degenerate directions (rotation × radius, translation) of the last
    /// pass.
    degenerate: Vec<[f64; 6]>,
    /// Whether the spacing fixed the translation along the gallery.
    spacing_held: bool,
    /// Where the search along the gallery moved the pose: its offset, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    texture_offset_m: Option<f64>,
    /// Standard deviations: rotation (degrees), translation (m).
    sigma: [f64; 6],
}

/// A section of the report.
#[derive(Serialize)]
pub struct SectionRow {
    chainage_m: f64,
    station: usize,
    area_m2: f64,
    perimeter_m: f64,
    width_m: f64,
    height_m: f64,
    measured_fraction: f64,
    chord_error_bound: f64,
    fully_seen: bool,
}

/// What `oramg traverse` reports.
#[derive(Serialize)]
pub struct TraverseReport {
    spacing_m: Option<f64>,
    positions: Option<String>,
    output: String,
    vertices: usize,
    triangles: usize,
    synthetic_triangles: usize,
    volume_m3: f64,
    traverse_length_m: f64,
    graph_cost_before: f64,
    graph_cost_after: f64,
    stations: Vec<StationReport>,
    pairs: Vec<PairReport>,
    /// Sections off by more than 2 % by their own bound.
    sections_flagged: usize,
    sections: Vec<SectionRow>,
    /// The time each step took, ms.
    timings_ms: Timings,
}

/// The time each step took.
#[derive(Serialize, Default)]
pub struct Timings {
    meshing: f64,
    registration: f64,
    model: f64,
}

/// The most a section's chord error bound may be before it is flagged.
const FLAG_BOUND: f64 = 0.02;

/// Reads `x,y,z` lines (a first line that does not parse is a header).
fn read_positions(path: &Path) -> anyhow::Result<Vec<[f64; 3]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let values: Result<Vec<f64>, _> =
            line.split(',').map(|v| v.trim().parse::<f64>()).collect();
        match values {
            Ok(v) if v.len() == 3 && v.iter().all(|c| c.is_finite()) => {
                out.push([v[0], v[1], v[2]])
            }
            _ if n == 0 && out.is_empty() => continue,
            _ => bail!(
                "{} line {}: expected x,y,z (three finite numbers), got '{line}'",
                path.display(),
                n + 1
            ),
        }
    }
    Ok(out)
}

/// A station's mesh: vertices and triangles in its own frame.
pub type StationMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// One station's mesh: a mesh file, or a recording meshed.
fn station_mesh(
    path: &Path,
    a: &TraverseArgs,
    sensor: Option<&(SensorInfo, String)>,
) -> anyhow::Result<StationMesh> {
    let is_pcap = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pcap"));
    if !is_pcap {
        let m = read_mesh_file(path).with_context(|| format!("reading {}", path.display()))?;
        return Ok((m.vertices, m.triangles));
    }
    let Some((info, text)) = sensor else {
        bail!(
            "{} is a recording: --metadata must name its sensor's metadata",
            path.display()
        );
    };
    let spec = a.rig_args.spec()?;
    let got = donuts_of_recording(
        RecordingInput {
            pcap: path,
            info,
            metadata_text: text,
            motor: &a.motor_sync,
            spec: &spec,
            strict: false,
        },
        Instant::now(),
    )
    .with_context(|| format!("reading {}", path.display()))?;
    let rig = spec.rig(info, &got.angles)?;
    let mut ranges = Vec::new();
    for f in got.frames.iter().take(got.angles.len()) {
        ranges.extend_from_slice(&f.ranges);
    }
    let run = run_rig(&rig, &ranges).with_context(|| format!("meshing {}", path.display()))?;
    Ok((
        run.executor.vertices().to_vec(),
        run.executor.triangles_out().to_vec(),
    ))
}

/// Where and how a traverse is placed and written.
pub struct TraverseOutput<'a> {
    /// The joined model.
    pub output: &'a Path,
    /// The JSON report, if wanted.
    pub report: Option<&'a Path>,
    /// The sections' CSV, if wanted.
    pub sections: Option<&'a Path>,
    /// Section spacing, m.
    pub step: f64,
    /// The stations' spacing, m (without positions).
    pub spacing: f64,
    /// Overlapping pairs within this distance, m.
    pub overlap_m: f64,
    /// Total-station positions: the file's name and the positions.
    pub positions: Option<(&'a Path, &'a [[f64; 3]])>,
}

/// Places the stations (`meshes[k]`, read from `files[k]`), joins their
/// slabs and writes the model, the report and the sections; the pairs
/// already in `cache` are reused and the new ones kept there.
pub fn place_and_write(
    meshes: &[StationMesh],
    files: &[String],
    o: &TraverseOutput<'_>,
    cache: &mut PairCache,
    meshing_ms: f64,
) -> anyhow::Result<TraverseReport> {
    let format = MeshFormat::from_path(o.output)?;
    let mut timings = Timings {
        meshing: meshing_ms,
        ..Timings::default()
    };
    let positions = o.positions.map(|(_, p)| p.to_vec());
    let stations: Vec<Station<'_>> = meshes
        .iter()
        .map(|(v, t)| Station {
            vertices: v,
            triangles: t,
        })
        .collect();
    let spacings: Option<Vec<f64>> = positions.as_ref().map(|p| {
        p.windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .collect()
    });
    let config = TraverseConfig {
        chain: ChainConfig {
            spacing_m: o.spacing,
            ..ChainConfig::default()
        },
        overlap_m: o.overlap_m,
        ..TraverseConfig::default()
    };
    let t = Instant::now();
    let working = Progress::spinner("registering the stations");
    let solution = solve_cached(&stations, &config, spacings.as_deref(), cache)
        .context("placing the stations")?;
    drop(working);
    timings.registration = super::report::ms_since(t);
    // With positions, the model goes into their frame.
    let mut poses: Vec<Isometry3<f64>> = solution.graph.poses.clone();
    let mut residuals: Option<Vec<f64>> = None;
    if let Some(given) = &positions {
        let placed: Vec<[f64; 3]> = poses
            .iter()
            .map(|p| {
                let t = p.translation.vector;
                [t.x, t.y, t.z]
            })
            .collect();
        if let Some((motion, r)) = fit_rigid(&placed, given) {
            poses = poses.iter().map(|p| motion * p).collect();
            residuals = Some(r);
        }
    }
    let t = Instant::now();
    let working = Progress::spinner("joining the slabs");
    let model = build(
        &stations,
        &poses,
        &ModelConfig {
            step_m: o.step,
            ..ModelConfig::default()
        },
    )
    .context("joining the stations' slabs")?;
    drop(working);
    timings.model = super::report::ms_since(t);
    let mesh = ExportMesh {
        vertices: &model.vertices,
        triangles: &model.triangles,
        first_seam: model.first_synthetic,
        first_synthetic: model.first_synthetic,
        first_gallery_end: model.first_gallery_end,
        vertex_colors: None,
        station: Some(&model.triangle_station),
    };
    let file =
        File::create(o.output).with_context(|| format!("cannot create {}", o.output.display()))?;
    write_mesh(BufWriter::new(file), format, &mesh)
        .with_context(|| format!("writing {}", o.output.display()))?;
    let pair_report = |p: &oramg::traverse::Pair| {
        let r = &p.registration;
        // The gallery's direction: the step from one station to the other.
        let step = r.pose.translation.vector;
        let along = if step.norm() > 0.0 {
            let u = step.normalize();
            [u.x, u.y, u.z]
        } else {
            [1.0, 0.0, 0.0]
        };
        PairReport {
            from: p.from,
            to: p.to,
            used: p.used,
            rmse_m: r.rmse_m,
            pairs: r.pairs,
            iterations: r.iterations,
            converged: r.converged,
            information: r.information,
            degenerate: r.degenerate.clone(),
            spacing_held: r.texture.is_none() && r.is_degenerate_along(along),
            texture_offset_m: r.texture.map(|t| t.offset_m),
            sigma: r.sigma,
        }
    };
    let sections: Vec<SectionRow> = model
        .sections
        .iter()
        .map(|s| {
            let (width_m, height_m) = s.section.extent_m();
            SectionRow {
                chainage_m: s.section.station_m,
                station: s.station,
                area_m2: s.section.area_m2(),
                perimeter_m: s.section.perimeter_m(),
                width_m,
                height_m,
                measured_fraction: s.trust.measured_fraction,
                chord_error_bound: s.trust.chord_error_bound,
                fully_seen: s.trust.is_fully_seen(),
            }
        })
        .collect();
    let length = match &model.line {
        oramg::survey::section::Axis::Centreline { .. } => {
            let c = |k: usize| model.slabs[k].chainage_m;
            c(model.slabs.len() - 1) - c(0)
        }
        _ => 0.0,
    };
    let report = TraverseReport {
        spacing_m: positions.is_none().then_some(o.spacing),
        positions: o.positions.map(|(p, _)| p.display().to_string()),
        output: o.output.display().to_string(),
        vertices: model.vertices.len(),
        triangles: model.triangles.len(),
        synthetic_triangles: model.triangles.len() - model.first_synthetic,
        volume_m3: model.volume_m3(),
        traverse_length_m: length,
        graph_cost_before: solution.graph.cost_before,
        graph_cost_after: solution.graph.cost_after,
        stations: files
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let p = &poses[k];
                let t = p.translation.vector;
                let (roll, pitch, yaw) = p.rotation.euler_angles();
                let (sigma_position_m, sigma_yaw_deg) = solution.sigma(k);
                let slab = &model.slabs[k];
                StationReport {
                    file: f.clone(),
                    position_m: [t.x, t.y, t.z],
                    roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
                    sigma_position_m,
                    sigma_yaw_deg,
                    position_residual_m: residuals.as_ref().map(|r| r[k]),
                    chainage_m: slab.chainage_m,
                    slab_from_m: slab.from_m,
                    slab_to_m: slab.to_m,
                    slab_volume_m3: slab.volume_m3,
                    pair: solution
                        .pairs
                        .iter()
                        .find(|p| p.to == k && p.from + 1 == k)
                        .map(pair_report),
                }
            })
            .collect(),
        pairs: solution.pairs.iter().map(pair_report).collect(),
        sections_flagged: sections
            .iter()
            .filter(|s| {
                s.chord_error_bound.is_nan() || s.chord_error_bound > FLAG_BOUND || !s.fully_seen
            })
            .count(),
        sections,
        timings_ms: timings,
    };
    if let Some(path) = o.report {
        let body = serde_json::to_string_pretty(&report).context("the traverse report")?;
        std::fs::write(path, body).with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = o.sections {
        let mut csv = String::from(
            "chainage_m,station,area_m2,perimeter_m,width_m,height_m,measured_fraction,chord_error_bound,fully_seen\n",
        );
        for s in &report.sections {
            csv.push_str(&format!(
                "{:.3},{},{:.4},{:.4},{:.3},{:.3},{:.4},{:.5},{}\n",
                s.chainage_m,
                s.station,
                s.area_m2,
                s.perimeter_m,
                s.width_m,
                s.height_m,
                s.measured_fraction,
                s.chord_error_bound,
                s.fully_seen
            ));
        }
        std::fs::write(path, csv).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(report)
}

/// Runs `oramg traverse`.
pub fn run(a: &TraverseArgs, out: &mut Stdout) -> anyhow::Result<()> {
    // The format is checked before any station is meshed.
    MeshFormat::from_path(&a.output)?;
    let started = Instant::now();
    let sensor = match &a.metadata {
        Some(m) => {
            let text = oramg::io::read_text(m)
                .with_context(|| format!("cannot read metadata {}", m.display()))?;
            let info = SensorInfo::from_json(&text)
                .with_context(|| format!("reading metadata {}", m.display()))?;
            Some((info, text))
        }
        None => None,
    };
    let positions = match &a.positions {
        Some(p) => {
            let v = read_positions(p)?;
            if v.len() != a.stations.len() {
                bail!(
                    "{} gives {} position(s) for {} station(s)",
                    p.display(),
                    v.len(),
                    a.stations.len()
                );
            }
            Some(v)
        }
        None => None,
    };
    let bar = Progress::bar(a.stations.len() as u64, "meshing stations");
    let mut meshes = Vec::with_capacity(a.stations.len());
    for (k, p) in a.stations.iter().enumerate() {
        meshes.push(station_mesh(p, a, sensor.as_ref())?);
        bar.set(k as u64 + 1, a.stations.len() as u64);
    }
    drop(bar);
    let files: Vec<String> = a.stations.iter().map(|p| p.display().to_string()).collect();
    let report = place_and_write(
        &meshes,
        &files,
        &TraverseOutput {
            output: &a.output,
            report: a.report.as_deref(),
            sections: a.sections.as_deref(),
            step: a.step,
            spacing: a.spacing,
            overlap_m: a.overlap_m,
            positions: a.positions.as_deref().zip(positions.as_deref()),
        },
        &mut PairCache::default(),
        super::report::ms_since(started),
    )?;
    if a.json {
        return out.json(&report);
    }
    for (k, s) in report.stations.iter().enumerate() {
        let [x, y, z] = s.position_m;
        let [roll, pitch, yaw] = s.roll_pitch_yaw_deg;
        let [sx, sy, sz] = s.sigma_position_m;
        let pair = match &s.pair {
            None => "the reference".to_string(),
            Some(p) => format!(
                "onto {}: rmse {:.1} mm over {} pairs, {} iterations{}{}{}",
                p.from,
                p.rmse_m * 1e3,
                p.pairs,
                p.iterations,
                if p.converged { "" } else { ", NOT converged" },
                match p.texture_offset_m {
                    Some(o) => format!(", slid {o:+.2} m along the gallery to the walls' fit"),
                    None => String::new(),
                },
                if p.spacing_held {
                    ", DEGENERATE along the gallery: the spacing holds it"
                } else if !p.degenerate.is_empty() && p.texture_offset_m.is_none() {
                    ", a degenerate direction held at the guess"
                } else {
                    ""
                }
            ),
        };
        writeln!(
            out,
            "station {k} ({}): at ({x:.3}, {y:.3}, {z:.3}) m ±({:.0}, {:.0}, {:.0}) mm, yaw {yaw:.3}° ±{:.3}° (roll {roll:.3}°, pitch {pitch:.3}°){}; chainage {:.2} m, slab {:.1} m³; {pair}",
            s.file,
            sx * 1e3,
            sy * 1e3,
            sz * 1e3,
            s.sigma_yaw_deg,
            s.position_residual_m
                .map(|r| format!(", {:.1} mm from its given position", r * 1e3))
                .unwrap_or_default(),
            s.chainage_m,
            s.slab_volume_m3
        )?;
    }
    let extra = report.pairs.iter().filter(|p| p.to > p.from + 1).count();
    let used = report
        .pairs
        .iter()
        .filter(|p| p.to > p.from + 1 && p.used)
        .count();
    writeln!(
        out,
        "pose graph: {} consecutive pairs and {used} of {extra} overlapping ones; cost {:.2} → {:.2}",
        report.stations.len().saturating_sub(1),
        report.graph_cost_before,
        report.graph_cost_after
    )?;
    writeln!(
        out,
        "volume {:.2} m³ along {:.1} m of traverse; {} sections every {} m, {} flagged (bound over {:.0} % or not fully seen)",
        report.volume_m3,
        report.traverse_length_m,
        report.sections.len(),
        a.step,
        report.sections_flagged,
        FLAG_BOUND * 100.0
    )?;
    writeln!(
        out,
        "wrote {} ({} vertices, {} triangles, {} synthetic; each station's closed model cut to its slab)",
        report.output, report.vertices, report.triangles, report.synthetic_triangles
    )?;
    Ok(())
}

/// `oramg live --traverse DIR`: each scan appended as the next station.
pub struct LiveTraverse {
    dir: PathBuf,
    spacing: f64,
    meshes: Vec<StationMesh>,
    files: Vec<String>,
    cache: PairCache,
}

/// What a scan's JSON line says of the traverse.
#[derive(Serialize)]
pub struct LiveTraverseLine {
    /// The station this scan became (0 the first), if it was placed.
    #[serde(skip_serializing_if = "Option::is_none")]
    station: Option<usize>,
    /// Stations in the traverse.
    stations: usize,
    /// Its registration onto the previous station.
    #[serde(skip_serializing_if = "Option::is_none")]
    pair: Option<PairReport>,
    /// Its position in station 0's frame and its σ, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    position_m: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sigma_position_m: Option<[f64; 3]>,
    /// The joined model's volume, m³.
    #[serde(skip_serializing_if = "Option::is_none")]
    volume_m3: Option<f64>,
    /// The joined model.
    model: String,
    /// Why the scan was not placed (it is kept aside, not in the traverse).
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    /// Placing and writing, ms.
    ms: f64,
}

impl LiveTraverseLine {
    /// Why the scan was not placed, if it was not.
    pub fn error_text(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

impl LiveTraverse {
    /// Opens the traverse in `dir`: the stations already there
    /// (`station-NNNN.ply`, in name order) come first.
    pub fn open(dir: &Path, spacing: f64) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                    n.starts_with("station-") && n.ends_with(".ply") && !n.contains(".rejected")
                })
            })
            .collect();
        names.sort();
        let mut meshes = Vec::with_capacity(names.len());
        let mut files = Vec::with_capacity(names.len());
        for p in names {
            let m = read_mesh_file(&p).with_context(|| format!("reading {}", p.display()))?;
            meshes.push((m.vertices, m.triangles));
            files.push(p.display().to_string());
        }
        Ok(LiveTraverse {
            dir: dir.to_path_buf(),
            spacing,
            meshes,
            files,
            cache: PairCache::default(),
        })
    }

    /// Appends a scan as the next station: its mesh written as
    /// `station-NNNN.ply`, the traverse placed again and written
    /// (`traverse.ply`, `traverse.json`, `sections.csv`). A scan that does
    /// not place (no overlap with the previous station) is kept as
    /// `station-NNNN.rejected.ply`, left out, and said in the line.
    pub fn append(
        &mut self,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
    ) -> anyhow::Result<LiveTraverseLine> {
        let started = Instant::now();
        let k = self.meshes.len();
        let path = self.dir.join(format!("station-{:04}.ply", k + 1));
        let write = |p: &Path| -> anyhow::Result<()> {
            let file = File::create(p).with_context(|| format!("cannot create {}", p.display()))?;
            oramg::io::ply::write_ply(
                BufWriter::new(file),
                oramg::io::ply::PlyFormat::BinaryLittleEndian,
                vertices,
                triangles,
                triangles.len(),
                &Default::default(),
            )
            .with_context(|| format!("writing {}", p.display()))
        };
        write(&path)?;
        self.meshes.push((vertices.to_vec(), triangles.to_vec()));
        self.files.push(path.display().to_string());
        let (model, report, sections) = (
            self.dir.join("traverse.ply"),
            self.dir.join("traverse.json"),
            self.dir.join("sections.csv"),
        );
        let placed = place_and_write(
            &self.meshes,
            &self.files,
            &TraverseOutput {
                output: &model,
                report: Some(&report),
                sections: Some(&sections),
                step: 0.5,
                spacing: self.spacing,
                overlap_m: TraverseConfig::default().overlap_m,
                positions: None,
            },
            &mut self.cache,
            0.0,
        );
        let ms = super::report::ms_since(started);
        match placed {
            Ok(r) => {
                let s = &r.stations[k];
                Ok(LiveTraverseLine {
                    station: Some(k),
                    stations: r.stations.len(),
                    pair: r.pairs.into_iter().find(|p| p.to == k && p.from + 1 == k),
                    position_m: Some(s.position_m),
                    sigma_position_m: Some(s.sigma_position_m),
                    volume_m3: Some(r.volume_m3),
                    model: model.display().to_string(),
                    error: None,
                    ms,
                })
            }
            Err(e) => {
                self.meshes.pop();
                self.files.pop();
                // Its pairs would be reused for the next station there.
                self.cache = PairCache::default();
                let aside = self.dir.join(format!("station-{:04}.rejected.ply", k + 1));
                std::fs::rename(&path, &aside)
                    .with_context(|| format!("moving {} aside", path.display()))?;
                Ok(LiveTraverseLine {
                    station: None,
                    stations: self.meshes.len(),
                    pair: None,
                    position_m: None,
                    sigma_position_m: None,
                    volume_m3: None,
                    model: model.display().to_string(),
                    error: Some(format!("{e:#}; kept aside as {}", aside.display())),
                    ms,
                })
            }
        }
    }
}
