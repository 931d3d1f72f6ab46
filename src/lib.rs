//! # oramg
//!
//! Overlap removal and mesh generation for a 360° LiDAR turned by a motor:
//! the facade over [`oramg_core`] (rig, plan, index math) and
//! [`oramg_cpu_ref`] (the CPU reference backend), plus the std-side tools the
//! `oramg` command line uses: Ouster metadata and recordings, PLY I/O, mesh
//! statistics, the simulated gallery and the meshing pipeline. The commands
//! themselves (`bench`, `verify`, …) belong to the binary, not to this API.

pub use oramg_core as core;
pub use oramg_cpu_ref as cpu_ref;

pub mod demo;
pub mod gallery;
#[cfg(feature = "cuda")]
pub mod gpu;
pub mod json;
pub mod mesh;
pub mod ouster;
pub mod pcap;
pub mod pipeline;
pub mod ply;
pub mod rigfile;
pub mod rigs;
pub mod scan;
