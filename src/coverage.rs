//! How a mesh covers the directions seen from a point: the seam measure of
//! the synthetic sphere with a lever arm.
//!
//! Rays are cast from the centre along an equal-area grid of directions
//! (`z` and azimuth uniform: every sample stands for the same solid angle)
//! and each ray's crossings with the mesh are counted. A direction no
//! triangle covers is a **gap**, one that two or more triangles cover an
//! **overlap** (a fold: surface that doubles back over itself, or two
//! sheets one behind the other). A closed mesh that winds once around the
//! centre has a signed crossing count of +1 along every ray, so it has no
//! gaps; its overlaps are where seam triangles fold over. Gaps and
//! overlaps are reported as fractions of the whole sphere (4π sr).
//!
//! A ray is inside triangle `(a, b, c)` (vertices relative to the centre)
//! when `d · (a × b)`, `d · (b × c)`, `d · (c × a)` share one sign and `d`
//! points towards the triangle; two triangles sharing an edge compute that
//! edge's product from the same two vertices in opposite order, which
//! negates it exactly, so a ray near a shared edge is counted by one of
//! them, never both or neither (a ray exactly on an edge, counted by
//! neither, has measure zero).

use glam::DVec3;

/// Samples along `z` of the direction grid (the azimuth has twice as many).
pub const Z_SAMPLES: usize = 720;

/// The coverage of a mesh seen from a point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coverage {
    /// Directions sampled.
    pub samples: usize,
    /// Directions covered by no triangle.
    pub gap_samples: usize,
    /// Directions covered by two or more triangles.
    pub overlap_samples: usize,
    /// Directions whose signed crossing count (+1 outward-facing, −1
    /// inward-facing) is not +1.
    pub winding_errors: usize,
}

impl Coverage {
    /// Fraction of the sphere no triangle covers.
    pub fn gap_fraction(&self) -> f64 {
        self.gap_samples as f64 / self.samples.max(1) as f64
    }
    /// Fraction of the sphere covered more than once.
    pub fn overlap_fraction(&self) -> f64 {
        self.overlap_samples as f64 / self.samples.max(1) as f64
    }
}

/// Casts the direction grid from `centre` (metres) through the mesh and
/// counts how each direction is covered.
pub fn coverage_from(centre: [f64; 3], vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Coverage {
    let nz = Z_SAMPLES;
    let na = 2 * Z_SAMPLES;
    let mut hits = vec![0u16; nz * na];
    let mut signed = vec![0i16; nz * na];
    let c = DVec3::from_array(centre);
    let tau = std::f64::consts::TAU;
    let direction = |j: usize, k: usize| {
        let z = -1.0 + (2.0 * j as f64 + 1.0) / nz as f64;
        let (s, co) = (tau * (k as f64 + 0.5) / na as f64).sin_cos();
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * co, r * s, z)
    };
    for t in triangles {
        let p = t.map(|v| DVec3::from_array(vertices[v as usize].map(f64::from)) - c);
        let dirs = p.map(|x| x.normalize_or_zero());
        if dirs.contains(&DVec3::ZERO) {
            continue;
        }
        // The triangle's cone of directions lies within `radius` of its
        // mean direction: the sample rows and columns to test.
        let mean = (dirs[0] + dirs[1] + dirs[2]).normalize_or_zero();
        if mean == DVec3::ZERO {
            continue;
        }
        let radius = dirs
            .iter()
            .map(|d| d.dot(mean).clamp(-1.0, 1.0).acos())
            .fold(0.0f64, f64::max)
            + 1e-9f64;
        let polar = mean.z.clamp(-1.0, 1.0).acos();
        let (z_lo, z_hi) = (
            (polar + radius).min(std::f64::consts::PI).cos(),
            (polar - radius).max(0.0).cos(),
        );
        let row = |z: f64| ((z + 1.0) / 2.0 * nz as f64 - 0.5).floor();
        let j_lo = row(z_lo).max(0.0) as usize;
        let j_hi = (row(z_hi) + 1.0).min(nz as f64 - 1.0) as usize;
        let sin_polar = (1.0 - mean.z * mean.z).max(0.0).sqrt();
        // Near a pole (the cap reaches it) every azimuth is a candidate.
        let (k_lo, k_count) = if radius >= polar.min(std::f64::consts::PI - polar) {
            (0i64, na as i64)
        } else {
            let half = (radius.sin() / sin_polar).clamp(-1.0, 1.0).asin();
            let az = mean.y.atan2(mean.x);
            let col = |a: f64| (a / tau * na as f64 - 0.5).floor() as i64;
            let lo = col(az - half);
            let hi = col(az + half) + 1;
            (lo, (hi - lo + 1).min(na as i64))
        };
        let [a, b, cc] = p;
        let (ab, bc, ca) = (a.cross(b), b.cross(cc), cc.cross(a));
        let volume = a.dot(bc);
        let outward = volume > 0.0;
        for j in j_lo..=j_hi {
            for kk in 0..k_count {
                let k = (k_lo + kk).rem_euclid(na as i64) as usize;
                let d = direction(j, k);
                let (s0, s1, s2) = (d.dot(ab), d.dot(bc), d.dot(ca));
                let inside =
                    (s0 > 0.0 && s1 > 0.0 && s2 > 0.0) || (s0 < 0.0 && s1 < 0.0 && s2 < 0.0);
                if inside && d.dot(mean) > 0.0 {
                    let at = j * na + k;
                    hits[at] = hits[at].saturating_add(1);
                    signed[at] = signed[at].saturating_add(if outward { 1 } else { -1 });
                }
            }
        }
    }
    Coverage {
        samples: nz * na,
        gap_samples: hits.iter().filter(|&&h| h == 0).count(),
        overlap_samples: hits.iter().filter(|&&h| h >= 2).count(),
        winding_errors: signed.iter().filter(|&&s| s != 1).count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron around `centre`, wound outward; `drop` faces left out.
    fn octahedron(centre: [f32; 3], drop: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (v, t) = crate::mesh::test_octahedron();
        let v = v
            .into_iter()
            .map(|p| [p[0] + centre[0], p[1] + centre[1], p[2] + centre[2]])
            .collect();
        (v, t[drop..].to_vec())
    }

    #[test]
    fn a_closed_mesh_covers_every_direction_once() {
        let (v, t) = octahedron([0.3, -0.2, 0.1], 0);
        let c = coverage_from([0.3, -0.2, 0.1], &v, &t);
        assert_eq!(c.samples, Z_SAMPLES * 2 * Z_SAMPLES);
        assert_eq!(
            (c.gap_samples, c.overlap_samples, c.winding_errors),
            (0, 0, 0)
        );
    }

    #[test]
    fn a_missing_face_is_a_gap_and_a_doubled_one_an_overlap() {
        let (v, t) = octahedron([0.0; 3], 1);
        let c = coverage_from([0.0; 3], &v, &t);
        // One face of eight: an eighth of the sphere.
        assert!((c.gap_fraction() - 0.125).abs() < 0.002, "{c:?}");
        assert_eq!(c.overlap_samples, 0);
        let (v, mut t) = octahedron([0.0; 3], 0);
        t.push([0, 4, 2]); // the first face again, wound inward
        let c = coverage_from([0.0; 3], &v, &t);
        assert!((c.overlap_fraction() - 0.125).abs() < 0.002, "{c:?}");
        assert_eq!(c.gap_samples, 0);
        assert!(c.winding_errors > 0);
    }
}
