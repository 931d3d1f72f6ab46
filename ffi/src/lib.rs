//! oramg-ffi: the C boundary (`oramg.h`, static and shared library). Not built
//! yet: this crate reserves the workspace slot. Its own issue fills it.

pub use oramg_core as core;
