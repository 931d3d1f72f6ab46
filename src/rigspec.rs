//! The rig of a recorded or live scan, resolved once and the same way by
//! every command that takes one (`mesh`, `live`, `points`): the flags beat
//! the rig file, the rig file beats the metadata, the metadata beats the
//! defaults (6 donuts 33.537° apart, the metadata's range window).

use oramg_core::rig::{ValidRig, THESIS_MOTOR_STEP_DEG};
use oramg_core::RigError;

use crate::io::metadata::SensorInfo;
use crate::io::rigfile::{MotorSpec, RigFile, RigFileError};

/// What a command's flags say about the rig; `None`: not given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RigFlags {
    /// `--donuts N`.
    pub donuts: Option<u32>,
    /// `--step-deg F`.
    pub step_deg: Option<f64>,
    /// `--motor-deg a,b,…`.
    pub motor_deg: Option<Vec<f64>>,
    /// `--min-range-mm N`.
    pub min_range_mm: Option<u32>,
    /// `--max-range-mm N`.
    pub max_range_mm: Option<u32>,
    /// `--max-range-ratio F` (0 turns the depth-discontinuity test off).
    pub max_range_ratio: Option<f64>,
}

/// Why the rig could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RigSpecError {
    /// The rig file's calibration does not fit the metadata.
    #[error("the rig of the rig file and the metadata")]
    File(#[source] RigFileError),
    /// The metadata's rig is not valid at these angles.
    #[error("the rig of the metadata")]
    Metadata(#[source] RigError),
    /// The rig with the flags' range window and ratio is not valid.
    #[error("the rig with the range limits")]
    Flags(#[source] RigError),
    /// The lever arm is out of bounds only once the metadata's
    /// lidar_to_sensor translation is added to the rig file's.
    #[error(
        "lever arm {axis}: the rig file's {file_mm} mm plus the metadata's lidar_to_sensor \
         translation ({added_mm:.3} mm along {axis} in the motor frame) is {total_mm:.3} mm, \
         outside ±{limit} mm (the limit holds for the sum)",
        limit = oramg_core::rig::MAX_LEVER_ARM_MM
    )]
    LeverArmWithTransform {
        /// `x`, `y` or `z`.
        axis: char,
        /// The rig file's component, mm.
        file_mm: f64,
        /// What the transform adds, mm.
        added_mm: f64,
        /// The sum, mm.
        total_mm: f64,
    },
}

/// The flags and the rig file of one run, applied in that order.
#[derive(Clone, Debug, Default)]
pub struct RigSpec {
    flags: RigFlags,
    file: Option<RigFile>,
}

impl RigSpec {
    /// The spec of `flags` over `file`.
    pub fn new(flags: RigFlags, file: Option<RigFile>) -> Self {
        RigSpec { flags, file }
    }

    /// The flags.
    pub fn flags(&self) -> &RigFlags {
        &self.flags
    }

    /// The rig file, if any.
    pub fn file(&self) -> Option<&RigFile> {
        self.file.as_ref()
    }

    fn file_motor(&self) -> Option<&MotorSpec> {
        self.file.as_ref().and_then(|f| f.motor.as_ref())
    }

    /// Whether the donut count is fixed by the flags (`--motor-deg`,
    /// `--donuts`) rather than left to the recording or the rig file.
    pub fn count_from_flags(&self) -> bool {
        self.flags.motor_deg.is_some() || self.flags.donuts.is_some()
    }

    /// The donuts' motor angles, degrees: `--motor-deg`; else the rig
    /// file's angles when neither `--donuts` nor `--step-deg` is given;
    /// else `--donuts` (or the rig file's count, or `default_count`)
    /// donuts `--step-deg` (or the rig file's step, or 33.537°) apart.
    pub fn angles(&self, default_count: usize) -> Vec<f64> {
        let f = &self.flags;
        if let Some(m) = &f.motor_deg {
            return m.clone();
        }
        let file = self.file_motor();
        if let (None, None, Some(m)) = (f.donuts, f.step_deg, file) {
            return m.angles_deg();
        }
        let (file_step, file_count) = match file {
            Some(MotorSpec::Step { step_deg, count }) => (Some(*step_deg), Some(*count as usize)),
            _ => (None, None),
        };
        let count = f
            .donuts
            .map(|d| d as usize)
            .or(file_count)
            .unwrap_or(default_count);
        let step = f.step_deg.or(file_step).unwrap_or(THESIS_MOTOR_STEP_DEG);
        (0..count).map(|k| k as f64 * step).collect()
    }

    /// The donut count [`RigSpec::angles`] gives when the flags or the
    /// rig file fix it (`None`: `default_count` decides).
    pub fn fixed_count(&self) -> Option<usize> {
        let f = &self.flags;
        if let Some(m) = &f.motor_deg {
            return Some(m.len());
        }
        if let Some(d) = f.donuts {
            return Some(d as usize);
        }
        match self.file_motor() {
            Some(MotorSpec::Step { count, .. }) => Some(*count as usize),
            Some(m) if f.step_deg.is_none() => Some(m.angles_deg().len()),
            _ => None,
        }
    }

    /// The rig of `info`'s sensor at `angles`: the rig file's calibration
    /// (mounting, lever arm, range window, ratio, lidar_to_sensor) where
    /// there is one, else the metadata's; then the flags' range window and
    /// depth-discontinuity ratio.
    pub fn rig(&self, info: &SensorInfo, angles: &[f64]) -> Result<ValidRig, RigSpecError> {
        let mut rig = match &self.file {
            Some(file) => file.sensor_rig(info, angles).map_err(RigSpecError::File)?,
            None => info.rig(angles).map_err(RigSpecError::Metadata)?,
        };
        let f = &self.flags;
        if let Some(r) = f.max_range_ratio {
            rig.max_range_ratio_permille = (r * 1000.0).round() as u32;
        }
        if let Some(v) = f.min_range_mm {
            rig.min_range_mm = v;
        }
        if let Some(v) = f.max_range_mm {
            rig.max_range_mm = v;
        }
        let lever = rig.lever_arm_mm;
        rig.into_valid().map_err(|e| match (e, &self.file) {
            (RigError::LeverArmInvalid { axis }, Some(file))
                if file.lidar_to_sensor && lever[axis] != file.lever_arm_mm[axis] =>
            {
                RigSpecError::LeverArmWithTransform {
                    axis: ['x', 'y', 'z'][axis.min(2)],
                    file_mm: file.lever_arm_mm[axis],
                    added_mm: lever[axis] - file.lever_arm_mm[axis],
                    total_mm: lever[axis],
                }
            }
            (e, _) => RigSpecError::Flags(e),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> RigFile {
        RigFile::parse(text, std::path::Path::new("")).unwrap()
    }

    #[test]
    fn flags_beat_the_rig_file_which_beats_the_defaults() {
        let none = RigSpec::default();
        assert_eq!(none.angles(2), vec![0.0, THESIS_MOTOR_STEP_DEG]);
        assert_eq!(none.fixed_count(), None);
        let stepped = file("[motor]\nstep_deg = 10.0\ncount = 3\n");
        let spec = RigSpec::new(RigFlags::default(), Some(stepped.clone()));
        assert_eq!(spec.angles(7), vec![0.0, 10.0, 20.0]);
        assert_eq!(spec.fixed_count(), Some(3));
        // --donuts keeps the file's step; --step-deg keeps its count.
        let flags = RigFlags {
            donuts: Some(2),
            ..RigFlags::default()
        };
        let spec = RigSpec::new(flags, Some(stepped.clone()));
        assert_eq!(spec.angles(7), vec![0.0, 10.0]);
        let flags = RigFlags {
            step_deg: Some(-5.0),
            ..RigFlags::default()
        };
        let spec = RigSpec::new(flags, Some(stepped));
        assert_eq!(spec.angles(7), vec![0.0, -5.0, -10.0]);
        // Explicit angles in the file; --motor-deg beats them.
        let angled = file("[motor]\nangles_deg = [0.0, 40.0]\n");
        let spec = RigSpec::new(RigFlags::default(), Some(angled.clone()));
        assert_eq!(
            (spec.angles(7), spec.fixed_count()),
            (vec![0.0, 40.0], Some(2))
        );
        let flags = RigFlags {
            motor_deg: Some(vec![1.0, 2.0, 3.0]),
            ..RigFlags::default()
        };
        let spec = RigSpec::new(flags, Some(angled));
        assert_eq!(
            (spec.angles(7), spec.fixed_count()),
            (vec![1.0, 2.0, 3.0], Some(3))
        );
        assert!(spec.count_from_flags());
    }
}
