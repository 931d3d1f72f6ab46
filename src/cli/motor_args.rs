//! The motor-synchronisation flags shared by `oramg mesh`, `oramg points`
//! and `oramg live`.

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::metadata::SensorInfo;
use oramg::motor::{
    motor_axis_in_sensor_frame, Donut, ImuSync, MotorMethod, MotorSchedule, DEFAULT_DWELL_S,
    DEFAULT_SETTLE_S, DEFAULT_SPEED_DEG_S,
};

use super::args;

/// How frames become donuts and how the motor moves.
#[derive(Debug, Args)]
pub struct MotorArgs {
    /// Motor synchronisation: `imu` (the sensor's gyro), `schedule` (fixed
    /// times from the schedule) or `external ADDR` (a motor controller's
    /// `settled <k> <deg>` / `moving` lines over TCP or UDP; `oramg live`
    /// only) [default: every complete frame is a donut]
    #[arg(long, value_name = "METHOD [ADDR]", num_args = 1..=2)]
    pub motor: Option<Vec<String>>,
    /// Motor turning speed, deg/s (schedule)
    #[arg(long, value_name = "F", default_value_t = DEFAULT_SPEED_DEG_S, value_parser = args::positive)]
    pub speed_deg_s: f64,
    /// Settle time after each stop, s (schedule)
    #[arg(long, value_name = "F", default_value_t = DEFAULT_SETTLE_S, value_parser = args::finite)]
    pub settle_s: f64,
    /// Dwell at each angle once settled, s (schedule; at least two frames)
    #[arg(long, value_name = "F", default_value_t = DEFAULT_DWELL_S, value_parser = args::positive)]
    pub dwell_s: f64,
    /// Gyro rate about the motor axis above which the motor turns, deg/s
    /// (imu)
    #[arg(long, value_name = "F", default_value_t = 0.5, value_parser = args::positive)]
    pub gyro_threshold_deg_s: f64,
    /// Gyro and schedule may disagree by this much between donuts before a
    /// warning, degrees (imu)
    #[arg(long, value_name = "F", default_value_t = 2.0, value_parser = args::positive)]
    pub angle_tolerance_deg: f64,
    /// Mesh a scan even where the gyro's turn between two donuts differs
    /// from the schedule's step by more than --angle-tolerance-deg (imu;
    /// without it such a scan is refused: its donuts are not at the
    /// angles the mesh would put them at)
    #[arg(long)]
    pub accept_mismatch: bool,
}

/// What `--motor` asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum MotorChoice {
    /// Gyro or schedule.
    Method(MotorMethod),
    /// A motor controller at this address.
    External(String),
}

impl MotorArgs {
    /// The method (`None`: no synchronisation) for `info`'s sensor.
    pub fn choice(&self, info: &SensorInfo) -> anyhow::Result<Option<MotorChoice>> {
        let Some(words) = &self.motor else {
            return Ok(None);
        };
        let rig = info.rig(&[0.0]).context("the rig of the metadata")?;
        Ok(Some(match words.as_slice() {
            [m] if m == "imu" => MotorChoice::Method(MotorMethod::Imu(ImuSync {
                threshold_deg_s: self.gyro_threshold_deg_s,
                tolerance_deg: self.angle_tolerance_deg,
                ..ImuSync::with_axis(motor_axis_in_sensor_frame(&rig.mounting))
            })),
            [m] if m == "schedule" => MotorChoice::Method(MotorMethod::Schedule),
            [m, addr] if m == "external" => MotorChoice::External(addr.clone()),
            [m] if m == "external" => bail!("--motor external needs the controller's ADDR"),
            _ => bail!(
                "--motor {}: expected `imu`, `schedule` or `external ADDR`",
                words.join(" ")
            ),
        }))
    }

    /// Refuses a scan with donuts off the schedule (unless
    /// `--accept-mismatch`): the message names them and the gyro's turns.
    pub fn check_on_schedule(&self, donuts: &[Donut]) -> anyhow::Result<()> {
        let off: Vec<String> = donuts
            .iter()
            .filter(|d| d.off_schedule)
            .map(|d| d.index.to_string())
            .collect();
        if off.is_empty() || self.accept_mismatch {
            return Ok(());
        }
        bail!(
            "the gyro's turn into donut(s) {} differs from the schedule's step by more than {}° \
             (see the warnings): the scan is not at the schedule's angles; check --motor-deg / \
             --step-deg or the motor, or mesh it anyway with --accept-mismatch",
            off.join(", "),
            self.angle_tolerance_deg
        )
    }

    /// The schedule of `angles` for `info`'s frame rate.
    pub fn schedule(&self, info: &SensorInfo, angles: Vec<f64>) -> anyhow::Result<MotorSchedule> {
        Ok(MotorSchedule::new(
            angles,
            self.speed_deg_s,
            self.settle_s,
            self.dwell_s,
            1.0 / f64::from(info.frequency_hz.max(1)),
        )?)
    }
}

#[cfg(test)]
mod tests {
    /// Every command that takes a sensor's frames as donuts (`mesh`,
    /// `points`, `live`) takes every motor flag: the table is checked
    /// against clap's own view of the commands and of [`super::MotorArgs`].
    #[test]
    fn every_command_that_picks_donuts_takes_every_motor_flag() {
        use clap::{Args, CommandFactory};
        let motor = super::MotorArgs::augment_args(clap::Command::new("motor"));
        let flags: Vec<String> = motor
            .get_arguments()
            .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
            .collect();
        assert!(flags.len() >= 7, "{flags:?}");
        let cli = super::super::Cli::command();
        for name in ["mesh", "points", "live"] {
            let cmd = cli.find_subcommand(name).unwrap();
            let longs: Vec<String> = cmd
                .get_arguments()
                .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
                .collect();
            for flag in &flags {
                assert!(longs.contains(flag), "oramg {name} lacks {flag}");
            }
        }
    }
}
