//! What `oramg traverse` and `oramg live --traverse` share: a traverse
//! placed (pairs, the pose graph, the optional positions' frame), its
//! slabs joined and written with the report and the sections; and the
//! live traverse that appends each scan as the next station.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use nalgebra::Isometry3;
use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
use oramg::io::import::read_mesh_file;
use oramg::traverse::model::{build, ModelConfig};
use oramg::traverse::{constrain, solve_cached, ChainConfig, PairCache, Station, TraverseConfig};
use serde::Serialize;

use super::progress::Progress;

/// A station of the report.
#[derive(Serialize)]
pub struct StationReport {
    pub file: String,
    /// The station's origin in the model's frame, m.
    pub position_m: [f64; 3],
    /// Its roll, pitch and yaw there, degrees.
    pub roll_pitch_yaw_deg: [f64; 3],
    /// Standard deviations of its position (m) and yaw (degrees), from
    /// the pose graph (station 0 held).
    pub sigma_position_m: [f64; 3],
    pub sigma_yaw_deg: f64,
    /// Distance to its given position, m (with --positions).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_residual_m: Option<f64>,
    /// How far its pose can be trusted (`oramg::traverse::station_trust`).
    pub trust: oramg::traverse::StationTrust,
    /// Why it is not trusted (empty when it is).
    pub trust_reasons: Vec<String>,
    pub chainage_m: f64,
    pub slab_from_m: f64,
    pub slab_to_m: f64,
    pub slab_volume_m3: f64,
    /// Its registration onto the previous station.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pair: Option<PairReport>,
}

/// A pair of the report.
#[derive(Serialize)]
pub struct PairReport {
    pub from: usize,
    pub to: usize,
    /// Whether the pose graph uses it.
    pub used: bool,
    pub rmse_m: f64,
    pub pairs: usize,
    pub iterations: usize,
    pub converged: bool,
    /// The information per pair along each eigen-direction, ascending.
    pub information: [f64; 6],
    /// Degenerate directions (rotation × radius, translation) of the last
    /// pass.
    pub degenerate: Vec<[f64; 6]>,
    /// Whether the spacing fixed the translation along the gallery.
    pub spacing_held: bool,
    /// Where the search along the gallery moved the pose: its offset, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture_offset_m: Option<f64>,
    /// Where another fit along the gallery scored nearly as well: its
    /// distance from the one taken, m (the pair's σ along the gallery).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slide_ambiguity_m: Option<f64>,
    /// Standard deviations: rotation (degrees), translation (m).
    pub sigma: [f64; 6],
    /// The pair's largest σ along a translation, the residuals'
    /// correlation counted, m.
    pub sigma_translation_m: f64,
    /// Whether the pair cannot promise its pose (degenerate, or its σ
    /// above 2 cm / 3).
    pub uncertain: bool,
}

/// A section of the report.
#[derive(Serialize)]
pub struct SectionRow {
    pub chainage_m: f64,
    pub station: usize,
    pub area_m2: f64,
    pub perimeter_m: f64,
    pub width_m: f64,
    pub height_m: f64,
    pub measured_fraction: f64,
    pub chord_error_bound: f64,
    pub fully_seen: bool,
    /// The trust of the station whose slab it is cut from: a section of
    /// an untrusted station's slab is flagged (its place along the
    /// traverse rests on a guess or is contradicted).
    pub station_trust: oramg::traverse::StationTrust,
}

/// What `oramg traverse` reports.
#[derive(Serialize)]
pub struct TraverseReport {
    pub spacing_m: Option<f64>,
    pub positions: Option<String>,
    pub output: String,
    pub vertices: usize,
    pub triangles: usize,
    pub synthetic_triangles: usize,
    pub volume_m3: f64,
    pub traverse_length_m: f64,
    pub graph_cost_before: f64,
    pub graph_cost_after: f64,
    pub stations: Vec<StationReport>,
    pub pairs: Vec<PairReport>,
    /// Stations not trusted (`trust` other than `trusted`).
    pub stations_untrusted: usize,
    /// Sections off by more than 2 % by their own bound, not fully seen,
    /// or cut from an untrusted station's slab.
    pub sections_flagged: usize,
    pub sections: Vec<SectionRow>,
    /// The time each step took, ms.
    pub timings_ms: Timings,
}

/// The time each step took.
#[derive(Serialize, Default)]
pub struct Timings {
    pub meshing: f64,
    pub registration: f64,
    pub model: f64,
}

/// The most a section's chord error bound may be before it is flagged.
pub const FLAG_BOUND: f64 = 0.02;

/// A station's mesh: vertices and triangles in its own frame.
pub type StationMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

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
    /// The positions' σ, m: a station more than 3σ from its position is
    /// inconsistent.
    pub position_sigma_m: f64,
    /// Write the model even where a station lies more than
    /// [`MAX_POSITION_RESIDUAL_M`] from its given position.
    pub accept_residuals: bool,
}

/// The total-station positions' σ unless said otherwise, m.
pub const DEFAULT_POSITION_SIGMA_M: f64 = 0.01;

/// A station this far from its given position is refused (unless
/// `--accept-residuals`): a wrong positions file, or a pair placed
/// metres off, m.
pub const MAX_POSITION_RESIDUAL_M: f64 = 0.5;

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
    // With positions, the graph is held to them and the model goes into
    // their frame.
    let (solution, poses, residuals, frame) = match &positions {
        Some(given) => {
            let c = constrain(&solution, &config, given, o.position_sigma_m)
                .context("holding the traverse to the positions")?;
            (c.solution, c.poses, Some(c.residuals_m), c.frame)
        }
        None => {
            let poses = solution.graph.poses.clone();
            (solution, poses, None, Isometry3::identity())
        }
    };
    if let Some(r) = &residuals {
        let far: Vec<String> = r
            .iter()
            .enumerate()
            .filter(|(_, &v)| v > MAX_POSITION_RESIDUAL_M)
            .map(|(k, v)| format!("station {k} ({}) {v:.2} m", files[k]))
            .collect();
        if !far.is_empty() && !o.accept_residuals {
            anyhow::bail!(
                "{} station(s) lie more than {MAX_POSITION_RESIDUAL_M} m from their given positions \
                 after the fit: {} — the positions file does not fit the traverse, or a pair is \
                 metres off (--accept-residuals writes the model anyway)",
                far.len(),
                far.join(", ")
            );
        }
    }
    let trusts: Vec<(oramg::traverse::StationTrust, Vec<String>)> = (0..files.len())
        .map(|k| {
            oramg::traverse::station_trust(
                &solution,
                k,
                residuals.as_ref().map(|r| r[k]),
                o.position_sigma_m,
            )
        })
        .collect();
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
            slide_ambiguity_m: r.slide_ambiguity.map(|(_, m)| m),
            sigma: r.sigma,
            sigma_translation_m: r.translation_sigma_m(),
            uncertain: r.is_uncertain(),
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
                station_trust: trusts[s.station].0,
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
                let (sigma_position_m, sigma_yaw_deg) = solution.sigma_in(k, &frame);
                let slab = &model.slabs[k];
                StationReport {
                    file: f.clone(),
                    position_m: [t.x, t.y, t.z],
                    roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
                    sigma_position_m,
                    sigma_yaw_deg,
                    position_residual_m: residuals.as_ref().map(|r| r[k]),
                    trust: trusts[k].0,
                    trust_reasons: trusts[k].1.clone(),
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
        stations_untrusted: trusts.iter().filter(|t| !t.0.is_trusted()).count(),
        sections_flagged: sections
            .iter()
            .filter(|s| {
                s.chord_error_bound.is_nan()
                    || s.chord_error_bound > FLAG_BOUND
                    || !s.fully_seen
                    || !s.station_trust.is_trusted()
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
            "chainage_m,station,area_m2,perimeter_m,width_m,height_m,measured_fraction,chord_error_bound,fully_seen,station_trust\n",
        );
        for s in &report.sections {
            csv.push_str(&format!(
                "{:.3},{},{:.4},{:.4},{:.3},{:.3},{:.4},{:.5},{},{}\n",
                s.chainage_m,
                s.station,
                s.area_m2,
                s.perimeter_m,
                s.width_m,
                s.height_m,
                s.measured_fraction,
                s.chord_error_bound,
                s.fully_seen,
                s.station_trust.name()
            ));
        }
        std::fs::write(path, csv).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(report)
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
                position_sigma_m: DEFAULT_POSITION_SIGMA_M,
                accept_residuals: false,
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
