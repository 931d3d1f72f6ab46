//! A whole field scan as the sensor streams it: the simulated gallery
//! scanned at the sensor's frame rate all the time while a motor turns it
//! between donuts, so the recording holds the frames taken while turning
//! and settling as well as the donuts; legacy lidar packets on the lidar
//! port and legacy IMU packets (48 bytes, 100 Hz) on the IMU port, the gyro
//! showing the motor's turns about the motor axis in the sensor frame.
//!
//! The frames taken once the motor has settled at donut k are exactly the
//! donuts of [`crate::sim::demo`] for the same rig and gallery
//! configuration (the same ray cast, the same noise), so a recording meshed
//! with motor synchronisation gives the demo's mesh byte for byte. Every
//! other frame is scanned at the motor angle of its middle, with noise of
//! its own.
//!
//! The simulated sensor's `lidar_to_sensor_transform` is the identity: its
//! lidar frame is its sensor (and IMU) frame.

use std::io::Write;
use std::time::Duration;

use oramg_core::rig::Rig;

use crate::io::pcap::Datagram;
use crate::motor::{motor_axis_in_sensor_frame, DonutTimes, ImuSample, MotorError, MotorSchedule};
use crate::sim::gallery::{self, GalleryConfig};

/// Why a field scan cannot be simulated or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FieldError {
    /// The rig is not valid.
    #[error("the rig: {0}")]
    Rig(oramg_core::RigError),
    /// The motor schedule is not valid.
    #[error(transparent)]
    Motor(#[from] MotorError),
    /// A field of the configuration is out of range.
    #[error("{field}: {why}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
    /// Writing the recording failed.
    #[error("writing the pcap: {0}")]
    Write(String),
}

/// The most a recording [`simulate`] builds in memory may hold.
pub const MAX_SIMULATED_BYTES: u64 = 2 << 30;

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldConfig {
    /// The gallery and its noise.
    pub gallery: GalleryConfig,
    /// The rig: beams, columns, mounting, and the donuts' motor angles.
    pub rig: Rig,
    /// Frames per second (the metadata's `lidar_mode` rate).
    pub frequency_hz: u32,
    /// Turning speed, deg/s.
    pub speed_deg_s: f64,
    /// Settle time after each stop, s.
    pub settle_s: f64,
    /// Dwell at each angle once settled, s.
    pub dwell_s: f64,
    /// Extra settle time per donut (a motor that settles late), s.
    pub extra_settle_s: Vec<f64>,
    /// Lidar packets left out: (donut, packet index within its frame).
    pub lost_packets: Vec<(u32, u32)>,
    /// IMU packets per second.
    pub imu_rate_hz: f64,
    /// Lidar UDP port.
    pub lidar_port: u16,
    /// IMU UDP port.
    pub imu_port: u16,
}

impl FieldConfig {
    /// The demo's rig and gallery at 10 Hz with the default motor.
    pub fn demo(gallery: GalleryConfig) -> Self {
        FieldConfig::new(gallery, crate::sim::demo::demo_rig())
    }

    /// `rig` in the gallery at 10 Hz with the default motor.
    pub fn new(gallery: GalleryConfig, rig: Rig) -> Self {
        FieldConfig {
            gallery,
            rig,
            frequency_hz: 10,
            speed_deg_s: crate::motor::DEFAULT_SPEED_DEG_S,
            settle_s: crate::motor::DEFAULT_SETTLE_S,
            dwell_s: crate::motor::DEFAULT_DWELL_S,
            extra_settle_s: Vec::new(),
            lost_packets: Vec::new(),
            imu_rate_hz: 100.0,
            lidar_port: 7502,
            imu_port: crate::motor::DEFAULT_IMU_PORT,
        }
    }

    /// The motor schedule the simulated controller follows (without the
    /// extra settle times).
    pub fn schedule(&self) -> Result<MotorSchedule, FieldError> {
        Ok(MotorSchedule::new(
            self.rig.motor_deg.to_vec(),
            self.speed_deg_s,
            self.settle_s,
            self.dwell_s,
            1.0 / f64::from(self.frequency_hz.max(1)),
        )?)
    }
}

/// A simulated field scan held in memory ([`simulate`]).
#[derive(Clone, Debug)]
pub struct FieldScan {
    /// Every UDP datagram in send order; `timestamp_ns` is the capture
    /// time (ns since the epoch).
    pub datagrams: Vec<Datagram>,
    /// The sensor's metadata (legacy flat JSON).
    pub metadata_json: String,
    /// The frame (counted from 0) of every donut.
    pub donut_frames: Vec<u32>,
    /// Frames in the recording.
    pub frames: u32,
    /// Lidar packets sent.
    pub lidar_packets: u32,
    /// IMU packets sent.
    pub imu_packets: u32,
    /// The motor's actual timeline (extra settle times included).
    pub timeline: Vec<DonutTimes>,
}

/// What a streamed field scan was ([`simulate_into`]): the
/// [`FieldScan`] without its datagrams, which went to the sink.
#[derive(Clone, Debug)]
pub struct FieldSummary {
    /// The sensor's metadata (legacy flat JSON).
    pub metadata_json: String,
    /// The frame (counted from 0) of every donut.
    pub donut_frames: Vec<u32>,
    /// Frames in the recording.
    pub frames: u32,
    /// Lidar packets sent.
    pub lidar_packets: u32,
    /// IMU packets sent.
    pub imu_packets: u32,
    /// Bytes of lidar and IMU payload sent.
    pub payload_bytes: u64,
    /// The motor's actual timeline (extra settle times included).
    pub timeline: Vec<DonutTimes>,
}

/// The most a streamed recording ([`simulate_into`]) may hold: it goes to
/// disk, and what is held in memory is one batch of frames and the
/// donuts, but a motor of 1e-9 deg/s would still write for days.
pub const MAX_STREAMED_BYTES: u64 = 64 << 30;

/// The sensor clock at the first frame, ns.
const SENSOR_T0_NS: u64 = 10_000_000_000;
/// Capture time of the first frame, ns since the epoch.
const CAPTURE_T0_NS: u64 = 1_790_000_000_000_000_000;
/// Gyro noise, deg/s (1σ per axis).
const GYRO_NOISE_DEG_S: f64 = 0.01;
/// Frames ray cast together (one rig, one seed).
const FRAMES_PER_CAST: usize = 8;
/// Peak gyro rate of the settle vibration at the stop, deg/s.
const RING_PEAK_DEG_S: f64 = 4.0;
/// Frequency of the settle vibration, Hz.
const RING_HZ: f64 = 25.0;

/// The motor's angle (degrees) and rate about its axis (deg/s, settle
/// vibration included) at `t` s.
fn motor_at(timeline: &[DonutTimes], t: f64) -> (f64, f64) {
    let mut angle = timeline.first().map_or(0.0, |d| d.angle_deg);
    for (k, d) in timeline.iter().enumerate().skip(1) {
        let from = timeline[k - 1].angle_deg;
        if t < d.move_start_s {
            return (angle, 0.0);
        }
        if t < d.stop_s {
            let w = (t - d.move_start_s) / (d.stop_s - d.move_start_s);
            let speed = (d.angle_deg - from) / (d.stop_s - d.move_start_s);
            return (from + w * (d.angle_deg - from), speed);
        }
        angle = d.angle_deg;
        if t < d.settled_s {
            let tau = t - d.stop_s;
            let len = d.settled_s - d.stop_s;
            let ring = RING_PEAK_DEG_S
                * (1.0 - 0.7 * tau / len)
                * (std::f64::consts::TAU * RING_HZ * tau).cos();
            return (angle, ring);
        }
    }
    (angle, 0.0)
}

/// Simulates the scan into memory (at most [`MAX_SIMULATED_BYTES`]; see
/// [`simulate_into`] for recordings of any size).
pub fn simulate(cfg: &FieldConfig) -> Result<FieldScan, FieldError> {
    let mut datagrams = Vec::new();
    let s = simulate_bounded(
        cfg,
        MAX_SIMULATED_BYTES,
        "the simulator holds in memory",
        &mut |d| {
            datagrams.push(d);
            Ok(())
        },
        &mut |_, _| {},
    )?;
    Ok(FieldScan {
        datagrams,
        metadata_json: s.metadata_json,
        donut_frames: s.donut_frames,
        frames: s.frames,
        lidar_packets: s.lidar_packets,
        imu_packets: s.imu_packets,
        timeline: s.timeline,
    })
}

/// Simulates the scan, giving each datagram to `sink` in send order as it
/// is made (the same datagrams [`simulate`] returns): only the donuts and
/// one batch of frames are held, so a recording of any rig reaches disk
/// as it is made, up to [`MAX_STREAMED_BYTES`]. `progress` is told the
/// frames done and the frames in all after each frame. An error of the
/// sink ends the simulation with it.
pub fn simulate_into(
    cfg: &FieldConfig,
    sink: &mut dyn FnMut(Datagram) -> Result<(), FieldError>,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<FieldSummary, FieldError> {
    simulate_bounded(
        cfg,
        MAX_STREAMED_BYTES,
        "a simulated recording may hold",
        sink,
        progress,
    )
}

/// The IMU stream: the motor's rate about its axis, in the sensor frame,
/// and gravity (the motor frame's +Z) as acceleration, one sample every
/// `step_ns` from the first frame to `end_ns`.
struct ImuStream<'a> {
    timeline: &'a [DonutTimes],
    axis: [f64; 3],
    noise: gallery::Noise,
    step_ns: u64,
    end_ns: u64,
    t_ns: u64,
    port: u16,
}

impl ImuStream<'_> {
    /// The capture time of the next sample, if any is left.
    fn next_time(&self) -> Option<u64> {
        (self.t_ns <= self.end_ns).then_some(CAPTURE_T0_NS + self.t_ns)
    }

    /// The next sample's datagram.
    fn take(&mut self) -> Datagram {
        let t_ns = self.t_ns;
        let (_, rate) = motor_at(self.timeline, t_ns as f64 * 1e-9);
        let gyro = self
            .axis
            .map(|a| (a * rate + GYRO_NOISE_DEG_S * self.noise.gaussian()) as f32);
        let accel = self
            .axis
            .map(|a| (a + 0.001 * self.noise.gaussian()) as f32);
        let ts = SENSOR_T0_NS + t_ns;
        let s = ImuSample {
            sys_ts_ns: ts,
            accel_ts_ns: ts,
            gyro_ts_ns: ts,
            accel_g: accel,
            gyro_deg_s: gyro,
        };
        self.t_ns += self.step_ns;
        Datagram {
            timestamp_ns: CAPTURE_T0_NS + t_ns,
            src_port: self.port,
            dst_port: self.port,
            payload: s.encode().to_vec(),
        }
    }
}

/// [`simulate_into`] with the byte bound `limit` (`holder` says what
/// bounds it, for the message).
fn simulate_bounded(
    cfg: &FieldConfig,
    limit: u64,
    holder: &str,
    sink: &mut dyn FnMut(Datagram) -> Result<(), FieldError>,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<FieldSummary, FieldError> {
    if !(1..=100).contains(&cfg.frequency_hz) {
        return Err(FieldError::Config {
            field: "frequency_hz",
            why: format!("{} is not in 1..=100", cfg.frequency_hz),
        });
    }
    if !(cfg.imu_rate_hz.is_finite() && (1.0..=1000.0).contains(&cfg.imu_rate_hz)) {
        return Err(FieldError::Config {
            field: "imu_rate_hz",
            why: format!("{} is not in 1..=1000", cfg.imu_rate_hz),
        });
    }
    let rig = cfg.rig.validate().map_err(FieldError::Rig)?;
    let period = 1.0 / f64::from(cfg.frequency_hz);
    let period_ns = 1_000_000_000 / u64::from(cfg.frequency_hz);
    let timeline = cfg.schedule()?.timeline(period, &cfg.extra_settle_s);
    // Donut k: the first frame starting at or after its settle.
    let donut_frames: Vec<u32> = timeline
        .iter()
        .map(|d| (d.settled_s / period - 1e-6).ceil().max(0.0) as u32)
        .collect();
    let last = timeline.last().map_or(0.0, |d| d.leave_s);
    // Bound the recording before any work (a motor of 1e-9 deg/s would
    // otherwise run for hours).
    let packet_bytes = oramg_core::packet::PacketFormat::packed(
        oramg_core::packet::Profile::Legacy,
        rig.beams() as usize,
    )
    .map_or(0, |f| f.packet_bytes()) as f64;
    let packets_per_frame = f64::from(rig.columns() / 16);
    let bytes = (last / period + 1.0) * packets_per_frame * (packet_bytes + 42.0);
    if !(bytes.is_finite() && bytes <= limit as f64) {
        return Err(FieldError::Config {
            field: "speed_deg_s, settle_s, dwell_s",
            why: format!(
                "the scan would last {:.3e} s, {:.3e} bytes of lidar packets, more than the {} GiB {holder}: a faster motor, shorter settle and dwell times, or a smaller rig",
                last,
                bytes,
                limit >> 30
            ),
        });
    }
    let frames =
        ((last / period + 1e-6).floor() as u32).max(donut_frames.last().map_or(0, |f| f + 1));
    let metadata_json = metadata_json(cfg)?;

    // The donuts: the demo's scan of the rig, untouched.
    let donuts = gallery::scan(&rig, &cfg.gallery);
    let (columns, beams) = (rig.columns(), rig.beams());
    let ppd = (columns * beams) as usize;
    // Every other frame at the motor angle of its middle, in chunks of
    // FRAMES_PER_CAST with a seed each, so the frames do not depend on how
    // many threads cast them nor on how many chunks are held at once.
    let others: Vec<u32> = (0..frames).filter(|f| !donut_frames.contains(f)).collect();
    let chunks: Vec<&[u32]> = others.chunks(FRAMES_PER_CAST).collect();
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(chunks.len().max(1));
    let cast = |chunk_no: usize| -> Result<gallery::GalleryScan, FieldError> {
        let mut r = cfg.rig.clone();
        r.motor_deg.clear();
        for &f in chunks[chunk_no] {
            let mid = (f64::from(f) + 0.5) * period;
            let _ = r.motor_deg.push(motor_at(&timeline, mid).0);
        }
        let r = r.into_valid().map_err(FieldError::Rig)?;
        let g = GalleryConfig {
            seed: cfg.gallery.seed ^ (0x5EED_0000_0000 + chunk_no as u64),
            ..cfg.gallery
        };
        Ok(gallery::scan(&r, &g))
    };

    let mut imu = ImuStream {
        timeline: &timeline,
        axis: motor_axis_in_sensor_frame(&rig.rig().mounting),
        noise: gallery::Noise(cfg.gallery.seed ^ 0x1A0_5EED | 1),
        step_ns: (1e9 / cfg.imu_rate_hz).round() as u64,
        end_ns: u64::from(frames) * period_ns,
        t_ns: 0,
        port: cfg.imu_port,
    };
    let (mut lidar_packets, mut imu_packets, mut payload_bytes) = (0u32, 0u32, 0u64);
    // Send order is by time; a lidar packet goes before an IMU packet of
    // the same time.
    let mut send = |d: Datagram, imu: &mut ImuStream| -> Result<(), FieldError> {
        while imu.next_time().is_some_and(|t| t < d.timestamp_ns) {
            let i = imu.take();
            imu_packets += 1;
            payload_bytes += i.payload.len() as u64;
            sink(i)?;
        }
        lidar_packets += 1;
        payload_bytes += d.payload.len() as u64;
        sink(d)
    };
    let column_ns = period_ns / u64::from(columns);
    let mut emit_frame =
        |f: u32, r: &[u32], fl: &[u16], imu: &mut ImuStream| -> Result<(), FieldError> {
            let donut = donut_frames.iter().position(|&d| d == f);
            let packets = gallery::encode_packets(r, fl, columns, beams, f as u16);
            let column_bytes = packets.first().map_or(0, |p| p.len() / 16);
            for (n, mut p) in packets.into_iter().enumerate() {
                let lost = donut.is_some_and(|k| cfg.lost_packets.contains(&(k as u32, n as u32)));
                let mut last_ts = 0;
                for c in 0..16 {
                    let m = (n * 16 + c) as u64;
                    let ts = SENSOR_T0_NS + u64::from(f) * period_ns + m * column_ns;
                    p[c * column_bytes..c * column_bytes + 8].copy_from_slice(&ts.to_le_bytes());
                    last_ts = ts;
                }
                if lost {
                    continue;
                }
                send(
                    Datagram {
                        timestamp_ns: CAPTURE_T0_NS + (last_ts - SENSOR_T0_NS),
                        src_port: cfg.lidar_port,
                        dst_port: cfg.lidar_port,
                        payload: p,
                    },
                    imu,
                )?;
            }
            Ok(())
        };

    let mut next_frame = 0u32;
    let mut group_start = 0;
    loop {
        // One batch: `threads` chunks cast at once.
        let group_end = (group_start + threads).min(chunks.len());
        let casts: Vec<Result<gallery::GalleryScan, FieldError>> = std::thread::scope(|s| {
            let cast = &cast;
            let workers: Vec<_> = (group_start..group_end)
                .map(|k| s.spawn(move || cast(k)))
                .collect();
            workers
                .into_iter()
                .map(|w| {
                    w.join().unwrap_or_else(|_| {
                        Err(FieldError::Config {
                            field: "frames",
                            why: "a ray-casting thread failed".into(),
                        })
                    })
                })
                .collect()
        });
        let mut scans = Vec::with_capacity(casts.len());
        for c in casts {
            scans.push(c?);
        }
        // The batch's frames in order: (chunk in the batch, index in it).
        let mut cast_frames =
            (0..scans.len()).flat_map(|j| (0..chunks[group_start + j].len()).map(move |i| (j, i)));
        // Every frame before the next batch's first.
        let until = chunks.get(group_end).map_or(frames, |c| c[0]);
        while next_frame < until {
            let f = next_frame;
            if let Some(k) = donut_frames.iter().position(|&d| d == f) {
                emit_frame(
                    f,
                    &donuts.ranges[k * ppd..(k + 1) * ppd],
                    &donuts.reflectivity[k * ppd..(k + 1) * ppd],
                    &mut imu,
                )?;
            } else {
                let (j, i) = cast_frames.next().ok_or_else(|| FieldError::Config {
                    field: "frames",
                    why: format!("frame {f} was not ray cast"),
                })?;
                debug_assert_eq!(chunks[group_start + j][i], f);
                let scan = &scans[j];
                emit_frame(
                    f,
                    &scan.ranges[i * ppd..(i + 1) * ppd],
                    &scan.reflectivity[i * ppd..(i + 1) * ppd],
                    &mut imu,
                )?;
            }
            next_frame += 1;
            progress(next_frame, frames);
        }
        if group_end >= chunks.len() {
            break;
        }
        group_start = group_end;
    }
    while imu.next_time().is_some() {
        let i = imu.take();
        imu_packets += 1;
        payload_bytes += i.payload.len() as u64;
        sink(i)?;
    }
    Ok(FieldSummary {
        metadata_json,
        donut_frames,
        frames,
        lidar_packets,
        imu_packets,
        payload_bytes,
        timeline,
    })
}

/// The simulated sensor's metadata: legacy flat JSON that
/// [`crate::io::metadata::SensorInfo::from_json`] reads back to the rig's
/// angles, destaggering and beam-origin offset (and `udp_port_imu`).
pub fn metadata_json(cfg: &FieldConfig) -> Result<String, FieldError> {
    let r = &cfg.rig;
    let identity = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let v = serde_json::json!({
        "prod_line": format!("OS-1-{}", r.beams),
        "prod_sn": "992100000001",
        "beam_altitude_angles": r.elevation_deg.as_slice(),
        "beam_azimuth_angles": r.azimuth_offset_deg.as_slice(),
        "lidar_mode": format!("{}x{}", r.columns, cfg.frequency_hz),
        "lidar_origin_to_beam_origin_mm": r.beam_origin_offset_mm,
        "lidar_to_sensor_transform": identity,
        "udp_port_lidar": cfg.lidar_port,
        "udp_port_imu": cfg.imu_port,
        "data_format": {
            "columns_per_frame": r.columns,
            "columns_per_packet": 16,
            "pixels_per_column": r.beams,
            "pixel_shift_by_row": r.column_shift.as_slice(),
        },
    });
    serde_json::to_string_pretty(&v).map_err(|e| FieldError::Write(e.to_string()))
}

/// Writes `datagrams` as a classic pcap (see [`PcapSink`]).
pub fn write_pcap<W: Write>(datagrams: &[Datagram], out: W) -> Result<(), FieldError> {
    let mut sink = PcapSink::new(out)?;
    for d in datagrams {
        sink.write(d)?;
    }
    sink.finish()
}

/// A classic pcap written one datagram at a time (nanosecond timestamps,
/// Ethernet, IPv4, UDP from the sensor at 10.5.5.87 to 10.5.5.1; one IP
/// packet per datagram, as a host with jumbo frames captures them).
pub struct PcapSink<W: Write> {
    writer: pcap_file::pcap::PcapWriter<W>,
    frame: Vec<u8>,
}

impl<W: Write> PcapSink<W> {
    /// A pcap on `out`, its file header written.
    pub fn new(out: W) -> Result<Self, FieldError> {
        use pcap_file::pcap::{PcapHeader, PcapWriter};
        let header = PcapHeader {
            ts_resolution: pcap_file::TsResolution::NanoSecond,
            endianness: pcap_file::Endianness::Little,
            ..PcapHeader::default()
        };
        let writer = PcapWriter::with_header(out, header).map_err(pcap_error)?;
        Ok(PcapSink {
            writer,
            frame: Vec::new(),
        })
    }

    /// Writes one datagram.
    pub fn write(&mut self, d: &Datagram) -> Result<(), FieldError> {
        self.frame.clear();
        let builder = etherparse::PacketBuilder::ethernet2(
            [0xbc, 0x0f, 0xa7, 0x00, 0x00, 0x01],
            [0x02, 0x00, 0x00, 0x00, 0x00, 0x01],
        )
        .ipv4([10, 5, 5, 87], [10, 5, 5, 1], 64)
        .udp(d.src_port, d.dst_port);
        builder
            .write(&mut self.frame, &d.payload)
            .map_err(|e| FieldError::Write(e.to_string()))?;
        let packet = pcap_file::pcap::PcapPacket::new(
            Duration::from_nanos(d.timestamp_ns),
            self.frame.len() as u32,
            &self.frame,
        );
        self.writer.write_packet(&packet).map_err(pcap_error)?;
        Ok(())
    }

    /// Flushes the output (a buffered writer's last bytes, and its error).
    pub fn finish(self) -> Result<(), FieldError> {
        self.writer
            .into_writer()
            .flush()
            .map_err(|e| FieldError::Write(e.to_string()))
    }
}

fn pcap_error(e: pcap_file::PcapError) -> FieldError {
    FieldError::Write(e.to_string())
}
