//! The CUDA executor driven the way packets arrive (feature `cuda`): the
//! facade the `oramg verify` command and the GPU tests share.

use oramg_cuda::{CudaError, CudaExecutor, GpuFrameRef};

/// Meshes a frame donut by donut, as packets would complete them.
pub fn stream_frame<'a>(
    gpu: &'a mut CudaExecutor,
    ranges: &[u32],
) -> Result<GpuFrameRef<'a>, CudaError> {
    let ppd = gpu.points_per_donut() as usize;
    if ranges.len() != ppd * gpu.donuts() as usize {
        return Err(CudaError::FrameLength {
            needed: ppd * gpu.donuts() as usize,
            got: ranges.len(),
        });
    }
    gpu.begin_frame()?;
    for (d, donut) in ranges.chunks_exact(ppd).enumerate() {
        gpu.submit_donut(d as u32, donut)?;
    }
    gpu.finish_frame()
}
