//! Colour schemes shared by the mesh exports (`--color`) and the renderer:
//! a categorical palette for donuts, flag colours for seam and synthetic
//! triangles, and a blue → yellow ramp for scalar values (reflectivity,
//! distance to the ground truth).

/// Eight colours that stay apart for colour-blind readers (Okabe and
/// Ito's palette); donut `k` takes colour `k mod 8`.
const CATEGORICAL: [[u8; 3]; 8] = [
    [0, 114, 178],
    [230, 159, 0],
    [0, 158, 115],
    [204, 121, 167],
    [86, 180, 233],
    [213, 94, 0],
    [240, 228, 66],
    [120, 120, 120],
];

/// The colour of category `k` (a donut), repeating after eight.
pub fn categorical(k: usize) -> [u8; 3] {
    CATEGORICAL[k % CATEGORICAL.len()]
}

/// Colour of an unflagged (coarse, scanned) triangle.
pub const PLAIN: [u8; 3] = [190, 190, 190];
/// Colour of a flagged (seam, synthetic) triangle.
pub const FLAGGED: [u8; 3] = [213, 94, 0];

/// Control points of the scalar ramp: dark blue, teal, green, yellow
/// (close to viridis, piecewise linear so it is exact and portable).
const RAMP: [[f64; 3]; 5] = [
    [68.0, 1.0, 84.0],
    [59.0, 82.0, 139.0],
    [33.0, 145.0, 140.0],
    [94.0, 201.0, 98.0],
    [253.0, 231.0, 37.0],
];

/// The ramp colour of `t` in `0..=1` (clamped; NaN is the low end).
pub fn ramp(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (RAMP.len() - 1) as f64;
    let k = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - k as f64;
    let (a, b) = (RAMP[k], RAMP[k + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

/// Upper end of a scalar ramp: the 99th percentile of the finite values
/// (so a few bright returns do not darken everything), at least the
/// smallest positive value, 1 where there is none.
pub fn ramp_top(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 1.0;
    }
    v.sort_by(f64::total_cmp);
    let top = v[((v.len() - 1) as f64 * 0.99).round() as usize];
    if top > 0.0 {
        top
    } else {
        1.0
    }
}

/// Distance to the true surface that the error ramp's top stands for, m.
pub const ERROR_RAMP_TOP_M: f64 = 0.02;

/// Per-vertex colours of the donut of each vertex.
pub fn donut_vertex_colors(donut_of_vertex: &[u8]) -> Vec<[u8; 3]> {
    donut_of_vertex
        .iter()
        .map(|&d| categorical(usize::from(d)))
        .collect()
}

/// Per-vertex colours of a per-triangle flag: a vertex of any flagged
/// triangle is [`FLAGGED`], every other [`PLAIN`].
pub fn flag_vertex_colors(
    vertices: usize,
    triangles: &[[u32; 3]],
    flagged: impl Fn(usize) -> bool,
) -> Vec<[u8; 3]> {
    let mut colors = vec![PLAIN; vertices];
    for (k, t) in triangles.iter().enumerate() {
        if flagged(k) {
            for &i in t {
                if let Some(c) = colors.get_mut(i as usize) {
                    *c = FLAGGED;
                }
            }
        }
    }
    colors
}

/// Per-vertex colours of a scalar, ramped from 0 to `top`.
pub fn scalar_vertex_colors(values: &[f64], top: f64) -> Vec<[u8; 3]> {
    values.iter().map(|&v| ramp(v / top)).collect()
}

/// Per-vertex distance to the simulated gallery's true surface, m.
pub fn gallery_error(vertices: &[[f32; 3]]) -> Vec<f64> {
    vertices
        .iter()
        .map(|v| crate::sim::gallery::distance_to_surface(v.map(f64::from)))
        .collect()
}

/// The donut of every vertex of a meshed frame (from the plan's point
/// numbering: each vertex is one kept point).
pub fn donut_of_vertices(run: &crate::pipeline::MeshRun) -> Vec<u8> {
    let shape = run.plan.header().shape();
    let mut donuts = vec![0u8; run.executor.vertices().len()];
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if let Some(d) = donuts.get_mut(v as usize) {
            *d = shape.donut_of(p as u32) as u8;
        }
    }
    donuts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_clamps() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(ramp(-3.0), ramp(0.0));
        assert_eq!(ramp(7.0), ramp(1.0));
        assert_eq!(ramp(f64::NAN), ramp(0.0));
        assert_eq!(ramp(0.5), [33, 145, 140]);
        assert_ne!(ramp(0.3), ramp(0.6));
    }

    #[test]
    fn flags_mark_the_vertices_of_flagged_triangles() {
        let tris = [[0, 1, 2], [2, 3, 4]];
        let c = flag_vertex_colors(6, &tris, |k| k == 1);
        assert_eq!(c, vec![PLAIN, PLAIN, FLAGGED, FLAGGED, FLAGGED, PLAIN]);
    }

    #[test]
    fn ramp_top_is_the_99th_percentile() {
        let mut v: Vec<f64> = (0..=100).map(f64::from).collect();
        v.push(f64::NAN);
        assert_eq!(ramp_top(&v), 99.0);
        assert_eq!(ramp_top(&[0.0, 0.0]), 1.0);
        assert_eq!(ramp_top(&[]), 1.0);
    }
}
