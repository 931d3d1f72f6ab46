//! Live input over loopback: a simulated scan replayed by `oramg replay`
//! into `oramg live`, whose metadata comes from a tiny HTTP server standing
//! in for the sensor, gives the same mesh as `oramg mesh` on the pcap; and
//! a sensor that never answers is a clear, quick error.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, UdpSocket};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::QUICK_MOTOR as MOTOR;

fn free_udp_ports() -> (u16, u16) {
    let a = UdpSocket::bind("127.0.0.1:0").unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").unwrap();
    (
        a.local_addr().unwrap().port(),
        b.local_addr().unwrap().port(),
    )
}

/// Serves `body` to `GET /api/v1/sensor/metadata` (404 otherwise) for as
/// many requests as come, on a thread; returns the port.
fn serve_metadata(body: String) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming().take(8) {
            let Ok(mut s) = stream else { continue };
            let mut request = Vec::new();
            let mut buf = [0u8; 1024];
            while !request.windows(4).any(|w| w == b"\r\n\r\n") {
                match s.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => request.extend_from_slice(&buf[..n]),
                }
            }
            let ok = request.starts_with(b"GET /api/v1/sensor/metadata ");
            let (status, text) = if ok {
                ("200 OK", body.as_str())
            } else {
                ("404 Not Found", "{}")
            };
            let _ = write!(
                s,
                "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{text}",
                text.len()
            );
        }
    });
    port
}

/// `oramg simulate` (seed 9, the test motor) into `dir`/scan.pcap and
/// scan.json, its sensor on two free UDP ports; returns the ports and the
/// simulator's JSON report.
fn simulated_scan(dir: &std::path::Path) -> (u16, u16, serde_json::Value) {
    std::fs::create_dir_all(dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    let (lidar, imu) = free_udp_ports();
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let (lp, ip) = (lidar.to_string(), imu.to_string());
    let mut args = vec![
        "simulate",
        "--seed",
        "9",
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
        "--lidar-port",
        &lp,
        "--imu-port",
        &ip,
        "--json",
    ];
    args.extend(MOTOR);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{out}{err}");
    (lidar, imu, serde_json::from_str(&out).unwrap())
}

/// Waits (up to 60 s) for `oramg live --scans 1` to end, checks that it
/// succeeded, and returns its stdout and the first scan's JSON line.
fn finish_scan(
    child: &mut std::process::Child,
    stderr: &mut BufReader<std::process::ChildStderr>,
) -> (String, serde_json::Value) {
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("oramg live did not finish its scan within 60 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    assert!(status.success(), "{stdout}{rest}");
    let report = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
    (stdout, report)
}

/// `oramg mesh --motor imu` (the simulated motor) of a recording into
/// `ply`, with `extra` flags; returns the file's bytes.
fn mesh_of_recording(meta: &str, pcap: &str, ply: &str, extra: &[&str]) -> Vec<u8> {
    let mut args = vec![
        "mesh",
        "--metadata",
        meta,
        "--pcap",
        pcap,
        "--motor",
        "imu",
        "--min-range-mm",
        "300",
        "-o",
        ply,
    ];
    args.extend(extra);
    args.extend(MOTOR);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{out}{err}");
    std::fs::read(ply).unwrap()
}

#[test]
fn a_replayed_scan_meshed_live_equals_the_recording_meshed() {
    let dir = crate::common::scratch("live");
    let p = |n: &str| dir.join(n).display().to_string();
    let (lidar, _, _) = simulated_scan(&dir);
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let lp = lidar.to_string();
    let http = serve_metadata(std::fs::read_to_string(&meta).unwrap());

    let sensor = format!("127.0.0.1:{http}");
    let live_dir = p("live");
    let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args([
            "live",
            "--sensor",
            &sensor,
            "--listen",
            "127.0.0.1",
            "-o",
            &live_dir,
            "--motor",
            "imu",
            "--min-range-mm",
            "300",
            "--scans",
            "1",
        ])
        .args(MOTOR)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("listening on 127.0.0.1:"), "{line}");
    assert!(line.contains(&format!(":{lidar} (lidar)")), "{line}");

    let (code, out, err) = crate::common::oramg(&[
        "replay",
        "--pcap",
        &pcap,
        "--to",
        "127.0.0.1",
        "--rate",
        "4",
        "--json",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let sent: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(sent["by_port"][&lp], 47 * 64, "{out}");

    let (stdout, report) = finish_scan(&mut child, &mut stderr);
    assert_eq!(report["scan"], 1);
    assert_eq!(report["donuts"], 6);
    assert_eq!(report["packets_lost"], 0, "{stdout}");
    assert_eq!(report["queue_overflow_lidar"], 0, "{stdout}");
    // The scan's report is written once its last donut (frame 45) is
    // complete (its last packet, the 2944th datagram) and decided (an IMU
    // sample past its end): how many of frame 46's packets are counted by
    // then depends on how fast the scan is meshed, so only the range is
    // fixed.
    let received = report["lidar_datagrams"].as_u64().unwrap();
    assert!((46 * 64..=47 * 64).contains(&received), "{stdout}");
    assert_eq!(report["imu_packets_lost"], 0, "{stdout}");
    // The mesher's drops per reason, as `oramg mesh --json` gives them.
    assert!(report["points_missing"].as_u64().unwrap() > 0, "{stdout}");
    assert!(
        report["triangles_dropped_missing_vertex"].as_u64().unwrap() > 0,
        "{stdout}"
    );
    assert_eq!(report["triangles_total"], report["triangles"], "{stdout}");
    assert_eq!(report["backend"], "cpu", "{stdout}");
    assert!(
        report["latency_ms"]["disk"].as_f64().unwrap()
            >= report["latency_ms"]["mesh"].as_f64().unwrap()
    );

    let live = std::fs::read(dir.join("live/scan-0001.ply")).unwrap();
    assert!(
        live == mesh_of_recording(&meta, &pcap, &p("mesh.ply"), &[]),
        "the live mesh differs from oramg mesh's"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sensor_that_never_answers_is_a_clear_error_within_the_timeout() {
    // Accepts connections (the kernel does) and never answers.
    let silent = TcpListener::bind("127.0.0.1:0").unwrap();
    let sensor = format!("127.0.0.1:{}", silent.local_addr().unwrap().port());
    let dir = crate::common::scratch("silent");
    let out_dir = dir.display().to_string();
    let t = Instant::now();
    let (code, _, err) = crate::common::oramg(&[
        "live",
        "--sensor",
        &sensor,
        "--http-timeout-s",
        "1",
        "-o",
        &out_dir,
    ]);
    let took = t.elapsed();
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("fetching the metadata of the sensor at {sensor}")),
        "{err}"
    );
    assert!(err.contains("/api/v1/sensor/metadata"), "{err}");
    assert!(err.contains("did not answer in time"), "{err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    drop(silent);
    // Nothing listens at all: refused at once, said so.
    let (code, _, err) = crate::common::oramg(&["live", "--sensor", &sensor, "-o", &out_dir]);
    assert_eq!(code, 1);
    assert!(err.contains("/api/v1/sensor/metadata"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn live_takes_its_sensor_from_a_rig_file_and_names_a_bad_field() {
    let dir = crate::common::scratch("live-rig");
    std::fs::create_dir_all(&dir).unwrap();
    let out_dir = dir.join("scans").display().to_string();
    // The rig file's sensor is where the metadata comes from: a silent one
    // is the same clear timeout as --sensor.
    let silent = TcpListener::bind("127.0.0.1:0").unwrap();
    let sensor = format!("127.0.0.1:{}", silent.local_addr().unwrap().port());
    let rig = dir.join("rig.toml");
    std::fs::write(
        &rig,
        format!("sensor = \"{sensor}\"\nlever_arm_mm = [50.0, 0.0, 0.0]\n[motor]\nstep_deg = 30.0\ncount = 4\n"),
    )
    .unwrap();
    let rig_arg = rig.display().to_string();
    let (code, _, err) = crate::common::oramg(&[
        "live",
        "--rig",
        &rig_arg,
        "--http-timeout-s",
        "1",
        "-o",
        &out_dir,
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("fetching the metadata of the sensor at {sensor}")),
        "{err}"
    );
    drop(silent);
    // A bad field is named before anything is fetched or bound.
    std::fs::write(
        &rig,
        "sensor = \"127.0.0.1:9\"\n[motor]\ncount = 0\nstep_deg = 1.0\n",
    )
    .unwrap();
    let (code, _, err) = crate::common::oramg(&["live", "--rig", &rig_arg, "-o", &out_dir]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("motor.count"), "{err}");
    // Without --metadata, --sensor or --rig it is a usage error.
    let (code, _, err) = crate::common::oramg(&["live", "-o", &out_dir]);
    assert_eq!(code, 2, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ctrl_c_stops_a_live_run_between_scans_and_says_what_it_got() {
    let (lidar, imu) = free_udp_ports();
    let dir = crate::common::scratch("sigint");
    let meta = dir.join("scan.json");
    std::fs::create_dir_all(&dir).unwrap();
    // Any legacy metadata will do: nothing is sent.
    let text = format!(
        r#"{{"beam_altitude_angles": [{a}], "beam_azimuth_angles": [{z}], "lidar_mode": "512x10", "udp_port_lidar": {lidar}, "udp_port_imu": {imu}}}"#,
        a = (0..16)
            .map(|b| (b - 8).to_string())
            .collect::<Vec<_>>()
            .join(","),
        z = vec!["0"; 16].join(",")
    );
    std::fs::write(&meta, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args([
            "live",
            "--metadata",
            meta.to_str().unwrap(),
            "--listen",
            "127.0.0.1",
            "-o",
        ])
        .arg(dir.join("out"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("listening on"), "{line}");
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let t = Instant::now();
    let status = child.wait().unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    assert!(status.success(), "{rest}");
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(
        rest.contains("0 scan(s) written; 0 lidar datagrams (0 not the metadata's packet size, 0 frame(s) refused for another mode) and 0 IMU datagrams"),
        "{rest}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--motor external`: the test is both the motor controller (a TCP server
/// that `oramg live` connects to, announcing `settled <k> <deg>` before each
/// donut's frame and `moving` after it, as the protocol in the README says)
/// and the sensor (sending a simulated scan's datagrams, turning frames
/// included). The donuts the announcements pick are the recording's still
/// frames, so the live closed model (`--watertight`) equals `oramg mesh
/// --motor imu --watertight` on the pcap; the frames taken while the motor
/// turned are counted, not meshed.
#[test]
fn a_motor_controller_over_tcp_picks_the_donuts_of_a_live_scan() {
    let dir = crate::common::scratch("external");
    let p = |n: &str| dir.join(n).display().to_string();
    let (lidar, imu, sim) = simulated_scan(&dir);
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let donut_frames: Vec<u64> = sim["donut_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_u64().unwrap())
        .collect();
    assert_eq!(donut_frames.len(), 6);
    let frames = sim["frames"].as_u64().unwrap();
    assert!(frames > 6 * 2, "the recording has turning frames: {sim}");
    let (datagrams, _) = oramg::io::pcap::parse_udp(&std::fs::read(&pcap).unwrap()).unwrap();

    let controller = TcpListener::bind("127.0.0.1:0").unwrap();
    let controller_addr = controller.local_addr().unwrap().to_string();
    let live_dir = p("live");
    let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args([
            "live",
            "--metadata",
            &meta,
            "--listen",
            "127.0.0.1",
            "-o",
            &live_dir,
            "--motor",
            "external",
            &controller_addr,
            "--min-range-mm",
            "300",
            "--scans",
            "1",
            "--watertight",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (mut link, _) = controller.accept().unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let (mut line, mut prelude) = (String::new(), String::new());
    while !line.contains("listening on") {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "live ended early: {prelude}"
        );
        prelude.push_str(&line);
    }
    assert!(prelude.contains("motor controller at"), "{prelude}");

    // The recording's order, one frame (64 lidar packets) at a time; an
    // announcement and the datagrams around it are a few ms apart, so the
    // receive times keep their order.
    let sensor = UdpSocket::bind("127.0.0.1:0").unwrap();
    let gap = Duration::from_millis(15);
    let mut lidar_sent = 0u64;
    // Three IMU packets are lost on the way (two in a row and one alone):
    // counted from the gaps in their gyro times.
    let mut imu_seen = 0u64;
    // IMU packets sent by the time the last donut's frame is complete.
    let mut imu_by_last_donut = None;
    for d in &datagrams {
        if d.dst_port == imu {
            imu_seen += 1;
            if [100, 101, 250].contains(&imu_seen) {
                continue;
            }
        }
        if d.dst_port == lidar {
            let frame = lidar_sent / 64;
            if lidar_sent % 64 == 0 {
                if let Some(k) = donut_frames.iter().position(|&f| f == frame) {
                    std::thread::sleep(gap);
                    // The angle as the schedule computes it, written so that it
                    // parses back to the same bits.
                    writeln!(link, "settled {k} {}", k as f64 * 33.537).unwrap();
                    std::thread::sleep(gap);
                } else if frame > 0 && donut_frames.contains(&(frame - 1)) {
                    std::thread::sleep(gap);
                    writeln!(link, "moving").unwrap();
                    std::thread::sleep(gap);
                }
                // A frame's worth of packets at a time: far below what
                // the receiver sustains.
                std::thread::sleep(Duration::from_millis(2));
            }
            lidar_sent += 1;
            if lidar_sent == (donut_frames[5] + 1) * 64 {
                imu_by_last_donut = Some(imu_seen - 3);
            }
        }
        sensor
            .send_to(&d.payload, ("127.0.0.1", d.dst_port))
            .unwrap();
    }
    assert_eq!(lidar_sent, frames * 64);

    let (stdout, report) = finish_scan(&mut child, &mut stderr);
    assert_eq!(report["donuts"], 6, "{stdout}");
    assert_eq!(report["packets_lost"], 0, "{stdout}");
    let ids: Vec<u64> = report["donut_frame_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_u64().unwrap())
        .collect();
    assert_eq!(ids.len(), 6, "{stdout}");
    assert_eq!(report["imu_packets_lost"], 3, "{stdout}");
    assert_eq!(report["watertight"]["closed"], true, "{stdout}");
    assert!(
        report["watertight"]["synthetic_triangles"]
            .as_u64()
            .unwrap()
            > 0
    );
    // The scan is reported once its last donut's frame is complete (its
    // last packet): the IMU packets counted by then are those sent before
    // it and, depending on how fast the scan is meshed, some sent after.
    let imu_counted = report["imu_datagrams"].as_u64().unwrap();
    let imu_by_last_donut = imu_by_last_donut.unwrap();
    assert!(
        (imu_by_last_donut.saturating_sub(2)..=imu_seen - 3).contains(&imu_counted),
        "{imu_counted} not in {imu_by_last_donut}..={}: {stdout}",
        imu_seen - 3
    );
    // Every frame before the last donut's was seen; all but the donuts were
    // taken while the motor turned (or before it settled).
    assert!(
        report["frames_not_still"].as_u64().unwrap() >= donut_frames[5] - 5,
        "{stdout}"
    );

    let live = std::fs::read(dir.join("live/scan-0001.ply")).unwrap();
    assert!(
        live == mesh_of_recording(&meta, &pcap, &p("mesh.ply"), &["--watertight"]),
        "the closed model of the controller's donuts differs from oramg mesh --watertight's"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `oramg live --listen 127.0.0.1` with `live_args`, once it listens the
/// recording `pcap` replayed into it at `rate`; waits for `live` to end
/// (the caller gives it `--idle-s` or `--scans`) and returns its status
/// and everything it wrote on stderr after the listening line.
fn live_while_replaying(
    live_args: &[&str],
    pcap: &str,
    rate: &str,
) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args(["live", "--listen", "127.0.0.1"])
        .args(live_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("listening on"), "{line}");
    let (code, out, err) = crate::common::oramg(&[
        "replay",
        "--pcap",
        pcap,
        "--to",
        "127.0.0.1",
        "--rate",
        rate,
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let status = child.wait().unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    (status, rest)
}

/// A scan whose gyro turns contradict the schedule (the rig turned
/// 33.537° steps, the run claims 30°) is refused, not written, and said —
/// in the JSON-less summary and a warning — while `live` goes on; the
/// same recording given to `oramg mesh` is an error unless
/// `--accept-mismatch`.
#[test]
fn a_scan_off_the_schedule_is_refused_live_and_by_mesh_unless_accepted() {
    let dir = crate::common::scratch("live-mismatch");
    let p = |n: &str| dir.join(n).display().to_string();
    let (lidar, imu, _) = simulated_scan(&dir);
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let claimed = "0,30,60,90,120,150";
    let live_dir = p("live");
    let (lp, ip) = (lidar.to_string(), imu.to_string());
    let mut live = vec![
        "--metadata",
        &meta,
        "--lidar-port",
        &lp,
        "--imu-port",
        &ip,
        "-o",
        &live_dir,
        "--motor",
        "imu",
        "--motor-deg",
        claimed,
        "--idle-s",
        "1",
    ];
    live.extend(MOTOR);
    let (status, rest) = live_while_replaying(&live, &pcap, "4");
    assert!(status.success(), "{rest}");
    assert!(rest.contains("scan 1 refused, not written"), "{rest}");
    assert!(rest.contains("1 scan(s) refused"), "{rest}");
    assert!(rest.contains("0 scan(s) written"), "{rest}");
    assert!(!dir.join("live/scan-0001.ply").exists());

    let mut args = vec![
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--motor",
        "imu",
        "--motor-deg",
        claimed,
        "-o",
    ];
    let ply = p("mesh.ply");
    args.push(&ply);
    args.extend(MOTOR);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--accept-mismatch"), "{err}");
    assert!(err.contains("donut(s) 1, 2, 3, 4, 5"), "{err}");
    assert!(!dir.join("mesh.ply").exists());
    args.push("--accept-mismatch");
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("mesh.ply").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A stream that does not fit the metadata is said while it runs, with
/// its likely cause, and counted in the summary: a 16-beam, 1024-column
/// stream read with metadata of 512 columns (packets of the same size:
/// every frame refused for another mode) and of 32 beams (every datagram
/// the wrong size). No scan is written either way, and `--scans 1` exits
/// 1 for it.
#[test]
fn a_stream_of_another_mode_or_beam_count_is_warned_while_running_and_nothing_is_written() {
    let dir = crate::common::scratch("live-wrong-mode");
    let p = |n: &str| dir.join(n).display().to_string();
    let (lidar, imu, _) = simulated_scan(&dir);
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let original: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    let mut half = original.clone();
    half["lidar_mode"] = "512x10".into();
    half["data_format"]["columns_per_frame"] = 512.into();
    let mut double = original.clone();
    // 32 beams from +15° down to −16°, one every degree.
    double["beam_altitude_angles"] = (0..32).map(|b| 15.0 - f64::from(b)).collect();
    double["beam_azimuth_angles"] = vec![0.0; 32].into();
    double["data_format"]["pixels_per_column"] = 32.into();
    double["data_format"]["pixel_shift_by_row"] = vec![0; 32].into();
    let cases = [
        (
            "512.json",
            half,
            "frame(s) refused: more than 1 in 64",
            "the stream is 1024x10, not the metadata's 512x10",
        ),
        (
            "32.json",
            double,
            "lidar datagram(s) so far not taken",
            "another profile or beam count",
        ),
    ];
    for (name, metadata, warning, cause) in cases {
        let m = p(name);
        std::fs::write(&m, metadata.to_string()).unwrap();
        let (lp, ip) = (lidar.to_string(), imu.to_string());
        let out_dir = p(&format!("out-{name}"));
        let live = [
            "--metadata",
            &m,
            "--lidar-port",
            &lp,
            "--imu-port",
            &ip,
            "-o",
            &out_dir,
            "--idle-s",
            "1.5",
            "--scans",
            "1",
        ];
        let (status, rest) = live_while_replaying(&live, &pcap, "2");
        // Fewer scans than asked for: a failure a script can see.
        assert_eq!(status.code(), Some(1), "{rest}");
        assert!(
            rest.contains("0 of the 1 scan(s) asked for (--scans) were written"),
            "{rest}"
        );
        // Said while the stream ran: before the idle stop.
        let said = rest
            .find(warning)
            .unwrap_or_else(|| panic!("{name}: {rest}"));
        let idle = rest
            .find("no datagram for")
            .unwrap_or_else(|| panic!("{rest}"));
        assert!(said < idle, "{name}: {rest}");
        assert!(rest.contains(cause), "{name}: {rest}");
        assert!(rest.contains("0 scan(s) written"), "{name}: {rest}");
        let summary = rest
            .lines()
            .find(|l| l.contains("scan(s) written"))
            .unwrap();
        if name == "32.json" {
            assert!(
                summary.contains(&format!("({} not the metadata's packet size", 47 * 64)),
                "{summary}"
            );
        } else {
            assert!(
                !summary.contains(" 0 frame(s) refused for another mode"),
                "{summary}"
            );
        }
        assert!(!dir.join(format!("out-{name}/scan-0001.ply")).exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// docs/field-workflow.md's walkthrough, its first `sh` block run as
/// written (`oramg` on the PATH, in an empty folder): the live scan is
/// `oramg demo --seed 5`'s gallery byte for byte, and no packet went to a
/// receiver not yet listening.
#[test]
fn the_field_walkthrough_runs_as_written_and_gives_the_demo_gallery() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/field-workflow.md"
    ))
    .unwrap();
    let start = doc.find("```sh\n").unwrap() + "```sh\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    assert!(block.contains("--wait-for live.ready"), "{block}");
    let dir = crate::common::scratch("walkthrough");
    std::fs::create_dir_all(&dir).unwrap();
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_oramg"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let mut child = Command::new("sh")
        .args(["-e", "-c", block])
        .current_dir(&dir)
        .env("PATH", path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the walkthrough did not end within 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(!stderr.contains("began in the middle"), "{stderr}");
    let line: serde_json::Value = serde_json::from_str(
        stdout
            .lines()
            .find(|l| l.starts_with('{'))
            .unwrap_or_else(|| panic!("{stdout}")),
    )
    .unwrap();
    assert_eq!(line["packets_before_start"], 0, "{stdout}");
    assert_eq!(line["packets_lost"], 0, "{stdout}");
    assert!(!dir.join("live.ready").exists());
    let gallery = dir.join("gallery.ply").display().to_string();
    let (code, _, err) = crate::common::oramg(&["demo", "--seed", "5", "-o", &gallery]);
    assert_eq!(code, 0, "{err}");
    assert!(
        std::fs::read(dir.join("scans/scan-0001.ply")).unwrap() == std::fs::read(&gallery).unwrap(),
        "the walkthrough's scan differs from the demo's gallery"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `replay --wait-for` gives up with a clear error when the file never
/// appears, having sent nothing.
#[test]
fn replay_waiting_for_a_receiver_that_never_starts_is_a_clear_error() {
    let dir = crate::common::scratch("wait-for");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("never.ready").display().to_string();
    let pcap = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/ouster/OS-1-32-G_v2.1.1_1024x10.pcap"
    );
    let t = Instant::now();
    let (code, out, err) = crate::common::oramg(&[
        "replay",
        "--pcap",
        pcap,
        "--to",
        "127.0.0.1",
        "--wait-for",
        &missing,
        "--wait-timeout-s",
        "0.3",
    ]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(err.contains("did not appear within 0.3 s"), "{err}");
    assert!(err.contains("--ready-file"), "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(t.elapsed() < Duration::from_secs(10));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `oramg live --traverse DIR` appends each scan as the next station:
/// two simulated stations of the long drift replayed into two runs (the
/// second picks up the first's station from DIR), each scan's JSON line
/// with the traverse, the second's pair registered, the joined model and
/// its report written and the station placed within 2 cm of the truth.
#[test]
fn live_traverse_appends_each_scan_as_the_next_station() {
    let dir = crate::common::scratch("live-traverse");
    let d = |f: &str| dir.join(f).display().to_string();
    let (lidar, imu) = free_udp_ports();
    let (lidar_s, imu_s) = (lidar.to_string(), imu.to_string());
    let sim = d("sim");
    let (code, out, err) = crate::common::oramg(&[
        "simulate",
        "--traverse",
        &sim,
        "--stations",
        "2",
        "--lidar-port",
        &lidar_s,
        "--imu-port",
        &imu_s,
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let truth: serde_json::Value = serde_json::from_str(&out).unwrap();
    let meta = dir.join("sim/metadata.json").display().to_string();
    let traverse = d("traverse");
    let mut lines = Vec::new();
    for k in 0..2 {
        let pcap = dir
            .join(format!("sim/station_{k:02}.pcap"))
            .display()
            .to_string();
        let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
            .args([
                "live",
                "--listen",
                "127.0.0.1",
                "--metadata",
                &meta,
                "--scans",
                "1",
            ])
            .args([
                "-o",
                &d("scans"),
                "--traverse",
                &traverse,
                "--traverse-spacing",
                "10",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        assert!(line.contains("listening on"), "{line}");
        let (code, out, err) = crate::common::oramg(&[
            "replay",
            "--pcap",
            &pcap,
            "--to",
            "127.0.0.1",
            "--rate",
            "2",
        ]);
        assert_eq!(code, 0, "{out}{err}");
        let output = child.wait_with_output().unwrap();
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        assert!(output.status.success(), "{rest}");
        let stdout = String::from_utf8(output.stdout).unwrap();
        let first = stdout.lines().next().unwrap_or_default().to_string();
        lines.push(serde_json::from_str::<serde_json::Value>(&first).unwrap());
    }
    assert_eq!(lines[0]["traverse"]["station"], 0, "{}", lines[0]);
    assert_eq!(lines[0]["traverse"]["stations"], 1);
    let t = &lines[1]["traverse"];
    assert_eq!(t["station"], 1, "{}", lines[1]);
    assert_eq!(t["stations"], 2);
    assert_eq!(t["pair"]["converged"], true, "{t}");
    assert!(t["volume_m3"].as_f64().unwrap() > 100.0, "{t}");
    // Station 1 where it stands relative to station 0.
    let pose = |k: usize| {
        let s = &truth["stations"][k];
        let r: Vec<f64> = (0..9)
            .map(|i| s["rotation"][i / 3][i % 3].as_f64().unwrap())
            .collect();
        let p: Vec<f64> = (0..3)
            .map(|i| s["position_m"][i].as_f64().unwrap())
            .collect();
        (
            nalgebra::Matrix3::from_row_slice(&r),
            nalgebra::Vector3::new(p[0], p[1], p[2]),
        )
    };
    let ((r0, p0), (_, p1)) = (pose(0), pose(1));
    let want = r0.transpose() * (p1 - p0);
    let got: Vec<f64> = (0..3)
        .map(|i| t["position_m"][i].as_f64().unwrap())
        .collect();
    let off = (nalgebra::Vector3::new(got[0], got[1], got[2]) - want).norm();
    assert!(off < 0.02, "{off} m: {t}");
    assert!(dir.join("traverse/station-0001.ply").exists());
    assert!(dir.join("traverse/station-0002.ply").exists());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("traverse/traverse.json")).unwrap())
            .unwrap();
    assert_eq!(report["stations"].as_array().unwrap().len(), 2);
    assert_eq!(report["volume_m3"], t["volume_m3"]);
    assert!(
        dir.join("traverse/traverse.ply").exists() && dir.join("traverse/sections.csv").exists()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
