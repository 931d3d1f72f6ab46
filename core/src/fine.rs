//! Fine mesh: stitching the seams between donuts into one closed surface.
//!
//! See `docs/fine-mesh.md` for the design and diagrams. In short: after
//! overlap removal and the coarse mesh, the sphere of directions is covered
//! by donut 0's full band plus cropped pieces of the later donuts, separated
//! by thin gaps — two-donut strips between neighbouring pieces and
//! three-donut junctions where strips meet. Every later point lies outside
//! donut 0's band, i.e. in one of its two polar caps, and each cap is less
//! than a hemisphere, so its gnomonic (central) projection is a planar chart
//! in which great-circle chords are straight lines: orientation in the chart
//! is orientation on the sphere, exactly.
//!
//! In each cap chart the gap points (endpoints of coarse boundary edges and
//! kept points no coarse triangle uses) are triangulated by a constrained
//! Delaunay triangulation ([`crate::cdt`]) whose constraints are the coarse
//! boundary edges. Triangles on the outer side of a constraint (the side
//! away from its coarse triangle) are the gap; they become the plan's seam
//! candidates. The result is the thesis's tripivots and two- and three-donut
//! fills in one rule: every seam triangle links the points of neighbouring
//! pieces that are Delaunay neighbours across the gap, and the union with
//! the coarse mesh is a closed 2-manifold by construction.

use glam::DVec3;

use crate::cdt::{self, Cdt, CdtTriangle, GAP, MAX_COORD};
use crate::cells::{
    below, for_each_boundary_edge, for_each_column, lanes, nonzero, CellGrid, ONES,
};
use crate::error::{PlanError, SeamError};
use crate::geometry::donut_rotations;
use crate::index::{GridShape, PointId};
use crate::plan::PlanHeader;
use crate::rig::ValidRig;

/// Keep-mask bit used while building: the point is a gap point.
const GAP_POINT: u8 = 4;
/// Keep-mask bit used while building: the gap point is in the north cap.
const NORTH: u8 = 8;

/// Marks gap points in `keep` (bit [`GAP_POINT`]), optionally storing the
/// boundary edges; returns (gap points, boundary edges).
fn mark_gap_points(
    h: &CellGrid,
    keep: &mut [u8],
    cells: &[u8],
    mut edges: Option<&mut [[u32; 2]]>,
) -> Result<(u32, u32), SeamError> {
    let mut count = 0usize;
    let mut gap = 0u32;
    let s = h.shape();
    if keep.len() < s.points() as usize || cells.len() < s.points() as usize {
        return Err(SeamError::ScratchTooSmall);
    }
    for_each_boundary_edge(h, cells, |a, b| {
        for x in [a, b] {
            let k = &mut keep[x as usize];
            gap += u32::from(*k & GAP_POINT == 0);
            *k |= GAP_POINT;
        }
        if let Some(e) = edges.as_deref_mut() {
            *e.get_mut(count).ok_or(SeamError::ScratchTooSmall)? = [a, b];
        }
        count += 1;
        Ok(())
    })?;
    // Lone points: kept, not on a boundary and in no coarse triangle. Walk
    // the cells by destaggered column; point (u, b) is `v0` of cell (u, b),
    // `v1` of (u−1, b) (lower), `v2` of (u−1, b−1) and `v3` of (u, b−1)
    // (upper): eight points at a time, one byte lane each.
    let unshift = h.column_unshift();
    let unstaggered = unshift.iter().all(|&x| x == 0);
    for_each_column(h, cells, |d, u, c| {
        let (mut here_prev, mut left_prev) = (0u64, 0u64);
        for k in 0..c.words {
            let (hw, lw) = (lanes(c.here, k), lanes(c.left, k));
            let (here_below, left_below) = (below(hw, here_prev), below(lw, left_prev));
            (here_prev, left_prev) = (hw, lw);
            let referenced =
                nonzero(hw) | (lw & ONES) | nonzero(left_below) | ((here_below >> 1) & ONES);
            let mut lone = !referenced & ONES;
            if unstaggered && lone != 0 {
                // Points in cell order: only lanes whose keep byte is
                // exactly 1 (kept, not yet a gap point) can be lone.
                let kw = lanes(&keep[s.point_id(d, u, 0) as usize..], k);
                lone &= !nonzero(kw ^ ONES) & ONES;
            }
            while lone != 0 {
                let b = 8 * k + (lone.trailing_zeros() / 8) as usize;
                lone &= lone - 1;
                let id = s.point_id(d, u.wrapping_add(unshift[b]), b as u32);
                let k = &mut keep[id as usize];
                if *k == 1 {
                    *k |= GAP_POINT;
                    gap += 1;
                }
            }
        }
        Ok(())
    })?;
    Ok((gap, count as u32))
}

fn clear_marks(keep: &mut [u8]) {
    for k in keep.iter_mut() {
        *k &= 1;
    }
}

/// Lengths of the scratch and output buffers of [`build_seams`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeamSizes {
    /// Gap points (entries of `gap_ids`, `cap_ids`, `gap_local`, `order`).
    pub gap_points: usize,
    /// Coarse boundary edges (entries of `edges`).
    pub boundary_edges: usize,
    /// Chart points (entries of `chart` and `vertex_triangle`).
    pub chart_points: usize,
    /// Triangulation triangles.
    pub cdt_triangles: usize,
    /// Work stack entries.
    pub stack: usize,
    /// Most seam triangles the plan can get (entries of `seams`).
    pub seam_triangles: usize,
}

impl SeamSizes {
    /// Sizes for a plan built by [`crate::plan::build_plan`].
    pub fn for_header(h: &PlanHeader) -> Self {
        let n = h.gap_points() as usize;
        SeamSizes {
            gap_points: n,
            boundary_edges: h.boundary_edges() as usize,
            chart_points: n + 3,
            cdt_triangles: cdt::triangles_needed(n),
            stack: cdt::stack_needed(n),
            seam_triangles: 2 * n + 12,
        }
    }

    /// Bytes of each scratch buffer, in [`SeamStorage`] field order (the
    /// seams excluded).
    pub fn scratch_parts(&self) -> [usize; 9] {
        use core::mem::size_of;
        [
            size_of::<u32>() * self.gap_points,
            size_of::<u32>() * self.gap_points,
            size_of::<u32>() * self.gap_points,
            size_of::<u64>() * self.gap_points,
            size_of::<[u32; 2]>() * self.boundary_edges,
            size_of::<[i32; 2]>() * self.chart_points,
            size_of::<CdtTriangle>() * self.cdt_triangles,
            size_of::<u32>() * self.chart_points,
            size_of::<u32>() * self.stack,
        ]
    }

    /// Bytes of all scratch buffers together (the seams excluded).
    pub fn scratch_bytes(&self) -> usize {
        self.scratch_parts().iter().sum()
    }

    /// Bytes of the seam triangle buffer.
    pub fn seam_bytes(&self) -> usize {
        core::mem::size_of::<[PointId; 3]>() * self.seam_triangles
    }
}

/// Caller buffers for [`build_seams`]; lengths from [`SeamSizes`].
#[derive(Debug)]
pub struct SeamStorage<'a> {
    /// Gap point ids in id order.
    pub gap_ids: &'a mut [u32],
    /// Gap point ids grouped by cap (north cap first), id order within.
    pub cap_ids: &'a mut [u32],
    /// Per gap point (as in `gap_ids`): its index in `cap_ids`.
    pub gap_local: &'a mut [u32],
    /// Insertion order (sort keys with the index in the low 26 bits).
    pub order: &'a mut [u64],
    /// Coarse boundary edges, as indices into `cap_ids`.
    pub edges: &'a mut [[u32; 2]],
    /// Chart coordinates.
    pub chart: &'a mut [[i32; 2]],
    /// Triangulation.
    pub triangles: &'a mut [CdtTriangle],
    /// One triangle per chart vertex.
    pub vertex_triangle: &'a mut [u32],
    /// Work stack.
    pub stack: &'a mut [u32],
    /// Output: seam candidate triangles (point ids, CCW from outside).
    pub seams: &'a mut [[PointId; 3]],
}

/// Interleaves the bits of two 32-bit values (a Morton code), for a
/// spatially coherent insertion order.
fn morton(x: u32, y: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut v = u64::from(v);
        v = (v | (v << 16)) & 0x0000_FFFF_0000_FFFF;
        v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
        v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        v = (v | (v << 1)) & 0x5555_5555_5555_5555;
        v
    }
    spread(x) | (spread(y) << 1)
}

/// The index of `id` in the sorted `ids`, searched by doubling steps from
/// `*hint` (then updated to the result): O(log distance).
fn search_near(ids: &[u32], id: u32, hint: &mut usize) -> Option<usize> {
    let h = (*hint).min(ids.len().checked_sub(1)?);
    let (lo, hi) = if ids[h] <= id {
        // Gallop right: find the first step whose entry exceeds id.
        let mut step = 1usize;
        let mut lo = h;
        loop {
            let probe = h + step;
            if probe >= ids.len() {
                break (lo, ids.len());
            }
            if ids[probe] > id {
                break (lo, probe);
            }
            lo = probe;
            step *= 2;
        }
    } else {
        let mut step = 1usize;
        let mut hi = h;
        loop {
            if step > h {
                break (0, hi);
            }
            let probe = h - step;
            if ids[probe] <= id {
                break (probe, hi);
            }
            hi = probe;
            step *= 2;
        }
    };
    let i = lo + ids[lo..hi].binary_search(&id).ok()?;
    *hint = i;
    Some(i)
}

/// Sorts `keys` whose low 26 bits are their own index, so already sorted
/// there: a stable least-significant-digit radix sort of the upper 38 bits,
/// in four passes, through `scratch` (two entries per key).
fn radix_sort(keys: &mut [u64], scratch: &mut [u32]) -> Result<(), SeamError> {
    let m = keys.len();
    if scratch.len() < 2 * m {
        return Err(SeamError::ScratchTooSmall);
    }
    let scratch = &mut scratch[..2 * m];
    let pair = |p: &[u32]| u64::from(p[0]) | (u64::from(p[1]) << 32);
    // Bucket starts of one digit, counted over `keys`.
    let starts = |keys: &mut dyn Iterator<Item = u64>, shift: u32| {
        let mut count = [0u32; 1024];
        for k in keys {
            count[((k >> shift) & 1023) as usize] += 1;
        }
        let mut sum = 0u32;
        for c in count.iter_mut() {
            (*c, sum) = (sum, sum + *c);
        }
        count
    };
    for shift in [26u32, 46] {
        // keys → scratch on this digit, scratch → keys on the next.
        let mut next = starts(&mut keys.iter().copied(), shift);
        for &k in keys.iter() {
            let slot = &mut next[((k >> shift) & 1023) as usize];
            let to = 2 * *slot as usize;
            *slot += 1;
            scratch[to] = k as u32;
            scratch[to + 1] = (k >> 32) as u32;
        }
        let shift = shift + 10;
        let mut next = starts(&mut scratch.chunks_exact(2).map(pair), shift);
        for p in scratch.chunks_exact(2) {
            let k = pair(p);
            let slot = &mut next[((k >> shift) & 1023) as usize];
            keys[*slot as usize] = k;
            *slot += 1;
        }
    }
    Ok(())
}

/// `libm::round` (half away from zero) for `|v| < 2^31`, exactly, without
/// its bit manipulation: the truncation and the remainder are exact.
fn round(v: f64) -> i32 {
    let t = v as i32;
    let frac = v - f64::from(t);
    t + i32::from(frac >= 0.5) - i32::from(frac <= -0.5)
}

fn unit(d: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2])).normalize()
}

/// Where point `id` lies at `range_mm` (the rig's
/// [`ValidRig::seam_chart_range_mm`]), as a direction from the motor
/// frame's origin: its ray's direction where the ray starts at the origin
/// (no beam-origin offset, no lever arm: exactly the direction, bit for bit
/// as before), else the direction of the point the ray reaches. Rays that
/// start off the centre (the sensor's 12 mm beam-origin ring) land up to
/// 0.7° from their direction at 1 m, and seams triangulated on the
/// directions folded there (a few slivers per sphere).
fn seen_direction(direction: &[[f32; 3]], origin: &[[f32; 3]], id: u32, range_mm: f64) -> DVec3 {
    let d = direction[id as usize];
    match origin.get(id as usize) {
        Some(o) if *o != [0.0; 3] => {
            let f = |k: usize| f64::from(d[k]) * range_mm + f64::from(o[k]);
            DVec3::new(f(0), f(1), f(2)).normalize()
        }
        _ => unit(d),
    }
}

/// Builds the seam candidates of a plan into `storage.seams` and records
/// their count in `header`. `direction`, `origin`, `keep` and `cells` are
/// the plan's tables from [`crate::plan::build_plan`]; `keep` is restored on
/// return. The gaps are triangulated where the points lie at the rig's
/// seam chart range (`origin` + range · `direction`).
#[allow(clippy::too_many_arguments)]
pub fn build_seams(
    rig: &ValidRig,
    header: &mut PlanHeader,
    direction: &[[f32; 3]],
    origin: &[[f32; 3]],
    keep: &mut [u8],
    cells: &[u8],
    storage: SeamStorage<'_>,
) -> Result<u32, PlanError> {
    let sizes = SeamSizes::for_header(header);
    let SeamStorage {
        gap_ids,
        cap_ids,
        gap_local,
        order,
        edges,
        chart,
        triangles,
        vertex_triangle,
        stack,
        seams,
    } = storage;
    let n = sizes.gap_points;
    if gap_ids.len() < n
        || cap_ids.len() < n
        || gap_local.len() < n
        || order.len() < n
        || edges.len() < sizes.boundary_edges
        || chart.len() < sizes.chart_points
        || triangles.len() < sizes.cdt_triangles
        || vertex_triangle.len() < sizes.chart_points
        || stack.len() < sizes.stack
        || seams.len() < sizes.seam_triangles
    {
        return Err(SeamError::ScratchTooSmall.into());
    }
    let (e_min, e_max) = rig.elevation_span_deg();
    if !(e_min < 0.0 && e_max > 0.0) {
        return Err(SeamError::BandDoesNotStraddleSpinPlane.into());
    }
    let axis0 = donut_rotations(rig)[0] * DVec3::Z;
    let mid = (libm::sin(e_min.to_radians()) + libm::sin(e_max.to_radians())) / 2.0;
    let range_mm = f64::from(rig.seam_chart_range_mm());
    let north = |id: u32| seen_direction(direction, origin, id, range_mm).dot(axis0) > mid;

    // Gap points (with their cap) and boundary edges; the marks are cleared
    // at once.
    let marked = mark_gap_points(header.cells(), keep, cells, Some(&mut edges[..]));
    let mut count = 0usize;
    let mut north_count = 0usize;
    if marked.is_ok() {
        for (id, k) in keep.iter_mut().enumerate() {
            if *k & GAP_POINT != 0 && count < n {
                gap_ids[count] = id as u32;
                count += 1;
                if north(id as u32) {
                    *k |= NORTH;
                    north_count += 1;
                }
            }
        }
    }
    // Group by cap: north first, id order within each.
    let mut next = [0usize, north_count];
    for (i, &id) in gap_ids[..count].iter().enumerate() {
        let slot = &mut next[usize::from(keep[id as usize] & NORTH == 0)];
        cap_ids[*slot] = id;
        gap_local[i] = *slot as u32;
        *slot += 1;
    }
    clear_marks(keep);
    let (_, edge_count) = marked?;
    if count != n {
        return Err(SeamError::Internal.into());
    }
    // Edges come in cell order, close to id order: search for each corner
    // outwards from the previous one's position.
    let mut hint = 0usize;
    let ids = &gap_ids[..n];
    let mut local = |id: u32| -> Result<u32, SeamError> {
        let i = search_near(ids, id, &mut hint).ok_or(SeamError::Internal)?;
        Ok(gap_local[i])
    };
    for e in edges[..edge_count as usize].iter_mut() {
        let (a, b) = (local(e[0])?, local(e[1])?);
        if (a < north_count as u32) != (b < north_count as u32) {
            return Err(SeamError::RegionsInconsistent.into());
        }
        *e = [a, b];
    }
    let edges = &edges[..edge_count as usize];
    let min_cos = libm::cos(rig.max_seam_edge_deg().to_radians());
    let mut dropped = 0u32;
    let mut written = 0usize;
    for (lo, hi, sign) in [(0, north_count, 1.0f64), (north_count, n, -1.0)] {
        if lo == hi {
            continue;
        }
        written += triangulate_cap(
            (direction, origin, range_mm),
            axis0 * sign,
            &cap_ids[lo..hi],
            lo as u32,
            edges,
            order,
            chart,
            triangles,
            vertex_triangle,
            stack,
            &mut seams[written..],
            min_cos,
            &mut dropped,
            header.shape(),
        )?;
    }
    header.set_seam_candidates(written as u32);
    header.set_seams_dropped_long(dropped);
    Ok(written as u32)
}

/// Triangulates the gap of one cap: `ids` are its points (`cap_ids[lo..]`),
/// `edges` all boundary edges as `cap_ids` indices (those of this cap are
/// used, shifted by `lo`).
#[allow(clippy::too_many_arguments)]
fn triangulate_cap(
    (direction, origin, range_mm): (&[[f32; 3]], &[[f32; 3]], f64),
    centre: DVec3,
    ids: &[u32],
    lo: u32,
    edges: &[[u32; 2]],
    order: &mut [u64],
    chart: &mut [[i32; 2]],
    triangles: &mut [CdtTriangle],
    vertex_triangle: &mut [u32],
    stack: &mut [u32],
    seams: &mut [[PointId; 3]],
    min_cos: f64,
    dropped: &mut u32,
    shape: GridShape,
) -> Result<usize, SeamError> {
    let m = ids.len();
    // Chart basis (e1, e2, centre) right-handed: chart CCW = CCW from outside.
    let helper = if centre.x.abs() < 0.9 {
        DVec3::X
    } else {
        DVec3::Y
    };
    let e1 = centre.cross(helper).normalize();
    let e2 = centre.cross(e1);
    // Gnomonic coordinates, then the scale that fills the integer range.
    let mut extent = 0.0f64;
    for (k, &id) in ids.iter().enumerate() {
        let d = seen_direction(direction, origin, id, range_mm);
        let h = d.dot(centre);
        if h < 0.01 {
            return Err(SeamError::BandDoesNotStraddleSpinPlane);
        }
        let (x, y) = (d.dot(e1) / h, d.dot(e2) / h);
        extent = extent.max(x.abs()).max(y.abs());
        // Park the float chart in the order and stack slots for a moment.
        order[k] = x.to_bits();
        let y = y.to_bits();
        (stack[2 * k], stack[2 * k + 1]) = (y as u32, (y >> 32) as u32);
    }
    let scale = (MAX_COORD - 2) as f64 / extent.max(1e-12);
    for (k, c) in chart[..m].iter_mut().enumerate() {
        let x = f64::from_bits(order[k]);
        let y = f64::from_bits(u64::from(stack[2 * k]) | (u64::from(stack[2 * k + 1]) << 32));
        // |coordinate| < 2^26: exact in i32.
        *c = [round(x * scale), round(y * scale)];
    }
    // Biased randomised insertion order (BRIO): rounds of geometrically
    // growing size, Morton order within a round (plain Morton order on these
    // long point chains costs several times more flips). Key and index are
    // packed into one u64: round (5 bits), Morton prefix (33), index (26).
    for (k, o) in order.iter_mut().take(m).enumerate() {
        let p = chart[k];
        let mut h = (k as u32).wrapping_mul(0x9E37_79B9) ^ 0x85EB_CA6B;
        h ^= h >> 15;
        h = h.wrapping_mul(0x2C1B_3C6D);
        h ^= h >> 12;
        let round = u64::from(31 - h.leading_zeros().min(31));
        let z = morton(
            (i64::from(p[0]) + MAX_COORD) as u32,
            (i64::from(p[1]) + MAX_COORD) as u32,
        ) >> 21;
        *o = (round << 59) | (z << 26) | k as u64;
    }
    radix_sort(&mut order[..m], stack)?;

    let mut cdt = Cdt::new(chart, m, triangles, vertex_triangle, stack)?;
    for &k in order[..m].iter() {
        cdt.insert((k & 0x03FF_FFFF) as u32)?;
    }
    let hi = lo + m as u32;
    let mine = || {
        edges
            .iter()
            .filter(move |e| e[0] >= lo && e[0] < hi)
            .map(move |e| (e[0] - lo, e[1] - lo))
    };
    cdt.constrain_all(mine(), order)?;
    cdt.restore_delaunay()?;
    // A gap region bounded by one donut's pieces alone is unscanned space
    // (with a single donut: its polar caps), not a seam.
    cdt.classify_gap_regions(|v| shape.donut_of(ids[v as usize]))?;
    // Edge length test, with a shortcut: for chart points P, Q (unscaled)
    // the angle θ between their directions has sin θ ≤ |P − Q|, and θ is
    // acute where 1 + P·Q > 0. An edge that is certainly shorter than the
    // limit by a margin far above any rounding (chart quantisation
    // included) needs no unit vectors; the others take the exact test.
    let sin_max = libm::sqrt((1.0 - min_cos * min_cos).max(0.0));
    let reach = sin_max * (1.0 - 1e-2) * scale - 1.5;
    // In integers (|coordinate| < 2^26: squares and dot products are exact
    // in i64), rounded towards the safe side.
    let reach2 = (reach * reach) as i64 - 1;
    let min_dot = (-0.99 * scale * scale) as i64 + 1;
    let short_enough = |p: [i64; 2], q: [i64; 2]| {
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        dx * dx + dy * dy < reach2 && p[0] * q[0] + p[1] * q[1] > min_dot
    };
    let shortcut = min_cos > 0.0 && sin_max > 1e-4 && reach > 0.0;
    let mut written = 0usize;
    for t in cdt.triangles() {
        if t.class != GAP {
            continue;
        }
        if t.v.iter().any(|&v| cdt.is_super(v)) {
            return Err(SeamError::RegionsInconsistent);
        }
        if written >= seams.len() {
            return Err(SeamError::ScratchTooSmall);
        }
        let tri = t.v.map(|v| ids[v as usize]);
        let c = t.v.map(|v| cdt.point(v));
        if shortcut
            && short_enough(c[0], c[1])
            && short_enough(c[1], c[2])
            && short_enough(c[2], c[0])
        {
            seams[written] = tri;
            written += 1;
            continue;
        }
        let d = tri.map(|v| seen_direction(direction, origin, v, range_mm));
        if d[0].dot(d[1]) < min_cos || d[1].dot(d[2]) < min_cos || d[2].dot(d[0]) < min_cos {
            *dropped += 1;
            continue;
        }
        seams[written] = tri;
        written += 1;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radix_sort_matches_a_comparison_sort() {
        let mut keys = [0u64; 600];
        let mut x = 0x1234_5678_9abc_def0u64;
        for (k, key) in keys.iter_mut().enumerate() {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // Few distinct high parts, so that ties are common.
            *key = ((x % 37) << 59) | (((x >> 8) % 5) << 26) | k as u64;
        }
        let mut expected = keys;
        expected.sort_unstable();
        let mut scratch = [0u32; 1200];
        radix_sort(&mut keys, &mut scratch).unwrap();
        assert_eq!(keys, expected);
        assert_eq!(
            radix_sort(&mut keys, &mut scratch[..10]),
            Err(SeamError::ScratchTooSmall)
        );
    }

    #[test]
    fn round_matches_libm() {
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut probes = [0.0f64; 64];
        for (k, p) in probes.iter_mut().enumerate() {
            *p = [
                0.5,
                -0.5,
                1.5,
                -2.5,
                0.49999999999999994,
                -0.49999999999999994,
            ][k % 6]
                + (k / 6) as f64;
        }
        for &v in probes.iter().chain(&[0.0, -0.0, 67108862.5, -67108862.5]) {
            assert_eq!(round(v), libm::round(v) as i32, "{v}");
        }
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 67_108_864.0;
            assert_eq!(round(v), libm::round(v) as i32, "{v}");
        }
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
        assert_eq!(morton(u32::MAX, 0), 0x5555_5555_5555_5555);
    }
}
