//! The synthetic-sphere pipeline shared by the `oramg sphere` command, the
//! tests and the benches: rig → plan → sphere frame → mesh → statistics,
//! with the time of every stage.

use std::time::Instant;

use oramg_core::rig::Rig;
use oramg_core::sphere::{synthetic_sphere_ranges, SphereError};
use oramg_core::{ExecuteError, PlanError};
use oramg_cpu_ref::{Executor, FrameCounts, OwnedPlan};

use crate::mesh::{mesh_stats, MeshError, MeshStats};

/// Milliseconds spent in each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Plan compilation (directions, keep mask, candidates).
    pub plan_ms: f64,
    /// Synthetic sphere generation (Algorithm 1).
    pub sphere_ms: f64,
    /// Frame stage 1: ranges → vertices.
    pub points_ms: f64,
    /// Frame stage 2: candidates → triangles.
    pub triangles_ms: f64,
    /// Mesh statistics.
    pub stats_ms: f64,
}

/// Why a pipeline run failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum PipelineError {
    /// The rig or plan buffers were rejected.
    Plan(PlanError),
    /// The synthetic scene could not be generated.
    Sphere(SphereError),
    /// The frame was rejected.
    Execute(ExecuteError),
    /// The mesh is inconsistent (a bug if it happens).
    Mesh(MeshError),
}

impl std::fmt::Display for PipelineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PipelineError::Plan(e) => e.fmt(f),
            PipelineError::Sphere(e) => e.fmt(f),
            PipelineError::Execute(e) => e.fmt(f),
            PipelineError::Mesh(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PipelineError {}

/// Result of meshing one frame.
#[derive(Debug)]
pub struct MeshRun {
    /// The compiled plan.
    pub plan: OwnedPlan,
    /// The executor holding the mesh.
    pub executor: Executor,
    /// Per-stage counts of the frame.
    pub counts: FrameCounts,
    /// Statistics of the mesh.
    pub stats: MeshStats,
    /// Per-stage times.
    pub times: StageTimes,
    /// Seam candidates of the plan by the number of distinct donuts among
    /// their corners: `[1, 2, 3]` (thesis terms: two-donut fills and
    /// tripivots have 2, three-donut fills 3).
    pub seams_by_donuts: [usize; 3],
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Meshes the synthetic sphere of `radius_mm` scanned by `rig`.
pub fn run_sphere(rig: &Rig, radius_mm: f64) -> Result<MeshRun, PipelineError> {
    let t = Instant::now();
    let plan = OwnedPlan::build(rig).map_err(PipelineError::Plan)?;
    let plan_ms = ms(t);

    let t = Instant::now();
    let mut ranges = vec![0u32; plan.header().shape().points() as usize];
    synthetic_sphere_ranges(rig, radius_mm, &mut ranges).map_err(PipelineError::Sphere)?;
    let sphere_ms = ms(t);
    let mut run = run_frame(plan, &ranges)?;
    run.times.plan_ms = plan_ms;
    run.times.sphere_ms = sphere_ms;
    Ok(run)
}

/// Builds the plan of `rig` and meshes one frame of `ranges` with it.
pub fn run_rig(rig: &Rig, ranges: &[u32]) -> Result<MeshRun, PipelineError> {
    let t = Instant::now();
    let plan = OwnedPlan::build(rig).map_err(PipelineError::Plan)?;
    let plan_ms = ms(t);
    let mut run = run_frame(plan, ranges)?;
    run.times.plan_ms = plan_ms;
    Ok(run)
}

/// Meshes one frame of `ranges` with a built plan.
pub fn run_frame(plan: OwnedPlan, ranges: &[u32]) -> Result<MeshRun, PipelineError> {
    let mut times = StageTimes::default();
    let view = plan.view();
    let mut executor = Executor::new(plan.header());
    let t = Instant::now();
    executor
        .points(&view, ranges)
        .map_err(PipelineError::Execute)?;
    times.points_ms = ms(t);
    let t = Instant::now();
    let counts = executor
        .triangles(&view, ranges)
        .map_err(PipelineError::Execute)?;
    times.triangles_ms = ms(t);

    let t = Instant::now();
    let first_seam = counts.triangles_coarse as usize;
    let stats = mesh_stats(executor.vertices(), executor.triangles_out())
        .map_err(PipelineError::Mesh)?
        .with_kinds(executor.vertices(), executor.triangles_out(), |k| {
            k >= first_seam
        });
    times.stats_ms = ms(t);
    let shape = plan.header().shape();
    let mut seams_by_donuts = [0usize; 3];
    for tri in view.seam_triangles {
        let [a, b, c] = tri.map(|v| shape.donut_of(v));
        let distinct = 1 + usize::from(b != a) + usize::from(c != a && c != b);
        seams_by_donuts[distinct - 1] += 1;
    }
    Ok(MeshRun {
        plan,
        executor,
        counts,
        stats,
        times,
        seams_by_donuts,
    })
}
