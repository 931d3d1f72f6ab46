//! # oramg
//!
//! Overlap removal and mesh generation for a 360° LiDAR turned by a motor:
//! the facade over [`oramg_core`] (rig, plan, index math) and
//! [`oramg_cpu_ref`] (the CPU reference backend), plus the std-side tools the
//! `oramg` command line uses: file I/O in [`io`] (Ouster metadata, pcap and
//! pcapng recordings, PLY), mesh statistics, the simulated gallery in
//! [`sim`] and the meshing pipeline. The commands themselves (`bench`,
//! `verify`, …) belong to the binary, not to this API.

pub use oramg_core as core;
pub use oramg_cpu_ref as cpu_ref;

pub mod color;
pub mod coverage;
#[cfg(feature = "cuda")]
pub mod gpu;
pub mod io;
pub mod live;
pub mod mesh;
pub mod motor;
pub mod pipeline;
pub mod probe;
pub mod render;
pub mod rigs;
pub mod rigspec;
pub mod scan;
pub mod sim;
pub mod survey;
pub mod traverse;
