//! oramg-cuda: the CUDA backend (kernels compiled to PTX by nvcc, loaded
//! through cust). Not built yet: this crate reserves the workspace slot and
//! re-exports the core so the layout is in place. Its own issue fills it.

pub use oramg_core as core;
