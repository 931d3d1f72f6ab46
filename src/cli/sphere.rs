//! `oramg sphere`: the thesis rig's plan, its synthetic sphere meshed and
//! written as PLY.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::export::{ExportMesh, MeshFormat};
use oramg::io::metadata::BeamTable;
use oramg::io::ply::{write_ply, PlyFormat, VertexExtras};
use oramg::pipeline::run_sphere_on;
use oramg_core::rig::{Rig, ValidRig, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG};
use serde::Serialize;

use super::args::{self, BackendChoice, Elevations};
use super::export::{output_format, vertex_colors, write_other, ColorSources, ExportColor};
use super::output::Stdout;
use super::report::{ms_since, CountsReport, StatsReport};

/// Meshes the synthetic sphere of a rig and writes the mesh.
///
/// Builds the plan of the thesis rig (or of the beam table in
/// --elevations), meshes its synthetic sphere and writes the mesh (default
/// sphere.ply). Defaults: 16 beams, 1024 columns, 6 donuts, 33.537° motor
/// step, thesis elevations, radius 1000 mm.
#[derive(Debug, Args)]
pub struct SphereArgs {
    /// Beams: a power of two in 8..=128 [default: 16, or as many as
    /// --elevations lists]
    #[arg(long, value_name = "N", value_parser = args::beams)]
    beams: Option<u32>,
    /// Columns per donut: a power of two in 256..=8192
    #[arg(long, value_name = "N", default_value_t = 1024, value_parser = args::columns)]
    columns: u32,
    /// Donuts (motor positions), 1..=64
    #[arg(long, value_name = "N", default_value_t = THESIS_DONUTS, value_parser = args::donuts)]
    donuts: u32,
    /// Motor step between donuts, degrees
    #[arg(long, value_name = "F", default_value_t = THESIS_MOTOR_STEP_DEG, value_parser = args::finite, allow_negative_numbers = true)]
    step_deg: f64,
    /// Beam elevations: `thesis`, or a JSON file (an array of degrees, top
    /// to bottom, or Ouster metadata with beam_altitude_angles)
    #[arg(long, value_name = "thesis|FILE.json", default_value = "thesis", value_parser = args::elevations)]
    elevations: Elevations,
    /// Sphere radius, mm (above 0)
    #[arg(long, value_name = "F", default_value_t = 1000.0, value_parser = args::positive, allow_negative_numbers = true)]
    radius_mm: f64,
    /// The mesh file to write; its extension picks the format: .ply, .stl
    /// (binary), .obj, .dxf (3DFACE) or .glb (glTF binary)
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE",
        default_value = "sphere.ply"
    )]
    output: PathBuf,
    /// Write ASCII PLY instead of binary little-endian
    #[arg(long)]
    ascii: bool,
    /// Vertex colours to add (.ply, .obj and .glb)
    #[arg(long, value_enum, value_name = "SCHEME")]
    color: Option<ExportColor>,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Where the frame is meshed
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
}

fn sphere_rig(a: &SphereArgs) -> anyhow::Result<ValidRig> {
    let path = match &a.elevations {
        Elevations::Thesis => {
            return Rig::thesis(a.beams.unwrap_or(16), a.columns, a.donuts, a.step_deg)
                .and_then(Rig::into_valid)
                .context("the thesis rig");
        }
        Elevations::File(path) => path,
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read elevations {}", path.display()))?;
    let table = BeamTable::from_json(&text)
        .with_context(|| format!("reading elevations {}", path.display()))?;
    let beams = table.beams();
    if let Some(b) = a.beams {
        if b as usize != beams {
            bail!(
                "--beams {b} but {} lists {beams} elevations",
                path.display()
            );
        }
    }
    let motor: Vec<f64> = (0..a.donuts).map(|k| f64::from(k) * a.step_deg).collect();
    table
        .rig(a.columns, &motor)
        .with_context(|| format!("the rig of {}", path.display()))?
        .into_valid()
        .with_context(|| format!("the rig of {}", path.display()))
}

#[derive(Serialize)]
struct SphereTimings {
    plan: f64,
    sphere: f64,
    points: f64,
    triangles: f64,
    stats: f64,
    write: f64,
}

#[derive(Serialize)]
struct SphereReport<'a> {
    beams: u32,
    columns: u32,
    donuts: u32,
    step_deg: f64,
    #[serde(flatten)]
    counts: CountsReport,
    seam_one_donut: usize,
    seam_two_donut: usize,
    seam_three_donut: usize,
    #[serde(flatten)]
    stats: StatsReport,
    output: &'a str,
    timings_ms: SphereTimings,
}

/// Runs `oramg sphere`.
pub fn run(a: &SphereArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let format = output_format(&a.output, a.color, &[("--ascii", a.ascii)])?;
    let rig = sphere_rig(a)?;
    let run = run_sphere_on(&rig, a.radius_mm, a.backend.into()).context("meshing the sphere")?;
    let t = Instant::now();
    let (vertices, triangles) = (run.executor.vertices(), run.executor.triangles_out());
    let first_seam = run.counts.triangles_coarse as usize;
    let colors = match a.color {
        Some(c) => {
            let donut = oramg::color::donut_of_vertices(&run);
            let sources = ColorSources {
                donut: Some(&donut),
                reflectivity: None,
            };
            Some(vertex_colors(
                c,
                vertices.len(),
                triangles,
                first_seam,
                sources,
                "the sphere",
            )?)
        }
        None => None,
    };
    if format == MeshFormat::Ply {
        let file = File::create(&a.output)
            .with_context(|| format!("cannot create {}", a.output.display()))?;
        let ply_format = if a.ascii {
            PlyFormat::Ascii
        } else {
            PlyFormat::BinaryLittleEndian
        };
        write_ply(
            BufWriter::new(file),
            ply_format,
            vertices,
            triangles,
            first_seam,
            &VertexExtras {
                colors: colors.as_deref(),
                ..VertexExtras::default()
            },
        )
        .with_context(|| format!("writing {}", a.output.display()))?;
    } else {
        let mesh = ExportMesh {
            vertices,
            triangles,
            first_seam,
            vertex_colors: colors.as_deref(),
        };
        write_other(&a.output, format, &mesh)?;
    }
    let write_ms = ms_since(t);

    let (c, s, tm) = (run.counts, run.stats, run.times);
    if a.json {
        let output = a.output.display().to_string();
        return out.json(&SphereReport {
            beams: rig.beams(),
            columns: rig.columns(),
            donuts: rig.donuts(),
            step_deg: a.step_deg,
            counts: CountsReport::of(&run),
            seam_one_donut: run.seams_by_donuts[0],
            seam_two_donut: run.seams_by_donuts[1],
            seam_three_donut: run.seams_by_donuts[2],
            stats: StatsReport::from(&s),
            output: &output,
            timings_ms: SphereTimings {
                plan: tm.plan_ms,
                sphere: tm.sphere_ms,
                points: tm.points_ms,
                triangles: tm.triangles_ms,
                stats: tm.stats_ms,
                write: write_ms,
            },
        });
    }
    writeln!(
        out,
        "rig: {} beams × {} columns × {} donuts, motor step {}°",
        rig.beams(),
        rig.columns(),
        rig.donuts(),
        a.step_deg
    )?;
    writeln!(
        out,
        "points: {} total, {} removed as overlap ({:.2}%), {} kept",
        c.points_total,
        c.points_removed,
        100.0 * f64::from(c.points_removed) / f64::from(c.points_total),
        run.plan.header().points_kept()
    )?;
    writeln!(
        out,
        "triangles: {} coarse + {} fine = {} (seams spanning 1/2/3 donuts: {}/{}/{})",
        c.triangles_coarse,
        c.triangles_seam,
        c.triangles(),
        run.seams_by_donuts[0],
        run.seams_by_donuts[1],
        run.seams_by_donuts[2]
    )?;
    out.text(&s.summary())?;
    writeln!(
        out,
        "times: plan {:.3} ms, sphere {:.3} ms, points {:.3} ms, triangles {:.3} ms, stats {:.3} ms, write {:.3} ms",
        tm.plan_ms, tm.sphere_ms, tm.points_ms, tm.triangles_ms, tm.stats_ms, write_ms
    )?;
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}
