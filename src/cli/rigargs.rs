//! The rig flags of the commands that take a sensor's rig (`mesh`,
//! `live`, `points`: one [`RigArgs`], flattened into each, resolved by the
//! library's [`RigSpec`]), and `--rig FILE` / `--lever-arm-mm` of the
//! synthetic ones (`demo`, `sphere`). A command's flags beat the file.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::metadata::BeamTable;
use oramg::io::rigfile::{MotorSpec, RigFile};
use oramg::rigspec::{RigFlags, RigSpec};
use oramg_core::rig::{Rig, MAX_LEVER_ARM_MM, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG};

use super::args::{self, Elevations, MotorAngles};

/// The flags that make a sensor's rig, the same on every command that
/// takes one (`oramg mesh`, `oramg live`, `oramg points`).
#[derive(Debug, Default, Args)]
pub struct RigArgs {
    /// Donuts, 1..=64, --step-deg apart [default: the rig file's, else
    /// every complete frame of a recording, or 6 with --motor or live]
    #[arg(long, value_name = "N", value_parser = args::donuts, conflicts_with = "motor_deg")]
    pub donuts: Option<u32>,
    /// Motor step between donuts, degrees [default: the rig file's, else
    /// 33.537]
    #[arg(long, value_name = "F", value_parser = args::finite, allow_negative_numbers = true, conflicts_with = "motor_deg")]
    pub step_deg: Option<f64>,
    /// The motor angle of each donut, degrees, comma-separated (as many
    /// donuts as angles)
    #[arg(long, value_name = "a,b,…", value_parser = args::motor_angles, allow_hyphen_values = true)]
    pub motor_deg: Option<MotorAngles>,
    /// Drop triangles whose ranges differ by more than this factor; 0 turns
    /// the test off [default: the rig file's, else 1.5]
    #[arg(long, value_name = "F", value_parser = args::range_ratio, allow_negative_numbers = true)]
    pub max_range_ratio: Option<f64>,
    /// Ranges below this are out of range, mm [default: the rig file's,
    /// else 1]
    #[arg(long, value_name = "N", value_parser = args::range_mm)]
    pub min_range_mm: Option<u32>,
    /// Ranges above this are out of range, mm [default: the rig file's,
    /// else 1048575]
    #[arg(long, value_name = "N", value_parser = args::range_mm)]
    pub max_range_mm: Option<u32>,
    /// A rig calibration file (rig.toml): sensor metadata (or its sensor,
    /// for live), mounting, lever arm, motor angles, range window,
    /// depth-discontinuity ratio, and the metadata's
    /// lidar_to_sensor_transform applied; the flags beat it
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Apply the metadata's lidar_to_sensor_transform as the Ouster SDK
    /// does (what a rig file does unless it says otherwise): the beams in
    /// the sensor frame, whose origin is the base of the housing; the
    /// transform's translation becomes part of the lever arm
    #[arg(long)]
    pub lidar_to_sensor: bool,
}

impl RigArgs {
    /// Reads the rig file (if any) and gives the library's spec of these
    /// flags over it.
    pub fn spec(&self) -> anyhow::Result<RigSpec> {
        let file = load_with_transform(self.rig.as_ref(), self.lidar_to_sensor)?;
        Ok(RigSpec::new(self.flags(), file))
    }

    /// The flags as the library takes them.
    pub fn flags(&self) -> RigFlags {
        RigFlags {
            donuts: self.donuts,
            step_deg: self.step_deg,
            motor_deg: self.motor_deg.as_ref().map(|m| m.0.clone()),
            min_range_mm: self.min_range_mm,
            max_range_mm: self.max_range_mm,
            max_range_ratio: self.max_range_ratio,
        }
    }

    /// Whether any flag is given (for commands where they mean nothing,
    /// such as `points --demo`).
    pub fn any(&self) -> bool {
        self.flags() != RigFlags::default() || self.rig.is_some() || self.lidar_to_sensor
    }
}

/// The flags that make a synthetic rig, the same on every command that
/// makes one (`oramg sphere`, `oramg simulate`, `oramg demo`): the thesis's
/// beams (or a beam table's) on the motor angles, the flags beating the rig
/// file, the rig file beating the defaults (16 beams, 1024 columns, 6
/// donuts 33.537° apart, the thesis's elevations).
#[derive(Debug, Default, Args)]
pub struct SyntheticRigArgs {
    /// Beams: a power of two in 8..=128 [default: 16, or as many as
    /// --elevations lists]
    #[arg(long, value_name = "N", value_parser = args::beams)]
    pub beams: Option<u32>,
    /// Columns per donut: a power of two in 256..=8192 [default: 1024, or
    /// the rig file's sensor's]
    #[arg(long, value_name = "N", value_parser = args::columns)]
    pub columns: Option<u32>,
    /// Donuts (motor positions), 1..=64, --step-deg apart [default: 6, or
    /// the rig file's]
    #[arg(long, value_name = "N", value_parser = args::donuts, conflicts_with = "motor_deg")]
    pub donuts: Option<u32>,
    /// Motor step between donuts, degrees [default: 33.537, or the rig
    /// file's]
    #[arg(long, value_name = "F", value_parser = args::finite, allow_negative_numbers = true, conflicts_with = "motor_deg")]
    pub step_deg: Option<f64>,
    /// The motor angle of each donut, degrees, comma-separated (as many
    /// donuts as angles)
    #[arg(long, value_name = "a,b,…", value_parser = args::motor_angles, allow_hyphen_values = true)]
    pub motor_deg: Option<MotorAngles>,
    /// Beam elevations: `thesis`, or a JSON file (an array of degrees, top
    /// to bottom, or Ouster metadata with beam_altitude_angles) [default:
    /// thesis, or the rig file's metadata]
    #[arg(long, value_name = "thesis|FILE.json", value_parser = args::elevations)]
    pub elevations: Option<Elevations>,
    /// The sensor origin's place off the motor axis, mm: X (along the motor
    /// frame's x axis) or X,Y,Z [default: 0, or the rig file's]
    #[arg(long, value_name = "X[,Y,Z]", value_parser = lever_arm, allow_hyphen_values = true)]
    pub lever_arm_mm: Option<[f64; 3]>,
    /// A rig calibration file (rig.toml): sensor metadata (its beams),
    /// mounting, lever arm, motor angles, range window and
    /// depth-discontinuity ratio; the flags beat it
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
}

impl SyntheticRigArgs {
    /// The rig. `min_range_mm`: the command's range floor (the demo's 0.3
    /// m), unless the rig file names one.
    pub fn rig(&self, min_range_mm: Option<u32>) -> anyhow::Result<Rig> {
        let file = load(self.rig.as_ref())?;
        let file_motor = file.as_ref().and_then(|f| f.motor.clone());
        let (file_step, file_count) = match &file_motor {
            Some(MotorSpec::Step { step_deg, count }) => (Some(*step_deg), Some(*count)),
            _ => (None, None),
        };
        let motor: Vec<f64> = match (&self.motor_deg, self.donuts, self.step_deg, &file_motor) {
            (Some(MotorAngles(m)), _, _, _) => m.clone(),
            (None, None, None, Some(spec)) => spec.angles_deg(),
            (None, donuts, step, _) => {
                let donuts = donuts.or(file_count).unwrap_or(THESIS_DONUTS);
                let step = step.or(file_step).unwrap_or(THESIS_MOTOR_STEP_DEG);
                (0..donuts).map(|k| f64::from(k) * step).collect()
            }
        };
        let mut rig = self.sensor_rig(file.as_ref(), &motor)?;
        if let Some(l) = self.lever_arm_mm {
            rig.lever_arm_mm = l;
        } else if let Some(f) = file.as_ref().filter(|f| f.lidar_to_sensor) {
            // The metadata's lidar-to-sensor translation was added to the
            // file's lever arm: a sum past the limit names both parts (as
            // `mesh --rig` does), not only the sum.
            for axis in 0..3 {
                let (total, own) = (rig.lever_arm_mm[axis], f.lever_arm_mm[axis]);
                if (total.is_nan() || total.abs() > MAX_LEVER_ARM_MM)
                    && own.abs() <= MAX_LEVER_ARM_MM
                {
                    return Err(oramg::rigspec::RigSpecError::LeverArmWithTransform {
                        axis: ['x', 'y', 'z'][axis],
                        file_mm: own,
                        added_mm: total - own,
                        total_mm: total,
                    })
                    .context("the rig");
                }
            }
        }
        if let Some(floor) = min_range_mm {
            if file.as_ref().is_none_or(|f| f.min_range_mm.is_none()) {
                rig.min_range_mm = floor;
            }
        }
        Ok(rig)
    }

    /// The rig of the beams asked for (the thesis's, --elevations or the
    /// rig file's sensor) with the rig file's mounting, lever arm and
    /// ranges.
    fn sensor_rig(&self, file: Option<&RigFile>, motor: &[f64]) -> anyhow::Result<Rig> {
        let path = match (&self.elevations, file.and_then(|f| f.metadata.as_ref())) {
            (Some(Elevations::File(path)), _) => path.clone(),
            (None, Some(path)) => path.clone(),
            (Some(Elevations::Thesis), _) | (None, None) => {
                let (beams, columns) = (self.beams.unwrap_or(16), self.columns.unwrap_or(1024));
                let mut rig = Rig::thesis(beams, columns, motor.len() as u32, 0.0)
                    .context("the thesis rig")?;
                // The same angles `Rig::thesis` computes from a step, or
                // the list (at most MAX_DONUTS: checked by its parser).
                rig.motor_deg.clear();
                for &m in motor {
                    if rig.motor_deg.push(m).is_err() {
                        bail!("more motor angles than a rig holds");
                    }
                }
                if let Some(f) = file {
                    f.apply(&mut rig);
                }
                return Ok(rig);
            }
        };
        let text = oramg::io::read_text(&path)
            .with_context(|| format!("cannot read elevations {}", path.display()))?;
        let table = BeamTable::from_json(&text)
            .with_context(|| format!("reading elevations {}", path.display()))?;
        let beams = table.beams();
        if let Some(b) = self.beams {
            if b as usize != beams {
                bail!(
                    "--beams {b} but {} lists {beams} elevations",
                    path.display()
                );
            }
        }
        let columns = match (&table, self.columns) {
            (_, Some(c)) => c,
            // Without --elevations the sensor's own columns.
            (BeamTable::Sensor(s), None) if self.elevations.is_none() => s.columns,
            _ => 1024,
        };
        match (&table, file) {
            (BeamTable::Sensor(s), Some(f)) => {
                if s.columns != columns {
                    bail!(
                        "{} has {} columns, not the {columns} asked for",
                        path.display(),
                        s.columns
                    );
                }
                f.sensor_rig(s, motor)
                    .with_context(|| format!("the rig of {}", path.display()))
            }
            _ => {
                let mut rig = table
                    .rig(columns, motor)
                    .with_context(|| format!("the rig of {}", path.display()))?;
                if let Some(f) = file {
                    f.apply(&mut rig);
                }
                Ok(rig)
            }
        }
    }
}

/// `--lever-arm-mm X` (along the motor frame's x axis) or `X,Y,Z`: the
/// sensor origin in the motor frame, mm, each within ±1000.
pub fn lever_arm(text: &str) -> Result<[f64; 3], String> {
    let parts: Option<Vec<f64>> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok())
        .collect();
    let v = match parts.as_deref() {
        Some(&[x]) => [x, 0.0, 0.0],
        Some(&[x, y, z]) => [x, y, z],
        _ => return Err(format!("'{text}' is not X or X,Y,Z in mm")),
    };
    if v.iter()
        .any(|c| !(c.is_finite() && c.abs() <= MAX_LEVER_ARM_MM))
    {
        return Err(format!(
            "each component must be a finite number within ±{MAX_LEVER_ARM_MM} mm"
        ));
    }
    Ok(v)
}

/// Reads `--rig FILE` where given; without one, `--lidar-to-sensor` is a
/// rig file with nothing in it (whose `lidar_to_sensor` is on by default),
/// and with one it must agree with the file's `lidar_to_sensor`.
pub fn load_with_transform(
    path: Option<&PathBuf>,
    lidar_to_sensor: bool,
) -> anyhow::Result<Option<RigFile>> {
    let file = load(path)?;
    if !lidar_to_sensor {
        return Ok(file);
    }
    match file {
        Some(f) if !f.lidar_to_sensor => anyhow::bail!(
            "--lidar-to-sensor contradicts the rig file's `lidar_to_sensor = false`: drop one"
        ),
        Some(f) => Ok(Some(f)),
        None => Ok(Some(
            RigFile::parse("", std::path::Path::new("")).context("an empty rig file")?,
        )),
    }
}

/// Reads `--rig FILE` where given.
pub fn load(path: Option<&PathBuf>) -> anyhow::Result<Option<RigFile>> {
    path.map(|p: &PathBuf| {
        RigFile::load(p).with_context(|| format!("reading the rig file {}", p.display()))
    })
    .transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The long names of [`RigArgs`]' flags (the table every command that
    /// takes a sensor's rig must accept).
    const RIG_FLAGS: [&str; 8] = [
        "--donuts",
        "--step-deg",
        "--motor-deg",
        "--max-range-ratio",
        "--min-range-mm",
        "--max-range-mm",
        "--rig",
        "--lidar-to-sensor",
    ];

    /// Every command that takes a sensor's rig accepts every rig flag (a
    /// flag one of them lacks is a bug), and no other command defines one
    /// of them with another meaning unnoticed: the table is checked
    /// against clap's own view of the commands.
    #[test]
    fn every_command_that_takes_a_sensor_rig_takes_every_rig_flag() {
        use clap::CommandFactory;
        let cli = super::super::Cli::command();
        for name in ["mesh", "live", "points"] {
            let cmd = cli.find_subcommand(name).unwrap();
            let longs: Vec<String> = cmd
                .get_arguments()
                .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
                .collect();
            for flag in RIG_FLAGS {
                assert!(longs.iter().any(|l| l == flag), "oramg {name} lacks {flag}");
            }
        }
    }

    /// Every command that makes a synthetic rig takes every synthetic rig
    /// flag, checked against clap's view of [`SyntheticRigArgs`] and of the
    /// commands; and the two sets agree on the flags they share.
    #[test]
    fn every_command_that_makes_a_synthetic_rig_takes_every_synthetic_rig_flag() {
        use clap::{Args, CommandFactory};
        let longs = |c: &clap::Command| -> Vec<String> {
            c.get_arguments()
                .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
                .collect()
        };
        let synthetic = longs(&SyntheticRigArgs::augment_args(clap::Command::new("rig")));
        assert_eq!(synthetic.len(), 8, "{synthetic:?}");
        let cli = super::super::Cli::command();
        for name in ["sphere", "simulate", "demo"] {
            let have = longs(cli.find_subcommand(name).unwrap());
            for flag in &synthetic {
                assert!(have.contains(flag), "oramg {name} lacks {flag}");
            }
        }
        // The motor and rig-file flags mean the same on both sides.
        for flag in ["--donuts", "--step-deg", "--motor-deg", "--rig"] {
            assert!(synthetic.iter().any(|f| f == flag) && RIG_FLAGS.contains(&flag));
        }
    }

    #[test]
    fn synthetic_rig_flags_beat_the_defaults() {
        let none = SyntheticRigArgs::default().rig(Some(300)).unwrap();
        assert_eq!(none, oramg::sim::demo::demo_rig(), "no flag: the demo rig");
        let listed = SyntheticRigArgs {
            beams: Some(32),
            columns: Some(2048),
            motor_deg: Some(MotorAngles(vec![0.0, 40.0, 80.0, 120.0, 160.0])),
            lever_arm_mm: Some([20.0, 0.0, 0.0]),
            ..SyntheticRigArgs::default()
        }
        .rig(None)
        .unwrap();
        assert_eq!((listed.beams, listed.columns), (32, 2048));
        assert_eq!(listed.motor_deg.as_slice(), [0.0, 40.0, 80.0, 120.0, 160.0]);
        assert_eq!(listed.lever_arm_mm, [20.0, 0.0, 0.0]);
        let stepped = SyntheticRigArgs {
            donuts: Some(3),
            step_deg: Some(60.0),
            ..SyntheticRigArgs::default()
        }
        .rig(None)
        .unwrap();
        assert_eq!(stepped.motor_deg.as_slice(), [0.0, 60.0, 120.0]);
        assert_eq!(
            stepped.min_range_mm,
            Rig::thesis_default(16, 1024).unwrap().min_range_mm
        );
    }

    #[test]
    fn lever_arms_are_one_or_three_finite_components() {
        assert_eq!(lever_arm("50"), Ok([50.0, 0.0, 0.0]));
        assert_eq!(lever_arm("1, -2,3.5"), Ok([1.0, -2.0, 3.5]));
        for bad in ["", "1,2", "1,2,3,4", "nan", "1001", "x"] {
            assert!(lever_arm(bad).is_err(), "{bad}");
        }
    }
}
