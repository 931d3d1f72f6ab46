//! # oramg-cuda
//!
//! The CUDA backend: the per-frame kernels of `kernels/oramg.cu` mirror the
//! CPU reference (`oramg-cpu-ref`) one to one, and compact vertices and
//! triangles with order-preserving prefix sums, so the buffers come out
//! byte-identical. With the `cuda` feature, `build.rs` compiles the kernels
//! to PTX with nvcc (`--fmad=false`) and [`CudaExecutor`] runs them through
//! cust; without it this crate only reports that CUDA is not built in.
//!
//! The kernels' argument struct is shared with the `.cu` file through
//! `kernels/oramg_kernels.h`; its Rust side (`kernel_args`) is bindgen
//! output, committed and checked in CI.

#[rustfmt::skip]
mod kernel_args;

pub use kernel_args::{OramgFrameShape, OramgTile};

#[cfg(feature = "cuda")]
mod fault;
#[cfg(feature = "cuda")]
mod gpu;
#[cfg(feature = "cuda")]
mod mapped;
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
mod tiles;

#[cfg(feature = "cuda")]
#[doc(hidden)]
pub use fault::DeviceMemoryHog;
#[cfg(feature = "cuda")]
pub use gpu::{
    CopyBandwidth, CudaError, CudaExecutor, DeviceFigures, DeviceTimes, GpuCounts, GpuFrame,
    GpuFrameRef,
};

/// Where a frame's ranges, vertices and triangles live while the kernels
/// run. Both modes give byte-identical meshes; they differ in who moves the
/// bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum GpuMemory {
    /// [`GpuMemory::Mapped`] when the GPU reports itself integrated (it
    /// shares DRAM with the CPU, as on a Jetson), else [`GpuMemory::Device`].
    #[default]
    Auto,
    /// Ranges are copied from pinned host memory into device memory, and
    /// the mesh back: the fast path on a discrete GPU, whose kernels then
    /// read and write its own memory only.
    Device,
    /// Zero-copy: page-locked host buffers mapped into the device. Ranges
    /// written on the host are read by the kernels where they lie, and the
    /// kernels write vertices and triangles straight into host memory, so
    /// a frame makes no copies. On an integrated GPU host memory *is* the
    /// GPU's memory and the copies of [`GpuMemory::Device`] are pure
    /// overhead; on a discrete GPU every access crosses the bus.
    Mapped,
}

impl GpuMemory {
    /// The mode's name as the command line spells it.
    pub const fn name(self) -> &'static str {
        match self {
            GpuMemory::Auto => "auto",
            GpuMemory::Device => "device",
            GpuMemory::Mapped => "mapped",
        }
    }

    /// The concrete mode for a GPU that is (or is not) `integrated`.
    pub const fn resolve(self, integrated: bool) -> GpuMemory {
        match self {
            GpuMemory::Auto if integrated => GpuMemory::Mapped,
            GpuMemory::Auto => GpuMemory::Device,
            other => other,
        }
    }
}

/// The virtual architecture and the PTX ISA the embedded kernels declare,
/// e.g. `("compute_53", "6.0")`: a driver loads the PTX if its CUDA version
/// reaches that ISA (CUDA 10.2, JetPack 4.6: up to 6.5).
#[cfg(feature = "cuda")]
pub const PTX_TARGET: (&str, &str) = (env!("ORAMG_CUDA_PTX_ARCH"), env!("ORAMG_CUDA_PTX_ISA"));

/// Whether this build contains the CUDA backend.
pub const fn built_with_cuda() -> bool {
    cfg!(feature = "cuda")
}

/// The kernel argument struct of a plan (`has_origins` is 0 when every
/// origin is +0.0, so the kernels add the constant).
pub fn frame_shape(plan: &oramg_core::PlanRef<'_>) -> OramgFrameShape {
    let h = plan.header;
    let s = h.shape();
    OramgFrameShape {
        beam_bits: s.beam_bits(),
        column_bits: s.column_bits(),
        donuts: s.donuts(),
        points: s.points(),
        kept: h.points_kept(),
        min_range_mm: h.min_range_mm(),
        max_range_mm: h.max_range_mm(),
        max_range_ratio_permille: h.max_range_ratio_permille(),
        flip_winding: u32::from(h.flip_winding()),
        has_origins: u32::from(plan.origin.iter().flatten().any(|x| x.to_bits() != 0)),
        seams: h.seam_candidates(),
    }
}
