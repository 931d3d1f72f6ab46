//! Page-locked host memory mapped into the device (zero-copy): the host
//! reads and writes it as a slice, the kernels through a device pointer.
//! cust 0.3 has pinned buffers (`LockedBuffer`) but no mapped ones, so this
//! is the one place the executor calls the driver directly.

use std::ffi::c_void;
use std::marker::PhantomData;
use std::ptr::NonNull;

use cust::memory::bytemuck::Zeroable;
use cust::memory::{DeviceCopy, DevicePointer};
use cust::sys::{
    cuMemFreeHost, cuMemHostAlloc, cuMemHostGetDevicePointer_v2, cudaError_enum, CUdeviceptr,
    CU_MEMHOSTALLOC_DEVICEMAP, CU_MEMHOSTALLOC_PORTABLE,
};

use crate::gpu::CudaError;

/// `len` (≥ 1) values of `T` in mapped host memory, zeroed at creation.
pub(crate) struct MappedBuffer<T: DeviceCopy + Zeroable> {
    host: NonNull<T>,
    len: usize,
    device: CUdeviceptr,
    _owns: PhantomData<T>,
}

// SAFETY: the buffer owns its allocation exclusively (like a Vec); the
// device only touches it while the owner waits for a stream it controls.
unsafe impl<T: DeviceCopy + Zeroable + Send> Send for MappedBuffer<T> {}

fn check(result: cudaError_enum, step: &'static str) -> Result<(), CudaError> {
    if result == cudaError_enum::CUDA_SUCCESS {
        Ok(())
    } else {
        Err(CudaError::DriverCall { step, result })
    }
}

impl<T: DeviceCopy + Zeroable> MappedBuffer<T> {
    /// Allocates and zeroes `len.max(1)` values. Needs a current context.
    pub(crate) fn zeroed(len: usize, step: &'static str) -> Result<Self, CudaError> {
        let len = len.max(1);
        let bytes = len
            .checked_mul(std::mem::size_of::<T>())
            .ok_or(CudaError::DriverCall {
                step,
                result: cudaError_enum::CUDA_ERROR_OUT_OF_MEMORY,
            })?;
        let mut host: *mut c_void = std::ptr::null_mut();
        let flags = CU_MEMHOSTALLOC_DEVICEMAP | CU_MEMHOSTALLOC_PORTABLE;
        // SAFETY: `host` is a valid out-pointer; the flags ask for memory
        // every context can map (portable) and that has a device address.
        let result = unsafe { cuMemHostAlloc(&mut host, bytes, flags) };
        check(result, step)?;
        let Some(host) = NonNull::new(host.cast::<T>()) else {
            return Err(CudaError::DriverCall {
                step,
                result: cudaError_enum::CUDA_ERROR_OUT_OF_MEMORY,
            });
        };
        // From here on `Drop` frees the allocation, whatever fails next.
        let mut buffer = MappedBuffer {
            host,
            len,
            device: 0,
            _owns: PhantomData,
        };
        // SAFETY: `bytes` bytes were just allocated at `host`, which the
        // driver aligns for any type; all-zero bytes are a valid `T`
        // (Zeroable).
        unsafe { std::ptr::write_bytes(buffer.host.as_ptr().cast::<u8>(), 0, bytes) };
        let mut device: CUdeviceptr = 0;
        let start = buffer.host.as_ptr().cast::<c_void>();
        // SAFETY: valid out-pointer; `start` begins a mapped allocation of
        // this driver (the flags argument must be 0).
        let result = unsafe { cuMemHostGetDevicePointer_v2(&mut device, start, 0) };
        check(result, step)?;
        buffer.device = device;
        Ok(buffer)
    }

    /// The values, for the host.
    pub(crate) fn as_slice(&self) -> &[T] {
        // SAFETY: `len` initialised values at `host`, owned by `self`; the
        // kernels write them only while the owner waits on its stream.
        unsafe { std::slice::from_raw_parts(self.host.as_ptr(), self.len) }
    }

    /// The values, for the host to write.
    pub(crate) fn as_mut_slice(&mut self) -> &mut [T] {
        // SAFETY: as in `as_slice`, and `&mut self` makes it exclusive.
        unsafe { std::slice::from_raw_parts_mut(self.host.as_ptr(), self.len) }
    }

    /// The device's address of the values.
    pub(crate) fn device_ptr(&self) -> DevicePointer<T> {
        DevicePointer::from_raw(self.device)
    }
}

impl<T: DeviceCopy + Zeroable> Drop for MappedBuffer<T> {
    fn drop(&mut self) {
        // SAFETY: allocated by cuMemHostAlloc and freed once, here; the
        // executor drops its buffers before its context. A failure cannot
        // be reported from a destructor and leaks the page-locked memory.
        let _ = unsafe { cuMemFreeHost(self.host.as_ptr().cast()) };
    }
}
