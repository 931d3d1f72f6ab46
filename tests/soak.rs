//! The corrupted-stream soak (issue 16): a long stream of legacy lidar
//! packets with random loss, duplication, reordering, truncation and bit
//! flips, assembled frame by frame. Every frame: each packet is counted
//! once and each column of a taken packet once by reason, exactly as an
//! independent model of the damage predicts; the image equals a clean
//! assembly of the columns that survived, and so does its mesh; memory
//! stays flat.
//!
//! Ignored by default (it is long): `cargo test --release --test tests soak:: --
//! --ignored`; `ORAMG_SOAK_FRAMES` (default 100000) and
//! `ORAMG_SOAK_SECONDS` (a time bound, for CI) set its length.

use std::time::{Duration, Instant};

use oramg_core::packet::{
    AssemblerBuffers, AssemblerStats, DonutAssembler, PacketFormat, Profile, Push,
};
use oramg_core::rig::{Rig, MAX_RANGE_MM};
use oramg_cpu_ref::{Executor, OwnedPlan};

const BEAMS: usize = 16;
const COLUMNS: usize = 512;
const PACKETS: usize = COLUMNS / 16;
const COLUMN_BYTES: usize = 16 + 12 * BEAMS + 4;
const PACKET_BYTES: usize = 16 * COLUMN_BYTES;

/// xorshift64*: reproducible, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    /// True with probability `permille` / 1000.
    fn chance(&mut self, permille: u64) -> bool {
        self.below(1000) < permille
    }
}

/// A clean legacy packet of frame `frame`, columns `first..first + 16`.
fn packet(rng: &mut Rng, frame: u16, first: usize) -> Vec<u8> {
    let mut p = vec![0u8; PACKET_BYTES];
    for i in 0..16 {
        let col = &mut p[i * COLUMN_BYTES..(i + 1) * COLUMN_BYTES];
        let m = (first + i) as u16;
        col[8..10].copy_from_slice(&m.to_le_bytes());
        col[10..12].copy_from_slice(&frame.to_le_bytes());
        col[12..16].copy_from_slice(&(u32::from(m) * (90112 / COLUMNS as u32)).to_le_bytes());
        for b in 0..BEAMS {
            // A scene with holes: about 3 % no return.
            let r = if rng.chance(30) {
                0
            } else {
                2000 + rng.below(8000) as u32
            };
            col[16 + 12 * b..20 + 12 * b].copy_from_slice(&r.to_le_bytes());
            col[20 + 12 * b..22 + 12 * b].copy_from_slice(&(rng.below(256) as u16).to_le_bytes());
        }
        col[COLUMN_BYTES - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    }
    p
}

/// The stream of one frame after the damage, and what the damage predicts.
struct Damaged {
    packets: Vec<Vec<u8>>,
    truncated: u32,
}

fn damage(rng: &mut Rng, clean: Vec<Vec<u8>>) -> Damaged {
    let mut packets = Vec::with_capacity(clean.len() + 4);
    let mut truncated = 0;
    for mut p in clean {
        if rng.chance(20) {
            continue; // lost
        }
        if rng.chance(20) {
            // Bit flips in one column: a range or reflectivity bit, or the
            // status word.
            for _ in 0..1 + rng.below(3) {
                let c = rng.below(16) as usize * COLUMN_BYTES;
                let at = if rng.chance(300) {
                    c + COLUMN_BYTES - 4 + rng.below(4) as usize
                } else {
                    c + 16 + rng.below(12 * BEAMS as u64) as usize
                };
                p[at] ^= 1 << rng.below(8);
            }
        }
        if rng.chance(10) {
            // Cut (or one byte too long): rejected whole.
            let len = if rng.chance(100) {
                PACKET_BYTES + 1
            } else {
                rng.below(PACKET_BYTES as u64) as usize
            };
            p.resize(len, 0xEE);
            truncated += 1;
        }
        let dup = rng.chance(20);
        packets.push(p);
        if dup {
            packets.push(packets.last().unwrap().clone());
            truncated += u32::from(packets.last().unwrap().len() != PACKET_BYTES);
        }
    }
    // Reordering inside the frame: a few swaps.
    for _ in 0..rng.below(4) {
        if packets.len() > 1 {
            let (a, b) = (
                rng.below(packets.len() as u64),
                rng.below(packets.len() as u64),
            );
            packets.swap(a as usize, b as usize);
        }
    }
    Damaged { packets, truncated }
}

/// The model: what an assembler must make of `packets` (one frame): per
/// column the first intact, valid copy; the counts by reason.
struct Expected {
    image: Vec<Option<[u8; COLUMN_BYTES]>>,
    bad_status: u32,
    duplicate: u32,
}

fn expect(packets: &[Vec<u8>]) -> Expected {
    let mut e = Expected {
        image: vec![None; COLUMNS],
        bad_status: 0,
        duplicate: 0,
    };
    for p in packets.iter().filter(|p| p.len() == PACKET_BYTES) {
        for col in p.chunks_exact(COLUMN_BYTES) {
            if col[COLUMN_BYTES - 4..] != [0xFF; 4] {
                e.bad_status += 1;
                continue;
            }
            let m = usize::from(u16::from_le_bytes([col[8], col[9]]));
            match &mut e.image[m] {
                Some(_) => e.duplicate += 1,
                slot => *slot = Some(col.try_into().unwrap()),
            }
        }
    }
    e
}

/// The clean assembly of the surviving columns: fresh packets, in order,
/// the columns that did not survive sent as invalid.
fn clean_packets(e: &Expected, frame: u16) -> Vec<Vec<u8>> {
    (0..PACKETS)
        .map(|k| {
            let mut p = vec![0u8; PACKET_BYTES];
            for i in 0..16 {
                let m = k * 16 + i;
                let col = &mut p[i * COLUMN_BYTES..(i + 1) * COLUMN_BYTES];
                match &e.image[m] {
                    Some(c) => col.copy_from_slice(c),
                    None => {
                        col[8..10].copy_from_slice(&(m as u16).to_le_bytes());
                        col[10..12].copy_from_slice(&frame.to_le_bytes());
                    }
                }
            }
            p
        })
        .collect()
}

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .expect("/proc/self/status has VmRSS (Linux)")
}

fn delta(a: &AssemblerStats, b: &AssemblerStats) -> [u32; 7] {
    [
        a.packets - b.packets,
        a.packets_rejected - b.packets_rejected,
        a.columns_placed - b.columns_placed,
        a.columns_bad_status - b.columns_bad_status,
        a.columns_bad_measurement_id - b.columns_bad_measurement_id,
        a.columns_duplicate - b.columns_duplicate,
        a.columns_other_frame - b.columns_other_frame,
    ]
}

#[test]
#[ignore = "long: run with --ignored (CI runs it for a bounded time)"]
fn a_corrupted_stream_loses_nothing_uncounted() {
    let frames: u64 = std::env::var("ORAMG_SOAK_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let limit = std::env::var("ORAMG_SOAK_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(Duration::MAX, Duration::from_secs);
    let format = PacketFormat::packed(Profile::Legacy, BEAMS).unwrap();
    let rig = Rig::thesis(BEAMS as u32, COLUMNS as u32, 1, 0.0)
        .and_then(Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let (mut damaged_exec, mut clean_exec) =
        (Executor::new(plan.header()), Executor::new(plan.header()));
    let (n, words) = AssemblerBuffers::sizes(COLUMNS as u32, &format);
    let (mut ranges, mut reflectivity, mut received) =
        (vec![0u32; n], vec![0u16; n], vec![0u32; words]);
    let (mut clean_r, mut clean_f, mut clean_m) = (vec![0u32; n], vec![0u16; n], vec![0u32; words]);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let started = Instant::now();
    let mut rss_start = 0;
    let (mut total_packets, mut total_columns_placed, mut done) = (0u64, 0u64, 0u64);
    let mut a = DonutAssembler::new(
        AssemblerBuffers {
            ranges: &mut ranges,
            reflectivity: &mut reflectivity,
            received: &mut received,
        },
        COLUMNS as u32,
        &format,
    )
    .unwrap();
    for f in 0..frames {
        if started.elapsed() > limit {
            break;
        }
        if f == 1000 {
            rss_start = rss_kib();
        }
        let frame = f as u16;
        let clean: Vec<Vec<u8>> = (0..PACKETS)
            .map(|k| packet(&mut rng, frame, 16 * k))
            .collect();
        let d = damage(&mut rng, clean);
        let want = expect(&d.packets);
        let before = a.stats();
        a.start_frame();
        for p in &d.packets {
            match a.push(p) {
                Push::NewFrame { .. } => panic!("frame {f}: a packet of this frame handed back"),
                Push::Taken | Push::Rejected(_) => {}
            }
        }
        let got = delta(&a.stats(), &before);
        let pushed = d.packets.len() as u32;
        let placed = want.image.iter().filter(|c| c.is_some()).count() as u32;
        // [packets, rejected, placed, bad status, bad id, duplicate, other frame]
        assert_eq!(
            got,
            [
                pushed,
                d.truncated,
                placed,
                want.bad_status,
                0,
                want.duplicate,
                0
            ],
            "frame {f}"
        );
        assert_eq!(
            got[2] + got[3] + got[4] + got[5] + got[6],
            16 * (got[0] - got[1]),
            "frame {f}"
        );
        assert_eq!(a.columns_received(), placed);
        total_packets += u64::from(pushed);
        total_columns_placed += u64::from(placed);

        // The clean assembly of the surviving columns.
        let mut c = DonutAssembler::new(
            AssemblerBuffers {
                ranges: &mut clean_r,
                reflectivity: &mut clean_f,
                received: &mut clean_m,
            },
            COLUMNS as u32,
            &format,
        )
        .unwrap();
        for p in clean_packets(&want, frame) {
            assert_eq!(c.push(&p), Push::Taken);
        }
        assert_eq!(c.columns_received(), placed);
        assert!(
            a.ranges() == c.ranges() && a.reflectivity() == c.reflectivity(),
            "frame {f}: images differ"
        );
        assert!(a.ranges().iter().all(|&r| r <= MAX_RANGE_MM));
        // … and its mesh.
        let mine = damaged_exec.execute(&plan.view(), a.ranges()).unwrap();
        let theirs = clean_exec.execute(&plan.view(), c.ranges()).unwrap();
        assert_eq!(mine, theirs, "frame {f}");
        assert!(
            damaged_exec.vertices() == clean_exec.vertices()
                && damaged_exec.triangles_out() == clean_exec.triangles_out()
        );
        assert_eq!(
            mine.vertices + mine.points_removed + mine.points_missing + mine.points_out_of_range,
            mine.points_total
        );
        done = f + 1;
    }
    let rss_end = rss_kib();
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "soak: {done} frames in {secs:.1} s ({:.0} frames/s), {total_packets} packets, {total_columns_placed} columns placed; \
         RSS {rss_start} KiB at frame 1000, {rss_end} KiB at the end",
        done as f64 / secs
    );
    assert!(done >= 1000 || started.elapsed() > limit, "too few frames");
    if done > 1000 {
        assert!(
            rss_end <= rss_start + 4096,
            "memory grew: {rss_start} → {rss_end} KiB"
        );
    }
}
