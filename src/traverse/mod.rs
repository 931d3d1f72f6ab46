//! Traverses (issue 25): the stations of a gallery placed relative to each
//! other, so their models join into one. So far: the registration of one
//! station onto its neighbour ([`register`]): point-to-plane ICP over the
//! overlapping surface, with the directions the geometry cannot fix (the
//! axis of a straight, featureless tunnel) detected from the problem's
//! conditioning and held at the initial guess; and a chain of stations
//! placed pair by pair ([`chain`], `oramg traverse`).

pub mod register;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use register::{register, thin, RegisterConfig, RegisterError, Registration, Target};

/// One station's mesh, in its own frame.
#[derive(Clone, Copy, Debug)]
pub struct Station<'a> {
    /// Vertices, m.
    pub vertices: &'a [[f32; 3]],
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
}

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
    /// The spacing is not a finite number.
    #[error("the station spacing must be a finite number of metres, not {0}")]
    BadSpacing(f64),
    /// A station has no horizontal extent to find its axis from.
    #[error("station {0} has no vertices spread horizontally: no gallery axis to start from")]
    NoAxis(usize),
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
    if stations.is_empty() {
        return Err(TraverseError::NoStations);
    }
    if !config.spacing_m.is_finite() {
        return Err(TraverseError::BadSpacing(config.spacing_m));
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
    // The direction of travel in the first station's frame.
    let first = axes[0];
    let mut heading = Vector3::new(first.cos(), first.sin(), 0.0) * config.spacing_m.signum();
    let mut previous = Target::from_mesh(stations[0].vertices, stations[0].triangles);
    for k in 1..stations.len() {
        let prev_pose = placed[k - 1].pose;
        // The previous station's axis, as a direction of its own frame,
        // signed the way the traverse runs.
        let a = axes[k - 1];
        let mut along = Vector3::new(a.cos(), a.sin(), 0.0);
        if (prev_pose.rotation * along).dot(&heading) < 0.0 {
            along = -along;
        }
        let mut yaw = axes[k - 1] - axes[k];
        while yaw > core::f64::consts::FRAC_PI_2 {
            yaw -= core::f64::consts::PI;
        }
        while yaw <= -core::f64::consts::FRAC_PI_2 {
            yaw += core::f64::consts::PI;
        }
        let guess = Isometry3::from_parts(
            Translation3::from(along * config.spacing_m.abs()),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        );
        let source = thin(stations[k].vertices, config.register.sample_m);
        let pair = register(&source, &previous, &guess, &config.register)
            .map_err(|source| TraverseError::Register { station: k, source })?;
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
        previous = Target::from_mesh(stations[k].vertices, stations[k].triangles);
    }
    Ok(placed)
}
