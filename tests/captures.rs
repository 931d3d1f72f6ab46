//! Damaged captures, IPv6, several sensors in one capture, SDK-written
//! packets, and the diagnostics when no frame comes out: copies of the
//! shared recordings (tests/data/ouster, see its SOURCES.md) are
//! damaged or rewritten here, read back through the streaming reader and
//! through the `oramg` binary (`mesh`, `mesh --strict`, `probe`).

use crate::common::{oramg, ouster_data_dir, scratch};
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::{read_udp, write_udp_pcap, Damage, Datagram};
use oramg::scan::frames_from_datagrams;
use serde_json::Value;

const RECORDING: &str = "OS-1-64_1024x10_fw20.pcap";
const METADATA: &str = "OS-1-64_sensor_config_reduced.json";

/// One record: seconds, microseconds, Ethernet frame.
#[derive(Clone)]
struct Record {
    sec: u32,
    usec: u32,
    frame: Vec<u8>,
}

fn word(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

/// The records of a classic little-endian microsecond pcap, parsed by hand.
fn records_of(bytes: &[u8]) -> Vec<Record> {
    assert_eq!(word(bytes, 0), 0xA1B2_C3D4);
    let mut records = Vec::new();
    let mut at = 24;
    while at < bytes.len() {
        let incl = word(bytes, at + 8) as usize;
        records.push(Record {
            sec: word(bytes, at),
            usec: word(bytes, at + 4),
            frame: bytes[at + 16..at + 16 + incl].to_vec(),
        });
        at += 16 + incl;
    }
    records
}

/// A classic little-endian Ethernet pcap of the records.
fn classic(records: &[Record]) -> Vec<u8> {
    let mut out = Vec::new();
    for v in [0xA1B2_C3D4u32, 0x0004_0002, 0, 0, 65535, 1] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for r in records {
        for v in [r.sec, r.usec, r.frame.len() as u32, r.frame.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&r.frame);
    }
    out
}

fn original() -> Vec<u8> {
    std::fs::read(ouster_data_dir().join(RECORDING)).unwrap()
}

fn info(file: &str) -> SensorInfo {
    SensorInfo::from_json(&std::fs::read_to_string(ouster_data_dir().join(file)).unwrap()).unwrap()
}

/// The UDP datagram (header and payload) of an unfragmented IPv4 frame.
fn udp_of(frame: &[u8]) -> Vec<u8> {
    assert_eq!(frame[12..14], [0x08, 0x00]);
    let ihl = usize::from(frame[14] & 15) * 4;
    let total = usize::from(u16::from_be_bytes([frame[16], frame[17]]));
    frame[14 + ihl..14 + total].to_vec()
}

/// The UDP datagram as IPv6 Ethernet frames: one, or fragments of at most
/// `mtu` bytes of IPv6 payload (fragment header included) when given.
fn ipv6_frames(udp: &[u8], id: u32, mtu: Option<usize>) -> Vec<Vec<u8>> {
    let head = |payload_len: usize, next: u8| {
        let mut f = vec![0u8; 12];
        f.extend_from_slice(&0x86DDu16.to_be_bytes());
        f.extend_from_slice(&[0x60, 0, 0, 0]);
        f.extend_from_slice(&(payload_len as u16).to_be_bytes());
        f.extend_from_slice(&[next, 64]);
        f.extend_from_slice(&[0xfd; 16]); // source
        f.extend_from_slice(&[0xfe; 16]); // destination
        f
    };
    let Some(mtu) = mtu else {
        let mut f = head(udp.len(), 17);
        f.extend_from_slice(udp);
        return vec![f];
    };
    let step = (mtu - 8) / 8 * 8;
    let mut out = Vec::new();
    let mut offset = 0;
    while offset < udp.len() {
        let end = (offset + step).min(udp.len());
        let more = end < udp.len();
        let mut f = head(8 + end - offset, 44);
        f.extend_from_slice(&[17, 0]);
        f.extend_from_slice(&((offset as u16) | u16::from(more)).to_be_bytes());
        f.extend_from_slice(&id.to_be_bytes());
        f.extend_from_slice(&udp[offset..end]);
        out.push(f);
        offset = end;
    }
    out
}

/// The recording as IPv6: every datagram unfragmented, or fragmented at
/// 1280 bytes (the IPv6 minimum MTU), fragments of one datagram in reverse.
fn as_ipv6(records: &[Record], fragmented: bool) -> Vec<Record> {
    let mut out = Vec::new();
    for (k, r) in records.iter().enumerate() {
        let mut frames = ipv6_frames(&udp_of(&r.frame), k as u32, fragmented.then_some(1280));
        frames.reverse();
        out.extend(
            frames
                .into_iter()
                .map(|frame| Record { frame, ..r.clone() }),
        );
    }
    out
}

fn payloads(d: &[Datagram]) -> Vec<(u16, Vec<u8>)> {
    d.iter().map(|d| (d.dst_port, d.payload.clone())).collect()
}

#[test]
fn a_cut_at_every_byte_of_the_last_record_keeps_every_record_before() {
    // The first five records (lidar packets of 12650 bytes each): every
    // cut inside the last one loses it alone, and says where and how much.
    let records: Vec<Record> = records_of(&original()).into_iter().take(5).collect();
    let whole = classic(&records);
    let (all, clean) = read_udp(&whole[..]).unwrap();
    assert_eq!((all.len(), clean.damage, clean.bytes_lost), (5, None, 0));
    let last_at = whole.len() - 16 - records[4].frame.len();
    for cut in last_at + 1..whole.len() {
        let (got, stats) = read_udp(&whole[..cut]).unwrap();
        assert!(got[..] == all[..4], "cut at {cut}: {} datagrams", got.len());
        assert_eq!(stats.damage, Some(Damage::CutRecord), "cut at {cut}");
        assert!(stats.truncated_last_record);
        assert_eq!(stats.damage_offset, Some(last_at as u64), "cut at {cut}");
        assert_eq!(stats.bytes_lost, (cut - last_at) as u64, "cut at {cut}");
        assert_eq!(stats.records, 4, "cut at {cut}");
    }
    // A cut exactly between records is a clean end.
    let (got, stats) = read_udp(&whole[..last_at]).unwrap();
    assert_eq!((got.len(), stats.damage), (4, None));
}

#[test]
fn a_lying_length_field_is_resynchronised_or_ends_the_read_there() {
    let records: Vec<Record> = records_of(&original()).into_iter().take(8).collect();
    let whole = classic(&records);
    let (all, _) = read_udp(&whole[..]).unwrap();
    // Where record 3's header starts, and its length fields.
    let at = 24
        + records[..3]
            .iter()
            .map(|r| 16 + r.frame.len())
            .sum::<usize>();
    let len = records[3].frame.len() as u32;
    for lie in [len + 100, len - 100, len + 1, len - 1, len + 12_650] {
        let mut bad = whole.clone();
        bad[at + 8..at + 12].copy_from_slice(&lie.to_le_bytes());
        bad[at + 12..at + 16].copy_from_slice(&lie.to_le_bytes());
        let (got, stats) = read_udp(&bad[..]).unwrap();
        assert!(
            got == all,
            "length {lie} for {len}: {} datagrams",
            got.len()
        );
        assert_eq!(stats.records_length_mismatch, 1, "length {lie}");
        assert_eq!(stats.damage, None, "length {lie}");
    }
    // A length no capture tool writes (beyond every snap length): the read
    // stops there, the records before are kept, the rest is counted.
    let mut bad = whole.clone();
    bad[at + 8..at + 12].copy_from_slice(&4_000_000u32.to_le_bytes());
    let (got, stats) = read_udp(&bad[..]).unwrap();
    assert!(got[..] == all[..3], "{} datagrams", got.len());
    assert_eq!(stats.damage, Some(Damage::BadRecordHeader));
    assert_eq!(stats.damage_offset, Some(at as u64));
    assert_eq!(stats.bytes_lost, (whole.len() - at) as u64);
    // A lie in the last record that runs past the end of the file, with its
    // packet whole before it: read to the packet's end.
    let last = whole.len() - 16 - records[7].frame.len();
    let mut bad = whole.clone();
    bad[last + 8..last + 12].copy_from_slice(&(len + 500).to_le_bytes());
    bad[last + 12..last + 16].copy_from_slice(&(len + 500).to_le_bytes());
    let (got, stats) = read_udp(&bad[..]).unwrap();
    assert!(got == all, "{} datagrams", got.len());
    assert_eq!((stats.records_length_mismatch, stats.damage), (1, None));
}

#[test]
fn garbage_after_the_last_record_is_counted_not_read() {
    let records: Vec<Record> = records_of(&original()).into_iter().take(6).collect();
    let whole = classic(&records);
    let (all, _) = read_udp(&whole[..]).unwrap();
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut noise = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 24) as u8
    };
    let random: Vec<u8> = (0..1000).map(|_| noise()).collect();
    for (name, tail) in [
        ("random", random),
        ("zeros", vec![0u8; 1000]),
        ("ones", vec![0xFF; 37]),
    ] {
        let mut bad = whole.clone();
        bad.extend_from_slice(&tail);
        let (got, stats) = read_udp(&bad[..]).unwrap();
        assert!(got == all, "{name}: {} datagrams", got.len());
        assert!(stats.damage.is_some(), "{name}: {stats:?}");
        assert_eq!(stats.damage_offset, Some(whole.len() as u64), "{name}");
        assert_eq!(stats.bytes_lost, tail.len() as u64, "{name}");
        assert!(stats.is_damaged());
    }
}

#[test]
fn a_pcapng_block_whose_length_lies_ends_the_read_there() {
    // A pcapng of three records whose last block's trailing length lies.
    let records: Vec<Record> = records_of(&original()).into_iter().take(3).collect();
    let mut ng = Vec::new();
    let block = |out: &mut Vec<u8>, kind: u32, body: &[u8], trailer_delta: u32| {
        let len = 12 + body.len() as u32;
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(body);
        out.extend_from_slice(&(len + trailer_delta).to_le_bytes());
    };
    let mut shb = 0x1A2B_3C4Du32.to_le_bytes().to_vec();
    shb.extend_from_slice(&[1, 0, 0, 0]);
    shb.extend_from_slice(&[0xFF; 8]);
    block(&mut ng, 0x0A0D_0D0A, &shb, 0);
    block(&mut ng, 1, &[1, 0, 0, 0, 0xFF, 0xFF, 0, 0], 0);
    let mut ends = Vec::new();
    for (k, r) in records.iter().enumerate() {
        let mut body = Vec::new();
        for v in [0u32, 0, r.usec, r.frame.len() as u32, r.frame.len() as u32] {
            body.extend_from_slice(&v.to_le_bytes());
        }
        body.extend_from_slice(&r.frame);
        body.resize(body.len().div_ceil(4) * 4, 0);
        ends.push(ng.len());
        block(&mut ng, 6, &body, if k == 2 { 8 } else { 0 });
    }
    let (got, stats) = read_udp(&ng[..]).unwrap();
    assert_eq!(got.len(), 2);
    assert_eq!(stats.damage, Some(Damage::BadBlock));
    assert_eq!(stats.damage_offset, Some(ends[2] as u64));
    assert_eq!(stats.bytes_lost, (ng.len() - ends[2]) as u64);
}

#[test]
fn ipv6_recordings_read_like_their_ipv4_originals() {
    let records = records_of(&original());
    let (want, _) = read_udp(&original()[..]).unwrap();
    for fragmented in [false, true] {
        let (got, stats) = read_udp(&classic(&as_ipv6(&records, fragmented))[..]).unwrap();
        assert!(
            payloads(&got) == payloads(&want),
            "fragmented {fragmented}: {} datagrams",
            got.len()
        );
        assert!(stats.ipv6 >= records.len() as u64);
        if fragmented {
            // 64 lidar packets of 12608 bytes in 1272-byte fragments.
            assert_eq!(stats.reassembled, 64, "{stats:?}");
            assert_eq!(stats.fragments_dropped, 0);
        }
        let (frames, scan) = frames_from_datagrams(&info(METADATA), &got, |_, _| {}).unwrap();
        assert_eq!((frames.len(), scan.frames_complete), (1, 1));
    }
    // A lost IPv6 fragment drops its datagram, counted like IPv4's.
    let mut lossy = as_ipv6(&records[..1], true);
    lossy.remove(3);
    let (got, stats) = read_udp(&classic(&lossy)[..]).unwrap();
    assert!(got.is_empty());
    assert_eq!(stats.fragments_dropped, 1);
}

/// The original with the status of every column but the first of each
/// packet set to 0 and every encoder count 0, as the Ouster SDK writes
/// LEGACY packets.
fn sdk_written(records: &[Record]) -> Vec<Record> {
    let column = 16 + 12 * 64 + 4;
    records
        .iter()
        .map(|r| {
            let mut frame = r.frame.clone();
            if frame.len() == 42 + 12608 {
                for c in 0..16 {
                    let at = 42 + c * column;
                    frame[at + 12..at + 16].fill(0);
                    if c > 0 {
                        frame[at + column - 4..at + column].fill(0);
                    }
                }
            }
            Record { frame, ..r.clone() }
        })
        .collect()
}

/// The recording with its lidar packets sent to `port`.
fn on_port(records: &[Record], port: u16) -> Vec<Record> {
    records
        .iter()
        .map(|r| {
            let mut frame = r.frame.clone();
            if frame.len() == 42 + 12608 {
                frame[36..38].copy_from_slice(&port.to_be_bytes());
                frame[40..42].fill(0); // no UDP checksum
            }
            Record { frame, ..r.clone() }
        })
        .collect()
}

#[test]
fn sdk_written_packets_assemble_and_the_tolerance_is_counted() {
    let records = records_of(&original());
    let (want, _) = read_udp(&original()[..]).unwrap();
    let (clean, _) = frames_from_datagrams(&info(METADATA), &want, |_, _| {}).unwrap();
    let (got, _) = read_udp(&classic(&sdk_written(&records))[..]).unwrap();
    let (frames, scan) = frames_from_datagrams(&info(METADATA), &got, |_, _| {}).unwrap();
    assert!(frames == clean, "the frames of the original");
    assert_eq!(scan.assembler.columns_status_tolerated, 64 * 15);
    assert_eq!(scan.assembler.columns_encoder_zero, 1023);
    assert_eq!(scan.assembler.columns_bad_status, 0);
    assert_eq!(scan.assembler.columns_encoder_mismatch, 0);
}

#[test]
fn two_sensors_on_one_port_are_told_apart() {
    // same_ports.pcap: an OS-1-64 (LEGACY, 12608 B) and an OS-0-128 (FUSA
    // dual, 16640 B) packet and two IMU packets, all on port 7502.
    let bytes = std::fs::read(ouster_data_dir().join("same_ports.pcap")).unwrap();
    let (d, _) = read_udp(&bytes[..]).unwrap();
    let i = info("same_ports.2.json");
    assert_eq!(
        (i.prod_sn, i.init_id),
        (Some(122_239_000_672), Some(16_413_612))
    );
    let (frames, scan) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
    assert_eq!(
        scan.assembler.packets, 1,
        "the legacy packet alone is taken"
    );
    assert_eq!(scan.datagrams_wrong_size, 3);
    assert_eq!(scan.sizes_on_lidar_port.get(&16640), Some(&1));
    assert_eq!(scan.sizes_on_lidar_port.get(&48), Some(&2));
    assert_eq!(frames.len(), 1);
    // Its column window [912, 1022]: this packet's 16 columns from 912.
    assert_eq!(frames[0].columns_received, 16);
    let why = scan.diagnose(&i).join("\n");
    assert!(why.contains("16640 bytes on port 7502"), "{why}");
    assert!(why.contains("16 of 1024"), "{why}");
}

/// Packets of `info`'s RNG19 format, one frame of 1024 columns, with the
/// given sensor ids in their headers.
fn rng19_frame(info: &SensorInfo, init_id: u32, prod_sn: u64) -> Vec<Vec<u8>> {
    let format = info.packet_format().unwrap();
    (0..1024u16)
        .step_by(16)
        .map(|first| {
            let mut b = vec![0u8; format.packet_bytes()];
            b[2..4].copy_from_slice(&9u16.to_le_bytes());
            b[4..7].copy_from_slice(&init_id.to_le_bytes()[..3]);
            b[7..12].copy_from_slice(&prod_sn.to_le_bytes()[..5]);
            for c in 0..16u16 {
                let at = format.column_offset(usize::from(c));
                b[at + 8..at + 10].copy_from_slice(&(first + c).to_le_bytes());
                b[at + 10..at + 12].copy_from_slice(&1u16.to_le_bytes());
                for p in 0..16 {
                    let px = at + format.pixel_offset(p);
                    let r = 3000 + 7 * u32::from(first + c) + 50 * p as u32;
                    b[px..px + 4].copy_from_slice(&r.to_le_bytes());
                }
            }
            b
        })
        .collect()
}

#[test]
fn packets_of_another_serial_are_another_sensors() {
    let i = info("meta1.json");
    assert_eq!(
        (i.prod_sn, i.init_id),
        (Some(991_940_000_262), Some(9_342_161))
    );
    let datagrams = |packets: Vec<Vec<u8>>| -> Vec<Datagram> {
        packets
            .into_iter()
            .map(|payload| Datagram {
                timestamp_ns: 0,
                src_port: 7502,
                dst_port: i.udp_port_lidar,
                payload,
            })
            .collect()
    };
    // Another sensor's packets, interleaved with this one's.
    let mine = datagrams(rng19_frame(&i, 9_342_161, 991_940_000_262));
    let theirs = datagrams(rng19_frame(&i, 390_073, 122_247_000_785));
    let mixed: Vec<Datagram> = mine
        .iter()
        .zip(&theirs)
        .flat_map(|(a, b)| [a.clone(), b.clone()])
        .collect();
    let (frames, scan) = frames_from_datagrams(&i, &mixed, |_, _| {}).unwrap();
    assert_eq!(scan.frames_complete, 1);
    assert_eq!(frames.len(), 1, "the other sensor's frame is not mixed in");
    assert_eq!(scan.datagrams_other_sensor, 64);
    assert_eq!(scan.other_sensors.values().sum::<u64>(), 64);
    // Only the other sensor: nothing complete, and the diagnosis names it.
    let (_, scan) = frames_from_datagrams(&i, &theirs, |_, _| {}).unwrap();
    assert_eq!(scan.frames, 0);
    let why = scan.diagnose(&i).join("\n");
    assert!(why.contains("serial 122247000785"), "{why}");
    assert!(why.contains("metadata from another sensor"), "{why}");
    // The same serial restarted (another init_id): taken, and counted.
    let (_, scan) = frames_from_datagrams(
        &i,
        &datagrams(rng19_frame(&i, 5, 991_940_000_262)),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(scan.frames_complete, 1);
    assert_eq!(scan.packets_init_id_mismatch, 64);
}

// ---- through the binary ----

struct Files {
    dir: std::path::PathBuf,
}

impl Files {
    fn new(name: &str) -> Self {
        Files { dir: scratch(name) }
    }
    fn write(&self, name: &str, bytes: &[u8]) -> String {
        let p = self.dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p.display().to_string()
    }
    fn path(&self, name: &str) -> String {
        self.dir.join(name).display().to_string()
    }
}

impl Drop for Files {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn data(file: &str) -> String {
    ouster_data_dir().join(file).display().to_string()
}

fn mesh(pcap: &str, metadata: &str, out: &str, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["mesh", "--metadata", metadata, "--pcap", pcap, "-o", out];
    args.extend_from_slice(extra);
    oramg(&args)
}

#[test]
fn damaged_and_rewritten_recordings_mesh_as_the_original() {
    let f = Files::new("captures-mesh");
    let meta = data(METADATA);
    let (code, _, err) = mesh(&data(RECORDING), &meta, &f.path("clean.ply"), &[]);
    assert_eq!(code, 0, "{err}");
    let clean = std::fs::read(f.path("clean.ply")).unwrap();
    let records = records_of(&original());
    let mut garbage = original();
    garbage.extend_from_slice(&[0xA5; 300]);
    let mut cut = classic(&records[..records.len() - 1]);
    // A packet of the next frame, cut in the middle.
    cut.extend_from_slice(&classic(&records[..1])[24..24 + 5000]);
    let cases: [(&str, Vec<u8>, &str); 5] = [
        ("garbage.pcap", garbage, "recording damaged"),
        ("cut.pcap", cut, "the file ends inside a record"),
        ("ipv6.pcap", classic(&as_ipv6(&records, false)), "wrote"),
        (
            "ipv6-fragments.pcap",
            classic(&as_ipv6(&records, true)),
            "wrote",
        ),
        (
            "sdk.pcap",
            classic(&sdk_written(&records)),
            "tolerated: 960 column(s)",
        ),
    ];
    for (name, bytes, says) in cases {
        let pcap = f.write(name, &bytes);
        let ply = f.path(&format!("{name}.ply"));
        let (code, out, err) = mesh(&pcap, &meta, &ply, &[]);
        assert_eq!(code, 0, "{name}: {err}");
        assert!(out.contains(says), "{name}: {out}");
        assert_eq!(std::fs::read(&ply).unwrap(), clean, "{name}: the same mesh");
        let damaged = name == "garbage.pcap" || name == "cut.pcap";
        let (code, _, err) = mesh(&pcap, &meta, &ply, &["--strict"]);
        if damaged {
            assert_eq!(code, 1, "{name}: --strict refuses");
            assert!(err.contains("--strict refuses"), "{name}: {err}");
            assert!(
                err.contains("byte(s) from there to the end"),
                "{name}: {err}"
            );
        } else {
            assert_eq!(code, 0, "{name}: {err}");
        }
    }
    // The JSON report says what was lost.
    let pcap = f.path("garbage.pcap");
    let (code, out, err) = mesh(&pcap, &meta, &f.path("j.ply"), &["--json"]);
    assert_eq!(code, 0);
    // ...and stderr says it too.
    assert!(err.contains("recording damaged"), "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["pcap_damage"], "bad_record_header");
    assert_eq!(v["pcap_bytes_lost"], 300);
    assert_eq!(
        v["pcap_damage_offset"].as_u64(),
        Some(original().len() as u64)
    );
}

#[test]
fn when_no_frame_comes_out_mesh_says_why() {
    let f = Files::new("captures-why");
    let records = records_of(&original());
    let other_port = f.write("port.pcap", &classic(&on_port(&records, 7777)));
    let ipv6 = f.write(
        "ipv6.pcap",
        &classic(&as_ipv6(&on_port(&records, 7777), true)),
    );
    let cases = [
        // Metadata of another sensor (32 pixels per column).
        (
            data(RECORDING),
            data("OS-1-32-G_v2.1.1_1024x10.json"),
            vec![
                "64 on port 7502, 11 on port 7503",
                "0 of them had the 6464 bytes of a LEGACY packet with 32 pixels per column",
                "64 datagram(s) of 12608 bytes on port 7502: LEGACY with 64 pixels per column",
                "no frame was seen",
            ],
        ),
        // Packets on another port than the metadata's.
        (
            other_port,
            data(METADATA),
            vec![
                "64 on port 7777",
                "the metadata's lidar port 7502 got 0",
                "64 lidar-sized packet(s) on port 7777, not the metadata's port 7502",
            ],
        ),
        // The same over IPv6, fragmented.
        (
            ipv6,
            data(METADATA),
            vec!["64 lidar-sized packet(s) on port 7777"],
        ),
        // Two sensors on one port; the legacy one's frame is incomplete.
        (
            data("same_ports.pcap"),
            data("same_ports.2.json"),
            vec![
                "1 of them had the 12608 bytes",
                "1 datagram(s) of 16640 bytes on port 7502",
                "2 datagram(s) of 48 bytes on port 7502",
                "frame_id (columns) 883 (16 of 1024)",
            ],
        ),
    ];
    for (pcap, meta, says) in cases {
        let (code, _, err) = mesh(&pcap, &meta, &f.path("x.ply"), &[]);
        assert_eq!(code, 1, "{pcap}: {err}");
        assert!(err.contains("complete frame(s)"), "{err}");
        for s in says {
            assert!(
                err.contains(s),
                "{pcap} with {meta}: wanted '{s}' in\n{err}"
            );
        }
    }
    // Another sensor's serial number in the packet headers.
    let i = info("meta1.json");
    let packets = rng19_frame(&i, 390_073, 122_247_000_785);
    let theirs = f.write(
        "theirs.pcap",
        &write_udp_pcap(&packets, i.udp_port_lidar, 1500),
    );
    let (code, _, err) = mesh(&theirs, &data("meta1.json"), &f.path("x.ply"), &[]);
    assert_eq!(code, 1);
    assert!(err.contains("64 packet(s) from sensor serial 122247000785 (init_id 390073), but the metadata is of serial 991940000262"), "{err}");
    // And its own packets mesh.
    let mine = f.write(
        "mine.pcap",
        &write_udp_pcap(
            &rng19_frame(&i, 9_342_161, 991_940_000_262),
            i.udp_port_lidar,
            1500,
        ),
    );
    let (code, _, err) = mesh(&mine, &data("meta1.json"), &f.path("x.ply"), &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn probe_lists_ports_sizes_profiles_and_frames() {
    let (code, out, err) = oramg(&["probe", "--pcap", &data(RECORDING)]);
    assert_eq!(code, 0, "{err}");
    for s in [
        "75 UDP datagram(s)",
        "port 7502: 64 datagram(s)",
        "12608 bytes × 64: LEGACY with 64 pixels per column",
        "1 frame(s) (frame_id: columns) 189: 1024",
        "fit 1024 columns per frame: 1 frame(s) complete",
        "port 7503: 11 datagram(s)",
        "48 bytes × 11",
    ] {
        assert!(out.contains(s), "wanted '{s}' in\n{out}");
    }
    // With metadata, as JSON.
    let (code, out, err) = oramg(&[
        "probe",
        "--pcap",
        &data("same_ports.pcap"),
        "--metadata",
        &data("same_ports.2.json"),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["pcap"]["reassembled"], 2);
    let port = &v["ports"][0];
    assert_eq!(port["port"], 7502);
    assert_eq!(port["datagrams"], 4);
    assert_eq!(port["sizes"]["12608"]["fits"][0]["profile"], "LEGACY");
    assert_eq!(port["sizes"]["12608"]["fits"][0]["pixels_per_column"], 64);
    assert_eq!(port["sizes"]["12608"]["frames"][0]["columns_received"], 16);
    assert_eq!(port["sizes"]["48"]["fits"].as_array().unwrap().len(), 0);
    let m = &v["metadata"];
    assert_eq!(m["packets"], 1);
    assert_eq!(m["datagrams_wrong_size"], 3);
    assert_eq!(m["frames_complete"], 0);
    assert!(m["diagnosis"].as_array().unwrap().len() >= 3);
    // A damaged recording is probed up to its damage.
    let f = Files::new("captures-probe");
    let mut bad = original();
    bad.truncate(bad.len() - 100);
    let pcap = f.write("cut.pcap", &bad);
    let (code, out, _) = oramg(&["probe", "--pcap", &pcap]);
    assert_eq!(code, 0);
    assert!(
        out.contains("damaged: the file ends inside a record"),
        "{out}"
    );
    // Not a recording: a clear failure.
    let text = f.write("not.pcap", b"hello, this is no capture");
    let (code, _, err) = oramg(&["probe", "--pcap", &text]);
    assert_eq!(code, 1);
    assert!(err.contains("not a pcap"), "{err}");
}
