//! `oramg points`: the kept points of a scan (after overlap removal) as a
//! LAS 1.4 point cloud.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::las::{scan_points, write_las};
use oramg::io::metadata::SensorInfo;
use oramg::pipeline::{run_rig_on, MeshRun};
use oramg::sim::demo::{demo_rig, run_demo_on};
use oramg::sim::gallery::GalleryConfig;
use serde::Serialize;

use super::args::BackendChoice;
use super::output::Stdout;
use super::progress::Progress;
use super::recording::{donuts_of_recording, RecordingInput};

/// Writes the kept points of a scan as LAS 1.4.
///
/// The points that survive overlap removal and returned a range (the
/// mesh's vertices) of a recording (--metadata and --pcap; its donuts
/// chosen as `oramg mesh` chooses them: consecutive complete frames, or
/// with --motor the frames the gyro or the schedule picks) or of the
/// simulated gallery (--demo), as LAS 1.4 point format 6: reflectivity as
/// intensity, donut, beam and column as extra bytes.
#[derive(Debug, Args)]
pub struct PointsArgs {
    /// The sensor's metadata JSON (with --pcap)
    #[arg(
        long,
        value_name = "M.json",
        requires = "pcap",
        conflicts_with = "demo"
    )]
    metadata: Option<PathBuf>,
    /// The recording (with --metadata)
    #[arg(long, value_name = "F.pcap", requires = "metadata")]
    pcap: Option<PathBuf>,
    /// The simulated gallery of `oramg demo` instead of a recording
    #[arg(long, required_unless_present = "metadata")]
    demo: bool,
    /// The LAS file to write
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE.las",
        default_value = "points.las"
    )]
    output: PathBuf,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Where the frames are meshed (the overlap removal runs there too)
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
    /// Motor synchronisation (which frame of a recording is donut k)
    #[command(flatten)]
    motor_sync: super::motor_args::MotorArgs,
    /// The rig (of a recording; `--demo` has its own)
    #[command(flatten)]
    rig_args: super::rigargs::RigArgs,
}

#[derive(Serialize)]
struct PointsReport<'a> {
    points_total: u32,
    points_removed: u32,
    points_missing: u32,
    points_out_of_range: u32,
    points_written: usize,
    output: &'a str,
}

/// A recording's donuts (consecutive complete frames, or those `--motor`
/// picks, as `oramg mesh` takes them) meshed, with per-vertex reflectivity
/// (the first return; `oramg mesh` has the other choices).
fn recording(
    metadata: &PathBuf,
    pcap: &PathBuf,
    a: &PointsArgs,
) -> anyhow::Result<(MeshRun, Vec<u16>)> {
    let text = oramg::io::read_text(metadata)
        .with_context(|| format!("cannot read metadata {}", metadata.display()))?;
    let info = SensorInfo::from_json(&text)
        .with_context(|| format!("reading metadata {}", metadata.display()))?;
    let spec = a.rig_args.spec()?;
    let got = donuts_of_recording(
        RecordingInput {
            pcap,
            info: &info,
            metadata_text: &text,
            motor: &a.motor_sync,
            spec: &spec,
            strict: false,
        },
        Instant::now(),
    )?;
    let motor = got.angles;
    let donuts = motor.len();
    let complete = got.frames;
    let rig = spec.rig(&info, &motor)?;
    let mut ranges = Vec::new();
    let mut reflectivity = Vec::new();
    for f in complete.iter().take(donuts) {
        ranges.extend_from_slice(&f.ranges);
        reflectivity.extend_from_slice(&f.reflectivity);
    }
    let run = run_rig_on(&rig, &ranges, oramg::pipeline::Backend::from(a.backend))
        .context("meshing the frames")?;
    let mut vertex_reflectivity = vec![0u16; run.executor.vertices().len()];
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if let Some(r) = vertex_reflectivity.get_mut(v as usize) {
            *r = reflectivity[p];
        }
    }
    Ok((run, vertex_reflectivity))
}

/// Runs `oramg points`.
pub fn run(a: &PointsArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let (run, reflectivity) = match (&a.metadata, &a.pcap) {
        (Some(m), Some(p)) => recording(m, p, a)?,
        _ => {
            if a.rig_args.any() || a.motor_sync.motor.is_some() {
                bail!(
                    "--demo scans the simulated gallery with the demo's own rig: the rig and \
                     motor flags (--donuts, --step-deg, --motor-deg, --rig, the range window, \
                     --motor, …) are for a recording (--metadata and --pcap)"
                );
            }
            let working = Progress::spinner("simulating the gallery");
            let demo = run_demo_on(
                demo_rig(),
                &GalleryConfig::default(),
                oramg::pipeline::Backend::from(a.backend),
            )
            .context("the demo")?;
            drop(working);
            (demo.mesh, demo.reflectivity)
        }
    };
    let points = scan_points(&run, &reflectivity);
    let file =
        File::create(&a.output).with_context(|| format!("cannot create {}", a.output.display()))?;
    write_las(BufWriter::new(file), &points)
        .with_context(|| format!("writing {}", a.output.display()))?;
    let c = run.counts;
    if a.json {
        let output = a.output.display().to_string();
        return out.json(&PointsReport {
            points_total: c.points_total,
            points_removed: c.points_removed,
            points_missing: c.points_missing,
            points_out_of_range: c.points_out_of_range,
            points_written: points.len(),
            output: &output,
        });
    }
    writeln!(
        out,
        "points: {} total, {} removed as overlap, {} missing, {} out of range; {} written",
        c.points_total,
        c.points_removed,
        c.points_missing,
        c.points_out_of_range,
        points.len()
    )?;
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}
