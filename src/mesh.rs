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
    quality_of(
        triangles
            .iter()
            .map(|t| triangle_min_angle(vertices, t))
            .collect(),
    )
}

fn triangle_min_angle(vertices: &[[f32; 3]], t: &[u32; 3]) -> f64 {
    min_angle_deg(
        vertices[t[0] as usize],
        vertices[t[1] as usize],
        vertices[t[2] as usize],
    )
}

/// The 1st percentile and the median of a set of minimum angles: the
/// elements a full sort would put at those ranks, found by selection
/// (linear time; the same values as sorting, under the same total order).
fn quality_of(mut mins: Vec<f64>) -> AngleQuality {
    if mins.is_empty() {
        return AngleQuality::default();
    }
    let rank = |q: f64| ((mins.len() - 1) as f64 * q).round() as usize;
    let (p1, median) = (rank(0.01), rank(0.5));
    // The median first; the 1st percentile then lies in the part below it.
    let (below, &mut median_deg, _) = mins.select_nth_unstable_by(median, f64::total_cmp);
    let p1_deg = if p1 == median {
        median_deg
    } else {
        *below.select_nth_unstable_by(p1, f64::total_cmp).1
    };
    AngleQuality {
        triangles: mins.len(),
        p1_deg,
        median_deg,
    }
}

/// The combinatorial part of [`MeshStats`]: what the indices alone decide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshTopology {
    /// Vertices used by at least one triangle.
    pub referenced_vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub nonmanifold_edges: usize,
    /// Edges used by two triangles in the same direction.
    pub orientation_conflicts: usize,
    /// Triangles that repeat another one's vertex set.
    pub duplicate_triangles: usize,
}

/// The integer the topology works in: bucket positions, and edge uses
/// packed so that sorting a bucket puts the uses of one edge side by side
/// (the larger end above, the direction in the lowest bit).
trait Word: Copy + Ord + Default + std::ops::AddAssign {
    const ONE: Self;
    /// One use of an edge, stored in the bucket of its smaller end: the
    /// larger end and whether the triangle runs from the smaller end to the
    /// larger.
    fn edge_use(larger: u32, forward: bool) -> Self;
    fn larger(self) -> u32;
    fn forward(self) -> bool;
    fn index(self) -> usize;
}

/// For meshes of at most 2³¹ vertices and 3T < 2³² edge uses, where a use
/// and a position fit in 32 bits: half the memory of `u64`, and the
/// scatter into the buckets is where the time goes.
impl Word for u32 {
    const ONE: Self = 1;
    fn edge_use(larger: u32, forward: bool) -> Self {
        (larger << 1) | u32::from(forward)
    }
    fn larger(self) -> u32 {
        self >> 1
    }
    fn forward(self) -> bool {
        self & 1 == 1
    }
    fn index(self) -> usize {
        self as usize
    }
}

/// For any mesh.
impl Word for u64 {
    const ONE: Self = 1;
    fn edge_use(larger: u32, forward: bool) -> Self {
        (u64::from(larger) << 1) | u64::from(forward)
    }
    fn larger(self) -> u32 {
        (self >> 1) as u32
    }
    fn forward(self) -> bool {
        self & 1 == 1
    }
    fn index(self) -> usize {
        self as usize
    }
}

/// The first triangle (in order) with an index past `vertex_count`, and its
/// first such index: the error [`mesh_stats`] has always reported.
fn check_indices(vertex_count: usize, triangle: usize, t: &[u32; 3]) -> Result<(), MeshError> {
    match t.iter().find(|&&i| i as usize >= vertex_count) {
        Some(&index) => Err(MeshError::IndexOutOfRange {
            triangle,
            index,
            vertices: vertex_count,
        }),
        None => Ok(()),
    }
}

/// Sorts one bucket. Buckets hold a vertex's few edge uses towards larger
/// indices (six in a scan mesh: three edges, two uses each) or its vertex
/// sets (about two), where an insertion sort beats the general sort's
/// set-up; a high-valence vertex (a fan, a cap) gets the general sort.
fn sort_bucket<T: Copy + Ord>(bucket: &mut [T]) {
    if bucket.len() > 16 {
        bucket.sort_unstable();
        return;
    }
    for i in 1..bucket.len() {
        let x = bucket[i];
        let mut j = i;
        while j > 0 && bucket[j - 1] > x {
            bucket[j] = bucket[j - 1];
            j -= 1;
        }
        bucket[j] = x;
    }
}

/// Adds one bucket of edge uses (all edges from one smaller end) to `s`.
fn count_edges<W: Word>(bucket: &mut [W], s: &mut MeshTopology) {
    sort_bucket(bucket);
    let mut i = 0;
    while i < bucket.len() {
        let larger = bucket[i].larger();
        let (mut j, mut forward) = (i, 0usize);
        while j < bucket.len() && bucket[j].larger() == larger {
            forward += usize::from(bucket[j].forward());
            j += 1;
        }
        s.edges += 1;
        match j - i {
            1 => s.boundary_edges += 1,
            2 if forward != 1 => s.orientation_conflicts += 1,
            2 => {}
            _ => s.nonmanifold_edges += 1,
        }
        i = j;
    }
}

/// Triangles in one bucket of vertex sets (all with one smallest index)
/// that repeat another set of the bucket: all copies but one.
fn count_repeats(bucket: &mut [u64]) -> usize {
    sort_bucket(bucket);
    bucket.windows(2).filter(|w| w[0] == w[1]).count()
}

/// The vertex set of a triangle, ascending.
fn sorted3([a, b, c]: [u32; 3]) -> [u32; 3] {
    let (a, b) = (a.min(b), a.max(b));
    let (b, c) = (b.min(c), b.max(c));
    let (a, b) = (a.min(b), a.max(b));
    [a, b, c]
}

/// Edges, boundary and non-manifold edges, orientation conflicts,
/// duplicate triangles and referenced vertices of a mesh with
/// `vertex_count` vertices: the topology part of [`mesh_stats`] alone.
///
/// No comparison sort of all 3T edge uses: the uses are counted per
/// smaller end, laid out bucket by bucket (a counting sort, two passes over
/// the triangles) and each small bucket is sorted by the larger end; the
/// vertex sets likewise, bucketed by their smallest index. Linear time
/// and memory: 4 or 8 bytes per edge use, 8 per triangle, 17 per vertex.
pub fn mesh_topology(
    vertex_count: usize,
    triangles: &[[u32; 3]],
) -> Result<MeshTopology, MeshError> {
    if vertex_count <= 1 << 31 && triangles.len().saturating_mul(3) <= u32::MAX as usize {
        topology::<u32>(vertex_count, triangles)
    } else {
        topology::<u64>(vertex_count, triangles)
    }
}

fn topology<W: Word>(
    vertex_count: usize,
    triangles: &[[u32; 3]],
) -> Result<MeshTopology, MeshError> {
    // Pass 1: check the indices (before any of them is used), mark the
    // referenced vertices, count per vertex the edge uses it is the smaller
    // end of and the vertex sets it is the smallest index of. The two
    // counters side by side: a triangle's smallest index is the smaller
    // end of two of its edges, one cache line for both.
    let mut slot = vec![[W::default(); 2]; vertex_count];
    let mut referenced = vec![false; vertex_count];
    for (k, t) in triangles.iter().enumerate() {
        check_indices(vertex_count, k, t)?;
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            referenced[a as usize] = true;
            if a != b {
                slot[a.min(b) as usize][0] += W::ONE;
            }
        }
        slot[sorted3(*t)[0] as usize][1] += W::ONE;
    }
    // Each count becomes its bucket's start; the fill below advances it to
    // the bucket's end, where the next bucket starts.
    let mut total = [W::default(); 2];
    for s in &mut slot {
        let count = *s;
        *s = total;
        total[0] += count[0];
        total[1] += count[1];
    }

    // Pass 2: lay the uses and the sets out bucket by bucket.
    let mut uses = vec![W::default(); total[0].index()];
    let mut sets = vec![0u64; triangles.len()];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                let at = &mut slot[a.min(b) as usize][0];
                uses[at.index()] = W::edge_use(a.max(b), a < b);
                *at += W::ONE;
            }
        }
        let [lo, mid, hi] = sorted3(*t);
        let at = &mut slot[lo as usize][1];
        sets[at.index()] = (u64::from(mid) << 32) | u64::from(hi);
        *at += W::ONE;
    }

    let mut s = MeshTopology {
        referenced_vertices: referenced.iter().filter(|&&r| r).count(),
        ..MeshTopology::default()
    };
    let mut start = [0usize; 2];
    for end in &slot {
        let end = end.map(W::index);
        count_edges(&mut uses[start[0]..end[0]], &mut s);
        s.duplicate_triangles += count_repeats(&mut sets[start[1]..end[1]]);
        start = end;
    }
    Ok(s)
}

/// Computes all statistics of a mesh.
pub fn mesh_stats(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<MeshStats, MeshError> {
    stats_of(vertices, triangles, None::<fn(usize) -> bool>)
}

/// [`mesh_stats`] and [`MeshStats::with_kinds`] in one pass: each
/// triangle's minimum angle is computed once and counted for the whole
/// mesh and for its kind (`is_seam(k)`: triangle `k` is a seam triangle).
pub fn mesh_stats_by_kind(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    is_seam: impl Fn(usize) -> bool,
) -> Result<MeshStats, MeshError> {
    stats_of(vertices, triangles, Some(is_seam))
}

fn stats_of(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    is_seam: Option<impl Fn(usize) -> bool>,
) -> Result<MeshStats, MeshError> {
    let topology = mesh_topology(vertices.len(), triangles)?;
    let mut s = MeshStats {
        vertices: vertices.len(),
        referenced_vertices: topology.referenced_vertices,
        triangles: triangles.len(),
        edges: topology.edges,
        boundary_edges: topology.boundary_edges,
        nonmanifold_edges: topology.nonmanifold_edges,
        orientation_conflicts: topology.orientation_conflicts,
        duplicate_triangles: topology.duplicate_triangles,
        ..MeshStats::default()
    };
    // Geometry: per-triangle sums in triangle order, so they stay the same
    // to the last bit as long as the mesh does.
    let mut mins = Vec::with_capacity(triangles.len());
    let (mut coarse, mut seam) = (Vec::new(), Vec::new());
    for (k, t) in triangles.iter().enumerate() {
        let min = triangle_min_angle(vertices, t);
        mins.push(min);
        match &is_seam {
            Some(is_seam) if is_seam(k) => seam.push(min),
            Some(_) => coarse.push(min),
            None => {}
        }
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
    s.euler = s.referenced_vertices as i64 - s.edges as i64 + s.triangles as i64;
    s.closed = !triangles.is_empty()
        && s.boundary_edges == 0
        && s.nonmanifold_edges == 0
        && s.orientation_conflicts == 0;
    s.min_angle = quality_of(mins);
    if is_seam.is_some() {
        s.min_angle_coarse = Some(quality_of(coarse));
        s.min_angle_seam = Some(quality_of(seam));
    }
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
            let min = triangle_min_angle(vertices, t);
            if is_seam(k) {
                seam.push(min);
            } else {
                coarse.push(min);
            }
        }
        self.min_angle_coarse = Some(quality_of(coarse));
        self.min_angle_seam = Some(quality_of(seam));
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

/// The statistics as they were before the bucketed edges and the one pass
/// over the angles (a comparison sort of all 3T edge uses and of the vertex
/// sets, the angles computed again by `with_kinds`), kept verbatim: the
/// tests compare every field of [`mesh_stats`] with it and `benches/stats`
/// times both in one run. Not for use otherwise.
#[doc(hidden)]
pub mod reference {
    use super::{cross, dot, norm, sub, widen, AngleQuality, MeshError, MeshStats};

    /// The old [`super::min_angle_deg`].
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

    /// The old [`super::angle_quality`]: a sort of all minimum angles.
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

    /// The old [`super::mesh_stats`].
    pub fn mesh_stats(
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<MeshStats, MeshError> {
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

    /// The topology part of [`mesh_stats`] alone (index check, edges,
    /// duplicates, referenced vertices): the counterpart of
    /// [`super::mesh_topology`] for the bench. Panics on a bad index.
    pub fn topology(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> [usize; 6] {
        for t in triangles {
            assert!(t.iter().all(|&i| (i as usize) < vertices.len()));
        }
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
        }
        edges.sort_unstable();
        let [mut n, mut boundary, mut conflicts, mut nonmanifold] = [0usize; 4];
        let mut i = 0;
        while i < edges.len() {
            let key = edges[i].0;
            let mut j = i;
            let mut forward = 0usize;
            while j < edges.len() && edges[j].0 == key {
                forward += usize::from(edges[j].1);
                j += 1;
            }
            n += 1;
            match j - i {
                1 => boundary += 1,
                2 if forward != 1 => conflicts += 1,
                2 => {}
                _ => nonmanifold += 1,
            }
            i = j;
        }
        sorted_sets.sort_unstable();
        let duplicates = sorted_sets.windows(2).filter(|w| w[0] == w[1]).count();
        let referenced = referenced.iter().filter(|&&r| r).count();
        [n, boundary, nonmanifold, conflicts, duplicates, referenced]
    }

    /// The old [`MeshStats::with_kinds`]: the angles computed again.
    pub fn with_kinds(
        mut s: MeshStats,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        is_seam: impl Fn(usize) -> bool,
    ) -> MeshStats {
        let (mut coarse, mut seam) = (Vec::new(), Vec::new());
        for (k, t) in triangles.iter().enumerate() {
            if is_seam(k) {
                seam.push(*t);
            } else {
                coarse.push(*t);
            }
        }
        s.min_angle_coarse = Some(angle_quality(vertices, &coarse));
        s.min_angle_seam = Some(angle_quality(vertices, &seam));
        s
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

    use crate::rigs::Rng;

    /// Asserts two angle qualities equal, the degrees bit for bit.
    fn assert_same_quality(new: Option<AngleQuality>, old: Option<AngleQuality>, what: &str) {
        let bits = |q: Option<AngleQuality>| {
            q.map(|q| (q.triangles, q.p1_deg.to_bits(), q.median_deg.to_bits()))
        };
        assert_eq!(bits(new), bits(old), "{what}: {new:?} vs {old:?}");
    }

    /// Asserts every field equal: the counts exactly, the sums and the
    /// percentiles bit for bit (same formulas, same summation order).
    fn assert_same(new: &MeshStats, old: &MeshStats, what: &str) {
        let counts = |s: &MeshStats| {
            [
                s.vertices,
                s.referenced_vertices,
                s.triangles,
                s.edges,
                s.boundary_edges,
                s.nonmanifold_edges,
                s.orientation_conflicts,
                s.degenerate_triangles,
                s.duplicate_triangles,
                s.inward_triangles,
            ]
        };
        assert_eq!(counts(new), counts(old), "{what}: counts");
        assert_eq!(
            (new.euler, new.closed),
            (old.euler, old.closed),
            "{what}: euler, closed"
        );
        let sums = |s: &MeshStats| [s.area_m2, s.volume_m3, s.solid_angle_sr].map(f64::to_bits);
        assert_eq!(sums(new), sums(old), "{what}: area, volume, solid angle");
        assert_same_quality(Some(new.min_angle), Some(old.min_angle), what);
        assert_same_quality(new.min_angle_coarse, old.min_angle_coarse, what);
        assert_same_quality(new.min_angle_seam, old.min_angle_seam, what);
    }

    /// Compares the new statistics (plain, with kinds, by kind in one pass)
    /// with the reference.
    fn check_against_reference(v: &[[f32; 3]], t: &[[u32; 3]], seam_bits: u64, what: &str) {
        let new = mesh_stats(v, t);
        let old = reference::mesh_stats(v, t);
        match (&new, &old) {
            (Ok(new), Ok(old)) => assert_same(new, old, what),
            _ => {
                assert_eq!(new, old, "{what}: errors");
                return;
            }
        }
        let is_seam = |k: usize| (seam_bits >> (k % 64)) & 1 == 1;
        let old = reference::with_kinds(old.unwrap(), v, t, is_seam);
        let new = new.unwrap().with_kinds(v, t, is_seam);
        assert_same(&new, &old, what);
        let one_pass = mesh_stats_by_kind(v, t, is_seam).unwrap();
        assert_same(&one_pass, &old, &format!("{what}, by kind in one pass"));
    }

    /// A random mesh with random indices into few vertices: duplicates
    /// (rotated, reversed), degenerate triangles (repeated indices,
    /// coincident and collinear points), non-manifold edges and neighbours
    /// wound the same way.
    fn random_mesh(rng: &mut Rng) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let nv = 1 + (rng.next_u64() % 60) as usize;
        let lattice = rng.next_u64() % 3 == 0;
        let mut v: Vec<[f32; 3]> = (0..nv)
            .map(|_| {
                [0, 1, 2].map(|_| {
                    if lattice {
                        // Exact ties: isosceles, right and equilateral-ish.
                        (rng.next_u64() % 3) as f32 - 1.0
                    } else {
                        rng.uniform(-2.0, 2.0) as f32
                    }
                })
            })
            .collect();
        if nv >= 4 {
            v[1] = v[0]; // coincident
            v[3] = [0, 1, 2].map(|a| 0.5 * (v[0][a] + v[2][a])); // collinear
        }
        let nt = (rng.next_u64() % 150) as usize;
        let mut t: Vec<[u32; 3]> = Vec::with_capacity(nt);
        let index = |rng: &mut Rng| (rng.next_u64() % nv as u64) as u32;
        for _ in 0..nt {
            let tri = match (rng.next_u64() % 8, t.last().copied()) {
                (0, Some(p)) => [p[1], p[2], p[0]],       // duplicate, rotated
                (1, Some(p)) => [p[0], p[2], p[1]],       // duplicate, reversed
                (2, Some(p)) => [p[1], p[0], index(rng)], // neighbour, opposite wound
                (3, Some(p)) => [p[0], p[1], index(rng)], // neighbour, same wound
                (4, _) => {
                    let a = index(rng);
                    [a, a, index(rng)]
                }
                (5, _) => {
                    let a = index(rng);
                    [a, a, a]
                }
                _ => [index(rng), index(rng), index(rng)],
            };
            t.push(tri);
        }
        (v, t)
    }

    #[test]
    fn random_meshes_match_the_reference() {
        let mut rng = Rng(0x5EED_57A7);
        // How often each defect occurred: the meshes must exercise them all.
        let mut seen = [0usize; 6];
        for case in 0..3000 {
            let (v, t) = random_mesh(&mut rng);
            let seam_bits = rng.next_u64();
            check_against_reference(&v, &t, seam_bits, &format!("random mesh {case}"));
            let s = reference::mesh_stats(&v, &t).unwrap();
            for (n, k) in seen.iter_mut().zip([
                s.boundary_edges,
                s.nonmanifold_edges,
                s.orientation_conflicts,
                s.degenerate_triangles,
                s.duplicate_triangles,
                s.vertices - s.referenced_vertices,
            ]) {
                *n += usize::from(k > 0);
            }
        }
        assert!(seen.iter().all(|&n| n > 100), "{seen:?}");
    }

    #[test]
    fn topology_in_64_bits_matches_32() {
        let mut rng = Rng(0x7090_106F);
        for case in 0..1000 {
            let (v, t) = random_mesh(&mut rng);
            let narrow = topology::<u32>(v.len(), &t);
            assert_eq!(topology::<u64>(v.len(), &t), narrow, "case {case}");
            assert_eq!(mesh_topology(v.len(), &t), narrow, "case {case}");
        }
        // The largest index a 32-bit use holds, both directions.
        let top = (1u32 << 31) - 1;
        for forward in [false, true] {
            let u = u32::edge_use(top, forward);
            assert_eq!((u.larger(), u.forward()), (top, forward));
            let u = u64::edge_use(u32::MAX, forward);
            assert_eq!((u.larger(), u.forward()), (u32::MAX, forward));
        }
    }

    /// The octahedron subdivided `levels` times and pushed onto the unit
    /// sphere: closed, consistently wound, Euler characteristic 2.
    fn sphere(levels: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (mut v, mut t) = octahedron();
        for _ in 0..levels {
            let mut midpoints = std::collections::BTreeMap::new();
            let mut midpoint = |a: u32, b: u32, v: &mut Vec<[f32; 3]>| {
                *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let m = [0, 1, 2].map(|k| 0.5 * (v[a as usize][k] + v[b as usize][k]));
                    let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                    v.push(m.map(|x| x / l));
                    (v.len() - 1) as u32
                })
            };
            t = t
                .iter()
                .flat_map(|&[a, b, c]| {
                    let (ab, bc, ca) = (
                        midpoint(a, b, &mut v),
                        midpoint(b, c, &mut v),
                        midpoint(c, a, &mut v),
                    );
                    [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
                })
                .collect();
        }
        (v, t)
    }

    #[test]
    fn closed_meshes_match_the_reference() {
        let (v, t) = octahedron();
        check_against_reference(&v, &t, 0b1010_0110, "octahedron");
        for levels in 1..=4 {
            let (v, t) = sphere(levels);
            let s = mesh_stats(&v, &t).unwrap();
            assert!(s.closed, "sphere {levels}");
            assert_eq!(s.euler, 2, "sphere {levels}");
            assert_eq!(s.triangles, 8 << (2 * levels));
            check_against_reference(&v, &t, 0x0123_4567_89AB_CDEF, &format!("sphere {levels}"));
        }
        let (v, t) = test_box([-1.0, -2.0, -0.5], [3.0, 1.0, 2.5]);
        check_against_reference(&v, &t, 0b1100, "box");
    }

    #[test]
    fn empty_and_bad_meshes_match_the_reference() {
        check_against_reference(&[], &[], 0, "empty");
        let (v, _) = octahedron();
        check_against_reference(&v, &[], 0, "no triangles");
        let (v, mut t) = octahedron();
        t.push([0, 1, 6]);
        t.push([7, 1, 2]);
        check_against_reference(&v, &t, 0, "out of range");
        assert_eq!(
            mesh_stats(&v, &t),
            Err(MeshError::IndexOutOfRange {
                triangle: 8,
                index: 6,
                vertices: 6
            })
        );
        assert_eq!(
            mesh_stats(&[], &[[0, 0, 0]]),
            Err(MeshError::IndexOutOfRange {
                triangle: 0,
                index: 0,
                vertices: 0
            })
        );
    }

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
