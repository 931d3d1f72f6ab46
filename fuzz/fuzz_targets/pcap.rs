//! pcap and pcapng recordings with IPv4 reassembly: any bytes. Invariants:
//! the datagrams delivered are the ones counted, no more datagrams are
//! reassembled than fragments seen, no datagram is larger than IPv4 allows,
//! and the frame assembler over them counts every datagram (other port or
//! lidar packet).
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::UdpReader;
use oramg::scan::FrameAssembler;

/// A small legacy sensor on port 7502, so datagrams reach the assembler.
const METADATA: &str = r#"{"beam_altitude_angles": [15, 13, 11, 9, 7, 5, 3, 1, -1, -3, -5, -7, -9, -11, -13, -15],
 "beam_azimuth_angles": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
 "lidar_mode": "512x10", "prod_line": "OS-1-16"}"#;

fuzz_target!(|data: &[u8]| {
    let Ok(mut reader) = UdpReader::new(data) else {
        return;
    };
    let info = SensorInfo::from_json(METADATA).expect("the fixed metadata reads");
    let mut assembler = FrameAssembler::new(&info).expect("the fixed sensor assembles");
    let (mut delivered, mut lidar, mut frames) = (0u64, 0u64, 0u32);
    loop {
        match reader.next_datagram() {
            Ok(Some(d)) => {
                delivered += 1;
                assert!(d.payload.len() <= 65535 - 28);
                lidar += u64::from(d.dst_port == info.udp_port_lidar);
                frames += u32::from(assembler.push(&d).is_some());
            }
            Ok(None) => break,
            Err(_) => return,
        }
        // Bounded input, bounded records: the loop ends.
        assert!(delivered <= data.len() as u64);
    }
    let s = reader.stats();
    assert_eq!(s.datagrams, delivered);
    assert!(s.reassembled <= s.fragments);
    assert!(s.fragments_over_limit <= s.fragments_dropped);
    assert!(s.records <= data.len() as u64 / 16 + 1);
    let (last, scan) = assembler.finish();
    assert_eq!(scan.datagrams_other_port, delivered - lidar);
    // Every lidar-port datagram is counted once: refused for its size or
    // for another sensor's ids, or counted by the assembler (a packet
    // handed back as the first of a new frame is pushed again, so counted
    // once).
    assert_eq!(
        u64::from(scan.assembler.packets)
            + u64::from(scan.datagrams_wrong_size)
            + u64::from(scan.datagrams_other_sensor),
        lidar,
        "{scan:?}"
    );
    assert_eq!(scan.frames, frames + u32::from(last.is_some()));
    assert!(scan.frames_complete <= scan.frames);
});
