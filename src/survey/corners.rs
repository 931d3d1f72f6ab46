//! Corner reconstruction (`section --corners`): where a section's outline
//! runs over triangles that bridge two walls (a side wall and an end wall,
//! a floor and a wall), the chord between their samples cuts the corner;
//! the walls on either side are well sampled planes, so the outline is
//! moved out onto them instead.
//!
//! Each vertex gets a *wall normal*: the normal of its incident triangles
//! that do not bridge a crease (their corners' vertex normals within
//! [`CREASE_DEG`] of each other), where they agree within
//! [`WALL_SPREAD_DEG`] — a plane well sampled around the vertex. A profile
//! point on a crease triangle (or between one and its neighbour) that
//! lies inside every wall plane of the two triangles' corners (a convex
//! corner of the void: the chord runs inside it) is moved outwards onto
//! the nearest of those walls that face the way the triangles do (square
//! to the wall within the section's plane), at most half the triangles'
//! longest edge. Where two consecutive moved points land on different walls, the
//! walls' corner in the section's plane is put between them. Concave
//! corners (a pillar's edge seen from the void) and rough rock (wall
//! normals that disagree) are left as they are.

use super::section::{Profile, Section, CREASE_DEG};
use super::vec3::{add, cross, dot, norm, sub, unit, widen, V3};

/// Incident non-crease triangles of a vertex whose normals are more than
/// this far apart (degrees) do not make a plane: no wall normal there.
pub const WALL_SPREAD_DEG: f64 = 6.0;

/// How far a point may be inside a wall plane and still count as inside
/// it, m (range noise on the samples the plane passes through).
const INSIDE_SLACK_M: f64 = 0.01;

/// Whether triangle `t`'s corners' vertex normals differ by more than
/// [`CREASE_DEG`] (a crease runs through it).
fn is_crease(t: &[u32; 3], normals: &[V3]) -> bool {
    let n: Vec<V3> = t
        .iter()
        .filter_map(|&v| normals.get(v as usize).copied().and_then(unit))
        .collect();
    if n.len() != 3 {
        return false;
    }
    let limit = CREASE_DEG.to_radians().cos();
    dot(n[0], n[1]) < limit || dot(n[1], n[2]) < limit || dot(n[0], n[2]) < limit
}

/// Whether triangle `t` bridges two walls: a crease runs through it
/// ([`is_crease`]), or its corners' wall normals, or its own normal and
/// one of theirs, are more than [`CREASE_DEG`] apart.
fn bridges(t: &[u32; 3], vertices: &[[f32; 3]], normals: &[V3], walls: &[Option<V3>]) -> bool {
    if is_crease(t, normals) {
        return true;
    }
    let limit = CREASE_DEG.to_radians().cos();
    let w: Vec<V3> = t
        .iter()
        .filter_map(|&v| walls.get(v as usize).copied().flatten())
        .collect();
    let face = face_normal(vertices, t);
    w.iter().enumerate().any(|(i, a)| {
        w[i + 1..].iter().any(|b| dot(*a, *b) < limit) || face.is_some_and(|f| dot(f, *a) < limit)
    })
}

fn face_normal(vertices: &[[f32; 3]], t: &[u32; 3]) -> Option<V3> {
    let p = t.map(|i| vertices.get(i as usize).map(|v| widen(*v)));
    let [Some(a), Some(b), Some(c)] = p else {
        return None;
    };
    unit(cross(sub(b, a), sub(c, a)))
}

/// Each vertex's wall normal (see the module documentation), `None` where
/// its surroundings are no plane: the mean normal of its faces that no
/// crease runs through ([`is_crease`]), where there are two or more and
/// they agree within [`WALL_SPREAD_DEG`]. `normals` are the mesh's
/// [`super::section::vertex_normals`].
pub fn wall_normals(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normals: &[V3],
) -> Vec<Option<V3>> {
    let mut sum = vec![[0.0; 3]; vertices.len()];
    let mut faces: Vec<Vec<V3>> = vec![Vec::new(); vertices.len()];
    for t in triangles {
        if is_crease(t, normals) {
            continue;
        }
        let Some(n) = face_normal(vertices, t) else {
            continue;
        };
        for &v in t {
            if let Some(s) = sum.get_mut(v as usize) {
                *s = add(*s, n, 1.0);
                faces[v as usize].push(n);
            }
        }
    }
    let spread = WALL_SPREAD_DEG.to_radians().cos();
    sum.iter()
        .zip(&faces)
        .map(|(s, f)| {
            let n = unit(*s)?;
            (f.len() >= 2 && f.iter().all(|m| dot(*m, n) >= spread)).then_some(n)
        })
        .collect()
}

/// `section` with its corners reconstructed (see the module
/// documentation); the profiles' areas, perimeters and extents follow the
/// moved points.
pub fn reconstruct(
    section: &Section,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normals: &[V3],
    walls: &[Option<V3>],
) -> Section {
    let mut out = section.clone();
    out.profiles = section
        .profiles
        .iter()
        .map(|p| reconstruct_profile(section, p, vertices, triangles, normals, walls))
        .collect();
    out
}

/// Most stations [`corner_volume`] samples: over a longer model its
/// spacing grows past [`CORNER_STEP_M`].
pub const MAX_CORNER_STATIONS: f64 = 20_000.0;

/// Spacing of [`corner_volume`]'s stations, m (finer than a section's
/// 0.5 m: the corners an end wall makes with the side walls lie within
/// half a metre of it).
pub const CORNER_STEP_M: f64 = 0.1;

/// The volume the corner reconstruction adds to a closed model along
/// `axis` between stations `from..to` (the model's whole extent where
/// `None`), m³: each station's area added by [`reconstruct`] integrated
/// along the axis (trapezoids between stations [`CORNER_STEP_M`] apart,
/// the added area held from the outermost station to the model's end,
/// where no plane cuts it). With it, `volume` measures what `section`'s
/// reconstructed outlines integrate to (the chords across a side wall's
/// corner with an end wall left out ~4.5 % of the half metre before it).
pub fn corner_volume(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    axis: &super::section::Axis,
    range: Option<(f64, f64)>,
) -> Result<f64, super::section::SectionError> {
    let (lo, hi) = axis.extent(vertices);
    let (lo, hi) = match range {
        Some((a, b)) => (lo.max(a.min(b)), hi.min(a.max(b))),
        None => (lo, hi),
    };
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return Ok(0.0);
    }
    let step = CORNER_STEP_M.max((hi - lo) / MAX_CORNER_STATIONS);
    let normals = super::section::vertex_normals(vertices, triangles);
    let walls = wall_normals(vertices, triangles, &normals);
    let stations = super::section::sections(vertices, triangles, axis, step)?;
    let added: Vec<(f64, f64)> = stations
        .iter()
        .filter(|s| s.station_m > lo && s.station_m < hi)
        .map(|s| {
            let moved = reconstruct(s, vertices, triangles, &normals, &walls);
            (s.station_m, moved.area_m2() - s.area_m2())
        })
        .collect();
    let (Some(first), Some(last)) = (added.first(), added.last()) else {
        return Ok(0.0);
    };
    let between: f64 = added
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    Ok(between + first.1 * (first.0 - lo) + last.1 * (hi - last.0))
}

/// The wall plane a point was moved onto: `(vertex, normal)`.
type Landing = Option<(u32, V3)>;

fn reconstruct_profile(
    s: &Section,
    p: &Profile,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normals: &[V3],
    walls: &[Option<V3>],
) -> Profile {
    let n = p.points.len();
    if n < 3 || p.triangles.len() != n {
        return p.clone();
    }
    let tri = |k: usize| triangles.get(p.triangles[k % n] as usize);
    let mut moved: Vec<(V3, Landing)> = Vec::with_capacity(n);
    for i in 0..n {
        // Point i ends segment i − 1 and starts segment i.
        let (before, after) = (tri(i + n - 1), tri(i));
        let (Some(before), Some(after)) = (before, after) else {
            moved.push((p.points[i], None));
            continue;
        };
        if !bridges(before, vertices, normals, walls) && !bridges(after, vertices, normals, walls) {
            moved.push((p.points[i], None));
            continue;
        }
        moved.push(move_out(s, p.points[i], [before, after], vertices, walls));
    }
    let mut points = Vec::with_capacity(n + 8);
    let mut on = Vec::with_capacity(n + 8);
    for i in 0..n {
        let (q, landed) = moved[i];
        points.push(q);
        on.push(p.triangles[i]);
        let (r, next) = moved[(i + 1) % n];
        if let (Some((a, na)), Some((b, nb))) = (landed, next) {
            if a != b && dot(na, nb) < CREASE_DEG.to_radians().cos() {
                if let Some(x) = corner_between(
                    s,
                    q,
                    r,
                    (widen(vertices[a as usize]), na),
                    (widen(vertices[b as usize]), nb),
                ) {
                    points.push(x);
                    on.push(p.triangles[i]);
                }
            }
        }
    }
    Profile::measured(points, on, s)
}

/// Point `q` moved out onto the first wall plane of the corners of
/// `tris`, or left where it is.
fn move_out(
    s: &Section,
    q: V3,
    tris: [&[u32; 3]; 2],
    vertices: &[[f32; 3]],
    walls: &[Option<V3>],
) -> (V3, Landing) {
    let mean = tris
        .iter()
        .filter_map(|t| face_normal(vertices, t))
        .fold([0.0; 3], |m, f| add(m, f, 1.0));
    let in_plane = sub(mean, s.normal.map(|c| c * dot(mean, s.normal)));
    let Some(d) = unit(in_plane) else {
        return (q, None);
    };
    let reach = tris
        .iter()
        .flat_map(|t| {
            let c = t.map(|i| widen(vertices[i as usize]));
            [
                norm(sub(c[0], c[1])),
                norm(sub(c[1], c[2])),
                norm(sub(c[0], c[2])),
            ]
        })
        .fold(0.0, f64::max)
        / 2.0;
    let mut best: Option<(f64, u32, V3, V3)> = None;
    for t in tris {
        for &v in t {
            let Some(Some(nv)) = walls.get(v as usize) else {
                continue;
            };
            let pv = widen(vertices[v as usize]);
            let inside = dot(*nv, sub(q, pv));
            if inside > INSIDE_SLACK_M {
                // Outside one wall: a concave corner, or walls that do not
                // bound the void here.
                return (q, None);
            }
            // Onto the wall square to it within the section's plane, so a
            // point is not carried past a neighbouring wall whose samples
            // gave no plane.
            let Some(onto) = unit(sub(*nv, s.normal.map(|c| c * dot(*nv, s.normal)))) else {
                continue;
            };
            let towards = dot(*nv, onto);
            if towards <= 0.2 || dot(onto, d) <= 0.2 {
                continue;
            }
            let t_hit = (-inside / towards).max(0.0);
            if best.is_none_or(|b| t_hit < b.0) {
                best = Some((t_hit, v, *nv, onto));
            }
        }
    }
    match best {
        Some((t, v, nv, onto)) if t <= reach => (add(q, onto, t), Some((v, nv))),
        _ => (q, None),
    }
}

/// Where the two wall planes meet in the section's plane, if that corner
/// lies outwards of the segment `q`–`r` and no farther from it than the
/// segment is long.
fn corner_between(s: &Section, q: V3, r: V3, a: (V3, V3), b: (V3, V3)) -> Option<V3> {
    // Solve n_a·x = n_a·p_a, n_b·x = n_b·p_b, N·x = N·point.
    let (na, nb, ns) = (a.1, b.1, s.normal);
    let det = dot(na, cross(nb, ns));
    if det.abs() < 1e-6 {
        return None;
    }
    let (da, db, ds) = (dot(na, a.0), dot(nb, b.0), dot(ns, s.point));
    let x = add(
        add(cross(nb, ns).map(|c| c * da), cross(ns, na), db),
        cross(na, nb),
        ds,
    )
    .map(|c| c / det);
    let length = norm(sub(r, q));
    let mid = add(q, sub(r, q), 0.5);
    let outward = add(na, nb, 1.0);
    (norm(sub(x, mid)) <= length && dot(sub(x, mid), outward) > 0.0).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::section::{cut, vertex_normals};

    /// A 4 × 3 m gallery sampled every metre round and every 2 m along
    /// (rings from x = −10 to 8),
    /// whose last ring is joined to an end wall at x = 10 through a rim (a scan's last side-wall samples meet the end
    /// wall's first ones across the corner, the rim at half the size).
    fn gallery_with_end_wall() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let mut rim: Vec<[f64; 2]> = Vec::new();
        let corners = [[-2.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-2.0, 2.0]];
        for k in 0..4 {
            let (a, b): ([f64; 2], [f64; 2]) = (corners[k], corners[(k + 1) % 4]);
            let steps = ((b[0] - a[0]).abs() + (b[1] - a[1]).abs()).round() as usize;
            for i in 0..steps {
                let t = i as f64 / steps as f64;
                rim.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        let m = rim.len() as u32;
        let mut v: Vec<[f32; 3]> = Vec::new();
        let rings: Vec<f64> = (-5..=4).map(|k| f64::from(2 * k)).collect();
        for &x in &rings {
            for p in &rim {
                v.push([x as f32, p[0] as f32, p[1] as f32]);
            }
        }
        for p in &rim {
            let (y, z) = (0.5 * p[0], 0.5 + 0.5 * (p[1] - 0.5));
            v.push([10.0, y as f32, z as f32]);
        }
        let (c0, c1) = (v.len() as u32, v.len() as u32 + 1);
        v.push([-10.0, 0.0, 0.5]);
        v.push([10.0, 0.0, 0.5]);
        let mut t = Vec::new();
        let last = rings.len() as u32; // the inset rim is ring `last`
        for r in 0..last {
            for k in 0..m {
                let (a, b) = (r * m + k, r * m + (k + 1) % m);
                let (c, d) = (a + m, b + m);
                t.push([a, c, d]);
                t.push([a, d, b]);
            }
        }
        for k in 0..m {
            t.push([c0, k, (k + 1) % m]);
            t.push([c1, last * m + (k + 1) % m, last * m + k]);
        }
        // Outward winding: flip all if the volume came out negative.
        if crate::survey::volume::signed_volume(&v, &t) < 0.0 {
            for tri in &mut t {
                tri.swap(1, 2);
            }
        }
        (v, t)
    }

    #[test]
    fn a_corner_cut_by_chords_is_reconstructed_onto_its_walls() {
        let (v, t) = gallery_with_end_wall();
        crate::survey::volume::check_closed(&v, &t).unwrap();
        let normals = vertex_normals(&v, &t);
        let walls = wall_normals(&v, &t, &normals);
        // Mid-wall vertices have their wall, the rectangle's corners none.
        // (Ring 5, at x = 0: its vertex 1 is on the floor, 0 a corner.)
        let floor = walls[5 * 14 + 1].expect("a wall normal");
        assert!((floor[2] + 1.0).abs() < 1e-12, "{floor:?}");
        assert_eq!(walls[5 * 14], None);
        // Halfway between the last ring and the end wall the chords cut
        // the section to 3/4 of the gallery's size (12 m² on the walls).
        let s = cut(&v, &t, [1.0, 0.0, 0.0], [9.0, 0.0, 0.0], 9.0).unwrap();
        let chords = s.area_m2();
        assert!((chords - 12.0 * 0.75 * 0.75).abs() < 0.05, "{chords}");
        let r = reconstruct(&s, &v, &t, &normals, &walls);
        // The side walls' last samples give their planes and the outline
        // is moved onto them; the floor's and roof's last samples have
        // normals bent past the crease angle by the bridging triangles
        // (too few samples across), so there it stays. Never past a wall.
        let area = r.area_m2();
        assert!(
            area > chords + 1.0 && area <= 12.0 + 1e-9,
            "{area} (chords {chords})"
        );
        for p in &r.profiles[0].points {
            assert!(
                p[1].abs() <= 2.0 + 1e-9 && (-1.0 - 1e-9..=2.0 + 1e-9).contains(&p[2]),
                "{p:?}"
            );
        }
        let on_side_walls = r.profiles[0]
            .points
            .iter()
            .filter(|p| (p[1].abs() - 2.0).abs() < 1e-9)
            .count();
        assert!(on_side_walls >= 6, "{:?}", r.profiles[0].points);
        // Inside the gallery, on its flat walls, nothing moves.
        let mid = cut(&v, &t, [1.0, 0.0, 0.0], [0.5, 0.0, 0.0], 0.5).unwrap();
        let same = reconstruct(&mid, &v, &t, &normals, &walls);
        assert!((same.area_m2() - mid.area_m2()).abs() < 1e-9);
        assert!((mid.area_m2() - 12.0).abs() < 1e-6);
    }
}
