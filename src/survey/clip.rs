//! A closed mesh clipped to a half-space and capped where it was cut, so
//! that what is left is closed again: a traverse's slab as a solid of its
//! own, which `oramg volume` and `oramg section` measure directly.
//!
//! **Clipping.** Each vertex's signed distance `d = n · v − offset` says
//! which side it is on (kept where `d ≥ 0`). A triangle wholly kept stays;
//! one wholly beyond goes; one the plane crosses keeps its part (one or
//! two triangles, its orientation kept), each crossing edge cut once at
//! the same new vertex for both triangles that share it, so the cut
//! surface's border is a set of closed loops of shared vertices.
//!
//! **Capping.** The cut leaves each loop's edges in one triangle only. Each
//! loop is capped by a fan from its centroid (in the plane), its
//! triangles running the loop's edges the other way: every edge is then
//! in two triangles, oriented outward. A fan from any point of the plane
//! bounds the same signed area as any other triangulation of the loop, so
//! the volume is exact whatever the loop's shape (a loop round a pillar
//! gives a fan of the other orientation, which takes the pillar out).

use std::collections::HashMap;

use super::vec3::{dot, widen, V3};

/// A clipped, capped mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clipped {
    /// Vertices: the kept ones, the cut ones, then the caps' centres.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles: the kept (and cut) ones, then the caps'.
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle, the input triangle it is (part of); `None` for
    /// a cap's.
    pub origin: Vec<Option<u32>>,
}

/// `vertices`/`triangles` (a closed mesh) clipped to `normal · x ≥ offset`
/// (`normal` a unit vector) and capped (see the module documentation).
pub fn clip_closed(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normal: V3,
    offset: f64,
) -> Clipped {
    let d: Vec<f64> = vertices
        .iter()
        .map(|v| dot(widen(*v), normal) - offset)
        .collect();
    let mut out = Clipped::default();
    // Kept input vertices, renumbered when first used.
    let mut kept = vec![u32::MAX; vertices.len()];
    let mut keep = |i: u32, out: &mut Clipped| -> u32 {
        let k = &mut kept[i as usize];
        if *k == u32::MAX {
            *k = out.vertices.len() as u32;
            out.vertices.push(vertices[i as usize]);
        }
        *k
    };
    // The cut vertex of each crossing edge, by its ends (lower first).
    let mut cuts: HashMap<(u32, u32), u32> = HashMap::new();
    let mut cut = |a: u32, b: u32, out: &mut Clipped| -> u32 {
        let key = (a.min(b), a.max(b));
        *cuts.entry(key).or_insert_with(|| {
            let (p, q) = (
                widen(vertices[key.0 as usize]),
                widen(vertices[key.1 as usize]),
            );
            let (dp, dq) = (d[key.0 as usize], d[key.1 as usize]);
            let t = dp / (dp - dq);
            let x = [0, 1, 2].map(|c| (p[c] + t * (q[c] - p[c])) as f32);
            out.vertices.push(x);
            out.vertices.len() as u32 - 1
        })
    };
    for (t, tri) in triangles.iter().enumerate() {
        let inside = tri.map(|i| d[i as usize] >= 0.0);
        let n = inside.iter().filter(|&&k| k).count();
        let origin = Some(t as u32);
        match n {
            3 => {
                let m = tri.map(|i| keep(i, &mut out));
                out.triangles.push(m);
                out.origin.push(origin);
            }
            0 => {}
            _ => {
                // Rotated so that the lone vertex (kept or dropped) is first.
                let lone = (0..3).find(|&k| inside[k] == (n == 1)).unwrap_or(0);
                let (a, b, c) = (tri[lone], tri[(lone + 1) % 3], tri[(lone + 2) % 3]);
                let (ab, ca) = (cut(a, b, &mut out), cut(c, a, &mut out));
                if n == 1 {
                    // Only `a` is kept: the triangle a, ab, ca.
                    let a = keep(a, &mut out);
                    out.triangles.push([a, ab, ca]);
                    out.origin.push(origin);
                } else {
                    // `a` alone is dropped: the quad ab, b, c, ca.
                    let (b, c) = (keep(b, &mut out), keep(c, &mut out));
                    out.triangles.push([ab, b, c]);
                    out.triangles.push([ab, c, ca]);
                    out.origin.extend([origin, origin]);
                }
            }
        }
    }
    cap(&mut out);
    out
}

/// Caps every loop of edges used once (see the module documentation).
fn cap(out: &mut Clipped) {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &out.triangles {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    // Each border edge a → b wants b → a in the cap: from b the cap's
    // loop goes on to a.
    let mut next: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut border: Vec<(u32, u32)> = directed
        .keys()
        .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
        .copied()
        .collect();
    border.sort_unstable();
    for &(a, b) in &border {
        next.entry(b).or_default().push(a);
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    for start in starts {
        while let Some(first) = next.get_mut(&start).and_then(Vec::pop) {
            let mut ring = vec![start, first];
            let mut at = first;
            while at != start {
                let Some(step) = next.get_mut(&at).and_then(Vec::pop) else {
                    break;
                };
                ring.push(step);
                at = step;
            }
            if ring.last() != Some(&start) || ring.len() < 4 {
                // An open chain (the input was not closed) or a degenerate
                // loop: nothing to cap.
                continue;
            }
            ring.pop();
            let mut centre = [0.0f64; 3];
            for &v in &ring {
                let p = widen(out.vertices[v as usize]);
                for c in 0..3 {
                    centre[c] += p[c] / ring.len() as f64;
                }
            }
            let c = out.vertices.len() as u32;
            out.vertices.push(centre.map(|x| x as f32));
            for k in 0..ring.len() {
                out.triangles.push([c, ring[k], ring[(k + 1) % ring.len()]]);
                out.origin.push(None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::volume::{check_closed, enclosed_volume, volume_above};

    /// A UV sphere of radius 2 (closed, outward).
    fn sphere() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (rings, segments) = (24u32, 48u32);
        let mut v = vec![[0.0, 0.0, 2.0f32]];
        for r in 1..rings {
            let th = std::f64::consts::PI * f64::from(r) / f64::from(rings);
            for s in 0..segments {
                let ph = std::f64::consts::TAU * f64::from(s) / f64::from(segments);
                v.push([
                    (2.0 * th.sin() * ph.cos()) as f32,
                    (2.0 * th.sin() * ph.sin()) as f32,
                    (2.0 * th.cos()) as f32,
                ]);
            }
        }
        v.push([0.0, 0.0, -2.0]);
        let at = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
        let mut t = Vec::new();
        for s in 0..segments {
            t.push([0, at(1, s), at(1, s + 1)]);
        }
        for r in 1..rings - 1 {
            for s in 0..segments {
                t.push([at(r, s), at(r + 1, s), at(r + 1, s + 1)]);
                t.push([at(r, s), at(r + 1, s + 1), at(r, s + 1)]);
            }
        }
        let south = v.len() as u32 - 1;
        for s in 0..segments {
            t.push([south, at(rings - 1, s + 1), at(rings - 1, s)]);
        }
        (v, t)
    }

    /// Clipped by planes at several offsets and tilts, the sphere stays
    /// closed and its volume is the half-space's volume of the whole.
    #[test]
    fn a_clipped_sphere_is_closed_with_the_half_spaces_volume() {
        let (v, t) = sphere();
        check_closed(&v, &t).unwrap();
        for (normal, offset) in [
            ([1.0, 0.0, 0.0], 0.0),
            ([0.0, 0.6, 0.8], 0.7),
            ([0.0, 0.0, -1.0], 1.5),
            ([0.0, 0.0, 1.0], -1.0),
        ] {
            let c = clip_closed(&v, &t, normal, offset);
            check_closed(&c.vertices, &c.triangles).unwrap();
            let got = enclosed_volume(&c.vertices, &c.triangles).unwrap();
            let want = volume_above(&v, &t, normal, offset);
            assert!(
                (got - want).abs() < 1e-4 * want.abs().max(1.0),
                "{normal:?} {offset}: {got} vs {want}"
            );
            assert_eq!(c.origin.len(), c.triangles.len());
            assert!(c.origin.iter().any(Option::is_none));
        }
        // Two cuts in turn: a slab, closed.
        let c = clip_closed(&v, &t, [1.0, 0.0, 0.0], -0.5);
        let c = clip_closed(&c.vertices, &c.triangles, [-1.0, 0.0, 0.0], -0.5);
        check_closed(&c.vertices, &c.triangles).unwrap();
        let got = enclosed_volume(&c.vertices, &c.triangles).unwrap();
        let want = volume_above(&v, &t, [1.0, 0.0, 0.0], -0.5)
            - volume_above(&v, &t, [1.0, 0.0, 0.0], 0.5);
        assert!((got - want).abs() < 1e-4 * want, "{got} vs {want}");
        // A plane missing the mesh: all of it, or nothing.
        assert_eq!(
            clip_closed(&v, &t, [1.0, 0.0, 0.0], -5.0).triangles.len(),
            t.len()
        );
        assert!(clip_closed(&v, &t, [1.0, 0.0, 0.0], 5.0)
            .triangles
            .is_empty());
    }
}
