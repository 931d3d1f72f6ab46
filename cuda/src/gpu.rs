//! The cust host side: device buffers sized once from the plan, one stream,
//! the kernels launched in order, CUDA events around every stage.

use std::fmt;

use cust::context::legacy::{Context, ContextFlags};
use cust::device::Device;
use cust::event::{Event, EventFlags};
use cust::memory::{AsyncCopyDestination, CopyDestination, DeviceBuffer, DeviceCopy, LockedBuffer};
use cust::module::Module;
use cust::stream::{Stream, StreamFlags};
use cust::{launch, CudaFlags};

use oramg_core::PlanRef;

use crate::kernel_args::{OramgFrameShape, ORAMG_BLOCK};

// SAFETY: a plain #[repr(C)] struct of u32s, valid for any bit pattern.
unsafe impl DeviceCopy for OramgFrameShape {}

static PTX: &str = include_str!(concat!(env!("OUT_DIR"), "/oramg.ptx"));

/// A CUDA failure, with the step that failed.
#[derive(Debug)]
pub struct CudaError {
    /// What was being done.
    pub step: &'static str,
    /// The driver's error.
    pub error: cust::error::CudaError,
}

impl fmt::Display for CudaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CUDA: {}: {}", self.step, self.error)
    }
}

impl std::error::Error for CudaError {}

trait Step<T> {
    fn at(self, step: &'static str) -> Result<T, CudaError>;
}

impl<T> Step<T> for cust::error::CudaResult<T> {
    fn at(self, step: &'static str) -> Result<T, CudaError> {
        self.map_err(|error| CudaError { step, error })
    }
}

/// Device times of one frame, ms (CUDA events).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeviceTimes {
    /// Ranges host → device.
    pub upload_ms: f32,
    /// Point flags, their scan and the XYZ of the vertices.
    pub xyz_ms: f32,
    /// Triangle validity flags.
    pub triangles_ms: f32,
    /// Triangle scan and compaction.
    pub compaction_ms: f32,
    /// Vertices and triangles device → host.
    pub download_ms: f32,
    /// Everything on the device, ranges resident → mesh resident.
    pub resident_ms: f32,
}

/// A meshed frame as the GPU produced it.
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

/// Prefix-sum levels: for n elements, blocks of ORAMG_BLOCK; the block sums
/// are scanned the same way until one block remains.
struct Scan {
    levels: Vec<(u32, DeviceBuffer<u32>, DeviceBuffer<u32>)>,
}

impl Scan {
    fn new(mut n: u32) -> Result<Self, CudaError> {
        let mut levels = Vec::new();
        loop {
            let blocks = n.div_ceil(ORAMG_BLOCK);
            levels.push((
                n,
                DeviceBuffer::zeroed(blocks as usize).at("scan buffers")?,
                DeviceBuffer::zeroed(blocks as usize).at("scan buffers")?,
            ));
            if blocks <= 1 {
                break;
            }
            n = blocks;
        }
        Ok(Scan { levels })
    }
}

/// Runs a plan's frames on the GPU. Device buffers are allocated once, in
/// [`CudaExecutor::new`]; a frame allocates only the host vectors it
/// returns.
pub struct CudaExecutor {
    module: Module,
    stream: Stream,
    shape: OramgFrameShape,
    kept: u32,
    ranges: DeviceBuffer<u32>,
    keep: DeviceBuffer<u8>,
    direction: DeviceBuffer<f32>,
    origin: DeviceBuffer<f32>,
    cells: DeviceBuffer<u8>,
    unshift: DeviceBuffer<u32>,
    seams: DeviceBuffer<u32>,
    point_flag: DeviceBuffer<u32>,
    point_offset: DeviceBuffer<u32>,
    vertex_of_point: DeviceBuffer<u32>,
    vertices: DeviceBuffer<f32>,
    tri_flag: DeviceBuffer<u32>,
    tri_offset: DeviceBuffer<u32>,
    triangles: DeviceBuffer<u32>,
    counters: DeviceBuffer<u32>,
    point_scan: Scan,
    tri_scan: Scan,
    host_ranges: LockedBuffer<u32>,
    host_vertices: LockedBuffer<f32>,
    host_triangles: LockedBuffer<u32>,
    host_small: LockedBuffer<u32>,
    device_name: String,
    // Last: fields drop in order, and everything above lives in this context.
    _context: Context,
}

impl CudaExecutor {
    /// Creates a context on device 0 (the legacy way, which the Jetson
    /// Nano's old driver supports), loads the kernels and uploads the plan.
    pub fn new(plan: &PlanRef<'_>) -> Result<Self, CudaError> {
        cust::init(CudaFlags::empty()).at("initialising the driver (no NVIDIA driver?)")?;
        let device = Device::get_device(0).at("finding a GPU (none?)")?;
        let device_name = device.name().unwrap_or_else(|_| "unknown GPU".into());
        let context =
            Context::create_and_push(ContextFlags::SCHED_AUTO, device).at("creating a context")?;
        let module = Module::from_ptx(PTX, &[]).at("loading the PTX")?;
        let stream = Stream::new(StreamFlags::NON_BLOCKING, None).at("creating a stream")?;
        let shape = crate::frame_shape(plan);
        let p = shape.points as usize;
        let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let seams: Vec<u32> = plan.seam_triangles.iter().flatten().copied().collect();
        let mut unshift = plan.header.column_unshift().to_vec();
        unshift.push(0); // the kernels read unshift[b + 1] only for b < beams - 1
        let c = shape.candidates as usize;
        Ok(CudaExecutor {
            shape,
            kept: plan.header.points_kept(),
            ranges: DeviceBuffer::zeroed(p).at("allocating ranges")?,
            keep: DeviceBuffer::from_slice(plan.keep).at("uploading the keep mask")?,
            direction: DeviceBuffer::from_slice(&flat(plan.direction))
                .at("uploading directions")?,
            origin: DeviceBuffer::from_slice(&flat(plan.origin)).at("uploading origins")?,
            cells: DeviceBuffer::from_slice(plan.cell_triangles).at("uploading cells")?,
            unshift: DeviceBuffer::from_slice(&unshift).at("uploading column shifts")?,
            seams: DeviceBuffer::from_slice(if seams.is_empty() {
                &[0u32; 3][..]
            } else {
                &seams
            })
            .at("uploading seams")?,
            point_flag: DeviceBuffer::zeroed(p).at("allocating point flags")?,
            point_offset: DeviceBuffer::zeroed(p).at("allocating point offsets")?,
            vertex_of_point: DeviceBuffer::zeroed(p).at("allocating the vertex map")?,
            vertices: DeviceBuffer::zeroed(3 * (plan.header.points_kept() as usize).max(1))
                .at("allocating vertices")?,
            tri_flag: DeviceBuffer::zeroed(c).at("allocating triangle flags")?,
            tri_offset: DeviceBuffer::zeroed(c).at("allocating triangle offsets")?,
            triangles: DeviceBuffer::zeroed(3 * (plan.header.max_triangles() as usize).max(1))
                .at("allocating triangles")?,
            counters: DeviceBuffer::zeroed(4).at("allocating counters")?,
            point_scan: Scan::new(shape.points)?,
            tri_scan: Scan::new(shape.candidates)?,
            host_ranges: LockedBuffer::new(&0u32, p).at("pinning host ranges")?,
            host_vertices: LockedBuffer::new(
                &0f32,
                3 * (plan.header.points_kept() as usize).max(1),
            )
            .at("pinning host vertices")?,
            host_triangles: LockedBuffer::new(
                &0u32,
                3 * (plan.header.max_triangles() as usize).max(1),
            )
            .at("pinning host triangles")?,
            host_small: LockedBuffer::new(&0u32, 10).at("pinning host counters")?,
            module,
            stream,
            _context: context,
            device_name,
        })
    }

    /// The GPU's name.
    pub fn device_name(&self) -> &str {
        &self.device_name
    }

    /// Device memory held, bytes (plan and buffers).
    pub fn device_bytes(&self) -> usize {
        let p = self.shape.points as usize;
        let c = self.shape.candidates as usize;
        p * (4 + 1 + 12 + 12 + 1 + 4 * 3)
            + c * 8
            + 12 * self.kept as usize
            + self.triangles.len() * 4
            + self.seams.len() * 4
    }

    /// The upper levels of a scan whose level 0 (block-local offsets and
    /// block sums) a fused kernel wrote: afterwards `levels[0].2` holds each
    /// level-0 block's offset, which the write kernels add.
    fn scan_upper(&self, scan: &Scan) -> Result<(), CudaError> {
        let module = &self.module;
        let stream = &self.stream;
        for k in 1..scan.levels.len() {
            let (n, sums, _) = &scan.levels[k];
            let (src, dst) = (&scan.levels[k - 1].1, &scan.levels[k - 1].2);
            let blocks = n.div_ceil(ORAMG_BLOCK);
            // SAFETY: level k scans the n block sums of level k − 1 into
            // that level's offsets; `sums` has one entry per block.
            unsafe {
                launch!(module.oramg_scan_block<<<blocks, ORAMG_BLOCK, 0, stream>>>(
                    src.as_device_ptr(), dst.as_device_ptr(), sums.as_device_ptr(), *n
                ))
                .at("scan")?;
            }
        }
        for k in (1..scan.levels.len().saturating_sub(1)).rev() {
            let (n, _, offsets) = &scan.levels[k];
            let target = &scan.levels[k - 1].2;
            let blocks = n.div_ceil(ORAMG_BLOCK);
            // SAFETY: `target` holds n u32s and `offsets` one per block.
            unsafe {
                launch!(module.oramg_scan_add<<<blocks, ORAMG_BLOCK, 0, stream>>>(
                    target.as_device_ptr(), offsets.as_device_ptr(), *n
                ))
                .at("scan offsets")?;
            }
        }
        Ok(())
    }

    /// Queues copies of the last level-0 block's offset and sum (whose
    /// total is the scan's count) into `host_small[at..at + 2]`.
    fn queue_total(&mut self, tri: bool, at: usize) -> Result<(), CudaError> {
        let scan = if tri {
            &self.tri_scan
        } else {
            &self.point_scan
        };
        let (n, sums, offsets) = &scan.levels[0];
        let last = (n.div_ceil(ORAMG_BLOCK) - 1) as usize;
        // SAFETY: host_small is pinned and outlives the copies (the stream
        // is synchronised before it is read).
        unsafe {
            offsets
                .index(last..last + 1)
                .async_copy_to(&mut self.host_small[at..at + 1], &self.stream)
                .at("reading totals")?;
            sums.index(last..last + 1)
                .async_copy_to(&mut self.host_small[at + 1..at + 2], &self.stream)
                .at("reading totals")?;
        }
        Ok(())
    }

    /// Meshes one frame of `ranges` (`[donut][column][beam]`, mm).
    pub fn execute(&mut self, ranges: &[u32]) -> Result<GpuFrame, CudaError> {
        let s = self.shape;
        let p = s.points;
        if ranges.len() != p as usize {
            return Err(CudaError {
                step: "checking the frame size",
                error: cust::error::CudaError::InvalidValue,
            });
        }
        let ev = || Event::new(EventFlags::DEFAULT).at("creating events");
        let (e0, e1, e2, e3, e4, e5) = (ev()?, ev()?, ev()?, ev()?, ev()?, ev()?);
        let stream = &self.stream;
        let module = &self.module;
        self.host_ranges.copy_from_slice(ranges);
        e0.record(stream).at("event")?;
        // SAFETY: pinned source, unchanged until the stream synchronises.
        unsafe {
            self.ranges
                .async_copy_from(&*self.host_ranges, stream)
                .at("uploading ranges")?;
        }
        self.counters
            .copy_from(&[0u32; 4][..])
            .at("clearing counters")?;
        e1.record(stream).at("event")?;
        let blocks = |n: u32| n.div_ceil(ORAMG_BLOCK);
        // SAFETY: every buffer was sized from the plan for what the kernels
        // index (points, candidates, kept vertices, max triangles, blocks).
        unsafe {
            launch!(module.oramg_points_flag<<<blocks(p), ORAMG_BLOCK, 0, stream>>>(
                self.ranges.as_device_ptr(), self.keep.as_device_ptr(), s,
                self.point_flag.as_device_ptr(), self.point_offset.as_device_ptr(),
                self.point_scan.levels[0].1.as_device_ptr(), self.counters.as_device_ptr()
            ))
            .at("point flags")?;
        }
        self.scan_upper(&self.point_scan)?;
        // SAFETY: as above.
        unsafe {
            launch!(module.oramg_points_write<<<blocks(p), ORAMG_BLOCK, 0, stream>>>(
                self.ranges.as_device_ptr(), self.direction.as_device_ptr(), self.origin.as_device_ptr(),
                self.point_flag.as_device_ptr(), self.point_offset.as_device_ptr(),
                self.point_scan.levels[0].2.as_device_ptr(), s,
                self.vertex_of_point.as_device_ptr(), self.vertices.as_device_ptr()
            ))
            .at("vertices")?;
        }
        e2.record(stream).at("event")?;
        // SAFETY: as above.
        unsafe {
            launch!(module.oramg_triangles_flag<<<blocks(s.candidates), ORAMG_BLOCK, 0, stream>>>(
                self.cells.as_device_ptr(), self.unshift.as_device_ptr(), self.seams.as_device_ptr(),
                self.vertex_of_point.as_device_ptr(), self.ranges.as_device_ptr(), s,
                self.tri_flag.as_device_ptr(), self.tri_offset.as_device_ptr(),
                self.tri_scan.levels[0].1.as_device_ptr(), self.counters.as_device_ptr()
            ))
            .at("triangle flags")?;
        }
        e3.record(stream).at("event")?;
        self.scan_upper(&self.tri_scan)?;
        // SAFETY: as above.
        unsafe {
            launch!(module.oramg_triangles_write<<<blocks(s.candidates), ORAMG_BLOCK, 0, stream>>>(
                self.cells.as_device_ptr(), self.unshift.as_device_ptr(), self.seams.as_device_ptr(),
                self.vertex_of_point.as_device_ptr(), self.tri_flag.as_device_ptr(),
                self.tri_offset.as_device_ptr(), self.tri_scan.levels[0].2.as_device_ptr(), s,
                self.triangles.as_device_ptr()
            ))
            .at("triangles")?;
        }
        e4.record(stream).at("event")?;
        self.queue_total(false, 0)?;
        self.queue_total(true, 2)?;
        // SAFETY: pinned destination, read after the synchronisation below.
        unsafe {
            self.counters
                .async_copy_to(&mut self.host_small[4..8], &self.stream)
                .at("reading counters")?;
        }
        // The compacted index of the first seam slot = coarse triangles.
        let first_seam = 2 * p as usize;
        if (s.seams as usize) > 0 {
            let block = first_seam / ORAMG_BLOCK as usize;
            // SAFETY: as above; both slots exist because seams > 0.
            unsafe {
                self.tri_offset
                    .index(first_seam..first_seam + 1)
                    .async_copy_to(&mut self.host_small[8..9], &self.stream)
                    .at("reading the coarse count")?;
                self.tri_scan.levels[0]
                    .2
                    .index(block..block + 1)
                    .async_copy_to(&mut self.host_small[9..10], &self.stream)
                    .at("reading the coarse count")?;
            }
        }
        self.stream.synchronize().at("running the kernels")?;
        let small: Vec<u32> = self.host_small.to_vec();
        let nv = (small[0] + small[1]) as usize;
        let nt = (small[2] + small[3]) as usize;
        let counters = [small[4], small[5], small[6], small[7]];
        let stream = &self.stream;
        if counters[2] > 0 {
            return Err(CudaError {
                step: "checking ranges (a range exceeds 20 bits)",
                error: cust::error::CudaError::InvalidValue,
            });
        }
        // SAFETY: pinned destinations, read after the stream synchronises.
        unsafe {
            self.vertices
                .index(..3 * nv)
                .async_copy_to(&mut self.host_vertices[..3 * nv], stream)
                .at("downloading vertices")?;
            self.triangles
                .index(..3 * nt)
                .async_copy_to(&mut self.host_triangles[..3 * nt], stream)
                .at("downloading triangles")?;
        }
        e5.record(stream).at("event")?;
        e5.synchronize().at("event")?;
        let v = &self.host_vertices[..3 * nv];
        let t = &self.host_triangles[..3 * nt];
        let ms = |a: &Event, b: &Event| b.elapsed_time_f32(a).unwrap_or(0.0);
        let times = DeviceTimes {
            upload_ms: ms(&e0, &e1),
            xyz_ms: ms(&e1, &e2),
            triangles_ms: ms(&e2, &e3),
            compaction_ms: ms(&e3, &e4),
            download_ms: ms(&e4, &e5),
            resident_ms: ms(&e1, &e4),
        };
        Ok(GpuFrame {
            vertices: v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            triangles: t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            points_missing: counters[0],
            points_out_of_range: counters[1],
            triangles_dropped_discontinuity: counters[3],
            triangles_coarse: if s.seams > 0 {
                small[8] + small[9]
            } else {
                nt as u32
            },
            times,
        })
    }
}
