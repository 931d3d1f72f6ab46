//! Streams that do not fit their metadata, in every profile: packets made
//! here for each of the 13 lidar profiles as a sensor in one mode sends
//! them (measurement ids, column timestamps, encoder counts where the
//! profile has them, CRC where it carries one), read with metadata of
//! another mode. Every such stream must be refused with a message naming
//! both modes, and the same packets read with their own mode must give
//! complete frames. Also the Ouster SDK's way of writing packets (the
//! frame_id in the first column only, status 0x1).

use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::Datagram;
use oramg::scan::{frames_from_datagrams, ScanStats};
use oramg_core::packet::{crc64, FieldPlace, PacketFormat, Profile};

use crate::common::ouster_data_dir;

/// Writes `v`'s low `len` bytes little-endian at `at`.
fn put(bytes: &mut [u8], at: usize, len: usize, v: u64) {
    for (k, b) in bytes[at..at + len].iter_mut().enumerate() {
        *b = (v >> (8 * k)) as u8;
    }
}

/// Writes a column-level field of column `i`.
fn put_place(p: &mut [u8], format: &PacketFormat, i: usize, place: FieldPlace, v: u64) {
    match place {
        FieldPlace::PacketHeader(r) => put(p, r.offset, r.len, v),
        FieldPlace::ColumnHeader(r) => put(p, format.column_offset(i) + r.offset, r.len, v),
        FieldPlace::ColumnFooter(r) => put(
            p,
            format.column_offset(i) + format.column_footer_offset() + r.offset,
            r.len,
            v,
        ),
    }
}

/// How the packets are written.
#[derive(Clone, Copy, PartialEq)]
enum Writer {
    /// As a sensor sends them.
    Sensor,
    /// As the Ouster SDK's `pcap.record` writes its own frames: the
    /// frame_id in the first column only (where columns carry it), every
    /// status 0x1, encoder counts 0.
    Sdk,
}

/// `frames` frames of a `columns`×`hz` sensor streaming `format`'s packets
/// on `port`: columns `1e9 / (hz · columns)` ns apart, a return of
/// 2000 + m mm in every pixel.
fn stream(
    format: &PacketFormat,
    columns: u32,
    hz: u32,
    frames: u16,
    port: u16,
    writer: Writer,
) -> Vec<Datagram> {
    let layout = format.layout();
    let per_packet = format.columns_per_packet();
    let column_ns = 1_000_000_000 / u64::from(hz * columns);
    let ticks = 90_112 / u64::from(columns);
    let mut out = Vec::new();
    let mut t = 1_700_000_000_000_000_000u64;
    for f in 0..frames {
        let frame_id = 100 + f;
        for k in 0..columns as usize / per_packet {
            let mut p = vec![0u8; format.packet_bytes()];
            if layout.packet_header.len > 0 {
                put(&mut p, 0, 2, 1); // packet type: lidar
            }
            for i in 0..per_packet {
                let m = (k * per_packet + i) as u64;
                let at = format.column_offset(i);
                put(
                    &mut p,
                    at + layout.timestamp.offset,
                    layout.timestamp.len,
                    t,
                );
                t += column_ns;
                let mid = layout.measurement_id;
                put(&mut p, at + mid.offset, mid.len, m);
                if let Some(e) = layout.encoder_count {
                    let encoder = if writer == Writer::Sdk { 0 } else { m * ticks };
                    put(&mut p, at + e.offset, e.len, encoder);
                }
                let frame = match (writer, layout.frame_id) {
                    (Writer::Sdk, FieldPlace::PacketHeader(_)) | (Writer::Sensor, _) => frame_id,
                    (Writer::Sdk, _) if i == 0 => frame_id,
                    (Writer::Sdk, _) => 0,
                };
                put_place(&mut p, format, i, layout.frame_id, u64::from(frame));
                let status = match writer {
                    Writer::Sensor => u64::from(layout.status_valid_bits),
                    Writer::Sdk => 1,
                };
                put_place(&mut p, format, i, layout.status, status);
                for px in 0..format.pixels_per_column() {
                    let r = layout.first.range;
                    let units = (2000 + m) >> layout.first.range_shift;
                    put(
                        &mut p,
                        at + format.pixel_offset(px) + r.offset,
                        r.len,
                        units,
                    );
                }
            }
            if let Some(crc) = layout.crc {
                let footer = p.len() - layout.packet_footer_bytes + crc.offset;
                let sum = crc64(&p[..footer]);
                put(&mut p, footer, crc.len, sum);
            }
            out.push(Datagram {
                timestamp_ns: t / 1000 * 1000,
                src_port: 7502,
                dst_port: port,
                payload: p,
            });
        }
    }
    out
}

/// Metadata of a 16-beam sensor in `profile` (16 pixels per column) and
/// the mode `columns`×`hz`.
fn info(profile: Profile, columns: u32, hz: u32) -> SensorInfo {
    let text = std::fs::read_to_string(
        ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    let mut i = SensorInfo::from_json(&text).unwrap();
    i.profile = profile;
    i.pixels_per_column = 16;
    i.channel_offset = 0;
    i.channel_stride = 1;
    i.columns = columns;
    i.frequency_hz = hz;
    i.pixel_shift_by_row = vec![0; 16];
    i.column_window = None;
    i.check_crc = profile.layout().crc.is_some();
    i
}

fn read(info: &SensorInfo, d: &[Datagram]) -> (usize, ScanStats) {
    let (frames, stats) = frames_from_datagrams(info, d, |_, _| {}).unwrap();
    (frames.iter().filter(|f| f.is_complete()).count(), stats)
}

/// Every profile × a stream of another mode: 2048×10 and 512×10 packets
/// read as 1024×10, 1024×10 read as 1024×20 and the reverse. Each is
/// refused (no complete frame) with a reason naming the stream's mode and
/// the metadata's; each stream read with its own mode gives its frames.
#[test]
fn every_profile_refuses_a_stream_of_another_mode_naming_both() {
    let cases = [
        ((2048, 10), (1024, 10)),
        ((512, 10), (1024, 10)),
        ((1024, 10), (1024, 20)),
        ((1024, 20), (1024, 10)),
        ((1024, 10), (512, 10)),
    ];
    for profile in Profile::ALL {
        for ((sc, sh), (mc, mh)) in cases {
            let own = info(profile, sc, sh);
            let format = own.packet_format().unwrap();
            let d = stream(&format, sc, sh, 3, own.udp_port_lidar, Writer::Sensor);
            let (complete, _) = read(&own, &d);
            assert_eq!(complete, 3, "{profile} {sc}x{sh} read as itself");

            let meta = info(profile, mc, mh);
            let (complete, stats) = read(&meta, &d);
            let case = format!("{profile}: a {sc}x{sh} stream read as {mc}x{mh}");
            assert_eq!(complete, 0, "{case}");
            assert!(stats.frames_off_mode > 0, "{case}: {stats:?}");
            let why = stats.diagnose(&meta).join("\n");
            assert!(
                why.contains(&format!(
                    "the stream is {sc}x{sh}, not the metadata's {mc}x{mh}"
                )),
                "{case}:\n{why}"
            );
        }
    }
}

/// What the Ouster SDK writes when it records its own frames: the
/// frame_id in column 0 only, every status 0x1, encoder counts 0. Three
/// complete frames are read from it in every profile, the tolerated
/// columns counted; nothing is dropped.
#[test]
fn sdk_written_packets_give_their_complete_frames_in_every_profile() {
    for profile in Profile::ALL {
        let i = info(profile, 1024, 10);
        let format = i.packet_format().unwrap();
        let d = stream(&format, 1024, 10, 3, i.udp_port_lidar, Writer::Sdk);
        let (frames, stats) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
        assert_eq!(frames.len(), 3, "{profile}");
        assert!(
            frames.iter().all(|f| f.is_complete()),
            "{profile}: {stats:?}"
        );
        assert_eq!(frames[1].frame_id, 101);
        let shift = profile.layout().first.range_shift;
        assert_eq!(
            frames[2].ranges[17 * 16 + 3],
            2017 >> shift << shift,
            "{profile}"
        );
        let a = &stats.assembler;
        assert_eq!(a.columns_other_frame, 0, "{profile}");
        assert_eq!(a.columns_placed, 3 * 1024, "{profile}");
        let in_columns = !matches!(profile.layout().frame_id, FieldPlace::PacketHeader(_));
        let tolerated = if in_columns { 3 * 1024 - 3 * 64 } else { 0 };
        assert_eq!(a.columns_frame_id_tolerated, tolerated, "{profile}");
    }
}

/// Old OS1-16 metadata (fw 1.12, 1.13: 64 angle entries, every 4th
/// used) on a 64-beam sensor's stream: the returns in the 48 channels an
/// OS1-16 leaves empty say it is another sensor, and the frame is refused
/// (it meshed 16 of 64 beams silently); the same packets with those
/// channels emptied — what an OS1-16 sends — give their complete frame.
#[test]
fn an_os1_16_table_on_a_64_beam_stream_is_refused() {
    let bytes = std::fs::read(ouster_data_dir().join("OS-1-64_1024x10_fw20.pcap")).unwrap();
    let (mut d, _) = oramg::io::pcap::parse_udp(&bytes).unwrap();
    for json in [
        "1_12_os1-991937000062-16A0_legacy.json",
        "1_13_os1-991937000062-16A0_legacy.json",
    ] {
        let text = std::fs::read_to_string(ouster_data_dir().join(json)).unwrap();
        let i = SensorInfo::from_json(&text).unwrap();
        assert_eq!((i.beams(), i.pixels_per_column), (16, 64), "{json}");
        let (complete, stats) = read(&i, &d);
        assert_eq!(complete, 0, "{json}");
        assert_eq!(stats.frames_off_channels, 1, "{json}");
        let why = stats.diagnose(&i).join("\n");
        assert!(
            why.contains("returns in the 48 of 64 channels the metadata's table leaves empty"),
            "{json}: {why}"
        );
    }
    // Emptied as an OS1-16 sends them: every channel but 3, 7, …, 63.
    let text =
        std::fs::read_to_string(ouster_data_dir().join("1_13_os1-991937000062-16A0_legacy.json"))
            .unwrap();
    let i = SensorInfo::from_json(&text).unwrap();
    let format = i.packet_format().unwrap();
    for g in d.iter_mut().filter(|g| g.dst_port == i.udp_port_lidar) {
        for c in 0..format.columns_per_packet() {
            for p in (0..64).filter(|p| p % 4 != 3) {
                let at = format.column_offset(c) + format.pixel_offset(p);
                g.payload[at..at + 4].fill(0);
            }
        }
    }
    let (complete, stats) = read(&i, &d);
    assert_eq!(complete, 1, "{stats:?}");
    assert_eq!(stats.frames_off_channels, 0);
}

/// A refused frame beside complete ones is said by `oramg mesh` with its
/// cause, not only counted (issue 35: "1 rejected" without a reason): a
/// 1024x10 legacy recording whose middle frame's columns come at 20 Hz's
/// pace is meshed from the complete frame and names the refused one.
#[test]
fn mesh_names_a_refused_frame_beside_a_complete_one() {
    let i = info(Profile::Legacy, 1024, 10);
    let format = i.packet_format().unwrap();
    let mut d = stream(&format, 1024, 10, 1, i.udp_port_lidar, Writer::Sensor);
    let mut fast = stream(&format, 1024, 20, 1, i.udp_port_lidar, Writer::Sensor);
    let mut last = stream(&format, 1024, 10, 1, i.udp_port_lidar, Writer::Sensor);
    let layout = format.layout();
    for (frames, id) in [(&mut fast, 101u64), (&mut last, 102)] {
        for g in frames.iter_mut() {
            for c in 0..format.columns_per_packet() {
                put_place(&mut g.payload, &format, c, layout.frame_id, id);
            }
        }
    }
    d.extend(fast);
    d.extend(last);
    let dir = crate::common::scratch("streams-refused-beside");
    let pcap = dir.join("s.pcap");
    let payloads: Vec<Vec<u8>> = d.iter().map(|g| g.payload.clone()).collect();
    std::fs::write(
        &pcap,
        oramg::io::pcap::write_udp_pcap(&payloads, i.udp_port_lidar, 7502),
    )
    .unwrap();
    let meta = dir.join("m.json");
    let text = std::fs::read_to_string(
        ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    std::fs::write(&meta, text).unwrap();
    let (code, out, err) = crate::common::oramg(&[
        "mesh",
        "--metadata",
        meta.to_str().unwrap(),
        "--pcap",
        pcap.to_str().unwrap(),
        "-o",
        dir.join("m.ply").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("frames refused: 1 frame(s) refused: their columns came 48.8 µs apart where 1024x10 gives 97.7 µs"), "{out}");
    assert!(
        out.contains("the stream is 1024x20, not the metadata's 1024x10"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A window mismatch, both ways, in every profile (issue 35): metadata
/// of a 0..=511 window on a sensor sending the whole turn is told by the
/// valid columns far outside the window (they were dropped and only
/// counted: half of each turn meshed without a word) — `window_text`
/// names it and a recording is refused; the real windowed recording
/// (window 1..=256 of 512, its packets straddling the window's ends by
/// 15 columns) is not. A windowed stream read with metadata of the whole
/// turn never completes a frame, each "512 of 1024".
#[test]
fn a_column_window_of_another_width_is_told_both_ways() {
    use oramg::scan::window_text;
    use oramg_core::packet::ColumnWindow;
    for profile in Profile::ALL {
        let full = info(profile, 1024, 10);
        let format = full.packet_format().unwrap();
        let d = stream(&format, 1024, 10, 3, full.udp_port_lidar, Writer::Sensor);
        let mut windowed = full.clone();
        windowed.column_window = Some(ColumnWindow {
            first: 0,
            last: 511,
        });
        let (complete, stats) = read(&windowed, &d);
        assert_eq!(complete, 3, "{profile}: the window's columns complete");
        let why = window_text(&stats, &windowed).unwrap_or_default();
        assert!(
            why.contains("outside the metadata's column window 0..=511")
                && why.contains("wider azimuth window"),
            "{profile}: {why}"
        );
        assert_eq!(window_text(&read(&full, &d).1, &full), None, "{profile}");

        let per = format.columns_per_packet();
        let half: Vec<Datagram> = d
            .iter()
            .enumerate()
            .filter(|(k, _)| (k * per) % 1024 < 512)
            .map(|(_, x)| x.clone())
            .collect();
        let (complete, stats) = read(&full, &half);
        assert_eq!(complete, 0, "{profile}");
        let why = stats.diagnose(&full).join("\n");
        assert!(why.contains("100 (512 of 1024)"), "{profile}: {why}");
    }
    let text = std::fs::read_to_string(ouster_data_dir().join("windowed_frame1_0.json")).unwrap();
    let own = SensorInfo::from_json(&text).unwrap();
    let bytes = std::fs::read(ouster_data_dir().join("windowed_frame1.pcap")).unwrap();
    let (d, _) = oramg::io::pcap::parse_udp(&bytes).unwrap();
    let (complete, stats) = read(&own, &d);
    assert_eq!(complete, 1);
    assert!(stats.assembler.columns_outside_window > 0);
    assert_eq!(window_text(&stats, &own), None, "{stats:?}");
}

/// `mesh` refuses a recording whose sensor sends a wider window than its
/// metadata's (issue 35: half of each turn was meshed, exit 0), naming
/// the window; the same recording with metadata of the whole turn meshes.
#[test]
fn mesh_refuses_a_stream_wider_than_the_metadata_window() {
    let i = info(Profile::Legacy, 1024, 10);
    let format = i.packet_format().unwrap();
    let d = stream(&format, 1024, 10, 6, i.udp_port_lidar, Writer::Sensor);
    let dir = crate::common::scratch("streams-wider-window");
    let pcap = dir.join("s.pcap");
    let payloads: Vec<Vec<u8>> = d.iter().map(|g| g.payload.clone()).collect();
    std::fs::write(
        &pcap,
        oramg::io::pcap::write_udp_pcap(&payloads, i.udp_port_lidar, 7502),
    )
    .unwrap();
    let text = std::fs::read_to_string(
        ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let whole = dir.join("whole.json");
    std::fs::write(&whole, json.to_string()).unwrap();
    json["data_format"]["column_window"] = serde_json::json!([0, 511]);
    let half = dir.join("half.json");
    std::fs::write(&half, json.to_string()).unwrap();
    let mesh = |meta: &std::path::Path| {
        crate::common::oramg(&[
            "mesh",
            "--metadata",
            meta.to_str().unwrap(),
            "--pcap",
            pcap.to_str().unwrap(),
            "-o",
            dir.join("m.ply").to_str().unwrap(),
        ])
    };
    let (code, _, err) = mesh(&half);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("outside the metadata's column window 0..=511"),
        "{err}"
    );
    let (code, _, err) = mesh(&whole);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
