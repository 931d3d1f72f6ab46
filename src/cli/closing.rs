//! The watertight option group and the closed model's writer, shared by
//! the commands that close a mesh (`close`, `mesh --watertight`, `live
//! --watertight`, `demo --watertight`).

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use oramg::io::export::{ExportMesh, MeshFormat};
use oramg::io::ply::{
    write_ply_flagged, FaceFlags, PlyFormat, VertexExtras, SYNTHETIC_GALLERY_END,
};
use oramg::survey::close::{close_mesh, CloseConfig, CloseReport, ClosedMesh};
use oramg::survey::section::{fully_seen_volume, Axis, FullySeen};
use oramg::survey::volume::enclosed_volume;
use serde::Serialize;

use super::args::positive;
use super::report::ms_since;

/// The hole-closing limits (`oramg close`, `--watertight`).
#[derive(Debug, Args)]
pub struct CloseOpts {
    /// Holes with more boundary edges than this are capped from the sensor
    /// origin instead of filled
    #[arg(long, value_name = "N", default_value_t = CloseConfig::default().max_hole_edges)]
    max_hole_edges: usize,
    /// Holes wider than this (metres) are capped instead of filled
    #[arg(long, value_name = "M", default_value_t = CloseConfig::default().max_hole_m, value_parser = positive)]
    max_hole_m: f64,
    /// Holes covering more than this solid angle seen from the sensor
    /// (steradians; the motor base's blind cone is 0.84) are capped
    /// instead of filled
    #[arg(long, value_name = "SR", default_value_t = CloseConfig::default().max_hole_sr, value_parser = positive)]
    max_hole_sr: f64,
    /// A fill edge whose ends' ranges differ by more than this factor
    /// crosses a shadow: the fill steps along the ray halfway across
    /// instead of slanting; 1 turns it off
    #[arg(long, value_name = "F", default_value_t = CloseConfig::default().step_ratio, value_parser = positive)]
    step_ratio: f64,
    /// Cap gallery ends (openings too wide for a hole that subtend no more
    /// than --max-hole-sr: a drift running on out of the scan's reach) by
    /// a fan from the sensor, as large openings are, instead of spanning
    /// them across at their rim (which keeps the sections out to the rim)
    #[arg(long)]
    cap_ends: bool,
}

impl CloseOpts {
    /// The limits as the library takes them.
    pub fn config(&self) -> CloseConfig {
        CloseConfig {
            max_hole_edges: self.max_hole_edges,
            max_hole_m: self.max_hole_m,
            max_hole_sr: self.max_hole_sr,
            step_ratio: self.step_ratio,
            span_ends: !self.cap_ends,
            ..CloseConfig::default()
        }
    }
}

/// What closing did, for the JSON reports.
#[derive(Debug, Serialize)]
pub struct WatertightReport {
    boundary_edges: usize,
    loops: usize,
    holes_closed: usize,
    centroid_fans: usize,
    caps_added: usize,
    ends_spanned: usize,
    end_area_m2: f64,
    synthetic_triangles: usize,
    synthetic_vertices: usize,
    synthetic_area_m2: f64,
    cap_area_m2: f64,
    shadow_volume_bound_m3: f64,
    cap_volume_bound_m3: f64,
    silhouette_steps: usize,
    occluded_volume_m3: Option<f64>,
    unseen_volume_bound_m3: f64,
    area_m2: f64,
    synthetic_share: f64,
    closed: bool,
    volume_m3: f64,
    /// Where gallery ends were spanned: the stations seen all round about
    /// the scanner, every 0.5 m along the model's principal axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    fully_seen: Option<FullySeen>,
    /// And the volume between them, m³ (the figure for a drift).
    #[serde(skip_serializing_if = "Option::is_none")]
    fully_seen_volume_m3: Option<f64>,
    close_ms: f64,
}

impl WatertightReport {
    /// The report of a closed mesh (its closedness checked again, as
    /// `oramg stats` checks it).
    pub fn of(c: &ClosedMesh, close_ms: f64) -> Self {
        let r: CloseReport = c.report;
        let volume = enclosed_volume(&c.vertices, &c.triangles);
        // A drift's figure is between its fully seen stations: found along
        // the principal axis every 0.5 m (as `oramg volume` does by
        // default); a model it cannot section is reported whole.
        let stretch = if r.ends_spanned > 0 && volume.is_ok() {
            Axis::principal(&c.vertices).ok().and_then(|axis| {
                fully_seen_volume(
                    &c.vertices,
                    &c.triangles,
                    (Some(&c.synthetic_flags()), Some(&c.gallery_end_flags())),
                    &axis,
                    0.5,
                    [0.0; 3],
                )
                .ok()
                .flatten()
            })
        } else {
            None
        };
        WatertightReport {
            boundary_edges: r.boundary_edges,
            loops: r.loops,
            holes_closed: r.holes_closed,
            centroid_fans: r.centroid_fans,
            caps_added: r.caps_added,
            ends_spanned: r.ends_spanned,
            end_area_m2: r.end_area_m2,
            synthetic_triangles: r.synthetic_triangles,
            synthetic_vertices: r.synthetic_vertices,
            synthetic_area_m2: r.synthetic_area_m2,
            cap_area_m2: r.cap_area_m2,
            shadow_volume_bound_m3: r.shadow_volume_bound_m3,
            cap_volume_bound_m3: r.cap_volume_bound_m3,
            silhouette_steps: r.silhouette_steps,
            occluded_volume_m3: r.occluded_volume_m3,
            unseen_volume_bound_m3: r.unseen_volume_bound_m3(),
            area_m2: r.area_m2,
            synthetic_share: r.synthetic_share(),
            closed: volume.is_ok(),
            volume_m3: volume.unwrap_or(f64::NAN),
            fully_seen: stretch.map(|s| s.0),
            fully_seen_volume_m3: stretch.map(|s| s.1),
            close_ms,
        }
    }

    /// One line of text.
    pub fn line(&self) -> String {
        format!(
            "watertight: {} boundary edges in {} loops; {} holes closed ({} centroid fans), {} caps, \
             {} gallery ends spanned ({:.2} m²); \
             {} synthetic triangles, {:.2} m² of {:.2} m² ({:.1}% synthetic, caps {:.2} m²); closed {}; \
             volume {} as seen{}, about {:.3} m³ more rock unseen (behind occluders {}, \
             filled holes {:.3}, caps {:.3}; ends not bounded); {:.2} ms\n",
            self.boundary_edges,
            self.loops,
            self.holes_closed,
            self.centroid_fans,
            self.caps_added,
            self.ends_spanned,
            self.end_area_m2,
            self.synthetic_triangles,
            self.synthetic_area_m2,
            self.area_m2,
            self.synthetic_share * 100.0,
            self.cap_area_m2,
            self.closed,
            if self.closed && self.volume_m3.is_finite() {
                format!("{:.3} m³", self.volume_m3)
            } else {
                "none (not closed)".to_string()
            },
            match (self.fully_seen, self.fully_seen_volume_m3) {
                (Some(f), Some(v)) => format!(
                    " ({v:.3} m³ between the fully seen stations {} m and {} m along the \
                     principal axis; beyond them the gallery ends' spans)",
                    f.from_m, f.to_m
                ),
                _ => String::new(),
            },
            self.unseen_volume_bound_m3,
            self.occluded_volume_m3.map_or_else(
                || format!("not estimated: over {} silhouette steps", oramg::survey::close::MAX_SILHOUETTES),
                |v| format!("{v:.3}")
            ),
            self.shadow_volume_bound_m3,
            self.cap_volume_bound_m3,
            self.close_ms
        )
    }
}

/// Closes a mesh and times it.
pub fn close_timed(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    opts: &CloseOpts,
) -> anyhow::Result<(ClosedMesh, f64)> {
    let t = Instant::now();
    let closed = close_mesh(vertices, triangles, &opts.config()).context("closing the mesh")?;
    Ok((closed, ms_since(t)))
}

/// Per-vertex extras of the input's vertices, for [`write_closed`] (the
/// vertices hole closing added get zeros, and grey where colours are
/// written).
#[derive(Clone, Copy, Default)]
pub struct ClosedExtras<'a> {
    /// Reflectivity (PLY only).
    pub reflectivity: Option<&'a [u16]>,
    /// (donut, column, beam) (PLY only).
    pub ids: Option<&'a [(u8, u16, u8)]>,
    /// Vertex colours (`--color`).
    pub colors: Option<&'a [[u8; 3]]>,
}

/// The colour of the vertices hole closing added, under `--color`.
pub const SYNTHETIC_VERTEX_GREY: [u8; 3] = [128, 128, 128];

/// Writes a closed mesh in the format of `path`'s extension, with `seam`
/// and `synthetic` face flags (the added triangles, and those
/// `was_added` says were added before: 1, or [`SYNTHETIC_GALLERY_END`]
/// across a gallery end, as PLY's `synthetic` property; 0 measured): PLY
/// face properties, OBJ groups, DXF layers, GLB primitives; in STL the
/// synthetic triangles are the file's last ones. `seam` and the extras cover the
/// input's triangles and vertices (the added ones are not seams).
pub fn write_closed(
    path: &Path,
    format: PlyFormat,
    closed: &ClosedMesh,
    seam: &dyn Fn(usize) -> bool,
    was_added: &dyn Fn(usize) -> u8,
    extras: ClosedExtras<'_>,
) -> anyhow::Result<()> {
    let n = closed.vertices.len();
    let input = |k: usize| {
        if k < closed.first_synthetic {
            was_added(k)
        } else {
            0
        }
    };
    let seam: Vec<bool> = (0..closed.triangles.len())
        .map(|k| k < closed.first_synthetic && seam(k))
        .collect();
    let synthetic: Vec<bool> = (0..closed.triangles.len())
        .map(|k| k >= closed.first_synthetic || input(k) != 0)
        .collect();
    let gallery_end: Vec<bool> = (0..closed.triangles.len())
        .map(|k| k >= closed.first_gallery_end || input(k) == SYNTHETIC_GALLERY_END)
        .collect();
    let pad_colors = extras.colors.map(|c| {
        let mut c = c.to_vec();
        c.resize(n, SYNTHETIC_VERTEX_GREY);
        c
    });
    let mesh_format = MeshFormat::from_path(path)?;
    if mesh_format != MeshFormat::Ply {
        // The other writers take the classes as index ranges: scanned,
        // then seams, then synthetic, then gallery ends (a stable
        // reordering; the surface is the same).
        let class = |k: usize| {
            if gallery_end[k] {
                3u8
            } else if synthetic[k] {
                2u8
            } else {
                u8::from(seam[k])
            }
        };
        let mut order: Vec<usize> = (0..closed.triangles.len()).collect();
        order.sort_by_key(|&k| class(k));
        let triangles: Vec<[u32; 3]> = order.iter().map(|&k| closed.triangles[k]).collect();
        let first_seam = order.iter().take_while(|&&k| class(k) == 0).count();
        let first_synthetic = order.iter().take_while(|&&k| class(k) < 2).count();
        let first_gallery_end = order.iter().take_while(|&&k| class(k) < 3).count();
        let mesh = ExportMesh {
            vertices: &closed.vertices,
            triangles: &triangles,
            first_seam,
            first_synthetic,
            first_gallery_end,
            vertex_colors: pad_colors.as_deref(),
            station: None,
        };
        return super::export::write_other(path, mesh_format, &mesh);
    }
    let pad_reflectivity = extras.reflectivity.map(|r| {
        let mut r = r.to_vec();
        r.resize(n, 0);
        r
    });
    let pad_ids = extras.ids.map(|i| {
        let mut i = i.to_vec();
        i.resize(n, (0, 0, 0));
        i
    });
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    write_ply_flagged(
        BufWriter::new(file),
        format,
        &closed.vertices,
        &closed.triangles,
        &FaceFlags {
            seam: &seam,
            synthetic: &synthetic,
            gallery_end: &gallery_end,
            station: None,
        },
        &VertexExtras {
            reflectivity: pad_reflectivity.as_deref(),
            ids: pad_ids.as_deref(),
            colors: pad_colors.as_deref(),
        },
    )
    .with_context(|| format!("writing {}", path.display()))
}
