//! `oramg stats`: the statistics of a PLY mesh.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use oramg::io::import::read_mesh_file;
use oramg::mesh::{mesh_stats, mesh_stats_by_kind};
use serde::Serialize;

use super::output::Stdout;
use super::report::StatsReport;

/// Prints the statistics of a mesh.
///
/// Topology (edges, boundary and non-manifold edges, orientation
/// conflicts, Euler characteristic), geometry (area, enclosed volume, solid
/// angle seen from the origin, facing) and triangle quality, coarse and
/// seam triangles apart when the file flags them.
#[derive(Debug, Args)]
pub struct StatsArgs {
    /// The mesh: .ply (ASCII or binary little-endian), .stl, .obj, .dxf or
    /// .glb, by extension
    #[arg(value_name = "MESH")]
    file: PathBuf,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct FileStatsReport<'a> {
    file: &'a str,
    #[serde(flatten)]
    stats: StatsReport,
}

/// Runs `oramg stats`.
pub fn run(a: &StatsArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let path = &a.file;
    let mesh = read_mesh_file(path).with_context(|| format!("reading {}", path.display()))?;
    let s = match &mesh.seam {
        Some(seam) => mesh_stats_by_kind(&mesh.vertices, &mesh.triangles, |k| seam[k]),
        None => mesh_stats(&mesh.vertices, &mesh.triangles),
    }
    .with_context(|| format!("the mesh of {}", path.display()))?;
    let name = path.display().to_string();
    if a.json {
        return out.json(&FileStatsReport {
            file: &name,
            stats: StatsReport::from(&s),
        });
    }
    writeln!(out, "{name}:")?;
    out.text(&s.summary())
}
