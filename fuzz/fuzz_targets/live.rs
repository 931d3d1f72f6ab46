//! The live receiver's datagram handling (issue 16, once `oramg live`
//! exists): a stream of datagrams on the lidar port, the IMU port and
//! others, chosen by the fuzzer, through packet-loss accounting and motor
//! synchronisation (gyro, schedule, every complete frame), and motor
//! controller lines through the external synchroniser. Invariants: every
//! datagram is counted once (IMU taken or bad, or a lidar or other-port
//! datagram of the frame assembler); donuts ≤ frames ≤ lidar datagrams;
//! each donut's frame is complete and its index within the scan; lost
//! packets are bounded by the frame ids seen; controller lines parse or
//! fail without panicking, and the external synchroniser never takes more
//! donuts than frames.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::Datagram;
use oramg::live::PacketLoss;
use oramg::motor::{DonutStream, ExternalSync, ImuSync, MotorEvent, MotorMethod, MotorSchedule};

/// A small legacy sensor (16 × 512 at 10 Hz) on 7502, its IMU on 7503.
const METADATA: &str = r#"{"beam_altitude_angles": [15, 13, 11, 9, 7, 5, 3, 1, -1, -3, -5, -7, -9, -11, -13, -15],
 "beam_azimuth_angles": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
 "lidar_mode": "512x10", "prod_line": "OS-1-16"}"#;
const LIDAR_PORT: u16 = 7502;
const IMU_PORT: u16 = 7503;
/// The legacy lidar packet of 16 columns of 16 pixels.
const LIDAR_BYTES: usize = 16 * (16 + 12 * 16 + 4);

/// Splits the input into datagrams: a tag byte (port and how the payload
/// is made), a length, and the payload (bytes of the input, or a lidar
/// packet of the fixed size with the fuzzer's header bytes).
fn datagrams(data: &[u8]) -> (Vec<Datagram>, &[u8]) {
    let mut out = Vec::new();
    let mut at = 0usize;
    let mut t_ns = 1_000_000_000u64;
    while at + 3 <= data.len() && out.len() < 4096 {
        let tag = data[at];
        let len = usize::from(u16::from_le_bytes([data[at + 1], data[at + 2]]));
        at += 3;
        if tag == 0xFF {
            break; // the rest are controller lines
        }
        let port = match tag & 3 {
            0 | 1 => LIDAR_PORT,
            2 => IMU_PORT,
            _ => 9000,
        };
        let payload = if tag & 4 != 0 && port == LIDAR_PORT {
            // A packet of the right size: the fuzzer's bytes at its start,
            // zeros after, so headers and status words get explored.
            let take = len.min(data.len() - at).min(LIDAR_BYTES);
            let mut p = vec![0u8; LIDAR_BYTES];
            p[..take].copy_from_slice(&data[at..at + take]);
            at += take;
            p
        } else {
            let take = len.min(data.len() - at);
            let p = data[at..at + take].to_vec();
            at += take;
            p
        };
        t_ns += u64::from(tag >> 3) * 1_000_000;
        out.push(Datagram {
            timestamp_ns: t_ns,
            src_port: 1234,
            dst_port: port,
            payload,
        });
    }
    (out, &data[at.min(data.len())..])
}

fuzz_target!(|data: &[u8]| {
    let info = SensorInfo::from_json(METADATA).expect("the fixed metadata reads");
    let (stream, lines) = datagrams(data);
    let lidar = stream.iter().filter(|d| d.dst_port == LIDAR_PORT).count() as u64;
    let imu = stream.iter().filter(|d| d.dst_port == IMU_PORT).count() as u64;

    // Packet loss from (frame_id, measurement_id) of lidar-port datagrams
    // long enough to carry them.
    let mut loss = PacketLoss::new(512);
    let mut frame_ids = Vec::new();
    for d in stream.iter().filter(|d| d.dst_port == LIDAR_PORT) {
        if d.payload.len() >= 12 {
            let mid = u16::from_le_bytes([d.payload[8], d.payload[9]]);
            let fid = u16::from_le_bytes([d.payload[10], d.payload[11]]);
            frame_ids.push(fid);
            loss.observe(fid, mid);
        }
    }
    // At most a whole wrap of frame ids per packet seen, of 32 packets.
    let seen = frame_ids.len() as u64;
    assert!(loss.packets_out_of_order <= seen);
    assert!(loss.frames_lost <= seen * 0x8000);
    assert!(loss.packets_lost <= seen * (0x8000 * 32 + 4096));

    let schedule = || MotorSchedule::new(vec![0.0, 33.537, 67.074], 90.0, 0.2, 0.3, 0.1);
    let methods = [
        MotorMethod::Imu(ImuSync::with_axis([0.0, 0.0, 1.0])),
        MotorMethod::Schedule,
        MotorMethod::EveryCompleteFrame,
    ];
    for method in methods {
        let schedule = schedule().expect("the fixed schedule is valid");
        let mut s = DonutStream::new(&info, IMU_PORT, method, schedule)
            .expect("the fixed sensor assembles");
        let mut donuts = Vec::new();
        for d in &stream {
            donuts.extend(s.push(d));
        }
        let (rest, scan, motor) = s.finish();
        donuts.extend(rest);
        assert_eq!(
            motor.imu_packets + motor.imu_packets_bad + motor.imu_packets_out_of_order,
            imu
        );
        assert_eq!(
            u64::from(scan.assembler.packets)
                + u64::from(scan.datagrams_wrong_size)
                + u64::from(scan.datagrams_other_sensor),
            lidar,
            "{scan:?}"
        );
        // IMU datagrams go to the synchroniser, the rest to the assembler.
        assert_eq!(
            u64::from(scan.datagrams_other_port),
            stream.len() as u64 - lidar - imu
        );
        assert!(u64::from(scan.frames) <= lidar);
        assert!(motor.frames <= u64::from(scan.frames));
        assert_eq!(motor.donuts, donuts.len() as u64);
        assert!(motor.donuts <= motor.frames);
        for d in &donuts {
            assert!(d.frame.frame.is_complete());
            assert!(d.index < 3, "{}", d.index);
            assert!(d.angle_deg.is_finite());
        }
        assert!(motor.max_angle_error_deg.is_finite());
    }

    // Controller lines: any text; what parses drives the synchroniser,
    // which without frames takes no donut.
    let mut sync = ExternalSync::new(3);
    let mut at_ns = 0u64;
    for line in String::from_utf8_lossy(lines).lines().take(4096) {
        at_ns += 1_000_000;
        if let Ok(e) = MotorEvent::parse(line) {
            if let MotorEvent::Settled { deg, .. } = e {
                assert!(deg.is_finite(), "{line:?}");
            }
            sync.event(e, at_ns);
        }
    }
    assert_eq!(sync.stats().donuts, 0);
    assert!(sync.stats().warnings.len() <= oramg::motor::MAX_WARNINGS);
});
