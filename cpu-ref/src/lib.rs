//! # oramg-cpu-ref
//!
//! The scalar CPU reference backend: executes a compiled plan on one frame of
//! ranges. The loops are plain and sequential and mirror the GPU kernels one
//! to one — per point: classify the range, compute XYZ with one multiply and
//! one add per axis ([`oramg_core::frame::point_xyz`]), assign the next
//! vertex index; per candidate triangle: emit it, remapped, iff its three
//! points produced vertices. Compaction is in sequential order, so outputs
//! are deterministic and comparable byte for byte.
//!
//! [`execute_into`] works in caller buffers and allocates nothing: the
//! crate is `#![no_std]`, and without its default `alloc` feature it needs
//! no allocator (a bare-metal firmware meshes in its own memory). With
//! `alloc`, `OwnedPlan` and `Executor` own their buffers, allocated once.

#![no_std]

#[cfg(feature = "alloc")]
extern crate alloc;

use oramg_core::error::ExecuteError;
use oramg_core::frame::{classify_range, point_xyz, RangeClass};
pub use oramg_core::frame::{spans_discontinuity, FrameBuffers, FrameCounts, FrameSizes};
use oramg_core::plan::PlanRef;
use oramg_core::plan::{CELL_LOWER, CELL_UPPER, NO_VERTEX};
use oramg_core::rig::MAX_RANGE_MM;

#[cfg(feature = "alloc")]
mod owned;
#[cfg(feature = "alloc")]
pub use owned::{Executor, OwnedPlan};

/// Stage 1: ranges → vertices. Fills `vertex_of_point` and `vertices`,
/// returns the point counts. Fails before writing anything if a range has
/// more than 20 bits.
pub fn execute_points(
    plan: &PlanRef<'_>,
    ranges: &[u32],
    out: &mut FrameBuffers<'_>,
) -> Result<FrameCounts, ExecuteError> {
    let h = plan.header;
    out.check(h, ranges)?;
    // One branch-free pass finds out whether any range is too wide; only
    // then is the culprit searched for.
    if ranges.iter().fold(0u32, |acc, &r| acc | r) > MAX_RANGE_MM {
        if let Some(p) = ranges.iter().position(|&r| r > MAX_RANGE_MM) {
            return Err(ExecuteError::RangeTooLarge {
                point: p as u32,
                value: ranges[p],
            });
        }
    }
    let (min, max) = (h.min_range_mm(), h.max_range_mm());
    let mut counts = FrameCounts::for_plan(h);
    let mut next = 0u32;
    let inputs = ranges
        .iter()
        .zip(plan.keep)
        .zip(plan.direction.iter().zip(plan.origin));
    for (((&range, &keep), (&direction, &origin)), vertex_of_point) in
        inputs.zip(out.vertex_of_point.iter_mut())
    {
        let mut vertex = NO_VERTEX;
        if keep != 0 {
            match classify_range(range, min, max) {
                RangeClass::Valid => {
                    out.vertices[next as usize] = point_xyz(range, direction, origin);
                    vertex = next;
                    next += 1;
                }
                RangeClass::Missing => counts.points_missing += 1,
                RangeClass::OutOfRange => counts.points_out_of_range += 1,
            }
        }
        *vertex_of_point = vertex;
    }
    counts.vertices = next;
    Ok(counts)
}

/// Stage 2: candidate triangles → compacted, remapped triangles (coarse in
/// cell order, lower before upper, then seams in plan order). A candidate
/// is emitted when its three points produced vertices and it spans no depth
/// discontinuity. Needs the `vertex_of_point` table of stage 1 and the same
/// `ranges`; updates `counts`.
///
/// The cell loop is [`oramg_core::plan::PlanHeader::cell_triangle`] unrolled by donut, column
/// and beam so that the per-beam column offsets and row slices are fetched
/// once; a test checks it emits exactly what `cell_triangle` defines.
pub fn execute_triangles(
    plan: &PlanRef<'_>,
    ranges: &[u32],
    out: &mut FrameBuffers<'_>,
    counts: &mut FrameCounts,
) -> Result<(), ExecuteError> {
    let h = plan.header;
    let shape = h.shape();
    out.check(h, ranges)?;
    let vop_all = &*out.vertex_of_point;
    let triangles = &mut *out.triangles;
    let bb = shape.beam_bits();
    let mask = shape.column_mask();
    let beams = shape.beams() as usize;
    let ppd = shape.points_per_donut() as usize;
    let unshift = h.column_unshift();
    let flip = h.flip_winding();
    let ratio = h.max_range_ratio_permille();
    let mut next = 0usize;
    let mut discontinuous = 0u32;
    for ((cells, vop), rng) in plan
        .cell_triangles
        .chunks_exact(ppd)
        .zip(vop_all.chunks_exact(ppd))
        .zip(ranges.chunks_exact(ppd))
    {
        for u in 0..shape.columns() {
            let u1 = (u + 1) & mask;
            let row = &cells[(u as usize) << bb..((u as usize) + 1) << bb];
            for b in 0..beams - 1 {
                let bits = row[b];
                if bits == 0 {
                    continue;
                }
                let (s0, s1) = (unshift[b], unshift[b + 1]);
                let at = |column: u32, beam: usize| ((column & mask) as usize) << bb | beam;
                let i0 = at(u.wrapping_add(s0), b);
                let i1 = at(u1.wrapping_add(s0), b);
                let i2 = at(u1.wrapping_add(s1), b + 1);
                let i3 = at(u.wrapping_add(s1), b + 1);
                let (m0, m1, m2, m3) = (vop[i0], vop[i1], vop[i2], vop[i3]);
                if m0 == NO_VERTEX || m2 == NO_VERTEX {
                    continue;
                }
                if bits & CELL_LOWER != 0 && m1 != NO_VERTEX {
                    if spans_discontinuity([rng[i0], rng[i1], rng[i2]], ratio) {
                        discontinuous += 1;
                    } else {
                        triangles[next] = if flip { [m0, m2, m1] } else { [m0, m1, m2] };
                        next += 1;
                    }
                }
                if bits & CELL_UPPER != 0 && m3 != NO_VERTEX {
                    if spans_discontinuity([rng[i0], rng[i2], rng[i3]], ratio) {
                        discontinuous += 1;
                    } else {
                        triangles[next] = if flip { [m0, m3, m2] } else { [m0, m2, m3] };
                        next += 1;
                    }
                }
            }
        }
    }
    let coarse = next as u32;
    for tri in plan.seam_triangles {
        let mapped = tri.map(|p| vop_all[p as usize]);
        if mapped.contains(&NO_VERTEX) {
            continue;
        }
        if spans_discontinuity(tri.map(|p| ranges[p as usize]), ratio) {
            discontinuous += 1;
            continue;
        }
        triangles[next] = mapped;
        next += 1;
    }
    counts.record_triangles(coarse, next as u32, discontinuous);
    Ok(())
}

/// Executes one frame: [`execute_points`] then [`execute_triangles`].
/// Allocates nothing.
pub fn execute_into(
    plan: &PlanRef<'_>,
    ranges: &[u32],
    out: &mut FrameBuffers<'_>,
) -> Result<FrameCounts, ExecuteError> {
    let mut counts = execute_points(plan, ranges, out)?;
    execute_triangles(plan, ranges, out, &mut counts)?;
    Ok(counts)
}

// The tests build plans with the owning side.
#[cfg(all(test, feature = "alloc"))]
mod tests {
    use super::*;
    use alloc::vec;
    use alloc::vec::Vec;
    use oramg_core::error::Buffer;
    use oramg_core::rig::Rig;
    use oramg_core::rig::ValidRig;
    use oramg_core::sphere::synthetic_sphere_ranges;

    fn setup() -> (ValidRig, OwnedPlan, Vec<u32>) {
        let rig = Rig::thesis(8, 256, 3, 40.0).unwrap().validate().unwrap();
        let plan = OwnedPlan::build(&rig).unwrap();
        let mut ranges = vec![0; plan.header().shape().points() as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
        (rig, plan, ranges)
    }

    #[test]
    fn full_sphere_emits_every_candidate() {
        let (_, plan, ranges) = setup();
        let mut ex = Executor::new(plan.header());
        let c = ex.execute(&plan.view(), &ranges).unwrap();
        assert_eq!(c.vertices, plan.header().points_kept());
        assert_eq!(c.triangles_coarse, plan.header().coarse_candidates());
        assert_eq!(c.triangles_dropped_missing_vertex, 0);
        assert_eq!(c.points_missing + c.points_out_of_range, 0);
        for v in ex.vertices() {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            assert!((n - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn missing_and_out_of_range_points_drop_their_triangles() {
        let (rig, _, mut ranges) = setup();
        let mut rig = rig.into_rig();
        rig.min_range_mm = 500;
        rig.max_range_mm = 1500;
        let rig = rig.validate().unwrap();
        let plan = OwnedPlan::build(&rig).unwrap();
        ranges[0] = 0; // missing; donut 0 keeps everything
        ranges[9] = 2000; // out of range
        ranges[10] = 100; // out of range
        let mut ex = Executor::new(plan.header());
        let c = ex.execute(&plan.view(), &ranges).unwrap();
        assert_eq!(c.points_missing, 1);
        assert_eq!(c.points_out_of_range, 2);
        assert_eq!(c.vertices, plan.header().points_kept() - 3);
        assert!(c.triangles_dropped_missing_vertex > 0);
        assert_eq!(
            c.triangles() + c.triangles_dropped_missing_vertex,
            plan.header().max_triangles()
        );
        // Triangle indices stay in range after remapping.
        assert!(ex
            .triangles_out()
            .iter()
            .all(|t| t.iter().all(|&i| i < c.vertices)));
    }

    /// The plain definition of stage 2: every cell's candidates through
    /// `PlanHeader::cell_triangle`, in cell order.
    fn naive_triangles(plan: &PlanRef<'_>, vop: &[u32]) -> Vec<[u32; 3]> {
        let mut out = Vec::new();
        for (cell, &bits) in plan.cell_triangles.iter().enumerate() {
            for (bit, upper) in [(CELL_LOWER, false), (CELL_UPPER, true)] {
                if bits & bit != 0 {
                    let t = plan.header.cell_triangle(cell as u32, upper);
                    let m = t.map(|v| vop[v as usize]);
                    if m.iter().all(|&x| x != NO_VERTEX) {
                        out.push(m);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn unrolled_cell_loop_matches_its_definition() {
        let mut rig = Rig::thesis(8, 256, 3, 40.0).unwrap();
        for (b, s) in rig.column_shift.iter_mut().enumerate() {
            *s = [3, -2, 0, 7, -5, 1, 0, 4][b];
        }
        let rig = rig.validate().unwrap();
        let plan = OwnedPlan::build(&rig).unwrap();
        let mut ranges = vec![0; plan.header().shape().points() as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
        for (i, r) in ranges.iter_mut().enumerate() {
            if i % 17 == 3 {
                *r = 0;
            }
        }
        let mut ex = Executor::new(plan.header());
        let counts = ex.execute(&plan.view(), &ranges).unwrap();
        let naive = naive_triangles(&plan.view(), ex.vertex_of_point());
        assert!(!naive.is_empty());
        // Coarse triangles come first, then seams.
        let coarse = counts.triangles_coarse as usize;
        assert_eq!(&ex.triangles_out()[..coarse], &naive[..]);
        assert!(counts.triangles_seam > 0);
    }

    #[test]
    fn depth_discontinuities_drop_triangles() {
        let (_, plan, mut ranges) = setup();
        let mut ex = Executor::new(plan.header());
        let all = ex.execute(&plan.view(), &ranges).unwrap().triangles();
        // A far point in donut 0: its up-to-six triangles span a jump.
        let shape = plan.header().shape();
        ranges[shape.point_id(0, 100, 3) as usize] = 5000;
        let c = ex.execute(&plan.view(), &ranges).unwrap();
        assert_eq!(c.triangles_dropped_discontinuity, 6);
        assert_eq!(c.triangles(), all - 6);
        assert_eq!(c.triangles_dropped_missing_vertex, 0);
    }

    #[test]
    fn bad_frames_are_typed_errors() {
        let (_, plan, mut ranges) = setup();
        let mut ex = Executor::new(plan.header());
        assert_eq!(
            ex.execute(&plan.view(), &ranges[1..]),
            Err(ExecuteError::BufferLength {
                buffer: Buffer::Ranges,
                needed: ranges.len(),
                got: ranges.len() - 1
            })
        );
        ranges[77] = 0x0010_0000;
        assert_eq!(
            ex.execute(&plan.view(), &ranges),
            Err(ExecuteError::RangeTooLarge {
                point: 77,
                value: 0x0010_0000
            })
        );
        let mut small = vec![[0.0f32; 3]; 3];
        let mut vop = vec![0u32; ranges.len()];
        let mut tris = vec![[0u32; 3]; 1];
        ranges[77] = 1000;
        let err = execute_into(
            &plan.view(),
            &ranges,
            &mut FrameBuffers {
                vertex_of_point: &mut vop,
                vertices: &mut small,
                triangles: &mut tris,
            },
        );
        assert!(matches!(
            err,
            Err(ExecuteError::BufferLength {
                buffer: Buffer::Vertices,
                ..
            })
        ));
    }

    #[test]
    fn output_is_deterministic_and_matches_formula() {
        let (_, plan, ranges) = setup();
        let view = plan.view();
        let mut a = Executor::new(plan.header());
        let mut b = Executor::new(plan.header());
        a.execute(&view, &ranges).unwrap();
        b.execute(&view, &ranges).unwrap();
        assert_eq!(a.vertices(), b.vertices());
        assert_eq!(a.triangles_out(), b.triangles_out());
        // Vertex 0 is point 0 (donut 0 keeps everything).
        let expect = point_xyz(ranges[0], view.direction[0], view.origin[0]);
        assert_eq!(a.vertices()[0], expect);
    }
}
