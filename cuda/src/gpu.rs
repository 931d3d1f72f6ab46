//! The cust host side: device buffers sized once from the plan, one stream,
//! one fused kernel per whole frame (or two, points then triangles, where
//! the GPU cannot hold its persistent grid; two per donut when streaming),
//! CUDA events around every stage, and nothing allocated or cleared per
//! frame.

use std::fmt;

use cust::context::legacy::{Context, ContextFlags};
use cust::device::{Device, DeviceAttribute};
use cust::event::{Event, EventFlags};
use cust::memory::bytemuck::Zeroable;
use cust::memory::{
    AsyncCopyDestination, CopyDestination, DeviceBuffer, DeviceCopy, DevicePointer, LockedBuffer,
};
use cust::module::Module;
use cust::stream::{Stream, StreamFlags};
use cust::{launch, CudaFlags};

use oramg_core::frame::FrameCounts;
use oramg_core::rig::MAX_RANGE_MM;
use oramg_core::PlanRef;

use crate::kernel_args::{
    OramgFrameShape, OramgTile, ORAMG_BLOCK, ORAMG_STATE_DISCONTINUOUS, ORAMG_STATE_MISSING,
    ORAMG_STATE_OUT_OF_RANGE, ORAMG_STATE_STALLED, ORAMG_STATE_TOO_WIDE, ORAMG_STATE_TOTALS,
};
use crate::mapped::MappedBuffer;
use crate::tiles::Tiles;
use crate::GpuMemory;

// SAFETY: plain #[repr(C)] structs of u32s, valid for any bit pattern.
unsafe impl DeviceCopy for OramgFrameShape {}
// SAFETY: as above.
unsafe impl DeviceCopy for OramgTile {}
// SAFETY: all-zero u32s are a valid (empty) tile.
unsafe impl Zeroable for OramgTile {}

static PTX: &str = include_str!(concat!(env!("OUT_DIR"), "/oramg.ptx"));

/// Epochs are 30 bits wide in the tile status words.
const EPOCH_LIMIT: u32 = 1 << 30;

/// What went wrong on the GPU path.
#[derive(Debug)]
#[non_exhaustive]
pub enum CudaError {
    /// A CUDA driver call failed.
    Driver {
        /// What was being done.
        step: &'static str,
        /// The driver's error.
        error: cust::error::CudaError,
    },
    /// A CUDA driver call made directly (not through cust) failed.
    DriverCall {
        /// What was being done.
        step: &'static str,
        /// The driver's result code.
        result: cust::sys::cudaError_enum,
    },
    /// Mapped memory was asked for on a GPU that cannot map host memory.
    MappedUnsupported {
        /// The GPU's name.
        device: String,
    },
    /// A frame or donut of the wrong size.
    FrameLength {
        /// Ranges expected.
        needed: usize,
        /// Ranges given.
        got: usize,
    },
    /// A range wider than 20 bits (as the CPU reference reports it).
    RangeTooLarge {
        /// The first such point.
        point: u32,
        /// Its value.
        value: u32,
    },
    /// Donuts must be submitted in order 0, 1, …, one frame at a time.
    DonutOrder {
        /// The donut expected next.
        expected: u32,
        /// The donut given.
        got: u32,
    },
    /// A scan tile waited too long for its predecessor (a kernel fault that
    /// should never happen; the frame's output is not trustworthy).
    Stalled {
        /// Tiles that gave up.
        tiles: u32,
    },
    /// The frame was finished before all its donuts were submitted.
    FrameIncomplete {
        /// Donuts submitted.
        submitted: u32,
        /// Donuts of the plan.
        donuts: u32,
    },
}

impl fmt::Display for CudaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CudaError::Driver { step, error } => {
                // cust's Display asks the driver (cuGetErrorString) and fails
                // where the driver has no text (a stub libcuda, as on a
                // machine without the NVIDIA driver): fall back to the name.
                let mut text = String::new();
                if fmt::write(&mut text, format_args!("{error}")).is_err() {
                    text = format!("{error:?} (the driver gives no text for it)");
                }
                write!(f, "CUDA: {step}: {text}")
            }
            CudaError::DriverCall { step, result } => write!(f, "CUDA: {step}: {result:?}"),
            CudaError::MappedUnsupported { device } => write!(
                f,
                "CUDA: {device} cannot map host memory; use --gpu-memory device"
            ),
            CudaError::FrameLength { needed, got } => {
                write!(f, "CUDA: the frame needs {needed} ranges, got {got}")
            }
            CudaError::RangeTooLarge { point, value } => write!(
                f,
                "CUDA: range {value} of point {point} exceeds the 20-bit range field"
            ),
            CudaError::DonutOrder { expected, got } => {
                write!(f, "CUDA: donut {got} submitted, expected donut {expected}")
            }
            CudaError::Stalled { tiles } => write!(
                f,
                "CUDA: {tiles} scan tile(s) gave up waiting for their predecessor; \
                 the frame was dropped (please report this with the GPU model)"
            ),
            CudaError::FrameIncomplete { submitted, donuts } => write!(
                f,
                "CUDA: frame finished after {submitted} of {donuts} donuts"
            ),
        }
    }
}

impl std::error::Error for CudaError {}

pub(crate) trait Step<T> {
    fn at(self, step: &'static str) -> Result<T, CudaError>;
}

impl<T> Step<T> for cust::error::CudaResult<T> {
    fn at(self, step: &'static str) -> Result<T, CudaError> {
        self.map_err(|error| CudaError::Driver { step, error })
    }
}

/// Device times of one frame, ms (CUDA events).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeviceTimes {
    /// Ranges host → device (the whole frame; 0 when streamed by donut).
    pub upload_ms: f32,
    /// Point kernel: range tests, XYZ and vertex compaction (fused). With
    /// the one-launch frame kernel ([`DeviceTimes::one_launch`]) the whole
    /// resident frame, points and triangles.
    pub xyz_ms: f32,
    /// Triangle kernel: candidate validity and triangle compaction (fused);
    /// 0 with the one-launch frame kernel (its time is in `xyz_ms`).
    pub triangles_ms: f32,
    /// Counts, vertices and triangles device → host.
    pub download_ms: f32,
    /// Everything on the device, ranges resident → mesh resident.
    pub resident_ms: f32,
    /// Streamed frames: from the start of the last donut's upload to the
    /// mesh being complete on the device (0 for whole frames).
    pub last_donut_ms: f32,
    /// Whether the whole frame ran as one launch (the fused frame kernel)
    /// rather than a point launch and a triangle launch.
    pub one_launch: bool,
    /// Whether the mesh came down in one round trip: the counts and the
    /// mesh sized as the previous frame's, copied together; false when the
    /// frame's mesh was larger and the rest had to follow the counts.
    pub one_round_trip: bool,
}

/// Counts of one frame as the GPU produced them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuCounts {
    /// Kept points with range 0.
    pub points_missing: u32,
    /// Kept points outside the valid window.
    pub points_out_of_range: u32,
    /// Triangles dropped by the depth-discontinuity test.
    pub triangles_dropped_discontinuity: u32,
    /// Coarse triangles (they come first; the rest are seam triangles).
    pub triangles_coarse: u32,
}

impl GpuCounts {
    /// The frame's counts (as the CPU reference reports them) with these
    /// GPU counts and `vertices` and `triangles` emitted, for plan `h`
    /// (candidates are emitted, or dropped for a missing vertex or a
    /// discontinuity; see [`FrameCounts::record_triangles`]).
    pub fn frame_counts(
        &self,
        h: &oramg_core::PlanHeader,
        vertices: u32,
        triangles: u32,
    ) -> FrameCounts {
        let mut counts = FrameCounts::for_plan(h);
        counts.points_missing = self.points_missing;
        counts.points_out_of_range = self.points_out_of_range;
        counts.vertices = vertices;
        counts.record_triangles(
            self.triangles_coarse,
            triangles,
            self.triangles_dropped_discontinuity,
        );
        counts
    }
}

/// Copy bandwidths measured on the executor's GPU, GB/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CopyBandwidth {
    /// Pinned host memory → device.
    pub host_to_device_gbps: f64,
    /// Device → pinned host memory.
    pub device_to_host_gbps: f64,
    /// Device → device, bytes read plus bytes written.
    pub device_to_device_gbps: f64,
}

impl CopyBandwidth {
    /// The copy floor of a frame, ms: `bytes_in` up and `bytes_out` down
    /// at the measured bandwidths, nothing overlapped, no latency.
    pub fn floor_ms(&self, bytes_in: usize, bytes_out: usize) -> f64 {
        let at = |bytes: usize, gbps: f64| bytes as f64 / 1e6 / gbps.max(1e-9);
        at(bytes_in, self.host_to_device_gbps) + at(bytes_out, self.device_to_host_gbps)
    }
}

/// What the GPU reports of itself (for the benchmark's estimates).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeviceFigures {
    /// Streaming multiprocessors.
    pub multiprocessors: u32,
    /// Peak SM clock, kHz.
    pub clock_khz: u32,
    /// Compute capability, major and minor.
    pub compute_capability: (u32, u32),
}

/// A meshed frame, borrowed from the executor's pinned host buffers (no
/// allocation); valid until the next frame.
#[derive(Clone, Copy, Debug)]
pub struct GpuFrameRef<'a> {
    /// Vertices, as the CPU reference lays them out.
    pub vertices: &'a [[f32; 3]],
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
    /// Counts.
    pub counts: GpuCounts,
    /// Device times.
    pub times: DeviceTimes,
}

/// A meshed frame as the GPU produced it, owned.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GpuFrame {
    /// Vertices, as the CPU reference lays them out.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Kept points with range 0.
    pub points_missing: u32,
    /// Kept points outside the valid window.
    pub points_out_of_range: u32,
    /// Triangles dropped by the depth-discontinuity test.
    pub triangles_dropped_discontinuity: u32,
    /// Coarse triangles (they come first; the rest are seam triangles).
    pub triangles_coarse: u32,
    /// Device times.
    pub times: DeviceTimes,
}

impl GpuFrame {
    /// The CPU reference's counts of this frame (see
    /// [`GpuCounts::frame_counts`]).
    pub fn frame_counts(&self, h: &oramg_core::PlanHeader) -> FrameCounts {
        GpuCounts {
            points_missing: self.points_missing,
            points_out_of_range: self.points_out_of_range,
            triangles_dropped_discontinuity: self.triangles_dropped_discontinuity,
            triangles_coarse: self.triangles_coarse,
        }
        .frame_counts(h, self.vertices.len() as u32, self.triangles.len() as u32)
    }
}

impl GpuFrameRef<'_> {
    /// An owned copy.
    pub fn to_owned_frame(&self) -> GpuFrame {
        GpuFrame {
            vertices: self.vertices.to_vec(),
            triangles: self.triangles.to_vec(),
            points_missing: self.counts.points_missing,
            points_out_of_range: self.counts.points_out_of_range,
            triangles_dropped_discontinuity: self.counts.triangles_dropped_discontinuity,
            triangles_coarse: self.counts.triangles_coarse,
            times: self.times,
        }
    }
}

/// Counts bytes as buffers are allocated.
struct Allocator(usize);

impl Allocator {
    fn zeroed<T: DeviceCopy + Zeroable>(
        &mut self,
        n: usize,
        what: &'static str,
    ) -> Result<DeviceBuffer<T>, CudaError> {
        let n = n.max(1);
        self.0 += n * std::mem::size_of::<T>();
        DeviceBuffer::zeroed(n).at(what)
    }

    fn upload<T: DeviceCopy + Zeroable>(
        &mut self,
        data: &[T],
        what: &'static str,
    ) -> Result<DeviceBuffer<T>, CudaError> {
        if data.is_empty() {
            return self.zeroed(1, what);
        }
        self.0 += std::mem::size_of_val(data);
        DeviceBuffer::from_slice(data).at(what)
    }
}

/// The frame's inputs and outputs on the host side, and where the kernels
/// find them.
enum FrameIo {
    /// Device buffers, with pinned host buffers to copy through.
    Device {
        ranges: DeviceBuffer<u32>,
        vertices: DeviceBuffer<[f32; 3]>,
        triangles: DeviceBuffer<[u32; 3]>,
        host_ranges: LockedBuffer<u32>,
        host_vertices: LockedBuffer<[f32; 3]>,
        host_triangles: LockedBuffer<[u32; 3]>,
    },
    /// Mapped host buffers the kernels read and write in place.
    Mapped {
        ranges: MappedBuffer<u32>,
        vertices: MappedBuffer<[f32; 3]>,
        triangles: MappedBuffer<[u32; 3]>,
    },
}

impl FrameIo {
    fn new(
        memory: GpuMemory,
        a: &mut Allocator,
        points: usize,
        kept: usize,
        max_triangles: usize,
    ) -> Result<Self, CudaError> {
        Ok(match memory {
            GpuMemory::Mapped => FrameIo::Mapped {
                ranges: MappedBuffer::zeroed(points, "mapping host ranges")?,
                vertices: MappedBuffer::zeroed(kept, "mapping host vertices")?,
                triangles: MappedBuffer::zeroed(max_triangles, "mapping host triangles")?,
            },
            _ => FrameIo::Device {
                ranges: a.zeroed(points, "allocating ranges")?,
                vertices: a.zeroed(kept, "allocating vertices")?,
                triangles: a.zeroed(max_triangles, "allocating triangles")?,
                host_ranges: LockedBuffer::new(&0u32, points.max(1)).at("pinning host ranges")?,
                host_vertices: LockedBuffer::new(&[0f32; 3], kept.max(1))
                    .at("pinning host vertices")?,
                host_triangles: LockedBuffer::new(&[0u32; 3], max_triangles.max(1))
                    .at("pinning host triangles")?,
            },
        })
    }

    /// The host's ranges (what the next frame's kernels read).
    fn host_ranges(&self) -> &[u32] {
        match self {
            FrameIo::Device { host_ranges, .. } => host_ranges,
            FrameIo::Mapped { ranges, .. } => ranges.as_slice(),
        }
    }

    fn host_ranges_mut(&mut self) -> &mut [u32] {
        match self {
            FrameIo::Device { host_ranges, .. } => host_ranges,
            FrameIo::Mapped { ranges, .. } => ranges.as_mut_slice(),
        }
    }

    fn host_mesh(&self, nv: usize, nt: usize) -> (&[[f32; 3]], &[[u32; 3]]) {
        match self {
            FrameIo::Device {
                host_vertices,
                host_triangles,
                ..
            } => (&host_vertices[..nv], &host_triangles[..nt]),
            FrameIo::Mapped {
                vertices,
                triangles,
                ..
            } => (&vertices.as_slice()[..nv], &triangles.as_slice()[..nt]),
        }
    }

    fn ranges_ptr(&self) -> DevicePointer<u32> {
        match self {
            FrameIo::Device { ranges, .. } => ranges.as_device_ptr(),
            FrameIo::Mapped { ranges, .. } => ranges.device_ptr(),
        }
    }

    fn vertices_ptr(&self) -> DevicePointer<[f32; 3]> {
        match self {
            FrameIo::Device { vertices, .. } => vertices.as_device_ptr(),
            FrameIo::Mapped { vertices, .. } => vertices.device_ptr(),
        }
    }

    fn triangles_ptr(&self) -> DevicePointer<[u32; 3]> {
        match self {
            FrameIo::Device { triangles, .. } => triangles.as_device_ptr(),
            FrameIo::Mapped { triangles, .. } => triangles.device_ptr(),
        }
    }

    /// Queues the upload of host ranges `[begin, end)` (nothing to do when
    /// mapped: the kernels read them where they are).
    fn upload(&mut self, begin: usize, end: usize, stream: &Stream) -> Result<(), CudaError> {
        if let FrameIo::Device {
            ranges,
            host_ranges,
            ..
        } = self
        {
            // SAFETY: pinned source, unchanged until the frame is finished
            // (the stream is synchronised then).
            unsafe {
                ranges
                    .index(begin..end)
                    .async_copy_from(&host_ranges[begin..end], stream)
                    .at("uploading ranges")?;
            }
        }
        Ok(())
    }

    /// Queues the download of the first `nv` vertices and `nt` triangles
    /// (nothing to do when mapped: the kernels wrote them to the host).
    fn download(&mut self, nv: usize, nt: usize, stream: &Stream) -> Result<(), CudaError> {
        self.download_range(0..nv, 0..nt, stream)
    }

    /// Queues the download of vertices `v` and triangles `t` (empty ranges
    /// copy nothing; nothing at all when mapped).
    fn download_range(
        &mut self,
        v: std::ops::Range<usize>,
        t: std::ops::Range<usize>,
        stream: &Stream,
    ) -> Result<(), CudaError> {
        if let FrameIo::Device {
            vertices,
            triangles,
            host_vertices,
            host_triangles,
            ..
        } = self
        {
            // SAFETY: pinned destinations, read after the stream's event
            // that follows these copies has completed.
            unsafe {
                if !v.is_empty() {
                    vertices
                        .index(v.clone())
                        .async_copy_to(&mut host_vertices[v], stream)
                        .at("downloading vertices")?;
                }
                if !t.is_empty() {
                    triangles
                        .index(t.clone())
                        .async_copy_to(&mut host_triangles[t], stream)
                        .at("downloading triangles")?;
                }
            }
        }
        Ok(())
    }
}

/// The events of a frame, created once.
struct Events {
    start: Event,
    uploaded: Event,
    points: Event,
    triangles: Event,
    downloaded: Event,
    last_start: Event,
}

/// Runs a plan's frames on the GPU. Device buffers are allocated once, in
/// [`CudaExecutor::new`]; a frame allocates nothing (see
/// [`CudaExecutor::execute_ref`] and the streaming calls
/// [`CudaExecutor::begin_frame`], [`CudaExecutor::submit_donut`],
/// [`CudaExecutor::finish_frame`]).
pub struct CudaExecutor {
    module: Module,
    stream: Stream,
    shape: OramgFrameShape,
    points_per_donut: u32,
    point_tiles: Tiles,
    slot_tiles: Tiles,
    kept_point: DeviceBuffer<u32>,
    direction: DeviceBuffer<[f32; 3]>,
    origin: DeviceBuffer<[f32; 3]>,
    cells: DeviceBuffer<u8>,
    unshift: DeviceBuffer<u32>,
    seams: DeviceBuffer<[u32; 3]>,
    point_tile_table: DeviceBuffer<OramgTile>,
    slot_tile_table: DeviceBuffer<OramgTile>,
    point_status: DeviceBuffer<u64>,
    slot_status: DeviceBuffer<u64>,
    state: DeviceBuffer<u32>,
    vertex_of_point: DeviceBuffer<u32>,
    io: FrameIo,
    memory: GpuMemory,
    integrated: bool,
    host_state: LockedBuffer<u32>,
    /// The state words before the totals (counters and the ticket
    /// dispensers) at the end of the last frame; the counters only grow.
    counters_before: [u32; ORAMG_STATE_TOTALS as usize],
    /// Vertices and triangles of the last frame downloaded.
    last_mesh_len: (usize, usize),
    /// Blocks of the fused frame kernel: as many as the GPU holds resident
    /// at once (its grid barrier needs them all running), at most the
    /// longer chain's tiles; 0 where it does not fit (two launches then).
    frame_blocks: u32,
    /// Whether whole frames use the fused frame kernel (see
    /// [`CudaExecutor::set_one_launch`]).
    one_launch: bool,
    /// Whether the mesh is copied down with the counts, sized as the last
    /// frame's (see [`CudaExecutor::set_one_round_trip`]).
    one_round_trip: bool,
    epoch: u32,
    /// Donuts submitted to the frame in flight; None when no frame is.
    submitted: Option<u32>,
    streamed: bool,
    events: Events,
    device_bytes: usize,
    device_name: String,
    figures: DeviceFigures,
    // Last: fields drop in order, and everything above lives in this context.
    _context: Context,
}

impl CudaExecutor {
    /// Creates a context on device 0 (the legacy way, which the Jetson
    /// Nano's old driver supports), loads the kernels and uploads the plan;
    /// frame memory as [`GpuMemory::Auto`] chooses.
    pub fn new(plan: &PlanRef<'_>) -> Result<Self, CudaError> {
        Self::with_memory(plan, GpuMemory::Auto)
    }

    /// [`CudaExecutor::new`] with the frame memory `memory` (see
    /// [`CudaExecutor::memory`] for what `Auto` became).
    pub fn with_memory(plan: &PlanRef<'_>, memory: GpuMemory) -> Result<Self, CudaError> {
        cust::init(CudaFlags::empty()).at("initialising the driver (no NVIDIA driver?)")?;
        let device = Device::get_device(0).at("finding a GPU (none?)")?;
        let device_name = device.name().unwrap_or_else(|_| "unknown GPU".into());
        let integrated = device
            .get_attribute(DeviceAttribute::Integrated)
            .at("asking whether the GPU is integrated")?
            != 0;
        let memory = memory.resolve(integrated);
        if memory == GpuMemory::Mapped
            && device
                .get_attribute(DeviceAttribute::CanMapHostMemory)
                .at("asking whether the GPU maps host memory")?
                == 0
        {
            return Err(CudaError::MappedUnsupported {
                device: device_name,
            });
        }
        // MAP_HOST: without unified addressing, host memory is mappable
        // only in a context created with it.
        let flags = match memory {
            GpuMemory::Mapped => ContextFlags::SCHED_AUTO | ContextFlags::MAP_HOST,
            _ => ContextFlags::SCHED_AUTO,
        };
        let context = Context::create_and_push(flags, device).at("creating a context")?;
        let module = Module::from_ptx(PTX, &[]).at("loading the PTX")?;
        let stream = Stream::new(StreamFlags::NON_BLOCKING, None).at("creating a stream")?;
        let h = plan.header;
        let grid = h.shape();
        let p = grid.points() as usize;
        let ppd = grid.points_per_donut();
        let donuts = grid.donuts();

        // Kept points only: their ids, directions and (if any) origins.
        let kept_point: Vec<u32> = (0..grid.points())
            .filter(|&id| plan.keep[id as usize] != 0)
            .collect();
        let direction: Vec<[f32; 3]> = kept_point
            .iter()
            .map(|&id| plan.direction[id as usize])
            .collect();
        let shape = crate::frame_shape(plan);
        let has_origins = shape.has_origins != 0;
        let origin: Vec<[f32; 3]> = if has_origins {
            kept_point
                .iter()
                .map(|&id| plan.origin[id as usize])
                .collect()
        } else {
            Vec::new()
        };

        // Point segments: each donut's kept points; slot segments: each
        // donut's coarse slots, then the seams.
        let mut kept_start = vec![0u32; donuts as usize + 1];
        for &id in &kept_point {
            kept_start[(id / ppd) as usize + 1] += 1;
        }
        for d in 0..donuts as usize {
            kept_start[d + 1] += kept_start[d];
        }
        let point_tiles = Tiles::new(
            (0..donuts as usize).map(|d| (kept_start[d], kept_start[d + 1])),
            0,
        );
        let slot_tiles = Tiles::new(
            (0..donuts)
                .map(|d| (2 * d * ppd, 2 * (d + 1) * ppd))
                .chain(std::iter::once((
                    2 * grid.points(),
                    2 * grid.points() + h.seam_candidates(),
                ))),
            donuts,
        );
        let mut unshift = h.column_unshift().to_vec();
        unshift.push(0); // the kernels read unshift[b + 1] only for b < beams - 1
        let state_words = ORAMG_STATE_TOTALS as usize + 2 * donuts as usize + 1;
        let kept = kept_point.len();
        let max_tri = h.max_triangles() as usize;

        let attribute = |a: DeviceAttribute| -> Result<u32, CudaError> {
            let v = device.get_attribute(a).at("asking for the GPU's figures")?;
            Ok(u32::try_from(v).unwrap_or(0))
        };
        let figures = DeviceFigures {
            multiprocessors: attribute(DeviceAttribute::MultiprocessorCount)?,
            clock_khz: attribute(DeviceAttribute::ClockRate)?,
            compute_capability: (
                attribute(DeviceAttribute::ComputeCapabilityMajor)?,
                attribute(DeviceAttribute::ComputeCapabilityMinor)?,
            ),
        };
        // The fused kernel's persistent grid: what the occupancy calculator
        // says stays resident, on every SM.
        let per_sm = module
            .get_function("oramg_frame")
            .at("finding the frame kernel")?
            .max_active_blocks_per_multiprocessor(ORAMG_BLOCK.into(), 0)
            .at("asking for the frame kernel's occupancy")?;
        let longest_chain = point_tiles.tiles.len().max(slot_tiles.tiles.len()) as u32;
        let frame_blocks = (per_sm * figures.multiprocessors).min(longest_chain);
        let mut a = Allocator(0);
        let mut vertex_of_point = a.zeroed::<u32>(p, "allocating the vertex map")?;
        // Removed points never get a vertex; the kernels never write them.
        vertex_of_point
            .set_32(crate::kernel_args::ORAMG_NO_VERTEX)
            .at("clearing the vertex map")?;
        let executor = CudaExecutor {
            shape,
            points_per_donut: ppd,
            kept_point: a.upload(&kept_point, "uploading kept points")?,
            direction: a.upload(&direction, "uploading directions")?,
            origin: a.upload(&origin, "uploading origins")?,
            cells: a.upload(plan.cell_triangles, "uploading cells")?,
            unshift: a.upload(&unshift, "uploading column shifts")?,
            seams: a.upload(plan.seam_triangles, "uploading seams")?,
            point_tile_table: a.upload(&point_tiles.tiles, "uploading tiles")?,
            slot_tile_table: a.upload(&slot_tiles.tiles, "uploading tiles")?,
            point_status: a.zeroed(point_tiles.tiles.len(), "allocating tile status")?,
            slot_status: a.zeroed(slot_tiles.tiles.len(), "allocating tile status")?,
            state: a.zeroed(state_words, "allocating state")?,
            vertex_of_point,
            io: FrameIo::new(memory, &mut a, p, kept, max_tri)?,
            memory,
            integrated,
            host_state: LockedBuffer::new(&0u32, state_words).at("pinning host state")?,
            point_tiles,
            slot_tiles,
            counters_before: [0; ORAMG_STATE_TOTALS as usize],
            last_mesh_len: (0, 0),
            frame_blocks,
            one_launch: frame_blocks > 0,
            one_round_trip: true,
            epoch: 0,
            submitted: None,
            streamed: false,
            events: Events {
                start: Event::new(EventFlags::DEFAULT).at("creating events")?,
                uploaded: Event::new(EventFlags::DEFAULT).at("creating events")?,
                points: Event::new(EventFlags::DEFAULT).at("creating events")?,
                triangles: Event::new(EventFlags::DEFAULT).at("creating events")?,
                downloaded: Event::new(EventFlags::DEFAULT).at("creating events")?,
                last_start: Event::new(EventFlags::DEFAULT).at("creating events")?,
            },
            device_bytes: a.0,
            module,
            stream,
            _context: context,
            device_name,
            figures,
        };
        Ok(executor)
    }

    /// The GPU's name.
    pub fn device_name(&self) -> &str {
        &self.device_name
    }

    /// The GPU's multiprocessors, clock and compute capability.
    pub fn device_figures(&self) -> DeviceFigures {
        self.figures
    }

    /// Where frames live: [`GpuMemory::Device`] or [`GpuMemory::Mapped`]
    /// (never `Auto`).
    pub fn memory(&self) -> GpuMemory {
        self.memory
    }

    /// Whether the GPU shares its memory with the CPU (a Jetson).
    pub fn integrated(&self) -> bool {
        self.integrated
    }

    /// Whether whole frames run as one launch of the fused frame kernel
    /// (the default where the GPU holds its persistent grid) or as a point
    /// launch and a triangle launch. The same bytes either way; `bench` and
    /// `verify` run both. Asking for one launch where the GPU cannot hold
    /// the grid keeps two. Returns what frames will use.
    pub fn set_one_launch(&mut self, one_launch: bool) -> bool {
        self.one_launch = one_launch && self.frame_blocks > 0;
        self.one_launch
    }

    /// Whether the mesh comes down with the counts, sized as the last
    /// frame's mesh (the default: one round trip when this frame's is no
    /// larger, a second copy of the rest when it is), or only after the
    /// counts are read (always two round trips; for the benchmark's
    /// before/after). The same bytes either way.
    #[doc(hidden)]
    pub fn set_one_round_trip(&mut self, one_round_trip: bool) {
        self.one_round_trip = one_round_trip;
    }

    /// Blocks of the fused frame kernel's persistent grid (0 where the GPU
    /// cannot hold it).
    pub fn frame_blocks(&self) -> u32 {
        self.frame_blocks
    }

    /// The host buffer of the next frame's ranges (`[donut][column][beam]`,
    /// mm): fill it (a packet assembler can write straight into it) and call
    /// [`CudaExecutor::execute_staged`]. Mapped, the kernels read it in
    /// place; else it is the pinned buffer the upload copies from.
    ///
    /// A streamed frame still in flight is waited for (and dropped by the
    /// next frame), so the kernels never read the buffer while it changes.
    pub fn staged_ranges_mut(&mut self) -> Result<&mut [u32], CudaError> {
        if self.submitted.is_some() {
            self.stream
                .synchronize()
                .at("waiting for the frame in flight")?;
        }
        let p = self.shape.points as usize;
        Ok(&mut self.io.host_ranges_mut()[..p])
    }

    /// Device memory held, bytes: plan tables and frame buffers (not the
    /// CUDA context and module themselves).
    pub fn device_bytes(&self) -> usize {
        self.device_bytes
    }

    /// Ranges per donut (what [`CudaExecutor::submit_donut`] takes).
    pub fn points_per_donut(&self) -> u32 {
        self.points_per_donut
    }

    /// Donuts per frame.
    pub fn donuts(&self) -> u32 {
        self.shape.donuts
    }

    /// Starts a frame (streaming). A frame left unfinished is waited for
    /// and dropped.
    pub fn begin_frame(&mut self) -> Result<(), CudaError> {
        if self.submitted.is_some() {
            // Its counts must not leak into this frame.
            self.read_state()?;
            self.counters_before = self.counters();
        }
        self.epoch += 1;
        if self.epoch >= EPOCH_LIMIT {
            self.point_status.set_8(0).at("clearing tile status")?;
            self.slot_status.set_8(0).at("clearing tile status")?;
            self.epoch = 1;
        }
        self.submitted = Some(0);
        self.streamed = true;
        Ok(())
    }

    /// Uploads donut `donut` (`[column][beam]` ranges, mm) of the frame in
    /// flight and queues its work: its vertices, its coarse triangles and,
    /// after the last donut, the seam triangles. Returns without waiting
    /// for the GPU. Donuts come in order 0, 1, ….
    pub fn submit_donut(&mut self, donut: u32, ranges: &[u32]) -> Result<(), CudaError> {
        let expected = self.submitted.unwrap_or(0);
        if self.submitted.is_none() || donut != expected || donut >= self.shape.donuts {
            return Err(CudaError::DonutOrder {
                expected,
                got: donut,
            });
        }
        let ppd = self.points_per_donut as usize;
        if ranges.len() != ppd {
            return Err(CudaError::FrameLength {
                needed: ppd,
                got: ranges.len(),
            });
        }
        let at = donut as usize * ppd;
        let last = donut + 1 == self.shape.donuts;
        if last {
            self.events
                .last_start
                .record(&self.stream)
                .at("recording an event")?;
        }
        self.io.host_ranges_mut()[at..at + ppd].copy_from_slice(ranges);
        self.io.upload(at, at + ppd, &self.stream)?;
        let d = donut as usize;
        self.launch_points(
            self.point_tiles.first[d],
            self.point_tiles.first[d + 1],
            (at as u32, (at + ppd) as u32),
        )?;
        let slot_end = if last {
            self.slot_tiles.first[d + 2]
        } else {
            self.slot_tiles.first[d + 1]
        };
        self.launch_triangles(self.slot_tiles.first[d], slot_end)?;
        if last {
            self.events
                .triangles
                .record(&self.stream)
                .at("recording an event")?;
        }
        self.submitted = Some(donut + 1);
        Ok(())
    }

    /// Waits for the frame in flight and downloads its mesh into the
    /// pinned host buffers.
    pub fn finish_frame(&mut self) -> Result<GpuFrameRef<'_>, CudaError> {
        let submitted = self.submitted.unwrap_or(0);
        if submitted != self.shape.donuts {
            return Err(CudaError::FrameIncomplete {
                submitted,
                donuts: self.shape.donuts,
            });
        }
        // The counts and a mesh the size of the last frame's come down
        // together: one round trip when this frame's is no larger.
        let (guess_nv, guess_nt) = if self.one_round_trip {
            self.last_mesh_len
        } else {
            (0, 0)
        };
        self.queue_state_copy()?;
        self.io.download(guess_nv, guess_nt, &self.stream)?;
        self.stream.synchronize().at("running the kernels")?;
        self.submitted = None;
        let now = self.counters();
        let before = std::mem::replace(&mut self.counters_before, now);
        let delta = |i: u32| now[i as usize].wrapping_sub(before[i as usize]);
        // A whole frame ran as the fused kernel (one_launch does not change
        // while a frame is in flight).
        let launched_one = self.one_launch && !self.streamed;
        if delta(ORAMG_STATE_STALLED) > 0 || delta(ORAMG_STATE_TOO_WIDE) > 0 {
            // The host buffers now hold part of this refused frame, not the
            // last frame's mesh.
            self.last_mesh_len = (0, 0);
        }
        if delta(ORAMG_STATE_STALLED) > 0 {
            if launched_one {
                // A persistent grid the GPU did not hold resident (another
                // client on the GPU?): later frames take two launches.
                self.one_launch = false;
            }
            return Err(CudaError::Stalled {
                tiles: delta(ORAMG_STATE_STALLED),
            });
        }
        if delta(ORAMG_STATE_TOO_WIDE) > 0 {
            let ranges = self.io.host_ranges();
            let p = ranges.iter().position(|&r| r > MAX_RANGE_MM).unwrap_or(0);
            return Err(CudaError::RangeTooLarge {
                point: p as u32,
                value: ranges[p],
            });
        }
        let donuts = self.shape.donuts as usize;
        let total = |segment: usize| self.host_state[ORAMG_STATE_TOTALS as usize + segment];
        let nv = total(donuts - 1) as usize;
        let coarse = total(2 * donuts - 1);
        let nt = total(2 * donuts) as usize;
        let stream = &self.stream;
        let one_round_trip = nv <= guess_nv && nt <= guess_nt;
        if !one_round_trip {
            self.io.download_range(guess_nv..nv, guess_nt..nt, stream)?;
        }
        let ev = &self.events;
        ev.downloaded.record(stream).at("recording an event")?;
        ev.downloaded.synchronize().at("downloading the mesh")?;
        let ms = |a: &Event, b: &Event| b.elapsed_time_f32(a).unwrap_or(0.0);
        let times = if self.streamed {
            DeviceTimes {
                download_ms: ms(&ev.triangles, &ev.downloaded),
                last_donut_ms: ms(&ev.last_start, &ev.triangles),
                one_round_trip,
                ..DeviceTimes::default()
            }
        } else {
            // One launch has no point event between the two halves.
            let split = if launched_one {
                &ev.triangles
            } else {
                &ev.points
            };
            DeviceTimes {
                upload_ms: ms(&ev.start, &ev.uploaded),
                xyz_ms: ms(&ev.uploaded, split),
                triangles_ms: ms(split, &ev.triangles),
                download_ms: ms(&ev.triangles, &ev.downloaded),
                resident_ms: ms(&ev.uploaded, &ev.triangles),
                last_donut_ms: 0.0,
                one_launch: launched_one,
                one_round_trip,
            }
        };
        self.last_mesh_len = (nv, nt);
        let (vertices, triangles) = self.io.host_mesh(nv, nt);
        Ok(GpuFrameRef {
            vertices,
            triangles,
            counts: GpuCounts {
                points_missing: delta(ORAMG_STATE_MISSING),
                points_out_of_range: delta(ORAMG_STATE_OUT_OF_RANGE),
                triangles_dropped_discontinuity: delta(ORAMG_STATE_DISCONTINUOUS),
                triangles_coarse: coarse,
            },
            times,
        })
    }

    /// Meshes one whole frame of `ranges` (`[donut][column][beam]`, mm):
    /// one upload, one launch (the fused frame kernel, or a point and a
    /// triangle launch where the GPU cannot hold its grid), one download.
    pub fn execute_ref(&mut self, ranges: &[u32]) -> Result<GpuFrameRef<'_>, CudaError> {
        let p = self.shape.points as usize;
        if ranges.len() != p {
            return Err(CudaError::FrameLength {
                needed: p,
                got: ranges.len(),
            });
        }
        self.staged_ranges_mut()?.copy_from_slice(ranges);
        self.execute_staged()
    }

    /// Meshes the frame whose ranges were written into
    /// [`CudaExecutor::staged_ranges_mut`] (no copy on the host; none at
    /// all when mapped).
    pub fn execute_staged(&mut self) -> Result<GpuFrameRef<'_>, CudaError> {
        self.begin_frame()?;
        self.streamed = false;
        self.events
            .start
            .record(&self.stream)
            .at("recording an event")?;
        self.io
            .upload(0, self.shape.points as usize, &self.stream)?;
        self.events
            .uploaded
            .record(&self.stream)
            .at("recording an event")?;
        self.launch_resident()?;
        self.submitted = Some(self.shape.donuts);
        self.finish_frame()
    }

    /// [`CudaExecutor::execute_ref`], copied out.
    pub fn execute(&mut self, ranges: &[u32]) -> Result<GpuFrame, CudaError> {
        self.execute_ref(ranges).map(|f| f.to_owned_frame())
    }

    /// Fault injection, for the tests of the stall path only: meshes
    /// `ranges` (a whole frame) with donut 0 never submitted, so the
    /// look-backs of donut 1 wait for tiles that do not publish in this
    /// frame — the fault [`CudaError::Stalled`] reports instead of hanging
    /// the GPU. Returns what [`CudaExecutor::finish_frame`] returns (it must
    /// be `Stalled`); the executor stays usable for the next frame.
    #[doc(hidden)]
    pub fn fault_test_frame_without_donut_zero(
        &mut self,
        ranges: &[u32],
    ) -> Result<GpuFrameRef<'_>, CudaError> {
        let ppd = self.points_per_donut as usize;
        let donuts = self.shape.donuts as usize;
        if donuts < 2 || ranges.len() != ppd * donuts {
            return Err(CudaError::FrameLength {
                needed: ppd * donuts.max(2),
                got: ranges.len(),
            });
        }
        self.begin_frame()?;
        self.submitted = Some(1);
        for (d, donut) in ranges.chunks_exact(ppd).enumerate().skip(1) {
            self.submit_donut(d as u32, donut)?;
        }
        self.finish_frame()
    }

    /// Waits until the GPU has done everything queued so far (a streaming
    /// caller's donuts arrive far apart; benchmarks use this to measure the
    /// last donut's latency alone).
    pub fn wait_idle(&self) -> Result<(), CudaError> {
        self.stream.synchronize().at("waiting for the GPU")
    }

    /// Measured copy bandwidths over `bytes`-sized copies, best of five.
    /// For the benchmark's bandwidth fractions and copy floors.
    pub fn copy_bandwidth(&self, bytes: usize) -> Result<CopyBandwidth, CudaError> {
        let n = (bytes / 4).max(1);
        let mut host = LockedBuffer::new(&0u32, n).at("pinning a bandwidth buffer")?;
        let mut a = DeviceBuffer::<u32>::zeroed(n).at("allocating a bandwidth buffer")?;
        let b = DeviceBuffer::<u32>::zeroed(n).at("allocating a bandwidth buffer")?;
        let (e0, e1) = (&self.events.start, &self.events.uploaded);
        let time = |copy: &mut dyn FnMut() -> Result<(), CudaError>| -> Result<f64, CudaError> {
            e0.record(&self.stream).at("recording an event")?;
            copy()?;
            e1.record(&self.stream).at("recording an event")?;
            e1.synchronize().at("timing a copy")?;
            Ok(f64::from(e1.elapsed_time_f32(e0).at("timing a copy")?))
        };
        let (mut h2d, mut d2h, mut d2d) = (f64::MAX, f64::MAX, f64::MAX);
        for _ in 0..5 {
            h2d = h2d.min(time(&mut || {
                // SAFETY: pinned source and a device buffer that outlive
                // the synchronisation in `time`.
                unsafe { a.async_copy_from(&*host, &self.stream) }.at("timing a copy")
            })?);
            d2h = d2h.min(time(&mut || {
                // SAFETY: as above, the other way.
                unsafe { b.async_copy_to(&mut *host, &self.stream) }.at("timing a copy")
            })?);
            d2d = d2d.min(time(&mut || {
                // SAFETY: two device buffers that outlive the synchronisation.
                unsafe { a.async_copy_from(&b, &self.stream) }.at("timing a copy")
            })?);
        }
        let gb = (4 * n) as f64 / 1e9;
        Ok(CopyBandwidth {
            host_to_device_gbps: gb / (h2d / 1e3),
            device_to_host_gbps: gb / (d2h / 1e3),
            device_to_device_gbps: 2.0 * gb / (d2d / 1e3),
        })
    }

    /// Bytes a frame's kernels must move at least (estimate for bandwidth
    /// fractions): every range read once for the width check, per kept
    /// point its id, range, direction (and origin) and map entry, the
    /// vertices written, the cell bits, the seam table, per emitted
    /// triangle three map entries and three ranges read and its corners
    /// written.
    pub fn frame_bytes(&self, vertices: usize, triangles: usize) -> usize {
        let s = self.shape;
        let (p, k) = (s.points as usize, s.kept as usize);
        let origin = if s.has_origins != 0 { 12 } else { 0 };
        4 * p
            + k * (4 + 4 + 12 + origin + 4)
            + 12 * vertices
            + p
            + 12 * s.seams as usize
            + triangles * (12 + 12 + 12)
    }

    /// The vertices and triangles of the last frame meshed (those its
    /// [`GpuFrameRef`] held), in host memory; empty before the first and
    /// after a frame refused with an error.
    pub fn last_mesh(&self) -> (&[[f32; 3]], &[[u32; 3]]) {
        let (nv, nt) = self.last_mesh_len;
        self.io.host_mesh(nv, nt)
    }

    /// The point → vertex map of the last frame, downloaded into `out`
    /// (resized to the plan's points; no allocation once it has them).
    pub fn vertex_of_point_into(&self, out: &mut Vec<u32>) -> Result<(), CudaError> {
        out.resize(self.shape.points as usize, 0);
        self.vertex_of_point
            .index(..out.len())
            .copy_to(&mut out[..])
            .at("downloading the vertex map")
    }

    /// The point → vertex map of the last frame, downloaded (for checks).
    pub fn vertex_of_point(&self) -> Result<Vec<u32>, CudaError> {
        let mut out = vec![0u32; self.shape.points as usize];
        self.vertex_of_point
            .index(..out.len())
            .copy_to(&mut out[..])
            .at("downloading the vertex map")?;
        Ok(out)
    }

    fn launch_resident(&mut self) -> Result<(), CudaError> {
        if self.one_launch {
            self.launch_frame()?;
            return self
                .events
                .triangles
                .record(&self.stream)
                .at("recording an event");
        }
        let points = (0, self.shape.points);
        self.launch_points(0, *self.point_tiles.first.last().unwrap_or(&0), points)?;
        self.events
            .points
            .record(&self.stream)
            .at("recording an event")?;
        self.launch_triangles(0, *self.slot_tiles.first.last().unwrap_or(&0))?;
        self.events
            .triangles
            .record(&self.stream)
            .at("recording an event")
    }

    fn launch_points(
        &self,
        first: u32,
        end: u32,
        (range_begin, range_end): (u32, u32),
    ) -> Result<(), CudaError> {
        let (module, stream, s) = (&self.module, &self.stream, self.shape);
        let blocks = end - first;
        // SAFETY: every buffer was sized from the plan for what the kernel
        // indexes: tiles [first, end) of the point tile table, kept-point
        // tables of `kept` entries, points, kept vertices, state words.
        unsafe {
            launch!(module.oramg_points<<<blocks, ORAMG_BLOCK, 0, stream>>>(
                self.io.ranges_ptr(), self.kept_point.as_device_ptr(),
                self.direction.as_device_ptr(), self.origin.as_device_ptr(),
                self.point_tile_table.as_device_ptr(), s, first, self.epoch,
                range_begin, range_end, self.point_status.as_device_ptr(),
                self.state.as_device_ptr(), self.vertex_of_point.as_device_ptr(),
                self.io.vertices_ptr()
            ))
            .at("launching the point kernel")
        }
    }

    fn launch_frame(&self) -> Result<(), CudaError> {
        let (module, stream, s) = (&self.module, &self.stream, self.shape);
        let point_tiles = self.point_tiles.tiles.len() as u32;
        let slot_tiles = self.slot_tiles.tiles.len() as u32;
        let blocks = self.frame_blocks;
        // SAFETY: the buffers of launch_points and launch_triangles, over
        // all their tiles; `blocks` never exceeds what the GPU holds
        // resident (the grid barrier's condition).
        unsafe {
            launch!(module.oramg_frame<<<blocks, ORAMG_BLOCK, 0, stream>>>(
                self.io.ranges_ptr(), self.kept_point.as_device_ptr(),
                self.direction.as_device_ptr(), self.origin.as_device_ptr(),
                self.point_tile_table.as_device_ptr(), self.cells.as_device_ptr(),
                self.unshift.as_device_ptr(), self.seams.as_device_ptr(),
                self.slot_tile_table.as_device_ptr(), s, point_tiles, slot_tiles, self.epoch,
                self.point_status.as_device_ptr(), self.slot_status.as_device_ptr(),
                self.state.as_device_ptr(), self.vertex_of_point.as_device_ptr(),
                self.io.vertices_ptr(), self.io.triangles_ptr()
            ))
            .at("launching the frame kernel")
        }
    }

    fn launch_triangles(&self, first: u32, end: u32) -> Result<(), CudaError> {
        let (module, stream, s) = (&self.module, &self.stream, self.shape);
        let blocks = end - first;
        // SAFETY: as in launch_points: tiles [first, end) of the slot tile
        // table, cells, seams, points and max_triangles outputs.
        unsafe {
            launch!(module.oramg_triangles<<<blocks, ORAMG_BLOCK, 0, stream>>>(
                self.cells.as_device_ptr(), self.unshift.as_device_ptr(),
                self.seams.as_device_ptr(), self.vertex_of_point.as_device_ptr(),
                self.io.ranges_ptr(), self.slot_tile_table.as_device_ptr(), s, first,
                self.epoch, self.slot_status.as_device_ptr(), self.state.as_device_ptr(),
                self.io.triangles_ptr()
            ))
            .at("launching the triangle kernel")
        }
    }

    /// Queues the copy of the state words to the host.
    fn queue_state_copy(&mut self) -> Result<(), CudaError> {
        // SAFETY: pinned destination, read after a synchronisation.
        unsafe {
            self.state
                .async_copy_to(&mut *self.host_state, &self.stream)
                .at("reading counts")
        }
    }

    /// Copies the state words to the host and waits for them.
    fn read_state(&mut self) -> Result<(), CudaError> {
        self.queue_state_copy()?;
        self.stream.synchronize().at("running the kernels")
    }

    /// The state words before the totals, indexed by ORAMG_STATE_*.
    fn counters(&self) -> [u32; ORAMG_STATE_TOTALS as usize] {
        let mut c = [0; ORAMG_STATE_TOTALS as usize];
        c.copy_from_slice(&self.host_state[..ORAMG_STATE_TOTALS as usize]);
        c
    }
}
