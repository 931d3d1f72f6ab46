//! The rig model: one LiDAR (beams × columns, per-beam angles) on a motor
//! that turns it between donuts.
//!
//! Frames: the sensor frame is Ouster's (x forward, z up, columns sweeping
//! clockwise seen from +z). The [`Mounting`] rotates it into the motor frame,
//! whose z axis is the motor axis; donut `k` is then rotated about that axis
//! by `motor_deg[k]`. The thesis mounts the sensor on its side
//! (X_L → −Z, Y_L → Y, Z_L → X), so it spins about a horizontal axis.
//!
//! ## Lever arm
//! A real sensor's origin is not on the motor axis: [`Rig::lever_arm_mm`]
//! is the sensor frame's origin in the motor frame (before the motor turns
//! it), so a beam origin `o` (sensor frame) of donut `k` lies at
//! `Rz(motor_k) · (lever_arm + mounting · o)`. The plan folds this into its
//! origin table: positions are exact at no per-frame cost.
//!
//! Overlap removal and the seams stay direction-based about the motor axis
//! (they use the rays' directions, which a plan knows without ranges). With
//! a lever arm a point at range `r` is seen from the motor axis displaced
//! from its ray by up to `|l_k| / r` (its donut's lever arm `l_k`, turned
//! with the motor), so two donuts' pieces disagree at a seam by up to
//! `|l_i − l_k| / r` (50 mm across the spin axis, thesis step, 5 m: 0.33°
//! between neighbours, about one column of a 1024-column sensor). Left
//! alone, that parallax folds the thin seam strips over. So overlap removal
//! widens donut `k`'s band, for the points of each later donut `i`, by
//! `2 |l_i − l_k| / R` with `R` = [`Rig::seam_parallax_range_mm`]: from
//! `R` on the pieces stay apart and every seam strip is wider than the
//! parallax moves its corners, so no seam triangle folds over; nearer, the
//! surface stays closed (the fine mesh joins the seams by the grid's
//! topology) but seam triangles may fold. Beam origins off the sensor
//! centre (`beam_origin_offset_mm`, 15.8 mm on an OS1, 27.7 mm on an OS0)
//! give the same parallax on a smaller scale — two donuts' rays that see
//! one direction start up to twice the offset apart — and widen the bands
//! by it too. With neither nothing changes. `oramg sphere --lever-arm-mm` measures it (README, *The lever
//! arm and its parallax*).

use heapless::Vec;

use crate::error::{AngleTable, RigError};
use crate::index::GridShape;
pub use crate::limits::{
    MAX_BEAMS, MAX_BEAM_ORIGIN_OFFSET_MM, MAX_COLUMNS, MAX_DONUTS, MAX_LEVER_ARM_MM, MAX_MOTOR_DEG,
    MAX_RANGE_MM, MIN_BEAMS, MIN_COLUMNS, MIN_DONUTS, MIN_RANGE_MM, MIN_RANGE_RATIO_PERMILLE,
};

/// The thesis's 16 beam elevations (thesis Figure 18), degrees, top to bottom.
pub const THESIS_ELEVATIONS_16_DEG: [f64; 16] = [
    15.38, 13.24, 11.13, 9.03, 6.94, 4.88, 2.79, 0.71, -1.45, -3.45, -5.52, -7.60, -9.70, -11.79,
    -13.91, -16.06,
];
/// The thesis's motor step between donuts, degrees.
pub const THESIS_MOTOR_STEP_DEG: f64 = 33.537;
/// The thesis's donut count.
pub const THESIS_DONUTS: u32 = 6;
/// The nine (beams, columns) configurations of the thesis's Table 7, in its
/// beams-major order.
pub const THESIS_CONFIGS: [(u32, u32); 9] = [
    (16, 1024),
    (16, 2048),
    (16, 4096),
    (32, 1024),
    (32, 2048),
    (32, 4096),
    (64, 1024),
    (64, 2048),
    (64, 4096),
];

/// Rotation from the sensor frame into the motor frame, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mounting {
    /// Rows of the 3×3 rotation matrix: `motor = rows · sensor`.
    pub rows: [[f64; 3]; 3],
}

impl Mounting {
    /// The thesis's axis change X_L → −Z, Y_L → Y, Z_L → X: the sensor spins
    /// about the horizontal motor-frame X axis, the motor turns about Z.
    pub const THESIS: Mounting = Mounting {
        rows: [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
    };
    /// No rotation: the sensor's own frame is the motor frame.
    pub const IDENTITY: Mounting = Mounting {
        rows: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    pub(crate) fn to_mat3(self) -> glam::DMat3 {
        glam::DMat3::from_cols_array_2d(&self.rows).transpose()
    }

    fn is_rotation(&self) -> bool {
        let m = self.to_mat3();
        if !m.is_finite() {
            return false;
        }
        let should_be_identity = m.transpose() * m;
        should_be_identity.abs_diff_eq(glam::DMat3::IDENTITY, 1e-9)
            && (m.determinant() - 1.0).abs() < 1e-9
    }
}

impl Default for Mounting {
    fn default() -> Self {
        Mounting::THESIS
    }
}

/// A complete description of the scanning rig, as plain data: build or edit
/// it freely, then [`Rig::validate`] it once into a [`ValidRig`], which is
/// what plan compilation, the synthetic sphere and the size queries take.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Beams per column (power of two, [`MIN_BEAMS`]..=[`MAX_BEAMS`]).
    pub beams: u32,
    /// Columns per donut (power of two, [`MIN_COLUMNS`]..=[`MAX_COLUMNS`]).
    pub columns: u32,
    /// Elevation (altitude) angle of every beam, degrees, strictly monotonic.
    pub elevation_deg: Vec<f64, MAX_BEAMS>,
    /// Azimuth offset of every beam, degrees (Ouster `beam_azimuth_angles`).
    pub azimuth_offset_deg: Vec<f64, MAX_BEAMS>,
    /// Destaggering shift of every beam, in columns: raw column `c` of beam
    /// `b` sits at column `c + column_shift[b]` of the destaggered image
    /// (Ouster `pixel_shift_by_row`). Grid neighbours are taken there.
    pub column_shift: Vec<i32, MAX_BEAMS>,
    /// Motor angle of every donut, degrees; its length is the donut count.
    pub motor_deg: Vec<f64, MAX_DONUTS>,
    /// Sensor-to-motor-frame rotation.
    pub mounting: Mounting,
    /// Distance from the lidar origin to the beam origin, mm (12.163 on gen1
    /// OS1 units, 0 for the thesis's ideal sensor).
    pub beam_origin_offset_mm: f64,
    /// The sensor frame's origin in the motor frame, mm (x, y, z; each
    /// within ±[`MAX_LEVER_ARM_MM`]): where the sensor sits off the motor
    /// axis. 0 for the thesis's ideal rig. See the module documentation.
    pub lever_arm_mm: [f64; 3],
    /// With a lever arm or beam-origin offsets: the nearest range, mm, the
    /// seams are planned for (from it on, no seam triangle folds over for
    /// the parallax); overlap removal widens each earlier donut's band by
    /// twice the two donuts' parallax at this range (their lever arms'
    /// difference plus twice the beam-origin offset). Unused when every
    /// beam starts at the sensor centre on the motor axis.
    /// [`MIN_RANGE_MM`]..=[`MAX_RANGE_MM`].
    pub seam_parallax_range_mm: u32,
    /// With a lever arm or beam-origin offsets: the range, mm, at which
    /// the seams' gaps are triangulated (where the points lie there, not
    /// along their rays' directions); 0: the seam parallax range. The
    /// synthetic sphere plans for its own radius, so its seams never fold
    /// (a real sensor's 12 mm beam-origin ring put points up to 0.7° off
    /// their directions at 1 m). 0 or [`MIN_RANGE_MM`]..=[`MAX_RANGE_MM`].
    pub seam_chart_range_mm: u32,
    /// Smallest valid range, mm (at least 1: 0 means "no return").
    pub min_range_mm: u32,
    /// Largest valid range, mm (at most [`MAX_RANGE_MM`]).
    pub max_range_mm: u32,
    /// Depth-discontinuity test: a triangle is dropped in a frame when its
    /// largest range exceeds its smallest by more than this factor, in
    /// thousandths (1500 = 1.5); 0 turns the test off. Such a triangle
    /// spans an occlusion edge (a foreground object against the wall).
    pub max_range_ratio_permille: u32,
    /// Seam triangles with an edge longer than this angle, degrees, are left
    /// out of the plan: they would span a region no donut scanned (with a
    /// single donut, its polar caps).
    pub max_seam_edge_deg: f64,
}

/// Default of [`Rig::max_range_ratio_permille`].
pub const DEFAULT_MAX_RANGE_RATIO_PERMILLE: u32 = 1500;
/// Default of [`Rig::seam_parallax_range_mm`]: 5 m.
pub const DEFAULT_SEAM_PARALLAX_RANGE_MM: u32 = 5000;
/// Default of [`Rig::max_seam_edge_deg`].
pub const DEFAULT_MAX_SEAM_EDGE_DEG: f64 = 12.0;

fn copy_table<const N: usize, T: Copy>(
    table: AngleTable,
    values: &[T],
) -> Result<Vec<T, N>, RigError> {
    Vec::from_slice(values).map_err(|()| RigError::WrongCount {
        table,
        expected: N,
        got: values.len(),
    })
}

impl Rig {
    /// A rig from explicit tables, with the thesis mounting, no beam-origin
    /// offset, no destaggering and the full valid range window. Only tables
    /// too long to hold are errors here; [`Rig::validate`] checks the rest.
    pub fn new(
        beams: u32,
        columns: u32,
        elevation_deg: &[f64],
        azimuth_offset_deg: &[f64],
        motor_deg: &[f64],
    ) -> Result<Self, RigError> {
        let elevation_deg = copy_table(AngleTable::Elevation, elevation_deg)?;
        let azimuth_offset_deg = copy_table(AngleTable::AzimuthOffset, azimuth_offset_deg)?;
        let motor_deg =
            copy_table::<MAX_DONUTS, f64>(AngleTable::Motor, motor_deg).map_err(|_| {
                RigError::DonutsOutOfRange {
                    donuts: motor_deg.len(),
                }
            })?;
        let mut column_shift = Vec::new();
        for _ in 0..azimuth_offset_deg.len() {
            // Cannot overflow: the azimuth table has at most MAX_BEAMS entries.
            let _ = column_shift.push(0);
        }
        Ok(Rig {
            beams,
            columns,
            elevation_deg,
            azimuth_offset_deg,
            column_shift,
            motor_deg,
            mounting: Mounting::THESIS,
            beam_origin_offset_mm: 0.0,
            lever_arm_mm: [0.0; 3],
            seam_parallax_range_mm: DEFAULT_SEAM_PARALLAX_RANGE_MM,
            seam_chart_range_mm: 0,
            min_range_mm: MIN_RANGE_MM,
            max_range_mm: MAX_RANGE_MM,
            max_range_ratio_permille: DEFAULT_MAX_RANGE_RATIO_PERMILLE,
            max_seam_edge_deg: DEFAULT_MAX_SEAM_EDGE_DEG,
        })
    }

    /// The thesis rig: `beams` elevations of thesis Figure 18 for 16 beams,
    /// `linspace(15.38°, −16.06°, beams)` otherwise; azimuth offsets 0;
    /// `donuts` motor angles `step_deg` apart starting at 0. Beam and donut
    /// counts the tables cannot hold are errors here; [`Rig::validate`]
    /// checks the rest.
    pub fn thesis(beams: u32, columns: u32, donuts: u32, step_deg: f64) -> Result<Self, RigError> {
        let n = beams as usize;
        if !(MIN_BEAMS..=MAX_BEAMS).contains(&n) {
            // Let the shape check give the precise error.
            GridShape::new(beams, columns, donuts)?;
            return Err(RigError::BeamsOutOfRange { beams });
        }
        if !(MIN_DONUTS..=MAX_DONUTS).contains(&(donuts as usize)) {
            return Err(RigError::DonutsOutOfRange {
                donuts: donuts as usize,
            });
        }
        let mut elevation = [0.0f64; MAX_BEAMS];
        thesis_elevations_into(&mut elevation[..n]);
        let azimuth = [0.0f64; MAX_BEAMS];
        let mut motor = [0.0f64; MAX_DONUTS];
        for (k, m) in motor.iter_mut().take(donuts as usize).enumerate() {
            *m = k as f64 * step_deg;
        }
        Rig::new(
            beams,
            columns,
            &elevation[..n],
            &azimuth[..n],
            &motor[..donuts as usize],
        )
    }

    /// The thesis's default 6-donut rig with its 33.537° step.
    pub fn thesis_default(beams: u32, columns: u32) -> Result<Self, RigError> {
        Rig::thesis(beams, columns, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG)
    }

    /// Number of donuts (motor angles).
    pub fn donuts(&self) -> u32 {
        self.motor_deg.len() as u32
    }

    /// Fills `column_shift` from the azimuth offsets: the shift that moves
    /// each beam's raw column onto the column whose encoder angle matches its
    /// true azimuth (`round(offset · columns / 360)`). Use metadata's
    /// `pixel_shift_by_row` instead where the sensor provides it.
    pub fn derive_column_shift_from_azimuths(&mut self) {
        self.column_shift.clear();
        for &az in &self.azimuth_offset_deg {
            let shift = libm::round(az * f64::from(self.columns) / 360.0);
            let shift = if shift.is_finite() { shift as i32 } else { 0 };
            let _ = self.column_shift.push(shift);
        }
    }

    /// Checks every field once; the first problem found is returned. The
    /// [`ValidRig`] is a checked copy whose fields can no longer change.
    pub fn validate(&self) -> Result<ValidRig, RigError> {
        let shape = self.check()?;
        Ok(ValidRig {
            rig: self.clone(),
            shape,
        })
    }

    /// [`Rig::validate`] without the copy.
    pub fn into_valid(self) -> Result<ValidRig, RigError> {
        let shape = self.check()?;
        Ok(ValidRig { rig: self, shape })
    }

    fn check(&self) -> Result<GridShape, RigError> {
        let shape = GridShape::new(self.beams, self.columns, self.motor_deg.len() as u32)?;
        let beams = self.beams as usize;
        for (table, got) in [
            (AngleTable::Elevation, self.elevation_deg.len()),
            (AngleTable::AzimuthOffset, self.azimuth_offset_deg.len()),
            (AngleTable::ColumnShift, self.column_shift.len()),
        ] {
            if got != beams {
                return Err(RigError::WrongCount {
                    table,
                    expected: beams,
                    got,
                });
            }
        }
        for (table, values) in [
            (AngleTable::Elevation, &self.elevation_deg[..]),
            (AngleTable::AzimuthOffset, &self.azimuth_offset_deg[..]),
            (AngleTable::Motor, &self.motor_deg[..]),
        ] {
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(RigError::NonFiniteAngle { table, index });
            }
        }
        if let Some(index) = self.motor_deg.iter().position(|a| a.abs() > MAX_MOTOR_DEG) {
            return Err(RigError::MotorAngleOutOfRange { index });
        }
        if let Some(index) = self.elevation_deg.iter().position(|e| e.abs() >= 90.0) {
            return Err(RigError::ElevationOutOfRange { index });
        }
        let e = &self.elevation_deg;
        let descending = e[1] < e[0];
        for i in 1..beams {
            let ok = if descending {
                e[i] < e[i - 1]
            } else {
                e[i] > e[i - 1]
            };
            if !ok {
                return Err(RigError::ElevationNotMonotonic { index: i });
            }
        }
        if let Some(index) = self.azimuth_offset_deg.iter().position(|a| a.abs() > 180.0) {
            return Err(RigError::AzimuthOffsetOutOfRange { index });
        }
        for (beam, &shift) in self.column_shift.iter().enumerate() {
            if shift.unsigned_abs() >= self.columns {
                return Err(RigError::ColumnShiftOutOfRange { beam, shift });
            }
        }
        let n = self.beam_origin_offset_mm;
        if !n.is_finite() || !(0.0..MAX_BEAM_ORIGIN_OFFSET_MM).contains(&n) {
            return Err(RigError::BeamOriginOffsetInvalid);
        }
        if let Some(axis) = self
            .lever_arm_mm
            .iter()
            .position(|l| !(l.is_finite() && l.abs() <= MAX_LEVER_ARM_MM))
        {
            return Err(RigError::LeverArmInvalid { axis });
        }
        if !(MIN_RANGE_MM..=MAX_RANGE_MM).contains(&self.seam_parallax_range_mm) {
            return Err(RigError::ParallaxRangeInvalid {
                range_mm: self.seam_parallax_range_mm,
            });
        }
        if self.seam_chart_range_mm > MAX_RANGE_MM {
            return Err(RigError::ParallaxRangeInvalid {
                range_mm: self.seam_chart_range_mm,
            });
        }
        if self.min_range_mm < MIN_RANGE_MM
            || self.min_range_mm > self.max_range_mm
            || self.max_range_mm > MAX_RANGE_MM
        {
            return Err(RigError::RangeLimitsInvalid {
                min_mm: self.min_range_mm,
                max_mm: self.max_range_mm,
            });
        }
        if self.max_range_ratio_permille != 0
            && self.max_range_ratio_permille < MIN_RANGE_RATIO_PERMILLE
        {
            return Err(RigError::RangeRatioInvalid {
                permille: self.max_range_ratio_permille,
            });
        }
        let edge = self.max_seam_edge_deg;
        if !(edge.is_finite() && edge > 0.0 && edge <= 180.0) {
            return Err(RigError::SeamEdgeLimitInvalid);
        }
        if !self.mounting.is_rotation() {
            return Err(RigError::MountingNotRotation);
        }
        Ok(shape)
    }
}

/// A rig that passed [`Rig::validate`]: its fields are private, so it stays
/// valid, and everything downstream (plans, seams, the synthetic sphere,
/// buffer sizes) takes it without checking again.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidRig {
    rig: Rig,
    shape: GridShape,
}

impl ValidRig {
    /// The grid shape (beams × columns per donut, donuts).
    pub fn shape(&self) -> GridShape {
        self.shape
    }
    /// Beams per column.
    pub fn beams(&self) -> u32 {
        self.rig.beams
    }
    /// Columns per donut.
    pub fn columns(&self) -> u32 {
        self.rig.columns
    }
    /// Number of donuts (motor angles).
    pub fn donuts(&self) -> u32 {
        self.shape.donuts()
    }
    /// Elevation of every beam, degrees (strictly monotonic).
    pub fn elevation_deg(&self) -> &[f64] {
        &self.rig.elevation_deg
    }
    /// Azimuth offset of every beam, degrees.
    pub fn azimuth_offset_deg(&self) -> &[f64] {
        &self.rig.azimuth_offset_deg
    }
    /// Destaggering shift of every beam, columns (see [`Rig::column_shift`]).
    pub fn column_shift(&self) -> &[i32] {
        &self.rig.column_shift
    }
    /// Motor angle of every donut, degrees.
    pub fn motor_deg(&self) -> &[f64] {
        &self.rig.motor_deg
    }
    /// Sensor-to-motor-frame rotation.
    pub fn mounting(&self) -> Mounting {
        self.rig.mounting
    }
    /// Lidar origin to beam origin, mm.
    pub fn beam_origin_offset_mm(&self) -> f64 {
        self.rig.beam_origin_offset_mm
    }
    /// The sensor frame's origin in the motor frame, mm.
    pub fn lever_arm_mm(&self) -> [f64; 3] {
        self.rig.lever_arm_mm
    }
    /// The nearest range the seams are planned for with a lever arm, mm.
    pub fn seam_parallax_range_mm(&self) -> u32 {
        self.rig.seam_parallax_range_mm
    }
    /// The range the seams' gaps are triangulated at, mm
    /// ([`Rig::seam_chart_range_mm`], its 0 resolved).
    pub fn seam_chart_range_mm(&self) -> u32 {
        match self.rig.seam_chart_range_mm {
            0 => self.rig.seam_parallax_range_mm,
            r => r,
        }
    }
    /// Smallest valid range, mm.
    pub fn min_range_mm(&self) -> u32 {
        self.rig.min_range_mm
    }
    /// Largest valid range, mm.
    pub fn max_range_mm(&self) -> u32 {
        self.rig.max_range_mm
    }
    /// The depth-discontinuity ratio, ‰ (0: off).
    pub fn max_range_ratio_permille(&self) -> u32 {
        self.rig.max_range_ratio_permille
    }
    /// The seam edge limit, degrees.
    pub fn max_seam_edge_deg(&self) -> f64 {
        self.rig.max_seam_edge_deg
    }
    /// Smallest and largest beam elevation, degrees.
    pub fn elevation_span_deg(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &e in &self.rig.elevation_deg {
            lo = lo.min(e);
            hi = hi.max(e);
        }
        (lo, hi)
    }
    /// The plain description (to copy and edit, then validate again).
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
    /// The plain description, moved out.
    pub fn into_rig(self) -> Rig {
        self.rig
    }
}

impl TryFrom<Rig> for ValidRig {
    type Error = RigError;
    fn try_from(rig: Rig) -> Result<Self, RigError> {
        rig.into_valid()
    }
}

impl From<ValidRig> for Rig {
    fn from(rig: ValidRig) -> Self {
        rig.rig
    }
}

/// Writes the thesis elevations for `out.len()` beams: the Figure 18 table
/// for 16 beams, `linspace(15.38, −16.06, n)` otherwise.
pub fn thesis_elevations_into(out: &mut [f64]) {
    let n = out.len();
    if n == THESIS_ELEVATIONS_16_DEG.len() {
        out.copy_from_slice(&THESIS_ELEVATIONS_16_DEG);
        return;
    }
    let (top, bottom) = (15.38, -16.06);
    for (i, e) in out.iter_mut().enumerate() {
        *e = if n == 1 {
            top
        } else {
            top + (bottom - top) * (i as f64) / ((n - 1) as f64)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig() -> Rig {
        Rig::thesis_default(16, 1024).unwrap()
    }

    #[test]
    fn thesis_rig_is_valid() {
        let r = rig();
        assert_eq!(r.donuts(), 6);
        assert_eq!(r.elevation_deg[0], 15.38);
        assert_eq!(r.elevation_deg[15], -16.06);
        assert!((r.motor_deg[5] - 5.0 * 33.537).abs() < 1e-12);
        let r64 = Rig::thesis_default(64, 4096).unwrap();
        assert_eq!(r64.elevation_deg[0], 15.38);
        assert!((r64.elevation_deg[63] + 16.06).abs() < 1e-12);
    }

    #[test]
    fn every_bad_field_has_its_error() {
        let mut r = rig();
        r.elevation_deg[3] = f64::NAN;
        assert_eq!(
            r.validate(),
            Err(RigError::NonFiniteAngle {
                table: AngleTable::Elevation,
                index: 3
            })
        );
        let mut r = rig();
        r.azimuth_offset_deg[2] = f64::INFINITY;
        assert_eq!(
            r.validate(),
            Err(RigError::NonFiniteAngle {
                table: AngleTable::AzimuthOffset,
                index: 2
            })
        );
        let mut r = rig();
        r.motor_deg[2] = 1e308;
        assert_eq!(
            r.validate(),
            Err(RigError::MotorAngleOutOfRange { index: 2 })
        );
        r.motor_deg[2] = -MAX_MOTOR_DEG;
        assert!(r.validate().is_ok());
        let mut r = rig();
        r.motor_deg[1] = f64::NEG_INFINITY;
        assert_eq!(
            r.validate(),
            Err(RigError::NonFiniteAngle {
                table: AngleTable::Motor,
                index: 1
            })
        );
        let mut r = rig();
        r.elevation_deg.pop();
        assert_eq!(
            r.validate(),
            Err(RigError::WrongCount {
                table: AngleTable::Elevation,
                expected: 16,
                got: 15
            })
        );
        let mut r = rig();
        r.column_shift.pop();
        assert!(matches!(
            r.validate(),
            Err(RigError::WrongCount {
                table: AngleTable::ColumnShift,
                ..
            })
        ));
        let mut r = rig();
        r.elevation_deg[0] = 90.0;
        assert_eq!(
            r.validate(),
            Err(RigError::ElevationOutOfRange { index: 0 })
        );
        let mut r = rig();
        r.elevation_deg[5] = r.elevation_deg[4];
        assert_eq!(
            r.validate(),
            Err(RigError::ElevationNotMonotonic { index: 5 })
        );
        let mut r = rig();
        r.azimuth_offset_deg[7] = 181.0;
        assert_eq!(
            r.validate(),
            Err(RigError::AzimuthOffsetOutOfRange { index: 7 })
        );
        let mut r = rig();
        r.column_shift[4] = -1024;
        assert_eq!(
            r.validate(),
            Err(RigError::ColumnShiftOutOfRange {
                beam: 4,
                shift: -1024
            })
        );
        for bad in [f64::NAN, -1.0, 1000.0] {
            let mut r = rig();
            r.beam_origin_offset_mm = bad;
            assert_eq!(r.validate(), Err(RigError::BeamOriginOffsetInvalid));
        }
        for (min_mm, max_mm) in [(0, 100), (200, 100), (1, MAX_RANGE_MM + 1)] {
            let mut r = rig();
            r.min_range_mm = min_mm;
            r.max_range_mm = max_mm;
            assert_eq!(
                r.validate(),
                Err(RigError::RangeLimitsInvalid { min_mm, max_mm })
            );
        }
        let mut r = rig();
        r.max_range_ratio_permille = 999;
        assert_eq!(
            r.validate(),
            Err(RigError::RangeRatioInvalid { permille: 999 })
        );
        r.max_range_ratio_permille = 0;
        r.validate().unwrap();
        for bad in [0.0, -1.0, 181.0, f64::NAN] {
            let mut r = rig();
            r.max_seam_edge_deg = bad;
            assert_eq!(r.validate(), Err(RigError::SeamEdgeLimitInvalid));
        }
        for (axis, bad) in [(0, f64::NAN), (1, 1000.5), (2, f64::NEG_INFINITY)] {
            let mut r = rig();
            r.lever_arm_mm[axis] = bad;
            assert_eq!(r.validate(), Err(RigError::LeverArmInvalid { axis }));
        }
        for bad in [0, MAX_RANGE_MM + 1] {
            let mut r = rig();
            r.seam_parallax_range_mm = bad;
            assert_eq!(
                r.validate(),
                Err(RigError::ParallaxRangeInvalid { range_mm: bad })
            );
        }
        // The seam chart range: 0 is the parallax range, past 20 bits an
        // error.
        let mut r = rig();
        r.seam_parallax_range_mm = 4000;
        assert_eq!(r.clone().validate().unwrap().seam_chart_range_mm(), 4000);
        r.seam_chart_range_mm = 1000;
        assert_eq!(r.clone().validate().unwrap().seam_chart_range_mm(), 1000);
        r.seam_chart_range_mm = MAX_RANGE_MM + 1;
        assert_eq!(
            r.validate(),
            Err(RigError::ParallaxRangeInvalid {
                range_mm: MAX_RANGE_MM + 1
            })
        );
        let mut r = rig();
        r.lever_arm_mm = [-MAX_LEVER_ARM_MM, 50.0, MAX_LEVER_ARM_MM];
        assert_eq!(r.validate().unwrap().lever_arm_mm(), r.lever_arm_mm);
        let mut r = rig();
        r.mounting.rows[0][0] = 2.0;
        assert_eq!(r.validate(), Err(RigError::MountingNotRotation));
        // The order oramg.h documents for a mount: lever arm, parallax
        // range, rotation (each fault reported only once those before it
        // are right).
        let mut r = rig();
        r.mounting.rows[0][0] = 2.0;
        r.seam_parallax_range_mm = 0;
        r.lever_arm_mm[2] = 1500.0;
        assert_eq!(r.validate(), Err(RigError::LeverArmInvalid { axis: 2 }));
        r.lever_arm_mm[2] = 0.0;
        assert_eq!(
            r.validate(),
            Err(RigError::ParallaxRangeInvalid { range_mm: 0 })
        );
        r.seam_parallax_range_mm = DEFAULT_SEAM_PARALLAX_RANGE_MM;
        assert_eq!(r.validate(), Err(RigError::MountingNotRotation));
        let mut r = rig();
        // A reflection is orthonormal but not a rotation.
        r.mounting = Mounting {
            rows: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
        };
        assert_eq!(r.validate(), Err(RigError::MountingNotRotation));
        let mut r = rig();
        r.beams = 12;
        assert_eq!(
            r.validate(),
            Err(RigError::BeamsNotPowerOfTwo { beams: 12 })
        );
        let mut r = rig();
        r.motor_deg.clear();
        assert_eq!(r.validate(), Err(RigError::DonutsOutOfRange { donuts: 0 }));
    }

    #[test]
    fn constructors_reject_oversized_tables() {
        let too_many = [0.0; 65];
        assert_eq!(
            Rig::new(16, 1024, &[0.0; 16], &[0.0; 16], &too_many),
            Err(RigError::DonutsOutOfRange { donuts: 65 })
        );
        assert_eq!(
            Rig::new(16, 1024, &[0.0; 129], &[0.0; 16], &[0.0]),
            Err(RigError::WrongCount {
                table: AngleTable::Elevation,
                expected: 128,
                got: 129
            })
        );
        assert_eq!(
            Rig::thesis(16, 1024, 0, 30.0),
            Err(RigError::DonutsOutOfRange { donuts: 0 })
        );
        assert_eq!(
            Rig::thesis(3, 1024, 6, 30.0),
            Err(RigError::BeamsNotPowerOfTwo { beams: 3 })
        );
        assert_eq!(
            Rig::thesis(256, 1024, 6, 30.0),
            Err(RigError::BeamsOutOfRange { beams: 256 })
        );
    }

    #[test]
    fn constructors_leave_validation_to_validate() {
        // A power-of-two error in the columns is found by `validate`, once.
        let r = Rig::thesis(16, 1000, 6, 30.0).unwrap();
        assert_eq!(
            r.validate(),
            Err(RigError::ColumnsNotPowerOfTwo { columns: 1000 })
        );
        let r = Rig::new(16, 1024, &[0.0; 16], &[0.0; 16], &[0.0]).unwrap();
        assert_eq!(
            r.validate(),
            Err(RigError::ElevationNotMonotonic { index: 1 })
        );
    }

    #[test]
    fn a_valid_rig_reads_back_its_description() {
        let mut r = rig();
        r.column_shift[3] = -7;
        r.min_range_mm = 300;
        r.max_range_ratio_permille = 0;
        let v = r.validate().unwrap();
        assert_eq!(v.shape(), GridShape::new(16, 1024, 6).unwrap());
        assert_eq!((v.beams(), v.columns(), v.donuts()), (16, 1024, 6));
        assert_eq!(v.elevation_deg(), &r.elevation_deg[..]);
        assert_eq!(v.azimuth_offset_deg(), &r.azimuth_offset_deg[..]);
        assert_eq!(v.column_shift()[3], -7);
        assert_eq!(v.motor_deg(), &r.motor_deg[..]);
        assert_eq!(v.mounting(), Mounting::THESIS);
        assert_eq!((v.min_range_mm(), v.max_range_mm()), (300, MAX_RANGE_MM));
        assert_eq!(v.max_range_ratio_permille(), 0);
        assert_eq!(v.max_seam_edge_deg(), DEFAULT_MAX_SEAM_EDGE_DEG);
        assert_eq!(v.beam_origin_offset_mm(), 0.0);
        assert_eq!(v.elevation_span_deg(), (-16.06, 15.38));
        assert_eq!(v.rig(), &r);
        assert_eq!(ValidRig::try_from(r.clone()), Ok(v.clone()));
        assert_eq!(Rig::from(v), r);
        let mut bad = r;
        bad.beams = 12;
        assert_eq!(
            ValidRig::try_from(bad),
            Err(RigError::BeamsNotPowerOfTwo { beams: 12 })
        );
    }

    /// `value` formatted into a fixed buffer (no allocation in core).
    fn text(value: impl core::fmt::Display) -> heapless::String<160> {
        use core::fmt::Write;
        let mut s = heapless::String::new();
        write!(s, "{value}").unwrap();
        s
    }

    #[test]
    fn messages_quote_the_limits() {
        let beams = text(RigError::BeamsOutOfRange { beams: 4 });
        assert!(beams.ends_with(text(format_args!("{MIN_BEAMS}..={MAX_BEAMS}")).as_str()));
        let columns = text(RigError::ColumnsOutOfRange { columns: 4 });
        assert!(columns.ends_with(text(format_args!("{MIN_COLUMNS}..={MAX_COLUMNS}")).as_str()));
        let donuts = text(RigError::DonutsOutOfRange { donuts: 65 });
        assert!(donuts.ends_with(text(format_args!("{MIN_DONUTS}..={MAX_DONUTS}")).as_str()));
        let window = text(RigError::RangeLimitsInvalid {
            min_mm: 0,
            max_mm: 1,
        });
        assert!(window.ends_with(text(format_args!("<= {MAX_RANGE_MM}")).as_str()));
        let ratio = text(RigError::RangeRatioInvalid { permille: 5 });
        assert!(ratio.ends_with(text(format_args!("{MIN_RANGE_RATIO_PERMILLE}‰")).as_str()));
    }

    #[test]
    fn derived_shift_follows_azimuth_offsets() {
        let mut r = rig();
        r.azimuth_offset_deg[0] = 3.164;
        r.azimuth_offset_deg[1] = -1.05;
        r.derive_column_shift_from_azimuths();
        assert_eq!(r.column_shift[0], 9); // 3.164 * 1024 / 360 = 9.0
        assert_eq!(r.column_shift[1], -3);
        assert_eq!(r.column_shift[2], 0);
        r.validate().unwrap();
    }
}
