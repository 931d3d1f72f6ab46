//! The GPU calls of the C API (`oramg_gpu_*`). With the `cuda` feature they
//! drive `oramg-cuda`'s executor; without it they exist all the same and
//! answer `ORAMG_E_GPU_UNAVAILABLE`, so one header serves both builds.

use std::cell::RefCell;
use std::ffi::{c_char, c_int, CString};

use super::bindings::*;
use crate::error::{boundary, fail, quiet, Fail};
use crate::{non_null, put};

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Records the text of a GPU failure for `oramg_gpu_last_error` (and, as
/// every failure, for `oramg_error_message`).
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn gpu_failure(text: String) -> Fail {
    let e = fail!(ORAMG_E_GPU, "{text}");
    let text = CString::new(text.replace('\0', " ")).unwrap_or_default();
    let _ = LAST_ERROR.try_with(|slot| *slot.borrow_mut() = text);
    e
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_gpu_built() -> c_int {
    c_int::from(cfg!(feature = "cuda"))
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_gpu_last_error() -> *const c_char {
    // The CString lives in this thread's slot until the next failure on
    // this thread replaces it, as the header says; while the thread is
    // being torn down, an empty text.
    LAST_ERROR
        .try_with(|e| e.borrow().as_ptr())
        .unwrap_or(c"".as_ptr())
}

#[cfg(feature = "cuda")]
mod backend {
    use super::*;
    use crate::{
        c_counts, finished_plan, frame_parts, mesh_outputs, plan_view, scan_of, PlanObject,
    };
    use oramg_cuda::{CudaError, CudaExecutor};

    const GPU_MAGIC: u64 = 0x6F72_616D_6767_7075; // "oramggpu"

    /// The object behind an `oramg_gpu` handle.
    pub struct GpuObject {
        magic: u64,
        plan: *const PlanObject,
        /// The plan's generation at creation: a plan begun again since is
        /// another plan, whatever its address.
        plan_generation: u64,
        executor: CudaExecutor,
        /// Donuts of the frame in flight submitted so far.
        submitted: u32,
    }

    fn fail(e: CudaError) -> Fail {
        match e {
            CudaError::Driver { .. }
            | CudaError::DriverCall { .. }
            | CudaError::MappedUnsupported { .. }
            | CudaError::Stalled { .. } => gpu_failure(e.to_string()),
            CudaError::RangeTooLarge { .. } => fail!(ORAMG_E_BAD_RANGE, "{e}"),
            CudaError::FrameLength { .. } => fail!(ORAMG_E_BAD_ARGUMENT, "{e}"),
            _ => fail!(ORAMG_E_STATE, "{e}"),
        }
    }

    /// # Safety
    /// `gpu` must be null or a live handle from `oramg_gpu_create`, used by
    /// one thread at a time.
    unsafe fn object<'a>(gpu: *mut oramg_gpu) -> Result<&'a mut GpuObject, Fail> {
        let p = non_null(gpu, "gpu")? as *mut GpuObject;
        if !p.is_aligned() {
            return Err(fail!(
                ORAMG_E_MISALIGNED,
                "gpu ({p:p}) is not aligned as a GPU object, so it is none"
            ));
        }
        // SAFETY: aligned, and per the contract a live GpuObject.
        let obj = unsafe { &mut *p };
        if obj.magic != GPU_MAGIC {
            return Err(fail!(
                ORAMG_E_STATE,
                "gpu: the memory at {p:p} holds no GPU object (not from oramg_gpu_create, or destroyed)"
            ));
        }
        Ok(obj)
    }

    pub unsafe fn create(
        plan: *const oramg_plan,
        memory: oramg_gpu_memory,
        out: *mut *mut oramg_gpu,
    ) -> Result<(), Fail> {
        put(out, std::ptr::null_mut(), "gpu")?;
        non_null(plan, "plan")?;
        let memory = gpu_memory(memory)?;
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        // SAFETY: the plan is alive per the contract.
        let view = unsafe { plan_view(&obj)? };
        let executor = CudaExecutor::with_memory(&view, memory).map_err(fail)?;
        let gpu = Box::new(GpuObject {
            magic: GPU_MAGIC,
            plan: obj.obj,
            plan_generation: obj.generation,
            executor,
            submitted: 0,
        });
        put(out, Box::into_raw(gpu).cast(), "gpu")
    }

    /// Submits donut `donut` of the frame to the GPU.
    fn submit(g: &mut GpuObject, ranges: &[u32], donut: u32) -> Result<(), Fail> {
        let ppd = g.executor.points_per_donut() as usize;
        if donut >= g.executor.donuts() {
            return Err(fail!(
                ORAMG_E_BAD_ARGUMENT,
                "donut: {donut} is not below the plan's {} donuts",
                g.executor.donuts()
            ));
        }
        if donut != g.submitted {
            return Err(fail!(
                ORAMG_E_STATE,
                "donut: {donut} is out of order: donut {} is next",
                g.submitted
            ));
        }
        if donut == 0 {
            g.executor.begin_frame().map_err(fail)?;
        }
        let d = donut as usize;
        g.executor
            .submit_donut(donut, &ranges[d * ppd..(d + 1) * ppd])
            .map_err(fail)?;
        g.submitted += 1;
        Ok(())
    }

    pub unsafe fn submit_donut(
        gpu: *mut oramg_gpu,
        frame: *mut oramg_frame,
        donut: u32,
    ) -> Result<(), Fail> {
        // SAFETY: forwarded contract.
        let g = unsafe { object(gpu)? };
        // SAFETY: forwarded contract.
        let f = unsafe { frame_parts(frame)? };
        if !std::ptr::eq(f.plan, g.plan) || f.plan.generation != g.plan_generation {
            return Err(fail!(
                ORAMG_E_BAD_ARGUMENT,
                "frame: a frame of another plan than the GPU object's"
            ));
        }
        submit(g, f.ranges, donut)
    }

    #[allow(clippy::too_many_arguments)]
    pub unsafe fn mesh(
        gpu: *mut oramg_gpu,
        frame: *mut oramg_frame,
        vertices: *mut f32,
        vertex_capacity: usize,
        triangles: *mut u32,
        triangle_capacity: usize,
        counts: *mut oramg_counts,
    ) -> Result<(), Fail> {
        // SAFETY: forwarded contract.
        let g = unsafe { object(gpu)? };
        // SAFETY: forwarded contract.
        let mut f = unsafe { frame_parts(frame)? };
        if !std::ptr::eq(f.plan, g.plan) || f.plan.generation != g.plan_generation {
            return Err(fail!(
                ORAMG_E_BAD_ARGUMENT,
                "frame: a frame of another plan than the GPU object's"
            ));
        }
        non_null(counts, "counts")?;
        // A frame exists only for a finished plan.
        let h = &f.plan.header;
        // SAFETY: forwarded contract.
        let (out_v, out_t) =
            unsafe { mesh_outputs(h, vertices, vertex_capacity, triangles, triangle_capacity)? };
        while g.submitted < g.executor.donuts() {
            submit(g, f.ranges, g.submitted)?;
        }
        g.submitted = 0;
        let frame_out = g.executor.finish_frame().map_err(fail)?;
        let (nv, nt) = (frame_out.vertices.len(), frame_out.triangles.len());
        out_v[..nv].copy_from_slice(frame_out.vertices);
        out_t[..nt].copy_from_slice(frame_out.triangles);
        let c = frame_out.counts.frame_counts(h, nv as u32, nt as u32);
        let totals = scan_of(&mut f)?.totals();
        put(counts, c_counts(&totals, &c), "counts")
    }

    pub unsafe fn memory_mode(
        gpu: *const oramg_gpu,
        memory: *mut oramg_gpu_memory,
    ) -> Result<(), Fail> {
        // SAFETY: forwarded contract (the object is only read).
        let g = unsafe { object(gpu.cast_mut())? };
        non_null(memory, "memory")?;
        let mode = match g.executor.memory() {
            oramg_cuda::GpuMemory::Mapped => ORAMG_GPU_MEMORY_MAPPED,
            _ => ORAMG_GPU_MEMORY_DEVICE,
        };
        put(memory, mode, "memory")
    }

    pub unsafe fn destroy(gpu: *mut oramg_gpu) -> Result<(), Fail> {
        if gpu.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded contract.
        let g = unsafe { object(gpu)? };
        g.magic = 0;
        // SAFETY: the handle came from Box::into_raw in `create` and is
        // dropped once (its magic is cleared first).
        drop(unsafe { Box::from_raw(g as *mut GpuObject) });
        Ok(())
    }
}

#[cfg(not(feature = "cuda"))]
mod backend {
    use super::*;

    fn unavailable() -> Fail {
        fail!(
            ORAMG_E_GPU_UNAVAILABLE,
            "this liboramg was built without the CUDA backend (cargo feature `cuda`)"
        )
    }

    pub unsafe fn create(
        plan: *const oramg_plan,
        memory: oramg_gpu_memory,
        out: *mut *mut oramg_gpu,
    ) -> Result<(), Fail> {
        put(out, std::ptr::null_mut(), "gpu")?;
        non_null(plan, "plan")?;
        gpu_memory(memory)?;
        Err(unavailable())
    }

    pub unsafe fn memory_mode(
        gpu: *const oramg_gpu,
        memory: *mut oramg_gpu_memory,
    ) -> Result<(), Fail> {
        non_null(gpu, "gpu")?;
        non_null(memory, "memory")?;
        Err(unavailable())
    }

    pub unsafe fn submit_donut(
        gpu: *mut oramg_gpu,
        frame: *mut oramg_frame,
        _donut: u32,
    ) -> Result<(), Fail> {
        non_null(gpu, "gpu")?;
        non_null(frame, "frame")?;
        Err(unavailable())
    }

    #[allow(clippy::too_many_arguments)]
    pub unsafe fn mesh(
        gpu: *mut oramg_gpu,
        frame: *mut oramg_frame,
        _vertices: *mut f32,
        _vertex_capacity: usize,
        _triangles: *mut u32,
        _triangle_capacity: usize,
        _counts: *mut oramg_counts,
    ) -> Result<(), Fail> {
        non_null(gpu, "gpu")?;
        non_null(frame, "frame")?;
        Err(unavailable())
    }

    pub unsafe fn destroy(_gpu: *mut oramg_gpu) -> Result<(), Fail> {
        Ok(())
    }
}

/// The executor memory of an `oramg_gpu_memory` value.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn gpu_memory(memory: oramg_gpu_memory) -> Result<oramg_cuda::GpuMemory, Fail> {
    use oramg_cuda::GpuMemory;
    match memory {
        ORAMG_GPU_MEMORY_AUTO => Ok(GpuMemory::Auto),
        ORAMG_GPU_MEMORY_DEVICE => Ok(GpuMemory::Device),
        ORAMG_GPU_MEMORY_MAPPED => Ok(GpuMemory::Mapped),
        other => Err(fail!(
            ORAMG_E_BAD_ARGUMENT,
            "memory: {other} is none of ORAMG_GPU_MEMORY_AUTO (0), _DEVICE (1), _MAPPED (2)"
        )),
    }
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_create(
    plan: *const oramg_plan,
    gpu: *mut *mut oramg_gpu,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_gpu_create", || unsafe {
        backend::create(plan, ORAMG_GPU_MEMORY_AUTO, gpu)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_create_with_memory(
    plan: *const oramg_plan,
    memory: oramg_gpu_memory,
    gpu: *mut *mut oramg_gpu,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_gpu_create_with_memory", || unsafe {
        backend::create(plan, memory, gpu)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_memory_mode(
    gpu: *const oramg_gpu,
    memory: *mut oramg_gpu_memory,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_gpu_memory_mode", || unsafe {
        backend::memory_mode(gpu, memory)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_submit_donut(
    gpu: *mut oramg_gpu,
    frame: *mut oramg_frame,
    donut: u32,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_gpu_submit_donut", || unsafe {
        backend::submit_donut(gpu, frame, donut)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_mesh(
    gpu: *mut oramg_gpu,
    frame: *mut oramg_frame,
    vertices: *mut f32,
    vertex_capacity: usize,
    triangles: *mut u32,
    triangle_capacity: usize,
    counts: *mut oramg_counts,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_gpu_mesh", || unsafe {
        backend::mesh(
            gpu,
            frame,
            vertices,
            vertex_capacity,
            triangles,
            triangle_capacity,
            counts,
        )
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_gpu_destroy(gpu: *mut oramg_gpu) {
    // SAFETY: forwarded contract.
    // Not recorded: destroying does not change the thread's last failure.
    quiet(|| unsafe { backend::destroy(gpu) });
}
