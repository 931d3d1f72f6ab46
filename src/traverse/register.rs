//! Registration of one station's scan onto another's: point-to-plane ICP.
//!
//! **Target.** The fixed station's mesh vertices with their normals (the
//! area-weighted sum of the triangles at each vertex), in a k-d tree
//! (`kiddo`).
//!
//! **Source.** The moving station's vertices thinned to one per cube of
//! [`RegisterConfig::sample_m`] (the first met, so the same scan gives the
//! same sample).
//!
//! **Iteration.** Each source point, moved by the current pose, is paired
//! with its nearest target vertex within [`RegisterConfig::start_distance_m`];
//! the residual is the distance to the target's tangent plane there,
//! `n · (T p − q)`, and the pair is kept where it is within the pairing
//! distance (shrinking from the start distance to
//! [`RegisterConfig::final_distance_m`]). A small rotation `ω` about
//! the sample's centroid and a translation `τ` are solved from the normal
//! equations `H δ = −g` (Gauss–Newton, `nalgebra`), the rotation part
//! scaled by the sample's radius `L` so that both parts are in metres.
//!
//! **Degeneracy.** `H / pairs` (scaled) is the information per pair: its
//! eigenvalues say how well each direction of motion is fixed by the
//! surface. A direction whose eigenvalue is below
//! [`RegisterConfig::degenerate_ratio`] of the largest is *degenerate* — a
//! straight tunnel without features does not fix the translation along its
//! axis (nor, if it is round, the rotation about it) — and the update is
//! solved in the other directions only, so along a degenerate one the pose
//! stays where the initial guess put it (the surveyor's spacing, a
//! total-station position). The result names those directions.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{
    Isometry3, Matrix6, Point3, SymmetricEigen, Translation3, UnitQuaternion, Vector3, Vector6,
};

/// How a registration runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegisterConfig {
    /// Iterations at most.
    pub max_iterations: usize,
    /// Nearest-vertex reach and pairing distance of the first iteration,
    /// m (the initial guess's error it can take up).
    pub start_distance_m: f64,
    /// Pairing distance (from the tangent plane) it shrinks to, m.
    pub final_distance_m: f64,
    /// Source thinning: one point per cube of this side, m.
    pub sample_m: f64,
    /// Converged when an update moves the sample by less than this, m.
    pub tolerance_m: f64,
    /// A direction whose information is below this share of the largest
    /// is degenerate.
    pub degenerate_ratio: f64,
    /// Along a degenerate translation, how far either way the surface's
    /// texture is searched for a fit ([`axial_search`]), m (0: not
    /// searched; the guess holds).
    pub axial_search_m: f64,
    /// The search's step, m.
    pub axial_step_m: f64,
    /// A fit found by the search must score better than every offset
    /// more than [`AXIAL_APART_M`] from it by this share of its own score
    /// (else the texture does not single it out and the guess holds).
    pub axial_contrast: f64,
    /// Once the texture fixed a degenerate translation, the weaker
    /// directions are solved down to this share of the largest
    /// information.
    pub texture_ratio: f64,
}

/// Short registrations of [`axial_search`] that settled this far from
/// the best one compete with it, m (nearer ones are the same fit, less
/// well placed).
pub const AXIAL_APART_M: f64 = 0.4;

impl Default for RegisterConfig {
    fn default() -> Self {
        RegisterConfig {
            max_iterations: 60,
            start_distance_m: 1.0,
            final_distance_m: 0.05,
            sample_m: 0.15,
            tolerance_m: 1e-4,
            degenerate_ratio: 0.01,
            axial_search_m: 3.0,
            axial_step_m: 0.25,
            axial_contrast: 0.25,
            texture_ratio: 1e-4,
        }
    }
}

/// Why a registration could not run.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum RegisterError {
    /// Too few target vertices with a normal, or source points.
    #[error(
        "too few points to register: {moving} source and {target} target (at least {min} each)"
    )]
    TooFewPoints {
        /// Source points after thinning.
        moving: usize,
        /// Target vertices with a normal.
        target: usize,
        /// The least either needs.
        min: usize,
    },
    /// Fewer pairs than unknowns within the pairing distance: the initial
    /// guess is too far off, or the scans do not overlap.
    #[error(
        "only {pairs} source point(s) lie within {distance_m} m of the target at iteration {iteration}: \
         the initial guess is too far off or the stations do not overlap"
    )]
    NoOverlap {
        /// Pairs found.
        pairs: usize,
        /// The pairing distance then, m.
        distance_m: f64,
        /// The iteration.
        iteration: usize,
    },
    /// A configuration value is not a positive finite number.
    #[error("registration setting {0} must be a positive finite number")]
    BadConfig(&'static str),
}

/// The fixed station: vertices with normals, and their k-d tree.
pub struct Target {
    points: Vec<[f64; 3]>,
    normals: Vec<Vector3<f64>>,
    tree: ImmutableKdTree<f64, 3>,
}

impl Target {
    /// From a station's mesh: each vertex with the area-weighted normal of
    /// its triangles (vertices no triangle uses are left out).
    pub fn from_mesh(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Target {
        let mut sum = vec![Vector3::zeros(); vertices.len()];
        let at = |i: u32| {
            vertices
                .get(i as usize)
                .map(|v| Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
        };
        for t in triangles {
            let (Some(a), Some(b), Some(c)) = (at(t[0]), at(t[1]), at(t[2])) else {
                continue;
            };
            let n = (b - a).cross(&(c - a));
            for &i in t {
                sum[i as usize] += n;
            }
        }
        let mut points = Vec::new();
        let mut normals = Vec::new();
        for (v, n) in vertices.iter().zip(&sum) {
            let length = n.norm();
            if length > 0.0 && length.is_finite() {
                points.push(v.map(f64::from));
                normals.push(n / length);
            }
        }
        Target::from_points(points, normals)
    }

    /// From points and their unit normals.
    pub fn from_points(points: Vec<[f64; 3]>, normals: Vec<Vector3<f64>>) -> Target {
        let tree = ImmutableKdTree::new_from_slice(&points);
        Target {
            points,
            normals,
            tree,
        }
    }

    /// Vertices held.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// The points of `vertices` thinned to one per cube of side `spacing_m`
/// (the first met in each), in f64.
pub fn thin(vertices: &[[f32; 3]], spacing_m: f64) -> Vec<[f64; 3]> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for v in vertices {
        let p = v.map(f64::from);
        if p.iter().any(|c| !c.is_finite()) {
            continue;
        }
        let cell = p.map(|c| (c / spacing_m).floor() as i64);
        if seen.insert(cell) {
            out.push(p);
        }
    }
    out
}

/// A registration's outcome: the source station's pose in the target's
/// frame and how well it is known.
#[derive(Clone, Debug, PartialEq)]
pub struct Registration {
    /// Source frame → target frame.
    pub pose: Isometry3<f64>,
    /// RMS point-to-plane residual of the last pairs, m.
    pub rmse_m: f64,
    /// Pairs in the last iteration.
    pub pairs: usize,
    /// Iterations run.
    pub iterations: usize,
    /// Whether the updates fell below the tolerance at the final pairing
    /// distance.
    pub converged: bool,
    /// The information per pair along each eigen-direction, ascending
    /// (rotation scaled by the sample's radius: both in m⁻²·m²).
    pub information: [f64; 6],
    /// The degenerate directions (unit 6-vectors: rotation ×
    /// radius, then translation; see the module documentation), held at
    /// the initial guess.
    pub degenerate: Vec<[f64; 6]>,
    /// The sample's radius the rotation was scaled by, m.
    pub radius_m: f64,
    /// Standard deviations of the well-fixed part: rotation about x, y, z
    /// (degrees) and translation along x, y, z (m), from the residuals'
    /// variance and the normal equations (0 along a degenerate direction:
    /// not estimated).
    pub sigma: [f64; 6],
    /// Where the search along the gallery ([`axial_search`]) moved the
    /// first pass's pose — the first pass left a direction degenerate, or
    /// settled elsewhere than the best fit — the search (the offset taken,
    /// m, and the contrast); after a degenerate first pass the weaker
    /// directions were solved too (down to
    /// [`RegisterConfig::texture_ratio`]). `None` where the first pass
    /// stood, or the texture singled out no offset (the guess holds).
    pub texture: Option<AxialFit>,
    /// Where the search along the gallery found no offset singled out —
    /// its cost flat within the contrast, or lowest at the search's limit
    /// (never a fit) — the slide's direction (unit, target frame): the
    /// surface does not fix the pose along it, the guess (the spacing, a
    /// position) holds there and the pair is degenerate along it
    /// ([`Registration::is_degenerate`]), whatever the information's
    /// eigenvalues say.
    pub slide_flat: Option<[f64; 3]>,
    /// Where the search along the gallery took a fit but another basin
    /// scored within [`AXIAL_SURE_CONTRAST`] of it: the slide's direction
    /// (unit, target frame) and the σ along it, m — the farthest such
    /// rival's distance from the fit (the surface cannot tell them apart
    /// surely: the pair is uncertain along the slide by that much).
    pub slide_ambiguity: Option<([f64; 3], f64)>,
    /// The information of the last pairs about the pose's right
    /// perturbation `pose · (R(ω), τ)` in the source frame (`ω` then
    /// `τ`), per m² of residual variance: `Σ jⱼ jⱼᵀ / σ²`, the pose graph's
    /// weight for this pair (not scaled by any effective number of
    /// independent pairs).
    pub information_matrix: Matrix6<f64>,
}

/// What [`axial_search`] found along a degenerate translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxialFit {
    /// The offset taken along the slide, m.
    pub offset_m: f64,
    /// How much worse the best competing offset scored, as a share of the
    /// best score.
    pub contrast: f64,
    /// The farthest competing basin scoring within
    /// [`AXIAL_SURE_CONTRAST`] of the best: its distance from the fit, m
    /// (0 where none does).
    pub ambiguity_m: f64,
}

/// A fit along the slide is sure where every other basin scores worse by
/// this share of the best score; one within it leaves the slide uncertain
/// by its distance ([`Registration::slide_ambiguity`]). Set on the
/// family's tuning seeds (seed 10: a rough arch with a pillar, whose
/// wrong basin 0.65 m on scored 0.32 better than the truth's; the sure
/// fits of the tuning seeds and the long drift score well above 1).
pub const AXIAL_SURE_CONTRAST: f64 = 1.0;

/// A registration's residuals are correlated over the surface (the same
/// rock seen by neighbouring points), so its normal equations' σ is this
/// many times too small: the pair's σ is [`Registration::sigma`] times it.
/// Set on the family's tuning seeds ([`crate::sim::family::TUNING_SEEDS`]:
/// a weakly fixed pair 6.4 cm off at a normal-equation σ of 2.05 mm, where
/// 10 — the pose graph's `TraverseConfig::information_share` of 0.01 —
/// would not have covered it at 3σ).
pub const CORRELATED_SIGMA_FACTOR: f64 = 15.0;

/// A pair whose σ along some translation ([`Registration::translation_sigma_m`])
/// exceeds this cannot promise the 2 cm goal at 3σ: it is *uncertain*
/// ([`Registration::is_uncertain`]), m.
pub const UNCERTAIN_SIGMA_M: f64 = 0.02 / 3.0;

/// A pair whose σ about some axis ([`Registration::rotation_sigma_deg`])
/// exceeds this cannot promise the 0.1° goal at 3σ, degrees.
pub const UNCERTAIN_SIGMA_DEG: f64 = 0.1 / 3.0;

impl Registration {
    /// The pair's largest σ along a translation, m: the normal
    /// equations' ([`Registration::sigma`]) times
    /// [`CORRELATED_SIGMA_FACTOR`], or the slide's ambiguity
    /// ([`Registration::slide_ambiguity`]) where larger (a degenerate
    /// direction's is the guess's, which the pose graph carries).
    pub fn translation_sigma_m(&self) -> f64 {
        let surface =
            self.sigma[3..].iter().fold(0.0, |m: f64, s| m.max(*s)) * CORRELATED_SIGMA_FACTOR;
        surface.max(self.slide_ambiguity.map_or(0.0, |(_, s)| s))
    }

    /// The pair's largest σ about an axis, degrees: the normal equations'
    /// times [`CORRELATED_SIGMA_FACTOR`].
    pub fn rotation_sigma_deg(&self) -> f64 {
        self.sigma[..3].iter().fold(0.0, |m: f64, s| m.max(*s)) * CORRELATED_SIGMA_FACTOR
    }

    /// Whether the pair cannot promise its pose: degenerate
    /// ([`Registration::is_degenerate`]), its translation σ above
    /// [`UNCERTAIN_SIGMA_M`] (walls that fix the slide only weakly: a
    /// smooth bend, a smooth gallery's faint texture) or its rotation σ
    /// above [`UNCERTAIN_SIGMA_DEG`] (a round tunnel's roll, fixed only by
    /// its roughness).
    pub fn is_uncertain(&self) -> bool {
        self.is_degenerate()
            || self.translation_sigma_m() > UNCERTAIN_SIGMA_M
            || self.rotation_sigma_deg() > UNCERTAIN_SIGMA_DEG
    }

    /// Whether some direction of motion was not fixed by the geometry
    /// (an eigen-direction below the ratio, or a flat slide:
    /// [`Registration::slide_flat`]).
    pub fn is_degenerate(&self) -> bool {
        !self.degenerate.is_empty() || self.slide_flat.is_some()
    }

    /// Whether a degenerate direction (or a flat slide) runs mostly along
    /// the translation `axis` (unit): the traverse's spacing must fix it.
    pub fn is_degenerate_along(&self, axis: [f64; 3]) -> bool {
        let flat = self
            .slide_flat
            .is_some_and(|d| (d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2]).abs() > 0.7);
        flat || self.degenerate.iter().any(|d| {
            let along = d[3] * axis[0] + d[4] * axis[1] + d[5] * axis[2];
            along.abs() > 0.7
        })
    }
}

/// Registers the `source` points (a station's, in its own frame) onto
/// `target` from `initial` (source → target), see the module
/// documentation; a translation left degenerate is searched for the
/// surface's texture straight along it ([`axial_search`]).
pub fn register(
    source: &[[f64; 3]],
    target: &Target,
    initial: &Isometry3<f64>,
    config: &RegisterConfig,
) -> Result<Registration, RegisterError> {
    register_sliding(source, target, initial, config, None)
}

/// A slide along a gallery: the motion (in the target's frame) that
/// carries a pose `offset` metres on along it (straight along a direction,
/// or along a traced centreline round a bend).
pub type Slide<'a> = &'a dyn Fn(f64) -> Isometry3<f64>;

/// [`register`] with the search along `slide` (a bend's slide turns as
/// it goes), run after every first pass: where it finds a better fit
/// elsewhere along the gallery, or the first pass left a direction
/// degenerate, the registration runs again from the fit it found (the
/// weaker directions solved too where the first pass was degenerate).
/// `None`: searched straight along a degenerate translation, if one is.
pub fn register_sliding(
    source: &[[f64; 3]],
    target: &Target,
    initial: &Isometry3<f64>,
    config: &RegisterConfig,
    slide: Option<Slide<'_>>,
) -> Result<Registration, RegisterError> {
    for (name, v) in [
        ("start_distance_m", config.start_distance_m),
        ("final_distance_m", config.final_distance_m),
        ("sample_m", config.sample_m),
        ("tolerance_m", config.tolerance_m),
        ("degenerate_ratio", config.degenerate_ratio),
        ("axial_step_m", config.axial_step_m),
        ("axial_contrast", config.axial_contrast),
        ("texture_ratio", config.texture_ratio),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(RegisterError::BadConfig(name));
        }
    }
    if !(config.axial_search_m.is_finite() && config.axial_search_m >= 0.0) {
        return Err(RegisterError::BadConfig("axial_search_m"));
    }
    if source.len() < MIN_POINTS || target.len() < MIN_POINTS {
        return Err(RegisterError::TooFewPoints {
            moving: source.len(),
            target: target.len(),
            min: MIN_POINTS,
        });
    }
    let first = iterate(source, target, initial, config, config.degenerate_ratio)?;
    if config.axial_search_m <= 0.0 {
        return Ok(first);
    }
    // Along a gallery the walls may leave the slide nearly free: with a
    // slide given, it is always searched (a bend can pull a first pass
    // metres off without any direction falling below the ratio); without
    // one, straight along a degenerate translation.
    let straight;
    let slide: Slide<'_> = match (slide, degenerate_translation(&first)) {
        (Some(s), _) => s,
        (None, Some(axis)) => {
            straight = move |offset: f64| {
                Isometry3::translation(axis[0] * offset, axis[1] * offset, axis[2] * offset)
            };
            &straight
        }
        (None, None) => return Ok(first),
    };
    let (fit, shifted) = match axial_search(source, target, &first.pose, slide, config) {
        SlideSearch::Fit(fit, shifted) => (fit, shifted),
        SlideSearch::NotSearched => return Ok(first),
        SlideSearch::Flat | SlideSearch::AtLimit => {
            // Nothing along the slide singles out a place: the guess holds
            // along it (the first pass's drift along it taken back) and the
            // pair says it is degenerate there.
            let d = slide(1.0).translation.vector - slide(0.0).translation.vector;
            if d.norm() < 1e-9 {
                return Ok(first);
            }
            let d = d.normalize();
            let mut held = first;
            let drift = held.pose.translation.vector - initial.translation.vector;
            held.pose.translation.vector -= d * drift.dot(&d);
            held.slide_flat = Some([d.x, d.y, d.z]);
            return Ok(held);
        }
    };
    let along = slide(1.0).translation.vector - slide(0.0).translation.vector;
    let ambiguity = (fit.ambiguity_m > 0.0 && along.norm() > 1e-9).then(|| {
        let d = along.normalize();
        ([d.x, d.y, d.z], fit.ambiguity_m)
    });
    let moved = (shifted.translation.vector - first.pose.translation.vector).norm();
    if first.degenerate.is_empty() && moved <= AXIAL_APART_M {
        // The first pass was already at the best fit.
        let mut first = first;
        first.slide_ambiguity = ambiguity;
        return Ok(first);
    }
    let ratio = if first.degenerate.is_empty() {
        config.degenerate_ratio
    } else {
        config.texture_ratio
    };
    let mut second = iterate(source, target, &shifted, config, ratio)?;
    second.texture = Some(fit);
    second.slide_ambiguity = ambiguity;
    Ok(second)
}

/// Least source points (and pairs) a registration needs.
const MIN_POINTS: usize = 12;

/// The translation part of a degenerate direction that runs mostly along
/// a translation (unit, the target's frame).
fn degenerate_translation(r: &Registration) -> Option<[f64; 3]> {
    r.degenerate.iter().find_map(|d| {
        let t = Vector3::new(d[3], d[4], d[5]);
        (t.norm() > 0.7).then(|| {
            let u = t.normalize();
            [u.x, u.y, u.z]
        })
    })
}

/// What [`axial_search`] found along the slide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SlideSearch {
    /// One offset scores better than every other basin by the contrast:
    /// the fit and the pose its short registration reached.
    Fit(AxialFit, Isometry3<f64>),
    /// No offset is singled out: the cost is flat along the slide within
    /// the contrast (a featureless gallery).
    Flat,
    /// The cost is lowest at the search's first or last offset: the fit,
    /// if any, lies beyond it — never taken as one.
    AtLimit,
    /// Not searched (no step fits the search, or too few points).
    NotSearched,
}

/// Where a station sees rock, direction by direction: the nearest range
/// among its points in each cell of 1° of azimuth by 1° of elevation
/// about its own origin (its sensor). A point of another station nearer
/// than that (by a margin) lies in space this station saw through — the
/// two cannot both be right there.
struct SeenRanges {
    nearest: Vec<f32>,
}

/// Cells of [`SeenRanges`] per degree, and their counts.
const SEEN_AZIMUTH_CELLS: usize = 360;
const SEEN_ELEVATION_CELLS: usize = 180;

impl SeenRanges {
    fn cell(p: &[f64; 3]) -> Option<(usize, f64)> {
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if !(r.is_finite() && r > 0.5) {
            return None;
        }
        let az = p[1].atan2(p[0]).to_degrees() + 180.0;
        let el = (p[2] / r).clamp(-1.0, 1.0).asin().to_degrees() + 90.0;
        let a = (az.floor() as usize).min(SEEN_AZIMUTH_CELLS - 1);
        let e = (el.floor() as usize).min(SEEN_ELEVATION_CELLS - 1);
        Some((e * SEEN_AZIMUTH_CELLS + a, r))
    }

    fn new<'a>(points: impl Iterator<Item = &'a [f64; 3]>) -> SeenRanges {
        let mut nearest = vec![f32::INFINITY; SEEN_AZIMUTH_CELLS * SEEN_ELEVATION_CELLS];
        for p in points {
            if let Some((c, r)) = Self::cell(p) {
                nearest[c] = nearest[c].min(r as f32);
            }
        }
        SeenRanges { nearest }
    }

    /// Whether `p` (in this station's frame) lies in front of everything
    /// this station saw in its direction, by more than 0.3 m + 5 % of its
    /// range.
    fn sees_through(&self, p: &[f64; 3]) -> bool {
        Self::cell(p).is_some_and(|(c, r)| {
            let seen = f64::from(self.nearest[c]);
            seen.is_finite() && r < seen - (0.3 + 0.05 * r)
        })
    }
}

/// The surface's texture searched along the gallery: from `pose` moved by
/// `slide` at offsets every [`RegisterConfig::axial_step_m`] within
/// ±[`RegisterConfig::axial_search_m`], a short registration of every
/// fourth source point (at most [`SEARCH_ITERATIONS`], pairing from 0.5 m
/// down to 0.1 m, the degenerate direction held) settles the other
/// directions, and each offset is scored by a cost no size of overlap
/// biases: the **mean** over the points that tell something — a sample
/// point within 0.25 m of a target vertex (its truncated squared
/// point-to-plane residual, at most the final pairing distance squared),
/// or a point either station saw through (a sample point in front of the
/// rock the target station saw in its direction, or a target vertex in
/// front of the rock the moving station saw: charged the cap). A point
/// neither station's view says anything about is not counted, so sliding
/// towards the fixed station (more points over its mesh) does not lower
/// the cost; an end wall or a niche met at the wrong place is seen
/// through and raises it. The scan's quality falls with range, so even a
/// wall that fixes nothing scores better nearer the stations: the cost's
/// ramp along the slide (its Theil–Sen slope) is taken off before the
/// basins are compared. The best offset is taken where every other
/// basin — an offset scoring no worse than its neighbours, whose
/// registration settled more than [`AXIAL_APART_M`] from the best one's —
/// scores worse by [`RegisterConfig::axial_contrast`] of its score; a
/// cost lowest at the search's limit is [`SlideSearch::AtLimit`], one
/// without such a basin [`SlideSearch::Flat`].
pub fn axial_search(
    source: &[[f64; 3]],
    target: &Target,
    pose: &Isometry3<f64>,
    slide: Slide<'_>,
    config: &RegisterConfig,
) -> SlideSearch {
    let cap = config.final_distance_m * config.final_distance_m;
    let reach = 0.25 * 0.25;
    let sample: Vec<[f64; 3]> = source.iter().step_by(4).copied().collect();
    if sample.len() < MIN_POINTS {
        return SlideSearch::NotSearched;
    }
    let short = RegisterConfig {
        max_iterations: SEARCH_ITERATIONS,
        start_distance_m: 0.5,
        final_distance_m: 0.1,
        ..*config
    };
    let target_seen = SeenRanges::new(target.points.iter());
    let source_seen = SeenRanges::new(source.iter());
    let target_sample: Vec<[f64; 3]> = target
        .points
        .iter()
        .step_by((target.points.len() / sample.len().max(1)).max(1))
        .copied()
        .collect();
    let score = |at: &Isometry3<f64>| -> f64 {
        let (mut sum, mut counted) = (0.0, 0usize);
        for p in &sample {
            let x = at * Point3::from(*p);
            let nearest = target
                .tree
                .nearest_one::<SquaredEuclidean>(&[x.x, x.y, x.z]);
            if nearest.distance <= reach {
                let k = nearest.item as usize;
                let r = target.normals[k].dot(&(x.coords - Vector3::from(target.points[k])));
                sum += (r * r).min(cap);
                counted += 1;
            } else if target_seen.sees_through(&[x.x, x.y, x.z]) {
                sum += cap;
                counted += 1;
            }
        }
        let back = at.inverse();
        for q in &target_sample {
            let y = back * Point3::from(*q);
            if source_seen.sees_through(&[y.x, y.y, y.z]) {
                sum += cap;
                counted += 1;
            }
        }
        if counted < MIN_POINTS {
            f64::INFINITY
        } else {
            sum / counted as f64
        }
    };
    let steps = (config.axial_search_m / config.axial_step_m).floor() as i64;
    if steps < 1 {
        return SlideSearch::NotSearched;
    }
    let tried: Vec<(f64, f64, Isometry3<f64>)> = (-steps..=steps)
        .map(|k| {
            let offset = k as f64 * config.axial_step_m;
            let start = slide(offset) * pose;
            let settled = iterate(&sample, target, &start, &short, config.degenerate_ratio)
                .map(|r| r.pose)
                .unwrap_or(start);
            (offset, score(&settled), settled)
        })
        .collect();
    if !tried.iter().any(|t| t.1.is_finite()) {
        return SlideSearch::Flat;
    }
    // The scan's quality falls with range: sliding towards either station
    // brings the overlap nearer both, and on a wall that fixes nothing
    // the cost still ramps along the slide. The ramp (Theil–Sen: the
    // median of the pairwise slopes, which a basin a few offsets wide
    // does not move) is taken off; a fit is a basin below it.
    let mut slopes: Vec<f64> = Vec::with_capacity(tried.len() * tried.len() / 2);
    for (i, a) in tried.iter().enumerate() {
        for b in tried[i + 1..]
            .iter()
            .filter(|b| b.1.is_finite() && a.1.is_finite())
        {
            slopes.push((b.1 - a.1) / (b.0 - a.0));
        }
    }
    slopes.sort_by(f64::total_cmp);
    let ramp = slopes.get(slopes.len() / 2).copied().unwrap_or(0.0);
    let raw_low = tried.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
    let tried: Vec<(f64, f64, Isometry3<f64>)> = tried
        .into_iter()
        .map(|(offset, score, at)| (offset, score - ramp * offset, at))
        .collect();
    let Some((index, &(best, low, at))) = tried
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
    else {
        return SlideSearch::NotSearched;
    };
    if index == 0 || index + 1 == tried.len() {
        return SlideSearch::AtLimit;
    }
    // The rivals are the other basins: offsets scoring no worse than their
    // neighbours whose short registrations settled elsewhere (two starts
    // may settle at the same pose where the surface pulls them, and a
    // start beside the best one that settled part-way is not a rival).
    let local_minimum = |i: usize| {
        let s = tried[i].1;
        (i == 0 || s <= tried[i - 1].1) && (i + 1 == tried.len() || s <= tried[i + 1].1)
    };
    let rivals: Vec<(f64, f64)> = (0..tried.len())
        .filter(|&i| local_minimum(i))
        .map(|i| {
            let apart = (tried[i].2.translation.vector - at.translation.vector).norm();
            (tried[i].1, apart)
        })
        .filter(|&(_, apart)| apart > AXIAL_APART_M)
        .collect();
    let rival = rivals.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
    let ambiguity_m = rivals
        .iter()
        .filter(|r| raw_low > 0.0 && (r.0 - low) / raw_low < AXIAL_SURE_CONTRAST)
        .map(|r| r.1)
        .fold(0.0, f64::max);
    // The contrast is the rival's excess over the best, detrended, as a
    // share of the lowest score itself (the ramp's offsets are not a
    // scale).
    let contrast = if raw_low > 0.0 {
        (rival - low) / raw_low
    } else {
        f64::INFINITY
    };
    if contrast >= config.axial_contrast {
        SlideSearch::Fit(
            AxialFit {
                offset_m: best,
                contrast,
                ambiguity_m,
            },
            at,
        )
    } else {
        SlideSearch::Flat
    }
}

/// Iterations of each of [`axial_search`]'s short registrations.
pub const SEARCH_ITERATIONS: usize = 12;

/// Gauss–Newton iterations from `initial`, directions below `ratio` of the
/// largest information held (see the module documentation).
fn iterate(
    source: &[[f64; 3]],
    target: &Target,
    initial: &Isometry3<f64>,
    config: &RegisterConfig,
    ratio: f64,
) -> Result<Registration, RegisterError> {
    let centroid = source
        .iter()
        .fold(Vector3::zeros(), |s, p| s + Vector3::from(*p))
        / source.len() as f64;
    let radius = (source
        .iter()
        .map(|p| (Vector3::from(*p) - centroid).norm_squared())
        .sum::<f64>()
        / source.len() as f64)
        .sqrt()
        .max(1e-3);
    let scale = Vector6::new(1.0 / radius, 1.0 / radius, 1.0 / radius, 1.0, 1.0, 1.0);
    let mut pose = *initial;
    let mut distance = config.start_distance_m.max(config.final_distance_m);
    let mut out = Registration {
        pose,
        rmse_m: f64::NAN,
        pairs: 0,
        iterations: 0,
        converged: false,
        information: [0.0; 6],
        degenerate: Vec::new(),
        radius_m: radius,
        sigma: [0.0; 6],
        texture: None,
        slide_flat: None,
        slide_ambiguity: None,
        information_matrix: Matrix6::zeros(),
    };
    for iteration in 0..config.max_iterations {
        let c = pose * Point3::from(centroid);
        let mut h = Matrix6::<f64>::zeros();
        let mut g = Vector6::<f64>::zeros();
        // The same pairs' Jacobian for a right perturbation in the source
        // frame (the pose graph's parameters): `[p × Rᵀn, Rᵀn]`.
        let mut right = Matrix6::<f64>::zeros();
        let (mut pairs, mut squares) = (0usize, 0.0);
        // Paired with the nearest vertex within the start distance (the
        // samples of a far wall lie decimetres apart), kept where the
        // point lies within the current distance of its tangent plane.
        let reach = config.start_distance_m * config.start_distance_m;
        for p in source {
            let x = pose * Point3::from(*p);
            let nearest = target
                .tree
                .nearest_one::<SquaredEuclidean>(&[x.x, x.y, x.z]);
            if nearest.distance > reach {
                continue;
            }
            let k = nearest.item as usize;
            let q = Vector3::from(target.points[k]);
            let n = target.normals[k];
            let r = n.dot(&(x.coords - q));
            if r.abs() > distance {
                continue;
            }
            let arm = (x - c).cross(&n);
            let j = Vector6::new(arm.x, arm.y, arm.z, n.x, n.y, n.z).component_mul(&scale);
            h += j * j.transpose();
            g += j * r;
            let m = pose.rotation.inverse() * n;
            let lever = Vector3::from(*p).cross(&m);
            let jr = Vector6::new(lever.x, lever.y, lever.z, m.x, m.y, m.z);
            right += jr * jr.transpose();
            pairs += 1;
            squares += r * r;
        }
        if pairs < MIN_POINTS {
            return Err(RegisterError::NoOverlap {
                pairs,
                distance_m: distance,
                iteration,
            });
        }
        let information = h / pairs as f64;
        let eigen = SymmetricEigen::new(information);
        let largest = eigen.eigenvalues.max();
        let mut step = Vector6::<f64>::zeros();
        let mut degenerate = Vec::new();
        let mut sigma2 = Vector6::<f64>::zeros();
        let variance = squares / (pairs.saturating_sub(6).max(1)) as f64;
        for i in 0..6 {
            let lambda = eigen.eigenvalues[i];
            let v = eigen.eigenvectors.column(i).into_owned();
            if lambda < ratio * largest || lambda <= 0.0 {
                degenerate.push([v[0], v[1], v[2], v[3], v[4], v[5]]);
                continue;
            }
            // Solved in the well-fixed directions only: `g / pairs` over the
            // information per pair.
            step -= v * (v.dot(&g) / pairs as f64 / lambda);
            // Covariance of the scaled unknowns: σ² Σ v vᵀ / (λ · pairs).
            for k in 0..6 {
                sigma2[k] += v[k] * v[k] * variance / (lambda * pairs as f64);
            }
        }
        let delta = step.component_mul(&scale);
        let omega = Vector3::new(delta[0], delta[1], delta[2]);
        let tau = Vector3::new(delta[3], delta[4], delta[5]);
        let rotation = UnitQuaternion::from_scaled_axis(omega);
        let shift = c.coords - rotation * c.coords + tau;
        pose = Isometry3::from_parts(Translation3::from(shift), rotation) * pose;
        let mut values = [0.0; 6];
        for (i, v) in values.iter_mut().enumerate() {
            *v = eigen.eigenvalues[i];
        }
        values.sort_by(f64::total_cmp);
        let moved = omega.norm() * radius + tau.norm();
        out = Registration {
            pose,
            rmse_m: (squares / pairs as f64).sqrt(),
            pairs,
            iterations: iteration + 1,
            converged: false,
            information: values,
            degenerate,
            radius_m: radius,
            sigma: [
                (sigma2[0].sqrt() * scale[0]).to_degrees(),
                (sigma2[1].sqrt() * scale[1]).to_degrees(),
                (sigma2[2].sqrt() * scale[2]).to_degrees(),
                sigma2[3].sqrt(),
                sigma2[4].sqrt(),
                sigma2[5].sqrt(),
            ],
            texture: None,
            slide_flat: None,
            slide_ambiguity: None,
            information_matrix: right / variance.max(1e-12),
        };
        let at_final = distance <= config.final_distance_m;
        if moved < config.tolerance_m && at_final {
            out.converged = true;
            break;
        }
        // Shrink the pairing distance once the pose settles at this one.
        if moved < 10.0 * config.tolerance_m || iteration >= 4 {
            distance = (distance * 0.7).max(config.final_distance_m);
        }
    }
    Ok(out)
}
