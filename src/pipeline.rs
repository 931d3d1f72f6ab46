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
    #[error(transparent)]
    Backend(BackendError),
    /// Simulated packets could not be assembled (a bug if it happens).
    #[error("demo packets: {0}")]
    Packets(oramg_core::packet::AssemblerError),
}

/// Why the chosen backend could not mesh a frame.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackendError {
    /// CUDA was asked for in a build without it.
    #[error("this oramg was built without the CUDA backend (rebuild with --features cuda)")]
    CudaNotBuilt,
    /// The CUDA backend failed (no GPU, a driver error, a fault).
    #[cfg(feature = "cuda")]
    #[error("{0}")]
    Cuda(oramg_cuda::CudaError),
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

/// One meshed frame, borrowed from the [`Mesher`] that made it (valid
/// until its next frame).
#[derive(Clone, Copy, Debug)]
pub struct MeshedFrame<'a> {
    /// Vertices, in point-id order.
    pub vertices: &'a [[f32; 3]],
    /// Triangles (coarse first, then seams).
    pub triangles: &'a [[u32; 3]],
    /// The vertex index of every point (`NO_VERTEX` for none).
    pub vertex_of_point: &'a [u32],
    /// Per-stage counts.
    pub counts: FrameCounts,
    /// Stage 1 (ranges → vertices), ms.
    pub points_ms: f64,
    /// Stage 2 (candidates → triangles), ms.
    pub triangles_ms: f64,
}

/// What meshes frames of one plan: the CPU reference or CUDA, each with
/// its buffers (and, for CUDA, the uploaded plan) made once and reused by
/// every frame.
enum FrameExecutor {
    Cpu(Executor),
    #[cfg(feature = "cuda")]
    Cuda {
        gpu: Box<oramg_cuda::CudaExecutor>,
        /// The point → vertex map, downloaded after every frame.
        vertex_of_point: Vec<u32>,
    },
}

/// A plan and the executor that meshes its frames, made once (for CUDA:
/// the context, the uploaded plan and the frame buffers) and used for
/// every frame of that rig: `oramg live` keeps one for as long as the rig
/// does not change. Meshing computes no statistics
/// ([`crate::mesh::mesh_stats_by_kind`] is there when they are wanted).
pub struct Mesher {
    plan: OwnedPlan,
    executor: FrameExecutor,
}

impl std::fmt::Debug for Mesher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mesher")
            .field("backend", &self.backend())
            .finish_non_exhaustive()
    }
}

impl Mesher {
    /// The executor of `engine` for `plan`. [`Backend::Auto`] takes CUDA
    /// where it can be set up and says on stderr when it falls back to
    /// the CPU.
    pub fn new(plan: OwnedPlan, engine: impl Into<Engine>) -> Result<Self, PipelineError> {
        let Engine {
            backend,
            gpu_memory,
        } = engine.into();
        let executor = match backend {
            Backend::Cpu => FrameExecutor::Cpu(Executor::new(plan.header())),
            Backend::Cuda => gpu_executor(&plan, gpu_memory).map_err(PipelineError::Backend)?,
            Backend::Auto => match gpu_executor(&plan, gpu_memory) {
                Ok(e) => e,
                Err(e) => {
                    // A note only: a closed stderr is no reason to fail (or
                    // to panic, as `eprintln!` would).
                    let _ = writeln!(
                        std::io::stderr(),
                        "oramg: CUDA is not available ({e}); running on the CPU"
                    );
                    FrameExecutor::Cpu(Executor::new(plan.header()))
                }
            },
        };
        Ok(Mesher { plan, executor })
    }

    /// The plan.
    pub fn plan(&self) -> &OwnedPlan {
        &self.plan
    }

    /// Gives the plan back (to build another executor for it).
    pub fn into_plan(self) -> OwnedPlan {
        self.plan
    }

    /// The backend that meshes: `"cpu"` or `"cuda"`.
    pub fn backend(&self) -> &'static str {
        match self.executor {
            FrameExecutor::Cpu(_) => "cpu",
            #[cfg(feature = "cuda")]
            FrameExecutor::Cuda { .. } => "cuda",
        }
    }

    /// Meshes one frame of `ranges` (`[donut][column][beam]`, mm).
    pub fn mesh(&mut self, ranges: &[u32]) -> Result<MeshedFrame<'_>, PipelineError> {
        match &mut self.executor {
            FrameExecutor::Cpu(executor) => {
                let view = self.plan.view();
                let t = Instant::now();
                executor
                    .points(&view, ranges)
                    .map_err(PipelineError::Execute)?;
                let points_ms = ms(t);
                let t = Instant::now();
                let counts = executor
                    .triangles(&view, ranges)
                    .map_err(PipelineError::Execute)?;
                let triangles_ms = ms(t);
                Ok(MeshedFrame {
                    vertices: executor.vertices(),
                    triangles: executor.triangles_out(),
                    vertex_of_point: executor.vertex_of_point(),
                    counts,
                    points_ms,
                    triangles_ms,
                })
            }
            #[cfg(feature = "cuda")]
            FrameExecutor::Cuda {
                gpu,
                vertex_of_point,
            } => {
                let cuda = |e| PipelineError::Backend(BackendError::Cuda(e));
                let (counts, points_ms, triangles_ms) = {
                    let g = gpu.execute_ref(ranges).map_err(cuda)?;
                    (
                        g.counts.frame_counts(
                            self.plan.header(),
                            g.vertices.len() as u32,
                            g.triangles.len() as u32,
                        ),
                        f64::from(g.times.xyz_ms),
                        f64::from(g.times.triangles_ms),
                    )
                };
                gpu.vertex_of_point_into(vertex_of_point).map_err(cuda)?;
                let (vertices, triangles) = gpu.last_mesh();
                Ok(MeshedFrame {
                    vertices,
                    triangles,
                    vertex_of_point,
                    counts,
                    points_ms,
                    triangles_ms,
                })
            }
        }
    }
}

#[cfg(feature = "cuda")]
fn gpu_executor(plan: &OwnedPlan, memory: GpuMemory) -> Result<FrameExecutor, BackendError> {
    let gpu =
        oramg_cuda::CudaExecutor::with_memory(&plan.view(), memory).map_err(BackendError::Cuda)?;
    Ok(FrameExecutor::Cuda {
        gpu: Box::new(gpu),
        vertex_of_point: Vec::new(),
    })
}

#[cfg(not(feature = "cuda"))]
fn gpu_executor(_plan: &OwnedPlan, _memory: GpuMemory) -> Result<FrameExecutor, BackendError> {
    Err(BackendError::CudaNotBuilt)
}

/// Meshes one frame of `ranges` with a built plan on `engine` (a
/// [`Backend`] or an [`Engine`]).
pub fn run_frame(
    plan: OwnedPlan,
    ranges: &[u32],
    engine: impl Into<Engine>,
) -> Result<MeshRun, PipelineError> {
    let mut times = StageTimes::default();
    let mut mesher = Mesher::new(plan, engine)?;
    let used = mesher.backend();
    let (mesh, counts) = {
        let f = mesher.mesh(ranges)?;
        times.points_ms = f.points_ms;
        times.triangles_ms = f.triangles_ms;
        (
            FrameMesh {
                vertices: f.vertices.to_vec(),
                triangles: f.triangles.to_vec(),
                vertex_of_point: f.vertex_of_point.to_vec(),
            },
            f.counts,
        )
    };
    let plan = mesher.into_plan();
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
