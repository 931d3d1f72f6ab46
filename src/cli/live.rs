//! `oramg live`: a running sensor's UDP stream (lidar and IMU) received by
//! threads into a bounded queue, frames assembled, donuts picked by the
//! motor synchronisation, and every complete scan meshed and written
//! (`scan-0001.ply`, …) with one JSON line of figures on stdout.

use std::collections::VecDeque;
use std::fs::File;
use std::io::BufWriter;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::metadata::SensorInfo;
use oramg::io::ply::{write_ply, PlyFormat, VertexExtras};
use oramg::live::{fetch_metadata, PacketLoss, UdpReceiver};
use oramg::motor::{Donut, DonutStream, ExternalSync, MotorLink, MotorMethod};
use oramg::pipeline::Mesher;
use oramg_core::packet::LidarPacket;
use oramg_cpu_ref::OwnedPlan;
use serde::Serialize;

use super::args::{self, BackendChoice, GpuMemoryChoice};
use super::motor_args::{MotorArgs, MotorChoice};
use super::output::Stdout;

/// Meshes a live sensor stream, one PLY per scan.
///
/// Receives the sensor's lidar and IMU UDP packets, picks the donuts
/// (--motor), meshes every complete scan into DIR/scan-0001.ply, … and
/// prints one JSON line of figures per scan. Ctrl-C finishes the scan in
/// progress (a second Ctrl-C stops at once); files are always closed.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).multiple(true).args(["metadata", "sensor", "rig"])))]
pub struct LiveArgs {
    /// The sensor's metadata JSON
    #[arg(long, value_name = "M.json")]
    metadata: Option<PathBuf>,
    /// The sensor: its metadata is fetched from
    /// http://HOST[:PORT]/api/v1/sensor/metadata
    #[arg(long, value_name = "HOST[:PORT]")]
    sensor: Option<String>,
    /// The address to listen on
    #[arg(long, value_name = "ADDR", default_value = "0.0.0.0")]
    listen: IpAddr,
    /// Lidar UDP port [default: the metadata's]
    #[arg(long, value_name = "P")]
    lidar_port: Option<u16>,
    /// IMU UDP port [default: the metadata's, else 7503]
    #[arg(long, value_name = "P")]
    imu_port: Option<u16>,
    /// Folder for scan-0001.ply, …
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    output: PathBuf,
    /// Stop after this many scans [default: until Ctrl-C]
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    scans: Option<u32>,
    /// Motor synchronisation
    #[command(flatten)]
    motor_sync: MotorArgs,
    /// Where the scans are meshed
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
    /// Where CUDA frames live: `mapped` (zero-copy host memory, the
    /// default on an integrated GPU such as a Jetson's) or `device`
    #[arg(long, value_enum, default_value_t = GpuMemoryChoice::Auto)]
    gpu_memory: GpuMemoryChoice,
    /// Close each scan's holes and write the watertight model instead of
    /// the mesh (faces gain a `synthetic` flag; the JSON line gains the
    /// closing report; see `oramg close`)
    #[arg(long)]
    watertight: bool,
    #[command(flatten)]
    close: super::closing::CloseOpts,
    /// Also append each scan to a traverse in DIR as its next station: the
    /// station's mesh kept there (station-NNNN.ply; stations already there,
    /// from an earlier run, come first), the traverse registered again and
    /// written (traverse.ply, traverse.json, sections.csv, as `oramg
    /// traverse` writes them); each scan's JSON line gains the traverse:
    /// the new pair's quality, the station's position and σ, the volume
    #[arg(long, value_name = "DIR")]
    traverse: Option<PathBuf>,
    /// With --traverse: the stations' spacing along the gallery, m
    #[arg(long, value_name = "M", default_value_t = 10.0, requires = "traverse", allow_negative_numbers = true, value_parser = args::spacing)]
    traverse_spacing: f64,
    /// Timeout of the sensor's HTTP API, s
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = args::positive)]
    http_timeout_s: f64,
    /// Datagrams the queue between receiver and mesher holds
    #[arg(long, value_name = "N", default_value_t = 8192)]
    queue: usize,
    /// Stop when no datagram came for this long, s [default: never]
    #[arg(long, value_name = "S", value_parser = args::positive)]
    idle_s: Option<f64>,
    /// Write this file once both sockets listen (removed at the start and
    /// at the end): `oramg replay --wait-for FILE`, or a script, waits for
    /// it so that nothing is sent before `live` can receive it
    #[arg(long, value_name = "FILE")]
    ready_file: Option<PathBuf>,
    /// Socket receive buffer to ask for, bytes
    #[arg(long, value_name = "BYTES", default_value_t = 8 << 20)]
    receive_buffer: usize,
    /// The rig
    #[command(flatten)]
    rig_args: super::rigargs::RigArgs,
}

#[derive(Serialize)]
struct Latency {
    mesh: f64,
    disk: f64,
}

#[derive(Serialize)]
struct ScanLine<'a> {
    scan: u32,
    ply: &'a str,
    donuts: usize,
    donut_frame_ids: Vec<u16>,
    vertices: usize,
    triangles: usize,
    /// The mesher's counts: points kept, missing (no return), out of the
    /// range window, overlap-removed; triangles per kind and dropped per
    /// reason (as `oramg mesh --json` gives them).
    #[serde(flatten)]
    counts: super::report::CountsReport,
    lidar_datagrams: u64,
    imu_datagrams: u64,
    queue_overflow_lidar: u64,
    queue_overflow_imu: u64,
    receive_errors: u64,
    lidar_wrong_size: u64,
    /// Frames refused for another mode than the metadata's.
    frames_off_mode: u32,
    /// Right-sized packets of another sensor (serial), not taken.
    datagrams_other_sensor: u64,
    /// Packets whose header says a thermal shutdown is imminent.
    packets_thermal_shutdown: u64,
    /// Packets sent while the sensor limited its shots.
    packets_shot_limiting: u64,
    #[serde(flatten)]
    loss: &'a PacketLoss,
    frames: u64,
    frames_not_still: u64,
    frames_incomplete_skipped: u64,
    donuts_missed: u64,
    angle_mismatches: u64,
    /// IMU packets missing from the gyro times' gaps (IMU packets carry no
    /// sequence number; see `MotorStats::imu_packets_lost`).
    imu_packets_lost: u64,
    /// Gaps in the IMU's gyro times too long to be losses (clock jumps).
    imu_time_jumps: u64,
    /// IMU datagrams of the wrong size or whose gyro time went backwards.
    imu_packets_bad: u64,
    imu_packets_out_of_order: u64,
    scans_incomplete: u64,
    /// Scans refused because the gyro contradicted the schedule (not
    /// written; `--accept-mismatch` writes them).
    scans_refused: u64,
    /// Scans given up because the motor returned to the first donut
    /// before their last one (the stream began in mid-scan).
    scans_restarted: u64,
    /// With `--watertight`: the closing report (the PLY is the closed
    /// model).
    #[serde(skip_serializing_if = "Option::is_none")]
    watertight: Option<super::closing::WatertightReport>,
    /// With `--traverse`: the traverse with this scan appended.
    #[serde(skip_serializing_if = "Option::is_none")]
    traverse: Option<super::traversing::LiveTraverseLine>,
    latency_ms: Latency,
    plan_ms: f64,
}

/// What the stream does wrong, said once a second while it goes on: lidar
/// datagrams of another size than the metadata's packets (another profile
/// or beam count) and frames of another mode (another `lidar_mode` in
/// packets of the same size). Either way no scan comes; the user must hear
/// why at once, not when `--idle-s` ends the run.
struct StreamWarnings {
    info: SensorInfo,
    expected_bytes: usize,
    said_at: Instant,
    wrong_size: u64,
    off_mode: u32,
    abnormal: u64,
    /// Whether the wider window was said (once: it does not change).
    window_said: bool,
}

impl StreamWarnings {
    fn new(info: &SensorInfo) -> Self {
        StreamWarnings {
            info: info.clone(),
            expected_bytes: info.packet_format().map_or(0, |f| f.packet_bytes()),
            said_at: Instant::now(),
            wrong_size: 0,
            off_mode: 0,
            abnormal: 0,
            window_said: false,
        }
    }

    fn every_second(&mut self, s: &oramg::scan::ScanStats) {
        if self.said_at.elapsed() < Duration::from_secs(1) {
            return;
        }
        self.said_at = Instant::now();
        if s.datagrams_wrong_size > self.wrong_size {
            self.wrong_size = s.datagrams_wrong_size;
            let sizes: Vec<String> = s
                .sizes_on_lidar_port
                .iter()
                .filter(|&(&len, _)| len != self.expected_bytes)
                .map(|(&len, &n)| {
                    format!(
                        "{n} of {len} bytes ({})",
                        oramg::scan::describe_formats(len)
                    )
                })
                .collect();
            eprintln!(
                "oramg: warning: {} lidar datagram(s) so far not taken: not the {} bytes of the metadata's {} packets with {} pixels per column: {}; the sensor streams another profile or beam count than the metadata says (use its own metadata)",
                s.datagrams_wrong_size,
                self.expected_bytes,
                self.info.profile,
                self.info.pixels_per_column,
                sizes.join(", ")
            );
        }
        let abnormal = s.packets_thermal_shutdown + s.packets_shot_limiting;
        if abnormal > self.abnormal {
            self.abnormal = abnormal;
            if let Some(w) = oramg::scan::sensor_status_text(s) {
                eprintln!("oramg: warning: {w}");
            }
        }
        if s.frames_off_mode > self.off_mode {
            self.off_mode = s.frames_off_mode;
            eprintln!(
                "oramg: warning: {}",
                oramg::scan::off_mode_text(s, &self.info)
            );
        }
        if !self.window_said {
            if let Some(w) = oramg::scan::window_text(s, &self.info) {
                self.window_said = true;
                eprintln!("oramg: warning: {w}");
            }
        }
    }
}

/// Runs `oramg live`.
pub fn run(a: &LiveArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let timeout = Duration::from_secs_f64(a.http_timeout_s);
    let spec = a.rig_args.spec()?;
    let rig_file = spec.file();
    // Metadata: --metadata, else --sensor, else the rig file's metadata
    // file, else its sensor.
    let file_metadata = rig_file.and_then(|f| f.metadata.clone());
    let file_sensor = rig_file.and_then(|f| f.sensor.clone());
    let (text, source) = match (
        a.metadata.as_ref().or(file_metadata.as_ref()),
        a.sensor.as_ref().or(file_sensor.as_ref()),
    ) {
        (Some(m), _) if a.metadata.is_some() || a.sensor.is_none() => (
            oramg::io::read_text(m)
                .with_context(|| format!("cannot read metadata {}", m.display()))?,
            m.display().to_string(),
        ),
        (_, Some(host)) => (
            fetch_metadata(host, timeout)
                .with_context(|| format!("fetching the metadata of the sensor at {host}"))?,
            format!("the sensor at {host}"),
        ),
        _ => bail!("--metadata, --sensor or a rig file that names one of them is needed"),
    };
    let info =
        SensorInfo::from_json(&text).with_context(|| format!("reading metadata from {source}"))?;
    let lidar_port = a.lidar_port.unwrap_or(info.udp_port_lidar);
    let imu_port = a
        .imu_port
        .unwrap_or_else(|| oramg::motor::imu_port_of_metadata(&text));
    let mut info = info;
    info.udp_port_lidar = lidar_port;
    let angles = spec.angles(oramg_core::rig::THESIS_DONUTS as usize);
    // With a motor controller, every complete frame goes to its
    // announcements; otherwise the stream picks the donuts itself.
    let (method, mut external) = match a.motor_sync.choice(&info)? {
        None => (MotorMethod::EveryCompleteFrame, None),
        Some(MotorChoice::Method(m)) => (m, None),
        Some(MotorChoice::External(addr)) => {
            let link = MotorLink::open(&addr)
                .with_context(|| format!("--motor external {addr}: cannot reach the controller"))?;
            eprintln!("oramg: motor controller at {}", link.addr);
            (
                MotorMethod::EveryCompleteFrame,
                Some((
                    link,
                    ExternalSync::new(angles.len() as u32),
                    VecDeque::new(),
                )),
            )
        }
    };
    let schedule = a.motor_sync.schedule(&info, angles.clone())?;
    let mut stream = DonutStream::new(&info, imu_port, method, schedule)?;
    if let (Some(n), None) = (a.scans, &external) {
        stream = stream.with_scan_limit(n);
    }
    let rig_of = |angles: &[f64]| spec.rig(&info, angles);
    let rig = rig_of(&angles)?;
    // The plan is built once, before the first packet: a scan at the
    // schedule's angles is only executed.
    let t = Instant::now();
    let plan = OwnedPlan::build(&rig).context("building the plan")?;
    let plan_ms = t.elapsed().as_secs_f64() * 1e3;
    // The executor (for CUDA: the context, the uploaded plan, the frame
    // buffers) is made once and meshes every scan at the schedule's
    // angles; no statistics are computed per scan.
    let mut mesher = Mesher::new(plan, args::engine(a.backend, a.gpu_memory))
        .context("setting up the mesher")?;
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("cannot create {}", a.output.display()))?;
    let mut traverse = match &a.traverse {
        Some(dir) => Some(super::traversing::LiveTraverse::open(
            dir,
            a.traverse_spacing,
        )?),
        None => None,
    };
    let format = info
        .packet_format()
        .context("the metadata's packet format")?;

    let interrupts = Arc::new(AtomicU32::new(0));
    {
        let i = interrupts.clone();
        // A second handler (a test harness's) is no reason to fail.
        let _ = ctrlc::set_handler(move || {
            i.fetch_add(1, Ordering::Relaxed);
        });
    }
    if let Some(ready) = &a.ready_file {
        // A file left by an earlier run must not announce this one.
        match std::fs::remove_file(ready) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(e).with_context(|| format!("removing {}", ready.display()));
            }
            _ => {}
        }
    }
    let receiver = UdpReceiver::start(a.listen, lidar_port, imu_port, a.receive_buffer, a.queue)
        .context("starting the receiver")?;
    // Removes the ready file however the run ends.
    struct Ready<'a>(Option<&'a PathBuf>);
    impl Drop for Ready<'_> {
        fn drop(&mut self) {
            if let Some(p) = self.0 {
                let _ = std::fs::remove_file(p);
            }
        }
    }
    let _ready = Ready(a.ready_file.as_ref());
    if let Some(ready) = &a.ready_file {
        std::fs::write(
            ready,
            format!("{} {}\n", receiver.lidar_addr, receiver.imu_addr),
        )
        .with_context(|| format!("writing {}", ready.display()))?;
    }
    eprintln!(
        "oramg: listening on {} (lidar) and {} (IMU); receive buffer asked {} bytes, got {} and {}",
        receiver.lidar_addr,
        receiver.imu_addr,
        a.receive_buffer,
        receiver.lidar_buffer_bytes,
        receiver.imu_buffer_bytes
    );
    let counts = receiver.counts.clone();
    let mut loss = PacketLoss::new(info.columns);
    let mut lidar_wrong_size = 0u64;
    // When the first and last packets of each recent frame arrived
    // (Instant, and ns since the epoch for the controller's times).
    let mut last_packet: VecDeque<(u16, Instant, u64, u64)> = VecDeque::new();
    let mut scan: Vec<Donut> = Vec::new();
    // The donuts one datagram decided (reused: no allocation per datagram).
    let mut decided: Vec<Donut> = Vec::new();
    let mut scans_done = 0u32;
    let mut scans_incomplete = 0u64;
    let mut scans_refused = 0u64;
    let mut own_plan_ms = 0.0;
    let ppd = (rig.columns() * rig.beams()) as usize;
    let mut warned = 0;
    let mut last_datagram = Instant::now();
    let mut stream_warnings = StreamWarnings::new(&info);
    let result: anyhow::Result<()> = (|| loop {
        let stop_now = interrupts.load(Ordering::Relaxed) >= 2;
        let stop_after_scan = interrupts.load(Ordering::Relaxed) >= 1;
        let enough = a.scans.is_some_and(|n| scans_done >= n);
        if stop_now || (stop_after_scan && scan.is_empty()) || enough {
            return Ok(());
        }
        stream_warnings.every_second(stream.scan_stats());
        let mut r = match receiver.queue.recv_timeout(Duration::from_millis(100)) {
            Ok(r) => r,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                if a.idle_s
                    .is_some_and(|s| last_datagram.elapsed().as_secs_f64() > s)
                {
                    eprintln!(
                        "oramg: no datagram for {} s: stopping",
                        a.idle_s.unwrap_or(0.0)
                    );
                    return Ok(());
                }
                continue;
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
        };
        last_datagram = r.at;
        if r.datagram.dst_port == lidar_port {
            match LidarPacket::new_checked(&r.datagram.payload, &format) {
                Ok(p) => {
                    let c = p.column(0);
                    let first = last_packet.is_empty();
                    loss.observe(c.frame_id(), c.measurement_id());
                    if first && loss.packets_before_start > 0 {
                        eprintln!(
                            "oramg: warning: the stream began in the middle of frame {}: its first {} packet(s) were sent before this receiver listened (start `live` before the sensor streams, or `replay --wait-for` its --ready-file); that frame is incomplete",
                            c.frame_id(),
                            loss.packets_before_start
                        );
                    }
                    let ns = r.datagram.timestamp_ns;
                    match last_packet.back_mut() {
                        Some((f, t, _, last_ns)) if *f == c.frame_id() => {
                            *t = r.at;
                            *last_ns = ns;
                        }
                        _ => {
                            last_packet.push_back((c.frame_id(), r.at, ns, ns));
                            if last_packet.len() > 16 {
                                last_packet.pop_front();
                            }
                        }
                    }
                }
                Err(_) => lidar_wrong_size += 1,
            }
        }
        decided.clear();
        stream.push_into(&r.datagram, &mut decided);
        // The payload's buffer goes back to the receiver threads.
        receiver.recycle(std::mem::take(&mut r.datagram.payload));
        if let Some((link, sync, pending)) = external.as_mut() {
            while let Ok((e, at)) = link.events.try_recv() {
                match e {
                    Ok(e) => pending.push_back((e, at)),
                    Err(e) => eprintln!("oramg: warning: motor controller: {e}"),
                }
            }
            let frames = std::mem::take(&mut decided);
            for d in frames {
                let id = d.frame.frame.frame_id;
                let (first, last) = last_packet
                    .iter()
                    .find(|p| p.0 == id)
                    .map_or((0, 0), |p| (p.2, p.3));
                // Announcements up to the frame's last packet decide it.
                while pending.front().is_some_and(|&(_, at)| at <= last) {
                    if let Some((e, at)) = pending.pop_front() {
                        sync.event(e, at);
                    }
                }
                decided.extend(sync.frame(d.frame, first));
            }
        }
        for d in decided.drain(..) {
            if d.index as usize != scan.len() || scan.first().is_some_and(|s| s.scan != d.scan) {
                // A donut missed: the scan in progress cannot be meshed.
                if !scan.is_empty() {
                    scans_incomplete += 1;
                    eprintln!(
                        "oramg: warning: scan {} incomplete ({} of {} donuts), not meshed",
                        scan[0].scan + 1,
                        scan.len(),
                        angles.len()
                    );
                }
                // Their images go back to the assembler.
                for d in scan.drain(..) {
                    stream.recycle(d);
                }
                if d.index != 0 {
                    continue;
                }
            }
            scan.push(d);
            if scan.len() < angles.len() {
                continue;
            }
            // A whole scan: mesh it, write it, report it, unless the gyro
            // says it is not at the schedule's angles.
            if let Err(e) = a.motor_sync.check_on_schedule(&scan) {
                scans_refused += 1;
                eprintln!(
                    "oramg: warning: scan {} refused, not written: {e:#}",
                    scan[0].scan + 1
                );
                for w in stream.motor_stats().warnings.iter().skip(warned) {
                    eprintln!("oramg: warning: {w}");
                }
                warned = stream.motor_stats().warnings.len();
                // Their images go back to the assembler.
                for d in scan.drain(..) {
                    stream.recycle(d);
                }
                continue;
            }
            let last_frame = scan[scan.len() - 1].frame.frame.frame_id;
            let since = last_packet
                .iter()
                .find(|p| p.0 == last_frame)
                .map_or(r.at, |p| p.1);
            let mut ranges = Vec::with_capacity(ppd * scan.len());
            let mut reflectivity = Vec::with_capacity(ppd * scan.len());
            for d in &scan {
                ranges.extend_from_slice(&d.frame.frame.ranges);
                reflectivity.extend_from_slice(&d.frame.frame.reflectivity);
            }
            // The announced angles (the schedule's but with a controller).
            let scan_angles: Vec<f64> = scan.iter().map(|d| d.angle_deg).collect();
            // Announced angles of their own (a controller): a plan and an
            // executor for this scan only.
            let mut own = None;
            let m = if scan_angles == angles {
                &mut mesher
            } else {
                let t = Instant::now();
                let plan = OwnedPlan::build(&rig_of(&scan_angles)?).context("building the plan")?;
                own_plan_ms = t.elapsed().as_secs_f64() * 1e3;
                own.insert(
                    Mesher::new(plan, args::engine(a.backend, a.gpu_memory))
                        .context("setting up the mesher")?,
                )
            };
            let backend = m.backend();
            let header = m.plan().header().clone();
            let run = m.mesh(&ranges).context("meshing a scan")?;
            let mesh_ms = since.elapsed().as_secs_f64() * 1e3;
            let vertices = run.vertices;
            let mut vertex_reflectivity = vec![0u16; vertices.len()];
            for (p, &v) in run.vertex_of_point.iter().enumerate() {
                if v != oramg_core::plan::NO_VERTEX {
                    vertex_reflectivity[v as usize] = reflectivity[p];
                }
            }
            scans_done += 1;
            let path = a.output.join(format!("scan-{scans_done:04}.ply"));
            let mut watertight = None;
            if a.watertight {
                // The closed model in place of the mesh, flushed to disk
                // the same way before the latency is taken.
                let (closed, close_ms) =
                    super::closing::close_timed(vertices, run.triangles, &a.close)?;
                let first_seam = run.counts.triangles_coarse as usize;
                super::closing::write_closed(
                    &path,
                    PlyFormat::BinaryLittleEndian,
                    &closed,
                    &|k| k >= first_seam,
                    &|_| 0,
                    super::closing::ClosedExtras {
                        reflectivity: Some(&vertex_reflectivity),
                        ..super::closing::ClosedExtras::default()
                    },
                )?;
                File::open(&path)
                    .and_then(|f| f.sync_all())
                    .with_context(|| format!("writing {}", path.display()))?;
                watertight = Some(super::closing::WatertightReport::of(&closed, close_ms));
            } else {
                let file = File::create(&path)
                    .with_context(|| format!("cannot create {}", path.display()))?;
                let mut w = BufWriter::new(file);
                write_ply(
                    &mut w,
                    PlyFormat::BinaryLittleEndian,
                    vertices,
                    run.triangles,
                    run.counts.triangles_coarse as usize,
                    &VertexExtras {
                        reflectivity: Some(&vertex_reflectivity),
                        ..VertexExtras::default()
                    },
                )
                .with_context(|| format!("writing {}", path.display()))?;
                let file = w
                    .into_inner()
                    .map_err(|e| e.into_error())
                    .with_context(|| format!("writing {}", path.display()))?;
                file.sync_data()
                    .with_context(|| format!("writing {}", path.display()))?;
                drop(file);
            }
            let disk_ms = since.elapsed().as_secs_f64() * 1e3;
            let placed = match traverse.as_mut() {
                Some(t) => Some(t.append(vertices, run.triangles)?),
                None => None,
            };
            if let Some(e) = placed.as_ref().and_then(|p| p.error_text()) {
                eprintln!("oramg: warning: scan {scans_done} not added to the traverse: {e}");
            }
            let m = match &external {
                Some((_, sync, _)) => sync.stats(),
                None => stream.motor_stats(),
            };
            let ply = path.display().to_string();
            out.json(&ScanLine {
                scan: scans_done,
                ply: &ply,
                donuts: scan.len(),
                donut_frame_ids: scan.iter().map(|d| d.frame.frame.frame_id).collect(),
                vertices: vertices.len(),
                triangles: run.triangles.len(),
                counts: super::report::CountsReport::of_frame(run.counts, &header, backend),
                lidar_datagrams: counts.lidar.load(Ordering::Relaxed),
                imu_datagrams: counts.imu.load(Ordering::Relaxed),
                queue_overflow_lidar: counts.queue_overflow_lidar.load(Ordering::Relaxed),
                queue_overflow_imu: counts.queue_overflow_imu.load(Ordering::Relaxed),
                receive_errors: counts.receive_errors.load(Ordering::Relaxed),
                lidar_wrong_size,
                frames_off_mode: stream.scan_stats().frames_off_mode,
                datagrams_other_sensor: stream.scan_stats().datagrams_other_sensor,
                packets_thermal_shutdown: stream.scan_stats().packets_thermal_shutdown,
                packets_shot_limiting: stream.scan_stats().packets_shot_limiting,
                loss: &loss,
                frames: m.frames,
                frames_not_still: m.frames_not_still,
                frames_incomplete_skipped: m.frames_incomplete_skipped,
                donuts_missed: m.donuts_missed,
                imu_packets_lost: stream.motor_stats().imu_packets_lost,
                imu_time_jumps: stream.motor_stats().imu_time_jumps,
                imu_packets_bad: stream.motor_stats().imu_packets_bad,
                imu_packets_out_of_order: stream.motor_stats().imu_packets_out_of_order,
                angle_mismatches: m.angle_mismatches,
                scans_incomplete,
                scans_refused,
                scans_restarted: m.scans_restarted,
                watertight,
                traverse: placed,
                latency_ms: Latency {
                    mesh: mesh_ms,
                    disk: disk_ms,
                },
                plan_ms: if own.is_some() { own_plan_ms } else { plan_ms },
            })?;
            out.flush()?;
            for w in m.warnings.iter().skip(warned) {
                eprintln!("oramg: warning: {w}");
            }
            warned = m.warnings.len();
            for d in scan.drain(..) {
                stream.recycle(d);
            }
        }
    })();
    let counts = receiver.stop();
    if !scan.is_empty() {
        eprintln!(
            "oramg: stopped with scan {} in progress ({} of {} donuts), not meshed",
            scan[0].scan + 1,
            scan.len(),
            angles.len()
        );
    }
    if scans_refused > 0 {
        eprintln!(
            "oramg: {scans_refused} scan(s) refused: the gyro contradicted the schedule (--accept-mismatch writes them)"
        );
    }
    let frames = stream.scan_stats();
    eprintln!(
        "oramg: {scans_done} scan(s) written; {} lidar datagrams ({} not the metadata's packet size, {} frame(s) refused for another mode) and {} IMU datagrams, {} + {} dropped at the full queue, {} lidar packets lost ({} whole frames), {} IMU packets lost",
        counts.lidar.load(Ordering::Relaxed),
        frames.datagrams_wrong_size,
        frames.frames_off_mode,
        counts.imu.load(Ordering::Relaxed),
        counts.queue_overflow_lidar.load(Ordering::Relaxed),
        counts.queue_overflow_imu.load(Ordering::Relaxed),
        loss.packets_lost,
        loss.frames_lost,
        stream.motor_stats().imu_packets_lost
    );
    // A script asked for `--scans N` must be able to tell that fewer came:
    // the run stopped (idle, Ctrl-C, the stream's end) before they were
    // written.
    if let (Ok(()), Some(n)) = (&result, a.scans) {
        if scans_done < n {
            anyhow::bail!(
                "{scans_done} of the {n} scan(s) asked for (--scans) were written (see the warnings above)"
            );
        }
    }
    result
}
