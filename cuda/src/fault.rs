//! Test support for the GPU fault paths: device memory held so that only a
//! chosen amount stays free, to make an executor's build run out of memory
//! at some step.

use cust::context::legacy::{Context, ContextFlags, ContextStack};
use cust::memory::DeviceBuffer;
use cust::CudaFlags;

use crate::gpu::{CudaError, Step};

/// Device memory held on GPU 0 (in a context of its own, created the
/// legacy way like the executor's, as the Jetson Nano's driver needs)
/// until dropped.
#[doc(hidden)]
pub struct DeviceMemoryHog {
    // Fields drop in order: the buffer before its context.
    _buffer: DeviceBuffer<u8>,
    _context: Context,
}

impl DeviceMemoryHog {
    /// Holds all of GPU 0's free memory but `leave` bytes (or nothing when
    /// less than that is free).
    pub fn leaving(leave: usize) -> Result<Self, CudaError> {
        cust::init(CudaFlags::empty()).at("initialising the driver")?;
        let device = cust::device::Device::get_device(0).at("finding a GPU")?;
        let context =
            Context::create_and_push(ContextFlags::SCHED_AUTO, device).at("creating a context")?;
        let (free, _) = cust::memory::mem_get_info().at("asking for free memory")?;
        let bytes = free.saturating_sub(leave).max(1);
        let buffer = DeviceBuffer::zeroed(bytes).at("holding device memory")?;
        Ok(DeviceMemoryHog {
            _buffer: buffer,
            _context: context,
        })
    }

    /// GPU 0's free memory now, bytes.
    pub fn free_bytes(&self) -> Result<usize, CudaError> {
        // Asked in this context, whatever is current; the stack is left as
        // it was.
        ContextStack::push(&self._context).at("making the context current")?;
        let free = cust::memory::mem_get_info().at("asking for free memory");
        ContextStack::pop().at("restoring the current context")?;
        Ok(free?.0)
    }
}
