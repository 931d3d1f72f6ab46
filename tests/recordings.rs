//! One real recording (tests/data/ouster/OS-1-64_1024x10_fw20.pcap,
//! classic little-endian microsecond pcap, Ethernet) re-encoded here, record
//! by record, as pcapng (both byte orders, micro- and nanosecond ticks), as
//! big-endian and nanosecond classic pcap, with 802.1Q VLAN tags, as Linux
//! cooked (SLL) captures, and cut inside its last record: every form gives
//! the datagrams and frames of the original. The files are written to a
//! scratch directory and read back through the same streaming reader as
//! `oramg mesh`.

use crate::common::{ouster_data_dir, scratch};
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::{read_udp, Datagram, PcapStats};
use oramg::scan::{frames_from_datagrams, RangeFrame};

const RECORDING: &str = "OS-1-64_1024x10_fw20.pcap";
const METADATA: &str = "OS-1-64_sensor_config_reduced.json";

/// One record of the original: seconds, microseconds, Ethernet frame.
struct Record {
    sec: u32,
    usec: u32,
    frame: Vec<u8>,
}

/// The records of a classic little-endian microsecond pcap, parsed by hand
/// (independently of the reader under test).
fn classic_records(bytes: &[u8]) -> Vec<Record> {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!(word(0), 0xA1B2_C3D4, "little-endian microsecond pcap");
    assert_eq!(word(20), 1, "Ethernet");
    let mut records = Vec::new();
    let mut at = 24;
    while at < bytes.len() {
        let incl = word(at + 8) as usize;
        assert_eq!(incl, word(at + 12) as usize, "the original is not snapped");
        records.push(Record {
            sec: word(at),
            usec: word(at + 4),
            frame: bytes[at + 16..at + 16 + incl].to_vec(),
        });
        at += 16 + incl;
    }
    records
}

#[derive(Clone, Copy)]
enum Order {
    Little,
    Big,
}

fn put16(out: &mut Vec<u8>, order: Order, v: u16) {
    out.extend_from_slice(&match order {
        Order::Little => v.to_le_bytes(),
        Order::Big => v.to_be_bytes(),
    });
}

fn put32(out: &mut Vec<u8>, order: Order, v: u32) {
    out.extend_from_slice(&match order {
        Order::Little => v.to_le_bytes(),
        Order::Big => v.to_be_bytes(),
    });
}

/// A classic pcap of `frames` (already in the link type's framing).
fn classic(
    records: &[Record],
    frames: &[Vec<u8>],
    order: Order,
    nanos: bool,
    link: u32,
) -> Vec<u8> {
    let mut out = Vec::new();
    put32(
        &mut out,
        order,
        if nanos { 0xA1B2_3C4D } else { 0xA1B2_C3D4 },
    );
    put16(&mut out, order, 2);
    put16(&mut out, order, 4);
    put32(&mut out, order, 0);
    put32(&mut out, order, 0);
    put32(&mut out, order, 65535);
    put32(&mut out, order, link);
    for (r, frame) in records.iter().zip(frames) {
        put32(&mut out, order, r.sec);
        put32(&mut out, order, if nanos { r.usec * 1000 } else { r.usec });
        put32(&mut out, order, frame.len() as u32);
        put32(&mut out, order, frame.len() as u32);
        out.extend_from_slice(frame);
    }
    out
}

/// One pcapng block: type, length, body, length.
fn block(out: &mut Vec<u8>, order: Order, kind: u32, body: &[u8]) {
    assert_eq!(body.len() % 4, 0);
    let len = 12 + body.len() as u32;
    put32(out, order, kind);
    put32(out, order, len);
    out.extend_from_slice(body);
    put32(out, order, len);
}

/// An enhanced packet block's body.
fn epb(order: Order, interface: u32, ticks: u64, frame: &[u8]) -> Vec<u8> {
    let mut body = Vec::new();
    put32(&mut body, order, interface);
    put32(&mut body, order, (ticks >> 32) as u32);
    put32(&mut body, order, ticks as u32);
    put32(&mut body, order, frame.len() as u32);
    put32(&mut body, order, frame.len() as u32);
    body.extend_from_slice(frame);
    body.resize(body.len().div_ceil(4) * 4, 0);
    body
}

/// A pcapng's section header and interface (with `if_tsresol` 9 when
/// `nanos`, the 6 default otherwise).
fn pcapng_head(order: Order, nanos: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let mut shb = Vec::new();
    put32(&mut shb, order, 0x1A2B_3C4D);
    put16(&mut shb, order, 1);
    put16(&mut shb, order, 0);
    shb.extend_from_slice(&[0xFF; 8]); // section length unknown
    block(&mut out, order, 0x0A0D_0D0A, &shb);
    let mut idb = Vec::new();
    put16(&mut idb, order, 1); // Ethernet
    put16(&mut idb, order, 0);
    put32(&mut idb, order, 65535);
    if nanos {
        put16(&mut idb, order, 9); // if_tsresol
        put16(&mut idb, order, 1);
        idb.extend_from_slice(&[9, 0, 0, 0]);
        put16(&mut idb, order, 0); // opt_endofopt
        put16(&mut idb, order, 0);
    }
    block(&mut out, order, 1, &idb);
    out
}

fn ticks(r: &Record, nanos: bool) -> u64 {
    if nanos {
        u64::from(r.sec) * 1_000_000_000 + u64::from(r.usec) * 1000
    } else {
        u64::from(r.sec) * 1_000_000 + u64::from(r.usec)
    }
}

/// A pcapng of the Ethernet frames: one section, one interface, enhanced
/// packet blocks, and one custom block the reader must pass over.
fn pcapng(records: &[Record], order: Order, nanos: bool) -> Vec<u8> {
    let mut out = pcapng_head(order, nanos);
    // A custom block (type 0x00000BAD): not a packet, skipped.
    block(&mut out, order, 0x0000_0BAD, &[1, 2, 3, 4]);
    for r in records {
        block(
            &mut out,
            order,
            6,
            &epb(order, 0, ticks(r, nanos), &r.frame),
        );
    }
    out
}

/// The frame with an 802.1Q tag (VLAN 42) after the MAC addresses.
fn vlan_tagged(frame: &[u8]) -> Vec<u8> {
    let mut out = frame[..12].to_vec();
    out.extend_from_slice(&0x8100u16.to_be_bytes());
    out.extend_from_slice(&42u16.to_be_bytes());
    out.extend_from_slice(&frame[12..]);
    out
}

/// The frame's IPv4 packet behind a Linux cooked (SLL) header.
fn linux_cooked(frame: &[u8]) -> Vec<u8> {
    assert_eq!(frame[12..14], [0x08, 0x00], "IPv4 over Ethernet");
    let mut out = Vec::new();
    out.extend_from_slice(&0u16.to_be_bytes()); // to us
    out.extend_from_slice(&1u16.to_be_bytes()); // ARPHRD_ETHER
    out.extend_from_slice(&6u16.to_be_bytes()); // address length
    out.extend_from_slice(&frame[6..12]); // source MAC
    out.extend_from_slice(&[0, 0]); // padding to 8
    out.extend_from_slice(&0x0800u16.to_be_bytes());
    out.extend_from_slice(&frame[14..]);
    out
}

fn frames(datagrams: &[Datagram]) -> Vec<RangeFrame> {
    let text = std::fs::read_to_string(ouster_data_dir().join(METADATA)).unwrap();
    let info = SensorInfo::from_json(&text).unwrap();
    frames_from_datagrams(&info, datagrams, |_, _| {})
        .unwrap()
        .0
}

/// Reads a written file back as `oramg mesh` does: a buffered file stream.
fn read_file(path: &std::path::Path) -> (Vec<Datagram>, PcapStats) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    read_udp(file).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_encoding_of_one_recording_gives_its_frames() {
    let original = std::fs::read(ouster_data_dir().join(RECORDING)).unwrap();
    let records = classic_records(&original);
    let dir = scratch("recordings");
    let path = dir.join("classic.pcap");
    std::fs::write(&path, &original).unwrap();
    let (want, want_stats) = read_file(&path);
    // 64 lidar packets and 11 IMU packets, one complete frame.
    assert_eq!(want.len(), 75);
    assert_eq!(want_stats.records, records.len() as u64);
    let want_frames = frames(&want);
    assert_eq!(want_frames.len(), 1);
    assert_eq!(want_frames[0].columns_received, 1024);
    // The capture's microsecond times, in ns.
    for (d, r) in want.iter().zip(&records) {
        assert_eq!(
            d.timestamp_ns,
            u64::from(r.sec) * 1_000_000_000 + u64::from(r.usec) * 1000
        );
    }

    let ethernet: Vec<Vec<u8>> = records.iter().map(|r| r.frame.clone()).collect();
    let tagged: Vec<Vec<u8>> = records.iter().map(|r| vlan_tagged(&r.frame)).collect();
    let cooked: Vec<Vec<u8>> = records.iter().map(|r| linux_cooked(&r.frame)).collect();
    let forms: [(&str, Vec<u8>); 8] = [
        (
            "rewritten.pcap",
            classic(&records, &ethernet, Order::Little, false, 1),
        ),
        (
            "big-endian.pcap",
            classic(&records, &ethernet, Order::Big, false, 1),
        ),
        (
            "nanosecond.pcap",
            classic(&records, &ethernet, Order::Little, true, 1),
        ),
        (
            "big-endian-nanosecond.pcap",
            classic(&records, &ethernet, Order::Big, true, 1),
        ),
        (
            "vlan.pcap",
            classic(&records, &tagged, Order::Little, false, 1),
        ),
        (
            "linux-cooked.pcap",
            classic(&records, &cooked, Order::Little, false, 113),
        ),
        ("microsecond.pcapng", pcapng(&records, Order::Little, false)),
        (
            "big-endian-nanosecond.pcapng",
            pcapng(&records, Order::Big, true),
        ),
    ];
    for (name, bytes) in forms {
        let path = dir.join(name);
        std::fs::write(&path, &bytes).unwrap();
        let (got, stats) = read_file(&path);
        assert_eq!(got, want, "{name}: datagrams");
        assert_eq!(stats, want_stats, "{name}: counts");
        assert_eq!(frames(&got), want_frames, "{name}: frames");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_recording_cut_inside_its_last_record_keeps_the_rest() {
    let original = std::fs::read(ouster_data_dir().join(RECORDING)).unwrap();
    let records = classic_records(&original);
    let (want, _) = read_udp(&original[..]).unwrap();
    let last = records.last().unwrap().frame.len();
    for cut in [100, last + 16 - 3] {
        let (got, stats) = read_udp(&original[..original.len() - cut]).unwrap();
        assert!(stats.truncated_last_record, "cut {cut}");
        assert_eq!(stats.records, records.len() as u64 - 1, "cut {cut}");
        assert_eq!(got[..], want[..want.len() - 1], "cut {cut}");
    }
    // The same cut in a pcapng.
    let ng = pcapng(&records, Order::Little, false);
    let (got, stats) = read_udp(&ng[..ng.len() - 100]).unwrap();
    assert!(stats.truncated_last_record);
    assert_eq!(got[..], want[..want.len() - 1]);
}

#[test]
fn snapped_and_foreign_records_are_counted() {
    let original = std::fs::read(ouster_data_dir().join(RECORDING)).unwrap();
    let records = classic_records(&original);
    let mut frames: Vec<Vec<u8>> = records.iter().map(|r| r.frame.clone()).collect();
    // An IPv6 frame, an ARP frame, an IPv4 GRE frame, and one too short
    // for its IPv4 header.
    let mut ipv6 = frames[0][..12].to_vec();
    ipv6.extend_from_slice(&0x86DDu16.to_be_bytes());
    ipv6.extend_from_slice(&[0x60, 0, 0, 0, 0, 0, 59, 64]); // no next header
    ipv6.extend_from_slice(&[0; 32]);
    let mut arp = frames[0][..12].to_vec();
    arp.extend_from_slice(&0x0806u16.to_be_bytes());
    arp.extend_from_slice(&[0, 1, 8, 0, 6, 4, 0, 1]);
    arp.extend_from_slice(&[0; 20]);
    let mut gre = frames[0][..34].to_vec();
    gre[23] = 47; // protocol GRE
    gre[16..18].copy_from_slice(&20u16.to_be_bytes()); // total length: header only
    let short = frames[0][..20].to_vec();
    frames.extend([ipv6, arp, gre, short]);
    let extra: Vec<Record> = (0..4)
        .map(|k| Record {
            sec: 1,
            usec: k,
            frame: Vec::new(),
        })
        .collect();
    let all: Vec<Record> = records.into_iter().chain(extra).collect();
    let bytes = classic(&all, &frames, Order::Little, false, 1);
    let (got, stats) = read_udp(&bytes[..]).unwrap();
    assert_eq!(got.len(), 75);
    // ARP is not IP; the IPv6 packet (no next header) and GRE are not UDP.
    assert_eq!(stats.not_ip, 1, "{stats:?}");
    assert_eq!(stats.ipv6, 1, "{stats:?}");
    assert_eq!(stats.not_udp, 2, "{stats:?}");
    assert_eq!(stats.malformed, 1, "{stats:?}");
}

#[test]
fn a_real_fragmented_capture_reassembles_in_any_order() {
    // same_ports.pcap: a LEGACY lidar packet and IMU packets, IP-fragmented
    // at a 1500-byte MTU, all on port 7502.
    let original = std::fs::read(ouster_data_dir().join("same_ports.pcap")).unwrap();
    let records = classic_records(&original);
    let (want, stats) = read_udp(&original[..]).unwrap();
    assert_eq!(stats.reassembled, 2, "{stats:?}");
    assert_eq!(stats.fragments_dropped, 0, "{stats:?}");
    assert_eq!(stats.datagrams, want.len() as u64);
    assert!(
        want.iter().any(|d| d.payload.len() == 12608),
        "the lidar packet"
    );
    // The records backwards (times kept): every datagram still arrives
    // whole; a reassembled one is stamped with its last-read fragment.
    let reversed: Vec<Record> = records
        .iter()
        .rev()
        .map(|r| Record {
            sec: r.sec,
            usec: r.usec,
            frame: r.frame.clone(),
        })
        .collect();
    let frames: Vec<Vec<u8>> = reversed.iter().map(|r| r.frame.clone()).collect();
    let (got, again) = read_udp(&classic(&reversed, &frames, Order::Little, false, 1)[..]).unwrap();
    assert_eq!(again.reassembled, 2);
    let payloads = |d: &[Datagram]| {
        let mut p: Vec<Vec<u8>> = d.iter().map(|d| d.payload.clone()).collect();
        p.sort();
        p
    };
    assert_eq!(payloads(&got), payloads(&want));
}

#[test]
fn malformed_pcapng_blocks_are_counted_and_passed_over() {
    let original = std::fs::read(ouster_data_dir().join(RECORDING)).unwrap();
    let records = classic_records(&original);
    let (want, _) = read_udp(&original[..]).unwrap();
    let order = Order::Little;
    let mut ng = pcapng_head(order, false);
    for (k, r) in records.iter().enumerate() {
        if k == 10 {
            // A packet of interface 7, never described.
            block(&mut ng, order, 6, &epb(order, 7, ticks(r, false), &r.frame));
            // A packet block whose captured length runs past the block.
            let mut bad = epb(order, 0, ticks(r, false), &r.frame[..40]);
            bad[12..16].copy_from_slice(&4000u32.to_le_bytes());
            block(&mut ng, order, 6, &bad);
        }
        block(&mut ng, order, 6, &epb(order, 0, ticks(r, false), &r.frame));
    }
    let (got, stats) = read_udp(&ng[..]).unwrap();
    assert_eq!(got, want);
    assert_eq!(stats.malformed, 2, "{stats:?}");
    assert_eq!(stats.records, records.len() as u64 + 2, "{stats:?}");
    // Not pcapng after all: a section header with a bad byte-order magic.
    let mut bad = pcapng_head(order, false);
    bad[8..12].copy_from_slice(&[1, 2, 3, 4]);
    assert!(read_udp(&bad[..]).is_err());
}

/// Six frames of the simulated gallery (16 beams × 1024 columns, legacy
/// packets) written as a fragmented 1500-MTU pcap and streamed datagram by
/// datagram through [`FrameAssembler`], as `oramg mesh` reads a recording:
/// every frame comes out complete and equal to the image that was encoded,
/// and a datagram on another port is counted, not lost.
#[test]
fn a_streamed_recording_gives_every_frame_it_holds() {
    use oramg::io::pcap::{write_udp_pcap, UdpReader};
    use oramg::scan::FrameAssembler;
    use oramg::sim::{demo::demo_rig, gallery};

    let text = std::fs::read_to_string(
        ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    let info = SensorInfo::from_json(&text).unwrap();
    let rig = demo_rig().into_valid().unwrap();
    assert_eq!((info.beams(), info.columns), (rig.beams(), rig.columns()));
    let scan = gallery::scan(&rig, &gallery::GalleryConfig::default());
    let ppd = (rig.beams() * rig.columns()) as usize;
    let donuts = rig.donuts() as usize;
    let mut payloads = Vec::new();
    for d in 0..donuts {
        let span = d * ppd..(d + 1) * ppd;
        payloads.extend(gallery::encode_packets(
            &scan.ranges[span.clone()],
            &scan.reflectivity[span],
            rig.columns(),
            rig.beams(),
            40 + d as u16,
        ));
    }
    let bytes = write_udp_pcap(&payloads, info.udp_port_lidar, 1500);
    let mut reader = UdpReader::new(&bytes[..]).unwrap();
    let mut assembler = FrameAssembler::new(&info).unwrap();
    let mut frames = Vec::new();
    let mut datagrams = 0;
    while let Some(d) = reader.next_datagram().unwrap() {
        datagrams += 1;
        frames.extend(assembler.push(&d));
        if datagrams == 10 {
            let imu = Datagram {
                dst_port: info.udp_port_lidar + 1,
                payload: vec![0; 48],
                ..d
            };
            assert!(assembler.push(&imu).is_none());
        }
    }
    let (last, stats) = assembler.finish();
    frames.extend(last);
    assert_eq!(datagrams, payloads.len());
    assert!(
        reader.stats().reassembled > 0,
        "the MTU fragments the packets"
    );
    assert_eq!(stats.datagrams_other_port, 1);
    assert_eq!((stats.frames, stats.frames_complete), (6, 6));
    assert_eq!(stats.assembler.packets as usize, payloads.len());
    for (d, f) in frames.iter().enumerate() {
        assert_eq!(f.frame_id, 40 + d as u16);
        assert_eq!(f.columns_received, rig.columns());
        // Ranges as encoded (masked to the 20-bit field, as a sensor's are).
        let expected: Vec<u32> = scan.ranges[d * ppd..(d + 1) * ppd]
            .iter()
            .map(|r| r & 0x000F_FFFF)
            .collect();
        assert_eq!(f.ranges, expected, "frame {d}");
    }
}

/// A frame is finished at its last column, not when the next frame's
/// first packet arrives: the OS-1-64 recording's one frame comes out of
/// the push of its 64th lidar packet; a late duplicate of a packet of it
/// is counted as duplicate columns, not taken as a new frame; `finish`
/// gives nothing more; and the frame is the one the batch reader gives.
#[test]
fn a_frame_is_finished_by_its_last_column() {
    let (datagrams, _) = read_file(&ouster_data_dir().join(RECORDING));
    let text = std::fs::read_to_string(ouster_data_dir().join(METADATA)).unwrap();
    let info = SensorInfo::from_json(&text).unwrap();
    let mut assembler = oramg::scan::FrameAssembler::new(&info).unwrap();
    let lidar: Vec<&Datagram> = datagrams
        .iter()
        .filter(|d| d.dst_port == info.udp_port_lidar)
        .collect();
    assert_eq!(lidar.len(), 64);
    let mut out = Vec::new();
    for (k, d) in lidar.iter().enumerate() {
        let f = assembler.push(d);
        assert_eq!(f.is_some(), k == 63, "datagram {k}");
        out.extend(f);
    }
    assert!(out[0].is_complete());
    // A duplicate of the frame's first packet, late.
    assert!(assembler.push(lidar[0]).is_none());
    let (last, stats) = assembler.finish();
    assert!(last.is_none());
    assert_eq!((stats.frames, stats.frames_complete), (1, 1));
    assert_eq!(stats.assembler.columns_duplicate, 16);
    assert_eq!(out, frames(&datagrams));
}

/// Legacy packets as the Ouster SDK writes them when it saves a scan
/// (status 0x1, its validity bit only, in every column) read as the
/// sensor's own (status 0xFFFFFFFF): the same frame; a status of 0 in
/// every column is still refused, and the diagnosis does not claim that
/// no packet was taken.
#[test]
fn sdk_written_legacy_statuses_read_like_the_sensor_s() {
    let (datagrams, _) = read_file(&ouster_data_dir().join(RECORDING));
    let text = std::fs::read_to_string(ouster_data_dir().join(METADATA)).unwrap();
    let info = SensorInfo::from_json(&text).unwrap();
    let format = info.packet_format().unwrap();
    let column = format.packet_bytes() / 16;
    let with_status = |status: u32| -> Vec<Datagram> {
        datagrams
            .iter()
            .map(|d| {
                let mut d = d.clone();
                if d.dst_port == info.udp_port_lidar {
                    for c in 0..16 {
                        let at = (c + 1) * column - 4;
                        d.payload[at..at + 4].copy_from_slice(&status.to_le_bytes());
                    }
                }
                d
            })
            .collect()
    };
    let original = frames(&datagrams);
    assert_eq!(original.len(), 1);
    assert_eq!(frames(&with_status(0x1)), original);
    let (none, stats) = frames_from_datagrams(&info, &with_status(0), |_, _| {}).unwrap();
    assert!(none.is_empty());
    let why = stats.diagnose(&info).join("\n");
    assert!(why.contains("dropped for their status"), "{why}");
    assert!(
        why.contains("64 packet(s) were taken but not one of their columns"),
        "{why}"
    );
    assert!(!why.contains("not one packet was taken"), "{why}");
}
