//! # oramg-core
//!
//! The allocation-free, `#![no_std]` heart of oramg (Overlap Removing and Mesh
//! Generation): everything that is decided once per rig, before any frame
//! arrives.
//!
//! * [`limits`]: the grid limits (beams, columns, donuts, ranges), once.
//! * [`rig`]: the rig model (beam angles, columns, motor angles, mounting)
//!   and its validation, once, into a [`ValidRig`].
//! * [`index`]: point-id packing of (donut, column, beam) with shifts and
//!   power-of-two masking; no `%` anywhere.
//! * [`geometry`]: the sensor's ray model and the donut rotations.
//! * [`cells`]: coarse cells — candidate bits, corners, byte lanes and the
//!   boundary walks.
//! * [`plan`]: compiling a valid rig into a plan — world directions and
//!   origins of every point, the keep mask (thesis Algorithm 2 generalised
//!   to any range), and the candidate triangles of every grid cell
//!   (Algorithm 3); [`fine`] then adds every seam.
//! * [`frame`]: the execute contract every backend shares — the per-frame
//!   formulas (range classification, range → XYZ, the depth test), the
//!   frame's buffers and its [`frame::FrameCounts`].
//! * [`packet`]: the Ouster packet format, checked views and the assembler.
//! * [`sphere`]: the thesis's synthetic sphere (Algorithm 1) as a range frame.
//!
//! Every buffer is provided by the caller; sizes are computed up front by
//! [`plan::PlanSizes::for_rig`]. Transcendental math (through `libm`) appears
//! only in plan compilation and in the synthetic sphere, never per frame.
//!
//! Module layering (each uses only those before it): `limits`, `error`,
//! `index`, `rig`, `geometry`, `cells`, `cdt`, `plan`, `fine`, `frame`,
//! `sphere`; `packet` uses `limits` alone.
#![no_std]
#![forbid(unsafe_code)]

pub mod cdt;
pub mod cells;
pub mod error;
pub mod fine;
pub mod frame;
pub mod geometry;
pub mod index;
pub mod limits;
pub mod packet;
pub mod plan;
pub mod rig;
pub mod scan_frame;
pub mod sphere;

pub use error::{ExecuteError, PlanError, RigError, SeamError};
pub use frame::FrameCounts;
pub use index::{GridShape, PointId};
pub use packet::{PacketError, PacketFormat, Profile};
pub use plan::{PlanHeader, PlanRef, PlanSizes, PlanStorage};
pub use rig::{Mounting, Rig, ValidRig};
