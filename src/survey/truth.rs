//! Ground truth for the survey deliverables on the simulated gallery: the
//! true volume and section areas of what the sensor at the origin sees,
//! and the watertight model's errors against them.
//!
//! **The region.** From the sensor at the origin, the visible region is
//! star-shaped: `R = { t·ω : 0 ≤ t < r(ω) }` with `r(ω)` the distance to
//! the true rock along direction `ω` ([`gallery::cast`]). Directions in
//! the motor base's blind cone (`−ω_z > cos(cone)`) see nothing: `r = 0`
//! there. That is the model's cap: the watertight model caps the blind
//! cone by a fan from the sensor origin, which encloses no volume and no
//! section area in those directions.
//!
//! **Volume** `= ⅓ ∫ r(ω)³ dω`. With `z = ω_z` and azimuth `φ`,
//! `dω = dz dφ`, and the blind cone is exactly `z < −cos(cone)`; the
//! integral is the midpoint rule on `n_z × n_φ` cells of
//! `[−cos(cone), 1] × [0, 2π)`, one cast per cell. `r` jumps at occluding
//! edges (the pillar, the side drift's corners), so the rule converges at
//! first order there; [`visible_volume`]'s convergence is tabulated in the
//! README (successive doublings agree to better than 1e-4 from 256 × 512
//! on).
//!
//! **Sections.** A point `p` of the plane is in `R` when `p`'s direction is
//! outside the blind cone and the segment from the sensor to `p` is free of
//! rock. The area of `R ∩ plane` is integrated in polar coordinates about
//! the foot point `c` of the sensor on the plane: along each of `n_ψ`
//! in-plane rays from `c` (midpoint rule in `ψ`), the free-space intervals
//! are found by sphere tracing the rock's distance field (entering and
//! leaving rock, refined by bisection); inside each free interval, the
//! visibility from the sensor is sampled every `step` metres and each
//! change refined by bisection to 1e-5 m. The ray contributes
//! `½ Σ (ρ_out² − ρ_in²)` over its visible intervals. A visible or hidden
//! stretch shorter than `step` between two samples can be missed; halving
//! `step` and doubling `n_ψ` changes the demo's station areas by less than
//! 1e-4 (README).

use crate::sim::gallery::{self, Scene};
use crate::survey::section::cut;

use super::vec3::{add, dot, norm, V3};

/// Resolution of the ground-truth integrals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthConfig {
    /// The scene whose truth this is.
    pub scene: Scene,
    /// The axis stations are measured along (unit); `None`: the scene's
    /// own ([`Scene::axis`]). A survey that found its axis from the model
    /// ([`crate::survey::section::Axis::principal`]) is compared along
    /// that one.
    pub axis: Option<V3>,
    /// Half-angle of the motor base's blind cone, degrees.
    pub base_cone_deg: f64,
    /// Volume: cells in `z = cos(polar angle)`.
    pub volume_z_cells: usize,
    /// Volume: cells in azimuth.
    pub volume_azimuth_cells: usize,
    /// Sections: in-plane rays about the foot point.
    pub section_rays: usize,
    /// Sections: visibility sampling step along an in-plane ray, m.
    pub section_step_m: f64,
    /// Whether the model's sections have their corners reconstructed
    /// ([`crate::survey::corners`]) before they are compared (default:
    /// yes, as `oramg section` cuts them).
    pub corners: bool,
}

impl Default for TruthConfig {
    fn default() -> Self {
        TruthConfig {
            scene: Scene::Demo,
            axis: None,
            base_cone_deg: gallery::GalleryConfig::default().base_cone_deg,
            volume_z_cells: 256,
            volume_azimuth_cells: 512,
            section_rays: 360,
            section_step_m: 0.04,
            corners: true,
        }
    }
}

/// `⅓ ∫ r(ω)³ dω` over the directions outside the blind cone, m³.
pub fn visible_volume(config: &TruthConfig) -> f64 {
    let z_lo = -config.base_cone_deg.to_radians().cos();
    let (nz, nphi) = (config.volume_z_cells, config.volume_azimuth_cells);
    let dz = (1.0 - z_lo) / nz as f64;
    let dphi = std::f64::consts::TAU / nphi as f64;
    let mut sum = 0.0;
    for i in 0..nz {
        let z = z_lo + (i as f64 + 0.5) * dz;
        let s = (1.0 - z * z).max(0.0).sqrt();
        let mut row = 0.0;
        for j in 0..nphi {
            let phi = (j as f64 + 0.5) * dphi;
            let d = [s * phi.cos(), s * phi.sin(), z];
            // The gallery is closed: every ray hits within 40 m.
            let r = config.scene.cast([0.0; 3], d).unwrap_or(0.0);
            row += r * r * r;
        }
        sum += row;
    }
    sum * dz * dphi / 3.0
}

/// Grid cell of [`rock_volume`]'s quadrature, m.
pub const ROCK_CELL_M: f64 = 0.05;

/// The volume of the whole excavation (seen or not), m³: the scene's
/// closed form ([`Scene::rock_volume_m3`]) where it has one, else (the
/// demo's rough gallery) the midpoint rule on a grid of
/// [`ROCK_CELL_M`] cubes over the scene's bounds, counting the cells whose
/// centre is in free space (its distance field, not the mesh); `None` for
/// the open drift, which has no end.
pub fn rock_volume(scene: Scene) -> Option<f64> {
    if let Some(v) = scene.rock_volume_m3() {
        return Some(v);
    }
    if scene == Scene::OpenDrift {
        return None;
    }
    if scene == Scene::LongDrift {
        return Some(crate::sim::traverse::excavation_volume_m3(ROCK_CELL_M));
    }
    let (lo, hi) = free_box(scene);
    let cells = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / ROCK_CELL_M).ceil() as usize);
    let mut free = 0u64;
    for i in 0..cells[0] {
        let x = lo[0] + (i as f64 + 0.5) * ROCK_CELL_M;
        for j in 0..cells[1] {
            let y = lo[1] + (j as f64 + 0.5) * ROCK_CELL_M;
            for k in 0..cells[2] {
                let z = lo[2] + (k as f64 + 0.5) * ROCK_CELL_M;
                free += u64::from(scene.free_space_distance([x, y, z]) > 0.0);
            }
        }
    }
    Some(free as f64 * ROCK_CELL_M.powi(3))
}

/// Whether the sensor at the origin sees the free-space point `p`: its
/// direction is outside the blind cone and no rock lies before it.
fn visible(scene: Scene, p: V3, base_cos: f64) -> bool {
    let len = norm(p);
    if len == 0.0 {
        return true;
    }
    let d = p.map(|c| c / len);
    if -d[2] > base_cos {
        return false;
    }
    // Sphere tracing towards p; a segment that comes closer to the rock
    // than 1e-4 m counts as blocked (cast's own hit threshold).
    let mut t = 0.0;
    for _ in 0..1000 {
        if t >= len {
            return true;
        }
        let s = scene.free_space_distance(add([0.0; 3], d, t));
        if s < 1e-4 {
            return false;
        }
        t += 0.7 * s;
    }
    false
}

/// Free-space intervals `[t0, t1)` along `o + t·d`, `t` in `[0, t_max]`.
pub(crate) fn free_intervals(scene: Scene, o: V3, d: V3, t_max: f64) -> Vec<(f64, f64)> {
    let at = |t: f64| scene.free_space_distance(add(o, d, t));
    let refine = |mut lo: f64, mut hi: f64, free_at_lo: bool| {
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if (at(mid) > 0.0) == free_at_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let mut out = Vec::new();
    let mut t = 0.0;
    let mut free = at(0.0) > 0.0;
    let mut start = 0.0;
    let mut guard = 0;
    while t < t_max && guard < 100_000 {
        guard += 1;
        let s = at(t);
        let step = (0.7 * s.abs()).max(1e-4);
        let next = (t + step).min(t_max);
        let next_free = at(next) > 0.0;
        if next_free != free {
            let edge = refine(t, next, free);
            if free {
                out.push((start, edge));
            } else {
                start = edge;
            }
            free = next_free;
        }
        if next >= t_max {
            break;
        }
        t = next;
    }
    if free {
        out.push((start, t_max));
    }
    out
}

/// Where the ray `o + t·d` leaves the box `[lo, hi]` (`o` inside).
fn box_exit(o: V3, d: V3, lo: V3, hi: V3) -> f64 {
    let mut t = f64::INFINITY;
    for k in 0..3 {
        if d[k] > 1e-12 {
            t = t.min((hi[k] - o[k]) / d[k]);
        } else if d[k] < -1e-12 {
            t = t.min((lo[k] - o[k]) / d[k]);
        }
    }
    t.max(0.0)
}

/// The box the scene's free space lies in (walls, drifts, roughness); the
/// open drift's up to the sensor's reach.
fn free_box(scene: Scene) -> (V3, V3) {
    match scene {
        Scene::OpenDrift => (
            [-gallery::MAX_RANGE_M, -2.5, -1.45],
            [gallery::MAX_RANGE_M, 2.5, 2.25],
        ),
        Scene::FlatGallery | Scene::Tunnel => ([-12.01, -2.01, -1.81], [12.01, 2.01, 2.21]),
        Scene::PillarRoom => ([-5.01, -4.01, -1.31], [5.01, 4.01, 1.71]),
        // The turned gallery's footprint: 24 × 4 m turned 30°.
        Scene::TurnedGallery => ([-11.5, -7.8, -1.31], [11.5, 7.8, 1.71]),
        // The arc's footprint: x within ±R sin(0.6) + 2, y from −2 to the
        // outer wall's rise at the ends.
        Scene::CurvedGallery => ([-13.5, -2.01, -1.31], [13.5, 6.5, 1.71]),
        Scene::LongDrift => crate::sim::traverse::free_box(),
        _ => ([-12.01, -2.5, -1.45], [12.01, 10.01, 2.25]),
    }
}

/// The area of the visible region cut by the plane `normal · x = offset`
/// (`normal` a unit vector), m².
pub fn visible_section_area(normal: V3, offset: f64, config: &TruthConfig) -> f64 {
    let c = normal.map(|v| v * offset);
    let (w, h) = crate::survey::section::plane_frame(normal);
    let base_cos = config.base_cone_deg.to_radians().cos();
    let n = config.section_rays;
    let dpsi = std::f64::consts::TAU / n as f64;
    let step = config.section_step_m;
    let mut area = 0.0;
    for k in 0..n {
        let psi = (k as f64 + 0.5) * dpsi;
        let e = add(w.map(|x| x * psi.cos()), h, psi.sin());
        let (lo, hi) = free_box(config.scene);
        let inside_box = (0..3).all(|a| c[a] > lo[a] && c[a] < hi[a]);
        if !inside_box {
            continue;
        }
        let t_max = box_exit(c, e, lo, hi);
        for (t0, t1) in free_intervals(config.scene, c, e, t_max) {
            // Visibility inside the free stretch: samples, then bisection.
            let seen = |t: f64| visible(config.scene, add(c, e, t), base_cos);
            let samples = (((t1 - t0) / step).ceil() as usize).max(1);
            let mut prev_t = t0 + 1e-9;
            let mut prev = seen(prev_t);
            let mut entered = if prev { Some(prev_t) } else { None };
            for j in 1..=samples {
                let t = if j == samples {
                    t1 - 1e-9
                } else {
                    t0 + (t1 - t0) * j as f64 / samples as f64
                };
                let now = seen(t);
                if now != prev {
                    let (mut lo, mut hi) = (prev_t, t);
                    while hi - lo > 1e-5 {
                        let mid = 0.5 * (lo + hi);
                        if seen(mid) == prev {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let edge = 0.5 * (lo + hi);
                    if now {
                        entered = Some(edge);
                    } else if let Some(a) = entered.take() {
                        area += 0.5 * (edge * edge - a * a) * dpsi;
                    }
                }
                prev = now;
                prev_t = t;
            }
            if let Some(a) = entered {
                area += 0.5 * (t1 * t1 - a * a) * dpsi;
            }
        }
    }
    area
}

/// One station's section area, model against truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StationError {
    /// Station, m along X.
    pub station_m: f64,
    /// The watertight model's section area, m².
    pub model_m2: f64,
    /// The true visible section area, m².
    pub truth_m2: f64,
    /// How the model's section was obtained (its measured share, chords
    /// and their error bound; see [`crate::survey::section::Section::trust`]).
    pub trust: crate::survey::section::StationTrust,
}

impl StationError {
    /// `(model − truth) / truth`.
    pub fn relative(&self) -> f64 {
        (self.model_m2 - self.truth_m2) / self.truth_m2
    }
}

/// The watertight model's accuracy on the simulated gallery.
#[derive(Clone, Debug, PartialEq)]
pub struct Accuracy {
    /// Every station's areas.
    pub stations: Vec<StationError>,
    /// Median of `|relative error|` over the stations.
    pub median_area_error: f64,
    /// Largest `|relative error|`.
    pub worst_area_error: f64,
    /// Where the largest is, m.
    pub worst_station_m: f64,
    /// The model's enclosed volume, m³.
    pub model_volume_m3: f64,
    /// The true visible volume, m³.
    pub truth_volume_m3: f64,
    /// Whether both volumes are between two stations (the open drift's
    /// first and last; the fully seen ones where a gallery end cuts the
    /// compared stations short) rather than the whole model's and region's.
    pub volume_between_stations: bool,
    /// The axis the stations were measured along (unit).
    pub axis: V3,
    /// The whole excavation's volume ([`rock_volume`]), m³: what the
    /// rock holds, seen or not.
    pub rock_volume_m3: Option<f64>,
    /// The compared stations seen all round about the sensor.
    pub fully_seen: Option<crate::survey::section::FullySeen>,
}

impl Accuracy {
    /// Stations whose trust flags them at `max_error`.
    pub fn flagged(&self, max_error: f64) -> usize {
        self.stations
            .iter()
            .filter(|s| s.trust.is_flagged(max_error))
            .count()
    }

    /// The largest `|relative error|` over the stations not flagged at
    /// `max_error`, and where (NaN where every station is flagged).
    pub fn worst_unflagged(&self, max_error: f64) -> (f64, f64) {
        self.stations
            .iter()
            .filter(|s| !s.trust.is_flagged(max_error))
            .map(|s| (s.station_m, s.relative().abs()))
            .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a })
    }

    /// Stations off by more than `max_error` that their trust does not
    /// flag: what the bound missed.
    pub fn missed(&self, max_error: f64) -> usize {
        self.stations
            .iter()
            .filter(|s| s.relative().abs() > max_error && !s.trust.is_flagged(max_error))
            .count()
    }

    /// `(model − truth) / truth` of the volume.
    pub fn volume_error(&self) -> f64 {
        (self.model_volume_m3 - self.truth_volume_m3) / self.truth_volume_m3
    }

    /// The model's volume against the rock's (relative), where the scene
    /// has a rock volume and the volumes are the whole model's.
    pub fn rock_volume_error(&self) -> Option<f64> {
        let rock = self
            .rock_volume_m3
            .filter(|_| !self.volume_between_stations)?;
        Some((self.model_volume_m3 - rock) / rock)
    }
}

/// How far along X from the sensor the open drift's figures are compared,
/// m: where a 16-beam station sees the drift well (docs/survey.md gives
/// the stations beyond).
pub const OPEN_DRIFT_REACH_M: f64 = 12.0;

/// The stations compared, every `step` metres along X: the demo's (and
/// the other closed scenes') between the end walls at ±12 m, which are left
/// out (a plane on a wall parallel to it has no well-defined section); the
/// open drift's within [`OPEN_DRIFT_REACH_M`].
pub fn stations_of(scene: Scene, step: f64) -> Vec<f64> {
    let reach = match scene {
        Scene::OpenDrift => OPEN_DRIFT_REACH_M,
        Scene::PillarRoom => 4.75,
        _ => 11.75,
    };
    let n = (reach / step + 1e-9).floor() as i64;
    (-n..=n).map(|k| k as f64 * step).collect()
}

/// Compares a closed model of the scene (in its world frame) with the
/// truth at [`stations_of`]`(scene, step)`; `synthetic[t]` (if given)
/// says triangle `t` was added by closing, `gallery_end[t]` that it spans
/// a gallery end, for each station's trust. The volume is the whole
/// model's against the visible region's for the demo gallery; for the
/// open drift, whose visible region runs on out of reach, and wherever
/// the stations fully seen stop short of the compared ones at a gallery
/// end, the model's between the first and last stations (fully seen)
/// against the truth's sections integrated between them (the trapezoid
/// rule over the stations).
pub fn accuracy(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    synthetic: Option<&[bool]>,
    gallery_end: Option<&[bool]>,
    step: f64,
    config: &TruthConfig,
) -> Result<Accuracy, crate::survey::section::SectionError> {
    let closed_volume = crate::survey::volume::enclosed_volume(vertices, triangles)?;
    let x = config.axis.unwrap_or(config.scene.axis());
    // A curved gallery's stations run along its centreline (arc length
    // from its first point, at −half the arc): the plane at station s is
    // the centreline's at s + half.
    let centreline = match (config.axis, config.scene.centreline()) {
        (None, Some(points)) => Some(crate::survey::section::Axis::centreline(&points)?),
        _ => None,
    };
    let plane = |s: f64| match &centreline {
        Some(axis) => axis.plane_at(s + gallery::CURVED_GALLERY_HALF_ARC_M),
        None => (x, x.map(|c| c * s)),
    };
    let mut out = Vec::new();
    let at = stations_of(config.scene, step);
    let normals = crate::survey::section::vertex_normals(vertices, triangles);
    let mut cuts = Vec::with_capacity(at.len());
    let walls = config
        .corners
        .then(|| crate::survey::corners::wall_normals(vertices, triangles, &normals));
    for &s in &at {
        let (normal, point) = plane(s);
        let mut model = cut(vertices, triangles, normal, point, s)?;
        let chords_m2 = model.area_m2();
        if let Some(walls) = &walls {
            model =
                crate::survey::corners::reconstruct(&model, vertices, triangles, &normals, walls);
        }
        let mut trust = model.trust_with(vertices, triangles, synthetic, gallery_end, &normals);
        trust.corners_m2 = model.area_m2() - chords_m2;
        out.push(StationError {
            station_m: s,
            model_m2: model.area_m2(),
            truth_m2: visible_section_area(normal, dot(normal, point), config),
            trust,
        });
        cuts.push(model);
    }
    let trust: Vec<_> = out.iter().map(|e| e.trust).collect();
    let fully_seen = crate::survey::section::fully_seen(&cuts, &trust, [0.0; 3]);
    let mut errors: Vec<f64> = out.iter().map(|e| e.relative().abs()).collect();
    errors.sort_by(f64::total_cmp);
    let median = errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN);
    let (worst_station_m, worst) = out
        .iter()
        .map(|e| (e.station_m, e.relative().abs()))
        .fold((f64::NAN, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let stretch = match fully_seen {
        Some(f) if f.is_bounded() => Some((f.first, f.last)),
        _ if config.scene == Scene::OpenDrift && !at.is_empty() => Some((0, at.len() - 1)),
        _ => None,
    };
    let volume_between_stations = stretch.is_some();
    let (model_volume_m3, truth_volume_m3) = match stretch {
        Some((first, last)) => {
            let ends = [cuts[first].beyond(false), cuts[last].beyond(true)];
            let model = crate::survey::volume::volume_within(vertices, triangles, &ends)?;
            let truth: f64 = out[first..=last]
                .windows(2)
                .map(|w| 0.5 * (w[0].truth_m2 + w[1].truth_m2) * (w[1].station_m - w[0].station_m))
                .sum();
            (model, truth)
        }
        None => (closed_volume, visible_volume(config)),
    };
    Ok(Accuracy {
        stations: out,
        median_area_error: median,
        worst_area_error: worst,
        worst_station_m,
        model_volume_m3,
        truth_volume_m3,
        volume_between_stations,
        axis: plane(0.0).0,
        rock_volume_m3: rock_volume(config.scene),
        fully_seen,
    })
}
