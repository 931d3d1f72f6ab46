//! The members every `--json` report shares: a frame's counts and a mesh's
//! statistics, flattened into the command's own report struct.

use oramg::mesh::MeshStats;
use oramg::pipeline::MeshRun;
use serde::Serialize;

/// The per-frame counts of a meshing command.
#[derive(Debug, Serialize)]
pub struct CountsReport {
    backend: &'static str,
    points_total: u32,
    points_removed: u32,
    points_kept: u32,
    points_missing: u32,
    points_out_of_range: u32,
    triangles_coarse: u32,
    triangles_fine: u32,
    triangles_total: u32,
    triangles_dropped_missing_vertex: u32,
    triangles_dropped_discontinuity: u32,
    seams_dropped_long: u32,
}

impl CountsReport {
    /// The counts of `run`.
    pub fn of(run: &MeshRun) -> Self {
        Self::of_frame(run.counts, run.plan.header(), run.backend)
    }

    /// The counts `c` of a frame of the plan `h` meshed by `backend`.
    pub fn of_frame(
        c: oramg_cpu_ref::FrameCounts,
        h: &oramg_core::PlanHeader,
        backend: &'static str,
    ) -> Self {
        CountsReport {
            backend,
            points_total: c.points_total,
            points_removed: c.points_removed,
            points_kept: h.points_kept(),
            points_missing: c.points_missing,
            points_out_of_range: c.points_out_of_range,
            triangles_coarse: c.triangles_coarse,
            triangles_fine: c.triangles_seam,
            triangles_total: c.triangles(),
            triangles_dropped_missing_vertex: c.triangles_dropped_missing_vertex,
            triangles_dropped_discontinuity: c.triangles_dropped_discontinuity,
            seams_dropped_long: h.seams_dropped_long(),
        }
    }
}

/// Mesh statistics; the coarse and seam quality only where the mesh tells
/// the kinds apart.
#[derive(Debug, Serialize)]
pub struct StatsReport {
    vertices: usize,
    referenced_vertices: usize,
    triangles: usize,
    edges: usize,
    boundary_edges: usize,
    nonmanifold_edges: usize,
    orientation_conflicts: usize,
    degenerate_triangles: usize,
    duplicate_triangles: usize,
    inward_triangles: usize,
    euler: i64,
    closed: bool,
    area_m2: f64,
    /// The enclosed volume, only for a closed mesh (`null` for an open
    /// one, as the text says "none": its divergence sum depends on the
    /// origin).
    volume_m3: Option<f64>,
    solid_angle_sr: f64,
    min_angle_p1_deg: f64,
    min_angle_median_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    triangles_coarse_measured: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_angle_coarse_p1_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_angle_coarse_median_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    triangles_seam_measured: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_angle_seam_p1_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    min_angle_seam_median_deg: Option<f64>,
}

impl From<&MeshStats> for StatsReport {
    fn from(s: &MeshStats) -> Self {
        StatsReport {
            vertices: s.vertices,
            referenced_vertices: s.referenced_vertices,
            triangles: s.triangles,
            edges: s.edges,
            boundary_edges: s.boundary_edges,
            nonmanifold_edges: s.nonmanifold_edges,
            orientation_conflicts: s.orientation_conflicts,
            degenerate_triangles: s.degenerate_triangles,
            duplicate_triangles: s.duplicate_triangles,
            inward_triangles: s.inward_triangles,
            euler: s.euler,
            closed: s.closed,
            area_m2: s.area_m2,
            volume_m3: s.closed.then_some(s.volume_m3),
            solid_angle_sr: s.solid_angle_sr,
            min_angle_p1_deg: s.min_angle.p1_deg,
            min_angle_median_deg: s.min_angle.median_deg,
            triangles_coarse_measured: s.min_angle_coarse.map(|q| q.triangles),
            min_angle_coarse_p1_deg: s.min_angle_coarse.map(|q| q.p1_deg),
            min_angle_coarse_median_deg: s.min_angle_coarse.map(|q| q.median_deg),
            triangles_seam_measured: s.min_angle_seam.map(|q| q.triangles),
            min_angle_seam_p1_deg: s.min_angle_seam.map(|q| q.p1_deg),
            min_angle_seam_median_deg: s.min_angle_seam.map(|q| q.median_deg),
        }
    }
}

/// The per-frame point and triangle lines of `mesh` and `demo`.
pub fn counts_lines(c: &oramg_cpu_ref::FrameCounts) -> String {
    format!(
        "points: {} total, {} removed as overlap, {} missing, {} out of range, {} vertices\n\
         triangles: {} coarse + {} fine = {}; dropped: {} missing vertex, {} depth discontinuity\n",
        c.points_total,
        c.points_removed,
        c.points_missing,
        c.points_out_of_range,
        c.vertices,
        c.triangles_coarse,
        c.triangles_seam,
        c.triangles(),
        c.triangles_dropped_missing_vertex,
        c.triangles_dropped_discontinuity
    )
}

/// Milliseconds since `t`.
pub fn ms_since(t: std::time::Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// One station of the accuracy report.
#[derive(Debug, Serialize)]
pub struct StationAccuracy {
    station_m: f64,
    model_m2: f64,
    truth_m2: f64,
    error: f64,
    chord_error_bound: f64,
    measured_fraction: f64,
    flagged: bool,
}

/// The watertight model against the simulated gallery's truth (`oramg demo
/// --watertight`).
#[derive(Debug, Serialize)]
pub struct AccuracyReport {
    section_step_m: f64,
    median_area_error: f64,
    worst_area_error: f64,
    worst_station_m: f64,
    model_volume_m3: f64,
    truth_volume_m3: f64,
    volume_error: f64,
    /// Whether the volumes are between the first and last station rather
    /// than the whole model's and visible region's.
    volume_between_stations: bool,
    /// The axis the stations are measured along.
    axis: [f64; 3],
    /// The whole excavation's volume (seen or not), where the scene has
    /// it in closed form, and the model's error against it.
    rock_volume_m3: Option<f64>,
    rock_volume_error: Option<f64>,
    /// The watertight model's estimate of the rock it leaves out behind
    /// occluders, filled holes and caps, m³.
    unseen_volume_bound_m3: f64,
    /// The trust threshold the flags below use.
    max_station_error: f64,
    /// Stations whose chord error bound exceeds it.
    flagged_stations: usize,
    /// The largest |error| over the unflagged stations, and where.
    worst_unflagged_error: f64,
    worst_unflagged_station_m: f64,
    /// Stations off by more than the threshold that are not flagged.
    missed_stations: usize,
    stations: Vec<StationAccuracy>,
}

impl AccuracyReport {
    /// The report of `a` (sections every 0.5 m along its axis), stations
    /// flagged at the default `--max-station-error`, with the closed
    /// model's `unseen_volume_bound_m3`.
    pub fn of(a: &oramg::survey::truth::Accuracy, unseen_volume_bound_m3: f64) -> Self {
        const MAX: f64 = oramg::survey::section::DEFAULT_MAX_STATION_ERROR;
        AccuracyReport {
            section_step_m: 0.5,
            median_area_error: a.median_area_error,
            worst_area_error: a.worst_area_error,
            worst_station_m: a.worst_station_m,
            model_volume_m3: a.model_volume_m3,
            truth_volume_m3: a.truth_volume_m3,
            volume_error: a.volume_error(),
            volume_between_stations: a.volume_between_stations,
            axis: a.axis,
            rock_volume_m3: a.rock_volume_m3,
            rock_volume_error: a.rock_volume_error(),
            unseen_volume_bound_m3,
            max_station_error: MAX,
            flagged_stations: a.flagged(MAX),
            worst_unflagged_error: a.worst_unflagged(MAX).1,
            worst_unflagged_station_m: a.worst_unflagged(MAX).0,
            missed_stations: a.missed(MAX),
            stations: a
                .stations
                .iter()
                .map(|s| StationAccuracy {
                    station_m: s.station_m,
                    model_m2: s.model_m2,
                    truth_m2: s.truth_m2,
                    error: s.relative(),
                    chord_error_bound: s.trust.chord_error_bound,
                    measured_fraction: s.trust.measured_fraction,
                    flagged: s.trust.is_flagged(MAX),
                })
                .collect(),
        }
    }

    /// Text lines.
    pub fn lines(&self) -> String {
        let first = self.stations.first().map_or(0.0, |s| s.station_m);
        let last = self.stations.last().map_or(0.0, |s| s.station_m);
        let axis = match self.axis {
            [x, y, z] if (x - 1.0).abs() < 1e-12 && y == 0.0 && z == 0.0 => "X".to_string(),
            [x, y, z] => format!("({x:.4}, {y:.4}, {z:.4})"),
        };
        let rock = match (self.rock_volume_m3, self.rock_volume_error) {
            (Some(r), Some(e)) => format!(
                "\nsurvey rock: the excavation holds {r:.3} m³: the model is {:+.2}% of it; \
                 the model's estimate of unseen rock is {:.3} m³ ({:.3} m³ left out in truth)",
                e * 100.0,
                self.unseen_volume_bound_m3,
                r - self.model_volume_m3
            ),
            _ => String::new(),
        };
        format!(
            "survey accuracy: sections every {} m along {axis} ({} stations, {first} m to {last} m): \
             median area error {:.2}%, worst {:+.2}% at {} m; volume{} {:.3} m³ vs true visible {:.3} m³ ({:+.2}%)\n\
             survey trust: {} station(s) flagged (chord error bound over {}%); worst unflagged {:.2}% at {} m; \
             {} station(s) off by more than {}% not flagged{rock}\n",
            self.section_step_m,
            self.stations.len(),
            self.median_area_error * 100.0,
            self.stations
                .iter()
                .find(|s| s.station_m == self.worst_station_m)
                .map_or(f64::NAN, |s| s.error * 100.0),
            self.worst_station_m,
            if self.volume_between_stations {
                format!(" between {first} m and {last} m")
            } else {
                String::new()
            },
            self.model_volume_m3,
            self.truth_volume_m3,
            self.volume_error * 100.0,
            self.flagged_stations,
            self.max_station_error * 100.0,
            self.worst_unflagged_error * 100.0,
            self.worst_unflagged_station_m,
            self.missed_stations,
            self.max_station_error * 100.0
        )
    }
}
