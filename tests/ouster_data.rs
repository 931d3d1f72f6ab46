//! Real Ouster recordings and metadata (tests/data/ouster): metadata in
//! both forms, packet assembly into complete frames, corrupted copies made
//! here, and `oramg mesh` end to end.

use crate::common::{oramg, ouster_data_dir, scratch};
use oramg::io::metadata::{SensorInfo, SHARED_RECORDINGS};
use oramg::io::pcap::{parse_udp, write_udp_pcap, Datagram};
use oramg::scan::frames_from_datagrams;
use oramg_core::packet::Profile;
use serde_json::Value;

fn info(file: &str) -> SensorInfo {
    let text = std::fs::read_to_string(ouster_data_dir().join(file)).unwrap();
    SensorInfo::from_json(&text).unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn datagrams(file: &str) -> Vec<Datagram> {
    let bytes = std::fs::read(ouster_data_dir().join(file)).unwrap();
    parse_udp(&bytes).unwrap().0
}

#[test]
fn every_metadata_file_parses() {
    // (file, beams, columns, Hz, pixels, channel offset, stride, shift of beam 0, 4, origin mm, port, profile)
    let cases = [
        (
            "1_12_os1-991937000062-16A0_legacy.json",
            16,
            1024,
            10,
            64,
            3,
            4,
            0,
            0,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "1_13_os1-991937000062-16A0_legacy.json",
            16,
            1024,
            10,
            64,
            3,
            4,
            0,
            0,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "1_14_beta_os1-991937000062-16A0_legacy.json",
            16,
            1024,
            10,
            16,
            0,
            1,
            0,
            0,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "2_1_2_os1-991913000010-64.json",
            64,
            1024,
            10,
            64,
            0,
            1,
            19,
            19,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "2_1_2_os1-991913000010-64_legacy.json",
            64,
            1024,
            10,
            64,
            0,
            1,
            19,
            19,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "OS-1-32-G_v2.1.1_1024x10.json",
            32,
            1024,
            10,
            32,
            0,
            1,
            0,
            8,
            15.806,
            7502,
            Profile::Legacy,
        ),
        (
            "OS-1-64_sensor_config_reduced.json",
            64,
            1024,
            10,
            64,
            0,
            1,
            18,
            18,
            12.163,
            7502,
            Profile::Legacy,
        ),
        (
            "OS-2-32-U0_v2.0.0_1024x10.json",
            32,
            1024,
            20,
            32,
            0,
            1,
            0,
            0,
            13.762,
            7502,
            Profile::Legacy,
        ),
        (
            "meta.json",
            16,
            1024,
            10,
            16,
            0,
            1,
            3,
            3,
            12.163,
            34843,
            Profile::Rng19Rfl8Sig16Nir16,
        ),
        (
            "meta1.json",
            16,
            1024,
            10,
            16,
            0,
            1,
            3,
            3,
            12.163,
            7502,
            Profile::Rng19Rfl8Sig16Nir16,
        ),
    ];
    for (file, beams, columns, hz, pixels, offset, stride, s0, s4, origin, port, profile) in cases {
        let i = info(file);
        assert_eq!(i.beams(), beams, "{file}");
        assert_eq!(i.columns, columns, "{file}");
        assert_eq!(i.frequency_hz, hz, "{file}");
        assert_eq!(i.pixels_per_column, pixels, "{file}");
        assert_eq!(
            (i.channel_offset, i.channel_stride),
            (offset, stride),
            "{file}"
        );
        assert_eq!(i.pixel_shift_by_row[0], s0, "{file}");
        assert_eq!(i.pixel_shift_by_row[4], s4, "{file}");
        assert!((i.beam_origin_offset_mm - origin).abs() < 1e-9, "{file}");
        assert_eq!(i.udp_port_lidar, port, "{file}");
        assert_eq!(i.profile, profile, "{file}");
        // One packet format from the metadata: profile, pixels, channel map.
        let format = i.packet_format().unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(format.profile(), profile, "{file}");
        assert_eq!(format.pixels_per_column(), pixels, "{file}");
        assert_eq!(
            format.channels(),
            oramg_core::packet::ChannelMap {
                beams,
                offset,
                stride
            },
            "{file}"
        );
        // Every table makes a valid rig.
        i.rig(&[0.0, 33.537])
            .and_then(|r| r.into_valid())
            .unwrap_or_else(|e| panic!("{file}: {e}"));
    }
    // The old 64-entry OS1-16 tables pick the unit's 16 real beams: the same
    // angles the fw 1.14 metadata lists.
    let old = info("1_12_os1-991937000062-16A0_legacy.json");
    let new = info("1_14_beta_os1-991937000062-16A0_legacy.json");
    assert_eq!(old.elevation_deg, new.elevation_deg);
    assert_eq!(
        info("1_13_os1-991937000062-16A0_legacy.json").elevation_deg,
        new.elevation_deg
    );
    // Both forms of the same OS1-64 agree.
    let nested = info("2_1_2_os1-991913000010-64.json");
    let flat = info("2_1_2_os1-991913000010-64_legacy.json");
    assert_eq!(nested.elevation_deg, flat.elevation_deg);
    assert_eq!(nested.azimuth_deg, flat.azimuth_deg);
    assert_eq!(nested.pixel_shift_by_row, flat.pixel_shift_by_row);
}

#[test]
fn both_forms_of_one_sensor_give_one_rig() {
    // The same OS1-64 in the nested and the legacy flat form: one sensor
    // description, one rig, whichever command reads it.
    let nested = info("2_1_2_os1-991913000010-64.json");
    let flat = info("2_1_2_os1-991913000010-64_legacy.json");
    assert_eq!(nested, flat);
    let motor = [0.0, 33.537, 67.074];
    let rig = nested.rig(&motor).unwrap();
    assert_eq!(rig, flat.rig(&motor).unwrap());
    // `sphere --elevations` reads them through the same reader.
    for file in [
        "2_1_2_os1-991913000010-64.json",
        "2_1_2_os1-991913000010-64_legacy.json",
    ] {
        let text = std::fs::read_to_string(ouster_data_dir().join(file)).unwrap();
        let table = oramg::io::metadata::BeamTable::from_json(&text).unwrap();
        assert_eq!(table.rig(1024, &motor).unwrap(), rig, "{file}");
    }
    // The destaggering is the metadata's pixel_shift_by_row, not one derived
    // from the azimuth offsets (the second reader's, before).
    assert_eq!(rig.column_shift[..4], [19, 13, 6, 0]);
    assert!((rig.beam_origin_offset_mm - 12.163).abs() < 1e-12);
}

#[test]
fn bad_metadata_is_explained() {
    use oramg::io::metadata::MetadataError;
    let bad = |text: &str| SensorInfo::from_json(text).unwrap_err();
    assert!(matches!(bad("{"), MetadataError::Json { .. }));
    assert!(matches!(
        bad("{}"),
        MetadataError::Missing("beam_altitude_angles")
    ));
    assert!(matches!(
        bad(r#"{"beam_altitude_angles": [1, 0], "lidar_mode": "1024x10"}"#),
        MetadataError::Missing("beam_azimuth_angles")
    ));
    let e = bad(
        r#"{"beam_altitude_angles": [1, 0], "beam_azimuth_angles": [0], "lidar_mode": "1024x10"}"#,
    );
    assert!(e.to_string().contains("1 entries but 2"), "{e}");
    let e =
        bad(r#"{"beam_altitude_angles": [1], "beam_azimuth_angles": [0], "lidar_mode": "fast"}"#);
    assert!(e.to_string().contains("not COLUMNSxHZ"), "{e}");
    let e = bad(
        r#"{"beam_altitude_angles": [1, 0, -1], "beam_azimuth_angles": [0, 0, 0], "lidar_mode": "1024x10"}"#,
    );
    assert!(e.to_string().contains("pixels_per_column"), "{e}");
    let e = bad(
        r#"{"beam_altitude_angles": [1], "beam_azimuth_angles": [0], "lidar_mode": "1024x10", "data_format": {"columns_per_frame": 2048}}"#,
    );
    assert!(e.to_string().contains("disagrees"), "{e}");
}

#[test]
fn recordings_assemble_into_complete_frames() {
    for (pcap, meta) in SHARED_RECORDINGS {
        let i = info(meta);
        let d = datagrams(pcap);
        let (frames, stats) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
        assert_eq!(frames.len(), 1, "{pcap}");
        assert_eq!(stats.frames_complete, 1, "{pcap}");
        assert_eq!(stats.assembler.packets, 64, "{pcap}");
        assert_eq!(stats.assembler.columns_placed, 1024, "{pcap}");
        assert_eq!(stats.assembler.packets_rejected, 0, "{pcap}");
        assert_eq!(stats.assembler.columns_bad_status, 0, "{pcap}");
        assert_eq!(stats.assembler.columns_encoder_mismatch, 0, "{pcap}");
        let f = &frames[0];
        assert_eq!(f.columns_received, 1024);
        let returns = f.ranges.iter().filter(|&&r| r != 0).count();
        assert!(returns > f.ranges.len() / 5, "{pcap}: {returns} returns");
        assert!(f.ranges.iter().all(|&r| r <= 0xFFFFF));
    }
    // The OS1-64 recording also carries 11 IMU packets on port 7503.
    let i = info("OS-1-64_sensor_config_reduced.json");
    let (_, stats) =
        frames_from_datagrams(&i, &datagrams("OS-1-64_1024x10_fw20.pcap"), |_, _| {}).unwrap();
    assert_eq!(stats.datagrams_other_port, 11);
}

/// The RNG19_RFL8_SIG16_NIR16 metadata (no recording ships with it) reads
/// packets of that profile: a frame synthesised here assembles completely.
#[test]
fn rng19_profile_frames_assemble() {
    let i = info("meta1.json");
    assert_eq!(i.profile, Profile::Rng19Rfl8Sig16Nir16);
    let format = i.packet_format().unwrap();
    assert_eq!(format.profile(), Profile::Rng19Rfl8Sig16Nir16);
    let mut datagrams = Vec::new();
    for first in (0..1024u16).step_by(16) {
        let mut b = vec![0u8; format.packet_bytes()];
        b[2..4].copy_from_slice(&9u16.to_le_bytes());
        for c in 0..16u16 {
            let at = format.column_offset(usize::from(c));
            assert_eq!(at, 32 + usize::from(c) * (12 + 12 * 16));
            b[at + 8..at + 10].copy_from_slice(&(first + c).to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&1u16.to_le_bytes());
            for p in 0..16 {
                let px = at + 12 + 12 * p;
                b[px..px + 4].copy_from_slice(&(5000 + u32::from(first + c)).to_le_bytes());
            }
        }
        datagrams.push(Datagram {
            timestamp_ns: 0,
            src_port: 7502,
            dst_port: i.udp_port_lidar,
            payload: b,
        });
    }
    let (frames, stats) = frames_from_datagrams(&i, &datagrams, |_, _| {}).unwrap();
    assert_eq!(stats.frames_complete, 1);
    // Their headers carry no sensor ids: taken, and counted.
    assert_eq!(stats.packets_without_ids, 64);
    assert_eq!(frames[0].frame_id, 9);
    assert_eq!(frames[0].ranges[700 * 16 + 3], 5700);
}

#[test]
fn corrupted_copies_are_counted_not_fatal() {
    let i = info("OS-1-32-G_v2.1.1_1024x10.json");
    let good: Vec<Datagram> = datagrams("OS-1-32-G_v2.1.1_1024x10.pcap")
        .into_iter()
        .filter(|d| d.dst_port == 7502)
        .collect();
    let (clean, _) = frames_from_datagrams(&i, &good, |_, _| {}).unwrap();

    // Truncated packet: not taken (not this format's length), its 16
    // columns missing.
    let mut d = good.clone();
    d[5].payload.truncate(1000);
    let (frames, s) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
    assert_eq!(s.datagrams_wrong_size, 1);
    assert_eq!(s.sizes_on_lidar_port.get(&1000), Some(&1));
    assert_eq!(frames[0].columns_received, 1024 - 16);

    // Bit-flipped status of one column: that column is dropped and stays empty.
    let mut d = good.clone();
    let status_at = 16 + 12 * 32; // first column block's status word
    d[7].payload[status_at] ^= 0x01;
    let (frames, s) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
    assert_eq!(s.assembler.columns_bad_status, 1);
    assert_eq!(frames[0].columns_received, 1023);
    let m = 7 * 16; // measurement id of that column
    assert!(frames[0].ranges[m * 32..(m + 1) * 32]
        .iter()
        .all(|&r| r == 0));

    // Shuffled order: the same image, out-of-order columns counted.
    let mut d = good.clone();
    d.reverse();
    let (frames, s) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
    assert_eq!(frames[0].ranges, clean[0].ranges);
    assert!(s.assembler.columns_out_of_order > 0);

    // Duplicated packets are dropped column by column.
    let mut d = good.clone();
    d.insert(10, good[3].clone());
    let (frames, s) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
    assert_eq!(s.assembler.columns_duplicate, 16);
    assert_eq!(frames[0].ranges, clean[0].ranges);

    // Re-fragmented at a 1500-byte MTU, the recording reads the same.
    let payloads: Vec<Vec<u8>> = good.iter().map(|d| d.payload.clone()).collect();
    let pcap = write_udp_pcap(&payloads, 7502, 1500);
    let (again, pstats) = parse_udp(&pcap).unwrap();
    assert_eq!(pstats.reassembled, 64);
    let (frames, _) = frames_from_datagrams(&i, &again, |_, _| {}).unwrap();
    assert_eq!(frames[0].ranges, clean[0].ranges);
}

#[test]
fn oramg_mesh_meshes_each_recording() {
    let data = ouster_data_dir();
    let dir = scratch("mesh");
    for ((pcap, meta), beams) in SHARED_RECORDINGS.into_iter().zip([64.0, 32.0, 32.0]) {
        let ply = dir.join("m.ply");
        let (code, out, err) = oramg(&[
            "mesh",
            "--json",
            "--vertex-ids",
            "--metadata",
            data.join(meta).to_str().unwrap(),
            "--pcap",
            data.join(pcap).to_str().unwrap(),
            "-o",
            ply.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{pcap}: {err}");
        let v: Value = serde_json::from_str(out.trim()).unwrap();
        let num = |k: &str| {
            v.get(k)
                .and_then(Value::as_f64)
                .unwrap_or_else(|| panic!("{k}"))
        };
        assert_eq!(num("beams"), beams);
        assert_eq!(num("frames_complete"), 1.0);
        assert!(num("triangles_total") > 10_000.0, "{pcap}");
        assert_eq!(num("nonmanifold_edges"), 0.0, "{pcap}");
        assert_eq!(num("orientation_conflicts"), 0.0, "{pcap}");
        assert_eq!(
            num("points_kept"),
            num("vertices") + num("points_missing") + num("points_out_of_range")
        );
        let header = std::fs::read(&ply).unwrap();
        let text = String::from_utf8_lossy(&header[..600]);
        assert!(text.contains("property ushort reflectivity"));
        assert!(text.contains("property uchar donut"));
        let mesh = oramg::io::ply::read_ply_bytes(&header).unwrap();
        assert_eq!(mesh.vertices.len() as f64, num("vertices"));
    }
    // Asking for more donuts than the recording has is a clear error.
    let (code, _, err) = oramg(&[
        "mesh",
        "--metadata",
        data.join("OS-1-32-G_v2.1.1_1024x10.json").to_str().unwrap(),
        "--pcap",
        data.join("OS-1-32-G_v2.1.1_1024x10.pcap").to_str().unwrap(),
        "--donuts",
        "6",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("1 complete frame(s)"), "{err}");
    let (code, _, err) = oramg(&["mesh", "--pcap", "x.pcap"]);
    assert_eq!(code, 2);
    assert!(err.contains("--metadata"), "{err}");
}

/// The numbers of a JSON array.
fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// Our XYZ against the Ouster SDK's on 200 sampled pixels of each real
/// recording (expected values in tests/data/sdk_xyz.json, made by
/// tests/data/make_sdk_xyz.py): every point within 1e-4 m.
#[test]
fn xyz_matches_the_ouster_sdk() {
    use oramg_core::frame::point_xyz;
    use oramg_core::rig::Mounting;

    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sdk_xyz.json"
    ))
    .unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    let cases = doc.get("cases").and_then(Value::as_array).unwrap();
    assert_eq!(cases.len(), 3);
    for case in cases {
        let s = |k: &str| match case.get(k) {
            Some(Value::String(s)) => s.clone(),
            _ => panic!("{k}"),
        };
        let i = info(&s("metadata"));
        let (frames, _) = frames_from_datagrams(&i, &datagrams(&s("pcap")), |_, _| {}).unwrap();
        // Lidar frame: no mounting, one donut at 0°.
        let rig = i
            .rig_mounted(&[0.0], Mounting::IDENTITY)
            .unwrap()
            .into_valid()
            .unwrap();
        let plan = oramg_cpu_ref::OwnedPlan::build(&rig).unwrap();
        let view = plan.view();
        let shape = plan.header().shape();
        let m = numbers(&case["lidar_to_sensor_transform"]);
        let samples = case.get("samples").and_then(Value::as_array).unwrap();
        assert_eq!(samples.len(), 200);
        let mut worst = 0.0f64;
        for sample in samples {
            let n = |k: &str| sample.get(k).and_then(Value::as_f64).unwrap();
            let (beam, column, range) =
                (n("beam") as u32, n("column") as u32, n("range_mm") as u32);
            let id = shape.point_id(0, column, beam) as usize;
            // The assembler put the same range at the same pixel.
            assert_eq!(
                frames[0].ranges[id],
                range,
                "{}: range at ({column}, {beam})",
                s("pcap")
            );
            let p = point_xyz(range, view.direction[id], view.origin[id]).map(f64::from);
            let sensor = [0, 1, 2].map(|r| {
                m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3] / 1000.0
            });
            let expect = numbers(&sample["xyz_m"]);
            for a in 0..3 {
                worst = worst.max((sensor[a] - expect[a]).abs());
            }
        }
        assert!(
            worst < 1e-4,
            "{}: worst XYZ difference {worst} m",
            s("pcap")
        );
        println!(
            "{}: worst XYZ difference to the SDK {worst:.2e} m",
            s("pcap")
        );
    }
}

#[test]
fn every_shared_metadata_file_fits_the_typed_models() {
    // The models read every field they name strictly; none of the real
    // files may trip them, and every file's profile is one the packet
    // reader takes.
    use oramg::io::metadata::Metadata;
    let mut files = 0;
    for entry in std::fs::read_dir(ouster_data_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        files += 1;
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let form = Metadata::from_json(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let nested = name.starts_with("2_1_2_os1-991913000010-64.json")
            || ["meta", "crc_test", "same_ports", "windowed"]
                .iter()
                .any(|p| name.starts_with(p));
        assert_eq!(matches!(form, Metadata::Nested(_)), nested, "{name}");
        // Every profile of the shared files is read (none is refused).
        SensorInfo::from_metadata(form).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    assert!(files >= 16, "{files} metadata files");
}

#[test]
fn both_commands_refuse_the_same_invalid_metadata() {
    // One reader: `sphere --elevations` and `mesh --metadata` reject a
    // leading-zero number and a duplicate key alike, saying where.
    let data = ouster_data_dir();
    let good = std::fs::read_to_string(data.join("OS-1-32-G_v2.1.1_1024x10.json")).unwrap();
    let dir = scratch("bad-metadata");
    let pcap = data.join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let first = good.find("beam_altitude_angles").unwrap();
    let leading_zero = {
        let at = first + good[first..].find('[').unwrap() + 1;
        format!("{}-0{}", &good[..at], good[at..].trim_start_matches('-'))
    };
    let duplicate = good.replacen('{', r#"{"lidar_mode": "2048x10", "#, 1);
    for (name, text, says) in [
        ("zero.json", leading_zero, "invalid number"),
        ("twice.json", duplicate, "duplicate key 'lidar_mode'"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let p = path.to_str().unwrap();
        let out = dir.join("out.ply");
        let o = out.to_str().unwrap();
        for args in [
            vec!["sphere", "--elevations", p, "-o", o],
            vec![
                "mesh",
                "--metadata",
                p,
                "--pcap",
                pcap.to_str().unwrap(),
                "-o",
                o,
            ],
        ] {
            let (code, _, err) = oramg(&args);
            assert_eq!(code, 1, "{args:?}: {err}");
            assert!(
                err.contains("not valid JSON") && err.contains(says),
                "{args:?}: {err}"
            );
        }
    }
}

/// The OS-0-128 recording's inward faces (issue 35: 25, unchanged since
/// an earlier round — folds, or real surfaces seen from behind?): each
/// is a coarse cell of the lowest beams (120–127, looking 40° and more
/// down) on surfaces 0.45–0.75 m away met at grazing incidence (the
/// normal within 0.6° of square to the line of sight). Seen from the
/// motor axis they face away; seen from their beams' own origins —
/// 27.7 mm off the axis on an OS0 — every one faces the sensor. So they
/// are neither folds nor surfaces seen from behind: the beam-origin
/// offset's parallax on near, grazing surfaces, which the stats judge
/// from the axis.
#[test]
fn the_os0_inward_faces_face_their_beams_origins() {
    use oramg::pipeline::run_rig;
    let i = info("OS-0-128-U1_v2.3.0_1024x10.json");
    let (frames, _) =
        frames_from_datagrams(&i, &datagrams("OS-0-128-U1_v2.3.0_1024x10.pcap"), |_, _| {})
            .unwrap();
    let frame = frames.iter().find(|f| f.is_complete()).unwrap();
    let rig = i.rig(&[0.0]).unwrap().into_valid().unwrap();
    let run = run_rig(&rig, &frame.ranges).unwrap();
    let origin = run.plan.view().origin;
    let mut point_of = vec![u32::MAX; run.executor.vertices().len()];
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if let Some(slot) = point_of.get_mut(v as usize) {
            *slot = p as u32;
        }
    }
    let v = run.executor.vertices();
    let at = |k: u32| v[k as usize].map(f64::from);
    let (mut from_axis, mut from_origins, mut coarse) = (0, 0, 0);
    let coarse_count = run.counts.triangles_coarse as usize;
    for (n, t) in run.executor.triangles_out().iter().enumerate() {
        let [a, b, c] = t.map(at);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let normal = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let centroid = [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0);
        let facing = |eye: [f64; 3]| {
            (0..3)
                .map(|k| normal[k] * (centroid[k] - eye[k]))
                .sum::<f64>()
                > 0.0
        };
        if facing([0.0; 3]) {
            continue;
        }
        from_axis += 1;
        coarse += usize::from(n < coarse_count);
        let eye = [0, 1, 2].map(|k| {
            t.iter()
                .map(|&vx| f64::from(origin[point_of[vx as usize] as usize][k]))
                .sum::<f64>()
                / 3.0
        });
        from_origins += usize::from(!facing(eye));
    }
    assert_eq!(from_axis, 25, "the count the mesh stats give");
    assert_eq!(coarse, 25, "all in the coarse mesh");
    assert_eq!(from_origins, 0, "each faces its beams' origins");
}
