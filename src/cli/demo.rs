//! `oramg demo`: the simulated gallery scanned, encoded as legacy Ouster
//! packets, meshed and compared with the ground truth.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use oramg::io::export::{ExportMesh, MeshFormat};
use oramg::io::ply::{write_ply, PlyFormat, VertexExtras};
use oramg::sim::demo::{demo_rig, run_demo_on};
use oramg::sim::gallery::GalleryConfig;
use oramg_core::rig::Rig;
use serde::Serialize;

use super::args::{self, BackendChoice, GpuMemoryChoice};
use super::export::{output_format, vertex_colors, write_other, ColorSources, ExportColor};
use super::output::Stdout;
use super::progress::Progress;
use super::report::{counts_lines, ms_since, CountsReport, StatsReport};
use super::rigargs;

/// Simulates a gallery scan, meshes it and checks it against the truth.
///
/// Simulates an underground gallery scanned by the thesis rig (OS1-16,
/// 1024 columns, 6 donuts), encodes it as legacy Ouster packets, meshes it
/// and compares the mesh with the ground truth. Writes gallery.ply.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The mesh file to write; its extension picks the format: .ply, .stl
    /// (binary), .obj, .dxf (3DFACE) or .glb (glTF binary)
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE",
        default_value = "gallery.ply"
    )]
    output: PathBuf,
    /// Vertex colours to add (.ply, .obj and .glb)
    #[arg(long, value_enum, value_name = "SCHEME")]
    color: Option<ExportColor>,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Range noise (standard deviation), mm, 0..=1000
    /// What is scanned
    #[arg(long, value_enum, value_name = "SCENE", default_value_t = args::SceneChoice::Demo)]
    scene: args::SceneChoice,
    #[arg(long, value_name = "F", default_value_t = GalleryConfig::default().noise_mm, value_parser = args::noise_mm, allow_negative_numbers = true)]
    noise_mm: f64,
    /// Seed of the noise
    #[arg(long, value_name = "N", default_value_t = GalleryConfig::default().seed)]
    seed: u64,
    /// Where the frame is meshed
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
    /// Where CUDA frames live: `mapped` (zero-copy host memory, the
    /// default on an integrated GPU such as a Jetson's) or `device`
    #[arg(long, value_enum, default_value_t = GpuMemoryChoice::Auto)]
    gpu_memory: GpuMemoryChoice,
    /// The rig [default: the demo's: the thesis's OS1-16 at 1024 columns on
    /// 6 donuts 33.537° apart, ranges from 0.3 m; a rig file's range floor
    /// replaces the 0.3 m]
    #[command(flatten)]
    rig_args: rigargs::SyntheticRigArgs,
    /// Close the mesh's holes, write the watertight model (faces gain a
    /// `synthetic` flag) and compare its sections and volume with the
    /// ground truth
    #[arg(long)]
    watertight: bool,
    /// With --watertight: compare the sections as cut, their corners
    /// where walls meet left as chords (see `oramg section --no-corners`)
    #[arg(long, requires = "watertight")]
    no_corners: bool,
    #[command(flatten)]
    close: super::closing::CloseOpts,
}

/// The demo rig, or the one the rig flags and the rig file make, with the
/// demo's range floor unless the rig file names one.
fn rig_of(a: &DemoArgs) -> anyhow::Result<Rig> {
    a.rig_args.rig(Some(demo_rig().min_range_mm))
}

#[derive(Serialize)]
struct DemoTimings {
    simulate: f64,
    encode: f64,
    assemble: f64,
    plan: f64,
    points: f64,
    triangles: f64,
    stats: f64,
    compare: f64,
    write: f64,
}

#[derive(Serialize)]
struct DemoReport<'a> {
    noise_mm: f64,
    packets: usize,
    columns_placed: u32,
    wet_rays: u32,
    base_rays: u32,
    #[serde(flatten)]
    counts: CountsReport,
    median_vertex_error_m: f64,
    p95_vertex_error_m: f64,
    triangles_over_edge_bound: usize,
    max_edge_per_range: f64,
    edge_bound_per_range: f64,
    completeness_5cm: f64,
    completeness_samples: usize,
    #[serde(flatten)]
    stats: StatsReport,
    output: &'a str,
    timings_ms: DemoTimings,
    #[serde(skip_serializing_if = "Option::is_none")]
    watertight: Option<super::closing::WatertightReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    survey_accuracy: Option<super::report::AccuracyReport>,
}

/// Runs `oramg demo`.
pub fn run(a: &DemoArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let config = GalleryConfig {
        scene: a.scene.into(),
        noise_mm: a.noise_mm,
        seed: a.seed,
        ..GalleryConfig::default()
    };
    let format = output_format(&a.output, a.color, &[])?;
    let rig = rig_of(a)?;
    let what = format!(
        "simulating the gallery ({} donuts × {} beams × {} columns)",
        rig.donuts(),
        rig.beams,
        rig.columns
    );
    let working = Progress::spinner(&what);

    if !working.is_drawn() && !a.json {
        working.note(&format!("{what} …"));
    }
    let run =
        run_demo_on(rig, &config, args::engine(a.backend, a.gpu_memory)).context("the demo")?;
    drop(working);
    let m = &run.mesh;
    let mut watertight = None;
    let mut survey_accuracy = None;
    let mut write_ms = 0.0;
    let (vertices, triangles) = (m.executor.vertices(), m.executor.triangles_out());
    let first_seam = m.counts.triangles_coarse as usize;
    let colors = match a.color {
        Some(c) => {
            let donut = oramg::color::donut_of_vertices(m);
            let sources = ColorSources {
                donut: Some(&donut),
                reflectivity: Some(&run.reflectivity),
            };
            Some(vertex_colors(
                c,
                vertices.len(),
                triangles,
                first_seam,
                sources,
                "the demo",
            )?)
        }
        None => None,
    };
    if a.watertight {
        let (closed, close_ms) = super::closing::close_timed(
            m.executor.vertices(),
            m.executor.triangles_out(),
            &a.close,
        )?;
        let t = Instant::now();
        super::closing::write_closed(
            &a.output,
            PlyFormat::BinaryLittleEndian,
            &closed,
            &|k| k >= first_seam,
            &|_| 0,
            super::closing::ClosedExtras {
                reflectivity: Some(&run.reflectivity),
                ids: None,
                colors: colors.as_deref(),
            },
        )?;
        write_ms = ms_since(t);
        watertight = Some(super::closing::WatertightReport::of(&closed, close_ms));
        let truth = oramg::survey::truth::TruthConfig {
            scene: config.scene,
            base_cone_deg: config.base_cone_deg,
            corners: !a.no_corners,
            ..oramg::survey::truth::TruthConfig::default()
        };
        let what = "comparing the watertight model's sections and volume with the truth";
        let working = Progress::spinner(what);
        if !working.is_drawn() && !a.json {
            working.note(&format!("{what} …"));
        }
        let accuracy = oramg::survey::truth::accuracy(
            &closed.vertices,
            &closed.triangles,
            Some(&closed.synthetic_flags()),
            Some(&closed.gallery_end_flags()),
            0.5,
            &truth,
        )
        .context("the survey accuracy")?;
        survey_accuracy = Some(super::report::AccuracyReport::of(
            &accuracy,
            closed.report.unseen_volume_bound_m3(),
        ));
    }
    if watertight.is_none() {
        let t = Instant::now();
        if format == MeshFormat::Ply {
            let file = File::create(&a.output)
                .with_context(|| format!("cannot create {}", a.output.display()))?;
            write_ply(
                BufWriter::new(file),
                PlyFormat::BinaryLittleEndian,
                vertices,
                triangles,
                first_seam,
                &VertexExtras {
                    reflectivity: Some(&run.reflectivity),
                    colors: colors.as_deref(),
                    ..VertexExtras::default()
                },
            )
            .with_context(|| format!("writing {}", a.output.display()))?;
        } else {
            let mesh = ExportMesh::scanned(vertices, triangles, first_seam, colors.as_deref());
            write_other(&a.output, format, &mesh)?;
        }
        write_ms = ms_since(t);
    }
    let (g, tm) = (run.truth, run.times);
    if a.json {
        let output = a.output.display().to_string();
        return out.json(&DemoReport {
            noise_mm: config.noise_mm,
            packets: run.packets,
            columns_placed: run.assembler.columns_placed,
            wet_rays: run.wet_rays,
            base_rays: run.base_rays,
            counts: CountsReport::of(m),
            median_vertex_error_m: g.median_vertex_error_m,
            p95_vertex_error_m: g.p95_vertex_error_m,
            triangles_over_edge_bound: g.triangles_over_edge_bound,
            max_edge_per_range: g.max_edge_per_range,
            edge_bound_per_range: g.edge_bound_per_range,
            completeness_5cm: g.completeness,
            completeness_samples: g.completeness_samples,
            stats: StatsReport::from(&m.stats),
            output: &output,
            timings_ms: DemoTimings {
                simulate: tm.simulate_ms,
                encode: tm.encode_ms,
                assemble: tm.assemble_ms,
                plan: m.times.plan_ms,
                points: m.times.points_ms,
                triangles: m.times.triangles_ms,
                stats: m.times.stats_ms,
                compare: tm.compare_ms,
                write: write_ms,
            },
            watertight,
            survey_accuracy,
        });
    }
    writeln!(
        out,
        "gallery: {} packets, {} columns; {} rays on wet patches, {} blocked by the motor base",
        run.packets, run.assembler.columns_placed, run.wet_rays, run.base_rays
    )?;
    out.text(&counts_lines(&m.counts))?;
    writeln!(
        out,
        "ground truth: median vertex error {:.1} mm (noise {:.1} mm), p95 {:.1} mm; completeness (5 cm) {:.1}%; \
         longest edge {:.3} × range (bound {:.3})",
        g.median_vertex_error_m * 1e3,
        config.noise_mm,
        g.p95_vertex_error_m * 1e3,
        g.completeness * 100.0,
        g.max_edge_per_range,
        g.edge_bound_per_range
    )?;
    writeln!(
        out,
        "surface: area {:.2} m², {} boundary edges, {} non-manifold edges",
        m.stats.area_m2, m.stats.boundary_edges, m.stats.nonmanifold_edges
    )?;
    writeln!(
        out,
        "times: simulate {:.1} ms, encode {:.1} ms, assemble {:.2} ms, plan {:.2} ms, points {:.3} ms, triangles {:.3} ms, compare {:.1} ms, write {:.1} ms",
        tm.simulate_ms,
        tm.encode_ms,
        tm.assemble_ms,
        m.times.plan_ms,
        m.times.points_ms,
        m.times.triangles_ms,
        tm.compare_ms,
        write_ms
    )?;
    if let Some(w) = &watertight {
        out.text(&w.line())?;
    }
    if let Some(acc) = &survey_accuracy {
        out.text(&acc.lines())?;
    }
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}
