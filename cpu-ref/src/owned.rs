//! The owning side of the CPU reference (feature `alloc`): a plan whose
//! tables, and an executor whose output buffers, live in `Vec`s allocated
//! once.

use alloc::vec;
use alloc::vec::Vec;

use oramg_core::cdt::CdtTriangle;
use oramg_core::error::{ExecuteError, PlanError};
use oramg_core::fine::{build_seams, SeamSizes, SeamStorage};
use oramg_core::plan::{build_plan, PlanHeader, PlanRef, PlanSizes, PlanStorage, NO_VERTEX};
use oramg_core::rig::ValidRig;

use crate::{execute_points, execute_triangles, FrameBuffers, FrameCounts, FrameSizes};

/// A plan whose tables live in `Vec`s.
#[derive(Clone, Debug)]
pub struct OwnedPlan {
    header: PlanHeader,
    direction: Vec<[f32; 3]>,
    origin: Vec<[f32; 3]>,
    keep: Vec<u8>,
    cell_triangles: Vec<u8>,
    seam_triangles: Vec<[u32; 3]>,
}

impl OwnedPlan {
    /// Allocates the tables [`PlanSizes::for_rig`] asks for and builds the
    /// plan: coarse stage, then the fine mesh with the scratch
    /// [`SeamSizes::for_header`] asks for (freed before returning).
    pub fn build(rig: &ValidRig) -> Result<Self, PlanError> {
        let sizes = PlanSizes::for_rig(rig);
        let mut direction = vec![[0.0f32; 3]; sizes.points];
        let mut origin = vec![[0.0f32; 3]; sizes.points];
        let mut keep = vec![0u8; sizes.points];
        let mut cell_triangles = vec![0u8; sizes.cells];
        let mut header = build_plan(
            rig,
            PlanStorage {
                direction: &mut direction,
                origin: &mut origin,
                keep: &mut keep,
                cell_triangles: &mut cell_triangles,
            },
        )?;
        let seam_sizes = SeamSizes::for_header(&header);
        let mut seam_triangles = vec![[0u32; 3]; seam_sizes.seam_triangles];
        build_seams(
            rig,
            &mut header,
            &direction,
            &origin,
            &mut keep,
            &cell_triangles,
            SeamStorage {
                gap_ids: &mut vec![0; seam_sizes.gap_points],
                cap_ids: &mut vec![0; seam_sizes.gap_points],
                gap_local: &mut vec![0; seam_sizes.gap_points],
                order: &mut vec![0u64; seam_sizes.gap_points],
                edges: &mut vec![[0; 2]; seam_sizes.boundary_edges],
                chart: &mut vec![[0; 2]; seam_sizes.chart_points],
                triangles: &mut vec![CdtTriangle::default(); seam_sizes.cdt_triangles],
                vertex_triangle: &mut vec![0; seam_sizes.chart_points],
                stack: &mut vec![0; seam_sizes.stack],
                seams: &mut seam_triangles,
            },
        )?;
        seam_triangles.truncate(header.seam_candidates() as usize);
        Ok(OwnedPlan {
            header,
            direction,
            origin,
            keep,
            cell_triangles,
            seam_triangles,
        })
    }

    /// The plan's header.
    pub fn header(&self) -> &PlanHeader {
        &self.header
    }

    /// A borrowed view for execution.
    pub fn view(&self) -> PlanRef<'_> {
        PlanRef {
            header: &self.header,
            direction: &self.direction,
            origin: &self.origin,
            keep: &self.keep,
            cell_triangles: &self.cell_triangles,
            seam_triangles: &self.seam_triangles,
        }
    }
}

/// Output buffers sized once for a plan; executing frames into them
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct Executor {
    vertex_of_point: Vec<u32>,
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    counts: FrameCounts,
}

impl Executor {
    /// Buffers for the largest frame `plan` can give.
    pub fn new(plan: &PlanHeader) -> Self {
        let sizes = FrameSizes::for_plan(plan);
        Executor {
            vertex_of_point: vec![NO_VERTEX; sizes.points],
            vertices: vec![[0.0; 3]; sizes.vertices],
            triangles: vec![[0; 3]; sizes.triangles],
            counts: FrameCounts::default(),
        }
    }

    fn buffers(&mut self) -> FrameBuffers<'_> {
        FrameBuffers {
            vertex_of_point: &mut self.vertex_of_point,
            vertices: &mut self.vertices,
            triangles: &mut self.triangles,
        }
    }

    /// Runs stage 1 only (see [`execute_points`]).
    pub fn points(
        &mut self,
        plan: &PlanRef<'_>,
        ranges: &[u32],
    ) -> Result<FrameCounts, ExecuteError> {
        let counts = execute_points(plan, ranges, &mut self.buffers())?;
        self.counts = counts;
        Ok(counts)
    }

    /// Runs stage 2 after [`Executor::points`] on the same ranges (see
    /// [`execute_triangles`]).
    pub fn triangles(
        &mut self,
        plan: &PlanRef<'_>,
        ranges: &[u32],
    ) -> Result<FrameCounts, ExecuteError> {
        let mut counts = self.counts;
        execute_triangles(plan, ranges, &mut self.buffers(), &mut counts)?;
        self.counts = counts;
        Ok(counts)
    }

    /// Executes a whole frame.
    pub fn execute(
        &mut self,
        plan: &PlanRef<'_>,
        ranges: &[u32],
    ) -> Result<FrameCounts, ExecuteError> {
        self.points(plan, ranges)?;
        self.triangles(plan, ranges)
    }

    /// Vertices of the last frame.
    pub fn vertices(&self) -> &[[f32; 3]] {
        &self.vertices[..self.counts.vertices as usize]
    }

    /// Triangles of the last frame.
    pub fn triangles_out(&self) -> &[[u32; 3]] {
        &self.triangles[..self.counts.triangles() as usize]
    }

    /// The last frame's vertex index of every point ([`NO_VERTEX`] for none).
    pub fn vertex_of_point(&self) -> &[u32] {
        &self.vertex_of_point
    }

    /// Counts of the last frame.
    pub fn counts(&self) -> FrameCounts {
        self.counts
    }
}
