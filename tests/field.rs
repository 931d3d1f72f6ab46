//! Field scans: the simulated multi-donut recording, motor synchronisation
//! by gyro and by schedule (moves, a frame lost in the middle of a donut, a
//! motor that settles late, a gyro that disagrees with the schedule), and
//! `oramg mesh --motor imu` giving `oramg demo`'s mesh byte for byte.

use oramg::io::metadata::SensorInfo;
use oramg::motor::{
    motor_axis_in_sensor_frame, Donut, DonutStream, ImuSync, MotorMethod, MotorStats,
};
use oramg::sim::field::{simulate, FieldConfig, FieldScan};
use oramg::sim::gallery::{self, GalleryConfig};
use oramg_core::rig::Mounting;

/// A quicker motor than the default, so each scan has fewer frames.
fn quick(mut cfg: FieldConfig) -> FieldConfig {
    cfg.speed_deg_s = 120.0;
    cfg.settle_s = 0.3;
    cfg.dwell_s = 0.25;
    cfg
}

fn small_gallery() -> GalleryConfig {
    GalleryConfig {
        seed: 77,
        ..GalleryConfig::default()
    }
}

/// A 16-beam, 512-column rig on 4 donuts 33.537° apart.
fn small_rig() -> oramg_core::rig::Rig {
    let mut rig =
        oramg_core::rig::Rig::thesis(16, 512, 4, oramg_core::rig::THESIS_MOTOR_STEP_DEG).unwrap();
    rig.min_range_mm = 300;
    rig
}

fn sync(
    scan: &FieldScan,
    cfg: &FieldConfig,
    method: MotorMethod,
    angles: Vec<f64>,
) -> (Vec<Donut>, MotorStats) {
    let info = SensorInfo::from_json(&scan.metadata_json).unwrap();
    let imu_port = oramg::motor::imu_port_of_metadata(&scan.metadata_json);
    assert_eq!(imu_port, cfg.imu_port);
    let schedule =
        oramg::motor::MotorSchedule::new(angles, cfg.speed_deg_s, cfg.settle_s, cfg.dwell_s, 0.1)
            .unwrap();
    let mut s = DonutStream::new(&info, imu_port, method, schedule)
        .unwrap()
        .with_scan_limit(1);
    let mut donuts = Vec::new();
    for d in &scan.datagrams {
        donuts.extend(s.push(d));
    }
    let (rest, _, stats) = s.finish();
    donuts.extend(rest);
    (donuts, stats)
}

fn imu() -> MotorMethod {
    MotorMethod::Imu(ImuSync::with_axis(motor_axis_in_sensor_frame(
        &Mounting::THESIS,
    )))
}

/// The donut images the demo would mesh for this rig and gallery.
fn true_donuts(cfg: &FieldConfig) -> Vec<Vec<u32>> {
    let rig = cfg.rig.validate().unwrap();
    let s = gallery::scan(&rig, &cfg.gallery);
    let ppd = (rig.columns() * rig.beams()) as usize;
    s.ranges.chunks(ppd).map(<[u32]>::to_vec).collect()
}

#[test]
fn gyro_and_schedule_pick_the_settled_frames_and_frames_while_turning_exist() {
    let cfg = quick(FieldConfig::new(small_gallery(), small_rig()));
    let scan = simulate(&cfg).unwrap();
    let angles = cfg.rig.motor_deg.to_vec();
    let truth = true_donuts(&cfg);
    // Frames while turning and settling exist: more frames than donuts.
    assert!(scan.frames as usize > 3 * angles.len(), "{}", scan.frames);
    assert_eq!(
        scan.imu_packets as f64,
        (f64::from(scan.frames) * 10.0).floor() + 1.0
    );
    for method in [imu(), MotorMethod::Schedule] {
        let (donuts, stats) = sync(&scan, &cfg, method.clone(), angles.clone());
        assert_eq!(donuts.len(), angles.len(), "{method:?} {stats:?}");
        for (k, d) in donuts.iter().enumerate() {
            assert_eq!(d.index as usize, k);
            assert_eq!(d.angle_deg, angles[k]);
            assert_eq!(
                u32::from(d.frame.frame.frame_id),
                scan.donut_frames[k],
                "{method:?}"
            );
            assert_eq!(d.frame.frame.ranges, truth[k], "{method:?} donut {k}");
        }
        assert_eq!(
            (stats.donuts_missed, stats.frames_incomplete_skipped),
            (0, 0)
        );
        assert_eq!(stats.angle_mismatches, 0, "{:?}", stats.warnings);
        if let MotorMethod::Imu(_) = method {
            // The integrated gyro follows the turns within what sampling
            // the start and stop of a 120°/s move at 100 Hz allows (up to
            // 0.6° at each, three moves summed for the total).
            assert!(stats.max_angle_error_deg < 1.5, "{stats:?}");
            let g = donuts.last().unwrap().gyro_angle_deg.unwrap();
            assert!((g - angles[3]).abs() < 3.6, "{g}");
            // The simulation is seeded: the figures are exact (to 1e-12°).
            assert!(
                (stats.max_angle_error_deg - 1.1221415017443235).abs() < 1e-12,
                "{stats:?}"
            );
            assert!((g - 98.42665617972024).abs() < 1e-12, "{g}");
        }
    }
}

#[test]
fn a_frame_lost_in_the_middle_of_a_donut_gives_the_next_complete_frame_counted() {
    let mut cfg = quick(FieldConfig::new(small_gallery(), small_rig()));
    cfg.lost_packets = vec![(2, 11)];
    let scan = simulate(&cfg).unwrap();
    for method in [imu(), MotorMethod::Schedule] {
        let (donuts, stats) = sync(&scan, &cfg, method.clone(), cfg.rig.motor_deg.to_vec());
        assert_eq!(donuts.len(), 4, "{method:?}");
        assert_eq!(
            u32::from(donuts[2].frame.frame.frame_id),
            scan.donut_frames[2] + 1,
            "{method:?}"
        );
        assert_eq!(
            u32::from(donuts[3].frame.frame.frame_id),
            scan.donut_frames[3]
        );
        assert_eq!(stats.frames_incomplete_skipped, 1, "{method:?}");
        assert!(stats
            .warnings
            .iter()
            .any(|w| w.contains("donut 2") && w.contains("incomplete")));
    }
}

#[test]
fn a_motor_that_settles_late_is_followed_by_the_gyro_and_not_by_the_schedule() {
    let mut cfg = quick(FieldConfig::new(small_gallery(), small_rig()));
    cfg.extra_settle_s = vec![0.0, 0.0, 0.6, 0.0];
    let scan = simulate(&cfg).unwrap();
    let truth = true_donuts(&cfg);
    let (donuts, stats) = sync(&scan, &cfg, imu(), cfg.rig.motor_deg.to_vec());
    assert_eq!(donuts.len(), 4);
    for (k, d) in donuts.iter().enumerate() {
        assert_eq!(u32::from(d.frame.frame.frame_id), scan.donut_frames[k]);
        assert_eq!(d.frame.frame.ranges, truth[k]);
    }
    assert_eq!((stats.donuts_missed, stats.angle_mismatches), (0, 0));
    // The schedule expects donut 2 settled 0.6 s early: it takes a frame
    // while the motor still rings.
    let (donuts, _) = sync(
        &scan,
        &cfg,
        MotorMethod::Schedule,
        cfg.rig.motor_deg.to_vec(),
    );
    assert!(u32::from(donuts[2].frame.frame.frame_id) < scan.donut_frames[2]);
    assert_ne!(donuts[2].frame.frame.ranges, truth[2]);
}

#[test]
fn a_gyro_angle_off_the_schedule_is_warned_and_counted() {
    let mut rig = small_rig();
    rig.motor_deg.clear();
    for a in [0.0, 40.0, 80.0] {
        rig.motor_deg.push(a).unwrap();
    }
    let cfg = quick(FieldConfig::new(small_gallery(), rig));
    let scan = simulate(&cfg).unwrap();
    // The schedule claims 33.537° steps; the motor turned 40°.
    let claimed = vec![0.0, 33.537, 67.074];
    let (donuts, stats) = sync(&scan, &cfg, imu(), claimed.clone());
    assert_eq!(donuts.len(), 3);
    assert_eq!(stats.angle_mismatches, 2, "{stats:?}");
    // 40° − 33.537° = 6.463° for the motor's turn, plus what the gyro's
    // sampling of the start and stop adds; seeded, so exact to 1e-12°.
    assert!((stats.max_angle_error_deg - 6.463).abs() < 1.5, "{stats:?}");
    assert!(
        (stats.max_angle_error_deg - 7.248358845337577).abs() < 1e-12,
        "{stats:?}"
    );
    assert!(
        stats.warnings[0].contains("donut 1"),
        "{:?}",
        stats.warnings
    );
    assert_eq!(donuts[1].angle_deg, 33.537);
    assert_eq!(
        donuts.iter().map(|d| d.off_schedule).collect::<Vec<_>>(),
        [false, true, true]
    );
    assert_eq!(stats.scans_restarted, 0);
}

#[test]
fn mesh_with_motor_sync_on_a_simulated_scan_is_the_demo_mesh_byte_for_byte() {
    let dir = crate::common::scratch("field");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    let motor = crate::common::QUICK_MOTOR;
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let mut args = vec!["simulate", "--seed", "5"];
    args.extend(["--pcap", &pcap, "--metadata", &meta]);
    args.extend(motor);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("donuts at frames"), "{out}");
    let demo = p("demo.ply");
    let (code, _, err) = crate::common::oramg(&["demo", "--seed", "5", "-o", &demo]);
    assert_eq!(code, 0, "{err}");
    let demo_bytes = std::fs::read(&demo).unwrap();
    for method in ["imu", "schedule"] {
        let ply = p(&format!("{method}.ply"));
        let mut args = vec![
            "mesh",
            "--metadata",
            &meta,
            "--pcap",
            &pcap,
            "--motor",
            method,
            "--min-range-mm",
            "300",
            "-o",
            &ply,
            "--json",
        ];
        args.extend(motor);
        let (code, out, err) = crate::common::oramg(&args);
        assert_eq!(code, 0, "{out}{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["motor"]["donuts"], 6, "{out}");
        assert_eq!(v["motor"]["donuts_missed"], 0, "{out}");
        assert!(
            std::fs::read(&ply).unwrap() == demo_bytes,
            "--motor {method}: the mesh differs from the demo's"
        );
    }
    // Without synchronisation every complete frame is a donut: the frames
    // while turning are in the recording.
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--donuts",
        "6",
        "--min-range-mm",
        "300",
        "-o",
        &p("plain.ply"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read(p("plain.ply")).unwrap() != demo_bytes);
    // A motor controller cannot be asked about a recording.
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--motor",
        "external",
        "127.0.0.1:1",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("oramg live"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_field_recording_meshed_without_motor_says_how_to_choose_donuts() {
    let dir = crate::common::scratch("field-no-motor");
    let p = |n: &str| dir.join(n).display().to_string();
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    // Long dwells: more frames than a rig has donuts.
    let (code, out, err) = crate::common::oramg(&[
        "simulate",
        "--seed",
        "5",
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
        "--dwell-s",
        "1.5",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "-o",
        &p("x.ply"),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("more than a rig's 64 donuts"), "{err}");
    assert!(
        err.contains("--motor imu") && err.contains("--donuts N"),
        "{err}"
    );
    assert!(!std::path::Path::new(&p("x.ply")).exists());
}

/// A recording of two scans (4 donuts each, the motor returning to 0°
/// between them) received from the middle of the first one, as a
/// receiver started or restarted mid-scan sees it.
#[test]
fn a_stream_that_begins_in_the_middle_of_a_scan_starts_at_the_return_to_the_first_donut() {
    let mut rig = small_rig();
    rig.motor_deg.clear();
    let angles: Vec<f64> = rig_angles(4);
    for a in angles.iter().chain(&angles) {
        rig.motor_deg.push(*a).unwrap();
    }
    let cfg = quick(FieldConfig::new(small_gallery(), rig));
    let scan = simulate(&cfg).unwrap();
    assert_eq!(scan.donut_frames.len(), 8);
    let info = SensorInfo::from_json(&scan.metadata_json).unwrap();
    let format = info.packet_format().unwrap();
    // The first datagram after the first scan's donut 1.
    let start = scan
        .datagrams
        .iter()
        .position(|d| {
            oramg_core::packet::LidarPacket::new_checked(&d.payload, &format)
                .is_ok_and(|p| u32::from(p.column(0).frame_id()) > scan.donut_frames[1])
        })
        .unwrap();
    let schedule = oramg::motor::MotorSchedule::new(
        angles.clone(),
        cfg.speed_deg_s,
        cfg.settle_s,
        cfg.dwell_s,
        0.1,
    )
    .unwrap();
    let imu_port = oramg::motor::imu_port_of_metadata(&scan.metadata_json);
    let mut s = DonutStream::new(&info, imu_port, imu(), schedule)
        .unwrap()
        .with_scan_limit(1);
    let mut donuts = Vec::new();
    for d in &scan.datagrams[start..] {
        donuts.extend(s.push(d));
    }
    let (rest, _, stats) = s.finish();
    donuts.extend(rest);
    let frames = |scan_no: u32| -> Vec<u32> {
        donuts
            .iter()
            .filter(|d| d.scan == scan_no)
            .map(|d| u32::from(d.frame.frame.frame_id))
            .collect()
    };
    // A still frame of donut 1's rest, then the first scan's donuts 2 and
    // 3 were taken as donuts 0, 1 and 2; the return to 0° gave them up;
    // the second scan is whole, from its donut 0.
    assert_eq!(stats.scans_restarted, 1, "{stats:?}");
    let first = frames(0);
    assert_eq!(first[1..], scan.donut_frames[2..4], "{stats:?}");
    assert!(first[0] > scan.donut_frames[1] && first[0] < scan.donut_frames[2]);
    assert_eq!(frames(1), scan.donut_frames[4..8].to_vec(), "{stats:?}");
    let second: Vec<&Donut> = donuts.iter().filter(|d| d.scan == 1).collect();
    for (k, d) in second.iter().enumerate() {
        assert_eq!((d.index as usize, d.angle_deg), (k, angles[k]));
        assert!(!d.off_schedule, "{stats:?}");
    }
    assert_eq!(stats.angle_mismatches, 0, "{:?}", stats.warnings);
    assert!(
        stats.warnings.iter().any(|w| w.contains("given up")),
        "{:?}",
        stats.warnings
    );
}

/// `n` angles 33.537° apart.
fn rig_angles(n: u32) -> Vec<f64> {
    (0..n)
        .map(|k| f64::from(k) * oramg_core::rig::THESIS_MOTOR_STEP_DEG)
        .collect()
}

/// A 2048-column recording read with 1024-column metadata (packets of the
/// same size) is refused by `oramg mesh` with the cause named, instead of
/// half of every turn meshed as a whole one.
#[test]
fn a_recording_of_another_mode_is_refused_by_mesh_with_the_cause() {
    let dir = crate::common::scratch("field-wrong-mode");
    let p = |n: &str| dir.join(n).display().to_string();
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let (code, out, err) = crate::common::oramg(&[
        "simulate",
        "--columns",
        "2048",
        "--donuts",
        "2",
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    m["lidar_mode"] = "1024x10".into();
    m["data_format"]["columns_per_frame"] = 1024.into();
    let wrong = p("1024.json");
    std::fs::write(&wrong, m.to_string()).unwrap();
    let ply = p("scan.ply");
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--pcap",
        &pcap,
        "--metadata",
        &wrong,
        "--donuts",
        "2",
        "-o",
        &ply,
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("0 complete frame(s)"), "{err}");
    // Both modes named: the columns' measurement ids and encoder counts,
    // and their timing, say which.
    assert!(
        err.contains("the stream is 2048x10, not the metadata's 1024x10"),
        "{err}"
    );
    assert!(err.contains("their columns came 48.8 µs apart"), "{err}");
    assert!(err.contains("more than 1 in 64 of their columns"), "{err}");
    assert!(!dir.join("scan.ply").exists());
    // With its own metadata the same recording meshes.
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
        "--donuts",
        "2",
        "-o",
        &ply,
    ]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `simulate` takes the synthetic rig flags `sphere` takes: a real beam
/// table (OS1-16 fw 1.14, with its beam-origin offset) simulated, written
/// into the recording's metadata, and meshed back by `mesh --motor imu`.
#[test]
fn a_simulated_scan_of_a_real_beam_table_meshes_back() {
    let dir = crate::common::scratch("sim-elevations");
    let p = |f: &str| dir.join(f).display().to_string();
    let table =
        crate::common::ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json");
    let table = table.display().to_string();
    let motor = crate::common::QUICK_MOTOR;
    let (pcap, meta, ply) = (p("scan.pcap"), p("scan.json"), p("scan.ply"));
    let mut args = vec![
        "simulate",
        "--elevations",
        &table,
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
    ];
    args.extend(motor);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let written = SensorInfo::from_json(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    let source = SensorInfo::from_json(&std::fs::read_to_string(&table).unwrap()).unwrap();
    assert_eq!(written.elevation_deg, source.elevation_deg);
    assert_eq!(written.beam_origin_offset_mm, source.beam_origin_offset_mm);
    let mut args = vec![
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--motor",
        "imu",
        "--json",
        "-o",
        &ply,
    ];
    args.extend(motor);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(report["donuts"], 6, "{out}");
    assert!(report["vertices"].as_u64().unwrap() > 40_000, "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_streamed_recording_is_the_one_in_memory_made_frame_by_frame() {
    use oramg::sim::field::{simulate_into, write_pcap, FieldError, PcapSink};
    let mut cfg = quick(FieldConfig::new(small_gallery(), small_rig()));
    cfg.lost_packets = vec![(1, 3)];
    let scan = simulate(&cfg).unwrap();
    // The sink gets the same datagrams in the same order; the progress is
    // told each frame, and each frame's datagrams have reached the sink by
    // then (none is held back to the end).
    let mut got = Vec::new();
    let mut sunk_at_progress = Vec::new();
    let got_ref = std::cell::RefCell::new(&mut got);
    let summary = simulate_into(
        &cfg,
        &mut |d| {
            got_ref.borrow_mut().push(d);
            Ok(())
        },
        &mut |done, all| sunk_at_progress.push((done, all, got_ref.borrow().len())),
    )
    .unwrap();
    assert_eq!(got, scan.datagrams);
    assert_eq!(summary.frames, scan.frames);
    assert_eq!(summary.donut_frames, scan.donut_frames);
    assert_eq!(
        (summary.lidar_packets, summary.imu_packets),
        (scan.lidar_packets, scan.imu_packets)
    );
    let bytes: usize = got.iter().map(|d| d.payload.len()).sum();
    assert_eq!(summary.payload_bytes, bytes as u64);
    assert_eq!(sunk_at_progress.len(), scan.frames as usize);
    let per_frame = (cfg.rig.columns / 16) as usize;
    for (k, &(done, all, sunk)) in sunk_at_progress.iter().enumerate() {
        assert_eq!((done, all), (k as u32 + 1, scan.frames));
        // Every lidar packet of the frames done (one was lost) is out.
        assert!(sunk >= (k + 1) * per_frame - 1, "frame {k}: {sunk} sunk");
    }
    // Streamed into a pcap, the file is write_pcap's of the whole scan.
    let mut whole = Vec::new();
    write_pcap(&scan.datagrams, &mut whole).unwrap();
    let mut streamed = Vec::new();
    let mut sink = PcapSink::new(&mut streamed).unwrap();
    simulate_into(&cfg, &mut |d| sink.write(&d), &mut |_, _| {}).unwrap();
    sink.finish().unwrap();
    assert_eq!(streamed, whole);
    // A sink that fails ends the simulation with its error.
    let mut taken = 0;
    let err = simulate_into(
        &cfg,
        &mut |_| {
            taken += 1;
            if taken == 10 {
                Err(FieldError::Write("disk full".into()))
            } else {
                Ok(())
            }
        },
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("disk full"), "{err}");
    assert_eq!(taken, 10);
}
