//! The ray geometry of a rig: Ouster's sensor-frame ray model (beam
//! elevation and azimuth offset, column encoder angle, beam-origin offset)
//! and the rotation of each donut into the world frame (mounting, then the
//! motor angle), with the lever arm (the sensor origin's place off the
//! motor axis) turned with the motor. Plan compilation, the fine mesh and
//! the synthetic sphere all take their rays from here.

use glam::{DMat3, DVec3};
use heapless::Vec;

use crate::index::PointId;
use crate::limits::{MAX_BEAMS, MAX_DONUTS};
use crate::rig::ValidRig;

/// Per-beam constants of the sensor-frame ray model.
#[derive(Clone, Copy)]
struct BeamTrig {
    sin_elev: f64,
    cos_elev: f64,
    /// sin and cos of the azimuth angle `−offset`.
    sin_az: f64,
    cos_az: f64,
}

/// The sensor-frame ray model of a rig (Ouster's XYZ formulas).
pub(crate) struct SensorModel {
    beams: Vec<BeamTrig, MAX_BEAMS>,
    columns: u32,
    beam_origin_mm: f64,
}

impl SensorModel {
    pub(crate) fn new(rig: &ValidRig) -> Self {
        let mut beams = Vec::new();
        for (e, a) in rig.elevation_deg().iter().zip(rig.azimuth_offset_deg()) {
            let (sin_elev, cos_elev) = libm::sincos(e.to_radians());
            let (sin_az, cos_az) = libm::sincos(-a.to_radians());
            let _ = beams.push(BeamTrig {
                sin_elev,
                cos_elev,
                sin_az,
                cos_az,
            });
        }
        SensorModel {
            beams,
            columns: rig.columns(),
            beam_origin_mm: rig.beam_origin_offset_mm(),
        }
    }

    /// sin and cos of a raw column's encoder angle `2π − 2π c / W`.
    pub(crate) fn column_trig(&self, column: u32) -> (f64, f64) {
        let tau = core::f64::consts::TAU;
        libm::sincos(tau - tau * f64::from(column) / f64::from(self.columns))
    }

    /// Unit direction and beam origin (mm) of raw `(column, beam)` in the
    /// sensor frame: `xyz = range · dir + origin`.
    pub(crate) fn ray(&self, column: u32, beam: u32) -> (DVec3, DVec3) {
        self.ray_with(self.column_trig(column), beam)
    }

    /// [`SensorModel::ray`] with the column's `(sin, cos)` precomputed; the
    /// beam's azimuth offset is added by the angle-sum identities, so a plan
    /// needs `W + B` sine/cosine pairs instead of `W · B`.
    pub(crate) fn ray_with(&self, (se, ce): (f64, f64), beam: u32) -> (DVec3, DVec3) {
        let t = self.beams[beam as usize];
        let s = se * t.cos_az + ce * t.sin_az;
        let c = ce * t.cos_az - se * t.sin_az;
        let dir = DVec3::new(c * t.cos_elev, s * t.cos_elev, t.sin_elev);
        let n = self.beam_origin_mm;
        let origin = DVec3::new(ce * n - dir.x * n, se * n - dir.y * n, -dir.z * n);
        (dir, origin)
    }
}

/// Sensor-to-world rotation of every donut: `Rz(motor_k) · mounting`.
pub(crate) fn donut_rotations(rig: &ValidRig) -> Vec<DMat3, MAX_DONUTS> {
    let m = rig.mounting().to_mat3();
    let mut out = Vec::new();
    for &deg in rig.motor_deg() {
        let _ = out.push(DMat3::from_rotation_z(deg.to_radians()) * m);
    }
    out
}

/// The lever arm of every donut in the world frame, mm:
/// `Rz(motor_k) · lever_arm`; `None` when the rig has none (every origin
/// then stays exactly what the sensor model gives, bit for bit).
pub(crate) fn donut_lever_arms(rig: &ValidRig) -> Option<Vec<DVec3, MAX_DONUTS>> {
    let lever = DVec3::from_array(rig.lever_arm_mm());
    if lever == DVec3::ZERO {
        return None;
    }
    let mut out = Vec::new();
    for &deg in rig.motor_deg() {
        let _ = out.push(DMat3::from_rotation_z(deg.to_radians()) * lever);
    }
    Some(out)
}

/// World-frame beam origin (mm) of donut `donut`: `rotation · origin`, plus
/// the donut's lever arm where the rig has one.
#[inline]
pub(crate) fn world_origin(
    rotation: &DMat3,
    levers: Option<&Vec<DVec3, MAX_DONUTS>>,
    donut: usize,
    origin: DVec3,
) -> DVec3 {
    let o = *rotation * origin;
    match levers {
        Some(l) => o + l[donut],
        None => o,
    }
}

/// Calls `f(id, direction, origin_mm)` for every point of `rig` with its
/// world-frame unit direction and beam origin (mm, the lever arm
/// included), in `f64`: the ray model plans are built from, for simulators
/// and checks.
pub fn for_each_world_ray(rig: &ValidRig, mut f: impl FnMut(PointId, [f64; 3], [f64; 3])) {
    let shape = rig.shape();
    let model = SensorModel::new(rig);
    let rotations = donut_rotations(rig);
    let levers = donut_lever_arms(rig);
    for c in 0..shape.columns() {
        let trig = model.column_trig(c);
        for b in 0..shape.beams() {
            let (dir, origin) = model.ray_with(trig, b);
            for (d, rot) in rotations.iter().enumerate() {
                let w = *rot * dir;
                let o = world_origin(rot, levers.as_ref(), d, origin);
                f(shape.point_id(d as u32, c, b), w.to_array(), o.to_array());
            }
        }
    }
}
