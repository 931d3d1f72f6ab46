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
use crate::error::{PlanError, SeamError};
use crate::index::PointId;
use crate::plan::{PlanHeader, CELL_LOWER, CELL_UPPER};
use crate::rig::Rig;

/// Keep-mask bit used while building: the point is a corner of some coarse
/// candidate triangle.
const REFERENCED: u8 = 2;
/// Keep-mask bit used while building: the point is a gap point.
const GAP_POINT: u8 = 4;

/// Calls `f(a, b)` for every directed coarse boundary edge `a → b` (coarse
/// triangle on its left seen from outside, gap on its right).
pub fn for_each_boundary_edge(
    h: &PlanHeader,
    cells: &[u8],
    mut f: impl FnMut(PointId, PointId) -> Result<(), SeamError>,
) -> Result<(), SeamError> {
    let s = h.shape();
    let beams = s.beams();
    let mask = s.column_mask();
    let bits = |d: u32, u: u32, b: u32| cells[s.point_id(d, u & mask, b) as usize];
    let flip = h.flip_winding();
    let mut emit = |x: PointId, y: PointId| if flip { f(y, x) } else { f(x, y) };
    for d in 0..s.donuts() {
        for u in 0..s.columns() {
            for b in 0..beams - 1 {
                let here = bits(d, u, b);
                if here == 0 {
                    continue;
                }
                let [v0, v1, v2, v3] = h.cell_corners(s.point_id(d, u, b));
                if here & CELL_LOWER != 0 {
                    if b == 0 || bits(d, u, b - 1) & CELL_UPPER == 0 {
                        emit(v0, v1)?;
                    }
                    if bits(d, u.wrapping_add(1), b) & CELL_UPPER == 0 {
                        emit(v1, v2)?;
                    }
                    if here & CELL_UPPER == 0 {
                        emit(v2, v0)?;
                    }
                }
                if here & CELL_UPPER != 0 {
                    if here & CELL_LOWER == 0 {
                        emit(v0, v2)?;
                    }
                    if b + 2 >= beams || bits(d, u, b + 1) & CELL_LOWER == 0 {
                        emit(v2, v3)?;
                    }
                    if bits(d, u.wrapping_sub(1), b) & CELL_LOWER == 0 {
                        emit(v3, v0)?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// Marks gap points in `keep` (bit [`GAP_POINT`]) and returns their count.
fn mark_gap_points(h: &PlanHeader, keep: &mut [u8], cells: &[u8]) -> Result<u32, SeamError> {
    for (cell, &bits) in cells.iter().enumerate() {
        for (bit, upper) in [(CELL_LOWER, false), (CELL_UPPER, true)] {
            if bits & bit != 0 {
                for v in h.cell_triangle(cell as u32, upper) {
                    keep[v as usize] |= REFERENCED;
                }
            }
        }
    }
    for_each_boundary_edge(h, cells, |a, b| {
        keep[a as usize] |= GAP_POINT;
        keep[b as usize] |= GAP_POINT;
        Ok(())
    })?;
    let mut count = 0;
    for k in keep.iter_mut() {
        if *k == 1 {
            *k |= GAP_POINT; // kept, but no coarse triangle uses it
        }
        count += u32::from(*k & GAP_POINT != 0);
    }
    Ok(count)
}

fn clear_marks(keep: &mut [u8]) {
    for k in keep.iter_mut() {
        *k &= 1;
    }
}

/// Counts the gap points of a plan whose coarse candidates are built.
pub(crate) fn count_gap_points(
    h: &PlanHeader,
    keep: &mut [u8],
    cells: &[u8],
) -> Result<u32, SeamError> {
    let n = mark_gap_points(h, keep, cells);
    clear_marks(keep);
    n
}

/// Lengths of the scratch and output buffers of [`build_seams`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeamSizes {
    /// Gap points (entries of `gap_ids` and `order`).
    pub gap_points: usize,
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
            chart_points: n + 3,
            cdt_triangles: cdt::triangles_needed(n),
            stack: cdt::stack_needed(n),
            seam_triangles: 2 * n + 12,
        }
    }

    /// Bytes of all scratch buffers together (the seams excluded).
    pub fn scratch_bytes(&self) -> usize {
        self.gap_points * 8
            + self.chart_points * (16 + 4)
            + self.cdt_triangles * core::mem::size_of::<CdtTriangle>()
            + self.stack * 4
    }
}

/// Caller buffers for [`build_seams`]; lengths from [`SeamSizes`].
#[derive(Debug)]
pub struct SeamStorage<'a> {
    /// Point ids of one cap's gap points.
    pub gap_ids: &'a mut [u32],
    /// Insertion order.
    pub order: &'a mut [u32],
    /// Chart coordinates.
    pub chart: &'a mut [[i64; 2]],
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

fn unit(d: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(d[0]), f64::from(d[1]), f64::from(d[2])).normalize()
}

/// Builds the seam candidates of a plan into `storage.seams` and records
/// their count in `header`. `direction`, `keep` and `cells` are the plan's
/// tables from [`crate::plan::build_plan`]; `keep` is restored on return.
pub fn build_seams(
    rig: &Rig,
    header: &mut PlanHeader,
    direction: &[[f32; 3]],
    keep: &mut [u8],
    cells: &[u8],
    storage: SeamStorage<'_>,
) -> Result<u32, PlanError> {
    let sizes = SeamSizes::for_header(header);
    let SeamStorage {
        gap_ids,
        order,
        chart,
        triangles,
        vertex_triangle,
        stack,
        seams,
    } = storage;
    if gap_ids.len() < sizes.gap_points
        || order.len() < sizes.gap_points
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
    let marked = mark_gap_points(header, keep, cells);
    let result = marked.and_then(|_| {
        let axis0 = crate::plan::donut_rotations(rig)[0] * DVec3::Z;
        let mid = (libm::sin(e_min.to_radians()) + libm::sin(e_max.to_radians())) / 2.0;
        let mut written = 0usize;
        for sign in [1.0f64, -1.0] {
            let centre = axis0 * sign;
            let in_cap = |id: usize| (unit(direction[id]).dot(axis0) - mid) * sign > 0.0;
            // Gap points of this cap, in point-id order.
            let mut m = 0usize;
            for (id, &k) in keep.iter().enumerate() {
                if k & GAP_POINT != 0 && in_cap(id) {
                    gap_ids[m] = id as u32;
                    m += 1;
                }
            }
            if m == 0 {
                continue;
            }
            written += triangulate_cap(
                header,
                cells,
                direction,
                centre,
                &gap_ids[..m],
                order,
                chart,
                triangles,
                vertex_triangle,
                stack,
                &mut seams[written..],
            )?;
        }
        Ok(written)
    });
    clear_marks(keep);
    let written = result?;
    header.set_seam_candidates(written as u32);
    Ok(written as u32)
}

#[allow(clippy::too_many_arguments)]
fn triangulate_cap(
    header: &PlanHeader,
    cells: &[u8],
    direction: &[[f32; 3]],
    centre: DVec3,
    ids: &[u32],
    order: &mut [u32],
    chart: &mut [[i64; 2]],
    triangles: &mut [CdtTriangle],
    vertex_triangle: &mut [u32],
    stack: &mut [u32],
    seams: &mut [[PointId; 3]],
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
    for &id in ids {
        let d = unit(direction[id as usize]);
        let h = d.dot(centre);
        if h < 0.01 {
            return Err(SeamError::BandDoesNotStraddleSpinPlane);
        }
        extent = extent.max((d.dot(e1) / h).abs()).max((d.dot(e2) / h).abs());
    }
    let scale = (MAX_COORD - 2) as f64 / extent.max(1e-12);
    for (k, &id) in ids.iter().enumerate() {
        let d = unit(direction[id as usize]);
        let h = d.dot(centre);
        chart[k] = [
            libm::round(d.dot(e1) / h * scale) as i64,
            libm::round(d.dot(e2) / h * scale) as i64,
        ];
    }
    for (k, o) in order.iter_mut().take(m).enumerate() {
        *o = k as u32;
    }
    let key = |k: &u32| {
        let p = chart[*k as usize];
        morton((p[0] + MAX_COORD) as u32, (p[1] + MAX_COORD) as u32)
    };
    order[..m].sort_unstable_by_key(key);

    let mut cdt = Cdt::new(chart, m, triangles, vertex_triangle, stack)?;
    for &k in order[..m].iter() {
        cdt.insert(k)?;
    }
    let local = |id: PointId| ids.binary_search(&id).map(|k| k as u32);
    for_each_boundary_edge(header, cells, |a, b| match (local(a), local(b)) {
        (Ok(la), Ok(lb)) => cdt.constrain(la, lb),
        (Err(_), Err(_)) => Ok(()), // the other cap's edge
        _ => Err(SeamError::RegionsInconsistent),
    })?;
    cdt.restore_delaunay()?;
    cdt.begin_classify();
    for_each_boundary_edge(header, cells, |a, b| match (local(a), local(b)) {
        (Ok(la), Ok(lb)) => cdt.seed(la, lb),
        _ => Ok(()),
    })?;
    cdt.finish_classify()?;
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
        seams[written] = t.v.map(|v| ids[v as usize]);
        written += 1;
    }
    Ok(written)
}
