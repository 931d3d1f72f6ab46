//! The synthetic-sphere pipeline shared by the `oramg sphere` command, the
//! tests and the benches: rig → plan → sphere frame → mesh → statistics,
//! with the time of every stage.

use oramg_cuda::GpuMemory;
use std::io::Write as _;
use std::time::Instant;

use oramg_core::rig::ValidRig;
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_core::{ExecuteError, PlanError, RigError};
use oramg_cpu_ref::{Executor, FrameCounts, OwnedPlan};

use crate::mesh::{mesh_stats_by_kind, MeshError, MeshStats};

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
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The rig was rejected.
    #[error("invalid rig: {0}")]
    Rig(RigError),
    /// The plan buffers were rejected or the seams could not be built.
    #[error(transparent)]
    Plan(PlanError),
    /// The synthetic scene could not be generated.
    #[error(transparent)]
    Sphere(ExecuteError),
    /// The frame was rejected.
    #[error(transparent)]
    Execute(ExecuteError),
    /// The mesh is inconsistent (a bug if it happens).
    #[error(transparent)]
    Mesh(MeshError),
    /// The requested backend failed or is not built in.
    #[error("{0}")]
    Backend(String),
}

/// Which backend meshes a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The scalar CPU reference.
    Cpu,
    /// The CUDA backend; an error if it is not available.
    Cuda,
    /// CUDA if available, else the CPU (and a note on stderr saying so).
    Auto,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cpu" => Ok(Backend::Cpu),
            "cuda" => Ok(Backend::Cuda),
            "auto" => Ok(Backend::Auto),
            other => Err(format!("backend must be cpu, cuda or auto, not '{other}'")),
        }
    }
}

/// A backend and, for CUDA, where its frames live.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Engine {
    /// Which backend meshes the frame.
    pub backend: Backend,
    /// The GPU's frame memory (ignored by the CPU backend).
    pub gpu_memory: GpuMemory,
}

impl From<Backend> for Engine {
    /// `backend` with the GPU memory chosen automatically.
    fn from(backend: Backend) -> Self {
        Engine {
            backend,
            gpu_memory: GpuMemory::Auto,
        }
    }
}

/// A frame's mesh, whichever backend made it.
#[derive(Clone, Debug, Default)]
pub struct FrameMesh {
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    vertex_of_point: Vec<u32>,
}

impl FrameMesh {
    /// Vertices, in point-id order.
    pub fn vertices(&self) -> &[[f32; 3]] {
        &self.vertices
    }
    /// Triangles (coarse first, then seams).
    pub fn triangles_out(&self) -> &[[u32; 3]] {
        &self.triangles
    }
    /// The vertex index of every point (`NO_VERTEX` for none).
    pub fn vertex_of_point(&self) -> &[u32] {
        &self.vertex_of_point
    }
}

/// Result of meshing one frame.
#[derive(Debug)]
pub struct MeshRun {
    /// The compiled plan.
    pub plan: OwnedPlan,
    /// The mesh.
    pub executor: FrameMesh,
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
    /// The backend that made the mesh: `"cpu"` or `"cuda"`.
    pub backend: &'static str,
}

fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Meshes the synthetic sphere of `radius_mm` scanned by `rig` on the CPU.
pub fn run_sphere(rig: &ValidRig, radius_mm: f64) -> Result<MeshRun, PipelineError> {
    run_sphere_on(rig, radius_mm, Backend::Cpu)
}

/// Meshes the synthetic sphere on `engine` (a [`Backend`] or an [`Engine`]).
pub fn run_sphere_on(
    rig: &ValidRig,
    radius_mm: f64,
    engine: impl Into<Engine>,
) -> Result<MeshRun, PipelineError> {
    let t = Instant::now();
    let plan = OwnedPlan::build(rig).map_err(PipelineError::Plan)?;
    let plan_ms = ms(t);

    let t = Instant::now();
    let mut ranges = vec![0u32; plan.header().shape().points() as usize];
    synthetic_sphere_ranges(rig, radius_mm, &mut ranges).map_err(PipelineError::Sphere)?;
    let sphere_ms = ms(t);
    let mut run = run_frame(plan, &ranges, engine)?;
    run.times.plan_ms = plan_ms;
    run.times.sphere_ms = sphere_ms;
    Ok(run)
}

/// Builds the plan of `rig` and meshes one frame of `ranges` on the CPU.
pub fn run_rig(rig: &ValidRig, ranges: &[u32]) -> Result<MeshRun, PipelineError> {
    run_rig_on(rig, ranges, Backend::Cpu)
}

/// Builds the plan of `rig` and meshes one frame of `ranges` on `engine`
/// (a [`Backend`] or an [`Engine`]).
pub fn run_rig_on(
    rig: &ValidRig,
    ranges: &[u32],
    engine: impl Into<Engine>,
) -> Result<MeshRun, PipelineError> {
    let t = Instant::now();
    let plan = OwnedPlan::build(rig).map_err(PipelineError::Plan)?;
    let plan_ms = ms(t);
    let mut run = run_frame(plan, ranges, engine)?;
    run.times.plan_ms = plan_ms;
    Ok(run)
}

fn cpu_frame(
    plan: &OwnedPlan,
    ranges: &[u32],
    times: &mut StageTimes,
) -> Result<(FrameMesh, FrameCounts), PipelineError> {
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
    Ok((
        FrameMesh {
            vertices: executor.vertices().to_vec(),
            triangles: executor.triangles_out().to_vec(),
            vertex_of_point: executor.vertex_of_point().to_vec(),
        },
        counts,
    ))
}

#[cfg(feature = "cuda")]
fn gpu_frame(
    plan: &OwnedPlan,
    ranges: &[u32],
    memory: GpuMemory,
    times: &mut StageTimes,
) -> Result<(FrameMesh, FrameCounts), String> {
    let view = plan.view();
    let h = plan.header();
    let mut gpu =
        oramg_cuda::CudaExecutor::with_memory(&view, memory).map_err(|e| e.to_string())?;
    let g = gpu.execute(ranges).map_err(|e| e.to_string())?;
    times.points_ms = f64::from(g.times.xyz_ms);
    times.triangles_ms = f64::from(g.times.triangles_ms);
    // The point → vertex map as the kernels wrote it.
    let vertex_of_point = gpu.vertex_of_point().map_err(|e| e.to_string())?;
    let counts = g.frame_counts(h);
    Ok((
        FrameMesh {
            vertices: g.vertices,
            triangles: g.triangles,
            vertex_of_point,
        },
        counts,
    ))
}

#[cfg(not(feature = "cuda"))]
fn gpu_frame(
    _plan: &OwnedPlan,
    _ranges: &[u32],
    _memory: GpuMemory,
    _times: &mut StageTimes,
) -> Result<(FrameMesh, FrameCounts), String> {
    Err("this oramg was built without the CUDA backend (rebuild with --features cuda)".into())
}

/// Meshes one frame of `ranges` with a built plan on `engine` (a
/// [`Backend`] or an [`Engine`]).
pub fn run_frame(
    plan: OwnedPlan,
    ranges: &[u32],
    engine: impl Into<Engine>,
) -> Result<MeshRun, PipelineError> {
    let mut times = StageTimes::default();
    let Engine {
        backend,
        gpu_memory,
    } = engine.into();
    let (mesh, counts, used) = match backend {
        Backend::Cpu => {
            let (m, c) = cpu_frame(&plan, ranges, &mut times)?;
            (m, c, "cpu")
        }
        Backend::Cuda => {
            let (m, c) =
                gpu_frame(&plan, ranges, gpu_memory, &mut times).map_err(PipelineError::Backend)?;
            (m, c, "cuda")
        }
        Backend::Auto => match gpu_frame(&plan, ranges, gpu_memory, &mut times) {
            Ok((m, c)) => (m, c, "cuda"),
            Err(e) => {
                // A note only: a closed stderr is no reason to fail (or to
                // panic, as `eprintln!` would).
                let _ = writeln!(
                    std::io::stderr(),
                    "oramg: CUDA is not available ({e}); running on the CPU"
                );
                let (m, c) = cpu_frame(&plan, ranges, &mut times)?;
                (m, c, "cpu")
            }
        },
    };
    let t = Instant::now();
    let first_seam = counts.triangles_coarse as usize;
    let stats = mesh_stats_by_kind(mesh.vertices(), mesh.triangles_out(), |k| k >= first_seam)
        .map_err(PipelineError::Mesh)?;
    times.stats_ms = ms(t);
    let shape = plan.header().shape();
    let mut seams_by_donuts = [0usize; 3];
    for tri in plan.view().seam_triangles {
        let [a, b, c] = tri.map(|v| shape.donut_of(v));
        let distinct = 1 + usize::from(b != a) + usize::from(c != a && c != b);
        seams_by_donuts[distinct - 1] += 1;
    }
    Ok(MeshRun {
        plan,
        executor: mesh,
        counts,
        stats,
        times,
        seams_by_donuts,
        backend: used,
    })
}
