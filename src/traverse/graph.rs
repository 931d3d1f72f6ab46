//! The pose graph of a traverse: every station's pose in the first
//! station's frame, optimised over all the pairs registered (consecutive
//! stations, and any others that overlap: a station two on, the start
//! seen again at the end of a loop).
//!
//! Each edge says where station `to` stands in station `from`'s frame
//! (`measured`) and how well (`information`, about a right perturbation
//! `measured · (R(ω), τ)`, `ω` then `τ`). The error of an edge at poses
//! `Xᵢ`, `Xⱼ` is `e = log(measured⁻¹ · Xᵢ⁻¹ · Xⱼ)` (the rotation vector, then
//! the translation), and the graph minimises `Σ eᵀ Ω e` by Gauss–Newton
//! over right perturbations of every pose but the first (held: it is the
//! frame), the Jacobians by central differences. The covariance of each
//! pose is its block of the inverse of the normal matrix at the optimum.

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6,
};

/// One relative pose between two stations.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// The station whose frame it is measured in.
    pub from: usize,
    /// The station placed.
    pub to: usize,
    /// Station `to`'s frame → station `from`'s.
    pub measured: Isometry3<f64>,
    /// The information about a right perturbation of `measured`
    /// (`ω` then `τ`), positive definite.
    pub information: Matrix6<f64>,
}

/// A station's position given from outside the traverse (a total
/// station's, mapped into the first station's frame): a constraint on
/// that pose's translation alone. Its error at pose `X` is `t(X) − p`.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionPrior {
    /// The station it places.
    pub station: usize,
    /// Where it stands, in the first station's frame, m.
    pub position: Vector3<f64>,
    /// The information about that position (`1/σ²` on the diagonal for
    /// independent axes), positive semi-definite.
    pub information: Matrix3<f64>,
}

/// Why a graph could not be solved.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum GraphError {
    /// An edge names a station that is not in the graph, or itself.
    #[error("edge {edge} joins stations {from} and {to}, but the graph has {stations} (and an edge needs two)")]
    BadEdge {
        /// The edge's index.
        edge: usize,
        /// Its `from`.
        from: usize,
        /// Its `to`.
        to: usize,
        /// Stations in the graph.
        stations: usize,
    },
    /// A value is not finite.
    #[error("edge {0} has a pose or information that is not finite")]
    NotFinite(usize),
    /// Some station is joined to the first by no edge: nothing places it.
    #[error("station {0} is joined to station 0 by no chain of edges")]
    Unconnected(usize),
    /// A position prior names a station that is not in the graph, or
    /// holds a value that is not finite.
    #[error("position prior {prior} (station {station}) is outside the graph of {stations} or not finite")]
    BadPrior {
        /// The prior's index.
        prior: usize,
        /// Its station.
        station: usize,
        /// Stations in the graph.
        stations: usize,
    },
    /// The normal equations have no unique solution.
    #[error("the pose graph's normal equations are singular: some direction is fixed by no edge")]
    Singular,
}

/// The optimised graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    /// Each station's frame → the first station's.
    pub poses: Vec<Isometry3<f64>>,
    /// Each pose's covariance (right perturbation, `ω` then `τ`; zero for
    /// the first).
    pub covariance: Vec<Matrix6<f64>>,
    /// `Σ eᵀ Ω e` at the initial poses.
    pub cost_before: f64,
    /// And at the optimum.
    pub cost_after: f64,
    /// Gauss–Newton iterations run.
    pub iterations: usize,
    /// Each edge's error at the optimum (`ω` in rad, `τ` in m).
    pub residuals: Vec<Vector6<f64>>,
    /// Each position prior's error at the optimum, m.
    pub prior_residuals: Vec<Vector3<f64>>,
}

/// The exponential of a right perturbation `(ω, τ)`: `p ↦ R(ω) p + τ`.
pub fn exp(d: &Vector6<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(d[3], d[4], d[5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(d[0], d[1], d[2])),
    )
}

/// [`exp`]'s inverse: the rotation vector and the translation.
pub fn log(x: &Isometry3<f64>) -> Vector6<f64> {
    let w = x.rotation.scaled_axis();
    let t = x.translation.vector;
    Vector6::new(w.x, w.y, w.z, t.x, t.y, t.z)
}

fn error(edge: &Edge, xi: &Isometry3<f64>, xj: &Isometry3<f64>) -> Vector6<f64> {
    log(&(edge.measured.inverse() * xi.inverse() * xj))
}

fn prior_error(prior: &PositionPrior, x: &Isometry3<f64>) -> Vector3<f64> {
    x.translation.vector - prior.position
}

fn cost(edges: &[Edge], priors: &[PositionPrior], poses: &[Isometry3<f64>]) -> f64 {
    let edges: f64 = edges
        .iter()
        .map(|e| {
            let r = error(e, &poses[e.from], &poses[e.to]);
            (r.transpose() * e.information * r)[0]
        })
        .sum();
    let priors: f64 = priors
        .iter()
        .map(|p| {
            let r = prior_error(p, &poses[p.station]);
            (r.transpose() * p.information * r)[0]
        })
        .sum();
    edges + priors
}

/// Gauss–Newton iterations at most.
pub const MAX_ITERATIONS: usize = 30;

/// Optimises the poses from `initial` (each station's frame → the first
/// one's; the first is held) over `edges`.
pub fn optimise(initial: &[Isometry3<f64>], edges: &[Edge]) -> Result<Solved, GraphError> {
    optimise_with(initial, edges, &[])
}

/// [`optimise`] with position priors besides the edges (a prior on the
/// first station, held, only adds to the cost).
pub fn optimise_with(
    initial: &[Isometry3<f64>],
    edges: &[Edge],
    priors: &[PositionPrior],
) -> Result<Solved, GraphError> {
    let n = initial.len();
    for (k, p) in priors.iter().enumerate() {
        let finite = p
            .position
            .iter()
            .chain(p.information.iter())
            .all(|v| v.is_finite());
        if p.station >= n || !finite {
            return Err(GraphError::BadPrior {
                prior: k,
                station: p.station,
                stations: n,
            });
        }
    }
    for (k, e) in edges.iter().enumerate() {
        if e.from >= n || e.to >= n || e.from == e.to {
            return Err(GraphError::BadEdge {
                edge: k,
                from: e.from,
                to: e.to,
                stations: n,
            });
        }
        let finite = e.information.iter().all(|v| v.is_finite())
            && log(&e.measured).iter().all(|v| v.is_finite());
        if !finite {
            return Err(GraphError::NotFinite(k));
        }
    }
    // Every station reached from station 0.
    let mut reached = vec![false; n];
    if n > 0 {
        reached[0] = true;
    }
    loop {
        let mut grew = false;
        for e in edges {
            if reached[e.from] != reached[e.to] {
                reached[e.from] = true;
                reached[e.to] = true;
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    if let Some(k) = reached.iter().position(|r| !r) {
        return Err(GraphError::Unconnected(k));
    }
    let mut poses = initial.to_vec();
    let cost_before = cost(edges, priors, &poses);
    let unknowns = 6 * n.saturating_sub(1);
    let mut iterations = 0;
    let mut hessian = DMatrix::<f64>::zeros(unknowns, unknowns);
    for _ in 0..MAX_ITERATIONS {
        iterations += 1;
        hessian = DMatrix::<f64>::zeros(unknowns, unknowns);
        let mut gradient = DVector::<f64>::zeros(unknowns);
        for e in edges {
            let r = error(e, &poses[e.from], &poses[e.to]);
            // Central differences of the error in each station's right
            // perturbation.
            let h = 1e-6;
            let mut blocks: Vec<(usize, nalgebra::Matrix6<f64>)> = Vec::new();
            for &station in &[e.from, e.to] {
                if station == 0 {
                    continue;
                }
                let mut j = Matrix6::<f64>::zeros();
                for c in 0..6 {
                    let mut d = Vector6::zeros();
                    d[c] = h;
                    let moved = |s: f64| {
                        let mut p = poses.clone();
                        p[station] = poses[station] * exp(&(d * s));
                        error(e, &p[e.from], &p[e.to])
                    };
                    j.set_column(c, &((moved(1.0) - moved(-1.0)) / (2.0 * h)));
                }
                blocks.push((station, j));
            }
            for (a, ja) in &blocks {
                let ga = ja.transpose() * e.information * r;
                let ra = 6 * (a - 1);
                for c in 0..6 {
                    gradient[ra + c] += ga[c];
                }
                for (b, jb) in &blocks {
                    let hab = ja.transpose() * e.information * jb;
                    let rb = 6 * (b - 1);
                    for i in 0..6 {
                        for k in 0..6 {
                            hessian[(ra + i, rb + k)] += hab[(i, k)];
                        }
                    }
                }
            }
        }
        // A prior's error `t − p` moves with a right perturbation's
        // translation turned into the first station's frame: J = [0 R].
        for p in priors.iter().filter(|p| p.station > 0) {
            let r = prior_error(p, &poses[p.station]);
            let rot = *poses[p.station].rotation.to_rotation_matrix().matrix();
            let at = 6 * (p.station - 1) + 3;
            let g = rot.transpose() * p.information * r;
            let h = rot.transpose() * p.information * rot;
            for i in 0..3 {
                gradient[at + i] += g[i];
                for k in 0..3 {
                    hessian[(at + i, at + k)] += h[(i, k)];
                }
            }
        }
        if unknowns == 0 {
            break;
        }
        let Some(chol) = hessian.clone().cholesky() else {
            return Err(GraphError::Singular);
        };
        let step = chol.solve(&(-gradient));
        for (k, pose) in poses.iter_mut().enumerate().skip(1) {
            let d = Vector6::from_iterator(step.rows(6 * (k - 1), 6).iter().copied());
            *pose *= exp(&d);
        }
        if step.amax() < 1e-10 {
            break;
        }
    }
    let mut covariance = vec![Matrix6::zeros(); n];
    if unknowns > 0 {
        let inverse = hessian
            .clone()
            .cholesky()
            .ok_or(GraphError::Singular)?
            .inverse();
        for (k, c) in covariance.iter_mut().enumerate().skip(1) {
            let at = 6 * (k - 1);
            *c = inverse.fixed_view::<6, 6>(at, at).into_owned();
        }
    }
    let residuals = edges
        .iter()
        .map(|e| error(e, &poses[e.from], &poses[e.to]))
        .collect();
    let prior_residuals = priors
        .iter()
        .map(|p| prior_error(p, &poses[p.station]))
        .collect();
    Ok(Solved {
        cost_after: cost(edges, priors, &poses),
        prior_residuals,
        poses,
        covariance,
        cost_before,
        iterations,
        residuals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64, yaw_deg: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
        )
    }

    /// A square loop of four legs, 10 m each, turning 90° at every
    /// station; the odometry's legs each turn 0.5° too far. Chained, the
    /// last station lands metres off the first; with the loop closed by
    /// an edge from the last station back onto the first, the graph spreads
    /// the error and the end meets the start within centimetres.
    #[test]
    fn a_loop_closes() {
        let truth: Vec<Isometry3<f64>> = (0..5)
            .map(|k| {
                let a = (90.0 * k as f64).to_radians();
                let corner = [
                    [0.0, 0.0],
                    [10.0, 0.0],
                    [10.0, 10.0],
                    [0.0, 10.0],
                    [0.0, 0.0],
                ][k];
                pose(corner[0], corner[1], a.to_degrees())
            })
            .collect();
        let info = Matrix6::from_diagonal(&Vector6::new(1e4, 1e4, 1e4, 1e4, 1e4, 1e4));
        let mut edges = Vec::new();
        let mut chained = vec![Isometry3::identity()];
        for k in 0..4 {
            let exact = truth[k].inverse() * truth[k + 1];
            let measured = exact * pose(0.0, 0.0, 0.5);
            chained.push(chained[k] * measured);
            edges.push(Edge {
                from: k,
                to: k + 1,
                measured,
                information: info,
            });
        }
        let off =
            |p: &[Isometry3<f64>]| (p[4].translation.vector - truth[4].translation.vector).norm();
        assert!(off(&chained) > 0.2, "{}", off(&chained));
        // Without the loop the graph is the chain.
        let open = optimise(&chained, &edges).unwrap();
        assert!((off(&open.poses) - off(&chained)).abs() < 1e-6);
        edges.push(Edge {
            from: 4,
            to: 0,
            measured: Isometry3::identity(),
            information: info,
        });
        let closed = optimise(&chained, &edges).unwrap();
        assert!(off(&closed.poses) < 0.02, "{}", off(&closed.poses));
        assert!(closed.cost_after < closed.cost_before);
        // The loop's far corner is the least certain.
        let sigma =
            |k: usize| closed.covariance[k][(3, 3)].sqrt() + closed.covariance[k][(4, 4)].sqrt();
        assert!(sigma(2) > sigma(1) && sigma(2) > sigma(4) && sigma(1) > 0.0);
    }

    /// A straight chain whose edges fix nothing along it (the plain
    /// box's degenerate pairs: a weak 0.5 m trust along x) and each leg
    /// measured 0.3 m long: the positions (1 cm) pull every station onto
    /// its place and the σ along x falls to about theirs; where the edges
    /// are firm, a position 0.5 m off stands out in its residual.
    #[test]
    fn position_priors_fix_what_the_edges_leave_free() {
        let along = 1.0 / (0.5f64 * 0.5);
        let info = Matrix6::from_diagonal(&Vector6::new(1e6, 1e6, 1e6, along, 1e6, 1e6));
        let measured = pose(10.3, 0.0, 0.0);
        let edges: Vec<Edge> = (0..4)
            .map(|k| Edge {
                from: k,
                to: k + 1,
                measured,
                information: info,
            })
            .collect();
        let chained: Vec<Isometry3<f64>> =
            (0..5).map(|k| pose(10.3 * k as f64, 0.0, 0.0)).collect();
        let free = optimise(&chained, &edges).unwrap();
        assert!((free.poses[4].translation.x - 41.2).abs() < 1e-6);
        let prior = |k: usize, x: f64| PositionPrior {
            station: k,
            position: Vector3::new(x, 0.0, 0.0),
            information: Matrix3::identity() * 1e4,
        };
        let priors: Vec<PositionPrior> = (1..5).map(|k| prior(k, 10.0 * k as f64)).collect();
        let fixed = optimise_with(&chained, &edges, &priors).unwrap();
        for k in 1..5 {
            let x = fixed.poses[k].translation.x;
            assert!((x - 10.0 * k as f64).abs() < 0.01, "station {k} at {x}");
            let sigma = fixed.covariance[k][(3, 3)].sqrt();
            assert!(sigma < 0.011 && sigma < free.covariance[k][(3, 3)].sqrt() / 10.0);
        }
        assert!(fixed.prior_residuals.iter().all(|r| r.norm() < 0.01));
        // Where the edges do fix the legs (10 m each), a wrong position
        // cannot pull its station: its residual says so.
        let firm: Vec<Edge> = edges
            .iter()
            .map(|e| Edge {
                measured: pose(10.0, 0.0, 0.0),
                information: Matrix6::identity() * 1e6,
                ..e.clone()
            })
            .collect();
        let mut wrong = priors.clone();
        wrong[2].position.x += 0.5;
        let off = optimise_with(&chained, &firm, &wrong).unwrap();
        let worst = (0..4)
            .max_by(|&a, &b| {
                off.prior_residuals[a]
                    .norm()
                    .total_cmp(&off.prior_residuals[b].norm())
            })
            .unwrap();
        assert_eq!(worst, 2);
        assert!(off.prior_residuals[2].norm() > 0.2);
        assert!(matches!(
            optimise_with(&chained, &edges, &[prior(7, 0.0)]),
            Err(GraphError::BadPrior {
                prior: 0,
                station: 7,
                ..
            })
        ));
    }

    #[test]
    fn bad_graphs_get_typed_errors() {
        let info = Matrix6::identity();
        let two = [Isometry3::identity(); 2];
        let edge = |from, to| Edge {
            from,
            to,
            measured: Isometry3::identity(),
            information: info,
        };
        assert!(matches!(
            optimise(&two, &[edge(0, 2)]),
            Err(GraphError::BadEdge { edge: 0, .. })
        ));
        assert!(matches!(
            optimise(&two, &[edge(1, 1)]),
            Err(GraphError::BadEdge { .. })
        ));
        assert_eq!(optimise(&two, &[]), Err(GraphError::Unconnected(1)));
        let mut nan = edge(0, 1);
        nan.information[(0, 0)] = f64::NAN;
        assert_eq!(optimise(&two, &[nan]), Err(GraphError::NotFinite(0)));
        let mut flat = edge(0, 1);
        flat.information = Matrix6::zeros();
        assert_eq!(optimise(&two, &[flat]), Err(GraphError::Singular));
    }
}
