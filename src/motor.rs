//! Motor synchronisation: which sensor frame is donut k.
//!
//! The sensor runs at its frame rate all the time while a motor turns it
//! between donuts, so a recording (or a live stream) holds frames taken
//! while turning and while the motor settles. A [`DonutStream`] takes the
//! datagrams in arrival order (lidar and IMU), assembles timed frames and
//! picks one frame per donut:
//!
//! * [`MotorMethod::Imu`]: the sensor's own gyro. The rate about the motor
//!   axis (expressed in the sensor frame) above a threshold shows that the
//!   motor turns; once it has been quiet for a hold time, the first
//!   complete frame whose whole span is quiet becomes the next donut. Its
//!   angle comes from the schedule and is cross-checked against the
//!   integrated gyro angle (a warning and a count beyond a tolerance).
//! * [`MotorMethod::Schedule`]: the frames at fixed times from the
//!   schedule ([`MotorSchedule::timeline`]), counted from the first lidar
//!   column seen.
//!
//! Times are the sensor's own (lidar column timestamps, IMU `gyro_ts`), so
//! a recording replayed faster than real time synchronises the same way.

use std::collections::VecDeque;

use oramg_core::packet::{LidarPacket, PacketFormat};

use crate::io::metadata::SensorInfo;
use crate::io::pcap::Datagram;
use crate::scan::{FrameAssembler, RangeFrame, ScanError, ScanStats, IMU_PACKET_BYTES};

/// Why motor synchronisation cannot run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MotorError {
    /// An IMU packet of another size than [`IMU_PACKET_BYTES`].
    #[error("an IMU packet has {len} bytes, not {IMU_PACKET_BYTES}")]
    ImuPacketSize {
        /// The datagram's length.
        len: usize,
    },
    /// A schedule field out of its range.
    #[error("motor schedule: {field}: {why}")]
    Schedule {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// The frame assembler could not be built.
    #[error(transparent)]
    Scan(#[from] ScanError),
}

/// One legacy IMU packet (48 bytes, little-endian; see
/// the Ouster sensor user manual's IMU data format).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// System timestamp, ns.
    pub sys_ts_ns: u64,
    /// Accelerometer timestamp, ns.
    pub accel_ts_ns: u64,
    /// Gyro timestamp, ns.
    pub gyro_ts_ns: u64,
    /// Linear acceleration in the sensor frame, g.
    pub accel_g: [f32; 3],
    /// Angular velocity in the sensor frame, deg/s.
    pub gyro_deg_s: [f32; 3],
}

impl ImuSample {
    /// Decodes a 48-byte IMU packet.
    pub fn parse(bytes: &[u8]) -> Result<Self, MotorError> {
        if bytes.len() != IMU_PACKET_BYTES {
            return Err(MotorError::ImuPacketSize { len: bytes.len() });
        }
        let u64_at = |o: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[o..o + 8]);
            u64::from_le_bytes(b)
        };
        let f32_at = |o: usize| {
            let mut b = [0u8; 4];
            b.copy_from_slice(&bytes[o..o + 4]);
            f32::from_le_bytes(b)
        };
        Ok(ImuSample {
            sys_ts_ns: u64_at(0),
            accel_ts_ns: u64_at(8),
            gyro_ts_ns: u64_at(16),
            accel_g: [f32_at(24), f32_at(28), f32_at(32)],
            gyro_deg_s: [f32_at(36), f32_at(40), f32_at(44)],
        })
    }

    /// Encodes the packet.
    pub fn encode(&self) -> [u8; IMU_PACKET_BYTES] {
        let mut b = [0u8; IMU_PACKET_BYTES];
        b[0..8].copy_from_slice(&self.sys_ts_ns.to_le_bytes());
        b[8..16].copy_from_slice(&self.accel_ts_ns.to_le_bytes());
        b[16..24].copy_from_slice(&self.gyro_ts_ns.to_le_bytes());
        for (k, v) in self.accel_g.iter().chain(&self.gyro_deg_s).enumerate() {
            let o = 24 + 4 * k;
            b[o..o + 4].copy_from_slice(&v.to_le_bytes());
        }
        b
    }
}

/// The motor axis (the motor frame's Z) expressed in the sensor frame,
/// for a rig whose mounting rotates sensor coordinates into the motor
/// frame (`motor = rows · sensor`): the mounting's third row. The gyro's
/// rate about the motor axis is its dot product with this vector.
pub fn motor_axis_in_sensor_frame(mounting: &oramg_core::rig::Mounting) -> [f64; 3] {
    mounting.rows[2]
}

/// How the motor turns between donuts: its angles, speed, settle time and
/// how long it dwells at each angle once settled.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorSchedule {
    /// Motor angle of every donut, degrees.
    pub angles_deg: Vec<f64>,
    /// Turning speed, degrees per second.
    pub speed_deg_s: f64,
    /// Time from the stop until the vibration has died out, s.
    pub settle_s: f64,
    /// Time the motor stays at an angle once settled, s (at least two
    /// frame periods: a whole frame must fit after the settle).
    pub dwell_s: f64,
}

/// Default turning speed, degrees per second.
pub const DEFAULT_SPEED_DEG_S: f64 = 30.0;
/// Default settle time, s.
pub const DEFAULT_SETTLE_S: f64 = 0.5;
/// Default dwell time, s.
pub const DEFAULT_DWELL_S: f64 = 0.35;

/// When the motor moves and rests for one donut, s from the recording's
/// first frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DonutTimes {
    /// The donut's motor angle, degrees.
    pub angle_deg: f64,
    /// When the move to this angle starts (0 for the first donut).
    pub move_start_s: f64,
    /// When the motor stops at the angle.
    pub stop_s: f64,
    /// When it has settled (a frame starting then or later is still).
    pub settled_s: f64,
    /// When it leaves for the next donut (the last donut: settled + dwell).
    pub leave_s: f64,
}

impl MotorSchedule {
    /// A schedule, its fields checked against the frame period (a whole
    /// frame must fit into the dwell).
    pub fn new(
        angles_deg: Vec<f64>,
        speed_deg_s: f64,
        settle_s: f64,
        dwell_s: f64,
        frame_period_s: f64,
    ) -> Result<Self, MotorError> {
        let bad = |field, why: String| Err(MotorError::Schedule { field, why });
        if angles_deg.is_empty() || angles_deg.iter().any(|a| !a.is_finite()) {
            return bad("angles", "needs at least one finite angle".into());
        }
        if !(speed_deg_s.is_finite() && speed_deg_s > 0.0 && speed_deg_s <= 3600.0) {
            return bad("speed_deg_s", format!("{speed_deg_s} is not in (0, 3600]"));
        }
        if !(settle_s.is_finite() && (0.0..=60.0).contains(&settle_s)) {
            return bad("settle_s", format!("{settle_s} is not in [0, 60]"));
        }
        if !(dwell_s.is_finite() && dwell_s >= 2.0 * frame_period_s && dwell_s <= 3600.0) {
            return bad(
                "dwell_s",
                format!(
                    "{dwell_s} s: at least two frame periods ({} s) so that a whole frame fits after the settle",
                    2.0 * frame_period_s
                ),
            );
        }
        Ok(MotorSchedule {
            angles_deg,
            speed_deg_s,
            settle_s,
            dwell_s,
        })
    }

    /// The motor's timeline, frames `frame_period_s` long starting at 0.
    /// `extra_settle_s[k]` (if given) lengthens donut k's settle (a motor
    /// that settles late: the controller waits for it). The controller
    /// starts each move so that the motor settles half a frame period
    /// before a frame starts, so which frame is the first still one is
    /// never a matter of a few microseconds.
    pub fn timeline(&self, frame_period_s: f64, extra_settle_s: &[f64]) -> Vec<DonutTimes> {
        let t = frame_period_s;
        let mut out: Vec<DonutTimes> = Vec::with_capacity(self.angles_deg.len());
        for (k, &angle) in self.angles_deg.iter().enumerate() {
            let extra = extra_settle_s.get(k).copied().unwrap_or(0.0).max(0.0);
            let Some(prev) = out.last_mut() else {
                out.push(DonutTimes {
                    angle_deg: angle,
                    move_start_s: 0.0,
                    stop_s: 0.0,
                    settled_s: 0.0,
                    leave_s: self.dwell_s,
                });
                continue;
            };
            let earliest = prev.settled_s + self.dwell_s;
            let travel = (angle - prev.angle_deg).abs() / self.speed_deg_s;
            let settled = earliest + travel + self.settle_s + extra;
            // Settle at T/2 after a frame start: the next frame starts T/2
            // after it.
            let aligned = ((settled - 0.5 * t) / t).ceil() * t + 0.5 * t;
            let delay = aligned - settled;
            prev.leave_s = earliest + delay;
            out.push(DonutTimes {
                angle_deg: angle,
                move_start_s: earliest + delay,
                stop_s: earliest + delay + travel,
                settled_s: aligned,
                leave_s: aligned + self.dwell_s,
            });
        }
        out
    }
}

/// How donuts are picked from the frames.
#[derive(Clone, Debug, PartialEq)]
pub enum MotorMethod {
    /// From the sensor's IMU stream.
    Imu(ImuSync),
    /// At the schedule's fixed times.
    Schedule,
    /// Every complete frame is the next donut (no motor information).
    EveryCompleteFrame,
}

/// Parameters of [`MotorMethod::Imu`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSync {
    /// The motor axis in the sensor frame (unit vector).
    pub axis: [f64; 3],
    /// A rate about the axis above this is motion, deg/s.
    pub threshold_deg_s: f64,
    /// The gyro must be quiet this long before a frame counts as still, s.
    pub hold_s: f64,
    /// Integrated gyro angle and schedule may differ by this much
    /// between donuts before a warning, degrees.
    pub tolerance_deg: f64,
}

impl ImuSync {
    /// Defaults for the given axis: 0.5 deg/s, 30 ms hold, 2° tolerance.
    pub fn with_axis(axis: [f64; 3]) -> Self {
        ImuSync {
            axis,
            threshold_deg_s: 0.5,
            hold_s: 0.03,
            tolerance_deg: 2.0,
        }
    }
}

/// A frame with the sensor times of its first and last column.
#[derive(Clone, Debug, PartialEq)]
pub struct TimedFrame {
    /// The frame.
    pub frame: RangeFrame,
    /// Earliest column timestamp, ns.
    pub start_ns: u64,
    /// Latest column timestamp, ns.
    pub end_ns: u64,
}

/// The frame chosen as a donut.
#[derive(Clone, Debug, PartialEq)]
pub struct Donut {
    /// Which scan (0, 1, …: the schedule repeats).
    pub scan: u32,
    /// Which donut of the scan.
    pub index: u32,
    /// Its motor angle from the schedule, degrees.
    pub angle_deg: f64,
    /// The frame.
    pub frame: TimedFrame,
    /// The integrated gyro angle at the frame's middle, degrees (IMU
    /// method).
    pub gyro_angle_deg: Option<f64>,
    /// Whether the gyro's turn since the previous donut differs from the
    /// schedule's step by more than the tolerance (IMU method): a scan
    /// with such a donut is not what the schedule says it is.
    pub off_schedule: bool,
}

/// Frames the IMU method holds while it waits for IMU samples past their
/// end.
pub const MAX_PENDING_FRAMES: usize = 16;

/// IMU intervals the loss counter takes the period's median of.
const IMU_INTERVALS: usize = 15;

/// The longest gap in the IMU's gyro times counted as lost packets, in
/// IMU periods (10 s at 100 Hz); a longer one is a clock jump.
pub const MAX_IMU_GAP_PERIODS: u128 = 1000;

/// Whole scans of the schedule a frame may come after the donut due (a
/// sensor paused that long); a frame later than that has a broken
/// timestamp and is not taken by [`MotorMethod::Schedule`].
pub const MAX_SCANS_SKIPPED: f64 = 10_000.0;

/// Warnings kept one by one (later ones are only counted).
pub const MAX_WARNINGS: usize = 64;

/// What motor synchronisation saw.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MotorStats {
    /// Frames seen (complete or not).
    pub frames: u64,
    /// Donuts taken.
    pub donuts: u64,
    /// Frames not taken because the motor turned or settled during them
    /// or no donut was due.
    pub frames_not_still: u64,
    /// Incomplete frames where a donut was due (the next complete frame
    /// was taken instead).
    pub frames_incomplete_skipped: u64,
    /// Donuts for which no complete still frame came before the motor
    /// moved on.
    pub donuts_missed: u64,
    /// IMU packets taken.
    pub imu_packets: u64,
    /// Datagrams on the IMU port of another size, not taken.
    pub imu_packets_bad: u64,
    /// IMU packets whose gyro time does not advance (out of order or
    /// repeated), not taken; taken + bad + out of order = IMU datagrams.
    pub imu_packets_out_of_order: u64,
    /// IMU packets never received, from gaps in the gyro times: IMU
    /// packets carry no sequence number, so a gap of `g` times the IMU's
    /// period (the median of the last 15 intervals, about 10 ms) counts
    /// `round(g) − 1` packets lost once `g ≥ 1.5`. Counted by every method
    /// (a loss in the first interval is not).
    pub imu_packets_lost: u64,
    /// Gaps in the gyro times of more than [`MAX_IMU_GAP_PERIODS`] IMU
    /// periods: the clock jumped (not counted as losses).
    pub imu_time_jumps: u64,
    /// Donuts whose integrated gyro step differs from the schedule's by
    /// more than the tolerance.
    pub angle_mismatches: u64,
    /// Largest difference of gyro and schedule steps, degrees.
    pub max_angle_error_deg: f64,
    /// Scans given up because the gyro showed the return to the first
    /// donut's angle before the scan's last donut (the stream started, or
    /// the receiver restarted, in the middle of a scan): the rest after
    /// the return is donut 0 of a new scan.
    pub scans_restarted: u64,
    /// The first [`MAX_WARNINGS`] warnings.
    pub warnings: Vec<String>,
}

impl MotorStats {
    fn warn(&mut self, w: String) {
        if self.warnings.len() < MAX_WARNINGS {
            self.warnings.push(w);
        }
    }
}

/// Where the IMU method stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// A donut was just taken: wait for the motor to move.
    Waiting,
    /// The motor turns (or rings).
    Moving,
    /// Quiet for the hold time: the next complete still frame is a donut.
    /// `frames` counts the frames evaluated in this rest.
    Settled { frames: u32 },
}

/// Frames into donuts, by one [`MotorMethod`].
#[derive(Debug)]
pub struct DonutSelector {
    method: MotorMethod,
    schedule: MotorSchedule,
    timeline: Vec<DonutTimes>,
    /// Next donut, counted over all scans.
    next: u64,
    phase: Phase,
    /// Gyro history: (time ns, rate about the axis deg/s, integrated angle
    /// deg at that time).
    history: VecDeque<(u64, f64, f64)>,
    last_loud_ns: Option<u64>,
    pending: VecDeque<TimedFrame>,
    /// The first lidar time seen (the schedule's zero), ns.
    t0_ns: Option<u64>,
    /// The gyro angle at the previous donut.
    previous_gyro: Option<(u64, f64)>,
    /// Scans after which frames are no longer looked at.
    scan_limit: Option<u32>,
    /// The IMU loss counter's last gyro time and latest intervals, ns.
    imu_last_ns: Option<u64>,
    imu_intervals_ns: VecDeque<u64>,
    /// Frames looked at and not taken, for their images to be given back
    /// to the assembler ([`DonutSelector::take_discarded`]).
    discarded: Vec<RangeFrame>,
    stats: MotorStats,
}

impl DonutSelector {
    /// A selector by `method` for `schedule`, frames `frame_period_s` long.
    pub fn new(method: MotorMethod, schedule: MotorSchedule, frame_period_s: f64) -> Self {
        let timeline = schedule.timeline(frame_period_s, &[]);
        DonutSelector {
            method,
            schedule,
            timeline,
            next: 0,
            phase: Phase::Settled { frames: 0 },
            history: VecDeque::new(),
            last_loud_ns: None,
            pending: VecDeque::new(),
            t0_ns: None,
            previous_gyro: None,
            scan_limit: None,
            imu_last_ns: None,
            imu_intervals_ns: VecDeque::with_capacity(IMU_INTERVALS),
            discarded: Vec::new(),
            stats: MotorStats::default(),
        }
    }

    /// Stops picking donuts after `scans` whole scans (later frames are
    /// only counted).
    pub fn with_scan_limit(mut self, scans: u32) -> Self {
        self.scan_limit = Some(scans);
        self
    }

    /// Whether the scan limit is reached.
    pub fn is_done(&self) -> bool {
        self.scan_limit.is_some_and(|s| {
            self.next >= (u64::from(s) + self.stats.scans_restarted) * self.donuts_per_scan()
        })
    }

    fn donuts_per_scan(&self) -> u64 {
        self.schedule.angles_deg.len() as u64
    }

    /// Counts the IMU packets missing before one with gyro time `t`.
    fn count_imu_gap(&mut self, t: u64) {
        let Some(last) = self.imu_last_ns else {
            self.imu_last_ns = Some(t);
            return;
        };
        if t <= last {
            return;
        }
        let dt = t - last;
        self.imu_last_ns = Some(t);
        // The period is the median of the last intervals: losses are rare
        // and only lengthen intervals, jitter goes either way.
        if !self.imu_intervals_ns.is_empty() {
            // Sorted on the stack: no allocation per IMU packet.
            let mut sorted = [0u64; IMU_INTERVALS];
            let n = self.imu_intervals_ns.len().min(IMU_INTERVALS);
            for (slot, &dt) in sorted.iter_mut().zip(&self.imu_intervals_ns) {
                *slot = dt;
            }
            let sorted = &mut sorted[..n];
            sorted.sort_unstable();
            let period = u128::from(sorted[n / 2].max(1));
            let dt = u128::from(dt);
            // A gap of 1.5 periods or more is a loss; one longer than
            // `MAX_IMU_GAP_PERIODS` is the clock jumping (a restart, a
            // broken timestamp), counted apart rather than as losses.
            if 2 * dt >= 3 * period {
                let periods = (dt + period / 2) / period;
                if periods > MAX_IMU_GAP_PERIODS {
                    self.stats.imu_time_jumps += 1;
                } else {
                    self.stats.imu_packets_lost += (periods - 1) as u64;
                }
            }
        }
        if self.imu_intervals_ns.len() == IMU_INTERVALS {
            self.imu_intervals_ns.pop_front();
        }
        self.imu_intervals_ns.push_back(dt);
    }

    /// Takes one IMU packet; returns the donuts it decided.
    pub fn push_imu(&mut self, payload: &[u8]) -> Vec<Donut> {
        let mut out = Vec::new();
        self.push_imu_into(payload, &mut out);
        out
    }

    /// [`DonutSelector::push_imu`], the donuts appended to `out` (no
    /// allocation when `out` has room).
    pub fn push_imu_into(&mut self, payload: &[u8], out: &mut Vec<Donut>) {
        let Ok(s) = ImuSample::parse(payload) else {
            self.stats.imu_packets_bad += 1;
            return;
        };
        self.count_imu_gap(s.gyro_ts_ns);
        let MotorMethod::Imu(sync) = self.method else {
            self.stats.imu_packets += 1;
            return;
        };
        if self.is_done() {
            self.stats.imu_packets += 1;
            return;
        }
        let t = s.gyro_ts_ns;
        if self.history.back().is_some_and(|&(last, _, _)| t <= last) {
            // Out of order or repeated: the integral needs time to advance.
            self.stats.imu_packets_out_of_order += 1;
            return;
        }
        self.stats.imu_packets += 1;
        // Frames that end before this sample are decided on the samples
        // before it.
        while self.pending.front().is_some_and(|f| f.end_ns < t) {
            if let Some(f) = self.pending.pop_front() {
                out.extend(self.decide_imu(f, &sync));
            }
        }
        let g = s.gyro_deg_s.map(f64::from);
        let rate = g[0] * sync.axis[0] + g[1] * sync.axis[1] + g[2] * sync.axis[2];
        let angle = match self.history.back() {
            Some(&(t1, r1, a1)) => a1 + 0.5 * (r1 + rate) * (t - t1) as f64 * 1e-9,
            None => 0.0,
        };
        self.history.push_back((t, rate, angle));
        let hold_ns = (sync.hold_s * 1e9) as u64;
        if rate.abs() > sync.threshold_deg_s {
            self.last_loud_ns = Some(t);
            if let Phase::Settled { frames } = self.phase {
                // The motor moves on without a donut taken in this rest.
                if frames > 0 || self.next > 0 {
                    let (scan, index) = self.position();
                    self.stats.donuts_missed += 1;
                    self.stats.warn(format!(
                        "scan {scan} donut {index}: the motor moved on before a complete still frame came"
                    ));
                    self.next += 1;
                }
            }
            self.phase = Phase::Moving;
        } else if self.phase == Phase::Moving && self.last_loud_ns.is_some_and(|l| t >= l + hold_ns)
        {
            self.phase = Phase::Settled { frames: 0 };
        }
        // Keep what the pending frames and the next ones may look at.
        let keep_from = self
            .pending
            .front()
            .map_or(t, |f| f.start_ns)
            .saturating_sub(hold_ns + 2_000_000_000);
        while self.history.len() > 2 && self.history[1].0 < keep_from {
            self.history.pop_front();
        }
    }

    /// (scan, donut index) of the next donut.
    fn position(&self) -> (u32, u32) {
        let n = self.donuts_per_scan();
        ((self.next / n) as u32, (self.next % n) as u32)
    }

    fn gyro_angle_at(&self, t: u64) -> Option<f64> {
        let mut before = None;
        for &(ts, _, a) in &self.history {
            if ts > t {
                return Some(before.map_or(a, |(tb, ab): (u64, f64)| {
                    let w = (t - tb) as f64 / (ts - tb) as f64;
                    ab + w * (a - ab)
                }));
            }
            before = Some((ts, a));
        }
        before.map(|(_, a)| a)
    }

    fn take(&mut self, f: TimedFrame, gyro_angle: Option<f64>, tolerance: f64) -> Donut {
        let (mut scan, mut index) = self.position();
        let mut off_schedule = false;
        if let (Some(g), Some((_, pg))) = (gyro_angle, self.previous_gyro) {
            if index > 0 {
                let angles = &self.schedule.angles_deg;
                let expected = angles[index as usize] - angles[index as usize - 1];
                let turned = g - pg;
                let err = (turned - expected).abs();
                if err > tolerance && self.is_return(turned, tolerance) {
                    // The motor went back to the first angle: the donuts
                    // taken so far were the end of a scan whose start this
                    // stream did not see. This rest starts a new scan.
                    self.stats.scans_restarted += 1;
                    self.stats.warn(format!(
                        "scan {scan} donut {index}: the gyro turned {turned:.3}° back to the first donut's angle (the stream began in the middle of a scan): scan {scan} is given up, scan {} starts here",
                        scan + 1
                    ));
                    let n = self.donuts_per_scan();
                    self.next = (self.next / n + 1) * n;
                    (scan, index) = self.position();
                } else {
                    self.stats.max_angle_error_deg = self.stats.max_angle_error_deg.max(err);
                    if err > tolerance {
                        off_schedule = true;
                        self.stats.angle_mismatches += 1;
                        self.stats.warn(format!(
                            "scan {scan} donut {index}: the gyro turned {turned:.3}° since the last donut, the schedule {expected:.3}°"
                        ));
                    }
                }
            }
        }
        let angle_deg = self.schedule.angles_deg[index as usize];
        if let Some(g) = gyro_angle {
            self.previous_gyro = Some((f.start_ns, g));
        }
        self.next += 1;
        self.stats.donuts += 1;
        Donut {
            scan,
            index,
            angle_deg,
            frame: f,
            gyro_angle_deg: gyro_angle,
            off_schedule,
        }
    }

    /// Whether a turn of `turned` degrees is the return from one of the
    /// schedule's donuts after the first to the first one's angle (modulo
    /// a whole turn), within `tolerance`. The donut the motor returned
    /// from is not known (the stream may have begun anywhere), so every
    /// one is tried. A schedule that turns on by whole turns (6 × 60°)
    /// returns by a step like any other: a start in the middle of its scan
    /// cannot be seen by the gyro.
    fn is_return(&self, turned: f64, tolerance: f64) -> bool {
        let angles = &self.schedule.angles_deg;
        angles.iter().skip(1).any(|&a| {
            let d = (turned - (angles[0] - a)).rem_euclid(360.0);
            d.min(360.0 - d) <= tolerance
        })
    }

    fn decide_imu(&mut self, f: TimedFrame, sync: &ImuSync) -> Option<Donut> {
        if self.is_done() {
            self.discarded.push(f.frame);
            return None;
        }
        let hold_ns = (sync.hold_s * 1e9) as u64;
        let from = f.start_ns.saturating_sub(hold_ns);
        let quiet = self
            .history
            .iter()
            .filter(|&&(t, _, _)| t >= from && t <= f.end_ns)
            .all(|&(_, r, _)| r.abs() <= sync.threshold_deg_s)
            && self.last_loud_ns.is_none_or(|l| l < from);
        let due = self.phase != Phase::Waiting;
        if !(quiet && due) {
            self.stats.frames_not_still += 1;
            self.discarded.push(f.frame);
            return None;
        }
        if let Phase::Settled { frames } = &mut self.phase {
            *frames += 1;
        }
        if !f.frame.is_complete() {
            self.stats.frames_incomplete_skipped += 1;
            let (scan, index) = self.position();
            self.stats.warn(format!(
                "scan {scan} donut {index}: frame {} incomplete ({} of {} columns), the next complete frame is taken",
                f.frame.frame_id, f.frame.columns_received, f.frame.columns_expected
            ));
            self.discarded.push(f.frame);
            return None;
        }
        let mid = f.start_ns + (f.end_ns - f.start_ns) / 2;
        let g = self.gyro_angle_at(mid);
        self.phase = Phase::Waiting;
        Some(self.take(f, g, sync.tolerance_deg))
    }

    fn decide_schedule(&mut self, f: TimedFrame, out: &mut Vec<Donut>) {
        let t0 = *self.t0_ns.get_or_insert(f.start_ns);
        let n = self.donuts_per_scan();
        let rel = |ns: u64| (ns.saturating_sub(t0)) as f64 * 1e-9;
        // The schedule repeats: scan s is shifted by s × its length.
        let period = self.timeline.last().map_or(0.0, |d| d.leave_s);
        // Whole scans that passed before this frame are skipped at once
        // (their donuts counted missed), not window by window: a frame
        // whose timestamp jumped (a bit flip, a clock step) must not cost
        // time in proportion to the jump. A jump past MAX_SCANS_SKIPPED
        // scans is not believed: the frame is not taken.
        if period > 0.0 {
            let (scan, index) = ((self.next / n) as u32, (self.next % n) as usize);
            let to = self.timeline[index].leave_s + f64::from(scan) * period;
            let behind = ((rel(f.end_ns) - to) / period).floor();
            if behind > MAX_SCANS_SKIPPED {
                self.stats.frames_not_still += 1;
                self.stats.warn(format!(
                    "frame {}: its time is more than {MAX_SCANS_SKIPPED} scans past the schedule (a timestamp jump?): not taken",
                    f.frame.frame_id
                ));
                self.discarded.push(f.frame);
                return;
            }
            if behind >= 1.0 {
                let skipped = behind as u64 * n;
                self.stats.donuts_missed += skipped;
                self.stats.warn(format!(
                    "scan {scan} donut {index}: {skipped} donut windows passed without a complete frame"
                ));
                self.next += skipped;
            }
        }
        loop {
            let (scan, index) = ((self.next / n) as u32, (self.next % n) as usize);
            let d = self.timeline[index];
            let shift = f64::from(scan) * period;
            let (from, to) = (d.settled_s + shift, d.leave_s + shift);
            if rel(f.end_ns) > to + 1e-9 {
                // The window passed without a complete frame in it.
                self.stats.donuts_missed += 1;
                self.stats.warn(format!(
                    "scan {scan} donut {index}: no complete frame between {from:.3} s and {to:.3} s"
                ));
                self.next += 1;
                continue;
            }
            if rel(f.start_ns) + 1e-9 < from {
                self.stats.frames_not_still += 1;
                self.discarded.push(f.frame);
                break;
            }
            if f.frame.is_complete() {
                out.push(self.take(f, None, 0.0));
            } else {
                self.stats.frames_incomplete_skipped += 1;
                self.stats.warn(format!(
                    "scan {scan} donut {index}: frame {} incomplete, the next complete frame is taken",
                    f.frame.frame_id
                ));
                self.discarded.push(f.frame);
            }
            break;
        }
    }

    /// Takes one timed frame; returns the donuts decided.
    pub fn push_frame(&mut self, f: TimedFrame) -> Vec<Donut> {
        let mut out = Vec::new();
        self.push_frame_into(f, &mut out);
        out
    }

    /// [`DonutSelector::push_frame`], the donuts appended to `out` (no
    /// allocation when `out` has room).
    pub fn push_frame_into(&mut self, f: TimedFrame, out: &mut Vec<Donut>) {
        self.stats.frames += 1;
        if self.is_done() {
            self.discarded.push(f.frame);
            return;
        }
        match self.method {
            MotorMethod::Imu(sync) => {
                self.pending.push_back(f);
                // No IMU samples coming (a wrong port, a sensor without
                // IMU stream): frames are decided on what there is rather
                // than held without bound.
                while self.pending.len() > MAX_PENDING_FRAMES {
                    if let Some(f) = self.pending.pop_front() {
                        out.extend(self.decide_imu(f, &sync));
                    }
                }
            }
            MotorMethod::Schedule => self.decide_schedule(f, out),
            MotorMethod::EveryCompleteFrame => {
                if f.frame.is_complete() {
                    out.push(self.take(f, None, 0.0));
                } else {
                    self.stats.frames_incomplete_skipped += 1;
                    self.discarded.push(f.frame);
                }
            }
        }
    }

    /// The frames looked at and not taken since the last call (their
    /// images can go back to the assembler: [`TimedAssembler::recycle`]).
    pub fn take_discarded(&mut self) -> std::vec::Drain<'_, RangeFrame> {
        self.discarded.drain(..)
    }

    /// Ends the stream: frames still waiting for IMU samples are decided on
    /// those there are.
    pub fn finish(&mut self) -> Vec<Donut> {
        let mut out = Vec::new();
        if let MotorMethod::Imu(sync) = self.method {
            while let Some(f) = self.pending.pop_front() {
                out.extend(self.decide_imu(f, &sync));
            }
        }
        self.discarded.clear();
        out
    }

    /// The counts so far.
    pub fn stats(&self) -> &MotorStats {
        &self.stats
    }
}

/// Frames with their sensor times, from datagrams.
#[derive(Debug)]
pub struct TimedAssembler {
    assembler: FrameAssembler,
    format: PacketFormat,
    lidar_port: u16,
    current: Option<(u64, u64)>,
}

impl TimedAssembler {
    /// An assembler of `info`'s lidar packets.
    pub fn new(info: &SensorInfo) -> Result<Self, MotorError> {
        let format = info
            .packet_format()
            .map_err(|e| ScanError::Assembler(e.into()))?;
        Ok(TimedAssembler {
            assembler: FrameAssembler::new(info)?,
            format,
            lidar_port: info.udp_port_lidar,
            current: None,
        })
    }

    fn times(&self, d: &Datagram) -> Option<(u64, u64)> {
        if d.dst_port != self.lidar_port {
            return None;
        }
        let p = LidarPacket::new_checked(&d.payload, &self.format).ok()?;
        let ts = p.columns().map(|c| c.timestamp_ns()).filter(|&t| t != 0);
        ts.fold(None, |acc: Option<(u64, u64)>, t| {
            Some(acc.map_or((t, t), |(a, b)| (a.min(t), b.max(t))))
        })
    }

    fn merge(a: Option<(u64, u64)>, b: Option<(u64, u64)>) -> Option<(u64, u64)> {
        match (a, b) {
            (Some((a0, a1)), Some((b0, b1))) => Some((a0.min(b0), a1.max(b1))),
            (x, None) | (None, x) => x,
        }
    }

    fn timed(&self, frame: RangeFrame) -> TimedFrame {
        let (start_ns, end_ns) = self.current.unwrap_or((0, 0));
        TimedFrame {
            frame,
            start_ns,
            end_ns,
        }
    }

    /// Takes one datagram; returns the frames it finished (the one it
    /// completed, or the incomplete one it ended by beginning the next),
    /// with their times.
    pub fn push(&mut self, d: &Datagram) -> Vec<TimedFrame> {
        self.push_frames(d).into_iter().flatten().collect()
    }

    /// [`TimedAssembler::push`] without allocating: the frame the datagram
    /// ended, then the one it completed.
    pub fn push_frames(&mut self, d: &Datagram) -> [Option<TimedFrame>; 2] {
        let times = self.times(d);
        let p = self.assembler.push_detailed(d);
        let mut ended = None;
        if p.new_frame {
            // The frame in progress ended before this datagram.
            ended = p.ended.map(|f| self.timed(f));
            self.current = times;
        } else {
            self.current = Self::merge(self.current, times);
        }
        [ended, p.completed.map(|f| self.timed(f))]
    }

    /// Gives a frame's image back (see [`FrameAssembler::recycle`]).
    pub fn recycle(&mut self, frame: RangeFrame) {
        self.assembler.recycle(frame);
    }

    /// The frame counts so far (see [`FrameAssembler::stats`]).
    pub fn stats(&self) -> &ScanStats {
        self.assembler.stats()
    }

    /// Ends the stream: the last frame and the counts.
    pub fn finish(self) -> (Option<TimedFrame>, ScanStats) {
        let current = self.current;
        let (last, stats) = self.assembler.finish();
        let last = last.map(|frame| {
            let (start_ns, end_ns) = current.unwrap_or((0, 0));
            TimedFrame {
                frame,
                start_ns,
                end_ns,
            }
        });
        (last, stats)
    }
}

/// Datagrams (lidar and IMU, in arrival order) into donuts.
#[derive(Debug)]
pub struct DonutStream {
    frames: TimedAssembler,
    selector: DonutSelector,
    imu_port: u16,
}

impl DonutStream {
    /// A stream of `info`'s sensor with its IMU on `imu_port`.
    pub fn new(
        info: &SensorInfo,
        imu_port: u16,
        method: MotorMethod,
        schedule: MotorSchedule,
    ) -> Result<Self, MotorError> {
        let period = 1.0 / f64::from(info.frequency_hz.max(1));
        Ok(DonutStream {
            frames: TimedAssembler::new(info)?,
            selector: DonutSelector::new(method, schedule, period),
            imu_port,
        })
    }

    /// Takes one datagram; returns the donuts decided.
    pub fn push(&mut self, d: &Datagram) -> Vec<Donut> {
        let mut out = Vec::new();
        self.push_into(d, &mut out);
        out
    }

    /// [`DonutStream::push`], the donuts appended to `out`. The images of
    /// frames not taken go back to the assembler; with `out` reused and
    /// every donut given back ([`DonutStream::recycle`]) once used, the
    /// stream allocates nothing per datagram in steady state.
    pub fn push_into(&mut self, d: &Datagram, out: &mut Vec<Donut>) {
        if d.dst_port == self.imu_port && d.dst_port != self.frames.lidar_port {
            self.selector.push_imu_into(&d.payload, out);
        } else {
            for f in self.frames.push_frames(d).into_iter().flatten() {
                self.selector.push_frame_into(f, out);
            }
        }
        for f in self.selector.take_discarded() {
            self.frames.recycle(f);
        }
    }

    /// Gives a donut's frame image back once it is used (meshed, copied).
    pub fn recycle(&mut self, donut: Donut) {
        self.frames.recycle(donut.frame.frame);
    }

    /// Stops after `scans` whole scans (see [`DonutSelector::with_scan_limit`]).
    pub fn with_scan_limit(mut self, scans: u32) -> Self {
        self.selector = self.selector.with_scan_limit(scans);
        self
    }

    /// Whether the scan limit is reached.
    pub fn is_done(&self) -> bool {
        self.selector.is_done()
    }

    /// The motor counts so far.
    pub fn motor_stats(&self) -> &MotorStats {
        self.selector.stats()
    }

    /// The frame counts so far (see [`FrameAssembler::stats`]).
    pub fn scan_stats(&self) -> &ScanStats {
        self.frames.stats()
    }

    /// Ends the stream: the donuts still to decide, the frame counts and
    /// the motor counts.
    pub fn finish(self) -> (Vec<Donut>, ScanStats, MotorStats) {
        let DonutStream {
            frames,
            mut selector,
            ..
        } = self;
        let (last, scan) = frames.finish();
        let mut out = Vec::new();
        if let Some(f) = last {
            out.extend(selector.push_frame(f));
        }
        out.extend(selector.finish());
        (out, scan, selector.stats)
    }
}

/// The IMU port a metadata document names (`udp_port_imu` at the top level
/// or in `config_params`), else 7503.
pub fn imu_port_of_metadata(text: &str) -> u16 {
    let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
        return DEFAULT_IMU_PORT;
    };
    v.get("udp_port_imu")
        .or_else(|| v.get("config_params").and_then(|c| c.get("udp_port_imu")))
        .and_then(serde_json::Value::as_u64)
        .and_then(|p| u16::try_from(p).ok())
        .filter(|&p| p != 0)
        .unwrap_or(DEFAULT_IMU_PORT)
}

/// Ouster's default IMU port.
pub const DEFAULT_IMU_PORT: u16 = 7503;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imu_packets_round_trip_and_wrong_sizes_are_errors() {
        let s = ImuSample {
            sys_ts_ns: 1,
            accel_ts_ns: 2,
            gyro_ts_ns: 3,
            accel_g: [0.0, -0.5, 1.0],
            gyro_deg_s: [-30.0, 0.25, 4.0],
        };
        assert_eq!(ImuSample::parse(&s.encode()), Ok(s));
        assert_eq!(
            ImuSample::parse(&[0; 47]),
            Err(MotorError::ImuPacketSize { len: 47 })
        );
    }

    #[test]
    fn the_timeline_settles_half_a_frame_before_a_frame_starts() {
        let s = MotorSchedule::new(vec![0.0, 30.0, 90.0], 30.0, 0.5, 0.35, 0.1).unwrap();
        let t = s.timeline(0.1, &[0.0, 0.0, 1.0]);
        for d in &t[1..] {
            let phase = (d.settled_s / 0.1).fract();
            assert!((phase - 0.5).abs() < 1e-6, "{d:?}");
            assert!(d.stop_s >= d.move_start_s);
        }
        assert!((t[1].stop_s - t[1].move_start_s - 1.0).abs() < 1e-9);
        assert!((t[2].stop_s - t[2].move_start_s - 2.0).abs() < 1e-9);
        // The late settle: a whole second more between stop and settled.
        assert!(t[2].settled_s - t[2].stop_s >= 1.5 - 1e-9);
        assert_eq!(t[0].leave_s, t[1].move_start_s);
        let e = MotorSchedule::new(vec![0.0], 30.0, 0.5, 0.15, 0.1).unwrap_err();
        assert!(e.to_string().contains("dwell_s"), "{e}");
        assert!(MotorSchedule::new(vec![], 30.0, 0.5, 0.5, 0.1).is_err());
        assert!(MotorSchedule::new(vec![0.0], 0.0, 0.5, 0.5, 0.1).is_err());
    }

    #[test]
    fn the_imu_port_comes_from_the_metadata() {
        assert_eq!(imu_port_of_metadata(r#"{"udp_port_imu": 9000}"#), 9000);
        assert_eq!(
            imu_port_of_metadata(r#"{"config_params": {"udp_port_imu": 9001}}"#),
            9001
        );
        assert_eq!(imu_port_of_metadata("{}"), 7503);
    }
}

/// A motor controller's announcement (`--motor external`): one text line,
/// `settled <k> <deg>` (donut k of the scan is at `deg` degrees and still)
/// or `moving`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotorEvent {
    /// The motor stands still at donut `k`'s angle.
    Settled {
        /// The donut of the scan, from 0.
        k: u32,
        /// Its angle, degrees.
        deg: f64,
    },
    /// The motor turns.
    Moving,
}

impl MotorEvent {
    /// Parses one line (surrounding white space ignored).
    pub fn parse(line: &str) -> Result<Self, MotorError> {
        let bad = |why: &str| MotorError::Schedule {
            field: "controller line",
            why: format!("'{}': {why}", line.trim()),
        };
        let mut words = line.split_whitespace();
        match (words.next(), words.next(), words.next(), words.next()) {
            (Some("moving"), None, None, None) => Ok(MotorEvent::Moving),
            (Some("settled"), Some(k), Some(deg), None) => {
                let k = k
                    .parse()
                    .map_err(|_| bad("the donut is not a whole number"))?;
                let deg: f64 = deg.parse().map_err(|_| bad("the angle is not a number"))?;
                if !deg.is_finite() {
                    return Err(bad("the angle is not finite"));
                }
                Ok(MotorEvent::Settled { k, deg })
            }
            _ => Err(bad("expected `settled <k> <deg>` or `moving`")),
        }
    }
}

/// Donuts from a motor controller's announcements: the first complete
/// frame whose first packet arrived after `settled k` (and before the next
/// `moving`) is donut k, at the announced angle. Times are the host's
/// receive times, ns.
#[derive(Debug, Default)]
pub struct ExternalSync {
    donuts_per_scan: u32,
    /// The rest announced last: (k, deg, since ns, taken).
    settled: Option<(u32, f64, u64, bool)>,
    scan: u32,
    stats: MotorStats,
}

impl ExternalSync {
    /// A synchroniser for scans of `donuts_per_scan` donuts.
    pub fn new(donuts_per_scan: u32) -> Self {
        ExternalSync {
            donuts_per_scan: donuts_per_scan.max(1),
            ..ExternalSync::default()
        }
    }

    /// Takes an announcement received at `at_ns`.
    pub fn event(&mut self, e: MotorEvent, at_ns: u64) {
        match e {
            MotorEvent::Moving => {
                if let Some((k, _, _, false)) = self.settled {
                    self.stats.donuts_missed += 1;
                    self.stats.warn(format!(
                        "controller donut {k}: the motor moved on before a complete frame came"
                    ));
                }
                self.settled = None;
            }
            MotorEvent::Settled { k, deg } => {
                if k >= self.donuts_per_scan {
                    self.stats.warn(format!(
                        "controller announced donut {k}, but a scan has {} donuts: ignored",
                        self.donuts_per_scan
                    ));
                    self.settled = None;
                    return;
                }
                if k == 0 && self.stats.donuts > 0 {
                    self.scan += 1;
                }
                self.settled = Some((k, deg, at_ns, false));
            }
        }
    }

    /// Takes a frame whose first packet arrived at `first_rx_ns`.
    pub fn frame(&mut self, f: TimedFrame, first_rx_ns: u64) -> Option<Donut> {
        self.stats.frames += 1;
        let Some((k, deg, since, taken)) = self.settled else {
            self.stats.frames_not_still += 1;
            return None;
        };
        if taken || first_rx_ns < since {
            self.stats.frames_not_still += 1;
            return None;
        }
        if !f.frame.is_complete() {
            self.stats.frames_incomplete_skipped += 1;
            return None;
        }
        self.settled = Some((k, deg, since, true));
        self.stats.donuts += 1;
        Some(Donut {
            scan: self.scan,
            index: k,
            angle_deg: deg,
            frame: f,
            gyro_angle_deg: None,
            off_schedule: false,
        })
    }

    /// The counts so far.
    pub fn stats(&self) -> &MotorStats {
        &self.stats
    }
}

/// A connection to a motor controller: TCP (`HOST:PORT` or
/// `tcp://HOST:PORT`: oramg connects) or UDP (`udp://ADDR:PORT`: oramg
/// listens; each datagram holds one or more lines). A reader thread sends
/// every announcement with its receive time (ns since the epoch) into
/// `events`; lines that do not parse are sent as errors.
#[derive(Debug)]
pub struct MotorLink {
    /// The announcements, in arrival order.
    pub events: std::sync::mpsc::Receiver<(Result<MotorEvent, MotorError>, u64)>,
    /// The address connected to or listened on.
    pub addr: std::net::SocketAddr,
}

fn epoch_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl MotorLink {
    /// Connects (TCP) or binds (UDP) `addr`.
    pub fn open(addr: &str) -> std::io::Result<Self> {
        use std::io::BufRead;
        use std::net::ToSocketAddrs;
        let (tx, events) = std::sync::mpsc::channel();
        if let Some(a) = addr.strip_prefix("udp://") {
            let socket = std::net::UdpSocket::bind(a)?;
            let local = socket.local_addr()?;
            std::thread::spawn(move || {
                let mut buf = [0u8; 2048];
                while let Ok(n) = socket.recv(&mut buf) {
                    let at = epoch_ns();
                    for line in String::from_utf8_lossy(&buf[..n]).lines() {
                        if !line.trim().is_empty()
                            && tx.send((MotorEvent::parse(line), at)).is_err()
                        {
                            return;
                        }
                    }
                }
            });
            return Ok(MotorLink {
                events,
                addr: local,
            });
        }
        let a = addr.strip_prefix("tcp://").unwrap_or(addr);
        let target = a.to_socket_addrs()?.next().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, format!("{a}: no address"))
        })?;
        let stream =
            std::net::TcpStream::connect_timeout(&target, std::time::Duration::from_secs(5))?;
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stream).lines() {
                let Ok(line) = line else { return };
                if !line.trim().is_empty()
                    && tx.send((MotorEvent::parse(&line), epoch_ns())).is_err()
                {
                    return;
                }
            }
        });
        Ok(MotorLink {
            events,
            addr: target,
        })
    }
}

#[cfg(test)]
mod external_tests {
    use super::*;

    fn frame(id: u16, complete: bool) -> TimedFrame {
        TimedFrame {
            frame: RangeFrame {
                frame_id: id,
                ranges: vec![],
                reflectivity: vec![],
                columns_received: if complete { 4 } else { 3 },
                columns_expected: 4,
                second: None,
                columns_off_mode: 0,
                column_span: None,
                timing_off_mode: false,
                unused_channel_returns: 0,
                channels_off_mode: false,
            },
            start_ns: 0,
            end_ns: 0,
        }
    }

    /// A still IMU packet stamped `t` (every clock).
    fn packet(t: u64) -> [u8; IMU_PACKET_BYTES] {
        ImuSample {
            sys_ts_ns: t,
            accel_ts_ns: t,
            gyro_ts_ns: t,
            accel_g: [0.0, 0.0, 1.0],
            gyro_deg_s: [0.0; 3],
        }
        .encode()
    }

    #[test]
    fn each_imu_datagram_is_counted_once() {
        // Found by the `live` fuzz target: a repeated gyro time was counted
        // as taken and as bad.
        let schedule = MotorSchedule::new(vec![0.0, 33.537], 90.0, 0.2, 0.3, 0.1).unwrap();
        let method = MotorMethod::Imu(ImuSync::with_axis([0.0, 0.0, 1.0]));
        let mut s = DonutSelector::new(method, schedule, 0.1);
        for t in [10, 20, 20, 15, 30] {
            let _ = s.push_imu(&packet(t));
        }
        let _ = s.push_imu(&[0u8; 7]);
        let st = s.stats();
        assert_eq!(
            (
                st.imu_packets,
                st.imu_packets_out_of_order,
                st.imu_packets_bad
            ),
            (3, 2, 1)
        );
    }

    #[test]
    fn lost_imu_packets_are_counted_from_gaps_in_the_gyro_times() {
        let schedule = MotorSchedule::new(vec![0.0, 33.537], 90.0, 0.2, 0.3, 0.1).unwrap();
        for method in [
            MotorMethod::Imu(ImuSync::with_axis([0.0, 0.0, 1.0])),
            MotorMethod::Schedule,
        ] {
            let mut s = DonutSelector::new(method.clone(), schedule.clone(), 0.1);
            // A 100 Hz stream with ±2 ms jitter (no loss), then one packet
            // missing (20 ms), then three (40 ms), then a repeat (not a
            // loss, not a gap).
            let ms = 1_000_000u64;
            let mut times = vec![0, 10 * ms, 22 * ms, 30 * ms, 41 * ms, 50 * ms];
            times.extend([70 * ms, 80 * ms, 120 * ms, 120 * ms, 130 * ms]);
            // Then the clock jumps by centuries: not a loss of 10^11
            // packets, and no overflow.
            times.push(u64::MAX - 2_000 * ms);
            for t in times {
                let _ = s.push_imu(&packet(t + 1_000 * ms));
            }
            let st = s.stats();
            assert_eq!(st.imu_packets_lost, 1 + 3, "{method:?}");
            assert_eq!(st.imu_time_jumps, 1, "{method:?}");
            assert_eq!(st.imu_packets + st.imu_packets_out_of_order, 12);
        }
    }

    #[test]
    fn a_timestamp_jump_costs_no_time_and_is_counted() {
        // Found by the `live` fuzz target: a frame stamped centuries after
        // the schedule walked every donut window in between (a hang).
        let schedule = MotorSchedule::new(vec![0.0, 33.537, 67.074], 90.0, 0.2, 0.3, 0.1).unwrap();
        let mut s = DonutSelector::new(MotorMethod::Schedule, schedule, 0.1);
        let at = |ns: u64, id: u16| {
            let mut f = frame(id, true);
            (f.start_ns, f.end_ns) = (ns, ns + 99_000_000);
            f
        };
        assert_eq!(s.push_frame(at(0, 1)).len(), 1);
        let t = std::time::Instant::now();
        assert!(s.push_frame(at(u64::MAX / 2, 2)).is_empty());
        assert!(t.elapsed().as_secs() < 1);
        assert_eq!(s.stats().frames_not_still, 1);
        assert!(s
            .stats()
            .warnings
            .iter()
            .any(|w| w.contains("timestamp jump")));
        // A believable pause (a few scans) skips whole scans at once, each
        // of their donuts counted missed.
        let period_ns = (s.timeline.last().unwrap().leave_s * 1e9) as u64;
        let before = s.stats().donuts_missed;
        let _ = s.push_frame(at(5 * period_ns + 1_000_000, 3));
        assert!(s.stats().donuts_missed >= before + 12, "{:?}", s.stats());
    }

    #[test]
    fn controller_lines_parse_and_bad_ones_are_errors() {
        assert_eq!(MotorEvent::parse(" moving\r"), Ok(MotorEvent::Moving));
        assert_eq!(
            MotorEvent::parse("settled 3 100.611"),
            Ok(MotorEvent::Settled { k: 3, deg: 100.611 })
        );
        for bad in [
            "settled",
            "settled x 1",
            "settled 1 nan",
            "stop",
            "moving now",
        ] {
            assert!(MotorEvent::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_first_complete_frame_after_settled_is_the_donut() {
        let mut s = ExternalSync::new(2);
        assert!(s.frame(frame(1, true), 100).is_none());
        s.event(MotorEvent::Settled { k: 0, deg: 0.0 }, 150);
        // Began before the announcement: not taken.
        assert!(s.frame(frame(2, true), 140).is_none());
        // Incomplete: counted, the next one taken.
        assert!(s.frame(frame(3, false), 200).is_none());
        let d = s.frame(frame(4, true), 300).unwrap();
        assert_eq!((d.index, d.frame.frame.frame_id), (0, 4));
        assert!(s.frame(frame(5, true), 400).is_none());
        s.event(MotorEvent::Moving, 450);
        s.event(MotorEvent::Settled { k: 1, deg: 40.0 }, 500);
        // Moved on before a frame: missed.
        s.event(MotorEvent::Moving, 550);
        s.event(MotorEvent::Settled { k: 0, deg: 0.0 }, 600);
        let d = s.frame(frame(9, true), 700).unwrap();
        assert_eq!((d.scan, d.index), (1, 0));
        let st = s.stats();
        assert_eq!(
            (st.donuts, st.donuts_missed, st.frames_incomplete_skipped),
            (2, 1, 1)
        );
    }

    #[test]
    fn a_controller_over_tcp_and_udp_is_heard() {
        use std::io::Write;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let server = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            s.write_all(b"moving\nsettled 1 33.537\nnonsense\n")
                .unwrap();
        });
        let link = MotorLink::open(&format!("tcp://{addr}")).unwrap();
        server.join().unwrap();
        let got: Vec<_> = link.events.iter().take(3).map(|(e, _)| e).collect();
        assert_eq!(got[0], Ok(MotorEvent::Moving));
        assert_eq!(got[1], Ok(MotorEvent::Settled { k: 1, deg: 33.537 }));
        assert!(got[2].is_err());
        let link = MotorLink::open("udp://127.0.0.1:0").unwrap();
        let client = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        client.send_to(b"settled 0 0\nmoving\n", link.addr).unwrap();
        let got: Vec<_> = link.events.iter().take(2).map(|(e, _)| e).collect();
        assert_eq!(
            got,
            [
                Ok(MotorEvent::Settled { k: 0, deg: 0.0 }),
                Ok(MotorEvent::Moving)
            ]
        );
    }
}
