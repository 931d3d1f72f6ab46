//! `oramg simulate`: the simulated gallery as a whole field scan in one
//! pcap (the sensor at its frame rate all the time, the motor turning
//! between donuts, lidar and IMU packets) and its metadata.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Args;
use oramg::sim::field::{simulate_into, FieldConfig, PcapSink};
use oramg::sim::gallery::GalleryConfig;
use serde::Serialize;

use super::args;
use super::output::Stdout;
use super::progress::Progress;
use super::rigargs;

/// Simulates a whole field scan as a pcap.
///
/// The demo's gallery scanned by a rig whose sensor streams at its frame
/// rate while the motor turns between donuts: legacy lidar packets and
/// 100 Hz IMU packets (the gyro showing the turns). The frames taken once
/// settled are the demo's donuts for the same seed.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The recording to write
    #[arg(long, value_name = "scan.pcap")]
    pcap: PathBuf,
    /// The metadata JSON to write
    #[arg(long, value_name = "scan.json")]
    metadata: PathBuf,
    /// Frames per second
    #[arg(long, value_name = "HZ", default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=100))]
    frequency_hz: u32,
    /// The rig (the motor angles are the schedule the simulated motor
    /// follows)
    #[command(flatten)]
    rig_args: rigargs::SyntheticRigArgs,
    /// Motor turning speed, deg/s
    #[arg(long, value_name = "F", default_value_t = oramg::motor::DEFAULT_SPEED_DEG_S, value_parser = args::positive)]
    speed_deg_s: f64,
    /// Settle time after each stop, s
    #[arg(long, value_name = "F", default_value_t = oramg::motor::DEFAULT_SETTLE_S, value_parser = args::finite)]
    settle_s: f64,
    /// Dwell at each angle once settled, s
    #[arg(long, value_name = "F", default_value_t = oramg::motor::DEFAULT_DWELL_S, value_parser = args::positive)]
    dwell_s: f64,
    /// A donut whose motor settles late: DONUT:SECONDS (repeatable)
    #[arg(long, value_name = "K:S")]
    late_settle: Vec<String>,
    /// Range noise (standard deviation), mm, 0..=1000
    /// What is scanned
    #[arg(long, value_enum, value_name = "SCENE", default_value_t = args::SceneChoice::Demo)]
    scene: args::SceneChoice,
    #[arg(long, value_name = "F", default_value_t = GalleryConfig::default().noise_mm, value_parser = args::noise_mm)]
    noise_mm: f64,
    /// Seed of the noise
    #[arg(long, value_name = "N", default_value_t = GalleryConfig::default().seed)]
    seed: u64,
    /// Lidar UDP port (in the recording and the metadata)
    #[arg(long, value_name = "P", default_value_t = 7502, value_parser = clap::value_parser!(u16).range(1..))]
    lidar_port: u16,
    /// IMU UDP port (in the recording and the metadata)
    #[arg(long, value_name = "P", default_value_t = oramg::motor::DEFAULT_IMU_PORT, value_parser = clap::value_parser!(u16).range(1..))]
    imu_port: u16,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct SimulateReport<'a> {
    frames: u32,
    donut_frames: &'a [u32],
    lidar_packets: u32,
    imu_packets: u32,
    duration_s: f64,
    pcap: String,
    metadata: String,
}

/// Runs `oramg simulate`.
pub fn run(a: &SimulateArgs, out: &mut Stdout) -> anyhow::Result<()> {
    // The demo's range window (it does not change the scan) unless the rig
    // file names one.
    let rig = a
        .rig_args
        .rig(Some(oramg::sim::demo::demo_rig().min_range_mm))
        .context("the simulated rig")?;
    let angles = rig.motor_deg.to_vec();
    let mut cfg = FieldConfig::new(
        GalleryConfig {
            scene: a.scene.into(),
            noise_mm: a.noise_mm,
            seed: a.seed,
            ..GalleryConfig::default()
        },
        rig,
    );
    cfg.frequency_hz = a.frequency_hz;
    if a.lidar_port == a.imu_port {
        bail!("--lidar-port and --imu-port must differ");
    }
    cfg.lidar_port = a.lidar_port;
    cfg.imu_port = a.imu_port;
    cfg.speed_deg_s = a.speed_deg_s;
    cfg.settle_s = a.settle_s;
    cfg.dwell_s = a.dwell_s;
    cfg.extra_settle_s = vec![0.0; angles.len()];
    for l in &a.late_settle {
        let parsed = l
            .split_once(':')
            .and_then(|(k, s)| Some((k.parse::<usize>().ok()?, s.parse::<f64>().ok()?)));
        match parsed {
            Some((k, s)) if k < angles.len() && s.is_finite() && (0.0..=60.0).contains(&s) => {
                cfg.extra_settle_s[k] = s
            }
            _ => bail!(
                "--late-settle {l}: expected DONUT:SECONDS with DONUT below {} and 0..=60 s",
                angles.len()
            ),
        }
    }
    // The recording is streamed to the file as it is made (only a batch
    // of frames is held); a scan that fails part-way leaves no pcap.
    let file =
        File::create(&a.pcap).with_context(|| format!("cannot create {}", a.pcap.display()))?;
    let mut pcap = PcapSink::new(BufWriter::new(file))
        .with_context(|| format!("writing {}", a.pcap.display()))?;
    let bar = Progress::bar(0, "simulating frames");
    let streamed = simulate_into(&cfg, &mut |d| pcap.write(&d), &mut |done, all| {
        bar.set(u64::from(done), u64::from(all))
    })
    .and_then(|scan| pcap.finish().map(|()| scan));
    drop(bar);
    let scan = match streamed {
        Ok(scan) => scan,
        Err(e) => {
            let _ = std::fs::remove_file(&a.pcap);
            return Err(anyhow::Error::new(e).context(format!(
                "simulating the field scan into {}",
                a.pcap.display()
            )));
        }
    };
    std::fs::write(&a.metadata, &scan.metadata_json)
        .with_context(|| format!("writing {}", a.metadata.display()))?;
    let duration_s = f64::from(scan.frames) / f64::from(a.frequency_hz);
    if a.json {
        return out.json(&SimulateReport {
            frames: scan.frames,
            donut_frames: &scan.donut_frames,
            lidar_packets: scan.lidar_packets,
            imu_packets: scan.imu_packets,
            duration_s,
            pcap: a.pcap.display().to_string(),
            metadata: a.metadata.display().to_string(),
        });
    }
    writeln!(
        out,
        "field scan: {} frames ({duration_s:.1} s), donuts at frames {:?}; {} lidar packets, {} IMU packets",
        scan.frames, scan.donut_frames, scan.lidar_packets, scan.imu_packets
    )?;
    writeln!(
        out,
        "wrote {} and {}",
        a.pcap.display(),
        a.metadata.display()
    )?;
    Ok(())
}
