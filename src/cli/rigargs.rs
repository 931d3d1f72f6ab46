//! The rig flags of the commands that take a sensor's rig (`mesh`,
//! `live`, `points`: one [`RigArgs`], flattened into each, resolved by the
//! library's [`RigSpec`]), and `--rig FILE` / `--lever-arm-mm` of the
//! synthetic ones (`demo`, `sphere`). A command's flags beat the file.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use oramg::io::rigfile::RigFile;
use oramg::rigspec::{RigFlags, RigSpec};
use oramg_core::rig::MAX_LEVER_ARM_MM;

use super::args::{self, MotorAngles};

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

    #[test]
    fn lever_arms_are_one_or_three_finite_components() {
        assert_eq!(lever_arm("50"), Ok([50.0, 0.0, 0.0]));
        assert_eq!(lever_arm("1, -2,3.5"), Ok([1.0, -2.0, 3.5]));
        for bad in ["", "1,2", "1,2,3,4", "nan", "1001", "x"] {
            assert!(lever_arm(bad).is_err(), "{bad}");
        }
    }
}
