//! The `oramg` command line: clap parses the arguments into one struct per
//! command (one module each), a command writes its report through
//! [`output::Stdout`] and fails with an [`anyhow::Error`] whose context says
//! what it was doing.
//!
//! Exit codes: 0 on success (and when stdout is closed early, as in
//! `oramg stats m.ply | head -c1`), 1 when the work fails, 2 for a usage
//! error (clap's code).

mod args;
mod bench;
mod closing;
mod demo;
mod export;
mod live;
mod mesh;
mod motor_args;
mod output;
mod points;
mod probe;
mod progress;
mod recording;
mod render;
mod replay;
mod report;
mod rigargs;
mod simulate;
mod sphere;
mod stats;
mod survey;
mod traverse;
mod traversing;
mod verify;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use output::Stdout;

/// Overlap removal and mesh generation for a motor-turned 360° LiDAR.
#[derive(Debug, Parser)]
#[command(
    name = "oramg",
    version,
    arg_required_else_help = true,
    after_help = "\
Examples:
  oramg demo                                 simulated gallery → gallery.ply
  oramg sphere --beams 32 --columns 2048     the thesis sphere → sphere.ply
  oramg mesh --metadata M.json --pcap F.pcap a recording → mesh.ply
  oramg stats mesh.ply --json                statistics of a PLY file
  oramg probe --pcap F.pcap                  ports, packet sizes, profiles, frames
  oramg close gallery.ply -o closed.ply      a watertight model (holes closed, caps)
  oramg section closed.ply --every 0.5       cross-sections (CSV, SVG, DXF)
  oramg volume closed.ply --from 0 --to 5    volume between two stations
  oramg traverse s0.ply s1.ply --spacing 8 -o all.ply   stations placed and joined
  oramg render mesh.ply -o view.png          a headless picture of a mesh
  oramg points --demo -o cloud.las           a scan's kept points as LAS 1.4
  oramg help mesh                            every flag of one command

Usage errors exit with 2, failures with 1."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Demo(demo::DemoArgs),
    Sphere(sphere::SphereArgs),
    Mesh(mesh::MeshArgs),
    Verify(verify::VerifyArgs),
    Bench(bench::BenchArgs),
    Stats(stats::StatsArgs),
    Probe(probe::ProbeArgs),
    Close(survey::CloseArgs),
    Section(survey::SectionArgs),
    Volume(survey::VolumeArgs),
    Traverse(traverse::TraverseArgs),
    Render(render::RenderArgs),
    Points(points::PointsArgs),
    Simulate(simulate::SimulateArgs),
    Live(live::LiveArgs),
    Replay(replay::ReplayArgs),
}

/// Parses the arguments, runs the command and turns the outcome into the
/// exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout, usage errors to stderr; either
            // may be a closed pipe, which is no reason to fail differently.
            let _ = e.print();
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    let mut out = Stdout::new();
    let result = match cli.command {
        Command::Demo(a) => demo::run(&a, &mut out),
        Command::Sphere(a) => sphere::run(&a, &mut out),
        Command::Mesh(a) => mesh::run(&a, &mut out),
        Command::Verify(a) => verify::run(&a, &mut out),
        Command::Bench(a) => bench::run(&a, &mut out),
        Command::Stats(a) => stats::run(&a, &mut out),
        Command::Probe(a) => probe::run(&a, &mut out),
        Command::Close(a) => survey::run_close(&a, &mut out),
        Command::Section(a) => survey::run_section(&a, &mut out),
        Command::Volume(a) => survey::run_volume(&a, &mut out),
        Command::Traverse(a) => traverse::run(&a, &mut out),
        Command::Render(a) => render::run(&a, &mut out),
        Command::Points(a) => points::run(&a, &mut out),
        Command::Simulate(a) => simulate::run(&a, &mut out),
        Command::Live(a) => live::run(&a, &mut out),
        Command::Replay(a) => replay::run(&a, &mut out),
    }
    .and_then(|()| out.flush());
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away (`| head`): nothing left to tell anyone.
        Err(e) if output::is_stdout_closed(&e) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "oramg: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
