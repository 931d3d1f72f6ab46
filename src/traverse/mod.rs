//! Traverses (issue 25): the stations of a gallery placed relative to each
//! other, so their models join into one. So far: the registration of one
//! station onto its neighbour ([`register`]): point-to-plane ICP over the
//! overlapping surface, with the directions the geometry cannot fix (the
//! axis of a straight, featureless tunnel) detected from the problem's
//! conditioning and held at the initial guess; and a chain of stations
//! placed pair by pair ([`chain`], `oramg traverse`).

pub mod graph;
pub mod model;
pub mod register;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use register::{register_sliding, thin, RegisterConfig, RegisterError, Registration, Target};

/// One station's mesh, in its own frame.
#[derive(Clone, Copy, Debug)]
pub struct Station<'a> {
    /// Vertices, m.
    pub vertices: &'a [[f32; 3]],
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
}

/// The longest spacing between consecutive stations a traverse takes, m:
/// no Ouster sensor sees that far (the OS2 reaches 240 m on bright rock;
/// an underground OS1 rarely 60 m), so two stations further apart cannot
/// overlap — and the gallery is traced for the spacing's length.
pub const MAX_SPACING_M: f64 = 250.0;

/// How [`chain`] places the stations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainConfig {
    /// The surveyor's spacing between consecutive stations along the
    /// gallery, m (negative: the traverse runs against the first
    /// station's principal axis).
    pub spacing_m: f64,
    /// The pair registration.
    pub register: RegisterConfig,
}

impl Default for ChainConfig {
    fn default() -> Self {
        ChainConfig {
            spacing_m: 10.0,
            register: RegisterConfig::default(),
        }
    }
}

/// A station placed in the first station's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Placed {
    /// Its frame → the first station's.
    pub pose: Isometry3<f64>,
    /// The initial guess onto the previous station (identity for the
    /// first).
    pub guess: Isometry3<f64>,
    /// Its registration onto the previous station (`None` for the first).
    pub pair: Option<Registration>,
}

/// Why a traverse could not be placed.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum TraverseError {
    /// No station given.
    #[error("a traverse needs at least one station")]
    NoStations,
    /// The per-pair spacings do not match the stations.
    #[error("{given} spacing(s) for {pairs} pair(s) of stations")]
    Spacings {
        /// Spacings given.
        given: usize,
        /// Consecutive pairs.
        pairs: usize,
    },
    /// A traverse setting is out of range.
    #[error("traverse setting {0} must be a positive finite number")]
    BadSetting(&'static str),
    /// The spacing is not a finite number of metres within
    /// ±[`MAX_SPACING_M`], nor 0.
    #[error("the station spacing must be a finite, non-zero number of metres within ±250 (no sensor sees further), not {0}")]
    BadSpacing(f64),
    /// A station has no horizontal extent to find its axis from.
    #[error("station {0} has no vertices spread horizontally: no gallery axis to start from")]
    NoAxis(usize),
    /// The given positions do not match the stations (one per station,
    /// finite, spread enough to fit a frame to).
    #[error("{given} position(s) for {stations} station(s): one finite position per station, at least two apart, is needed")]
    Positions {
        /// Positions given.
        given: usize,
        /// Stations placed.
        stations: usize,
    },
    /// A line of a positions text is not three finite numbers.
    #[error("line {line}: expected x,y,z (three finite numbers), got '{text}'")]
    PositionsLine {
        /// The line's number, from 1.
        line: usize,
        /// The line (cut to 80 characters).
        text: String,
    },
    /// The given positions do not spread horizontally (a vertical line,
    /// or all in one place seen from above): the stations are level, so
    /// their positions must say where they stand on the horizontal.
    #[error(
        "the positions spread {horizontal_m:.3} m horizontally and {vertical_m:.3} m vertically: \
         the traverse's stations are level, so their positions must spread at least \
         {MIN_POSITION_SPREAD_M} m horizontally to place them (a vertical positions file, or its \
         columns in another order than x,y,z?)"
    )]
    PositionsNotLevel {
        /// The positions' largest horizontal distance from the first, m.
        horizontal_m: f64,
        /// Their largest vertical distance from the first, m.
        vertical_m: f64,
    },
    /// The pose graph could not be solved.
    #[error("the pose graph: {0}")]
    Graph(#[from] graph::GraphError),
    /// A pair did not register.
    #[error("station {station} onto station {}: {source}", station - 1)]
    Register {
        /// The moving station's index.
        station: usize,
        /// Why.
        source: RegisterError,
    },
}

/// The horizontal principal direction of `vertices` (its angle about z,
/// radians, in (−π/2, π/2]).
fn horizontal_axis(vertices: &[[f32; 3]]) -> Option<f64> {
    let n = vertices.len() as f64;
    if vertices.is_empty() {
        return None;
    }
    let (mut mx, mut my) = (0.0, 0.0);
    for v in vertices {
        mx += f64::from(v[0]);
        my += f64::from(v[1]);
    }
    let (mx, my) = (mx / n, my / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for v in vertices {
        let (dx, dy) = (f64::from(v[0]) - mx, f64::from(v[1]) - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let spread = sxx + syy;
    if spread.is_nan() || spread <= 0.0 {
        return None;
    }
    let mut angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    if angle <= -core::f64::consts::FRAC_PI_2 {
        angle += core::f64::consts::PI;
    }
    Some(angle)
}

/// Half the width of the band about the traced line whose vertices
/// place its next point, m (wider than a gallery's half-width, narrower
/// than a side drift's reach into it).
pub const TRACE_HALF_WIDTH_M: f64 = 3.2;
/// The traced line's step, m.
pub const TRACE_STEP_M: f64 = 1.0;
/// A traced point's heading is the chord between the points this many
/// steps either side.
const CHORD_STEPS: usize = 3;

/// Traces a gallery through a station's `vertices` (its own frame) from
/// the horizontal point `from` heading at the angle `heading` (radians
/// about z) for `distance` metres: every [`TRACE_STEP_M`] the line steps on
/// and is moved across to the middle between the walls there (the 5th and
/// 95th percentiles of the vertices' offsets across it within a slab a
/// step thick and [`TRACE_HALF_WIDTH_M`] either side), its heading turning
/// halfway towards the step just made. Where a slab holds too few vertices
/// the line runs straight on. The end point and the heading there.
pub fn trace(
    vertices: &[[f32; 3]],
    from: [f64; 2],
    heading: f64,
    distance: f64,
) -> ([f64; 2], f64) {
    let path = trace_path(vertices, from, heading, distance);
    path[path.len() - 1]
}

/// [`trace`]'s line: the start and every point it steps to, each with
/// its heading.
pub fn trace_path(
    vertices: &[[f32; 3]],
    from: [f64; 2],
    heading: f64,
    distance: f64,
) -> Vec<([f64; 2], f64)> {
    let mut p = from;
    let mut angle = heading;
    let mut gone = 0.0;
    let mut across: Vec<f64> = Vec::new();
    let mut path = vec![(p, angle)];
    while gone < distance - 1e-9 {
        let step = TRACE_STEP_M.min(distance - gone);
        gone += step;
        let (c, s) = (angle.cos(), angle.sin());
        let ahead = [p[0] + step * c, p[1] + step * s];
        across.clear();
        for v in vertices {
            let (dx, dy) = (f64::from(v[0]) - ahead[0], f64::from(v[1]) - ahead[1]);
            let along = dx * c + dy * s;
            let side = -dx * s + dy * c;
            if along.abs() <= 0.5 * TRACE_STEP_M && side.abs() <= TRACE_HALF_WIDTH_M {
                across.push(side);
            }
        }
        let mut next = ahead;
        if across.len() >= 20 {
            across.sort_by(f64::total_cmp);
            let at = |q: f64| across[((across.len() - 1) as f64 * q).round() as usize];
            let middle = 0.5 * (at(0.05) + at(0.95));
            next = [ahead[0] - middle * s, ahead[1] + middle * c];
        }
        let made = (next[1] - p[1]).atan2(next[0] - p[0]);
        let mut turn = made - angle;
        while turn > core::f64::consts::PI {
            turn -= core::f64::consts::TAU;
        }
        while turn <= -core::f64::consts::PI {
            turn += core::f64::consts::TAU;
        }
        angle += 0.5 * turn;
        p = next;
        path.push((p, angle));
    }
    // The heading the line steps with lags a bend; each point's heading is
    // the chord between the points CHORD_STEPS either side (nearer the
    // ends, as far as the line goes), centred on it in a bend and long
    // enough that the walls' roughness barely turns it.
    let n = path.len();
    if n >= 2 {
        let chord = |a: usize, b: usize| {
            let (p, q) = (path[a].0, path[b].0);
            (q[1] - p[1]).atan2(q[0] - p[0])
        };
        let headings: Vec<f64> = (0..n)
            .map(|k| chord(k.saturating_sub(CHORD_STEPS), (k + CHORD_STEPS).min(n - 1)))
            .collect();
        for (point, h) in path.iter_mut().zip(headings) {
            point.1 = h;
        }
    }
    path
}

/// The pose `u` metres along a traced line (its points [`TRACE_STEP_M`]
/// apart; interpolated, run on straight past either end): at the line,
/// heading along it.
fn along_path(path: &[([f64; 2], f64)], u: f64) -> Isometry3<f64> {
    let last = path.len() - 1;
    let k = ((u / TRACE_STEP_M).floor().max(0.0) as usize).min(last.saturating_sub(1));
    let (p, a) = if last == 0 {
        path[0]
    } else {
        let (p0, a0) = path[k];
        let (p1, a1) = path[k + 1];
        let f = u / TRACE_STEP_M - k as f64;
        let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
        // Beyond the ends the line runs on straight (f outside [0, 1]).
        let turn = if (0.0..=1.0).contains(&f) {
            f * (a1 - a0)
        } else {
            0.0
        };
        ([p0[0] + f * dx, p0[1] + f * dy], a0 + turn)
    };
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, a),
    )
}

/// How far either way [`local_heading`] traces, m.
pub const LOCAL_HEADING_M: f64 = 4.0;

/// A station's heading where it stands: the direction between the
/// gallery traced [`LOCAL_HEADING_M`] back and forth from its origin along
/// its horizontal principal axis `axis` (radians).
fn local_heading(vertices: &[[f32; 3]], axis: f64) -> f64 {
    let (ahead, _) = trace(vertices, [0.0, 0.0], axis, LOCAL_HEADING_M);
    let (behind, _) = trace(
        vertices,
        [0.0, 0.0],
        axis + core::f64::consts::PI,
        LOCAL_HEADING_M,
    );
    (ahead[1] - behind[1]).atan2(ahead[0] - behind[0])
}

/// Places each station in the first one's frame: station `k` registered
/// onto station `k − 1` from the guess the traverse gives — yaw turning
/// its horizontal principal axis onto the previous one's (the nearer of
/// the two ways), and `spacing_m` along the previous one's axis, in the
/// direction the traverse has run so far (for the first pair, the first
/// station's axis with its larger component positive, or against it for a
/// negative spacing) — and the poses composed along the chain. Along a
/// degenerate direction (a featureless straight stretch) a pair keeps the
/// guess's spacing, and says so in its registration.
pub fn chain(stations: &[Station<'_>], config: &ChainConfig) -> Result<Vec<Placed>, TraverseError> {
    chain_spaced(stations, config, None)
}

/// [`chain`] with each pair's own spacing (`spacings[k − 1]`: station
/// `k − 1` to `k`, m, as total-station positions give them) instead of
/// [`ChainConfig::spacing_m`] (whose sign still says which way the
/// traverse runs).
pub fn chain_spaced(
    stations: &[Station<'_>],
    config: &ChainConfig,
    spacings: Option<&[f64]>,
) -> Result<Vec<Placed>, TraverseError> {
    chain_cached(stations, config, spacings, &mut PairCache::default())
}

/// The registrations of a traverse already made, kept for when stations
/// are appended (`oramg live --traverse`): a pair depends only on its two
/// stations and the stations before them, so appending reuses them and
/// gives what solving the whole traverse again would.
#[derive(Clone, Debug, Default)]
pub struct PairCache {
    /// Station `k` onto `k − 1`: the guess and the registration.
    consecutive: std::collections::HashMap<usize, (Isometry3<f64>, Registration)>,
    /// Station `j` onto `i` (not consecutive); `None`: it did not register.
    overlapping: std::collections::HashMap<(usize, usize), Option<Registration>>,
}

impl PairCache {
    /// Registrations held.
    pub fn len(&self) -> usize {
        self.consecutive.len() + self.overlapping.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// [`chain_spaced`] reusing (and filling) `cache`.
fn chain_cached(
    stations: &[Station<'_>],
    config: &ChainConfig,
    spacings: Option<&[f64]>,
    cache: &mut PairCache,
) -> Result<Vec<Placed>, TraverseError> {
    if stations.is_empty() {
        return Err(TraverseError::NoStations);
    }
    // Checked before any work: a spacing past the sensor's reach cannot
    // overlap, and the gallery is traced for that length.
    let allowed = |v: f64| v.is_finite() && v.abs() > 0.0 && v.abs() <= MAX_SPACING_M;
    if !allowed(config.spacing_m) {
        return Err(TraverseError::BadSpacing(config.spacing_m));
    }
    if let Some(s) = spacings {
        if s.len() + 1 != stations.len() {
            return Err(TraverseError::Spacings {
                given: s.len(),
                pairs: stations.len() - 1,
            });
        }
        if let Some(&bad) = s.iter().find(|v| !(allowed(**v) && **v > 0.0)) {
            return Err(TraverseError::BadSpacing(bad));
        }
    }
    let axes: Vec<f64> = stations
        .iter()
        .enumerate()
        .map(|(k, s)| horizontal_axis(s.vertices).ok_or(TraverseError::NoAxis(k)))
        .collect::<Result<_, _>>()?;
    let mut placed = vec![Placed {
        pose: Isometry3::identity(),
        guess: Isometry3::identity(),
        pair: None,
    }];
    // Each station's own heading where it stands (the gallery traced a
    // few metres either way from its principal axis), as an angle of its
    // frame; its sign is settled by the traverse's direction below.
    let local: Vec<f64> = stations
        .iter()
        .zip(&axes)
        .map(|(s, &a)| local_heading(s.vertices, a))
        .collect();
    // The direction of travel in the first station's frame.
    let first = local[0];
    let mut heading = Vector3::new(first.cos(), first.sin(), 0.0) * config.spacing_m.signum();
    for k in 1..stations.len() {
        let prev_pose = placed[k - 1].pose;
        let (guess, pair) = match cache.consecutive.get(&k) {
            Some(hit) => hit.clone(),
            None => {
                let spacing = spacings.map_or(config.spacing_m.abs(), |s| s[k - 1]);
                let next =
                    register_next(stations, k, &prev_pose, &heading, &local, spacing, config)?;
                cache.consecutive.insert(k, next.clone());
                next
            }
        };
        let pose = prev_pose * pair.pose;
        let step = pose.translation.vector - prev_pose.translation.vector;
        if step.norm() > 0.0 {
            heading = step.normalize();
        }
        placed.push(Placed {
            pose,
            guess,
            pair: Some(pair),
        });
    }
    Ok(placed)
}

/// Station `k` registered onto `k − 1` (at `prev_pose`, the traverse
/// heading `heading` so far) from the guess the traced gallery gives for
/// `spacing` (see [`chain`]): the guess and the registration.
fn register_next(
    stations: &[Station<'_>],
    k: usize,
    prev_pose: &Isometry3<f64>,
    heading: &Vector3<f64>,
    local: &[f64],
    spacing: f64,
    config: &ChainConfig,
) -> Result<(Isometry3<f64>, Registration), TraverseError> {
    // The previous station's heading, signed the way the traverse
    // runs, then the gallery traced along it for the spacing.
    let mut a = local[k - 1];
    if (prev_pose.rotation * Vector3::new(a.cos(), a.sin(), 0.0)).dot(heading) < 0.0 {
        a += core::f64::consts::PI;
    }
    let path = trace_path(
        stations[k - 1].vertices,
        [0.0, 0.0],
        a,
        spacing + config.register.axial_search_m + TRACE_STEP_M,
    );
    let here = along_path(&path, spacing);
    let (at, there) = (
        [here.translation.vector.x, here.translation.vector.y],
        here.rotation.euler_angles().2,
    );
    // Slid along the traced gallery where the walls leave it free.
    let slide = |offset: f64| along_path(&path, spacing + offset) * here.inverse();
    let mut yaw = there - local[k];
    while yaw > core::f64::consts::FRAC_PI_2 {
        yaw -= core::f64::consts::PI;
    }
    while yaw <= -core::f64::consts::FRAC_PI_2 {
        yaw += core::f64::consts::PI;
    }
    let guess = Isometry3::from_parts(
        Translation3::new(at[0], at[1], 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    let source = thin(stations[k].vertices, config.register.sample_m);
    let previous = Target::from_mesh(stations[k - 1].vertices, stations[k - 1].triangles);
    let pair = register_sliding(&source, &previous, &guess, &config.register, Some(&slide))
        .map_err(|source| TraverseError::Register { station: k, source })?;
    Ok((guess, pair))
}

/// How [`solve`] places a traverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraverseConfig {
    /// The chain of consecutive pairs.
    pub chain: ChainConfig,
    /// Stations not consecutive are registered too where the chain puts
    /// them within this distance of each other, m (0: consecutive pairs
    /// only).
    pub overlap_m: f64,
    /// A non-consecutive pair is kept as an edge when it converged, has
    /// at least this many pairs and a residual no more than
    /// [`TraverseConfig::extra_rmse_factor`] times the consecutive pairs'
    /// median.
    pub extra_min_pairs: usize,
    /// See [`TraverseConfig::extra_min_pairs`].
    pub extra_rmse_factor: f64,
    /// The share of a registration's information the graph trusts: its
    /// residuals are correlated over the surface (the same rock seen by
    /// neighbouring points), so they do not count as independent.
    pub information_share: f64,
    /// The trust in the guess along a direction the walls leave free
    /// (the spacing), m (its rotation's: [`TraverseConfig::guess_sigma_deg`]).
    pub guess_sigma_m: f64,
    /// See [`TraverseConfig::guess_sigma_m`], degrees.
    pub guess_sigma_deg: f64,
}

impl Default for TraverseConfig {
    fn default() -> Self {
        TraverseConfig {
            chain: ChainConfig::default(),
            overlap_m: 25.0,
            extra_min_pairs: 1000,
            extra_rmse_factor: 1.5,
            information_share: 0.01,
            guess_sigma_m: 0.5,
            guess_sigma_deg: 2.0,
        }
    }
}

/// A registered pair of the traverse: an edge of its pose graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Pair {
    /// The fixed station.
    pub from: usize,
    /// The station registered onto it.
    pub to: usize,
    /// The registration (`to` in `from`'s frame).
    pub registration: Registration,
    /// Whether it is an edge of the graph (a non-consecutive pair that
    /// did not register well enough is reported, not used).
    pub used: bool,
}

/// A traverse placed: the chain, the pairs and the optimised graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// The chain of consecutive pairs ([`chain`]): the graph's start.
    pub chained: Vec<Placed>,
    /// Every pair registered: the consecutive ones, then the others.
    pub pairs: Vec<Pair>,
    /// The optimised poses (station 0's frame) and their covariances.
    pub graph: graph::Solved,
}

impl Solution {
    /// Station `k`'s standard deviations: position along x, y, z (m) and
    /// yaw (degrees), in station 0's frame.
    pub fn sigma(&self, k: usize) -> ([f64; 3], f64) {
        self.sigma_in(k, &Isometry3::identity())
    }

    /// [`Solution::sigma`] in the frame `frame` takes station 0's into
    /// (the positions' frame of [`Constrained::frame`]).
    pub fn sigma_in(&self, k: usize, frame: &Isometry3<f64>) -> ([f64; 3], f64) {
        let c = &self.graph.covariance[k];
        let r = (frame.rotation * self.graph.poses[k].rotation).to_rotation_matrix();
        // The right perturbation's translation is in the station's frame.
        let t = r.matrix() * c.fixed_view::<3, 3>(3, 3) * r.matrix().transpose();
        let w = r.matrix() * c.fixed_view::<3, 3>(0, 0) * r.matrix().transpose();
        (
            [t[(0, 0)].sqrt(), t[(1, 1)].sqrt(), t[(2, 2)].sqrt()],
            w[(2, 2)].sqrt().to_degrees(),
        )
    }
}

/// How far a station's pose can be trusted, from what placed it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum StationTrust {
    /// Its pair registered within the goals' σ and nothing contradicts it.
    Trusted,
    /// Its pair's σ exceeds [`register::UNCERTAIN_SIGMA_M`]: the walls fix
    /// it only weakly.
    Uncertain,
    /// Its pair is degenerate: along some direction (the gallery's axis,
    /// a round tunnel's roll) it stands where the guess put it.
    Degenerate,
    /// Something contradicts its pose: its given position lies more than
    /// 3σ from where the traverse put it.
    Inconsistent,
}

impl StationTrust {
    /// Whether it is [`StationTrust::Trusted`].
    pub fn is_trusted(self) -> bool {
        self == StationTrust::Trusted
    }

    /// Its name, as the report and the sections CSV write it.
    pub fn name(self) -> &'static str {
        match self {
            StationTrust::Trusted => "trusted",
            StationTrust::Uncertain => "uncertain",
            StationTrust::Degenerate => "degenerate",
            StationTrust::Inconsistent => "inconsistent",
        }
    }
}

/// Station `k`'s trust in `solution`, with the reasons (empty when
/// trusted): without a position, its registration onto station `k − 1`
/// (degenerate, uncertain); where it was given one (and the solution
/// [`constrain`]ed to it), its position's `residual_m` against
/// `position_sigma_m` (beyond 3σ: inconsistent).
pub fn station_trust(
    solution: &Solution,
    k: usize,
    residual_m: Option<f64>,
    position_sigma_m: f64,
) -> (StationTrust, Vec<String>) {
    let mut trust = StationTrust::Trusted;
    let mut why = Vec::new();
    let pair = solution
        .pairs
        .iter()
        .find(|p| p.to == k && p.from + 1 == k)
        .map(|p| &p.registration);
    // With a position given, the positions place the station along
    // whatever its pair leaves free (see [`constrain`]): only its
    // residual can make it untrusted.
    if let Some(r) = pair.filter(|_| residual_m.is_none()) {
        if r.is_degenerate() {
            trust = StationTrust::Degenerate;
            why.push(format!(
                "its pair onto station {} is degenerate: held at the guess along {}",
                k - 1,
                if r.slide_flat.is_some() {
                    "the gallery (the walls fix no place along it)"
                } else {
                    "a direction the walls leave free"
                }
            ));
        } else if let Some((_, apart)) = r.slide_ambiguity {
            trust = StationTrust::Uncertain;
            why.push(format!(
                "its pair onto station {} fits along the gallery where another place {apart:.2} m away \
                 scores nearly as well (the walls cannot tell them apart surely)",
                k - 1
            ));
        } else if r.is_uncertain() {
            trust = StationTrust::Uncertain;
            why.push(format!(
                "its pair onto station {} has a σ of {:.0} mm (above {:.0} mm: the walls fix it weakly)",
                k - 1,
                r.translation_sigma_m() * 1e3,
                register::UNCERTAIN_SIGMA_M * 1e3
            ));
        }
    }
    if let Some(res) = residual_m {
        if res > 3.0 * position_sigma_m {
            trust = StationTrust::Inconsistent;
            why.push(format!(
                "its given position is {:.0} mm from where the traverse put it (more than 3σ = {:.0} mm)",
                res * 1e3,
                3.0 * position_sigma_m * 1e3
            ));
        }
    }
    (trust, why)
}

/// The graph's weight for a registration: its information scaled by
/// `share`, plus the guess's trust along every direction (which only
/// counts where the walls fix nothing).
fn edge_information(r: &Registration, config: &TraverseConfig) -> nalgebra::Matrix6<f64> {
    let prior_t = 1.0 / (config.guess_sigma_m * config.guess_sigma_m);
    let prior_r = 1.0 / config.guess_sigma_deg.to_radians().powi(2);
    let mut info = r.information_matrix * config.information_share;
    if let Some(d) = r.slide_flat {
        // Along a flat slide the surface told nothing, whatever its
        // eigenvalues: only the guess's trust counts there (the
        // information's translation part projected off the slide, in the
        // source frame the perturbation is in).
        let d = (r.pose.rotation.inverse() * Vector3::new(d[0], d[1], d[2])).normalize();
        let mut q = nalgebra::Matrix6::<f64>::identity();
        let off = nalgebra::Matrix3::<f64>::identity() - d * d.transpose();
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(&off);
        info = q * info * q;
    }
    if let Some((d, sigma)) = r.slide_ambiguity {
        // A rival basin along the slide: the surface's information there
        // is taken off and the ambiguity's σ put in its place.
        let d = (r.pose.rotation.inverse() * Vector3::new(d[0], d[1], d[2])).normalize();
        let mut q = nalgebra::Matrix6::<f64>::identity();
        let off = nalgebra::Matrix3::<f64>::identity() - d * d.transpose();
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(&off);
        info = q * info * q;
        let along = d * d.transpose() / (sigma * sigma);
        let mut t = info.fixed_view_mut::<3, 3>(3, 3);
        t += along;
    }
    for k in 0..3 {
        info[(k, k)] += prior_r;
        info[(k + 3, k + 3)] += prior_t;
    }
    info
}

/// Places a traverse: the chain of consecutive pairs ([`chain`]), then
/// every two stations not consecutive that the chain puts within
/// [`TraverseConfig::overlap_m`] registered from the chain's relative
/// pose (a station two on, the start seen again at a loop's end), and the
/// pose graph of all the pairs optimised ([`graph::optimise`]).
pub fn solve(stations: &[Station<'_>], config: &TraverseConfig) -> Result<Solution, TraverseError> {
    solve_spaced(stations, config, None)
}

/// [`solve`] with each pair's own spacing (see [`chain_spaced`]).
pub fn solve_spaced(
    stations: &[Station<'_>],
    config: &TraverseConfig,
    spacings: Option<&[f64]>,
) -> Result<Solution, TraverseError> {
    solve_cached(stations, config, spacings, &mut PairCache::default())
}

/// [`solve_spaced`] reusing the registrations in `cache` (of the same
/// stations, settings and spacings, fewer of them: a traverse appended
/// to) and keeping the new ones there.
pub fn solve_cached(
    stations: &[Station<'_>],
    config: &TraverseConfig,
    spacings: Option<&[f64]>,
    cache: &mut PairCache,
) -> Result<Solution, TraverseError> {
    if !(config.overlap_m.is_finite() && config.overlap_m >= 0.0) {
        return Err(TraverseError::BadSetting("overlap_m"));
    }
    for (name, v) in [
        ("information_share", config.information_share),
        ("guess_sigma_m", config.guess_sigma_m),
        ("guess_sigma_deg", config.guess_sigma_deg),
        ("extra_rmse_factor", config.extra_rmse_factor),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(TraverseError::BadSetting(name));
        }
    }
    let chained = chain_cached(stations, &config.chain, spacings, cache)?;
    let mut pairs: Vec<Pair> = chained
        .iter()
        .enumerate()
        .filter_map(|(k, p)| {
            p.pair.clone().map(|registration| Pair {
                from: k - 1,
                to: k,
                registration,
                used: true,
            })
        })
        .collect();
    let mut rmse: Vec<f64> = pairs.iter().map(|p| p.registration.rmse_m).collect();
    rmse.sort_by(f64::total_cmp);
    let median_rmse = rmse.get(rmse.len() / 2).copied().unwrap_or(f64::INFINITY);
    let n = stations.len();
    let mut targets: Vec<Option<Target>> = (0..n).map(|_| None).collect();
    for i in 0..n {
        for j in i + 2..n {
            let relative = chained[i].pose.inverse() * chained[j].pose;
            if relative.translation.vector.norm() > config.overlap_m {
                continue;
            }
            let registered = match cache.overlapping.get(&(i, j)) {
                Some(r) => r.clone(),
                None => {
                    let target = targets[i].get_or_insert_with(|| {
                        Target::from_mesh(stations[i].vertices, stations[i].triangles)
                    });
                    let source = thin(stations[j].vertices, config.chain.register.sample_m);
                    let r =
                        register::register(&source, target, &relative, &config.chain.register).ok();
                    cache.overlapping.insert((i, j), r.clone());
                    r
                }
            };
            let Some(registration) = registered else {
                continue;
            };
            let used = registration.converged
                && registration.pairs >= config.extra_min_pairs
                && registration.rmse_m <= config.extra_rmse_factor * median_rmse
                && (registration.pose.translation.vector - relative.translation.vector).norm()
                    < 0.5;
            pairs.push(Pair {
                from: i,
                to: j,
                registration,
                used,
            });
        }
    }
    let edges: Vec<graph::Edge> = pairs
        .iter()
        .filter(|p| p.used)
        .map(|p| graph::Edge {
            from: p.from,
            to: p.to,
            measured: p.registration.pose,
            information: edge_information(&p.registration, config),
        })
        .collect();
    let initial: Vec<Isometry3<f64>> = chained.iter().map(|p| p.pose).collect();
    let graph = graph::optimise(&initial, &edges)?;
    Ok(Solution {
        chained,
        pairs,
        graph,
    })
}

/// A traverse held to given positions ([`constrain`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Constrained {
    /// The solution with its graph optimised again with the positions as
    /// priors (poses and covariances still in station 0's frame).
    pub solution: Solution,
    /// Station 0's frame → the positions' frame (the rigid fit of the
    /// constrained poses onto the positions, see [`fit_rigid`]).
    pub frame: Isometry3<f64>,
    /// Each station's pose in the positions' frame.
    pub poses: Vec<Isometry3<f64>>,
    /// Each station's distance from its given position, m.
    pub residuals_m: Vec<f64>,
}

/// Reads total-station positions: one `x,y,z` line per station (metres),
/// blank lines and `#` comments skipped, a first line that is not three
/// numbers taken as a header.
pub fn parse_positions(text: &str) -> Result<Vec<[f64; 3]>, TraverseError> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut values = line.split(',').map(|v| v.trim().parse::<f64>());
        match (values.next(), values.next(), values.next(), values.next()) {
            (Some(Ok(x)), Some(Ok(y)), Some(Ok(z)), None)
                if x.is_finite() && y.is_finite() && z.is_finite() =>
            {
                out.push([x, y, z])
            }
            _ if n == 0 && out.is_empty() => continue,
            _ => {
                return Err(TraverseError::PositionsLine {
                    line: n + 1,
                    text: line.chars().take(80).collect(),
                })
            }
        }
    }
    Ok(out)
}

/// The least horizontal spread of the positions [`constrain`] takes, m.
pub const MIN_POSITION_SPREAD_M: f64 = 0.5;

/// Checks `positions` for [`constrain`] before any work: one per station
/// (`stations`), finite, consecutive ones non-zero and at most
/// [`MAX_SPACING_M`] apart (their distances become the spacings), spread
/// at least [`MIN_POSITION_SPREAD_M`] horizontally (a vertical file would
/// give the level traverse no frame: it was silently not applied).
pub fn check_positions(positions: &[[f64; 3]], stations: usize) -> Result<(), TraverseError> {
    let wrong = TraverseError::Positions {
        given: positions.len(),
        stations,
    };
    if positions.len() != stations || positions.iter().flatten().any(|v| !v.is_finite()) {
        return Err(wrong);
    }
    for w in positions.windows(2) {
        let d = Vector3::from(w[1]) - Vector3::from(w[0]);
        if !(d.norm() > 0.0 && d.norm() <= MAX_SPACING_M) {
            return Err(TraverseError::BadSpacing(d.norm()));
        }
    }
    let Some(first) = positions.first() else {
        return Err(wrong);
    };
    let (mut horizontal_m, mut vertical_m) = (0.0f64, 0.0f64);
    for p in positions {
        horizontal_m = horizontal_m.max((p[0] - first[0]).hypot(p[1] - first[1]));
        vertical_m = vertical_m.max((p[2] - first[2]).abs());
    }
    if stations > 1 && horizontal_m < MIN_POSITION_SPREAD_M {
        return Err(TraverseError::PositionsNotLevel {
            horizontal_m,
            vertical_m,
        });
    }
    Ok(())
}

/// Rounds of [`constrain`]: fit the frame, optimise with the priors, fit
/// again (the frame moves by millimetres after the first).
const CONSTRAIN_ROUNDS: usize = 3;

/// Holds `solution` to each station's given `positions` (a total
/// station's, in its own frame, σ `sigma_m` per axis): the frame is
/// fitted rigidly onto them ([`fit_rigid`]), each position mapped into
/// station 0's frame becomes a prior of the pose graph
/// ([`graph::PositionPrior`]) beside its pairs (rebuilt from
/// `solution.pairs` with `config`'s weights), the graph is optimised
/// again and the frame fitted again. A pair degenerate along the gallery
/// is then placed by the positions there, not by its spacing; a position
/// the pairs contradict keeps a residual of its size.
pub fn constrain(
    solution: &Solution,
    config: &TraverseConfig,
    positions: &[[f64; 3]],
    sigma_m: f64,
) -> Result<Constrained, TraverseError> {
    let n = solution.graph.poses.len();
    check_positions(positions, n)?;
    if !(sigma_m.is_finite() && sigma_m > 0.0) {
        return Err(TraverseError::BadSetting("position sigma"));
    }
    let edges: Vec<graph::Edge> = solution
        .pairs
        .iter()
        .filter(|p| p.used)
        .map(|p| graph::Edge {
            from: p.from,
            to: p.to,
            measured: p.registration.pose,
            information: edge_information(&p.registration, config),
        })
        .collect();
    let translations = |poses: &[Isometry3<f64>]| -> Vec<[f64; 3]> {
        poses
            .iter()
            .map(|p| {
                let t = p.translation.vector;
                [t.x, t.y, t.z]
            })
            .collect()
    };
    let fit = |poses: &[Isometry3<f64>]| {
        fit_rigid(&translations(poses), positions).ok_or(TraverseError::Positions {
            given: positions.len(),
            stations: n,
        })
    };
    let mut graph = solution.graph.clone();
    let (mut frame, mut residuals_m) = fit(&graph.poses)?;
    let information = nalgebra::Matrix3::identity() / (sigma_m * sigma_m);
    for _ in 0..CONSTRAIN_ROUNDS {
        let back = frame.inverse();
        let priors: Vec<graph::PositionPrior> = positions
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, p)| graph::PositionPrior {
                station: k,
                position: (back * nalgebra::Point3::from(*p)).coords,
                information,
            })
            .collect();
        graph = graph::optimise_with(&graph.poses, &edges, &priors)?;
        (frame, residuals_m) = fit(&graph.poses)?;
    }
    let poses = graph.poses.iter().map(|p| frame * p).collect();
    Ok(Constrained {
        solution: Solution {
            graph,
            ..solution.clone()
        },
        frame,
        poses,
        residuals_m,
    })
}

/// How far each point of `from`, moved by `motion`, lies from its point of
/// `to`, m.
fn residuals(motion: &Isometry3<f64>, from: &[[f64; 3]], to: &[[f64; 3]]) -> Vec<f64> {
    from.iter()
        .zip(to)
        .map(|(a, b)| (motion * nalgebra::Point3::from(*a) - nalgebra::Point3::from(*b)).norm())
        .collect()
}

/// The rigid motion that best takes `from` onto `to` (least squares,
/// Kabsch): where the points spread over a plane (a traverse with a bend)
/// the whole rotation, else (a straight traverse: the roll about its line
/// is not fixed by points on it) the least rotation turning the first-to-
/// last direction onto theirs; for two points, [`fit_level`]. With each
/// point's residual, m.
pub fn fit_rigid(from: &[[f64; 3]], to: &[[f64; 3]]) -> Option<(Isometry3<f64>, Vec<f64>)> {
    let n = from.len();
    if n < 3 || to.len() != n {
        return fit_level(from, to);
    }
    let mean = |p: &[[f64; 3]]| {
        p.iter()
            .fold(Vector3::zeros(), |s, q| s + Vector3::from(*q))
            / n as f64
    };
    let (ma, mb) = (mean(from), mean(to));
    let mut h = nalgebra::Matrix3::<f64>::zeros();
    for (a, b) in from.iter().zip(to) {
        h += (Vector3::from(*a) - ma) * (Vector3::from(*b) - mb).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return fit_level(from, to);
    };
    let mut values = svd.singular_values;
    values.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    // Collinear (within 1 m² of spread across the line): the line turned
    // onto the line by the least rotation (the roll about it is not
    // fixed: it stays as the traverse's frame has it).
    if values[1] < 1.0 {
        let direction = |p: &[[f64; 3]]| {
            let d = Vector3::from(p[n - 1]) - Vector3::from(p[0]);
            (d.norm() > 1e-9).then(|| d.normalize())
        };
        let (Some(da), Some(db)) = (direction(from), direction(to)) else {
            return fit_level(from, to);
        };
        let rotation = UnitQuaternion::rotation_between(&da, &db)
            .unwrap_or_else(|| UnitQuaternion::from_euler_angles(0.0, 0.0, core::f64::consts::PI));
        let shift = mb - rotation * ma;
        let motion = Isometry3::from_parts(Translation3::from(shift), rotation);
        return Some((motion, residuals(&motion, from, to)));
    }
    let mut d = nalgebra::Matrix3::<f64>::identity();
    if (v_t.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = v_t.transpose() * d * u.transpose();
    let rotation = UnitQuaternion::from_matrix(&r);
    let shift = mb - rotation * ma;
    let motion = Isometry3::from_parts(Translation3::from(shift), rotation);
    Some((motion, residuals(&motion, from, to)))
}

/// The level rigid motion (a turn about z, then a shift) that best takes
/// `from` onto `to` (least squares; total-station positions are level, as
/// the stations' frames are once gravity levels them): the rotation and
/// the residual of each point, m. `None` for fewer than two points or
/// points that do not spread horizontally.
pub fn fit_level(from: &[[f64; 3]], to: &[[f64; 3]]) -> Option<(Isometry3<f64>, Vec<f64>)> {
    let n = from.len();
    if n < 2 || to.len() != n {
        return None;
    }
    let mean = |p: &[[f64; 3]]| {
        p.iter()
            .fold(Vector3::zeros(), |s, q| s + Vector3::from(*q))
            / n as f64
    };
    let (ma, mb) = (mean(from), mean(to));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (a, b) in from.iter().zip(to) {
        let (a, b) = (Vector3::from(*a) - ma, Vector3::from(*b) - mb);
        sxx += a.x * b.x + a.y * b.y;
        sxy += a.x * b.y - a.y * b.x;
    }
    if sxx.hypot(sxy).is_nan() || sxx.hypot(sxy) <= 1e-9 {
        return None;
    }
    let yaw = sxy.atan2(sxx);
    let rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    let shift = mb - rotation * ma;
    let motion = Isometry3::from_parts(Translation3::from(shift), rotation);
    Some((motion, residuals(&motion, from, to)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bent traverse moved by a known rigid motion is fitted back; a
    /// straight one keeps its roll and gets its line's direction.
    #[test]
    fn positions_fit_the_traverse() {
        let motion = Isometry3::from_parts(
            Translation3::new(100.0, -20.0, 3.0),
            UnitQuaternion::from_euler_angles(0.02, -0.01, 0.7),
        );
        let bent: Vec<[f64; 3]> = (0..6)
            .map(|k| {
                let s = 10.0 * k as f64;
                [s, 0.004 * s * s, 0.01 * s]
            })
            .collect();
        let moved: Vec<[f64; 3]> = bent
            .iter()
            .map(|p| {
                let q = motion * nalgebra::Point3::from(*p);
                [q.x, q.y, q.z]
            })
            .collect();
        let (got, residuals) = fit_rigid(&bent, &moved).unwrap();
        assert!(residuals.iter().all(|r| *r < 1e-9), "{residuals:?}");
        assert!((got.rotation.angle_to(&motion.rotation)) < 1e-9);
        let straight: Vec<[f64; 3]> = (0..4).map(|k| [10.0 * k as f64, 0.0, 0.0]).collect();
        let (sin, cos) = 0.05f64.sin_cos();
        let tilted: Vec<[f64; 3]> = straight
            .iter()
            .map(|p| [0.0, cos * p[0], sin * p[0]])
            .collect();
        let (_, residuals) = fit_rigid(&straight, &tilted).unwrap();
        assert!(residuals.iter().all(|r| *r < 1e-9), "{residuals:?}");
        let (_, residuals) = fit_level(&straight, &tilted).unwrap();
        assert!(residuals.iter().any(|r| *r > 0.1), "{residuals:?}");
        assert!(fit_rigid(&straight[..1], &tilted[..1]).is_none());
    }
}
