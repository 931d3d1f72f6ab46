//! `oramg traverse`: the stations of a traverse registered into one model
//! (issue 25): pairs, the pose graph, the slabs joined, sections and
//! volumes along the traverse.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::export::MeshFormat;
use oramg::io::import::read_mesh_file;
use oramg::io::metadata::SensorInfo;
use oramg::pipeline::run_rig;
use oramg::traverse::PairCache;

use super::args::{finite, positive as positive_m};
use super::output::Stdout;
use super::progress::Progress;
use super::recording::{donuts_of_recording, RecordingInput};
use super::traversing::{place_and_write, StationMesh, TraverseOutput, FLAG_BOUND};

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
    #[arg(long, value_name = "M", value_parser = super::args::spacing, allow_negative_numbers = true, default_value_t = 10.0, conflicts_with = "positions")]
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
    /// The positions' standard deviation, m: a station more than 3σ from
    /// its position is `inconsistent`
    #[arg(long, value_name = "M", default_value_t = super::traversing::DEFAULT_POSITION_SIGMA_M, value_parser = positive_m, requires = "positions")]
    position_sigma_m: f64,
    /// Write the model even where a station lies more than 0.5 m from its
    /// given position (else refused)
    #[arg(long, requires = "positions")]
    accept_residuals: bool,
    /// Exit with 1 (after writing everything) when a station is not
    /// trusted: degenerate, uncertain or inconsistent
    #[arg(long)]
    strict: bool,
    /// Section spacing along the traverse, m (0.01 to 100)
    #[arg(long, value_name = "M", default_value_t = 0.5, value_parser = super::args::section_step)]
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

/// Reads `x,y,z` lines (a first line that does not parse is a header).
fn read_positions(path: &Path) -> anyhow::Result<Vec<[f64; 3]>> {
    // Bounded: `/dev/zero` or a recording named by mistake fails at once.
    let text =
        oramg::io::read_text(path).with_context(|| format!("cannot read {}", path.display()))?;
    oramg::traverse::parse_positions(&text).with_context(|| format!("{}", path.display()))
}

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
            strict: a.strict,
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
            // Before any station is meshed: a vertical file, or positions
            // too far apart, fail at once.
            oramg::traverse::check_positions(&v, a.stations.len())
                .with_context(|| format!("the positions in {}", p.display()))?;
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
            position_sigma_m: a.position_sigma_m,
            accept_residuals: a.accept_residuals,
        },
        &mut PairCache::default(),
        super::report::ms_since(started),
    )?;
    // With --strict a station that is not trusted fails the run, after
    // everything is written (the model and reports are still the best
    // there is, and say why).
    let strict_failure = || -> anyhow::Result<()> {
        if a.strict && report.stations_untrusted > 0 {
            bail!(
                "--strict: {} of {} station(s) not trusted: {}",
                report.stations_untrusted,
                report.stations.len(),
                report
                    .stations
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| !s.trust.is_trusted())
                    .map(|(k, s)| format!("station {k} {}", s.trust.name()))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        Ok(())
    };
    if a.json {
        out.json(&report)?;
        return strict_failure();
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
                    ", DEGENERATE along the gallery: the spacing holds it".to_string()
                } else if !p.degenerate.is_empty() && p.texture_offset_m.is_none() {
                    ", a degenerate direction held at the guess".to_string()
                } else if let Some(apart) = p.slide_ambiguity_m {
                    format!(
                        ", UNCERTAIN: another fit {apart:.2} m along the gallery scores nearly as well"
                    )
                } else if p.uncertain {
                    format!(
                        ", UNCERTAIN: σ {:.0} mm (the walls fix it weakly)",
                        p.sigma_translation_m * 1e3
                    )
                } else {
                    String::new()
                }
            ),
        };
        writeln!(
            out,
            "station {k} ({}): {}{}; at ({x:.3}, {y:.3}, {z:.3}) m ±({:.0}, {:.0}, {:.0}) mm, yaw {yaw:.3}° ±{:.3}° (roll {roll:.3}°, pitch {pitch:.3}°){}; chainage {:.2} m, slab {:.1} m³; {pair}",
            s.file,
            s.trust.name().to_uppercase(),
            if s.trust_reasons.is_empty() {
                String::new()
            } else {
                format!(" ({})", s.trust_reasons.join("; "))
            },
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
        "volume {:.2} m³ along {:.1} m of traverse; {} sections every {} m, {} flagged (bound over {:.0} %, not fully seen, or from an untrusted station's slab); {} of {} station(s) not trusted",
        report.volume_m3,
        report.traverse_length_m,
        report.sections.len(),
        a.step,
        report.sections_flagged,
        FLAG_BOUND * 100.0,
        report.stations_untrusted,
        report.stations.len()
    )?;
    writeln!(
        out,
        "wrote {} ({} vertices, {} triangles, {} synthetic; each station's closed model cut to its slab)",
        report.output, report.vertices, report.triangles, report.synthetic_triangles
    )?;
    strict_failure()
}
