//! A recording's donut frames, taken the same way by every command that
//! meshes a recording (`mesh`, `points`): the datagrams streamed into the
//! frame assembler, or into the motor synchronisation with `--motor`; the
//! frames that are the donuts and their motor angles, or a clear error
//! saying why there are not enough.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context};
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::{PcapStats, UdpReader};
use oramg::motor::{DonutStream, MotorStats};
use oramg::rigspec::RigSpec;
use oramg::scan::{FrameAssembler, RangeFrame, ScanStats};

use super::motor_args::{MotorArgs, MotorChoice};
use super::progress::Progress;
use super::report::ms_since;

/// What a recording is read with.
pub struct RecordingInput<'a> {
    /// The recording.
    pub pcap: &'a Path,
    /// Its sensor.
    pub info: &'a SensorInfo,
    /// The metadata's text (for the IMU port).
    pub metadata_text: &'a str,
    /// The motor synchronisation flags.
    pub motor: &'a MotorArgs,
    /// The rig flags and file.
    pub spec: &'a RigSpec,
    /// `--strict`: refuse a damaged recording.
    pub strict: bool,
}

/// A recording's donuts.
pub struct RecordingDonuts {
    /// The donut frames, in donut order (at least as many as `angles`;
    /// the first `angles.len()` are the donuts).
    pub frames: Vec<RangeFrame>,
    /// The donuts' motor angles, degrees.
    pub angles: Vec<f64>,
    /// The frame assembly's counts.
    pub scan: ScanStats,
    /// The motor synchronisation's counts (with `--motor`).
    pub motor: Option<MotorStats>,
    /// The capture's counts.
    pub pcap: PcapStats,
    /// Reading (from `started`, the metadata included), ms.
    pub read_ms: f64,
    /// Assembling, ms.
    pub assemble_ms: f64,
}

/// Reads `i.pcap` into donuts (see the module documentation); `started`:
/// when the command began (the read time counts from it).
pub fn donuts_of_recording(
    i: RecordingInput<'_>,
    started: Instant,
) -> anyhow::Result<RecordingDonuts> {
    let file = File::open(i.pcap).with_context(|| format!("cannot open {}", i.pcap.display()))?;
    let file_bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    // The recording is streamed: datagrams go to the assembler as they are
    // read, and only complete frames are kept.
    let position = std::rc::Rc::new(std::cell::Cell::new(0u64));
    let counted = CountingRead {
        inner: BufReader::new(file),
        position: position.clone(),
    };
    let mut reader =
        UdpReader::new(counted).with_context(|| format!("reading {}", i.pcap.display()))?;
    let mut assembler = FrameAssembler::new(i.info)
        .with_context(|| format!("assembling the frames of {}", i.pcap.display()))?;
    // With --motor, the donuts are picked from every frame by the motor's
    // schedule or the sensor's gyro.
    let mut synced = match i.motor.choice(i.info)? {
        None => None,
        Some(MotorChoice::External(_)) => {
            bail!("--motor external is for `oramg live`: a recording has no motor controller")
        }
        Some(MotorChoice::Method(method)) => {
            let angles = i.spec.angles(oramg_core::rig::THESIS_DONUTS as usize);
            let schedule = i.motor.schedule(i.info, angles)?;
            let imu_port = oramg::motor::imu_port_of_metadata(i.metadata_text);
            Some(DonutStream::new(i.info, imu_port, method, schedule)?.with_scan_limit(1))
        }
    };
    let mut donuts = Vec::new();
    let read_ms = ms_since(started);
    let reading = Progress::bar(file_bytes, &format!("reading {}", i.pcap.display()));
    let mut complete = Vec::new();
    let mut assemble = std::time::Duration::ZERO;
    let mut read = std::time::Duration::ZERO;
    loop {
        let t = Instant::now();
        let next = reader
            .next_datagram()
            .with_context(|| format!("reading {}", i.pcap.display()))?;
        read += t.elapsed();
        let Some(d) = next else { break };
        let t = Instant::now();
        if let Some(s) = synced.as_mut() {
            donuts.extend(s.push(&d));
        } else if let Some(f) = assembler.push(&d) {
            if f.is_complete() {
                complete.push(f);
            }
        }
        assemble += t.elapsed();
        reading.set(position.get(), file_bytes);
    }
    let (scan, motor_stats) = match synced {
        Some(s) => {
            let (rest, scan, stats) = s.finish();
            donuts.extend(rest);
            for w in &stats.warnings {
                eprintln!("oramg: warning: {w}");
            }
            (scan, Some(stats))
        }
        None => {
            let (last, scan) = assembler.finish();
            complete.extend(last.filter(RangeFrame::is_complete));
            (scan, None)
        }
    };
    if let Some(w) = oramg::scan::sensor_status_text(&scan) {
        eprintln!("oramg: warning: {w}");
    }
    // A wider window than the metadata's: each frame would be meshed from
    // part of what the sensor sent (its other columns dropped, counted).
    if let Some(w) = oramg::scan::window_text(&scan, i.info) {
        bail!("{} refused: {w}", i.pcap.display());
    }
    // A scan given up (the recording began in mid-scan and the motor
    // returned to the first donut): only the scan after it is meshed.
    if let Some(last) = donuts.last().map(|d| d.scan) {
        donuts.retain(|d| d.scan == last);
    }
    i.motor.check_on_schedule(&donuts)?;
    let synced_angles: Vec<f64> = donuts.iter().map(|d| d.angle_deg).collect();
    complete.extend(donuts.into_iter().map(|d| d.frame.frame));
    let pcap_stats = reader.stats();
    drop(reading);
    if i.strict && pcap_stats.is_damaged() {
        bail!(
            "{} is damaged and --strict refuses it: {}",
            i.pcap.display(),
            damage_text(&pcap_stats)
        );
    }
    let read_ms = read_ms + read.as_secs_f64() * 1e3;
    let assemble_ms = assemble.as_secs_f64() * 1e3;

    let motor = if motor_stats.is_some() {
        let expected = i
            .spec
            .fixed_count()
            .unwrap_or(oramg_core::rig::THESIS_DONUTS as usize);
        if synced_angles.len() < expected {
            bail!(
                "{} gave {} of {expected} donut(s) by --motor {}: {} missed, {} incomplete frame(s) skipped, {} frame(s) of {} not still; {} IMU packet(s) on port {}",
                i.pcap.display(),
                synced_angles.len(),
                i.motor.motor.as_deref().unwrap_or_default().join(" "),
                motor_stats.as_ref().map_or(0, |m| m.donuts_missed),
                motor_stats.as_ref().map_or(0, |m| m.frames_incomplete_skipped),
                motor_stats.as_ref().map_or(0, |m| m.frames_not_still),
                motor_stats.as_ref().map_or(0, |m| m.frames),
                motor_stats.as_ref().map_or(0, |m| m.imu_packets),
                oramg::motor::imu_port_of_metadata(i.metadata_text)
            );
        }
        synced_angles.clone()
    } else {
        // Without a count from the flags or the rig file, every complete
        // frame is a donut.
        i.spec.angles(complete.len().max(1))
    };
    if motor.len() > oramg_core::rig::MAX_DONUTS && !i.spec.count_from_flags() {
        bail!(
            "{} holds {} complete frames, more than a rig's {} donuts: a field recording \
             (frames while the motor turns and settles as well as the donuts); choose the \
             donut frames with --motor imu, --motor schedule or --motor external, or take \
             the first N frames as donuts with --donuts N",
            i.pcap.display(),
            complete.len(),
            oramg_core::rig::MAX_DONUTS
        );
    }
    if complete.len() < motor.len() {
        let mut why = scan.diagnose(i.info);
        if pcap_stats.is_damaged() {
            why.push(format!(
                "the recording is damaged: {}",
                damage_text(&pcap_stats)
            ));
        }
        let why: String = why.iter().map(|w| format!("\n  - {w}")).collect();
        bail!(
            "{} holds {} complete frame(s) of {} ({} columns each); {} donut(s) were asked for{why}",
            i.pcap.display(),
            complete.len(),
            scan.frames,
            i.info.columns,
            motor.len()
        );
    }
    Ok(RecordingDonuts {
        frames: complete,
        angles: motor,
        scan,
        motor: motor_stats,
        pcap: pcap_stats,
        read_ms,
        assemble_ms,
    })
}

/// What was lost to damage, in words.
pub fn damage_text(s: &oramg::io::pcap::PcapStats) -> String {
    let mut parts = Vec::new();
    if let Some(d) = s.damage {
        parts.push(format!(
            "{} at byte {}; the {} byte(s) from there to the end were not read (the records before are kept)",
            d.describe(),
            s.damage_offset.unwrap_or(0),
            s.bytes_lost
        ));
    }
    if s.records_length_mismatch > 0 {
        parts.push(format!(
            "{} record(s) whose length field disagreed with their packet (read to the packet's end)",
            s.records_length_mismatch
        ));
    }
    if s.truncated > 0 {
        parts.push(format!(
            "{} record(s) cut by the snap length (dropped)",
            s.truncated
        ));
    }
    parts.join("; ")
}

/// A reader that tells how many bytes were read, for the progress bar.
struct CountingRead<R> {
    inner: R,
    position: std::rc::Rc<std::cell::Cell<u64>>,
}

impl<R: std::io::Read> std::io::Read for CountingRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.position.set(self.position.get() + n as u64);
        Ok(n)
    }
}
