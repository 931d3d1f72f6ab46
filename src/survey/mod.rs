//! Survey deliverables from a meshed scan: the watertight model
//! ([`close`]), its enclosed volume and the volume between two stations
//! ([`volume`]), cross-sections along the gallery ([`section`], with
//! their corners reconstructed where walls meet: [`corners`]) and their
//! accuracy against the simulated gallery's ground truth ([`truth`]); their
//! drawings ([`drawings`]: CSV, SVG, DXF) and PNG plots ([`plots`]).

pub mod clip;
pub mod close;
pub mod corners;
pub mod drawings;
pub mod plots;
pub mod section;
pub mod truth;
pub(crate) mod vec3;
pub mod volume;
