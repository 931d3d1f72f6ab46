//! `oramg sphere`: the thesis rig's plan, its synthetic sphere meshed and
//! written as PLY.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use oramg::coverage::{coverage_from, Coverage};
use oramg::io::export::{ExportMesh, MeshFormat};
use oramg::io::ply::{write_ply, PlyFormat, VertexExtras};
use oramg::pipeline::{run_sphere_on, PipelineError};
use oramg_core::error::PlanError;
use oramg_core::rig::{ValidRig, THESIS_MOTOR_STEP_DEG};
use serde::Serialize;

use super::args::{self, BackendChoice, GpuMemoryChoice};
use super::export::{output_format, vertex_colors, write_other, ColorSources, ExportColor};
use super::output::Stdout;
use super::report::{ms_since, CountsReport, StatsReport};
use super::rigargs;

/// Meshes the synthetic sphere of a rig and writes the mesh.
///
/// Builds the plan of the thesis rig (or of the beam table in
/// --elevations), meshes its synthetic sphere and writes the mesh (default
/// sphere.ply). Defaults: 16 beams, 1024 columns, 6 donuts, 33.537° motor
/// step, thesis elevations, radius 1000 mm.
#[derive(Debug, Args)]
pub struct SphereArgs {
    /// Sphere radius, mm (above 0) [default: 1000]
    #[arg(long, value_name = "F", value_parser = args::positive, allow_negative_numbers = true, conflicts_with = "radius")]
    radius_mm: Option<f64>,
    /// Sphere radius, metres (above 0): --radius-mm in metres
    #[arg(long, value_name = "M", value_parser = args::positive, allow_negative_numbers = true)]
    radius: Option<f64>,
    /// The rig (with --lever-arm-mm the sphere is ray-cast from the true
    /// origins and the report adds the seam gaps and overlaps seen from its
    /// centre)
    #[command(flatten)]
    rig_args: rigargs::SyntheticRigArgs,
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
    /// Where CUDA frames live: `mapped` (zero-copy host memory, the
    /// default on an integrated GPU such as a Jetson's) or `device`
    #[arg(long, value_enum, default_value_t = GpuMemoryChoice::Auto)]
    gpu_memory: GpuMemoryChoice,
}

/// The radius asked for, mm.
fn radius_mm(a: &SphereArgs) -> f64 {
    match (a.radius_mm, a.radius) {
        (Some(mm), _) => mm,
        (None, Some(m)) => m * 1000.0,
        (None, None) => 1000.0,
    }
}

/// The rig of the sphere and its motor step (the first one, for a list).
/// The sphere's rig; `at_radius`: its seams charted at the sphere's radius
/// (else at the seam parallax range, as for a scan).
fn sphere_rig(a: &SphereArgs, at_radius: bool) -> anyhow::Result<(ValidRig, f64)> {
    let mut rig = a.rig_args.rig(None)?;
    // The seams are triangulated where the sphere's points lie, so the
    // sphere of a real beam table is closed and outward (its 12 mm
    // beam-origin ring folded seam slivers at 1 m when charted at 5 m).
    if at_radius {
        rig.seam_chart_range_mm =
            (radius_mm(a).round() as u32).clamp(1, oramg_core::limits::MAX_RANGE_MM);
    }
    let step = match rig.motor_deg.as_slice() {
        [first, second, ..] => second - first,
        _ => a.rig_args.step_deg.unwrap_or(THESIS_MOTOR_STEP_DEG),
    };
    Ok((rig.into_valid().context("the sphere's rig")?, step))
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
    radius_mm: f64,
    lever_arm_mm: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    seams: Option<SeamReport>,
    output: &'a str,
    timings_ms: SphereTimings,
}

/// The seam measure of a sphere with a lever arm (see
/// [`oramg::coverage`]): directions from the centre no triangle covers
/// (gaps) and those two or more cover (overlaps), as fractions of 4π.
#[derive(Serialize)]
struct SeamReport {
    closed: bool,
    inward_triangles: usize,
    gap_fraction: f64,
    overlap_fraction: f64,
    winding_errors: usize,
    directions: usize,
}

impl SeamReport {
    fn new(stats: &oramg::mesh::MeshStats, c: &Coverage) -> Self {
        SeamReport {
            closed: stats.closed,
            inward_triangles: stats.inward_triangles,
            gap_fraction: c.gap_fraction(),
            overlap_fraction: c.overlap_fraction(),
            winding_errors: c.winding_errors,
            directions: c.samples,
        }
    }
}

/// Runs `oramg sphere`.
pub fn run(a: &SphereArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let format = output_format(&a.output, a.color, &[("--ascii", a.ascii)])?;
    let (rig, step_deg) = sphere_rig(a, true)?;
    let radius_mm = radius_mm(a);
    let engine = || args::engine(a.backend, a.gpu_memory);
    let run = match run_sphere_on(&rig, radius_mm, engine()) {
        // A lever arm moves the points at the radius further than overlap
        // removal (at the parallax range) allows for: two donuts' coarse
        // edges can cross there, so the seams are charted as for a scan.
        Err(PipelineError::Plan(PlanError::Seam(e)))
            if rig.seam_chart_range_mm() != rig.seam_parallax_range_mm() =>
        {
            super::progress::note(&format!(
                "oramg: the seams cannot be charted at the sphere's radius ({e}): charted at the \
                 seam parallax range, {} mm, as for a scan",
                rig.seam_parallax_range_mm()
            ));
            let (rig, _) = sphere_rig(a, false)?;
            run_sphere_on(&rig, radius_mm, engine())
        }
        other => other,
    }
    .context("meshing the sphere")?;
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
        let mesh = ExportMesh::scanned(vertices, triangles, first_seam, colors.as_deref());
        write_other(&a.output, format, &mesh)?;
    }
    let write_ms = ms_since(t);

    let (c, s, tm) = (run.counts, run.stats, run.times);
    // The seam measure, where a lever arm was asked for (it casts a
    // million rays: not part of the plain sphere's report).
    let seams = (a.rig_args.lever_arm_mm.is_some() || rig.lever_arm_mm() != [0.0; 3]).then(|| {
        let cover = coverage_from(
            [0.0; 3],
            run.executor.vertices(),
            run.executor.triangles_out(),
        );
        SeamReport::new(&s, &cover)
    });
    if a.json {
        let output = a.output.display().to_string();
        return out.json(&SphereReport {
            beams: rig.beams(),
            columns: rig.columns(),
            donuts: rig.donuts(),
            step_deg,
            counts: CountsReport::of(&run),
            seam_one_donut: run.seams_by_donuts[0],
            seam_two_donut: run.seams_by_donuts[1],
            seam_three_donut: run.seams_by_donuts[2],
            stats: StatsReport::from(&s),
            radius_mm,
            lever_arm_mm: rig.lever_arm_mm(),
            seams,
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
        step_deg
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
    if let Some(m) = &seams {
        let l = rig.lever_arm_mm();
        writeln!(
            out,
            "lever arm ({}, {}, {}) mm, radius {radius_mm} mm: closed {}, {} inward-facing; \
             seen from the centre: gaps {:.4}%, overlaps {:.4}% of the sphere ({} directions)",
            l[0],
            l[1],
            l[2],
            m.closed,
            m.inward_triangles,
            100.0 * m.gap_fraction,
            100.0 * m.overlap_fraction,
            m.directions
        )?;
    }
    writeln!(
        out,
        "times: plan {:.3} ms, sphere {:.3} ms, points {:.3} ms, triangles {:.3} ms, stats {:.3} ms, write {:.3} ms",
        tm.plan_ms, tm.sphere_ms, tm.points_ms, tm.triangles_ms, tm.stats_ms, write_ms
    )?;
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}
