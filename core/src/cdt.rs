//! A constrained Delaunay triangulation in the plane, in caller buffers,
//! with exact integer predicates.
//!
//! The fine mesh uses it to fill the gaps between coarse-mesh pieces: gap
//! points are inserted (incremental Delaunay with Lawson flips), the coarse
//! boundary edges are forced in as constraints (Sloan's flip algorithm),
//! Delaunay is restored around them, and every triangle is classified as gap
//! or hole by flooding from the two sides of the constraints.
//!
//! Coordinates are integers of at most 2^26 in magnitude (2^28 for the
//! super-triangle), so orientation determinants are exact in `i64` and
//! in-circle determinants in `i64` with a widening `i128` final sum; there
//! are no rounding decisions and no epsilons. Point location is a
//! deterministic visibility walk, so results are deterministic.

use crate::error::SeamError;

/// "No triangle" / "no vertex" marker.
pub const NONE: u32 = u32::MAX;
/// Largest coordinate magnitude of an input point.
pub const MAX_COORD: i64 = 1 << 26;
const SUPER: i32 = 1 << 28;

/// One triangle: vertices counter-clockwise; `n[i]` is the neighbour across
/// the edge opposite `v[i]`, i.e. edge `(v[i+1], v[i+2])`, packed with the
/// index of that edge in the neighbour: `u << 2 | j` (see [`link`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
// One triangle per half cache line: a triangle never straddles two lines
// (worth about a fifth of the whole plan build).
#[repr(align(32))]
pub struct CdtTriangle {
    /// Vertices, counter-clockwise.
    pub v: [u32; 3],
    /// Neighbours opposite each vertex, packed as [`link`] makes them
    /// ([`NONE`] on the outer boundary).
    pub n: [u32; 3],
    /// Bit `i` set: the edge opposite `v[i]` is a constraint; bit `i + 3`
    /// set as well: this triangle lies on the constraint's left (hole) side.
    pub constrained: u8,
    /// Classification: 0 unknown, [`GAP`] or [`HOLE`].
    pub class: u8,
}

/// Triangle class: inside the region to fill.
pub const GAP: u8 = 1;
/// Triangle class: outside it (a coarse piece, or beyond the outer loop).
pub const HOLE: u8 = 2;
/// Triangle flag before classification: changed by a flip during constraint
/// recovery (insertions mark none), so [`Cdt::restore_delaunay`] revisits it.
const DIRTY: u8 = 3;

/// The packed neighbour link to edge `j` of triangle `t` (`t << 2 | j`):
/// following a link needs no search for the shared edge.
#[inline]
pub const fn link(t: u32, j: usize) -> u32 {
    (t << 2) | j as u32
}

/// The triangle and the edge index of a packed neighbour link.
#[inline]
pub const fn unlink(code: u32) -> (u32, usize) {
    (code >> 2, (code & 3) as usize)
}

/// Scratch lengths for `points` input points.
pub const fn triangles_needed(points: usize) -> usize {
    2 * (points + 3)
}
/// Stack length for `points` input points.
pub const fn stack_needed(points: usize) -> usize {
    6 * (points + 3) + 64
}

/// The triangulation under construction.
pub struct Cdt<'a> {
    pts: &'a mut [[i32; 2]],
    tris: &'a mut [CdtTriangle],
    vertex_tri: &'a mut [u32],
    stack: &'a mut [u32],
    n: usize,
    len: usize,
    last: u32,
    /// Seeds pushed by the step-by-step classification (tests only).
    #[cfg(test)]
    seeds: usize,
    /// Whether `vertex_tri` is up to date (insertions do not maintain it).
    vertex_map: bool,
}

/// Twice the signed area of `a, b, c`: positive iff counter-clockwise.
/// Exact: coordinate differences are below 2^30, so products fit in `i64`.
#[inline]
fn orient(a: [i64; 2], b: [i64; 2], c: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Sign of the in-circle determinant: 1 iff `d` is strictly inside the
/// circumcircle of counter-clockwise `a, b, c`. Exact and branch-free:
/// every coordinate (super-triangle included) is at most 2^28 in
/// magnitude, so differences are at most 2^29, the squared lengths and
/// 2×2 minors at most 2^59 (`i64`), and only the three final products need
/// a widening multiply into `i128` (at most 3 · 2^118).
#[inline]
fn incircle(a: [i64; 2], b: [i64; 2], c: [i64; 2], d: [i64; 2]) -> i32 {
    let (adx, ady) = (a[0] - d[0], a[1] - d[1]);
    let (bdx, bdy) = (b[0] - d[0], b[1] - d[1]);
    let (cdx, cdy) = (c[0] - d[0], c[1] - d[1]);
    let al = adx * adx + ady * ady;
    let bl = bdx * bdx + bdy * bdy;
    let cl = cdx * cdx + cdy * cdy;
    let bc = bdx * cdy - cdx * bdy;
    let ca = cdx * ady - adx * cdy;
    let ab = adx * bdy - bdx * ady;
    let wide = |x: i64, y: i64| i128::from(x) * i128::from(y);
    let det = wide(al, bc) + wide(bl, ca) + wide(cl, ab);
    (det > 0) as i32 - (det < 0) as i32
}

/// [`incircle`] evaluated wholly in `i128`: the reference it is tested
/// against.
#[cfg(test)]
fn incircle_exact(a: [i64; 2], b: [i64; 2], c: [i64; 2], d: [i64; 2]) -> i32 {
    let (adx, ady) = (i128::from(a[0] - d[0]), i128::from(a[1] - d[1]));
    let (bdx, bdy) = (i128::from(b[0] - d[0]), i128::from(b[1] - d[1]));
    let (cdx, cdy) = (i128::from(c[0] - d[0]), i128::from(c[1] - d[1]));
    let al = adx * adx + ady * ady;
    let bl = bdx * bdx + bdy * bdy;
    let cl = cdx * cdx + cdy * cdy;
    let det =
        al * (bdx * cdy - cdx * bdy) + bl * (cdx * ady - adx * cdy) + cl * (adx * bdy - bdx * ady);
    (det > 0) as i32 - (det < 0) as i32
}

/// The constraint and side flags of edge `k` of `tri`, moved to edge 0.
#[inline]
fn flags(tri: &CdtTriangle, k: usize) -> u8 {
    ((tri.constrained >> k) & 1) | (((tri.constrained >> (k + 3)) & 1) << 3)
}

const fn next(i: usize) -> usize {
    if i == 2 {
        0
    } else {
        i + 1
    }
}
const fn prev(i: usize) -> usize {
    if i == 0 {
        2
    } else {
        i - 1
    }
}

impl<'a> Cdt<'a> {
    /// Starts a triangulation of the first `n` entries of `pts`, whose last
    /// three entries (`pts[n..n + 3]`) this call fills with a super-triangle.
    pub fn new(
        pts: &'a mut [[i32; 2]],
        n: usize,
        tris: &'a mut [CdtTriangle],
        vertex_tri: &'a mut [u32],
        stack: &'a mut [u32],
    ) -> Result<Self, SeamError> {
        if pts.len() < n + 3
            || tris.len() < triangles_needed(n)
            || vertex_tri.len() < n + 3
            || stack.len() < stack_needed(n)
        {
            return Err(SeamError::ScratchTooSmall);
        }
        if pts[..n]
            .iter()
            .any(|p| i64::from(p[0]).abs() > MAX_COORD || i64::from(p[1]).abs() > MAX_COORD)
        {
            return Err(SeamError::Internal);
        }
        pts[n] = [-SUPER, -SUPER];
        pts[n + 1] = [SUPER, -SUPER];
        pts[n + 2] = [0, SUPER];
        let s = n as u32;
        tris[0] = CdtTriangle {
            v: [s, s + 1, s + 2],
            n: [NONE; 3],
            constrained: 0,
            class: 0,
        };
        for vt in vertex_tri.iter_mut().take(n) {
            *vt = NONE;
        }
        vertex_tri[n] = 0;
        vertex_tri[n + 1] = 0;
        vertex_tri[n + 2] = 0;
        Ok(Cdt {
            pts,
            tris,
            vertex_tri,
            stack,
            n,
            len: 1,
            last: 0,
            #[cfg(test)]
            seeds: 0,
            vertex_map: true,
        })
    }

    /// Triangles built so far (including those touching the super-triangle).
    pub fn triangles(&self) -> &[CdtTriangle] {
        &self.tris[..self.len]
    }

    /// Whether vertex `v` is one of the super-triangle's.
    pub fn is_super(&self, v: u32) -> bool {
        v as usize >= self.n
    }

    /// The coordinates of vertex `v`.
    pub fn point(&self, v: u32) -> [i64; 2] {
        self.p(v)
    }

    #[inline]
    fn p(&self, v: u32) -> [i64; 2] {
        let q = self.pts[v as usize];
        [i64::from(q[0]), i64::from(q[1])]
    }

    /// Points the edge behind link `code` (if any) back at `new`.
    #[inline]
    fn relink(&mut self, code: u32, new: u32) {
        if code != NONE {
            let (t, j) = unlink(code);
            self.tris[t as usize].n[j] = new;
        }
    }

    /// Makes `vertex_tri` valid again after insertions.
    fn ensure_vertex_map(&mut self) {
        if self.vertex_map {
            return;
        }
        for (t, tri) in self.tris[..self.len].iter().enumerate() {
            for &x in &tri.v {
                self.vertex_tri[x as usize] = t as u32;
            }
        }
        self.vertex_map = true;
    }

    fn alloc(&mut self) -> Result<u32, SeamError> {
        if self.len >= self.tris.len() {
            return Err(SeamError::ScratchTooSmall);
        }
        self.len += 1;
        Ok((self.len - 1) as u32)
    }

    /// Finds the triangle containing `q`: `(t, on_edge)` where `on_edge` is
    /// the index of the edge `q` lies on, if any.
    ///
    /// A visibility walk: on a Delaunay triangulation (as during insertion)
    /// it cannot cycle; the step bound turns any surprise into an error.
    fn locate(&mut self, q: [i64; 2], start: u32) -> Result<(u32, Option<usize>), SeamError> {
        let mut t = start;
        // The edge we entered through: q is strictly on its inner side.
        let mut from = 3usize;
        let mut steps = 0usize;
        'walk: loop {
            steps += 1;
            if steps > 4 * self.len + 64 {
                return Err(SeamError::Internal);
            }
            let tri = self.tris[t as usize];
            let pv = tri.v.map(|v| self.p(v));
            let mut zero = None;
            let mut zeros = 0;
            for i in 0..3 {
                if i == from {
                    continue;
                }
                let o = orient(pv[next(i)], pv[prev(i)], q);
                if o < 0 {
                    if tri.n[i] == NONE {
                        return Err(SeamError::Internal);
                    }
                    (t, from) = unlink(tri.n[i]);
                    continue 'walk;
                }
                if o == 0 {
                    zero = Some(i);
                    zeros += 1;
                }
            }
            if zeros >= 2 {
                return Err(SeamError::DuplicatePoint);
            }
            return Ok((t, zero));
        }
    }

    fn push(&mut self, sp: &mut usize, value: u32) -> Result<(), SeamError> {
        if *sp >= self.stack.len() {
            return Err(SeamError::ScratchTooSmall);
        }
        self.stack[*sp] = value;
        *sp += 1;
        Ok(())
    }

    /// Flips the edge opposite `v[i]` of triangle `t`. `t = (p, a, b)` and
    /// its neighbour `u = (q, b, a)` become `(p, a, q)` and `(p, q, b)`.
    /// Both triangles get class `class` ([`DIRTY`] where a flip may leave a
    /// non-Delaunay edge for [`Cdt::restore_delaunay`]).
    #[inline(always)]
    fn flip(&mut self, t: u32, i: usize, class: u8) -> u32 {
        let tt = self.tris[t as usize];
        let (u, j) = unlink(tt.n[i]);
        let uu = self.tris[u as usize];
        let (p, a, b) = (tt.v[i], tt.v[next(i)], tt.v[prev(i)]);
        let q = uu.v[j];
        let (n_pa, c_pa) = (tt.n[prev(i)], flags(&tt, prev(i)));
        let (n_bp, c_bp) = (tt.n[next(i)], flags(&tt, next(i)));
        let (n_aq, c_aq) = (uu.n[next(j)], flags(&uu, next(j)));
        let (n_qb, c_qb) = (uu.n[prev(j)], flags(&uu, prev(j)));
        self.tris[t as usize] = CdtTriangle {
            v: [p, a, q],
            n: [n_aq, link(u, 2), n_pa],
            constrained: c_aq | (c_pa << 2),
            class,
        };
        self.tris[u as usize] = CdtTriangle {
            v: [p, q, b],
            n: [n_qb, n_bp, link(t, 1)],
            constrained: c_qb | (c_bp << 1),
            class,
        };
        self.relink(n_aq, link(t, 0));
        self.relink(n_pa, link(t, 2));
        self.relink(n_qb, link(u, 0));
        self.relink(n_bp, link(u, 1));
        // p and q are in both triangles; a stays in t, b in u. (During
        // insertions the map is rebuilt afterwards instead.)
        if self.vertex_map {
            self.vertex_tri[a as usize] = t;
            self.vertex_tri[b as usize] = u;
        }
        u
    }

    /// Lawson flips from the stacked (triangle, edge) pairs until every
    /// unconstrained edge is locally Delaunay.
    fn legalize(&mut self, mut sp: usize, all_edges: bool) -> Result<(), SeamError> {
        let mut budget = 64 * (self.len + 16);
        while sp > 0 {
            budget -= 1;
            if budget == 0 {
                return Err(SeamError::Internal);
            }
            sp -= 1;
            let code = self.stack[sp];
            let (t, i) = unlink(code);
            let tri = self.tris[t as usize];
            let nb = tri.n[i];
            if nb == NONE || (tri.constrained >> i) & 1 != 0 {
                continue;
            }
            let (u, j) = unlink(nb);
            let q = self.p(self.tris[u as usize].v[j]);
            let [a, b, c] = tri.v.map(|v| self.p(v));
            if incircle(a, b, c, q) > 0 {
                // After the flip t = (p, a, q), u = (p, q, b): re-check the
                // two outer edges facing away from p, and in restore mode
                // also the two through p (after an insertion those are
                // Delaunay already: p is the new point).
                // Insertion flips keep the triangulation Delaunay.
                let u2 = self.flip(t, i, if all_edges { DIRTY } else { 0 });
                self.push(&mut sp, link(t, 0))?;
                self.push(&mut sp, link(u2, 0))?;
                if all_edges {
                    self.push(&mut sp, link(t, 2))?;
                    self.push(&mut sp, link(u2, 1))?;
                }
            }
        }
        Ok(())
    }

    /// Inserts input point `v` (0-based, `< n`).
    pub fn insert(&mut self, v: u32) -> Result<(), SeamError> {
        let q = self.p(v);
        let (t, on_edge) = self.locate(q, self.last)?;
        let mut sp = 0usize;
        match on_edge {
            None => {
                let tri = self.tris[t as usize];
                let [a, b, c] = tri.v;
                let t1 = self.alloc()?;
                let t2 = self.alloc()?;
                let c0 = |k: usize| flags(&tri, k);
                // t = (v, b, c), t1 = (v, c, a), t2 = (v, a, b).
                self.tris[t as usize] = CdtTriangle {
                    v: [v, b, c],
                    n: [tri.n[0], link(t1, 2), link(t2, 1)],
                    constrained: c0(0),
                    class: 0,
                };
                self.tris[t1 as usize] = CdtTriangle {
                    v: [v, c, a],
                    n: [tri.n[1], link(t2, 2), link(t, 1)],
                    constrained: c0(1),
                    class: 0,
                };
                self.tris[t2 as usize] = CdtTriangle {
                    v: [v, a, b],
                    n: [tri.n[2], link(t, 2), link(t1, 1)],
                    constrained: c0(2),
                    class: 0,
                };
                // Edge 0 of t still faces tri.n[0].
                self.relink(tri.n[1], link(t1, 0));
                self.relink(tri.n[2], link(t2, 0));
                for x in [t, t1, t2] {
                    self.push(&mut sp, link(x, 0))?;
                }
            }
            Some(i) => {
                // q on the edge opposite v[i] of t: split t and its neighbour.
                let tri = self.tris[t as usize];
                if tri.n[i] == NONE || (tri.constrained >> i) & 1 != 0 {
                    return Err(SeamError::Internal);
                }
                let (u, j) = unlink(tri.n[i]);
                let uu = self.tris[u as usize];
                let (p, a, b) = (tri.v[i], tri.v[next(i)], tri.v[prev(i)]);
                let r = uu.v[j];
                let n_pa = tri.n[prev(i)];
                let n_bp = tri.n[next(i)];
                let n_ar = uu.n[next(j)];
                let n_rb = uu.n[prev(j)];
                let (c_pa, c_bp) = (flags(&tri, prev(i)), flags(&tri, next(i)));
                let (c_ar, c_rb) = (flags(&uu, next(j)), flags(&uu, prev(j)));
                let t1 = self.alloc()?;
                let u1 = self.alloc()?;
                // t = (v, p, a), t1 = (v, b, p), u = (v, a, r), u1 = (v, r, b).
                self.tris[t as usize] = CdtTriangle {
                    v: [v, p, a],
                    n: [n_pa, link(u, 2), link(t1, 1)],
                    constrained: c_pa,
                    class: 0,
                };
                self.tris[t1 as usize] = CdtTriangle {
                    v: [v, b, p],
                    n: [n_bp, link(t, 2), link(u1, 1)],
                    constrained: c_bp,
                    class: 0,
                };
                self.tris[u as usize] = CdtTriangle {
                    v: [v, a, r],
                    n: [n_ar, link(u1, 2), link(t, 1)],
                    constrained: c_ar,
                    class: 0,
                };
                self.tris[u1 as usize] = CdtTriangle {
                    v: [v, r, b],
                    n: [n_rb, link(t1, 2), link(u, 1)],
                    constrained: c_rb,
                    class: 0,
                };
                self.relink(n_pa, link(t, 0));
                self.relink(n_bp, link(t1, 0));
                self.relink(n_ar, link(u, 0));
                self.relink(n_rb, link(u1, 0));
                for x in [t, t1, u, u1] {
                    self.push(&mut sp, link(x, 0))?;
                }
            }
        }
        self.last = t;
        self.vertex_map = false;
        self.legalize(sp, false)
    }

    /// The triangle around `a` holding the directed edge `a → b`, with the
    /// index of `a` in it.
    fn find_edge(&self, a: u32, b: u32) -> Option<(u32, usize)> {
        let start = self.vertex_tri[a as usize];
        if start == NONE {
            return None;
        }
        let mut t = start;
        let mut k = (0..3).find(|&k| self.tris[t as usize].v[k] == a)?;
        for _ in 0..(self.len + 1) {
            let tri = &self.tris[t as usize];
            if tri.v[next(k)] == b {
                return Some((t, k));
            }
            // Rotate clockwise around a: across edge (a, v[k+1]); in the
            // neighbour that edge is opposite its j, and a is at j − 1.
            let code = tri.n[prev(k)];
            if code == NONE {
                return None;
            }
            let j;
            (t, j) = unlink(code);
            k = prev(j);
            if t == start {
                return None;
            }
        }
        None
    }

    /// Forces every segment `a → b` of `edges` in as a constraint. Those
    /// that are edges already (most, for short boundary edges) are marked in
    /// one pass over the triangles; the others go through
    /// [`Cdt::constrain`]. `out` is scratch of at least `n` entries.
    pub fn constrain_all(
        &mut self,
        edges: impl Iterator<Item = (u32, u32)> + Clone,
        out: &mut [u64],
    ) -> Result<(), SeamError> {
        const FOUND: u64 = 1 << 32;
        let n = self.n;
        if out.len() < n {
            return Err(SeamError::ScratchTooSmall);
        }
        let out = &mut out[..n];
        out.fill(u64::from(NONE));
        // One outgoing constraint per vertex is looked up in the pass; a
        // vertex with several leaves the rest to `constrain`.
        for (a, b) in edges.clone() {
            if a as usize >= n || b as usize >= n {
                return Err(SeamError::Internal);
            }
            if out[a as usize] == u64::from(NONE) {
                out[a as usize] = u64::from(b);
            }
        }
        for t in 0..self.len as u32 {
            let v = self.tris[t as usize].v;
            for i in 0..3 {
                let (x, y) = (v[next(i)] as usize, v[prev(i)]);
                // The directed edge x → y of t: t is on its left.
                if x < n && out[x] == u64::from(y) {
                    out[x] |= FOUND;
                    self.mark(t, i);
                }
            }
        }
        for (a, b) in edges {
            if out[a as usize] != (u64::from(b) | FOUND) {
                self.constrain(a, b)?;
            }
        }
        Ok(())
    }

    /// Forces the segment `a → b` into the triangulation as a constraint
    /// (Sloan's algorithm: flip crossed edges, queued, until none is left).
    pub fn constrain(&mut self, a: u32, b: u32) -> Result<(), SeamError> {
        self.ensure_vertex_map();
        if let Some((t, k)) = self.find_edge(a, b) {
            self.mark(t, prev(k));
            return Ok(());
        }
        let (pa, pb) = (self.p(a), self.p(b));
        // The triangle around a whose opposite edge the segment crosses.
        let start = self.vertex_tri[a as usize];
        let mut t = start;
        let mut first = None;
        for _ in 0..(self.len + 1) {
            let tri = self.tris[t as usize];
            let Some(k) = (0..3).find(|&k| tri.v[k] == a) else {
                return Err(SeamError::Internal);
            };
            let (x, y) = (tri.v[next(k)], tri.v[prev(k)]);
            for w in [x, y] {
                if orient(pa, pb, self.p(w)) == 0 && between(pa, pb, self.p(w)) {
                    return Err(SeamError::ConstraintThroughVertex);
                }
            }
            if orient(pa, pb, self.p(x)) < 0 && orient(pa, pb, self.p(y)) > 0 {
                first = Some((x, y, t, k));
                break;
            }
            let code = tri.n[prev(k)];
            if code == NONE {
                break;
            }
            t = unlink(code).0;
            if t == start {
                break;
            }
        }
        let Some((mut r, mut l, mut cur, mut e)) = first else {
            return Err(SeamError::Internal);
        };
        // Queue every crossed edge as (right, left) vertex pairs, walking
        // along the segment from a to b: edge `e` of triangle `cur` is the
        // crossed edge r–l, the triangle beyond it the next one.
        let cap = self.stack.len() / 2;
        let (mut head, mut count) = (0usize, 0usize);
        let mut steps = 0usize;
        loop {
            let code = self.tris[cur as usize].n[e];
            if code == NONE {
                return Err(SeamError::Internal);
            }
            // Beyond the edge: tq = (q, l, r) with the edge opposite q.
            let (tq, j) = unlink(code);
            let tri = self.tris[tq as usize];
            if (tri.constrained >> j) & 1 != 0 {
                return Err(SeamError::ConstraintsCross);
            }
            self.enqueue(head, &mut count, cap, r, l)?;
            let q = tri.v[j];
            if q == b {
                break;
            }
            let o = orient(pa, pb, self.p(q));
            if o == 0 {
                return Err(SeamError::ConstraintThroughVertex);
            }
            // The next crossed edge is q–r (opposite l) or l–q (opposite r).
            if o > 0 {
                l = q;
                (cur, e) = (tq, next(j));
            } else {
                r = q;
                (cur, e) = (tq, prev(j));
            }
            steps += 1;
            if steps > self.len {
                return Err(SeamError::Internal);
            }
        }
        let mut budget = 64 * (count + 16) * (count + 16);
        while count > 0 {
            budget -= 1;
            if budget == 0 {
                return Err(SeamError::Internal);
            }
            let (r, l) = (self.stack[2 * head], self.stack[2 * head + 1]);
            head = (head + 1) % cap;
            count -= 1;
            let Some((t, k)) = self.find_edge(r, l) else {
                return Err(SeamError::Internal);
            };
            let i = prev(k);
            let tri = self.tris[t as usize];
            if tri.n[i] == NONE {
                return Err(SeamError::Internal);
            }
            let (u, j) = unlink(tri.n[i]);
            let uu = self.tris[u as usize];
            let (p, q) = (tri.v[i], uu.v[j]);
            let (pp, pq) = (self.p(p), self.p(q));
            // t = (p, r, l), u = (q, l, r): convex iff pq separates r and l.
            let convex = orient(pp, pq, self.p(r)) < 0 && orient(pp, pq, self.p(l)) > 0;
            if !convex {
                self.enqueue(head, &mut count, cap, r, l)?;
                continue;
            }
            self.flip(t, i, DIRTY);
            let crosses = p != a
                && p != b
                && q != a
                && q != b
                && (orient(pa, pb, pp) > 0) != (orient(pa, pb, pq) > 0)
                && orient(pa, pb, pp) != 0
                && orient(pa, pb, pq) != 0;
            if crosses {
                // Keep (right, left) order relative to a → b.
                let (nr, nl) = if orient(pa, pb, pp) < 0 {
                    (p, q)
                } else {
                    (q, p)
                };
                self.enqueue(head, &mut count, cap, nr, nl)?;
            }
        }
        match self.find_edge(a, b) {
            Some((t, k)) => {
                self.mark(t, prev(k));
                Ok(())
            }
            None => Err(SeamError::Internal),
        }
    }

    fn enqueue(
        &mut self,
        head: usize,
        count: &mut usize,
        cap: usize,
        r: u32,
        l: u32,
    ) -> Result<(), SeamError> {
        if *count >= cap {
            return Err(SeamError::ScratchTooSmall);
        }
        let slot = (head + *count) % cap;
        self.stack[2 * slot] = r;
        self.stack[2 * slot + 1] = l;
        *count += 1;
        Ok(())
    }

    /// Marks the edge opposite `v[i]` of `t` as a constraint whose left
    /// (hole) side is `t`.
    fn mark(&mut self, t: u32, i: usize) {
        self.tris[t as usize].constrained |= (1 << i) | (1 << (i + 3));
        let code = self.tris[t as usize].n[i];
        if code != NONE {
            let (u, j) = unlink(code);
            self.tris[u as usize].constrained |= 1 << j;
        }
    }

    /// Restores the Delaunay property of every unconstrained edge of the
    /// triangles that constraint recovery flipped (where it left
    /// non-Delaunay edges).
    pub fn restore_delaunay(&mut self) -> Result<(), SeamError> {
        let mut sp = 0usize;
        for t in 0..self.len as u32 {
            if self.tris[t as usize].class != DIRTY {
                continue;
            }
            self.tris[t as usize].class = 0;
            for i in 0..3 {
                if sp >= self.stack.len() / 2 {
                    self.legalize(sp, true)?;
                    sp = 0;
                }
                self.stack[sp] = link(t, i);
                sp += 1;
            }
        }
        self.legalize(sp, true)
    }

    #[cfg(test)] // the step-by-step reference of classify_gap_regions
    /// Starts classification: every triangle unknown.
    pub fn begin_classify(&mut self) {
        for t in self.tris[..self.len].iter_mut() {
            t.class = 0;
        }
        self.seeds = 0;
    }

    #[cfg(test)] // the step-by-step reference of classify_gap_regions
    /// Seeds every triangle next to a constraint: [`HOLE`] on the
    /// constraint's left side, [`GAP`] on its right.
    pub fn seed_from_constraints(&mut self) -> Result<(), SeamError> {
        let mut sp = self.seeds;
        for t in 0..self.len as u32 {
            let tri = self.tris[t as usize];
            let mut class = 0u8;
            for i in 0..3 {
                if (tri.constrained >> i) & 1 == 0 {
                    continue;
                }
                let side = if (tri.constrained >> (i + 3)) & 1 != 0 {
                    HOLE
                } else {
                    GAP
                };
                if class != 0 && class != side {
                    return Err(SeamError::RegionsInconsistent);
                }
                class = side;
            }
            if class != 0 {
                self.tris[t as usize].class = class;
                self.push(&mut sp, t)?;
            }
        }
        self.seeds = sp;
        Ok(())
    }

    /// Classifies every triangle in one go (seed from the constraints, then
    /// flood; the tests check it against those steps done one by one), and
    /// drops single-source regions (a gap region whose real vertices all
    /// come from one donut lies between the rims of one piece: unscanned
    /// space, not a seam), with one flood per gap region: triangles on a
    /// constraint's right seed [`GAP`], on its left [`HOLE`]; each gap
    /// region floods across unconstrained edges and stays [`GAP`] if its
    /// real vertices have several `source`s, else turns [`HOLE`]. Triangles
    /// no gap region reaches are left unclassified (0) or [`HOLE`]. A gap
    /// region that reaches a hole seed is an error
    /// ([`SeamError::RegionsInconsistent`]). Returns the triangles turned.
    pub fn classify_gap_regions(
        &mut self,
        source: impl Fn(u32) -> u32,
    ) -> Result<usize, SeamError> {
        const SEED: u8 = 4;
        let len = self.len;
        if self.stack.len() < 2 * len {
            return Err(SeamError::ScratchTooSmall);
        }
        for tri in self.tris[..len].iter_mut() {
            let c = tri.constrained;
            let (edges, left) = (c & 7, (c >> 3) & 7);
            tri.class = if edges == 0 {
                0
            } else if left == 0 {
                SEED
            } else if left == edges {
                HOLE
            } else {
                // Gap on one constraint's side, hole on another's.
                return Err(SeamError::RegionsInconsistent);
            };
        }
        let mut dropped = 0;
        for start in 0..len as u32 {
            if self.tris[start as usize].class != SEED {
                continue;
            }
            // The region's triangles go to stack[len..], the DFS to stack[..len].
            let (mut sp, mut members) = (0usize, 0usize);
            self.tris[start as usize].class = GAP;
            self.stack[0] = start;
            sp += 1;
            let mut first: Option<u32> = None;
            let mut mixed = false;
            while sp > 0 {
                sp -= 1;
                let t = self.stack[sp];
                // Only a region that stays single-source is revisited.
                if !mixed {
                    self.stack[len + members] = t;
                    members += 1;
                }
                let tri = self.tris[t as usize];
                // Once mixed, the sources no longer matter.
                for &v in &tri.v {
                    if mixed || self.is_super(v) {
                        continue;
                    }
                    let src = source(v);
                    match first {
                        None => first = Some(src),
                        Some(f) if f != src => mixed = true,
                        _ => {}
                    }
                }
                for i in 0..3 {
                    if tri.n[i] == NONE || (tri.constrained >> i) & 1 != 0 {
                        continue;
                    }
                    let u = unlink(tri.n[i]).0 as usize;
                    match self.tris[u].class {
                        GAP => {}
                        HOLE => return Err(SeamError::RegionsInconsistent),
                        _ => {
                            self.tris[u].class = GAP;
                            if sp >= len {
                                return Err(SeamError::ScratchTooSmall);
                            }
                            self.stack[sp] = u as u32;
                            sp += 1;
                        }
                    }
                }
            }
            if !mixed {
                dropped += members;
                for k in 0..members {
                    let t = self.stack[len + k];
                    self.tris[t as usize].class = HOLE;
                }
            }
        }
        Ok(dropped)
    }

    #[cfg(test)] // the step-by-step reference of classify_gap_regions
    /// Floods the seeded classes across unconstrained edges.
    pub fn finish_classify(&mut self) -> Result<(), SeamError> {
        let mut sp = self.seeds;
        while sp > 0 {
            sp -= 1;
            let t = self.stack[sp];
            let tri = self.tris[t as usize];
            for i in 0..3 {
                if tri.n[i] == NONE || (tri.constrained >> i) & 1 != 0 {
                    continue;
                }
                let u = unlink(tri.n[i]).0;
                let uc = self.tris[u as usize].class;
                if uc == 0 {
                    self.tris[u as usize].class = tri.class;
                    self.push(&mut sp, u)?;
                } else if uc != tri.class {
                    return Err(SeamError::RegionsInconsistent);
                }
            }
        }
        self.seeds = 0;
        Ok(())
    }
}

/// Whether `x`, collinear with segment `ab`, lies strictly inside it.
fn between(a: [i64; 2], b: [i64; 2], x: [i64; 2]) -> bool {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ax = [x[0] - a[0], x[1] - a[1]];
    let d = ab[0] * ax[0] + ab[1] * ax[1];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    d > 0 && d < len2
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Scratch {
        pts: [[i32; 2]; 403],
        tris: [CdtTriangle; 812],
        vt: [u32; 403],
        stack: [u32; 6 * 403 + 64],
    }

    fn scratch() -> Scratch {
        Scratch {
            pts: [[0; 2]; 403],
            tris: [CdtTriangle::default(); 812],
            vt: [0; 403],
            stack: [0; 6 * 403 + 64],
        }
    }

    fn lcg(s: &mut u64) -> i64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 33) % 2001) as i64 - 1000
    }

    /// Every triangle is CCW and its neighbours point back across the same
    /// edge.
    fn check_valid(c: &Cdt<'_>) {
        for (t, tri) in c.triangles().iter().enumerate() {
            let [a, b, d] = tri.v.map(|v| c.p(v));
            assert!(orient(a, b, d) > 0, "triangle {t} is not CCW");
            for i in 0..3 {
                if tri.n[i] == NONE {
                    continue;
                }
                let (x, y) = (tri.v[next(i)], tri.v[prev(i)]);
                let (u, j) = unlink(tri.n[i]);
                let uu = c.triangles()[u as usize];
                assert_eq!(uu.n[j], link(t as u32, i), "back pointer");
                assert_eq!((uu.v[next(j)], uu.v[prev(j)]), (y, x), "shared edge");
                assert_eq!((tri.constrained >> i) & 1, (uu.constrained >> j) & 1);
            }
        }
    }

    #[test]
    fn predicates_are_exact() {
        assert!(orient([0, 0], [1, 0], [0, 1]) > 0);
        assert_eq!(orient([0, 0], [2, 2], [5, 5]), 0);
        let big = MAX_COORD;
        assert!(orient([-big, -big], [big, -big], [big, big]) > 0);
        // Cocircular: the unit square's corners.
        assert_eq!(incircle([0, 0], [10, 0], [10, 10], [0, 10]), 0);
        assert_eq!(incircle([0, 0], [10, 0], [10, 10], [5, 5]), 1);
        assert_eq!(incircle([0, 0], [10, 0], [10, 10], [50, 50]), -1);
        // Near-degenerate large coordinates: the filter defers to exact.
        let (a, b, c) = ([-big, 0], [big, 0], [0, big]);
        assert_eq!(incircle(a, b, c, [0, -big]), 0);
        assert_eq!(incircle(a, b, c, [0, -big + 1]), 1);
        assert_eq!(incircle(a, b, c, [0, -big - 1]), -1);
        assert_eq!(
            incircle(a, b, c, [3, -big + 7]),
            incircle_exact(a, b, c, [3, -big + 7])
        );
    }

    #[test]
    fn incircle_matches_the_i128_reference_up_to_the_super_triangle() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut coord = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // Extremes (±2^28, the super-triangle's) and everything between.
            match x % 4 {
                0 => i64::from(SUPER),
                1 => -i64::from(SUPER),
                _ => (x >> 8) as i64 % (i64::from(SUPER) + 1),
            }
        };
        for _ in 0..20_000 {
            let p: [[i64; 2]; 4] = core::array::from_fn(|_| [coord(), coord()]);
            assert_eq!(
                incircle(p[0], p[1], p[2], p[3]),
                incircle_exact(p[0], p[1], p[2], p[3])
            );
        }
    }

    #[test]
    fn random_points_triangulate_validly_and_delaunay() {
        let mut s = scratch();
        let mut seed = 7u64;
        let n = 400;
        for p in s.pts.iter_mut().take(n) {
            *p = [
                (lcg(&mut seed) * 1000) as i32,
                (lcg(&mut seed) * 1000) as i32,
            ];
        }
        // Duplicates would be an error: make coordinates unique by index.
        for (k, p) in s.pts.iter_mut().take(n).enumerate() {
            p[0] += k as i32;
        }
        let mut c = Cdt::new(&mut s.pts, n, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        for v in 0..n as u32 {
            c.insert(v).unwrap();
        }
        // n points + 3 super vertices, all interior but the super ones:
        // F = 2V − 5 for a triangulated triangle.
        assert_eq!(c.triangles().len(), 2 * (n + 3) - 5);
        check_valid(&c);
        for (t, tri) in c.triangles().iter().enumerate() {
            for i in 0..3 {
                if tri.n[i] == NONE {
                    continue;
                }
                let (u, j) = unlink(tri.n[i]);
                let uu = c.triangles()[u as usize];
                assert_eq!(uu.n[j], link(t as u32, i));
                let [a, b, d] = tri.v.map(|v| c.p(v));
                assert!(incircle(a, b, d, c.p(uu.v[j])) <= 0, "non-Delaunay edge");
            }
        }
    }

    #[test]
    fn constraints_are_forced_in_and_sides_classified() {
        // A square ring: outer square CCW (region on its left is the ring),
        // inner square CW; plus a grid of points that make the constraints
        // cross many Delaunay edges.
        let mut s = scratch();
        let mut pts = [[0i32; 2]; 40];
        let ring = [
            [-100, -100],
            [100, -100],
            [100, 100],
            [-100, 100],
            [-30, -30],
            [-30, 30],
            [30, 30],
            [30, -30],
        ];
        pts[..8].copy_from_slice(&ring);
        let mut k = 8;
        for x in [-60i32, 0, 60] {
            for y in [-80i32, -50, 50, 80] {
                pts[k] = [x + 1, y + 3];
                k += 1;
            }
        }
        let n = k;
        s.pts[..n].copy_from_slice(&pts[..n]);
        let mut c = Cdt::new(&mut s.pts, n, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        for v in 0..n as u32 {
            c.insert(v).unwrap();
        }
        // Directed so that the ring (the region to keep) is on the right:
        // outer square clockwise, inner square counter-clockwise.
        let edges = [
            (0, 3),
            (3, 2),
            (2, 1),
            (1, 0),
            (4, 7),
            (7, 6),
            (6, 5),
            (5, 4),
        ];
        for (a, b) in edges {
            c.constrain(a, b).unwrap();
        }
        check_valid(&c);
        for (a, b) in edges {
            let (t, k) = c.find_edge(a, b).expect("constraint present");
            assert_eq!((c.triangles()[t as usize].constrained >> prev(k)) & 1, 1);
        }
        c.restore_delaunay().unwrap();
        c.begin_classify();
        c.seed_from_constraints().unwrap();
        c.finish_classify().unwrap();
        check_valid(&c);
        // Gap triangles tile the ring exactly: area 200² − 60², in units of
        // twice the area.
        let mut twice_area = 0i64;
        for tri in c.triangles() {
            assert_ne!(tri.class, 0);
            if tri.class == GAP {
                assert!(tri.v.iter().all(|&v| !c.is_super(v)));
                let [a, b, d] = tri.v.map(|v| c.p(v));
                twice_area += orient(a, b, d);
            }
        }
        assert_eq!(twice_area, 2 * (200 * 200 - 60 * 60));
        let mut stepwise = [([0u32; 3], 0u8); 812];
        let len = c.triangles().len();
        for (k, t) in c.triangles().iter().enumerate() {
            stepwise[k] = (t.v, t.class);
        }

        // The same with all constraints at once and the one-flood
        // classification: the same triangles and gap.
        let mut s = scratch();
        s.pts[..n].copy_from_slice(&pts[..n]);
        let mut out = [0u64; 40];
        let mut c = Cdt::new(&mut s.pts, n, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        for v in 0..n as u32 {
            c.insert(v).unwrap();
        }
        c.constrain_all(edges.iter().copied(), &mut out).unwrap();
        check_valid(&c);
        c.restore_delaunay().unwrap();
        // Sources: the outer square's corners and the rest differ (mixed).
        assert_eq!(c.classify_gap_regions(|v| u32::from(v < 4)).unwrap(), 0);
        assert_eq!(c.triangles().len(), len);
        for (a, b) in stepwise.iter().zip(c.triangles()) {
            assert_eq!(a.0, b.v);
            assert_eq!(a.1 == GAP, b.class == GAP);
        }
        // One source only: the whole ring is dropped.
        let gap = c.triangles().iter().filter(|t| t.class == GAP).count();
        assert_eq!(c.classify_gap_regions(|_| 7).unwrap(), gap);
        assert!(c.triangles().iter().all(|t| t.class != GAP));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let mut s = scratch();
        s.pts[0] = [5, 5];
        s.pts[1] = [5, 5];
        let mut c = Cdt::new(&mut s.pts, 2, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        c.insert(0).unwrap();
        assert_eq!(c.insert(1), Err(SeamError::DuplicatePoint));
        let mut s = scratch();
        assert!(matches!(
            Cdt::new(&mut s.pts, 401, &mut s.tris, &mut s.vt, &mut s.stack),
            Err(SeamError::ScratchTooSmall)
        ));
        let mut s = scratch();
        s.pts[0] = [MAX_COORD as i32 + 1, 0];
        assert!(Cdt::new(&mut s.pts, 1, &mut s.tris, &mut s.vt, &mut s.stack).is_err());
        // A constraint through another point.
        let mut s = scratch();
        s.pts[..3].copy_from_slice(&[[0, 0], [10, 0], [20, 0]]);
        s.pts[3] = [5, 9];
        let mut c = Cdt::new(&mut s.pts, 4, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        for v in 0..4 {
            c.insert(v).unwrap();
        }
        assert_eq!(c.constrain(0, 2), Err(SeamError::ConstraintThroughVertex));
        // Crossing constraints.
        let mut s = scratch();
        s.pts[..4].copy_from_slice(&[[0, 0], [10, 10], [0, 10], [10, 0]]);
        let mut c = Cdt::new(&mut s.pts, 4, &mut s.tris, &mut s.vt, &mut s.stack).unwrap();
        for v in 0..4 {
            c.insert(v).unwrap();
        }
        c.constrain(0, 1).unwrap();
        assert_eq!(c.constrain(2, 3), Err(SeamError::ConstraintsCross));
    }
}
