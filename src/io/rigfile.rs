//! The rig calibration file, `rig.toml`: one file that says how a physical
//! rig is built — which sensor (its metadata file, or its host for
//! `oramg live`), how it is mounted on the motor, where its origin sits off
//! the motor axis (the lever arm), the motor angles, the range window and
//! the depth-discontinuity ratio.
//!
//! ```toml
//! metadata = "os1-16.json"          # relative to this file
//! sensor = "os-122239000672.local"  # the sensor's host, for `oramg live`
//! lever_arm_mm = [50.0, 0.0, 0.0]   # sensor origin in the motor frame, mm
//! seam_parallax_range_mm = 5000     # seams planned for the parallax from here on
//! max_range_ratio = 1.5             # 0 turns the test off
//! lidar_to_sensor = true            # apply the metadata's transform
//!
//! [mounting]
//! preset = "thesis"                 # or rows = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
//!
//! [motor]
//! step_deg = 33.537                 # with count; or angles_deg = [0, 33.5, …]
//! count = 6
//!
//! [range]
//! min_mm = 300
//! max_mm = 120000
//! ```
//!
//! Every field is optional; an unknown field, a field of the wrong type, a
//! non-finite number, a value out of range or two fields that contradict
//! each other (`motor.step_deg` with `motor.angles_deg`, `mounting.preset`
//! with `mounting.rows`) is an error naming the field. What a field does
//! not say is left to the command (its flags and their defaults); a
//! command's flag beats the file.
//!
//! With `lidar_to_sensor` (the default) the metadata's
//! `lidar_to_sensor_transform` is applied as the Ouster SDK applies it:
//! the SDK's XYZ, `(range − n) · direction + n · (cos θ, sin θ, 0)` in the
//! lidar frame, is turned by the transform's rotation and moved by its
//! translation (mm) into the sensor frame, the frame the mounting and the
//! lever arm are measured in. The plan folds both into its tables
//! ([`SensorInfo::rig_in_sensor_frame`]): the mounting becomes
//! `mounting · R` and the lever arm `lever_arm + mounting · t`, so it costs
//! nothing per frame.

use std::path::{Path, PathBuf};

use oramg_core::rig::{Mounting, Rig, MAX_DONUTS, MAX_LEVER_ARM_MM, MAX_RANGE_MM, MIN_RANGE_MM};
use oramg_core::RigError;
use serde::Deserialize;

use super::metadata::{MetadataError, SensorInfo};

/// Why a rig file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RigFileError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not TOML, has an unknown field or a field of the wrong
    /// type.
    #[error("rig file: {}{message}", at(.field))]
    Toml {
        /// The field's path, e.g. `motor.count` (empty for a syntax error).
        field: String,
        /// What the TOML reader found (with the line for syntax errors).
        message: String,
    },
    /// A field has an impossible value, or contradicts another.
    #[error("rig file: '{field}': {why}")]
    Invalid {
        /// The field, e.g. `motor.angles_deg`.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
    /// The metadata file the rig file names could not be used.
    #[error("rig file: metadata {path}: {source}")]
    Metadata {
        /// The metadata file (resolved against the rig file's folder).
        path: PathBuf,
        /// Why.
        #[source]
        source: MetadataError,
    },
    /// The rig the file describes is not valid.
    #[error("rig file: the rig is not valid: {0}")]
    Rig(#[from] RigError),
}

fn at(field: &str) -> String {
    if field.is_empty() || field == "." {
        String::new()
    } else {
        format!("'{field}': ")
    }
}

fn invalid(field: &'static str, why: impl Into<String>) -> RigFileError {
    RigFileError::Invalid {
        field,
        why: why.into(),
    }
}

/// The file as written (every field optional, nothing else allowed).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRigFile {
    metadata: Option<PathBuf>,
    sensor: Option<String>,
    lever_arm_mm: Option<[f64; 3]>,
    seam_parallax_range_mm: Option<u32>,
    max_range_ratio: Option<f64>,
    lidar_to_sensor: Option<bool>,
    mounting: Option<RawMounting>,
    motor: Option<RawMotor>,
    range: Option<RawRange>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMounting {
    preset: Option<String>,
    rows: Option<[[f64; 3]; 3]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMotor {
    step_deg: Option<f64>,
    count: Option<u32>,
    angles_deg: Option<Vec<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRange {
    min_mm: Option<u32>,
    max_mm: Option<u32>,
}

/// The motor angles a rig file gives.
#[derive(Clone, Debug, PartialEq)]
pub enum MotorSpec {
    /// `count` donuts `step_deg` apart, the first at 0°.
    Step {
        /// Degrees between donuts.
        step_deg: f64,
        /// Donuts, 1..=64.
        count: u32,
    },
    /// One angle per donut, degrees.
    Angles(Vec<f64>),
}

impl MotorSpec {
    /// The motor angle of every donut, degrees.
    pub fn angles_deg(&self) -> Vec<f64> {
        match self {
            MotorSpec::Step { step_deg, count } => {
                (0..*count).map(|k| f64::from(k) * step_deg).collect()
            }
            MotorSpec::Angles(a) => a.clone(),
        }
    }
}

/// A checked rig file. Fields the file leaves out are `None` (the command
/// decides); the mounting defaults to the thesis's, the lever arm to 0 and
/// `lidar_to_sensor` to true.
#[derive(Clone, Debug, PartialEq)]
pub struct RigFile {
    /// The sensor metadata file, resolved against the rig file's folder.
    pub metadata: Option<PathBuf>,
    /// The sensor's host (name or address), as `oramg live --sensor` takes
    /// it: where `live` fetches the metadata from and listens to. The other
    /// commands do not use it.
    pub sensor: Option<String>,
    /// Sensor-to-motor-frame rotation.
    pub mounting: Mounting,
    /// The sensor frame's origin in the motor frame, mm (x, y, z).
    pub lever_arm_mm: [f64; 3],
    /// The nearest range the seams are planned for with a lever arm, mm
    /// ([`Rig::seam_parallax_range_mm`]).
    pub seam_parallax_range_mm: Option<u32>,
    /// The motor angles, if the file gives them.
    pub motor: Option<MotorSpec>,
    /// Smallest valid range, mm.
    pub min_range_mm: Option<u32>,
    /// Largest valid range, mm.
    pub max_range_mm: Option<u32>,
    /// The depth-discontinuity ratio, ‰ (0: off).
    pub max_range_ratio_permille: Option<u32>,
    /// Whether the metadata's `lidar_to_sensor_transform` is applied.
    pub lidar_to_sensor: bool,
}

fn finite(field: &'static str, v: f64) -> Result<f64, RigFileError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, format!("{v} is not a finite number")))
    }
}

impl RigFile {
    /// Reads and checks `path`; a relative `metadata` path is taken
    /// relative to the folder `path` is in.
    pub fn load(path: &Path) -> Result<Self, RigFileError> {
        let text = crate::io::read_text(path).map_err(|source| RigFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new(""));
        Self::parse(&text, base)
    }

    /// Parses and checks rig-file text; a relative `metadata` path is
    /// resolved against `base_dir`.
    pub fn parse(text: &str, base_dir: &Path) -> Result<Self, RigFileError> {
        let de = toml::Deserializer::parse(text).map_err(|e| RigFileError::Toml {
            field: String::new(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let raw: RawRigFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            RigFileError::Toml {
                field,
                message: inner.message().trim_end().to_owned(),
            }
        })?;
        Self::check(raw, base_dir)
    }

    fn check(raw: RawRigFile, base_dir: &Path) -> Result<Self, RigFileError> {
        if raw.sensor.as_deref().is_some_and(|s| s.trim().is_empty()) {
            return Err(invalid("sensor", "an empty host"));
        }
        if raw.metadata.as_deref() == Some(Path::new("")) {
            return Err(invalid("metadata", "an empty path"));
        }
        let m = raw.mounting.unwrap_or_default();
        let mounting = match (m.preset.as_deref(), m.rows) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "mounting.rows",
                    "give mounting.preset or mounting.rows, not both",
                ))
            }
            (Some("thesis") | None, None) => Mounting::THESIS,
            (Some("identity"), None) => Mounting::IDENTITY,
            (Some(other), None) => {
                return Err(invalid(
                    "mounting.preset",
                    format!("'{other}' is not 'thesis' or 'identity'"),
                ))
            }
            (None, Some(rows)) => {
                for v in rows.iter().flatten() {
                    finite("mounting.rows", *v)?;
                }
                let mounting = Mounting { rows };
                // The core's own rotation test, on a rig that differs in
                // nothing else from a valid one.
                let mut probe = Rig::thesis_default(16, 1024).map_err(RigFileError::Rig)?;
                probe.mounting = mounting;
                if probe.validate() == Err(RigError::MountingNotRotation) {
                    return Err(invalid(
                        "mounting.rows",
                        "not a proper rotation (orthonormal within 1e-9, determinant +1)",
                    ));
                }
                mounting
            }
        };
        let lever_arm_mm = raw.lever_arm_mm.unwrap_or([0.0; 3]);
        for v in lever_arm_mm {
            finite("lever_arm_mm", v)?;
            if v.abs() > MAX_LEVER_ARM_MM {
                return Err(invalid(
                    "lever_arm_mm",
                    format!("{v} mm is beyond ±{MAX_LEVER_ARM_MM} mm"),
                ));
            }
        }
        let motor = match raw.motor.unwrap_or_default() {
            RawMotor {
                step_deg: Some(_),
                angles_deg: Some(_),
                ..
            }
            | RawMotor {
                count: Some(_),
                angles_deg: Some(_),
                ..
            } => {
                return Err(invalid(
                    "motor.angles_deg",
                    "give motor.step_deg and motor.count, or motor.angles_deg, not both",
                ))
            }
            RawMotor {
                step_deg: None,
                count: None,
                angles_deg: None,
            } => None,
            RawMotor {
                angles_deg: Some(a),
                ..
            } => {
                if a.is_empty() || a.len() > MAX_DONUTS {
                    return Err(invalid(
                        "motor.angles_deg",
                        format!("{} angles; a rig has 1..={MAX_DONUTS} donuts", a.len()),
                    ));
                }
                for v in &a {
                    finite("motor.angles_deg", *v)?;
                }
                Some(MotorSpec::Angles(a))
            }
            RawMotor {
                step_deg: Some(step_deg),
                count: Some(count),
                ..
            } => {
                finite("motor.step_deg", step_deg)?;
                if !(1..=MAX_DONUTS as u32).contains(&count) {
                    return Err(invalid(
                        "motor.count",
                        format!("{count} donuts; a rig has 1..={MAX_DONUTS}"),
                    ));
                }
                Some(MotorSpec::Step { step_deg, count })
            }
            RawMotor { step_deg: None, .. } => {
                return Err(invalid(
                    "motor.step_deg",
                    "motor.count needs motor.step_deg",
                ))
            }
            RawMotor { count: None, .. } => {
                return Err(invalid("motor.count", "motor.step_deg needs motor.count"))
            }
        };
        let range = raw.range.unwrap_or_default();
        for (field, v) in [
            ("range.min_mm", range.min_mm),
            ("range.max_mm", range.max_mm),
            ("seam_parallax_range_mm", raw.seam_parallax_range_mm),
        ] {
            if let Some(v) = v {
                if !(MIN_RANGE_MM..=MAX_RANGE_MM).contains(&v) {
                    return Err(invalid(
                        field,
                        format!("{v} mm is not in {MIN_RANGE_MM}..={MAX_RANGE_MM}"),
                    ));
                }
            }
        }
        if let (Some(lo), Some(hi)) = (range.min_mm, range.max_mm) {
            if lo > hi {
                return Err(invalid(
                    "range.max_mm",
                    format!("{hi} mm is below range.min_mm ({lo} mm)"),
                ));
            }
        }
        let max_range_ratio_permille = match raw.max_range_ratio {
            None => None,
            Some(r) => {
                finite("max_range_ratio", r)?;
                if !(r == 0.0 || (1.0..=4000.0).contains(&r)) {
                    return Err(invalid(
                        "max_range_ratio",
                        format!("{r} is not 0 (off) or a factor from 1 to 4000"),
                    ));
                }
                Some((r * 1000.0).round() as u32)
            }
        };
        Ok(RigFile {
            metadata: raw.metadata.map(|p| base_dir.join(p)),
            sensor: raw.sensor,
            mounting,
            lever_arm_mm,
            seam_parallax_range_mm: raw.seam_parallax_range_mm,
            motor,
            min_range_mm: range.min_mm,
            max_range_mm: range.max_mm,
            max_range_ratio_permille,
            lidar_to_sensor: raw.lidar_to_sensor.unwrap_or(true),
        })
    }

    /// The motor angles the file gives, degrees (`None`: it gives none).
    pub fn motor_deg(&self) -> Option<Vec<f64>> {
        self.motor.as_ref().map(MotorSpec::angles_deg)
    }

    /// Reads the metadata file the rig file names (`None`: it names none).
    pub fn sensor_info(&self) -> Result<Option<SensorInfo>, RigFileError> {
        let Some(path) = &self.metadata else {
            return Ok(None);
        };
        let text = crate::io::read_text(path).map_err(|source| RigFileError::Io {
            path: path.clone(),
            source,
        })?;
        SensorInfo::from_json(&text)
            .map(Some)
            .map_err(|source| RigFileError::Metadata {
                path: path.clone(),
                source,
            })
    }

    /// Sets what the file says on `rig`: the mounting, the lever arm and,
    /// where given, the range window and the depth-discontinuity ratio (the
    /// motor angles and the sensor are the caller's: see
    /// [`RigFile::sensor_rig`]). Not validated.
    pub fn apply(&self, rig: &mut Rig) {
        rig.mounting = self.mounting;
        rig.lever_arm_mm = self.lever_arm_mm;
        if let Some(v) = self.seam_parallax_range_mm {
            rig.seam_parallax_range_mm = v;
        }
        if let Some(v) = self.min_range_mm {
            rig.min_range_mm = v;
        }
        if let Some(v) = self.max_range_mm {
            rig.max_range_mm = v;
        }
        if let Some(v) = self.max_range_ratio_permille {
            rig.max_range_ratio_permille = v;
        }
    }

    /// The rig of `sensor` on this file's rig at `motor_deg`: the sensor's
    /// beams, in the sensor frame where [`RigFile::lidar_to_sensor`] (else
    /// the lidar frame), with everything [`RigFile::apply`] sets. Not yet
    /// validated.
    pub fn sensor_rig(&self, sensor: &SensorInfo, motor_deg: &[f64]) -> Result<Rig, RigFileError> {
        let mut rig = if self.lidar_to_sensor {
            sensor
                .rig_in_sensor_frame(motor_deg, self.mounting, self.lever_arm_mm)
                .map_err(|source| RigFileError::Metadata {
                    path: self.metadata.clone().unwrap_or_default(),
                    source,
                })?
        } else {
            sensor.rig_mounted(motor_deg, self.mounting)?
        };
        let folded = (rig.mounting, rig.lever_arm_mm);
        self.apply(&mut rig);
        (rig.mounting, rig.lever_arm_mm) = folded;
        Ok(rig)
    }
}

/// `m · v` for a row-major 3×3 `m`.
fn mul(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    m.map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
}

impl SensorInfo {
    /// The `lidar_to_sensor_transform` as a rotation (row-major) and a
    /// translation (mm), checked: finite, bottom row `0 0 0 1`, a proper
    /// rotation (orthonormal within 1e-9, determinant +1), translation
    /// within ±[`MAX_LEVER_ARM_MM`].
    pub fn lidar_to_sensor_parts(&self) -> Result<([[f64; 3]; 3], [f64; 3]), MetadataError> {
        let m = self.lidar_to_sensor;
        let bad = |why: String| MetadataError::Invalid {
            field: "lidar_to_sensor_transform",
            why,
        };
        if let Some(k) = m.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("entry {k} is not a finite number")));
        }
        if m[12..] != [0.0, 0.0, 0.0, 1.0] {
            return Err(bad(format!(
                "the last row is {:?}, not [0, 0, 0, 1]",
                &m[12..]
            )));
        }
        let rows = [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]];
        let mut probe = Rig::thesis_default(16, 1024)?;
        probe.mounting = Mounting { rows };
        if probe.validate() == Err(RigError::MountingNotRotation) {
            return Err(bad("its 3×3 part is not a proper rotation".into()));
        }
        let t = [m[3], m[7], m[11]];
        if t.iter().any(|v| v.abs() > MAX_LEVER_ARM_MM) {
            return Err(bad(format!(
                "translation {t:?} mm reaches beyond ±{MAX_LEVER_ARM_MM} mm"
            )));
        }
        Ok((rows, t))
    }

    /// [`SensorInfo::rig_mounted`] in the sensor frame, as the Ouster SDK
    /// places points: the `lidar_to_sensor_transform` (rotation `R`,
    /// translation `t` mm) is folded into the rig, the mounting becoming
    /// `mounting · R` and the lever arm `lever_arm_mm + mounting · t`. With
    /// [`Mounting::IDENTITY`], no lever arm and one donut at 0° the plan's
    /// points are the SDK's XYZ.
    pub fn rig_in_sensor_frame(
        &self,
        motor_deg: &[f64],
        mounting: Mounting,
        lever_arm_mm: [f64; 3],
    ) -> Result<Rig, MetadataError> {
        let (r, t) = self.lidar_to_sensor_parts()?;
        let m = mounting.rows;
        let rows = [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| m[i][k] * r[k][j]).sum()));
        let moved = mul(&m, t);
        let mut rig = self.rig_mounted(motor_deg, Mounting { rows })?;
        rig.lever_arm_mm = [0, 1, 2].map(|k| lever_arm_mm[k] + moved[k]);
        Ok(rig)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RigFile, RigFileError> {
        RigFile::parse(text, Path::new("/rigs"))
    }

    #[test]
    fn an_empty_file_is_the_thesis_rig() {
        let f = parse("").unwrap();
        assert_eq!(f.mounting, Mounting::THESIS);
        assert_eq!(f.lever_arm_mm, [0.0; 3]);
        assert!(f.lidar_to_sensor);
        assert_eq!((f.motor.clone(), f.metadata.clone()), (None, None));
        let mut rig = Rig::thesis_default(16, 1024).unwrap();
        let before = rig.clone();
        f.apply(&mut rig);
        assert_eq!(rig, before);
    }

    #[test]
    fn every_field_is_read() {
        let f = parse(
            r#"
            metadata = "sensor.json"
            sensor = "os-1.local"
            lever_arm_mm = [50, -2.5, 0]
            seam_parallax_range_mm = 3000
            max_range_ratio = 2
            lidar_to_sensor = false
            [mounting]
            rows = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
            [motor]
            angles_deg = [0, 30, 60.5]
            [range]
            min_mm = 300
            max_mm = 90000
            "#,
        )
        .unwrap();
        assert_eq!(f.metadata, Some(PathBuf::from("/rigs/sensor.json")));
        assert_eq!(f.sensor.as_deref(), Some("os-1.local"));
        assert_eq!(f.lever_arm_mm, [50.0, -2.5, 0.0]);
        assert_eq!(f.seam_parallax_range_mm, Some(3000));
        let mut rig = Rig::thesis_default(16, 1024).unwrap();
        f.apply(&mut rig);
        assert_eq!(rig.seam_parallax_range_mm, 3000);
        assert_eq!(rig.lever_arm_mm, [50.0, -2.5, 0.0]);
        assert_eq!(rig.max_range_ratio_permille, 2000);
        assert_eq!(f.max_range_ratio_permille, Some(2000));
        assert!(!f.lidar_to_sensor);
        assert_eq!(f.mounting, Mounting::IDENTITY);
        assert_eq!(f.motor_deg(), Some(vec![0.0, 30.0, 60.5]));
        assert_eq!((f.min_range_mm, f.max_range_mm), (Some(300), Some(90000)));
        let f = parse("[motor]\nstep_deg = 30.0\ncount = 3\n[mounting]\npreset = \"identity\"")
            .unwrap();
        assert_eq!(f.motor_deg(), Some(vec![0.0, 30.0, 60.0]));
        assert_eq!(f.mounting, Mounting::IDENTITY);
    }

    /// The field a bad file's error names.
    fn field_of(text: &str) -> String {
        match parse(text).unwrap_err() {
            RigFileError::Toml { field, .. } => field,
            RigFileError::Invalid { field, .. } => field.to_owned(),
            other => panic!("{text}: {other}"),
        }
    }

    #[test]
    fn bad_fields_are_named() {
        for (text, field) in [
            ("lever_arm = [1, 2, 3]", "lever_arm"),
            ("[motor]\nstep = 3", "motor.step"),
            ("[range]\nmin_mm = -1", "range.min_mm"),
            ("[range]\nmin_mm = 1.5", "range.min_mm"),
            ("lever_arm_mm = [1, 2]", "lever_arm_mm"),
            ("lever_arm_mm = [1, 2, nan]", "lever_arm_mm"),
            ("lever_arm_mm = [1, 2, 1001]", "lever_arm_mm"),
            ("sensor = 7", "sensor"),
            ("sensor = \"  \"", "sensor"),
            (
                "[motor]\nstep_deg = 30.0\ncount = 3\nangles_deg = [0]",
                "motor.angles_deg",
            ),
            ("[motor]\ncount = 3\nangles_deg = [0]", "motor.angles_deg"),
            ("[motor]\nstep_deg = inf\ncount = 3", "motor.step_deg"),
            ("[motor]\nstep_deg = 30.0\ncount = 0", "motor.count"),
            ("[motor]\nstep_deg = 30.0\ncount = 65", "motor.count"),
            ("[motor]\nstep_deg = 30.0", "motor.count"),
            ("[motor]\ncount = 3", "motor.step_deg"),
            ("[motor]\nangles_deg = []", "motor.angles_deg"),
            ("[motor]\nangles_deg = [0, -inf]", "motor.angles_deg"),
            ("[range]\nmin_mm = 0", "range.min_mm"),
            ("[range]\nmax_mm = 1048576", "range.max_mm"),
            ("[range]\nmin_mm = 500\nmax_mm = 400", "range.max_mm"),
            ("max_range_ratio = 0.5", "max_range_ratio"),
            ("seam_parallax_range_mm = 0", "seam_parallax_range_mm"),
            ("seam_parallax_range_mm = -5", "seam_parallax_range_mm"),
            ("max_range_ratio = nan", "max_range_ratio"),
            ("[mounting]\npreset = \"sideways\"", "mounting.preset"),
            (
                "[mounting]\npreset = \"thesis\"\nrows = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
                "mounting.rows",
            ),
            (
                "[mounting]\nrows = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]",
                "mounting.rows",
            ),
            (
                "[mounting]\nrows = [[2, 0, 0], [0, 1, 0], [0, 0, 1]]",
                "mounting.rows",
            ),
            ("[mounting]\nrows = [[1, 0, 0], [0, 1, 0]]", "mounting.rows"),
        ] {
            assert_eq!(field_of(text), field, "{text}");
        }
        // A syntax error and a key given twice name the line.
        for text in ["lever_arm_mm = [1, 2", "sensor = \"a\"\nsensor = \"b\""] {
            let e = parse(text).unwrap_err();
            assert!(
                matches!(&e, RigFileError::Toml { field, message } if field.is_empty() && message.contains("line")),
                "{text}: {e}"
            );
        }
        let e = parse("[motor]\nstep_deg = 30.0\ncount = 0").unwrap_err();
        assert_eq!(
            e.to_string(),
            "rig file: 'motor.count': 0 donuts; a rig has 1..=64"
        );
    }

    #[test]
    fn lidar_to_sensor_folds_into_mounting_and_lever_arm() {
        let text = r#"{"beam_altitude_angles": [15, 13, 11, 9, 7, 5, 3, 1, -1, -3, -5, -7, -9, -11, -13, -15],
            "beam_azimuth_angles": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
            "lidar_mode": "1024x10"}"#;
        let info = SensorInfo::from_json(text).unwrap();
        // The SDK's default transform: x and y flipped, 36.18 mm up.
        let rig = info
            .rig_in_sensor_frame(&[0.0], Mounting::THESIS, [10.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(
            rig.mounting.rows,
            [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]
        );
        // Thesis mounting: sensor z is motor x, so 36.18 mm along motor x.
        assert_eq!(rig.lever_arm_mm, [10.0 + 36.18, 0.0, 0.0]);
        rig.validate().unwrap();
        let mut bad = info.clone();
        bad.lidar_to_sensor[0] = 2.0;
        assert!(matches!(
            bad.rig_in_sensor_frame(&[0.0], Mounting::THESIS, [0.0; 3]),
            Err(MetadataError::Invalid {
                field: "lidar_to_sensor_transform",
                ..
            })
        ));
        let mut bad = info;
        bad.lidar_to_sensor[14] = 1.0;
        assert!(bad.lidar_to_sensor_parts().is_err());
    }
}
