//! Simulation with known ground truth: a procedural underground gallery
//! scanned by a rig, and the `oramg demo` pipeline that encodes it as
//! legacy Ouster packets, meshes it and compares the mesh with the truth;
//! hostile and damaged input for the reliability tests ([`faults`]).

pub mod demo;
pub mod family;
pub mod faults;
pub mod field;
pub mod gallery;
pub mod traverse;
