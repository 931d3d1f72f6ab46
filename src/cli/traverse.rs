//! `oramg traverse`: the stations of a traverse placed in the first one's
//! frame, pair by pair (issue 25, first part), and joined into one mesh.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
use oramg::io::import::read_mesh_file;
use oramg::traverse::{chain, ChainConfig, Station};
use serde::Serialize;

use super::args::finite;
use super::output::Stdout;

/// Places the stations of a traverse in the first one's frame and joins
/// their meshes.
///
/// Each station's mesh (as `mesh` writes it, in its own frame) is
/// registered onto the previous one's by point-to-plane ICP, from the
/// guess the traverse gives: its horizontal principal axis turned onto
/// the previous one's, and --spacing metres along it. Where the geometry
/// cannot fix a direction (a straight, featureless tunnel along its axis)
/// the pair keeps the spacing there and says so. The meshes are written
/// together, transformed into the first station's frame (overlaps are
/// kept: nothing is clipped or merged yet).
#[derive(Debug, Args)]
pub struct TraverseArgs {
    /// The stations' meshes, in traverse order (.ply, .stl, .obj, .dxf or
    /// .glb)
    #[arg(value_name = "MESH", required = true, num_args = 1..)]
    stations: Vec<PathBuf>,
    /// The joined mesh; its extension picks the format
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: PathBuf,
    /// The spacing between consecutive stations along the gallery, metres
    /// (negative: the traverse runs against the first station's principal
    /// axis)
    #[arg(long, value_name = "M", value_parser = finite, allow_negative_numbers = true)]
    spacing: f64,
    /// Also write the report (poses, registration quality) as JSON here
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct StationReport {
    file: String,
    /// The station's origin in the first station's frame, m.
    position_m: [f64; 3],
    /// Its roll, pitch and yaw there, degrees.
    roll_pitch_yaw_deg: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    pair: Option<PairReport>,
}

#[derive(Serialize)]
struct PairReport {
    rmse_m: f64,
    pairs: usize,
    iterations: usize,
    converged: bool,
    /// The information per pair along each eigen-direction, ascending.
    information: [f64; 6],
    /// Degenerate directions (rotation × radius, translation), held at
    /// the guess.
    degenerate: Vec<[f64; 6]>,
    /// Whether the spacing fixed the translation along the gallery.
    spacing_held: bool,
    /// Standard deviations: rotation (degrees), translation (m).
    sigma: [f64; 6],
}

#[derive(Serialize)]
struct TraverseReport {
    spacing_m: f64,
    output: String,
    vertices: usize,
    triangles: usize,
    stations: Vec<StationReport>,
}

/// Runs `oramg traverse`.
pub fn run(a: &TraverseArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let format = MeshFormat::from_path(&a.output)?;
    let meshes = a
        .stations
        .iter()
        .map(|p| read_mesh_file(p).with_context(|| format!("reading {}", p.display())))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let stations: Vec<Station<'_>> = meshes
        .iter()
        .map(|m| Station {
            vertices: &m.vertices,
            triangles: &m.triangles,
        })
        .collect();
    let config = ChainConfig {
        spacing_m: a.spacing,
        ..ChainConfig::default()
    };
    let placed = chain(&stations, &config).context("placing the stations")?;
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for (m, p) in meshes.iter().zip(&placed) {
        let base = u32::try_from(vertices.len()).context("too many vertices in the joined mesh")?;
        for v in &m.vertices {
            let q =
                p.pose * nalgebra::Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            vertices.push([q.x as f32, q.y as f32, q.z as f32]);
        }
        for t in &m.triangles {
            triangles.push(t.map(|i| i + base));
        }
    }
    let mesh = ExportMesh::scanned(&vertices, &triangles, triangles.len(), None);
    let file =
        File::create(&a.output).with_context(|| format!("cannot create {}", a.output.display()))?;
    write_mesh(BufWriter::new(file), format, &mesh)
        .with_context(|| format!("writing {}", a.output.display()))?;
    let along = |p: &oramg::traverse::Placed| {
        let a = p.guess.translation.vector;
        let n = a.norm();
        if n > 0.0 {
            [a.x / n, a.y / n, a.z / n]
        } else {
            [1.0, 0.0, 0.0]
        }
    };
    let report = TraverseReport {
        spacing_m: a.spacing,
        output: a.output.display().to_string(),
        vertices: vertices.len(),
        triangles: triangles.len(),
        stations: a
            .stations
            .iter()
            .zip(&placed)
            .map(|(f, p)| {
                let t = p.pose.translation.vector;
                let (roll, pitch, yaw) = p.pose.rotation.euler_angles();
                StationReport {
                    file: f.display().to_string(),
                    position_m: [t.x, t.y, t.z],
                    roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
                    pair: p.pair.as_ref().map(|r| PairReport {
                        rmse_m: r.rmse_m,
                        pairs: r.pairs,
                        iterations: r.iterations,
                        converged: r.converged,
                        information: r.information,
                        degenerate: r.degenerate.clone(),
                        spacing_held: r.is_degenerate_along(along(p)),
                        sigma: r.sigma,
                    }),
                }
            })
            .collect(),
    };
    if let Some(path) = &a.report {
        let body = serde_json::to_string_pretty(&report).context("the traverse report")?;
        std::fs::write(path, body).with_context(|| format!("writing {}", path.display()))?;
    }
    if a.json {
        return out.json(&report);
    }
    for (k, s) in report.stations.iter().enumerate() {
        let [x, y, z] = s.position_m;
        let [roll, pitch, yaw] = s.roll_pitch_yaw_deg;
        let pair = match &s.pair {
            None => "the reference frame".to_string(),
            Some(p) => format!(
                "onto station {}: rmse {:.1} mm over {} pairs, {} iterations{}{}",
                k - 1,
                p.rmse_m * 1e3,
                p.pairs,
                p.iterations,
                if p.converged { "" } else { ", NOT converged" },
                if p.spacing_held {
                    ", DEGENERATE along the gallery: the spacing holds it"
                } else if !p.degenerate.is_empty() {
                    ", a degenerate direction held at the guess"
                } else {
                    ""
                }
            ),
        };
        writeln!(
            out,
            "station {k} ({}): at ({x:.3}, {y:.3}, {z:.3}) m, roll {roll:.3}° pitch {pitch:.3}° yaw {yaw:.3}°; {pair}",
            s.file
        )?;
    }
    writeln!(
        out,
        "wrote {} ({} vertices, {} triangles; the stations' meshes in station 0's frame, overlaps kept)",
        report.output, report.vertices, report.triangles
    )?;
    Ok(())
}
