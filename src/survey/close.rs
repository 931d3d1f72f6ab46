//! Watertight model: the holes of a meshed scan closed after the per-frame
//! mesher (which stays untouched).
//!
//! A scan's mesh is a radial graph seen from the sensor (the origin of its
//! coordinates): every hole is a region of directions the sensor got no
//! surface for. So holes are closed *as the sensor sees them*:
//!
//! 1. **Boundary loops.** Every directed edge `a→b` without its twin `b→a`
//!    is a boundary edge; its hole runs `b→a`. The hole edges are chained
//!    into cycles (the smallest unused outgoing hole edge first, so the
//!    result is deterministic), and a cycle that passes a vertex twice (two
//!    holes touching at a corner) is split there into simple loops.
//! 2. **Small holes** (at most [`CloseConfig::max_hole_edges`] edges,
//!    [`CloseConfig::max_hole_m`] metres across and
//!    [`CloseConfig::max_hole_sr`] steradians seen from the sensor) are
//!    triangulated by ear
//!    clipping in the gnomonic projection of the loop's directions about
//!    their mean: the fill is a radial graph over the hole's directions, so
//!    it neither folds nor crosses itself as seen from the sensor, and its
//!    triangles are wound like the mesh's (each boundary edge is used once
//!    in each direction). The ear with the shortest new diagonal goes
//!    first, so a long thin hole is zipped across between samples seen side
//!    by side. A diagonal that is already an edge of the mesh
//!    (or of an earlier fill) is never added; where no ear remains (a loop
//!    whose projection is not simple), the rest is fanned from a new vertex
//!    at its centroid, whose spokes are new edges.
//!    A hole that is an occlusion's shadow (a pillar's silhouette in front
//!    of the wall behind it) has a near and a far side; the sensor's last
//!    sample on the far side and its first on the near one are a sample
//!    gap apart, and the true silhouette lies between them. A fill
//!    triangle slanting from near to far would put the shadow's edge at
//!    the far sample; instead every fill diagonal whose ends' ranges
//!    differ by more than [`CloseConfig::step_ratio`] gets two vertices on
//!    one ray between its ends, and its triangles are cut there: the near
//!    surface runs on to that ray, steps along it, and the far surface
//!    takes over. The ray is the silhouette estimated from the near
//!    surface's profile (the osculating circle through the near sample and
//!    the two behind it, projected along the contour, and its tangent from
//!    the sensor; the median of the estimates within
//!    [`SILHOUETTE_WINDOW_DEG`]), or the middle direction where the profile
//!    is flat or concave (no contour within reach) or puts the contour well
//!    beyond the far sample (a flat face ending at a sharp corner). The
//!    far vertex continues the far surface along the line through the far
//!    sample and the one beyond it.
//! 3. **Gallery ends.** An opening that subtends no more than
//!    [`CloseConfig::max_hole_sr`] from the sensor but is too wide or too
//!    long for a hole is a drift running on beyond what the sensor saw (its
//!    rim ragged at the reach of the scan along floor, walls and roof): it
//!    is *spanned across* at its rim by the same triangulation as a small
//!    hole (without the shadow steps), never fanned from the sensor —
//!    a fan from the sensor would cut the gallery's cross-sections short
//!    all the way out to the rim. Where [`CloseConfig::span_ends`] is off,
//!    ends are capped as large openings are (the earlier behaviour).
//!    Sections beyond the last station the scan saw all round cross the
//!    span; their trust says so ([`crate::survey::section::Section::trust`]).
//! 4. **Large openings** (the motor base's blind cone, unscanned space
//!    around the sensor) are
//!    *capped* by a fan from the sensor origin: the cap's triangles lie
//!    along the rays that bound the opening, so the closed model is the
//!    region seen from the sensor with nothing claimed in the directions it
//!    did not see (each cap has its own apex vertex at the origin, so caps
//!    that touch never share a spoke).
//!
//! Every added triangle is flagged synthetic and comes after the mesh's own
//! triangles. The result is a closed, consistently oriented 2-manifold in
//! the sense of [`crate::mesh::mesh_stats`] (every edge in exactly two
//! triangles, once in each direction).
//!
//! A mesh that is not an oriented 2-manifold with boundary to begin with (an
//! edge in more than two triangles, two triangles using an edge in the same
//! direction, a triangle with a repeated vertex) has no well-defined holes:
//! it is refused with a [`CloseError`] naming the first offending edge or
//! triangle. No repair is attempted: the mesher never makes such meshes.

/// Limits of hole closing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloseConfig {
    /// Holes with more boundary edges than this are capped, not filled.
    pub max_hole_edges: usize,
    /// Holes wider than this (largest distance between two of their
    /// vertices, metres) are capped, not filled.
    pub max_hole_m: f64,
    /// Holes that cover more than this solid angle seen from the sensor
    /// (steradians) are capped, not filled: what the sensor did not see
    /// over a wide cone is not guessed.
    pub max_hole_sr: f64,
    /// Where the sensor was (the apex of the caps), metres; the origin of
    /// the scan's coordinates.
    pub sensor_origin: [f64; 3],
    /// A fill edge whose ends' ranges differ by more than this factor
    /// crosses an occlusion (a shadow): the fill steps there along the
    /// ray of the estimated silhouette instead of slanting across
    /// (see the module documentation); 1 or less turns it off. The
    /// mesher's own depth-discontinuity factor.
    pub step_ratio: f64,
    /// Whether openings too wide for a hole but subtending no more than
    /// `max_hole_sr` (gallery ends) are spanned across at their rim rather
    /// than capped from the sensor; see the module documentation.
    pub span_ends: bool,
}

/// Ends with more edges than this are capped (spanning them costs the
/// square of their length).
pub const MAX_END_EDGES: usize = 2048;

impl Default for CloseConfig {
    /// 1024 edges, 12 m and 0.35 sr (a cone of 19° half-angle): every wet
    /// patch (at most 0.12 sr), occlusion shadow (thin slits in direction,
    /// up to 9 m long), missing column and missing donut edge of the demo
    /// gallery is filled; the motor base's blind cone (30° half-angle,
    /// 0.84 sr) is capped.
    fn default() -> Self {
        CloseConfig {
            max_hole_edges: 1024,
            max_hole_m: 12.0,
            max_hole_sr: 0.35,
            sensor_origin: [0.0; 3],
            step_ratio: 1.5,
            span_ends: true,
        }
    }
}

/// Why a mesh could not be closed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CloseError {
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
    /// A triangle repeats a vertex.
    #[error("triangle {triangle} repeats a vertex; the mesh is not a 2-manifold")]
    DegenerateTriangle {
        /// Triangle number.
        triangle: usize,
    },
    /// An edge is used twice in the same direction: by more than two
    /// triangles, or by two that are wound oppositely.
    #[error(
        "edge {from}→{to} is used twice in the same direction (a non-manifold edge or an \
         orientation conflict, see `oramg stats`); such a mesh has no well-defined holes"
    )]
    NotManifold {
        /// First vertex of the edge.
        from: u32,
        /// Second vertex of the edge.
        to: u32,
    },
    /// The mesh has more vertices than 32-bit indices can address once the
    /// added ones are counted.
    #[error("the closed mesh would need more than 2^32 vertices")]
    TooManyVertices,
}

/// What closing did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CloseReport {
    /// Boundary edges of the input.
    pub boundary_edges: usize,
    /// Simple boundary loops found.
    pub loops: usize,
    /// Loops filled by triangulation.
    pub holes_closed: usize,
    /// Of those, loops (or rests of loops) fanned from a centroid vertex
    /// because ear clipping found no valid ear.
    pub centroid_fans: usize,
    /// Loops capped by a fan from the sensor origin.
    pub caps_added: usize,
    /// Gallery ends spanned across at their rim (counted apart from
    /// `holes_closed`).
    pub ends_spanned: usize,
    /// Area of the triangles spanning ends, m².
    pub end_area_m2: f64,
    /// Triangles added (all flagged synthetic).
    pub synthetic_triangles: usize,
    /// Vertices added (centroids and cap apexes).
    pub synthetic_vertices: usize,
    /// Area of the added triangles, m².
    pub synthetic_area_m2: f64,
    /// Area of the whole closed model, m².
    pub area_m2: f64,
    /// Area of the added triangles in caps alone, m².
    pub cap_area_m2: f64,
    /// The rock the closed model may leave out behind its filled holes
    /// (shadows behind obstacles), m³: see [`CloseReport::unseen_volume_bound_m3`].
    pub shadow_volume_bound_m3: f64,
    /// The same behind its caps (the motor base's blind cone, unscanned
    /// space around the sensor), m³.
    pub cap_volume_bound_m3: f64,
    /// Shadow steps made (silhouettes of occluders, see the module
    /// documentation).
    pub silhouette_steps: usize,
    /// The rock hidden behind occluders (a pillar's shadow), m³, estimated
    /// from the silhouette steps: see [`occluded_volume`]. `None` where
    /// there were more than [`MAX_SILHOUETTES`] steps to pair.
    pub occluded_volume_m3: Option<f64>,
}

impl CloseReport {
    /// How much rock volume the closed model may leave out where the scan
    /// saw nothing, m³: the model is the region *seen* from the sensor,
    /// closed by synthetic surface (filled holes, caps), and occluders hide
    /// what lies behind them. The occluders' part is
    /// [`CloseReport::occluded_volume_m3`] (0 where not estimated); behind
    /// each synthetic patch the rock can lie farther than the patch: its
    /// bound is
    /// the part of its cone from the sensor (the directions it covers) out
    /// to its rim's farthest sample, less what the model already encloses
    /// in those directions: `Σ (Ω_t R³ / 3 − V_t)` over the patch's
    /// triangles (`Ω_t` the triangle's signed solid angle, `V_t` its
    /// signed tetrahedron with the sensor; a cap has `V = 0` and the
    /// rim's solid angle). It assumes the rock behind a patch is no
    /// farther than the surface seen around it (a shadow on the wall
    /// behind an obstacle, the floor under the base): an estimate, not a
    /// guarantee. Gallery ends spanned across are not in it: a drift runs
    /// on beyond them without bound (volumes are taken between stations
    /// there).
    pub fn unseen_volume_bound_m3(&self) -> f64 {
        self.shadow_volume_bound_m3
            + self.cap_volume_bound_m3
            + self.occluded_volume_m3.unwrap_or(0.0)
    }

    /// The synthetic share of the closed model's area, 0..=1.
    pub fn synthetic_share(&self) -> f64 {
        if self.area_m2 > 0.0 {
            self.synthetic_area_m2 / self.area_m2
        } else {
            0.0
        }
    }
}

/// A closed model: the input's vertices and triangles, then the added ones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClosedMesh {
    /// Vertices: the input's, then the added ones.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles: the input's, then the synthetic ones.
    pub triangles: Vec<[u32; 3]>,
    /// Triangles from this index on are synthetic.
    pub first_synthetic: usize,
    /// Triangles from this index on (at least `first_synthetic`) span
    /// gallery ends: a drift running on beyond what the scan reached,
    /// closed across its rim. A station whose outline crosses them is not
    /// fully seen.
    pub first_gallery_end: usize,
    /// What closing did.
    pub report: CloseReport,
}

impl ClosedMesh {
    /// Per triangle: whether it was added.
    pub fn synthetic_flags(&self) -> Vec<bool> {
        (0..self.triangles.len())
            .map(|k| k >= self.first_synthetic)
            .collect()
    }

    /// Per triangle: whether it spans a gallery end (see
    /// [`ClosedMesh::first_gallery_end`]).
    pub fn gallery_end_flags(&self) -> Vec<bool> {
        (0..self.triangles.len())
            .map(|k| k >= self.first_gallery_end)
            .collect()
    }
}

use super::vec3::{add, cross, dot, norm, sub, unit, widen, V3};

/// Outgoing directed edges per vertex, compressed rows: `targets[start[v]
/// .. start[v + 1]]` are the `b` of every triangle edge `v→b`.
struct Outgoing {
    start: Vec<u32>,
    targets: Vec<u32>,
}

impl Outgoing {
    fn build(vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut start = vec![0u32; vertices + 1];
        for t in triangles {
            for &a in t {
                start[a as usize + 1] += 1;
            }
        }
        for v in 0..vertices {
            start[v + 1] += start[v];
        }
        // Filled from each row's end downwards, so `start` ends up as the
        // rows' beginnings again without a second array.
        let mut targets = vec![0u32; triangles.len() * 3];
        let mut end: Vec<u32> = start[1..].to_vec();
        for t in triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let slot = &mut end[a as usize];
                *slot -= 1;
                targets[*slot as usize] = b;
            }
        }
        Outgoing { start, targets }
    }
    fn of(&self, v: u32) -> &[u32] {
        &self.targets[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
    fn has(&self, a: u32, b: u32) -> bool {
        self.of(a).contains(&b)
    }
    /// An undirected edge `a`–`b` exists.
    fn edge(&self, a: u32, b: u32) -> bool {
        self.has(a, b) || self.has(b, a)
    }
    /// Every vertex sharing a triangle edge with `v`: the targets of its
    /// outgoing edges, and those reached only by an edge into `v` (the
    /// open side of a boundary vertex's fan: the third corner of that
    /// triangle, an outgoing target of one of `v`'s targets).
    fn neighbours(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        self.of(v).iter().copied().chain(
            self.of(v)
                .iter()
                .flat_map(move |&w| self.of(w).iter().copied())
                .filter(move |&x| x != v && self.has(x, v) && !self.has(v, x)),
        )
    }
    /// The neighbours of `v` across a boundary edge (an edge without its
    /// twin, in either direction).
    fn boundary_neighbours(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        self.neighbours(v)
            .filter(move |&w| !(self.has(v, w) && self.has(w, v)))
    }
}

/// Checks that `triangles` form an oriented 2-manifold with boundary and
/// returns the directed edges without a twin (`a→b` of a triangle with no
/// `b→a` anywhere), by their first vertex, with the outgoing-edge table.
fn boundary_edges(
    vertices: usize,
    triangles: &[[u32; 3]],
) -> Result<(Vec<(u32, u32)>, Outgoing), CloseError> {
    for (triangle, t) in triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= vertices) {
            return Err(CloseError::IndexOutOfRange {
                triangle,
                index,
                vertices,
            });
        }
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(CloseError::DegenerateTriangle { triangle });
        }
    }
    let out = Outgoing::build(vertices, triangles);
    // One pass over the vertices: a directed edge twice is non-manifold or
    // wound against its neighbour; one without its twin is a boundary edge.
    let mut boundary = Vec::new();
    for a in 0..vertices as u32 {
        let targets = out.of(a);
        for (k, &b) in targets.iter().enumerate() {
            if targets[k + 1..].contains(&b) {
                return Err(CloseError::NotManifold { from: a, to: b });
            }
            if !out.of(b).contains(&a) {
                boundary.push((a, b));
            }
        }
    }
    Ok((boundary, out))
}

/// The hole loops: cycles of hole edges (`b→a` for each boundary edge
/// `a→b`), split into simple loops where a cycle passes a vertex twice.
fn hole_loops(boundary: &[(u32, u32)]) -> Vec<Vec<u32>> {
    // Hole edges sorted by their start vertex: `(start, end)`.
    let mut hole: Vec<(u32, u32)> = boundary.iter().map(|&(a, b)| (b, a)).collect();
    hole.sort_unstable();
    let mut used = vec![false; hole.len()];
    let first_from = |v: u32, hole: &[(u32, u32)]| hole.partition_point(|e| e.0 < v);
    let mut loops = Vec::new();
    for seed in 0..hole.len() {
        if used[seed] {
            continue;
        }
        // Walk one cycle; every vertex has as many hole edges in as out, so
        // the walk returns to its start.
        let mut cycle = vec![hole[seed].0];
        used[seed] = true;
        let mut at = hole[seed].1;
        while at != cycle[0] {
            cycle.push(at);
            let mut k = first_from(at, &hole);
            while k < hole.len() && hole[k].0 == at && used[k] {
                k += 1;
            }
            if k >= hole.len() || hole[k].0 != at {
                // Cannot happen for a manifold mesh's boundary; a dangling
                // walk is dropped rather than trusted.
                cycle.clear();
                break;
            }
            used[k] = true;
            at = hole[k].1;
        }
        // Split at repeated vertices: a stack of the walk, where a vertex
        // seen again closes the loop since its first visit.
        let mut stack: Vec<u32> = Vec::with_capacity(cycle.len());
        let mut on_stack: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
        for &v in &cycle {
            if let Some(&at) = on_stack.get(&v) {
                let sub: Vec<u32> = stack.drain(at..).collect();
                for w in &sub {
                    on_stack.remove(w);
                }
                loops.push(sub);
            }
            on_stack.insert(v, stack.len());
            stack.push(v);
        }
        if stack.len() >= 3 {
            loops.push(stack);
        }
    }
    loops.retain(|l| l.len() >= 3);
    loops
}

/// The simple hole loops of a mesh, each in hole order (the reverse of the
/// mesh's boundary edges), after the manifold checks of [`close_mesh`].
pub fn boundary_loops(
    vertices: usize,
    triangles: &[[u32; 3]],
) -> Result<Vec<Vec<u32>>, CloseError> {
    let (boundary, _) = boundary_edges(vertices, triangles)?;
    Ok(hole_loops(&boundary))
}

/// Closes the holes of a mesh; see the module documentation.
pub fn close_mesh(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    config: &CloseConfig,
) -> Result<ClosedMesh, CloseError> {
    let (boundary, out) = boundary_edges(vertices.len(), triangles)?;
    let loops = hole_loops(&boundary);
    let mut closed = ClosedMesh {
        vertices: vertices.to_vec(),
        triangles: triangles.to_vec(),
        first_synthetic: triangles.len(),
        first_gallery_end: triangles.len(),
        report: CloseReport {
            boundary_edges: boundary.len(),
            loops: loops.len(),
            ..CloseReport::default()
        },
    };
    let mut added_edges: std::collections::HashSet<(u32, u32)> = std::collections::HashSet::new();
    let mut silhouettes: Vec<Silhouette> = Vec::new();
    // The triangles spanning gallery ends, moved behind the other added
    // ones at the end (the surface is the same; the order marks them).
    let mut end_triangles: Vec<[u32; 3]> = Vec::new();
    for ring in &loops {
        let positions: Vec<V3> = ring.iter().map(|&v| widen(vertices[v as usize])).collect();
        let narrow = solid_angle(&positions, config.sensor_origin).abs() <= config.max_hole_sr;
        let small = ring.len() <= config.max_hole_edges
            && narrow
            && diameter(&positions) <= config.max_hole_m;
        // An end is seen from the sensor as a narrow cone: every rim
        // direction within 60° of the rim's mean direction (a loop in a
        // plane through the sensor has a solid angle of 0 by the formula
        // but is no end).
        let end = !small
            && narrow
            && config.span_ends
            && ring.len() <= MAX_END_EDGES
            && within_cone(&positions, config.sensor_origin, 0.5);
        if end || small {
            let first = closed.triangles.len();
            let before: std::collections::HashSet<(u32, u32)> = added_edges.clone();
            fill_hole(
                ring,
                &positions,
                config,
                &out,
                &mut added_edges,
                &mut closed,
            )?;
            if end {
                closed.report.ends_spanned += 1;
                for t in &closed.triangles[first..] {
                    let p = t.map(|i| widen(closed.vertices[i as usize]));
                    closed.report.end_area_m2 +=
                        norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))) / 2.0;
                }
                end_triangles.extend(closed.triangles.drain(first..));
            } else {
                if config.step_ratio > 1.0 {
                    let diagonals: Vec<(u32, u32)> =
                        added_edges.difference(&before).copied().collect();
                    split_steps(
                        &mut closed,
                        first,
                        &diagonals,
                        &out,
                        vertices.len(),
                        config,
                        &mut silhouettes,
                    )?;
                }
                closed.report.holes_closed += 1;
                let o = config.sensor_origin;
                let reach = farthest(&positions, o);
                closed.report.shadow_volume_bound_m3 += closed.triangles[first..]
                    .iter()
                    .map(|t| {
                        let p = t.map(|i| sub(widen(closed.vertices[i as usize]), o));
                        let omega = solid_angle(&p, [0.0; 3]);
                        let tetra = dot(p[0], cross(p[1], p[2])) / 6.0;
                        omega * reach.powi(3) / 3.0 - tetra
                    })
                    .sum::<f64>()
                    .max(0.0);
            }
        } else {
            let apex = push_vertex(&mut closed, config.sensor_origin)?;
            for k in 0..ring.len() {
                let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
                closed.triangles.push([a, b, apex]);
                let (pa, pb) = (positions[k], positions[(k + 1) % ring.len()]);
                let o = config.sensor_origin;
                closed.report.cap_area_m2 += norm(cross(sub(pa, o), sub(pb, o))) / 2.0;
            }
            closed.report.caps_added += 1;
            let o = config.sensor_origin;
            closed.report.cap_volume_bound_m3 +=
                solid_angle(&positions, o).abs() * farthest(&positions, o).powi(3) / 3.0;
        }
    }
    closed.first_gallery_end = closed.triangles.len();
    closed.triangles.extend(end_triangles);
    let r = &mut closed.report;
    r.silhouette_steps = silhouettes.len();
    r.occluded_volume_m3 = occluded_volume(&silhouettes);
    r.synthetic_triangles = closed.triangles.len() - closed.first_synthetic;
    r.synthetic_vertices = closed.vertices.len() - vertices.len();
    for (k, t) in closed.triangles.iter().enumerate() {
        let p = t.map(|i| widen(closed.vertices[i as usize]));
        let a = norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))) / 2.0;
        r.area_m2 += a;
        if k >= closed.first_synthetic {
            r.synthetic_area_m2 += a;
        }
    }
    Ok(closed)
}

/// Whether every point's direction from `o` is within the angle whose
/// cosine is `min_cos` of the points' mean direction.
fn within_cone(p: &[V3], o: V3, min_cos: f64) -> bool {
    let dirs: Vec<V3> = p.iter().filter_map(|&q| unit(sub(q, o))).collect();
    if dirs.len() != p.len() {
        return false;
    }
    let mut mean = [0.0; 3];
    for d in &dirs {
        mean = add(mean, *d, 1.0);
    }
    let Some(axis) = unit(mean) else {
        return false;
    };
    dirs.iter().all(|d| dot(*d, axis) >= min_cos)
}

/// Largest distance between two points (exact: the loops measured are
/// at most `max_hole_edges` long).
fn diameter(p: &[V3]) -> f64 {
    let mut d2 = 0.0f64;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let e = sub(p[i], p[j]);
            d2 = d2.max(dot(e, e));
        }
    }
    d2.sqrt()
}

/// Signed solid angle of a loop seen from `o`: the fan from its first
/// vertex, triangle by triangle (Van Oosterom–Strackee).
fn solid_angle(p: &[V3], o: V3) -> f64 {
    let mut sum = 0.0;
    let a = sub(p[0], o);
    let la = norm(a);
    for k in 1..p.len().saturating_sub(1) {
        let (b, c) = (sub(p[k], o), sub(p[k + 1], o));
        let (lb, lc) = (norm(b), norm(c));
        let triple = dot(a, cross(b, c));
        let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
        sum += 2.0 * triple.atan2(den);
    }
    sum
}

/// Where a near surface (an occluder) gives way to a far one: a shadow
/// step's ray, the unit tangent on the sphere of directions pointing from
/// the occluder to the far side, and the two ranges on the ray.
#[derive(Clone, Copy, Debug)]
struct Silhouette {
    direction: V3,
    across: V3,
    near_m: f64,
    far_m: f64,
}

/// Silhouette steps [`occluded_volume`] pairs at most (it compares every
/// two: a scan of more is not estimated).
pub const MAX_SILHOUETTES: usize = 5_000;

/// Off-arc tolerance when pairing silhouettes, degrees.
const PAIR_TOLERANCE_DEG: f64 = 1.5;
/// The widest occluder paired across, degrees.
const MAX_OCCLUDER_DEG: f64 = 120.0;
/// The widest strip one silhouette step stands for, degrees.
const MAX_STRIP_DEG: f64 = 2.0;

/// The rock hidden behind occluders, m³ (an estimate). An occluder seen
/// from the sensor is bounded by silhouettes: a step where the far
/// surface gives way to the near one, and across the occluder one where
/// the near gives way to the far again. Each step is paired with the
/// first step along the great circle into the occluder (within
/// [`PAIR_TOLERANCE_DEG`] of it, at most [`MAX_OCCLUDER_DEG`] on) whose far
/// side faces onwards (where the occluder ends); between the two, the hidden region per steradian is
/// `(r_far³ − r_near³) / 3` (the mean of the two ends'), over an arc of
/// the angle between them and a strip as wide as the step's spacing from
/// its nearest step of the same side (at most [`MAX_STRIP_DEG`]). Both ends
/// of a pair find each other, so each strip counts half. It assumes the
/// far surface runs on behind the occluder between the ranges seen at its
/// two silhouettes, and the occluder's own range between its silhouettes'
/// near ranges.
fn occluded_volume(steps: &[Silhouette]) -> Option<f64> {
    if steps.len() > MAX_SILHOUETTES {
        return None;
    }
    let tolerance = PAIR_TOLERANCE_DEG.to_radians().sin();
    let (max_arc, max_strip) = (MAX_OCCLUDER_DEG.to_radians(), MAX_STRIP_DEG.to_radians());
    let hidden = |s: &Silhouette| (s.far_m.powi(3) - s.near_m.powi(3)).max(0.0) / 3.0;
    let mut total = 0.0;
    for (i, s) in steps.iter().enumerate() {
        let into = s.across.map(|c| -c);
        let normal = cross(s.direction, into);
        let mut partner: Option<(f64, usize)> = None;
        // The nearest step on the same side, as the cosine of its angle.
        let mut nearest_cos = f64::NEG_INFINITY;
        for (j, t) in steps.iter().enumerate() {
            if j == i {
                continue;
            }
            if dot(t.across, s.across) > 0.5 {
                // The same side of an occluder: the nearest is the spacing
                // along the silhouette.
                nearest_cos = nearest_cos.max(dot(t.direction, s.direction));
                continue;
            }
            let theta = dot(t.direction, into).atan2(dot(t.direction, s.direction));
            if theta <= 0.0 || theta > max_arc || dot(t.direction, normal).abs() > tolerance {
                continue;
            }
            // The arc's tangent at t, onwards: t must be where the
            // occluder ends, its far side facing onwards.
            let onwards = sub(
                into.map(|c| c * theta.cos()),
                s.direction.map(|c| c * theta.sin()),
            );
            if dot(t.across, onwards) < 0.5 {
                continue;
            }
            if partner.is_none_or(|(best, _)| theta < best) {
                partner = Some((theta, j));
            }
        }
        if let Some((theta, j)) = partner {
            // No step on the same side: no spacing, no strip.
            let spacing = if nearest_cos.is_finite() {
                nearest_cos.clamp(-1.0, 1.0).acos()
            } else {
                f64::INFINITY
            };
            let strip = spacing.min(max_strip);
            if strip.is_finite() {
                total += 0.5 * theta * strip * 0.5 * (hidden(s) + hidden(&steps[j]));
            }
        }
    }
    Some(total)
}

/// The largest distance from `o` to a point of `p`.
fn farthest(p: &[V3], o: V3) -> f64 {
    p.iter().map(|&q| norm(sub(q, o))).fold(0.0, f64::max)
}

fn push_vertex(closed: &mut ClosedMesh, p: V3) -> Result<u32, CloseError> {
    let index = u32::try_from(closed.vertices.len()).map_err(|_| CloseError::TooManyVertices)?;
    closed.vertices.push(p.map(|c| c as f32));
    Ok(index)
}

/// Steps whose near samples lie within this angle of each other pool
/// their silhouette estimates (a median: one estimate is noisy).
pub const SILHOUETTE_WINDOW_DEG: f64 = 4.0;

/// Cuts the fill triangles from `first` on along the step rays of the
/// diagonals whose ends' ranges differ by more than the step ratio.
fn split_steps(
    closed: &mut ClosedMesh,
    first: usize,
    diagonals: &[(u32, u32)],
    out: &Outgoing,
    scanned: usize,
    config: &CloseConfig,
    silhouettes: &mut Vec<Silhouette>,
) -> Result<(), CloseError> {
    let o = config.sensor_origin;
    let range = |closed: &ClosedMesh, v: u32| norm(sub(widen(closed.vertices[v as usize]), o));
    // Per split edge (lower index first): the vertex at the lower index's
    // range and the one at the higher's, both on the middle direction.
    let mut split: std::collections::HashMap<(u32, u32), (u32, u32)> =
        std::collections::HashMap::new();
    let mut sorted: Vec<(u32, u32)> = diagonals.to_vec();
    sorted.sort_unstable();
    // First every step with its own estimate of the silhouette (a
    // direction), then each step's direction from the estimates along the
    // contour around it.
    struct Step {
        a: u32,
        b: u32,
        near: u32,
        far: u32,
        ra: f64,
        rb: f64,
        d_near: V3,
        across: V3,
        gap: f64,
        silhouette: Option<Option<V3>>,
    }
    let mut steps: Vec<Step> = Vec::new();
    for &(a, b) in &sorted {
        let (ra, rb) = (range(closed, a), range(closed, b));
        if ra <= 0.0 || rb <= 0.0 || ra.max(rb) <= config.step_ratio * ra.min(rb) {
            continue;
        }
        let (pa, pb) = (
            widen(closed.vertices[a as usize]),
            widen(closed.vertices[b as usize]),
        );
        let (da, db) = (sub(pa, o).map(|c| c / ra), sub(pb, o).map(|c| c / rb));
        let (near, far, d_near, d_far) = if ra <= rb {
            (a, b, da, db)
        } else {
            (b, a, db, da)
        };
        let Some(across) = unit(add(d_far, d_near, -dot(d_far, d_near))) else {
            continue;
        };
        let gap = dot(d_far, across).atan2(dot(d_far, d_near));
        let plane = StepPlane::new(&closed.vertices, out, o, d_near, across);
        // A direction, or `Some(None)`: the profile is flat or concave (no
        // contour within reach); `None`: no profile to tell.
        let silhouette = if (near as usize) < scanned {
            silhouette_angle(&plane, near).map(|t| {
                t.is_finite()
                    .then(|| add(d_near.map(|c| c * t.cos()), across, t.sin()))
            })
        } else {
            None
        };
        steps.push(Step {
            a,
            b,
            near,
            far,
            ra,
            rb,
            d_near,
            across,
            gap,
            silhouette,
        });
    }
    let window = SILHOUETTE_WINDOW_DEG.to_radians().cos();
    let mut angles: Vec<f64> = Vec::new();
    for st in &steps {
        // The silhouette lies somewhere between the two samples: the
        // median of the contour's estimates near this step if most of them
        // tell, else the middle direction (where it is on average).
        angles.clear();
        let mut neighbours = 0usize;
        for other in &steps {
            if dot(other.d_near, st.d_near) < window {
                continue;
            }
            neighbours += 1;
            // The tangent of the angle (a window of a few degrees about
            // the near sample: the median of the tangents is the tangent
            // of the median angle).
            match other.silhouette {
                Some(Some(d)) => angles.push(dot(d, st.across) / dot(d, st.d_near)),
                Some(None) => angles.push(f64::INFINITY),
                None => {}
            }
        }
        angles.sort_by(f64::total_cmp);
        let median = angles.get(angles.len() / 2).copied().unwrap_or(f64::NAN);
        // A contour beyond the far sample contradicts the far sample being
        // seen: within a quarter of the gap that is noise, further on the
        // profile tells nothing about this gap (a flat face ending at a
        // sharp corner).
        let turn = match median.atan() {
            t if 2 * angles.len() > neighbours && t.is_finite() && t <= 1.25 * st.gap => {
                t.clamp(0.02 * st.gap, 0.98 * st.gap)
            }
            _ => 0.5 * st.gap,
        };
        let m = add(st.d_near.map(|c| c * turn.cos()), st.across, turn.sin());
        let at = |r: f64| [o[0] + r * m[0], o[1] + r * m[1], o[2] + r * m[2]];
        // The far surface runs on to the step ray as it ran before the gap.
        let r_far = if (st.far as usize) < scanned {
            StepPlane::new(&closed.vertices, out, o, st.d_near, st.across).far_range(st.far, turn)
        } else {
            st.ra.max(st.rb)
        };
        let r_near = st.ra.min(st.rb);
        let (r_a, r_b) = if st.a == st.near {
            (r_near, r_far)
        } else {
            (r_far, r_near)
        };
        let near_a = push_vertex(closed, at(r_a))?;
        let near_b = push_vertex(closed, at(r_b))?;
        split.insert((st.a, st.b), (near_a, near_b));
        let across = unit(sub(
            st.across.map(|c| c * turn.cos()),
            st.d_near.map(|c| c * turn.sin()),
        ));
        if let Some(across) = across {
            silhouettes.push(Silhouette {
                direction: m,
                across,
                near_m: r_near,
                far_m: r_far,
            });
        }
    }
    if split.is_empty() {
        return Ok(());
    }
    // On the directed edge u→v: the split vertices in walking order.
    let points = |u: u32, v: u32| -> Option<[u32; 2]> {
        if u < v {
            split.get(&(u, v)).map(|&(su, sv)| [su, sv])
        } else {
            split.get(&(v, u)).map(|&(sv, su)| [su, sv])
        }
    };
    let fills: Vec<[u32; 3]> = closed.triangles.drain(first..).collect();
    for t in fills {
        let cuts = [0, 1, 2].map(|k| points(t[k], t[(k + 1) % 3]));
        let count = cuts.iter().filter(|c| c.is_some()).count();
        if count == 0 {
            closed.triangles.push(t);
            continue;
        }
        if count == 2 {
            // X is the corner both cut edges meet at: X→Y and Z→X cut.
            let k = (0..3)
                .find(|&k| cuts[k].is_some() && cuts[(k + 2) % 3].is_some())
                .unwrap_or(0);
            let (x, y, z) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            if let (Some([xy_x, xy_y]), Some([zx_z, zx_x])) = (cuts[k], cuts[(k + 2) % 3]) {
                closed.triangles.push([x, xy_x, zx_x]);
                closed.triangles.push([xy_x, xy_y, zx_z]);
                closed.triangles.push([xy_x, zx_z, zx_x]);
                closed.triangles.push([xy_y, y, z]);
                closed.triangles.push([xy_y, z, zx_z]);
                continue;
            }
        }
        // One or three cut edges: the polygon with its cut points, fanned
        // from a new vertex at its centroid (every spoke a new edge).
        let mut polygon = Vec::with_capacity(9);
        for k in 0..3 {
            polygon.push(t[k]);
            if let Some(c) = cuts[k] {
                polygon.extend_from_slice(&c);
            }
        }
        let mut centroid = [0.0; 3];
        for &v in &polygon {
            let p = widen(closed.vertices[v as usize]);
            centroid = [centroid[0] + p[0], centroid[1] + p[1], centroid[2] + p[2]];
        }
        let centroid = centroid.map(|c| c / polygon.len() as f64);
        let apex = push_vertex(closed, centroid)?;
        for k in 0..polygon.len() {
            closed
                .triangles
                .push([polygon[k], polygon[(k + 1) % polygon.len()], apex]);
        }
    }
    Ok(())
}

/// The plane of a step's two view rays (through the sensor, spanned by
/// the near sample's direction and `across`, towards the far sample), and
/// walks over the scanned mesh in it.
struct StepPlane<'a> {
    vertices: &'a [[f32; 3]],
    out: &'a Outgoing,
    o: V3,
    d_near: V3,
    across: V3,
    lateral: V3,
}

impl<'a> StepPlane<'a> {
    fn new(vertices: &'a [[f32; 3]], out: &'a Outgoing, o: V3, d_near: V3, across: V3) -> Self {
        StepPlane {
            vertices,
            out,
            o,
            d_near,
            across,
            lateral: cross(d_near, across),
        }
    }

    /// A vertex relative to the sensor.
    fn position(&self, v: u32) -> V3 {
        sub(widen(self.vertices[v as usize]), self.o)
    }

    /// Where a vertex lies as seen from the sensor, in the gnomonic
    /// projection about `d_near`: (towards `across`, sideways).
    fn seen(&self, v: u32) -> (f64, f64) {
        let p = self.position(v);
        let x = dot(p, self.d_near);
        (dot(p, self.across) / x, dot(p, self.lateral) / x)
    }

    /// A vertex projected onto the plane (along `lateral`: for a surface
    /// that runs across the plane, such as a pillar standing upright in
    /// a horizontal plane, the neighbouring rows' samples land on the same
    /// profile).
    fn point(&self, v: u32) -> [f64; 2] {
        let p = self.position(v);
        [dot(p, self.d_near), dot(p, self.across)]
    }

    /// The neighbour of `v` most nearly straight on from it in the
    /// direction of the angle's sign `way` (−1: away from the gap on the
    /// near side, +1 on the far side), within 37° of that line.
    fn next(&self, v: u32, way: f64) -> Option<u32> {
        let (a0, l0) = self.seen(v);
        let mut best: Option<(f64, u32)> = None;
        let mut consider = |q: u32| {
            let (a, l) = self.seen(q);
            let (da, dl) = ((a - a0) * way, l - l0);
            let len = (da * da + dl * dl).sqrt();
            if da > 0.0 && len > 0.0 {
                let score = da / len;
                if score > 0.8 && best.is_none_or(|(s, w)| score > s || (score == s && q < w)) {
                    best = Some((score, q));
                }
            }
        };
        for q in self.out.neighbours(v) {
            consider(q);
        }
        best.map(|(_, q)| q)
    }

    /// The range at which the far surface, continued as the line through
    /// `far` and the sample beyond it, meets the ray at angle `turn`; the
    /// far sample's own range where that line tells nothing (no sample
    /// beyond, or a line nearly along the ray). Within 0.8–1.5 × the far
    /// sample's range: a wall seen at a grazing angle recedes fast, but
    /// not without bound.
    fn far_range(&self, far: u32, turn: f64) -> f64 {
        let r_far = norm(self.position(far));
        let Some(beyond) = self.next(far, 1.0) else {
            return r_far;
        };
        let (p, q) = (self.point(far), self.point(beyond));
        let e = [turn.cos(), turn.sin()];
        // p + s·(q − p) = r·e, solved for r.
        let d = [q[0] - p[0], q[1] - p[1]];
        let det = d[0] * e[1] - d[1] * e[0];
        if det.abs() < 1e-9 {
            return r_far;
        }
        let r = (d[0] * p[1] - d[1] * p[0]) / det;
        if r.is_finite() {
            r.clamp(0.8 * r_far, 1.5 * r_far)
        } else {
            r_far
        }
    }
}

/// The angle from `d_near` towards `across` at which the near surface
/// behind the sample `near` turns tangent to the view ray, if its profile
/// tells: the scanned samples behind `near` (walking away from the gap along
/// the mesh) and `near` itself, in the plane of `d_near` and `across`, fix a
/// circle (the profile's osculating circle); where it curves away from the
/// sensor (a convex occluder: a pillar, a rib, a boulder), its tangent from
/// the sensor is the occluding contour. A flat or concave profile (a wall
/// ending at a corner) puts no contour within reach: `Some(∞)`; `None`
/// where the mesh has no two samples behind `near` to tell.
fn silhouette_angle(plane: &StepPlane<'_>, near: u32) -> Option<f64> {
    let first = plane.next(near, -1.0)?;
    let second = plane.next(first, -1.0)?;
    // The samples are projected onto the plane along the contour (the
    // near side's boundary through `near`), so that samples of the rows
    // above and below land on the profile the contour sweeps.
    let boundary: Vec<u32> = plane.out.boundary_neighbours(near).collect();
    let along = if boundary.len() == 2 {
        unit(sub(
            plane.position(boundary[1]),
            plane.position(boundary[0]),
        ))
        .filter(|t| dot(*t, plane.lateral).abs() > 0.5)
    } else {
        None
    };
    let point = |v: u32| {
        let q = plane.position(v);
        let q = match along {
            Some(t) => add(q, t, -dot(q, plane.lateral) / dot(t, plane.lateral)),
            None => q,
        };
        [dot(q, plane.d_near), dot(q, plane.across)]
    };
    let (p0, p1, p2) = (point(near), point(first), point(second));
    // The circle through the three points.
    let d = 2.0 * (p0[0] * (p1[1] - p2[1]) + p1[0] * (p2[1] - p0[1]) + p2[0] * (p0[1] - p1[1]));
    if d.abs() < 1e-12 {
        return Some(f64::INFINITY);
    }
    let s0 = p0[0] * p0[0] + p0[1] * p0[1];
    let s1 = p1[0] * p1[0] + p1[1] * p1[1];
    let s2 = p2[0] * p2[0] + p2[1] * p2[1];
    let c = [
        (s0 * (p1[1] - p2[1]) + s1 * (p2[1] - p0[1]) + s2 * (p0[1] - p1[1])) / d,
        (s0 * (p2[0] - p1[0]) + s1 * (p0[0] - p2[0]) + s2 * (p1[0] - p0[0])) / d,
    ];
    let radius = ((p0[0] - c[0]).powi(2) + (p0[1] - c[1]).powi(2)).sqrt();
    let centre = (c[0] * c[0] + c[1] * c[1]).sqrt();
    // Convex towards the sensor: the centre lies beyond the samples, and
    // the sensor outside the circle.
    if !(centre > radius && centre * centre > s0 && centre * centre > s1 && centre * centre > s2) {
        return Some(f64::INFINITY);
    }
    Some(c[1].atan2(c[0]) + (radius / centre).asin())
}

/// Ear clipping in the gnomonic projection about the loop's mean
/// direction; the rest fanned from a centroid vertex when no ear is valid.
fn fill_hole(
    ring: &[u32],
    positions: &[V3],
    config: &CloseConfig,
    out: &Outgoing,
    added: &mut std::collections::HashSet<(u32, u32)>,
    closed: &mut ClosedMesh,
) -> Result<(), CloseError> {
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let o = config.sensor_origin;
    let dirs: Vec<V3> = positions
        .iter()
        .map(|p| {
            let d = sub(*p, o);
            let n = norm(d);
            if n > 0.0 {
                d.map(|c| c / n)
            } else {
                [0.0; 3]
            }
        })
        .collect();
    let mut mean = [0.0; 3];
    for d in &dirs {
        mean = [mean[0] + d[0], mean[1] + d[1], mean[2] + d[2]];
    }
    let mean_len = norm(mean);
    let mut alive: Vec<usize> = (0..ring.len()).collect();
    // The projection is usable where every direction is well in front.
    let projectable = mean_len > 1e-9 && {
        let m = mean.map(|c| c / mean_len);
        dirs.iter().all(|d| dot(*d, m) > 0.2)
    };
    if projectable {
        let m = mean.map(|c| c / mean_len);
        let helper = if m[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let u = {
            let c = cross(helper, m);
            let n = norm(c);
            c.map(|x| x / n)
        };
        let v = cross(m, u); // u × v = m
        let q: Vec<[f64; 2]> = dirs
            .iter()
            .map(|d| {
                let z = dot(*d, m);
                [dot(*d, u) / z, dot(*d, v) / z]
            })
            .collect();
        let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        };
        let mut twice_area = 0.0;
        for k in 0..q.len() {
            let (a, b) = (q[k], q[(k + 1) % q.len()]);
            twice_area += a[0] * b[1] - a[1] * b[0];
        }
        let sign = if twice_area >= 0.0 { 1.0 } else { -1.0 };
        // The ear with the shortest new diagonal (in the projection) is
        // clipped first: a long thin hole (an occlusion's shadow, a missing
        // column) is zipped across between its two sides, each diagonal
        // joining samples the sensor saw side by side, instead of fanned
        // from one corner along its whole length.
        // The ring as a linked list; candidate ears in a heap by the squared
        // length of their diagonal (non-negative, so its bits order like
        // the value), ties by position; an ear's entry is stale once its
        // neighbours changed (`version`).
        let n = ring.len();
        let mut prev: Vec<usize> = (0..n).map(|i| (i + n - 1) % n).collect();
        let mut next: Vec<usize> = (0..n).map(|i| (i + 1) % n).collect();
        let mut live = vec![true; n];
        let mut version = vec![0u32; n];
        let mut remaining = n;
        let diagonal = |i: usize, prev: &[usize], next: &[usize]| {
            let (a, c) = (q[prev[i]], q[next[i]]);
            ((a[0] - c[0]).powi(2) + (a[1] - c[1]).powi(2)).to_bits()
        };
        let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(u64, usize, u32)>> = (0..n)
            .map(|i| std::cmp::Reverse((diagonal(i, &prev, &next), i, 0)))
            .collect();
        let mut blocked_by: Vec<Vec<std::cmp::Reverse<(u64, usize, u32)>>> = vec![Vec::new(); n];
        while remaining > 3 {
            let Some(entry) = heap.pop() else {
                break;
            };
            let std::cmp::Reverse((_, i, ver)) = entry;
            if !live[i] || ver != version[i] {
                continue;
            }
            let (ip, inx) = (prev[i], next[i]);
            let (a, b, c) = (q[ip], q[i], q[inx]);
            let (vp, vn) = (ring[ip], ring[inx]);
            // A reflex corner or an existing diagonal changes only with the
            // ear's neighbours (a new entry then); a blocked ear may be
            // freed when its blocker is clipped.
            if orient(a, b, c) * sign <= 1e-14 || out.edge(vp, vn) || added.contains(&key(vp, vn)) {
                continue;
            }
            let mut j = next[inx];
            let mut blocker = None;
            while j != ip {
                let p = q[j];
                if orient(a, b, p) * sign >= 0.0
                    && orient(b, c, p) * sign >= 0.0
                    && orient(c, a, p) * sign >= 0.0
                {
                    blocker = Some(j);
                    break;
                }
                j = next[j];
            }
            if let Some(j) = blocker {
                blocked_by[j].push(entry);
                continue;
            }
            closed.triangles.push([vp, ring[i], vn]);
            added.insert(key(vp, vn));
            live[i] = false;
            remaining -= 1;
            next[ip] = inx;
            prev[inx] = ip;
            for k in [ip, inx] {
                version[k] += 1;
                heap.push(std::cmp::Reverse((
                    diagonal(k, &prev, &next),
                    k,
                    version[k],
                )));
            }
            heap.extend(blocked_by[i].drain(..));
        }
        alive = Vec::with_capacity(remaining);
        if let Some(start) = (0..n).find(|&i| live[i]) {
            let mut j = start;
            loop {
                alive.push(j);
                j = next[j];
                if j == start {
                    break;
                }
            }
        }
        if alive.len() == 3 {
            let [a, b, c] = [alive[0], alive[1], alive[2]].map(|k| ring[k]);
            closed.triangles.push([a, b, c]);
            return Ok(());
        }
    }
    // Fan the rest from its centroid: every spoke is a new edge.
    let mut centroid = [0.0; 3];
    for &k in &alive {
        let p = positions[k];
        centroid = [centroid[0] + p[0], centroid[1] + p[1], centroid[2] + p[2]];
    }
    let centroid = centroid.map(|c| c / alive.len() as f64);
    let apex = push_vertex(closed, centroid)?;
    for k in 0..alive.len() {
        closed
            .triangles
            .push([ring[alive[k]], ring[alive[(k + 1) % alive.len()]], apex]);
    }
    closed.report.centroid_fans += 1;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::mesh_stats;

    use crate::mesh::test_octahedron as octahedron;

    /// Fills every hole: each face of the octahedron covers π/2 sr.
    fn wide() -> CloseConfig {
        CloseConfig {
            max_hole_sr: 7.0,
            ..CloseConfig::default()
        }
    }

    #[test]
    fn a_closed_mesh_is_left_as_it_is() {
        let (v, t) = octahedron();
        let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        assert_eq!(c.triangles, t);
        assert_eq!(c.report.loops, 0);
        assert_eq!(c.report.synthetic_share(), 0.0);
    }

    #[test]
    fn one_missing_face_is_filled_with_the_right_winding() {
        let (v, mut t) = octahedron();
        let removed = t.remove(0);
        // By default a hole of π/2 sr is capped from the origin.
        let capped = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        assert_eq!(capped.report.caps_added, 1);
        let c = close_mesh(&v, &t, &wide()).unwrap();
        assert_eq!(c.report.holes_closed, 1);
        assert_eq!(c.triangles.len(), 8);
        let got = c.triangles[7];
        // The same cyclic order as the face removed.
        let rotations = [
            removed,
            [removed[1], removed[2], removed[0]],
            [removed[2], removed[0], removed[1]],
        ];
        assert!(rotations.contains(&got), "{got:?}");
        let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
        assert!(s.closed);
        assert!((s.volume_m3 - 4.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn a_hemisphere_of_holes_is_capped_or_filled_and_closes() {
        // Remove the upper four faces: one square loop around +z.
        let (v, t) = octahedron();
        let lower: Vec<[u32; 3]> = t[4..].to_vec();
        for config in [
            CloseConfig {
                max_hole_sr: 7.0,
                ..CloseConfig::default()
            },
            CloseConfig {
                max_hole_edges: 3,
                ..CloseConfig::default()
            },
        ] {
            let c = close_mesh(&v, &lower, &config).unwrap();
            let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
            assert!(s.closed, "{config:?}: {s:?}");
            assert_eq!(c.report.loops, 1);
            if config.max_hole_edges == 3 {
                assert_eq!(c.report.caps_added, 1);
                // A cap from the origin adds no volume: the lower half.
                assert!((s.volume_m3 - 2.0 / 3.0).abs() < 1e-6);
            } else {
                // The square's corners are all 90° from its mean direction:
                // no projection, a centroid fan (at the origin: flat).
                assert_eq!(c.report.holes_closed, 1);
                assert_eq!(c.report.centroid_fans, 1);
            }
        }
    }

    #[test]
    fn two_holes_touching_at_a_vertex_are_split() {
        // Remove two faces sharing only vertex 4's neighbourhood corner:
        // faces 0 (0,2,4) and 2 (1,3,4) touch at vertex 4 alone.
        let (v, t) = octahedron();
        let kept: Vec<[u32; 3]> = t
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != 0 && *k != 2)
            .map(|(_, t)| *t)
            .collect();
        let c = close_mesh(&v, &kept, &wide()).unwrap();
        assert_eq!(c.report.loops, 2);
        let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
        assert!(s.closed, "{s:?}");
        assert!((s.volume_m3 - 4.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn a_shadow_is_filled_with_a_step_along_a_ray() {
        // A range image over a small patch of directions: columns 0..=4 at
        // 2 m, 5..=9 at 6 m, and a slit between columns 4 and 5 (a depth
        // discontinuity, as the mesher leaves it).
        let (cols, rows) = (10u32, 6u32);
        let mut v = Vec::new();
        for i in 0..cols {
            for j in 0..rows {
                let (az, el) = (
                    (f64::from(i) * 1.0).to_radians(),
                    (f64::from(j) * 1.0).to_radians(),
                );
                let r = if i <= 4 { 2.0 } else { 6.0 };
                let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                v.push(d.map(|c| (r * c) as f32));
            }
        }
        let at = |i: u32, j: u32| i * rows + j;
        let mut t = Vec::new();
        for i in 0..cols - 1 {
            for j in 0..rows - 1 {
                // The slit: the middle rows between columns 4 and 5 (the
                // first and last row keep the two sides joined).
                if i == 4 && j > 0 && j < rows - 2 {
                    continue;
                }
                t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        for step_ratio in [0.0, 1.5] {
            let config = CloseConfig {
                step_ratio,
                ..CloseConfig::default()
            };
            let c = close_mesh(&v, &t, &config).unwrap();
            let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
            assert!(s.closed, "{step_ratio}: {s:?}");
            let added = &c.vertices[v.len()..];
            // With the step: pairs of added vertices on one ray, at 2 m and
            // 6 m, between the two columns' directions.
            let on_rays = added
                .iter()
                .filter(|p| {
                    let q = p.map(f64::from);
                    let r = norm(q);
                    let az = q[1].atan2(q[0]).to_degrees();
                    (r - 2.0).abs() < 1e-5 && az > 0.0 && az < 9.0
                })
                .filter(|p| {
                    let q = p.map(f64::from);
                    let far = q.map(|c| c * 3.0);
                    added
                        .iter()
                        .any(|w| norm(sub(w.map(f64::from), far)) < 1e-4)
                })
                .count();
            if step_ratio > 1.0 {
                assert!(on_rays > 0, "no step vertices");
            } else {
                assert_eq!(on_rays, 0);
            }
        }
    }

    /// A pillar (a vertical cylinder, radius 0.5 m at 4 m) in front of a
    /// wall seen at a grazing angle (the plane y = 1.5 m), sampled every 2°
    /// in azimuth and 0.35° in elevation; the last pillar column at 6.6°,
    /// the first wall column at 8.6°, the true silhouette at
    /// asin(0.5 / 4) = 7.18°. The step must sit at the silhouette (the
    /// middle, 7.6°, is 0.42° off) and the wall must run on to it (its
    /// range there is 12.0 m; the first wall sample's is 10.0 m).
    #[test]
    fn a_pillar_shadow_steps_at_the_silhouette_and_the_wall_runs_on() {
        let silhouette = (0.5f64 / 4.0).asin();
        let columns: Vec<f64> = (0..10)
            .map(|k| (-7.4 + 2.0 * f64::from(k)).to_radians())
            .collect();
        let rows = 9u32;
        let mut v = Vec::new();
        for &az in &columns {
            for j in 0..rows {
                let el = (f64::from(j) * 0.35 - 1.4).to_radians();
                let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                // The ray against the cylinder (horizontal components only),
                // else the wall.
                let (hx, hy) = (d[0], d[1]);
                let h2 = hx * hx + hy * hy;
                let b = hx * 4.0;
                let disc = b * b - h2 * (16.0 - 0.25);
                let r = if disc >= 0.0 && az < silhouette {
                    (b - disc.sqrt()) / h2
                } else {
                    1.5 / d[1]
                };
                v.push(d.map(|c| (r * c) as f32));
            }
        }
        let at = |i: u32, j: u32| i * rows + j;
        let slit = 7; // between column 7 (6.6°) and column 8 (8.6°)
        let mut t = Vec::new();
        for i in 0..columns.len() as u32 - 1 {
            for j in 0..rows - 1 {
                if i == slit && j > 0 && j < rows - 2 {
                    continue;
                }
                t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
        assert!(s.closed, "{s:?}");
        // The step's vertex pairs: one near, one far, on the same ray.
        let added: Vec<V3> = c.vertices[v.len()..]
            .iter()
            .map(|p| p.map(f64::from))
            .collect();
        let (mut near, mut far) = (0, 0);
        for &p in &added {
            let r = norm(p);
            let az = p[1].atan2(p[0]);
            if r >= 5.0 || az <= columns[7] || az >= columns[8] {
                continue;
            }
            near += 1;
            // The median of the pooled estimates, 0.14° short here (the
            // rows' planes tilt against each other); the middle would be
            // 0.42° off.
            assert!(
                (az - silhouette).abs().to_degrees() < 0.2,
                "near step at {:.3}°, the silhouette is at {:.3}°",
                az.to_degrees(),
                silhouette.to_degrees()
            );
            let d = p.map(|x| x / r);
            if let Some(q) = added
                .iter()
                .find(|q| norm(**q) > 5.0 && dot(q.map(|x| x / norm(**q)), d) > 1.0 - 1e-9)
            {
                far += 1;
                let rq = norm(*q);
                let wall = 1.5 / (q[1] / rq);
                // Within 1 % (the first wall sample's own range, 10 m, is
                // 17 % short of it).
                assert!(
                    (rq - wall).abs() < 0.01 * wall,
                    "far step at {rq:.3} m, the wall at {wall:.3} m"
                );
            }
        }
        assert!(
            near > 0 && near == far,
            "{near} near and {far} far step vertices"
        );
    }

    #[test]
    fn bad_meshes_are_typed_errors() {
        let (v, mut t) = octahedron();
        t.push([0, 2, 4]);
        assert_eq!(
            close_mesh(&v, &t, &CloseConfig::default()),
            Err(CloseError::NotManifold { from: 0, to: 2 })
        );
        let (v, mut t) = octahedron();
        t[0] = [0, 4, 2];
        assert!(matches!(
            close_mesh(&v, &t, &CloseConfig::default()),
            Err(CloseError::NotManifold { .. })
        ));
        let (v, mut t) = octahedron();
        t.push([1, 1, 2]);
        assert_eq!(
            close_mesh(&v, &t, &CloseConfig::default()),
            Err(CloseError::DegenerateTriangle { triangle: 8 })
        );
        let (v, mut t) = octahedron();
        t.push([1, 2, 9]);
        assert!(matches!(
            close_mesh(&v, &t, &CloseConfig::default()),
            Err(CloseError::IndexOutOfRange { index: 9, .. })
        ));
        // Nothing at all: nothing to close, no panic.
        let c = close_mesh(&[], &[], &CloseConfig::default()).unwrap();
        assert!(c.triangles.is_empty());
    }
}
