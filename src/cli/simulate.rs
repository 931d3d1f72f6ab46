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
    #[arg(long, value_name = "scan.pcap", required_unless_present = "traverse")]
    pcap: Option<PathBuf>,
    /// The metadata JSON to write
    #[arg(long, value_name = "scan.json", required_unless_present = "traverse")]
    metadata: Option<PathBuf>,
    /// Simulate a traverse of the long drift instead (111 m, a bend, a
    /// side drift; stations 8–12 m apart, each with its own yaw, tilts and
    /// offset) into this directory: one recording per station
    /// (station_NN.pcap, its donut frames), their metadata.json, the true
    /// poses (truth.json) and total-station positions (positions.csv, 3 mm
    /// noise) for `oramg traverse`
    #[arg(long, value_name = "DIR", conflicts_with_all = ["pcap", "metadata", "late_settle"])]
    traverse: Option<PathBuf>,
    /// With --traverse: at most this many stations, from the start
    #[arg(long, value_name = "N", requires = "traverse", value_parser = clap::value_parser!(u32).range(1..))]
    stations: Option<u32>,
    /// With --traverse: the seed of the stations' placement
    #[arg(long, value_name = "N", requires = "traverse", default_value_t = oramg::sim::traverse::TraverseSimConfig::default().seed)]
    placement_seed: u64,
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
    /// What is scanned
    #[arg(long, value_enum, value_name = "SCENE", default_value_t = args::SceneChoice::Demo)]
    scene: args::SceneChoice,
    /// Range noise (standard deviation), mm, 0..=1000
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
    if let Some(dir) = &a.traverse {
        return traverse(a, rig, dir, out);
    }
    let (Some(pcap_path), Some(metadata_path)) = (&a.pcap, &a.metadata) else {
        bail!("--pcap and --metadata name the recording to write");
    };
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
    let file = File::create(pcap_path)
        .with_context(|| format!("cannot create {}", pcap_path.display()))?;
    let mut pcap = PcapSink::new(BufWriter::new(file))
        .with_context(|| format!("writing {}", pcap_path.display()))?;
    let bar = Progress::bar(0, "simulating frames");
    let streamed = simulate_into(&cfg, &mut |d| pcap.write(&d), &mut |done, all| {
        bar.set(u64::from(done), u64::from(all))
    })
    .and_then(|scan| pcap.finish().map(|()| scan));
    drop(bar);
    let scan = match streamed {
        Ok(scan) => scan,
        Err(e) => {
            let _ = std::fs::remove_file(pcap_path);
            return Err(anyhow::Error::new(e).context(format!(
                "simulating the field scan into {}",
                pcap_path.display()
            )));
        }
    };
    std::fs::write(metadata_path, &scan.metadata_json)
        .with_context(|| format!("writing {}", metadata_path.display()))?;
    let duration_s = f64::from(scan.frames) / f64::from(a.frequency_hz);
    if a.json {
        return out.json(&SimulateReport {
            frames: scan.frames,
            donut_frames: &scan.donut_frames,
            lidar_packets: scan.lidar_packets,
            imu_packets: scan.imu_packets,
            duration_s,
            pcap: pcap_path.display().to_string(),
            metadata: metadata_path.display().to_string(),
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
        pcap_path.display(),
        metadata_path.display()
    )?;
    Ok(())
}

#[derive(Serialize)]
struct TruthStation {
    file: String,
    chainage_m: f64,
    yaw_off_gallery_deg: f64,
    position_m: [f64; 3],
    /// Rig frame → the drift's, row-major.
    rotation: [[f64; 3]; 3],
    roll_pitch_yaw_deg: [f64; 3],
}

#[derive(Serialize)]
struct TraverseTruth {
    scene: &'static str,
    centreline_length_m: f64,
    noise_mm: f64,
    excavation_volume_m3: f64,
    /// What some station sees of it.
    visible_volume_m3: f64,
    stations: Vec<TruthStation>,
}

/// `simulate --traverse DIR`: the long drift's stations as recordings.
fn traverse(
    a: &SimulateArgs,
    rig: oramg_core::rig::Rig,
    dir: &std::path::Path,
    out: &mut Stdout,
) -> anyhow::Result<()> {
    use oramg::sim::traverse as sim;
    if a.scene != args::SceneChoice::Demo {
        bail!("--traverse scans its own scene, the long drift: --scene does not apply");
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut stations = sim::stations(&sim::TraverseSimConfig {
        seed: a.placement_seed,
        ..sim::TraverseSimConfig::default()
    });
    if let Some(n) = a.stations {
        stations.truncate(n as usize);
    }
    let mut field = FieldConfig::new(GalleryConfig::default(), rig.clone());
    field.frequency_hz = a.frequency_hz;
    field.lidar_port = a.lidar_port;
    field.imu_port = a.imu_port;
    if a.lidar_port == a.imu_port {
        bail!("--lidar-port and --imu-port must differ");
    }
    let metadata = oramg::sim::field::metadata_json(&field).context("the metadata")?;
    std::fs::write(dir.join("metadata.json"), metadata)
        .with_context(|| format!("writing {}", dir.join("metadata.json").display()))?;
    let valid = rig.into_valid().context("the simulated rig")?;
    // The stations are scanned on every core (each its own noise seed, so
    // the recordings do not depend on the order), then written in order.
    let bar = Progress::bar(stations.len() as u64, "scanning stations");
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(stations.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (send, receive) = std::sync::mpsc::channel();
    let mut scanned: Vec<Option<Vec<oramg::io::pcap::Datagram>>> = vec![None; stations.len()];
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let send = send.clone();
            let (next, stations, valid) = (&next, &stations, &valid);
            scope.spawn(move || loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(s) = stations.get(k) else { break };
                let config = sim::station_gallery(a.noise_mm, a.seed, k);
                let scan = oramg::sim::gallery::scan_from(valid, &config, &s.pose);
                if send
                    .send((k, sim::station_datagrams(valid, &scan, a.lidar_port)))
                    .is_err()
                {
                    break;
                }
            });
        }
        drop(send);
        for (done, (k, datagrams)) in receive.iter().enumerate() {
            scanned[k] = Some(datagrams);
            bar.set(done as u64 + 1, stations.len() as u64);
        }
    });
    drop(bar);
    let mut files = Vec::with_capacity(stations.len());
    for (k, datagrams) in scanned.into_iter().enumerate() {
        let datagrams = datagrams.context("a station's scan did not finish")?;
        let name = format!("station_{k:02}.pcap");
        let path = dir.join(&name);
        let file =
            File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        oramg::sim::field::write_pcap(&datagrams, BufWriter::new(file))
            .with_context(|| format!("writing {}", path.display()))?;
        files.push(name);
    }
    // Total-station positions: the truth with 3 mm of noise per axis.
    let mut positions = String::from("x,y,z\n");
    let mut noise = oramg::rigs::Rng(a.placement_seed ^ 0x7074 | 1);
    for s in &stations {
        let t = s.pose.translation;
        let jitter = |n: &mut oramg::rigs::Rng| {
            let (u, v) = (n.uniform(1e-12, 1.0), n.uniform(0.0, 1.0));
            0.003 * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let p = [
            t[0] + jitter(&mut noise),
            t[1] + jitter(&mut noise),
            t[2] + jitter(&mut noise),
        ];
        positions.push_str(&format!("{:.4},{:.4},{:.4}\n", p[0], p[1], p[2]));
    }
    std::fs::write(dir.join("positions.csv"), positions)
        .with_context(|| format!("writing {}", dir.join("positions.csv").display()))?;
    let working = Progress::spinner("integrating the truth");
    let poses: Vec<_> = stations.iter().map(|s| s.pose).collect();
    let truth = TraverseTruth {
        scene: "long-drift",
        centreline_length_m: sim::length_m(),
        noise_mm: a.noise_mm,
        excavation_volume_m3: sim::excavation_volume_m3(0.1),
        visible_volume_m3: sim::visible_volume_m3(
            &poses,
            GalleryConfig::default().base_cone_deg,
            0.2,
            &|_| true,
        ),
        stations: stations
            .iter()
            .zip(&files)
            .map(|(s, f)| {
                let (roll, pitch, yaw) = s.pose.isometry().rotation.euler_angles();
                TruthStation {
                    file: f.clone(),
                    chainage_m: s.chainage_m,
                    yaw_off_gallery_deg: s.yaw_off_deg,
                    position_m: s.pose.translation,
                    rotation: s.pose.rotation,
                    roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
                }
            })
            .collect(),
    };
    drop(working);
    let body = serde_json::to_string_pretty(&truth).context("the truth")?;
    std::fs::write(dir.join("truth.json"), body)
        .with_context(|| format!("writing {}", dir.join("truth.json").display()))?;
    if a.json {
        return out.json(&truth);
    }
    writeln!(
        out,
        "traverse: {} stations along {:.1} m of the long drift ({:.1} m³ seen of {:.1} m³)",
        truth.stations.len(),
        truth.centreline_length_m,
        truth.visible_volume_m3,
        truth.excavation_volume_m3
    )?;
    writeln!(
        out,
        "wrote {}: station_00.pcap … station_{:02}.pcap, metadata.json, truth.json, positions.csv",
        dir.display(),
        truth.stations.len().saturating_sub(1)
    )?;
    Ok(())
}
