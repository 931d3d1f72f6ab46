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

/// The most the simulated recording may hold (it is built in memory).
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

/// A simulated field scan.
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

/// Simulates the scan.
pub fn simulate(cfg: &FieldConfig) -> Result<FieldScan, FieldError> {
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
    // The recording is built in memory: bound it before any work (a
    // motor of 1e-9 deg/s would otherwise run for hours and abort).
    let packet_bytes = oramg_core::packet::PacketFormat::packed(
        oramg_core::packet::Profile::Legacy,
        rig.beams() as usize,
    )
    .map_or(0, |f| f.packet_bytes()) as f64;
    let packets_per_frame = f64::from(rig.columns() / 16);
    let bytes = (last / period + 1.0) * packets_per_frame * (packet_bytes + 42.0);
    if !(bytes.is_finite() && bytes <= MAX_SIMULATED_BYTES as f64) {
        return Err(FieldError::Config {
            field: "speed_deg_s, settle_s, dwell_s",
            why: format!(
                "the scan would last {:.3e} s, {:.3e} bytes of lidar packets, more than the {} GiB the simulator holds in memory: a faster motor, shorter settle and dwell times, or a smaller rig",
                last,
                bytes,
                MAX_SIMULATED_BYTES >> 30
            ),
        });
    }
    let frames =
        ((last / period + 1e-6).floor() as u32).max(donut_frames.last().map_or(0, |f| f + 1));

    // The donuts: the demo's scan of the rig, untouched.
    let donuts = gallery::scan(&rig, &cfg.gallery);
    let (columns, beams) = (rig.columns(), rig.beams());
    let ppd = (columns * beams) as usize;
    // Every other frame at the motor angle of its middle, 64 a rig.
    let others: Vec<u32> = (0..frames).filter(|f| !donut_frames.contains(f)).collect();
    let mut other_images = vec![(Vec::new(), Vec::new()); frames as usize];
    let chunks: Vec<&[u32]> = others.chunks(FRAMES_PER_CAST).collect();
    // The chunks are ray cast on every core; each has its own seed, so the
    // result does not depend on how many threads there are.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(chunks.len().max(1));
    let cast = |chunk_no: usize| -> Result<(usize, gallery::GalleryScan), FieldError> {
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
        Ok((chunk_no, gallery::scan(&r, &g)))
    };
    let scans: Vec<Result<(usize, gallery::GalleryScan), FieldError>> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if k >= chunks.len() {
                            break done;
                        }
                        done.push(cast(k));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    for result in scans {
        let (chunk_no, s) = result?;
        for (i, &f) in chunks[chunk_no].iter().enumerate() {
            other_images[f as usize] = (
                s.ranges[i * ppd..(i + 1) * ppd].to_vec(),
                s.reflectivity[i * ppd..(i + 1) * ppd].to_vec(),
            );
        }
    }
    if other_images
        .iter()
        .enumerate()
        .any(|(f, (r, _))| r.is_empty() && !donut_frames.contains(&(f as u32)))
    {
        return Err(FieldError::Config {
            field: "frames",
            why: "a ray-casting thread failed".into(),
        });
    }

    let mut datagrams = Vec::new();
    let mut lidar_packets = 0;
    let column_ns = period_ns / u64::from(columns);
    for f in 0..frames {
        let donut = donut_frames.iter().position(|&d| d == f);
        let (r, fl) = match donut {
            Some(k) => (
                &donuts.ranges[k * ppd..(k + 1) * ppd],
                &donuts.reflectivity[k * ppd..(k + 1) * ppd],
            ),
            None => {
                let (r, fl) = &other_images[f as usize];
                (&r[..], &fl[..])
            }
        };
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
            lidar_packets += 1;
            datagrams.push(Datagram {
                timestamp_ns: CAPTURE_T0_NS + (last_ts - SENSOR_T0_NS),
                src_port: cfg.lidar_port,
                dst_port: cfg.lidar_port,
                payload: p,
            });
        }
    }

    // The IMU: the motor's rate about its axis, in the sensor frame, and
    // gravity (the motor frame's +Z) as acceleration.
    let axis = motor_axis_in_sensor_frame(&rig.rig().mounting);
    let mut noise = super::gallery::Noise(cfg.gallery.seed ^ 0x1A0_5EED | 1);
    let imu_ns = (1e9 / cfg.imu_rate_hz).round() as u64;
    let end_ns = u64::from(frames) * period_ns;
    let mut imu_packets = 0;
    let mut t_ns = 0;
    while t_ns <= end_ns {
        let (_, rate) = motor_at(&timeline, t_ns as f64 * 1e-9);
        let gyro = axis.map(|a| (a * rate + GYRO_NOISE_DEG_S * noise.gaussian()) as f32);
        let accel = axis.map(|a| (a + 0.001 * noise.gaussian()) as f32);
        let ts = SENSOR_T0_NS + t_ns;
        let s = ImuSample {
            sys_ts_ns: ts,
            accel_ts_ns: ts,
            gyro_ts_ns: ts,
            accel_g: accel,
            gyro_deg_s: gyro,
        };
        datagrams.push(Datagram {
            timestamp_ns: CAPTURE_T0_NS + t_ns,
            src_port: cfg.imu_port,
            dst_port: cfg.imu_port,
            payload: s.encode().to_vec(),
        });
        imu_packets += 1;
        t_ns += imu_ns;
    }
    // Send order: by time (stable: a lidar packet before an IMU packet of
    // the same time).
    datagrams.sort_by_key(|d| d.timestamp_ns);
    Ok(FieldScan {
        datagrams,
        metadata_json: metadata_json(cfg)?,
        donut_frames,
        frames,
        lidar_packets,
        imu_packets,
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

/// Writes `datagrams` as a classic pcap (nanosecond timestamps, Ethernet,
/// IPv4, UDP from the sensor at 10.5.5.87 to 10.5.5.1; one IP packet per
/// datagram, as a host with jumbo frames captures them).
pub fn write_pcap<W: Write>(datagrams: &[Datagram], out: W) -> Result<(), FieldError> {
    use pcap_file::pcap::{PcapHeader, PcapPacket, PcapWriter};
    let header = PcapHeader {
        ts_resolution: pcap_file::TsResolution::NanoSecond,
        endianness: pcap_file::Endianness::Little,
        ..PcapHeader::default()
    };
    let w = |e: pcap_file::PcapError| FieldError::Write(e.to_string());
    let mut writer = PcapWriter::with_header(out, header).map_err(w)?;
    let mut frame = Vec::new();
    for d in datagrams {
        frame.clear();
        let builder = etherparse::PacketBuilder::ethernet2(
            [0xbc, 0x0f, 0xa7, 0x00, 0x00, 0x01],
            [0x02, 0x00, 0x00, 0x00, 0x00, 0x01],
        )
        .ipv4([10, 5, 5, 87], [10, 5, 5, 1], 64)
        .udp(d.src_port, d.dst_port);
        builder
            .write(&mut frame, &d.payload)
            .map_err(|e| FieldError::Write(e.to_string()))?;
        let packet = PcapPacket::new(
            Duration::from_nanos(d.timestamp_ns),
            frame.len() as u32,
            &frame,
        );
        writer.write_packet(&packet).map_err(w)?;
    }
    Ok(())
}
