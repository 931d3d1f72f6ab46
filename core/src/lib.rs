//! # oramg-core
//!
//! The allocation-free, `#![no_std]` heart of oramg (Overlap Removing and Mesh
//! Generation): everything that is decided once per rig, before any frame
//! arrives.
//!
//! * [`rig`]: the rig model (beam angles, columns, motor angles, mounting) and
//!   its validation into typed errors.
//! * [`index`]: point-id packing of (donut, column, beam) with shifts and
//!   power-of-two masking; no `%` anywhere.
//! * [`plan`]: compiling a rig into a plan — world directions and origins of
//!   every point, the keep mask (thesis Algorithm 2 generalised to any range),
//!   and the candidate triangles of every grid cell (Algorithm 3) and, later,
//!   every seam.
//! * [`frame`]: the per-frame formulas (range classification, range → XYZ)
//!   that every backend executes with the same operations in the same order.
//! * [`sphere`]: the thesis's synthetic sphere (Algorithm 1) as a range frame.
//!
//! Every buffer is provided by the caller; sizes are computed up front by
//! [`plan::PlanSizes::for_rig`]. Transcendental math (through `libm`) appears
//! only in plan compilation and in the synthetic sphere, never per frame.
#![no_std]
#![forbid(unsafe_code)]

pub mod cdt;
pub mod error;
pub mod fine;
pub mod frame;
pub mod index;
pub mod packet;
pub mod plan;
pub mod rig;
pub mod sphere;

pub use error::{ExecuteError, PlanError, RigError, SeamError};
pub use index::{GridShape, PointId};
pub use plan::{PlanHeader, PlanRef, PlanSizes, PlanStorage};
pub use rig::{Mounting, Rig};
