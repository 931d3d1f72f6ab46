//! Simulation with known ground truth: a procedural underground gallery
//! scanned by a rig, and the `oramg demo` pipeline that encodes it as
//! legacy Ouster packets, meshes it and compares the mesh with the truth.

pub mod demo;
pub mod gallery;
