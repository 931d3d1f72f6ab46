//! The execute contract every backend shares: the per-frame formulas, the
//! buffers a frame of a plan needs, and the counts a frame reports.
//!
//! Every backend evaluates exactly these operations, in this order, on the
//! same `f32` plan tables: one multiply and one add per coordinate, never
//! fused, so CPU and GPU outputs agree bit for bit. Outputs are compacted in
//! sequential order: vertices in point-id order, then coarse triangles in
//! cell order (lower before upper), then seam triangles in plan order.

use crate::error::{Buffer, ExecuteError};
use crate::plan::PlanHeader;

/// Whether a range (mm) gives a vertex, and if not, why.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RangeClass {
    /// Inside `[min, max]`: the point becomes a vertex.
    Valid,
    /// Zero: the sensor saw no return.
    Missing,
    /// Nonzero but outside `[min, max]` (the rig itself, the motor base, or
    /// beyond the trusted distance).
    OutOfRange,
}

/// Classifies a range with compares only.
#[inline(always)]
pub fn classify_range(range_mm: u32, min_mm: u32, max_mm: u32) -> RangeClass {
    if range_mm == 0 {
        RangeClass::Missing
    } else if range_mm < min_mm || range_mm > max_mm {
        RangeClass::OutOfRange
    } else {
        RangeClass::Valid
    }
}

/// `xyz = range · direction + origin` in metres: `range` converts to `f32`
/// exactly (it has at most 20 bits), then one multiply and one add per axis.
#[inline(always)]
pub fn point_xyz(range_mm: u32, direction: [f32; 3], origin: [f32; 3]) -> [f32; 3] {
    let r = range_mm as f32;
    [
        r * direction[0] + origin[0],
        r * direction[1] + origin[1],
        r * direction[2] + origin[2],
    ]
}

/// Whether a triangle with ranges `r` (all valid) spans a depth
/// discontinuity: `max · 1000 > min · ratio‰` (integers only; a ratio of 0
/// turns the test off).
#[inline(always)]
pub fn spans_discontinuity(r: [u32; 3], ratio_permille: u32) -> bool {
    let hi = r[0].max(r[1]).max(r[2]);
    let lo = r[0].min(r[1]).min(r[2]);
    ratio_permille != 0 && u64::from(hi) * 1000 > u64::from(lo) * u64::from(ratio_permille)
}

/// Counts of one executed frame, per stage: what every backend reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameCounts {
    /// Points in the frame (all donuts).
    pub points_total: u32,
    /// Points removed by the plan as overlap.
    pub points_removed: u32,
    /// Kept points with range 0 (no return).
    pub points_missing: u32,
    /// Kept points with a range outside the rig's valid window.
    pub points_out_of_range: u32,
    /// Vertices emitted.
    pub vertices: u32,
    /// Coarse candidate triangles in the plan.
    pub coarse_candidates: u32,
    /// Coarse triangles emitted.
    pub triangles_coarse: u32,
    /// Seam candidate triangles in the plan.
    pub seam_candidates: u32,
    /// Seam triangles emitted.
    pub triangles_seam: u32,
    /// Candidates dropped because a corner produced no vertex.
    pub triangles_dropped_missing_vertex: u32,
    /// Candidates dropped by the depth-discontinuity (range-ratio) test.
    pub triangles_dropped_discontinuity: u32,
}

impl FrameCounts {
    /// The counts the plan fixes before any frame (point total, removed
    /// points, candidates); the per-frame counts are 0.
    pub fn for_plan(h: &PlanHeader) -> Self {
        FrameCounts {
            points_total: h.shape().points(),
            points_removed: h.points_removed(),
            coarse_candidates: h.coarse_candidates(),
            seam_candidates: h.seam_candidates(),
            ..FrameCounts::default()
        }
    }

    /// Records the triangle stage: `coarse` coarse triangles among `emitted`
    /// in all, `discontinuous` candidates dropped by the depth test; every
    /// other candidate lacked a vertex. Wrapping arithmetic: counts from a
    /// faulty device must not panic here (they then differ from the CPU's,
    /// which is what a comparison reports).
    pub fn record_triangles(&mut self, coarse: u32, emitted: u32, discontinuous: u32) {
        let candidates = self.coarse_candidates.wrapping_add(self.seam_candidates);
        self.triangles_coarse = coarse;
        self.triangles_seam = emitted.wrapping_sub(coarse);
        self.triangles_dropped_discontinuity = discontinuous;
        self.triangles_dropped_missing_vertex =
            candidates.wrapping_sub(emitted).wrapping_sub(discontinuous);
    }

    /// All triangles emitted.
    pub fn triangles(&self) -> u32 {
        self.triangles_coarse + self.triangles_seam
    }
}

/// Lengths of the buffers one frame of a plan needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameSizes {
    /// Ranges in (exactly) and point → vertex entries (exactly): one per
    /// point id.
    pub points: usize,
    /// Output vertices (at least): the plan's kept points.
    pub vertices: usize,
    /// Output triangles (at least): the plan's candidates.
    pub triangles: usize,
}

impl FrameSizes {
    /// The sizes for plan `h`.
    pub fn for_plan(h: &PlanHeader) -> Self {
        FrameSizes {
            points: h.shape().points() as usize,
            vertices: h.points_kept() as usize,
            triangles: h.max_triangles() as usize,
        }
    }
}

/// Caller buffers one frame is executed into; lengths from [`FrameSizes`].
#[derive(Debug)]
pub struct FrameBuffers<'a> {
    /// Scratch, one per point: vertex index or [`crate::plan::NO_VERTEX`].
    pub vertex_of_point: &'a mut [u32],
    /// Output vertices, at least `points_kept` entries.
    pub vertices: &'a mut [[f32; 3]],
    /// Output triangles, at least `max_triangles` entries.
    pub triangles: &'a mut [[u32; 3]],
}

fn need(buffer: Buffer, needed: usize, got: usize, exact: bool) -> Result<(), ExecuteError> {
    if got == needed || (!exact && got > needed) {
        Ok(())
    } else {
        Err(ExecuteError::BufferLength {
            buffer,
            needed,
            got,
        })
    }
}

impl FrameBuffers<'_> {
    /// Checks a frame's `ranges` and these buffers against plan `h`.
    pub fn check(&self, h: &PlanHeader, ranges: &[u32]) -> Result<(), ExecuteError> {
        let sizes = FrameSizes::for_plan(h);
        need(Buffer::Ranges, sizes.points, ranges.len(), true)?;
        need(
            Buffer::VertexOfPoint,
            sizes.points,
            self.vertex_of_point.len(),
            true,
        )?;
        need(Buffer::Vertices, sizes.vertices, self.vertices.len(), false)?;
        need(
            Buffer::Triangles,
            sizes.triangles,
            self.triangles.len(),
            false,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies() {
        assert_eq!(classify_range(0, 1, 100), RangeClass::Missing);
        assert_eq!(classify_range(1, 1, 100), RangeClass::Valid);
        assert_eq!(classify_range(100, 1, 100), RangeClass::Valid);
        assert_eq!(classify_range(101, 1, 100), RangeClass::OutOfRange);
        assert_eq!(classify_range(5, 10, 100), RangeClass::OutOfRange);
    }

    #[test]
    fn xyz_is_multiply_then_add() {
        let d = [0.000_3_f32, -0.000_7, 0.000_1];
        let o = [0.01_f32, 0.02, -0.03];
        let p = point_xyz(123_456, d, o);
        for a in 0..3 {
            let expected = 123_456.0f32 * d[a] + o[a];
            assert_eq!(p[a].to_bits(), expected.to_bits());
        }
        // The largest 20-bit range is exact in f32.
        assert_eq!(0x000F_FFFF_u32 as f32, 1_048_575.0);
    }

    #[test]
    fn depth_test_uses_integers() {
        assert!(!spans_discontinuity([1000, 1000, 1499], 1500));
        assert!(!spans_discontinuity([1000, 1000, 1500], 1500));
        assert!(spans_discontinuity([1000, 1000, 1501], 1500));
        assert!(!spans_discontinuity([1, 1, 1_000_000], 0));
        // No overflow at the widest ranges and ratios.
        assert!(spans_discontinuity([1, 1, 0x000F_FFFF], 1000));
        assert!(!spans_discontinuity([1, 1, 0x000F_FFFF], u32::MAX));
        assert!(!spans_discontinuity([0x000F_FFFF; 3], u32::MAX));
    }

    #[test]
    fn triangle_counts_follow_the_candidates() {
        let mut c = FrameCounts {
            coarse_candidates: 100,
            seam_candidates: 20,
            ..FrameCounts::default()
        };
        c.record_triangles(90, 105, 5);
        assert_eq!(c.triangles_seam, 15);
        assert_eq!(c.triangles(), 105);
        assert_eq!(c.triangles_dropped_missing_vertex, 10);
        // Impossible device counts wrap instead of panicking.
        c.record_triangles(200, 10, 0);
        assert_ne!(c.triangles_seam, 0);
    }
}
