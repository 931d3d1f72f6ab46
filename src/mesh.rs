//! Mesh statistics: topology (edges, boundary and non-manifold edges,
//! orientation conflicts, Euler characteristic), geometry (area, enclosed
//! volume, solid angle seen from the origin, facing) and triangle quality.

/// Why statistics could not be computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Triangle number.
        triangle: usize,
        /// The bad index.
        index: u32,
        /// Number of vertices.
        vertices: usize,
    },
}

/// Percentiles of the smallest interior angle of each triangle, degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AngleQuality {
    /// Triangles measured.
    pub triangles: usize,
    /// 1st percentile of the per-triangle minimum angle.
    pub p1_deg: f64,
    /// Median of the per-triangle minimum angle.
    pub median_deg: f64,
}

/// Statistics of a triangle mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshStats {
    /// Vertices in the buffer.
    pub vertices: usize,
    /// Vertices used by at least one triangle.
    pub referenced_vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub nonmanifold_edges: usize,
    /// Edges used by two triangles in the same direction (neighbours wound
    /// oppositely).
    pub orientation_conflicts: usize,
    /// Triangles with a repeated index or zero area.
    pub degenerate_triangles: usize,
    /// Triangles that repeat another one's vertex set.
    pub duplicate_triangles: usize,
    /// Triangles whose normal points towards the origin (the scanner), i.e.
    /// `normal · centroid <= 0`.
    pub inward_triangles: usize,
    /// Euler characteristic `V − E + F` over referenced vertices.
    pub euler: i64,
    /// Every edge in exactly two triangles, used once in each direction.
    pub closed: bool,
    /// Total area, m².
    pub area_m2: f64,
    /// Signed enclosed volume (divergence theorem), m³; meaningful when closed.
    pub volume_m3: f64,
    /// Sum of the signed solid angles of all triangles seen from the origin,
    /// steradians: 4π for a surface that wraps the origin exactly once.
    pub solid_angle_sr: f64,
    /// Minimum-angle quality of all triangles.
    pub min_angle: AngleQuality,
    /// Minimum-angle quality of the coarse triangles, where known.
    pub min_angle_coarse: Option<AngleQuality>,
    /// Minimum-angle quality of the seam (fine-mesh) triangles, where known.
    pub min_angle_seam: Option<AngleQuality>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn widen(v: [f32; 3]) -> [f64; 3] {
    [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
}

/// Smallest interior angle of a triangle, degrees (0 for a degenerate one).
pub fn min_angle_deg(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> f64 {
    let (a, b, c) = (widen(a), widen(b), widen(c));
    let angle = |p: [f64; 3], q: [f64; 3], r: [f64; 3]| {
        let (u, v) = (sub(q, p), sub(r, p));
        let (nu, nv) = (norm(u), norm(v));
        if nu == 0.0 || nv == 0.0 {
            return 0.0;
        }
        (dot(u, v) / (nu * nv)).clamp(-1.0, 1.0).acos().to_degrees()
    };
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

/// Minimum-angle percentiles over a set of triangles.
pub fn angle_quality(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> AngleQuality {
    let mut mins: Vec<f64> = triangles
        .iter()
        .map(|t| {
            min_angle_deg(
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            )
        })
        .collect();
    if mins.is_empty() {
        return AngleQuality::default();
    }
    mins.sort_unstable_by(f64::total_cmp);
    let pick = |q: f64| mins[((mins.len() - 1) as f64 * q).round() as usize];
    AngleQuality {
        triangles: mins.len(),
        p1_deg: pick(0.01),
        median_deg: pick(0.5),
    }
}

/// Computes all statistics of a mesh.
pub fn mesh_stats(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<MeshStats, MeshError> {
    for (triangle, t) in triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= vertices.len()) {
            return Err(MeshError::IndexOutOfRange {
                triangle,
                index,
                vertices: vertices.len(),
            });
        }
    }
    let mut s = MeshStats {
        vertices: vertices.len(),
        triangles: triangles.len(),
        ..MeshStats::default()
    };

    // Edges: (undirected key, forward flag), sorted so uses group together.
    let mut edges: Vec<(u64, bool)> = Vec::with_capacity(triangles.len() * 3);
    let mut referenced = vec![false; vertices.len()];
    let mut sorted_sets: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            referenced[a as usize] = true;
            if a != b {
                let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                edges.push((key, a < b));
            }
        }
        let mut set = *t;
        set.sort_unstable();
        sorted_sets.push(set);

        let (p0, p1, p2) = (
            widen(vertices[t[0] as usize]),
            widen(vertices[t[1] as usize]),
            widen(vertices[t[2] as usize]),
        );
        let n = cross(sub(p1, p0), sub(p2, p0));
        let twice_area = norm(n);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || twice_area == 0.0 {
            s.degenerate_triangles += 1;
        }
        s.area_m2 += twice_area / 2.0;
        let triple = dot(p0, cross(p1, p2));
        s.volume_m3 += triple / 6.0;
        let centroid = [
            (p0[0] + p1[0] + p2[0]) / 3.0,
            (p0[1] + p1[1] + p2[1]) / 3.0,
            (p0[2] + p1[2] + p2[2]) / 3.0,
        ];
        if dot(n, centroid) <= 0.0 {
            s.inward_triangles += 1;
        }
        // Van Oosterom–Strackee signed solid angle.
        let (l0, l1, l2) = (norm(p0), norm(p1), norm(p2));
        let den = l0 * l1 * l2 + dot(p0, p1) * l2 + dot(p0, p2) * l1 + dot(p1, p2) * l0;
        s.solid_angle_sr += 2.0 * triple.atan2(den);
    }
    edges.sort_unstable();
    let mut i = 0;
    while i < edges.len() {
        let key = edges[i].0;
        let mut j = i;
        let mut forward = 0usize;
        while j < edges.len() && edges[j].0 == key {
            forward += usize::from(edges[j].1);
            j += 1;
        }
        let uses = j - i;
        s.edges += 1;
        match uses {
            1 => s.boundary_edges += 1,
            2 if forward != 1 => s.orientation_conflicts += 1,
            2 => {}
            _ => s.nonmanifold_edges += 1,
        }
        i = j;
    }
    sorted_sets.sort_unstable();
    s.duplicate_triangles = sorted_sets.windows(2).filter(|w| w[0] == w[1]).count();
    s.referenced_vertices = referenced.iter().filter(|&&r| r).count();
    s.euler = s.referenced_vertices as i64 - s.edges as i64 + s.triangles as i64;
    s.closed = !triangles.is_empty()
        && s.boundary_edges == 0
        && s.nonmanifold_edges == 0
        && s.orientation_conflicts == 0;
    s.min_angle = angle_quality(vertices, triangles);
    Ok(s)
}

impl MeshStats {
    /// Adds the quality of coarse and seam triangles separately;
    /// `is_seam(k)` tells whether triangle `k` is a seam triangle.
    pub fn with_kinds(
        mut self,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        is_seam: impl Fn(usize) -> bool,
    ) -> Self {
        let (mut coarse, mut seam) = (Vec::new(), Vec::new());
        for (k, t) in triangles.iter().enumerate() {
            if is_seam(k) {
                seam.push(*t);
            } else {
                coarse.push(*t);
            }
        }
        self.min_angle_coarse = Some(angle_quality(vertices, &coarse));
        self.min_angle_seam = Some(angle_quality(vertices, &seam));
        self
    }

    /// The enclosed volume in words: a number only for a closed mesh (an
    /// open one's divergence sum depends on where the origin is).
    pub fn volume_text(&self) -> String {
        if self.closed {
            format!("{:.6} m³", self.volume_m3)
        } else {
            format!(
                "none: the mesh is open ({} boundary edges, {} non-manifold edges, {} orientation \
                 conflicts); `oramg close` makes it watertight",
                self.boundary_edges, self.nonmanifold_edges, self.orientation_conflicts
            )
        }
    }

    /// A human-readable multi-line summary.
    pub fn summary(&self) -> String {
        let mut kinds = String::new();
        for (name, q) in [
            ("coarse", self.min_angle_coarse),
            ("seam", self.min_angle_seam),
        ] {
            if let Some(q) = q {
                kinds.push_str(&format!(
                    "  min angle ({name:6})   p1 {:.2}°, median {:.2}° over {} triangles\n",
                    q.p1_deg, q.median_deg, q.triangles
                ));
            }
        }
        kinds
            + &format!(
                "  vertices              {} ({} referenced)\n  triangles             {}\n  \
             edges                 {}\n  boundary edges        {}\n  non-manifold edges    {}\n  \
             orientation conflicts {}\n  degenerate / duplicate {} / {}\n  \
             inward-facing         {}\n  Euler characteristic  {}\n  closed                {}\n  \
             area                  {:.6} m²\n  enclosed volume       {}\n  \
             solid angle           {:.6} sr (4π = {:.6})\n  \
             min angle             p1 {:.2}°, median {:.2}°\n",
                self.vertices,
                self.referenced_vertices,
                self.triangles,
                self.edges,
                self.boundary_edges,
                self.nonmanifold_edges,
                self.orientation_conflicts,
                self.degenerate_triangles,
                self.duplicate_triangles,
                self.inward_triangles,
                self.euler,
                self.closed,
                self.area_m2,
                self.volume_text(),
                self.solid_angle_sr,
                4.0 * std::f64::consts::PI,
                self.min_angle.p1_deg,
                self.min_angle.median_deg
            )
    }
}

/// Closest point of triangle `abc` to `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5), in f64.
fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let add =
        |x: [f64; 3], y: [f64; 3], s: f64| [x[0] + s * y[0], x[1] + s * y[1], x[2] + s * y[2]];
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    add(add(a, ab, v), ac, w)
}

/// A uniform-grid index of a mesh's triangles for point-to-mesh distances.
pub struct MeshIndex<'a> {
    vertices: &'a [[f32; 3]],
    triangles: &'a [[u32; 3]],
    cell: f64,
    cells: std::collections::HashMap<(i32, i32, i32), Vec<u32>>,
}

impl<'a> MeshIndex<'a> {
    /// Indexes `triangles` in cubes of `cell` metres.
    pub fn new(vertices: &'a [[f32; 3]], triangles: &'a [[u32; 3]], cell: f64) -> Self {
        let mut cells: std::collections::HashMap<(i32, i32, i32), Vec<u32>> =
            std::collections::HashMap::new();
        let key = |v: f64| (v / cell).floor() as i32;
        for (k, t) in triangles.iter().enumerate() {
            let p = t.map(|i| widen(vertices[i as usize]));
            let lo = [0, 1, 2].map(|a| key(p[0][a].min(p[1][a]).min(p[2][a])));
            let hi = [0, 1, 2].map(|a| key(p[0][a].max(p[1][a]).max(p[2][a])));
            if (0..3).any(|a| hi[a] - lo[a] > 64) {
                continue; // absurdly large triangles are not indexed
            }
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        cells.entry((x, y, z)).or_default().push(k as u32);
                    }
                }
            }
        }
        MeshIndex {
            vertices,
            triangles,
            cell,
            cells,
        }
    }

    /// Distance from `p` to the nearest triangle, if one is within `cell`.
    pub fn distance(&self, p: [f64; 3]) -> Option<f64> {
        let key = |v: f64| (v / self.cell).floor() as i32;
        let c = [key(p[0]), key(p[1]), key(p[2])];
        let mut best: Option<f64> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = self.cells.get(&(c[0] + dx, c[1] + dy, c[2] + dz)) else {
                        continue;
                    };
                    for &t in list {
                        let v =
                            self.triangles[t as usize].map(|i| widen(self.vertices[i as usize]));
                        let q = closest_on_triangle(p, v[0], v[1], v[2]);
                        let d = norm(sub(p, q));
                        if best.is_none_or(|b| d < b) {
                            best = Some(d);
                        }
                    }
                }
            }
        }
        best.filter(|&d| d <= self.cell)
    }
}

/// A unit octahedron, wound counter-clockwise from outside: the closed
/// mesh the unit tests of the mesh, coverage and hole-closing stages start
/// from.
#[cfg(test)]
pub(crate) fn test_octahedron() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let v = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let t = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    (v, t)
}

/// The box `[lo, hi]` (corner by corner), wound outwards: the closed mesh
/// the unit tests of the volume and the section plots measure.
#[cfg(test)]
pub(crate) fn test_box(lo: [f32; 3], hi: [f32; 3]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let v: Vec<[f32; 3]> = (0..8)
        .map(|k| [0, 1, 2].map(|a| if (k >> a) & 1 == 0 { lo[a] } else { hi[a] }))
        .collect();
    let quads = [
        [0, 2, 3, 1], // z = lo, facing −z
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::test_octahedron as octahedron;

    #[test]
    fn point_to_mesh_distance() {
        let (v, t) = octahedron();
        let index = MeshIndex::new(&v, &t, 1.0);
        // The face (1,0,0),(0,1,0),(0,0,1) is at distance 1/√3 from the origin.
        let d = index.distance([0.0, 0.0, 0.0]).unwrap();
        assert!((d - 1.0 / 3f64.sqrt()).abs() < 1e-9);
        // Just outside a vertex.
        let d = index.distance([1.5, 0.0, 0.0]).unwrap();
        assert!((d - 0.5).abs() < 1e-9);
        assert_eq!(index.distance([9.0, 9.0, 9.0]), None);
    }

    #[test]
    fn closed_octahedron() {
        let (v, t) = octahedron();
        let s = mesh_stats(&v, &t).unwrap();
        assert!(s.closed);
        assert_eq!(s.edges, 12);
        assert_eq!(s.euler, 2);
        assert_eq!(s.inward_triangles, 0);
        assert!((s.volume_m3 - 4.0 / 3.0).abs() < 1e-12);
        assert!((s.solid_angle_sr - 4.0 * std::f64::consts::PI).abs() < 1e-9);
        assert!((s.area_m2 - 8.0 * 3f64.sqrt() / 2.0).abs() < 1e-9);
        assert!((s.min_angle.median_deg - 60.0).abs() < 1e-6);
    }

    #[test]
    fn detects_defects() {
        let (v, mut t) = octahedron();
        t.pop();
        let s = mesh_stats(&v, &t).unwrap();
        assert!(!s.closed);
        assert_eq!(s.boundary_edges, 3);

        let (v, mut t) = octahedron();
        t[0] = [0, 4, 2]; // flipped
        let s = mesh_stats(&v, &t).unwrap();
        assert_eq!(s.orientation_conflicts, 3);
        assert_eq!(s.inward_triangles, 1);

        let (v, mut t) = octahedron();
        t.push([0, 2, 4]);
        let s = mesh_stats(&v, &t).unwrap();
        assert_eq!(s.duplicate_triangles, 1);
        assert_eq!(s.nonmanifold_edges, 3);

        let (v, mut t) = octahedron();
        t.push([0, 0, 1]);
        assert_eq!(mesh_stats(&v, &t).unwrap().degenerate_triangles, 1);

        let (v, mut t) = octahedron();
        t.push([0, 1, 6]);
        assert_eq!(
            mesh_stats(&v, &t),
            Err(MeshError::IndexOutOfRange {
                triangle: 8,
                index: 6,
                vertices: 6
            })
        );
    }
}
