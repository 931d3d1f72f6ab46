//! Enclosed volume of a closed model, and the volume between two stations.
//!
//! The volume of a closed, consistently oriented surface is the sum of the
//! signed volumes of the tetrahedra each triangle spans with one reference
//! point (divergence theorem), in f64. The part of the solid on one side of
//! a plane is the same sum over the triangles clipped to that side, taken
//! about a reference point *on the plane*: the cut face the clipping opens
//! lies in the plane, so its tetrahedra are flat and add nothing, and need
//! not be built. The volume between two stations is the difference of two
//! such half-space volumes.

use crate::mesh::{mesh_topology, MeshError};

/// Why a volume could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VolumeError {
    /// The mesh is not closed: its volume is not defined.
    #[error(
        "the mesh is open ({boundary_edges} boundary edges, {nonmanifold_edges} non-manifold \
         edges, {orientation_conflicts} orientation conflicts): it encloses no volume; close it \
         first (`oramg close`)"
    )]
    Open {
        /// Edges used by one triangle.
        boundary_edges: usize,
        /// Edges used by more than two triangles.
        nonmanifold_edges: usize,
        /// Edges used twice in the same direction.
        orientation_conflicts: usize,
    },
    /// The mesh is inconsistent.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The stations are not finite or `from` is after `to`.
    #[error("the stations must be finite and --from ({from}) at most --to ({to})")]
    BadStations {
        /// First station.
        from: f64,
        /// Last station.
        to: f64,
    },
    /// A cutting plane of [`volume_within`] is not finite.
    #[error("a cutting plane's normal and offset must be finite numbers")]
    BadCut,
}

use super::vec3::{cross, dot, sub, widen, V3};

/// Checks that the mesh is closed (as `oramg stats` tells it).
pub fn check_closed(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<(), VolumeError> {
    let s = mesh_topology(vertices.len(), triangles)?;
    let closed = !triangles.is_empty()
        && s.boundary_edges == 0
        && s.nonmanifold_edges == 0
        && s.orientation_conflicts == 0;
    if closed {
        Ok(())
    } else {
        Err(VolumeError::Open {
            boundary_edges: s.boundary_edges,
            nonmanifold_edges: s.nonmanifold_edges,
            orientation_conflicts: s.orientation_conflicts,
        })
    }
}

/// The signed tetrahedron sum about the mean vertex (no closedness check;
/// the indices must be valid).
pub fn signed_volume(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> f64 {
    // About a point near the mesh, so the terms stay small.
    let mut c = [0.0; 3];
    for v in vertices {
        c = [
            c[0] + f64::from(v[0]),
            c[1] + f64::from(v[1]),
            c[2] + f64::from(v[2]),
        ];
    }
    let n = vertices.len().max(1) as f64;
    let c = c.map(|x| x / n);
    triangles
        .iter()
        .map(|t| {
            let [a, b, d] = t.map(|i| sub(widen(vertices[i as usize]), c));
            dot(a, cross(b, d)) / 6.0
        })
        .sum()
}

/// The enclosed volume of a closed mesh, m³.
pub fn enclosed_volume(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<f64, VolumeError> {
    check_closed(vertices, triangles)?;
    Ok(signed_volume(vertices, triangles))
}

/// The volume of the solid on the side `normal · x >= offset` of a plane
/// (`normal` a unit vector); the mesh must be closed (not checked here).
pub fn volume_above(vertices: &[[f32; 3]], triangles: &[[u32; 3]], normal: V3, offset: f64) -> f64 {
    let o = normal.map(|c| c * offset);
    let mut sum = 0.0;
    for t in triangles {
        let p = t.map(|i| sub(widen(vertices[i as usize]), o));
        let d = p.map(|q| dot(q, normal));
        // Sutherland–Hodgman against one plane: at most four corners.
        let mut poly: [V3; 4] = [[0.0; 3]; 4];
        let mut n = 0;
        for k in 0..3 {
            let (a, b) = (p[k], p[(k + 1) % 3]);
            let (da, db) = (d[k], d[(k + 1) % 3]);
            if da >= 0.0 {
                poly[n] = a;
                n += 1;
            }
            if (da >= 0.0) != (db >= 0.0) {
                let s = da / (da - db);
                poly[n] = [
                    a[0] + s * (b[0] - a[0]),
                    a[1] + s * (b[1] - a[1]),
                    a[2] + s * (b[2] - a[2]),
                ];
                n += 1;
            }
        }
        for k in 1..n.saturating_sub(1) {
            sum += dot(poly[0], cross(poly[k], poly[k + 1])) / 6.0;
        }
    }
    sum
}

/// The volume of a closed mesh between the planes `normal · x = from` and
/// `normal · x = to` (`normal` a unit vector, `from <= to`), m³.
pub fn volume_between(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normal: V3,
    from: f64,
    to: f64,
) -> Result<f64, VolumeError> {
    if !(from.is_finite() && to.is_finite()) || from > to {
        return Err(VolumeError::BadStations { from, to });
    }
    check_closed(vertices, triangles)?;
    // Planes beyond the model cut nothing: clamped to its extent along the
    // normal, the two half-space sums are taken about points near the
    // model, so far-off stations (±1e16 m) neither cancel to 0 nor
    // overflow to NaN.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vertices {
        let d = dot(widen(*v), normal);
        (lo, hi) = (lo.min(d), hi.max(d));
    }
    let (from, to) = (from.max(lo), to.min(hi));
    if from >= to {
        return Ok(0.0);
    }
    Ok(volume_above(vertices, triangles, normal, from)
        - volume_above(vertices, triangles, normal, to))
}

/// The volume of a closed mesh less what lies beyond each of `cuts`:
/// `(normal, offset)` removes the part on `normal · x >= offset` (`normal`
/// a unit vector), m³. The removed parts must not overlap (two cuts at
/// the two ends of a gallery, as [`crate::survey::section::FullySeen::cuts`]
/// gives them): for two parallel planes it is [`volume_between`]; for the
/// end planes of a centreline's stretch, which are not parallel, it is the
/// model between them as long as they do not meet inside it.
pub fn volume_within(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    cuts: &[(V3, f64)],
) -> Result<f64, VolumeError> {
    let whole = enclosed_volume(vertices, triangles)?;
    let mut kept = whole;
    for &(normal, offset) in cuts {
        if !offset.is_finite() || normal.iter().any(|c| !c.is_finite()) {
            return Err(VolumeError::BadCut);
        }
        kept -= volume_above(vertices, triangles, normal, offset);
    }
    Ok(kept)
}

/// The volume of a closed mesh between two planes that need not be
/// parallel: the part on `lower.0 · x >= lower.1` and on `upper.0 · x <=
/// upper.1` (unit normals; `None`: unbounded that way), m³ — a slab of a
/// traverse between the planes square to its centreline. Where the two
/// planes meet, what lies beyond both of them (a wedge) is counted back
/// once ([`volume_within`] would take it away twice).
pub fn volume_in_slab(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    lower: Option<(V3, f64)>,
    upper: Option<(V3, f64)>,
) -> Result<f64, VolumeError> {
    let below = lower.map(|(n, o)| (n.map(|c| -c), -o));
    let cuts: Vec<(V3, f64)> = below.into_iter().chain(upper).collect();
    let mut kept = volume_within(vertices, triangles, &cuts)?;
    if let [a, b] = cuts[..] {
        kept += volume_beyond_both(vertices, triangles, a, b);
    }
    Ok(kept)
}

/// The volume of a closed mesh on `a.0 · x >= a.1` and on `b.0 · x >= b.1`
/// together, m³: each triangle clipped to both half-spaces, tetrahedra to
/// a point on both planes (so their caps add nothing). 0 where no vertex
/// lies beyond both (parallel planes bounding a slab, or a wedge the
/// model does not reach).
fn volume_beyond_both(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    a: (V3, f64),
    b: (V3, f64),
) -> f64 {
    let beyond = |p: V3| dot(p, a.0) >= a.1 && dot(p, b.0) >= b.1;
    if !vertices.iter().any(|v| beyond(widen(*v))) {
        return 0.0;
    }
    let line = cross(a.0, b.0);
    let ll = dot(line, line);
    if ll < 1e-18 {
        // Parallel planes: the half-spaces nest, the inner one is the
        // region beyond both.
        let (n, o) = if dot(a.0, b.0) > 0.0 {
            if a.1 * dot(a.0, b.0) >= b.1 {
                a
            } else {
                b
            }
        } else {
            return 0.0;
        };
        return volume_above(vertices, triangles, n, o);
    }
    // The point of both planes nearest the origin of the line's
    // parametrisation: p = (o_a (n_b × l) + o_b (l × n_a)) / |l|².
    let origin = {
        let p = cross(b.0, line).map(|c| c * a.1);
        let q = cross(line, a.0).map(|c| c * b.1);
        [0, 1, 2].map(|k| (p[k] + q[k]) / ll)
    };
    let planes = [a, b];
    let mut sum = 0.0;
    for t in triangles {
        let mut poly: Vec<V3> = t
            .iter()
            .map(|&i| sub(widen(vertices[i as usize]), origin))
            .collect();
        for (n, o) in planes {
            let o = o - dot(n, origin);
            let mut next = Vec::with_capacity(poly.len() + 1);
            for k in 0..poly.len() {
                let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
                let (dp, dq) = (dot(p, n) - o, dot(q, n) - o);
                if dp >= 0.0 {
                    next.push(p);
                }
                if (dp >= 0.0) != (dq >= 0.0) {
                    let s = dp / (dp - dq);
                    next.push([0, 1, 2].map(|c| p[c] + s * (q[c] - p[c])));
                }
            }
            poly = next;
            if poly.len() < 3 {
                break;
            }
        }
        for k in 1..poly.len().saturating_sub(1) {
            sum += dot(poly[0], cross(poly[k], poly[k + 1])) / 6.0;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube [0,1]³, wound outwards.
    fn cube() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        crate::mesh::test_box([0.0; 3], [1.0; 3])
    }

    /// The unit cube between two planes that meet: the exact prism, with
    /// the wedge beyond both counted once.
    #[test]
    fn a_slab_between_planes_that_meet() {
        let (v, t) = cube();
        let s = 0.5f64.sqrt();
        // x >= 0.25, and below the plane through (0.75, 0) turned 45°
        // about z: x + y <= 0.75 + 0 → the part x ≥ 0.25, x + y ≤ 0.75.
        let lower = ([1.0, 0.0, 0.0], 0.25);
        let upper = ([s, s, 0.0], 0.75 * s);
        let got = volume_in_slab(&v, &t, Some(lower), Some(upper)).unwrap();
        // The triangle 0.25 ≤ x, y ≥ 0, x + y ≤ 0.75: legs 0.5 → area 0.125.
        assert!((got - 0.125).abs() < 1e-9, "{got}");
        // Parallel planes: a plain slab; one side only: a half-space.
        let got = volume_in_slab(&v, &t, Some(lower), Some(([1.0, 0.0, 0.0], 0.5))).unwrap();
        assert!((got - 0.25).abs() < 1e-9, "{got}");
        let got = volume_in_slab(&v, &t, None, Some(([1.0, 0.0, 0.0], 0.5))).unwrap();
        assert!((got - 0.5).abs() < 1e-9, "{got}");
        assert!((volume_in_slab(&v, &t, None, None).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_cube_and_its_slabs() {
        let (v, t) = cube();
        assert!((enclosed_volume(&v, &t).unwrap() - 1.0).abs() < 1e-12);
        let s = 0.5f64.sqrt();
        for (normal, from, to, want) in [
            ([1.0, 0.0, 0.0], 0.25, 0.75, 0.5),
            ([0.0, 0.0, 1.0], -3.0, 0.1, 0.1),
            ([0.0, 1.0, 0.0], 2.0, 3.0, 0.0),
            // Diagonal: the slab 0 ≤ (x + y)/√2 ≤ 1/√2 is half the cube.
            ([s, s, 0.0], 0.0, s, 0.5),
        ] {
            let got = volume_between(&v, &t, normal, from, to).unwrap();
            assert!((got - want).abs() < 1e-9, "{normal:?}: {got} vs {want}");
        }
        // Stations far beyond the model: the whole cube, not 0 or NaN.
        for far in [1e16, 1e300, f64::MAX] {
            let got = volume_between(&v, &t, [1.0, 0.0, 0.0], -far, far).unwrap();
            assert!((got - 1.0).abs() < 1e-12, "±{far}: {got}");
            let got = volume_between(&v, &t, [1.0, 0.0, 0.0], far / 2.0, far).unwrap();
            assert_eq!(got, 0.0, "{far}");
        }
        assert!(matches!(
            volume_between(&v, &t, [1.0, 0.0, 0.0], 1.0, 0.0),
            Err(VolumeError::BadStations { .. })
        ));
        // Two cuts at the ends of a slab: the slab's volume; a cut that is
        // not a number is refused.
        let x = [1.0, 0.0, 0.0];
        let within = volume_within(&v, &t, &[([-1.0, 0.0, 0.0], -0.25), (x, 0.75)]).unwrap();
        assert!((within - 0.5).abs() < 1e-12, "{within}");
        assert_eq!(
            volume_within(&v, &t, &[]).unwrap(),
            enclosed_volume(&v, &t).unwrap()
        );
        assert!(matches!(
            volume_within(&v, &t, &[(x, f64::NAN)]),
            Err(VolumeError::BadCut)
        ));
        let open: Vec<[u32; 3]> = t[1..].to_vec();
        assert!(matches!(
            enclosed_volume(&v, &open),
            Err(VolumeError::Open {
                boundary_edges: 3,
                ..
            })
        ));
    }
}
