//! # oramg
//!
//! Overlap removal and mesh generation for a 360° LiDAR turned by a motor:
//! the facade over [`oramg_core`] (rig, plan, index math) and
//! [`oramg_cpu_ref`] (the CPU reference backend), plus the std-side tools the
//! `oramg` command line uses: file I/O in [`io`] (Ouster metadata, pcap and
//! pcapng recordings, PLY), mesh statistics, and the small JSON writer of
//! the `--json` reports.

pub use oramg_core as core;
pub use oramg_cpu_ref as cpu_ref;

pub mod bench;
#[cfg(feature = "cuda")]
pub mod gpu;
pub mod io;
pub mod json;
pub mod mesh;
pub mod pipeline;
pub mod rigs;
pub mod scan;
pub mod sim;
