//! The lidar profiles beyond LEGACY on real recordings
//! (tests/data/ouster): low bandwidth (RNG15_RFL8_NIR8), dual return
//! (RNG19_RFL8_SIG16_NIR16_DUAL, FUSA_RNG15_RFL8_NIR8_DUAL), the fw 3.x
//! packet CRC and an azimuth-windowed sensor, against what the Ouster SDK
//! reads from them (tests/data/sdk_profiles.json, made by
//! tests/data/make_sdk_profiles.py).

use std::collections::HashMap;

use crate::common::{oramg, ouster_data_dir, scratch};
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::{parse_udp, write_udp_pcap, Datagram};
use oramg::scan::{frames_from_datagrams, RangeFrame};
use oramg_core::frame::point_xyz;
use oramg_core::geometry::for_each_world_ray;
use oramg_core::packet::{LidarPacket, Profile};
use oramg_core::rig::Mounting;
use serde_json::Value;

fn info(file: &str) -> SensorInfo {
    let text = std::fs::read_to_string(ouster_data_dir().join(file)).unwrap();
    SensorInfo::from_json(&text).unwrap_or_else(|e| panic!("{file}: {e}"))
}

fn datagrams(file: &str) -> Vec<Datagram> {
    let bytes = std::fs::read(ouster_data_dir().join(file)).unwrap();
    parse_udp(&bytes).unwrap().0
}

fn sdk_cases() -> Vec<Value> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sdk_profiles.json"
    ))
    .unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    doc["cases"].as_array().unwrap().clone()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The XYZ budget against the SDK's double-precision values: 1e-7 of the
/// range plus 1 µm, in metres.
fn budget_m(range_mm: u32) -> f64 {
    1e-7 * f64::from(range_mm) / 1000.0 + 1e-6
}

/// Every frame, column count and sampled pixel (each return's range,
/// reflectivity, near-infrared, signal and XYZ) equals the SDK's on each
/// recording; XYZ within 1e-7 × range + 1 µm, both from the f64 ray model
/// and as the f32 points the mesh writes.
#[test]
fn every_profile_reads_as_the_ouster_sdk_reads_it() {
    let cases = sdk_cases();
    assert_eq!(cases.len(), 6);
    for case in &cases {
        let pcap = case["pcap"].as_str().unwrap();
        let meta = case["metadata"].as_str().unwrap();
        let name = format!("{pcap} + {meta}");
        let i = info(meta);
        assert_eq!(
            i.profile.name(),
            case["profile"].as_str().unwrap(),
            "{name}"
        );
        let window = numbers(&case["column_window"]);
        let whole = window == [0.0, f64::from(i.columns - 1)];
        assert_eq!(
            i.column_window
                .map(|w| [f64::from(w.first), f64::from(w.last)]),
            (!whole).then(|| [window[0], window[1]]),
            "{name}"
        );
        let d = datagrams(pcap);
        let (frames, stats) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
        let ids: Vec<f64> = frames.iter().map(|f| f64::from(f.frame_id)).collect();
        assert_eq!(ids, numbers(&case["frame_ids"]), "{name}");
        let received: Vec<f64> = frames
            .iter()
            .map(|f| f64::from(f.columns_received))
            .collect();
        assert_eq!(received, numbers(&case["columns_received"]), "{name}");
        let complete: Vec<bool> = frames.iter().map(RangeFrame::is_complete).collect();
        let sdk_complete: Vec<bool> = case["complete"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_bool().unwrap())
            .collect();
        assert_eq!(complete, sdk_complete, "{name}");
        assert_eq!(stats.assembler.packets_bad_crc, 0, "{name}");
        assert_eq!(stats.assembler.columns_bad_status, 0, "{name}");
        let frame = &frames[0];
        assert_eq!(frame.second.is_some(), i.profile.is_dual(), "{name}");

        // Each column of the frame, decoded where it lies in its packet.
        let format = i.packet_format().unwrap();
        let packets: Vec<&Datagram> = d
            .iter()
            .filter(|g| g.dst_port == i.udp_port_lidar && g.payload.len() == format.packet_bytes())
            .collect();
        let mut where_column = HashMap::new();
        for (k, g) in packets.iter().enumerate() {
            let v = LidarPacket::new_checked(&g.payload, &format).unwrap();
            for (c, col) in v.columns().enumerate() {
                if col.frame_id() == frame.frame_id && col.is_valid() {
                    where_column.insert(col.measurement_id(), (k, c));
                }
            }
        }

        // The sensor frame: no mounting, one donut at 0°, rays in f64.
        let rig = i
            .rig_mounted(&[0.0], Mounting::IDENTITY)
            .unwrap()
            .into_valid()
            .unwrap();
        let shape = rig.shape();
        // The OS-1-64-AH's beams (same_ports.2) do not straddle the spin
        // plane the thesis mounting needs: no mesh plan, so no f32 points;
        // its f64 rays are still checked.
        let plan = match oramg_cpu_ref::OwnedPlan::build(&rig) {
            Ok(plan) => Some(plan),
            Err(e) => {
                assert_eq!(meta, "same_ports.2.json", "{name}: {e}");
                None
            }
        };
        let view = plan.as_ref().map(|p| p.view());
        let mut rays = vec![([0.0; 3], [0.0; 3]); shape.points() as usize];
        for_each_world_ray(&rig, |id, dir, origin| rays[id as usize] = (dir, origin));
        let m = numbers(&case["lidar_to_sensor_transform"]);
        let to_sensor = |p: [f64; 3]| {
            [0, 1, 2].map(|r| {
                m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3] / 1000.0
            })
        };
        let samples = case["samples"].as_array().unwrap();
        assert!(samples.len() >= 100, "{name}: {} samples", samples.len());
        let (mut worst64, mut worst32) = (0.0f64, 0.0f64);
        for s in samples {
            let n = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{name}: {k}"));
            let (beam, column) = (n("beam") as u32, n("column") as u32);
            let id = shape.point_id(0, column, beam) as usize;
            let at = format!("{name} at ({column}, {beam})");
            let range = n("range_mm") as u32;
            assert_eq!(frame.ranges[id], range, "{at}: range");
            assert_eq!(f64::from(frame.reflectivity[id]), n("reflectivity"), "{at}");
            let (k, c) = where_column[&(column as u16)];
            let v = LidarPacket::new_checked(&packets[k].payload, &format).unwrap();
            let col = v.column(c);
            let pixel = format.channel_of_beam(beam);
            assert_eq!(
                col.ambient(pixel).map(f64::from),
                s["near_ir"].as_f64(),
                "{at}: near_ir"
            );
            match s.get("signal") {
                Some(sig) => assert_eq!(col.signal(pixel).map(f64::from), sig.as_f64(), "{at}"),
                None => assert_eq!(col.signal(pixel), None, "{at}"),
            }
            let mut check = |range: u32, expect: &Value| {
                if range == 0 {
                    return;
                }
                let (dir, origin) = rays[id];
                let p64 = [0, 1, 2].map(|a| f64::from(range) * dir[a] + origin[a]);
                let p64 = to_sensor(p64.map(|x| x / 1000.0));
                // The f32 point the plan gives the mesh.
                let p32 = view.as_ref().map(|v| {
                    to_sensor(point_xyz(range, v.direction[id], v.origin[id]).map(f64::from))
                });
                let expect = numbers(expect);
                for a in 0..3 {
                    let e64 = (p64[a] - expect[a]).abs();
                    assert!(e64 <= budget_m(range), "{at}: f64 XYZ off by {e64} m");
                    worst64 = worst64.max(e64 / budget_m(range));
                    if let Some(p32) = p32 {
                        let e32 = (p32[a] - expect[a]).abs();
                        assert!(e32 <= budget_m(range), "{at}: f32 XYZ off by {e32} m");
                        worst32 = worst32.max(e32 / budget_m(range));
                    }
                }
            };
            check(range, &s["xyz_m"]);
            if let Some(second) = &frame.second {
                let r2 = n("range2_mm") as u32;
                assert_eq!(second.ranges[id], r2, "{at}: second range");
                assert_eq!(
                    f64::from(second.reflectivity[id]),
                    n("reflectivity2"),
                    "{at}"
                );
                assert_eq!(col.second_range_mm(pixel), Some(r2), "{at}");
                check(r2, &s["xyz2_m"]);
            }
        }
        println!(
            "{name}: worst XYZ difference to the SDK, in units of 1e-7·range + 1 µm: \
             f64 model {worst64:.2e}, f32 output {worst32:.2e}"
        );
    }
}

/// crc_test (fw 3.2): every packet's CRC-64 is right and checked; a copy
/// with one byte flipped loses that packet, counted as a bad CRC. Firmware
/// 2.x fills a placeholder, which is not checked.
#[test]
fn the_packet_crc_is_checked_and_a_bad_one_drops_the_packet() {
    let i = info("crc_test.json");
    assert!(i.check_crc);
    let format = i.packet_format().unwrap();
    assert!(format.checks_crc());
    let good: Vec<Datagram> = datagrams("crc_test.pcap")
        .into_iter()
        .filter(|d| d.dst_port == i.udp_port_lidar)
        .collect();
    assert_eq!(good.len(), 34);
    for d in &good {
        let v = LidarPacket::new_checked(&d.payload, &format).unwrap();
        assert_eq!(v.carried_crc(), v.computed_crc());
        assert_eq!(v.init_id(), Some(11_394_290));
        assert_eq!(v.serial_number(), Some(122_247_000_785));
    }
    let (frames, s) = frames_from_datagrams(&i, &good, |_, _| {}).unwrap();
    assert_eq!(s.assembler.packets_bad_crc, 0);
    assert!(frames[0].is_complete());

    for (packet, byte) in [(3, 40), (3, 1000), (20, 8447), (20, 0)] {
        let mut d = good.clone();
        d[packet].payload[byte] ^= 0x10;
        let (frames, s) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
        assert_eq!(
            s.assembler.packets_bad_crc, 1,
            "packet {packet} byte {byte}"
        );
        assert_eq!(s.assembler.packets_rejected, 1);
        let frame = frames.iter().find(|f| f.frame_id == 254).unwrap();
        assert_eq!(
            frame.columns_received,
            512 - 16,
            "packet {packet} byte {byte}"
        );
        assert!(!frame.is_complete());
        assert_eq!(s.frames_complete, 0);
    }
    // The same damage read as pcap and meshed: `oramg mesh` reports it.
    let mut d = good.clone();
    d[3].payload[1000] ^= 0x10;
    let payloads: Vec<Vec<u8>> = d.iter().map(|d| d.payload.clone()).collect();
    let dir = scratch("profiles-crc");
    let bad = dir.join("crc_bad.pcap");
    std::fs::write(&bad, write_udp_pcap(&payloads, 7502, 9000)).unwrap();
    let (code, _, err) = oramg(&[
        "mesh",
        "--metadata",
        ouster_data_dir().join("crc_test.json").to_str().unwrap(),
        "--pcap",
        bad.to_str().unwrap(),
        "-o",
        dir.join("m.ply").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("0 complete frame(s)"), "{err}");
    assert!(
        err.contains("1 packet(s) refused: their CRC-64 does not match their bytes"),
        "{err}"
    );
    assert!(err.contains("their 16 column(s) are missing"), "{err}");
    // `probe` says it too, also where another frame is complete: a bad
    // CRC in frame 255 (the last two packets) leaves frame 254 whole.
    let mut d = good.clone();
    d[33].payload[500] ^= 0x01;
    let payloads: Vec<Vec<u8>> = d.iter().map(|d| d.payload.clone()).collect();
    let late = dir.join("crc_late.pcap");
    std::fs::write(&late, write_udp_pcap(&payloads, 7502, 9000)).unwrap();
    let (code, out, err) = oramg(&[
        "probe",
        "--metadata",
        ouster_data_dir().join("crc_test.json").to_str().unwrap(),
        "--pcap",
        late.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("1 of 2 frame(s) complete"), "{out}");
    assert!(out.contains("- 1 packet(s) refused: their CRC-64"), "{out}");
    // And `mesh`, which meshes frame 254: the packet refused for its CRC
    // is not counted as taken, and the rejection says why (issue 35).
    let (code, out, err) = oramg(&[
        "mesh",
        "--metadata",
        ouster_data_dir().join("crc_test.json").to_str().unwrap(),
        "--pcap",
        late.to_str().unwrap(),
        "-o",
        dir.join("late.ply").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("packets: 33 taken, 1 rejected (1 for their CRC-64, 0 for their length)"),
        "{out}"
    );
    assert!(
        out.contains("packets refused: 1 packet(s) refused: their CRC-64"),
        "{out}"
    );

    // Firmware 2.3 leaves 0xdeadbeef0000c0de where the CRC goes: not checked.
    let old = info("OS-0-128-U1_v2.3.0_1024x10.json");
    assert!(!old.check_crc);
    let f = old.packet_format().unwrap();
    let d = datagrams("OS-0-128-U1_v2.3.0_1024x10.pcap");
    let p = d
        .iter()
        .find(|d| d.payload.len() == f.packet_bytes())
        .unwrap();
    let v = LidarPacket::new_checked(&p.payload, &f).unwrap();
    assert_eq!(v.carried_crc(), Some(0xdead_beef_0000_c0de));
    assert_ne!(v.computed_crc(), v.carried_crc());
}

/// windowed_frame1: a 512-column sensor sending columns 1..=256; its one
/// frame is complete, and the 16 columns outside the window that came
/// (invalid, in the packets' edges) are counted as outside, not as losses.
#[test]
fn a_windowed_recording_gives_its_complete_frame() {
    let i = info("windowed_frame1_0.json");
    let w = i.column_window.unwrap();
    assert_eq!((w.first, w.last), (1, 256));
    assert_eq!(i.azimuth_window_mdeg, Some([180_000, 360_000]));
    assert_eq!(i.udp_port_lidar, 53750);
    let (frames, s) =
        frames_from_datagrams(&i, &datagrams("windowed_frame1.pcap"), |_, _| {}).unwrap();
    assert_eq!((s.frames, s.frames_complete), (1, 1));
    assert_eq!(frames[0].columns_received, 256);
    assert_eq!(frames[0].columns_expected, 256);
    assert_eq!(s.assembler.packets, 17);
    assert_eq!(s.assembler.columns_outside_window, 17 * 16 - 256);
    assert_eq!(s.assembler.columns_bad_status, 0);
    // Columns outside the window hold no return.
    let beams = i.beams() as usize;
    assert!(frames[0].ranges[..beams].iter().all(|&r| r == 0));
    assert!(frames[0].ranges[257 * beams..].iter().all(|&r| r == 0));
    // Without the window, the frame would never be complete.
    let mut whole = i.clone();
    whole.column_window = None;
    let (_, s) =
        frames_from_datagrams(&whole, &datagrams("windowed_frame1.pcap"), |_, _| {}).unwrap();
    assert_eq!(s.frames_complete, 0);
}

/// The fw 3.x metadata files parse, with the new profiles.
#[test]
fn fw3_metadata_parses() {
    let c = info("crc_test.json");
    assert_eq!(c.profile, Profile::Rng15Rfl8Nir8);
    assert_eq!((c.columns, c.pixels_per_column), (512, 128));
    assert!(c.column_window.is_none());
    let fusa = info("same_ports.1.json");
    assert_eq!(fusa.profile, Profile::FusaRng15Rfl8Nir8Dual);
    assert!(fusa.check_crc, "fw 3.1.0");
    // The FUSA header has no CRC: nothing to check in its packets.
    assert!(!fusa.packet_format().unwrap().checks_crc());
    let w = fusa.column_window.unwrap();
    assert_eq!((w.first, w.last), (912, 1022));
    let legacy = info("same_ports.2.json");
    assert_eq!(legacy.profile, Profile::Legacy);
    assert!(!legacy.check_crc);
    assert_eq!(
        info("OS-0-32-U1_v2.2.0_1024x10.json").profile,
        Profile::Rng19Rfl8Sig16Nir16Dual
    );
}

fn mesh_json(
    meta: &str,
    pcap: &str,
    extra: &[&str],
    ply: &std::path::Path,
) -> (i32, Value, String) {
    let data = ouster_data_dir();
    let mut args = vec![
        "mesh".to_string(),
        "--json".into(),
        "--metadata".into(),
        data.join(meta).to_str().unwrap().into(),
        "--pcap".into(),
        data.join(pcap).to_str().unwrap().into(),
        "-o".into(),
        ply.to_str().unwrap().into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, out, err) = oramg(&args);
    let v = serde_json::from_str(out.trim()).unwrap_or(Value::Null);
    (code, v, err)
}

/// `oramg mesh` meshes each new recording that holds a complete frame.
#[test]
fn oramg_mesh_meshes_the_new_profiles() {
    let dir = scratch("profiles-mesh");
    let ply = dir.join("m.ply");
    for (meta, pcap, beams, columns) in [
        (
            "OS-0-128-U1_v2.3.0_1024x10.json",
            "OS-0-128-U1_v2.3.0_1024x10.pcap",
            128.0,
            1024.0,
        ),
        (
            "OS-0-32-U1_v2.2.0_1024x10.json",
            "OS-0-32-U1_v2.2.0_1024x10.pcap",
            32.0,
            1024.0,
        ),
        ("crc_test.json", "crc_test.pcap", 128.0, 512.0),
        (
            "windowed_frame1_0.json",
            "windowed_frame1.pcap",
            128.0,
            512.0,
        ),
    ] {
        let (code, v, err) = mesh_json(meta, pcap, &[], &ply);
        assert_eq!(code, 0, "{pcap}: {err}");
        let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}"));
        assert_eq!((num("beams"), num("columns")), (beams, columns), "{pcap}");
        assert_eq!(num("frames_complete"), 1.0, "{pcap}");
        assert!(num("triangles_total") > 10_000.0, "{pcap}");
        assert_eq!(num("nonmanifold_edges"), 0.0, "{pcap}");
        assert_eq!(num("packets_bad_crc"), 0.0, "{pcap}");
        let mesh = oramg::io::ply::read_ply_bytes(&std::fs::read(&ply).unwrap()).unwrap();
        assert_eq!(mesh.vertices.len() as f64, num("vertices"), "{pcap}");
    }
    // same_ports holds one packet of each sensor: no complete frame.
    let (code, _, err) = mesh_json("same_ports.1.json", "same_ports.pcap", &[], &ply);
    assert_eq!(code, 1);
    assert!(err.contains("0 complete frame(s)"), "{err}");
}

/// `--return` on the dual-return recording: first (the default, the same
/// PLY as without the flag), second, strongest and both.
#[test]
fn mesh_return_choice_on_a_dual_return_recording() {
    let dir = scratch("profiles-return");
    let (meta, pcap) = (
        "OS-0-32-U1_v2.2.0_1024x10.json",
        "OS-0-32-U1_v2.2.0_1024x10.pcap",
    );
    let mut plys = HashMap::new();
    let mut vertices = HashMap::new();
    for choice in ["none", "first", "second", "strongest", "both"] {
        let ply = dir.join(format!("{choice}.ply"));
        let extra: Vec<&str> = if choice == "none" {
            vec![]
        } else {
            vec!["--return", choice]
        };
        let (code, v, err) = mesh_json(meta, pcap, &extra, &ply);
        assert_eq!(code, 0, "{choice}: {err}");
        vertices.insert(choice, v["vertices"].as_f64().unwrap());
        plys.insert(choice, std::fs::read(&ply).unwrap());
    }
    assert_eq!(plys["none"], plys["first"]);
    assert_ne!(plys["second"], plys["first"]);
    // The second return exists at fewer pixels than the first.
    assert!(vertices["second"] < vertices["first"]);
    assert!(vertices["second"] > 100.0);
    // Strongest takes a return wherever either has one.
    assert!(vertices["strongest"] >= vertices["first"]);
    // Both: the first return's mesh plus the second as a point set and a
    // per-vertex property.
    assert_eq!(vertices["both"], vertices["first"]);
    let both = &plys["both"];
    let header_end = both.windows(10).position(|w| w == b"end_header").unwrap();
    let header = String::from_utf8_lossy(&both[..header_end]);
    assert!(header.contains("property uint second_range_mm"), "{header}");
    let second_points = header
        .lines()
        .find_map(|l| l.strip_prefix("element second_return "))
        .map(|n| n.parse::<f64>().unwrap())
        .unwrap();
    assert_eq!(second_points, vertices["second"]);
    let mesh = oramg::io::ply::read_ply_bytes(both).unwrap();
    assert_eq!(mesh.vertices.len() as f64, vertices["first"]);
    // A single-return recording has no second return to choose.
    let (code, _, err) = mesh_json(
        "crc_test.json",
        "crc_test.pcap",
        &["--return", "second"],
        &dir.join("x.ply"),
    );
    assert_eq!(code, 1);
    assert!(err.contains("dual-return"), "{err}");
}

/// One packet of random bytes per profile, decoded by the Ouster SDK's
/// PacketFormat (tests/data/sdk_packets.json, made by
/// tests/data/make_sdk_packets.py): every header and pixel field this crate
/// reads equals the SDK's, bit for bit, on every profile, including those
/// no shared recording carries.
#[test]
fn every_layout_decodes_random_packets_as_the_sdk() {
    use oramg_core::packet::PacketFormat;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sdk_packets.json"
    ))
    .unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    let names: Vec<&str> = cases
        .iter()
        .map(|c| c["profile"].as_str().unwrap())
        .collect();
    assert_eq!(names, Profile::ALL.map(|p| p.name()));
    for case in cases {
        let profile = Profile::from_name(case["profile"].as_str().unwrap()).unwrap();
        let hex = case["bytes_hex"].as_str().unwrap();
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|k| u8::from_str_radix(&hex[k..k + 2], 16).unwrap())
            .collect();
        let format = PacketFormat::packed(profile, 16).unwrap();
        let v = LidarPacket::new_checked(&bytes, &format).unwrap();
        let u = |k: &str| case[k].as_u64().unwrap_or_else(|| panic!("{profile}: {k}"));
        // The FUSA header's frame_id has 32 bits; frames are told apart by
        // its low 16.
        assert_eq!(
            u64::from(v.column(0).frame_id()),
            u("frame_id") & 0xFFFF,
            "{profile}"
        );
        let ids = numbers(&case["measurement_id"]);
        let status = numbers(&case["status"]);
        for (c, col) in v.columns().enumerate() {
            assert_eq!(
                f64::from(col.measurement_id()),
                ids[c],
                "{profile} column {c}"
            );
            assert_eq!(f64::from(col.status()), status[c], "{profile} column {c}");
        }
        if profile != Profile::Legacy {
            assert_eq!(v.init_id().map(u64::from), Some(u("init_id")), "{profile}");
            assert_eq!(v.serial_number(), Some(u("serial_number")), "{profile}");
            // The FUSA header's footer carries no CRC (the SDK reads none).
            assert_eq!(v.carried_crc(), case["crc_carried"].as_u64(), "{profile}");
            if v.carried_crc().is_some() {
                assert_eq!(v.computed_crc(), Some(u("crc_computed")), "{profile}");
            } else {
                assert_eq!(v.computed_crc(), None, "{profile}");
            }
        }
        for px in case["pixels"].as_array().unwrap() {
            let n = |k: &str| px.get(k).and_then(Value::as_u64);
            let (p, c) = (n("pixel").unwrap() as usize, n("column").unwrap() as usize);
            let col = v.column(c);
            let at = format!("{profile} pixel {p} column {c}");
            assert_eq!(Some(u64::from(col.range_mm(p))), n("range"), "{at}");
            // Legacy included: the random bytes fill the whole u16 word at
            // +4, as firmware 1.x does, and the SDK decodes its low 8 bits.
            let refl = u64::from(col.reflectivity(p));
            assert_eq!(Some(refl), n("reflectivity"), "{at}");
            assert_eq!(col.ambient(p).map(u64::from), n("near_ir"), "{at}");
            assert_eq!(col.signal(p).map(u64::from), n("signal"), "{at}");
            assert_eq!(col.second_range_mm(p).map(u64::from), n("range2"), "{at}");
            assert_eq!(
                col.second_reflectivity(p).map(u64::from),
                n("reflectivity2"),
                "{at}"
            );
            assert_eq!(col.second_signal(p).map(u64::from), n("signal2"), "{at}");
        }
    }
}

/// The thermal and shot-limiting status of the fw 2.x/3.x packet header:
/// a recording whose packets say shot limiting (and, in half of them, an
/// imminent thermal shutdown) is meshed with a warning that says so and
/// the counts in the JSON; the unmodified recording gives none.
#[test]
fn shot_limiting_and_thermal_shutdown_in_the_packet_header_are_reported() {
    let (meta, pcap) = (
        "OS-0-32-U1_v2.2.0_1024x10.json",
        "OS-0-32-U1_v2.2.0_1024x10.pcap",
    );
    let i = info(meta);
    let dir = scratch("profiles-status");
    let ply = dir.join("m.ply");
    let (code, v, err) = mesh_json(meta, pcap, &[], &ply);
    assert_eq!(code, 0, "{err}");
    assert_eq!(v["packets_shot_limiting"], 0, "{v}");
    assert!(!err.contains("overheating"), "{err}");
    let mut payloads: Vec<Vec<u8>> = datagrams(pcap)
        .into_iter()
        .filter(|d| d.dst_port == i.udp_port_lidar)
        .map(|d| d.payload)
        .collect();
    let format = i.packet_format().unwrap();
    let lidar = payloads.len();
    for (k, p) in payloads.iter_mut().enumerate() {
        p[17] = 7; // countdown_shot_limiting
                   // shot_limiting 3 in the low nibble, as the Ouster SDK 1.0.1 reads
                   // it (REDUCTION_10_20); the high nibble is reserved and ignored.
        p[19] = 0xA3;
        if k % 2 == 0 {
            p[16] = 12; // countdown_thermal_shutdown
            p[18] = 0x01; // thermal_shutdown (the low nibble)
        }
        let s = LidarPacket::new_checked(p, &format)
            .unwrap()
            .sensor_status()
            .unwrap();
        assert_eq!((s.shot_limiting, s.countdown_shot_limiting), (3, 7));
    }
    // The reserved high nibble alone is normal operation.
    let mut reserved = payloads[0].clone();
    reserved[19] = 0x30;
    let s = LidarPacket::new_checked(&reserved, &format)
        .unwrap()
        .sensor_status()
        .unwrap();
    assert_eq!(s.shot_limiting, 0);
    let hot = dir.join("hot.pcap");
    std::fs::write(&hot, write_udp_pcap(&payloads, i.udp_port_lidar, 9000)).unwrap();
    let (code, v, err) = mesh_json(meta, hot.to_str().unwrap(), &[], &ply);
    assert_eq!(code, 0, "{err}");
    assert_eq!(v["packets_shot_limiting"], lidar as u64, "{v}");
    assert_eq!(
        v["packets_thermal_shutdown"],
        lidar.div_ceil(2) as u64,
        "{v}"
    );
    assert!(err.contains("the sensor is overheating"), "{err}");
    assert!(err.contains("thermal shutdown is imminent"), "{err}");
    assert!(err.contains("limits its shots (status 3"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `probe` without metadata cannot tell a FUSA header from a standard one
/// of the same size: it gives both readings (ids and frames), and the FUSA one is the
/// metadata's sensor (same_ports: a FUSA packet of serial 122247000785,
/// init_id 390073, which the standard header reads as nonsense).
#[test]
fn probe_without_metadata_reads_a_fusa_sized_packet_both_ways() {
    let pcap = ouster_data_dir().join("same_ports.pcap");
    let (code, out, err) = oramg(&["probe", "--pcap", pcap.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("(FUSA header), serial 122247000785 init_id 390073: 1 packet(s)"),
        "{out}"
    );
    assert!(out.contains("(read with the standard header)"), "{out}");
    // The frame list both ways too (issue 35: it gave the standard reading
    // only): 1542 is the frame_id the Ouster SDK 1.0.1 reads from this
    // packet with its FUSA metadata (same_ports.1.json).
    assert!(
        out.contains("or, read with the FUSA header, 1 frame(s) (frame_id: columns) 1542: 16"),
        "{out}"
    );
    // A size no FUSA packet has (legacy) gets one reading only: the
    // FUSA-sized packet's two lines (ids, frames) are all.
    assert_eq!(out.matches("FUSA header").count(), 2, "{out}");
}

/// `probe` is an inventory and exits 0 for a recording and metadata that
/// do not belong together (issue 35: decide, and document); `--check`
/// exits 1 for them, after the report, and 0 for a pair that does.
#[test]
fn probe_check_fails_for_metadata_that_makes_no_complete_frame() {
    let data = ouster_data_dir();
    let pcap = data.join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let s = |f: &str| data.join(f).display().to_string();
    let (pcap, right, wrong) = (
        pcap.display().to_string(),
        s("OS-1-32-G_v2.1.1_1024x10.json"),
        s("OS-0-128-U1_v2.3.0_1024x10.json"),
    );
    let (code, out, _) = oramg(&["probe", "--pcap", &pcap, "--metadata", &wrong]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("0 of"), "{out}");
    let (code, out, err) = oramg(&["probe", "--pcap", &pcap, "--metadata", &wrong, "--check"]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains("metadata: port"),
        "the report comes first: {out}"
    );
    assert!(
        err.contains("--check:") && err.contains("no complete frame"),
        "{err}"
    );
    let (code, _, err) = oramg(&["probe", "--pcap", &pcap, "--metadata", &right, "--check"]);
    assert_eq!(code, 0, "{err}");
    // --check needs metadata to check.
    let (code, _, _) = oramg(&["probe", "--pcap", &pcap, "--check"]);
    assert_eq!(code, 2);
}
