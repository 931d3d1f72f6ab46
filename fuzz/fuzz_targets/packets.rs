//! Packet views and the donut assembler, for every profile the core reads
//! (`Profile::ALL`), every pixel count and the 16-in-64 channel map: the
//! fuzzer chooses the format, the column count and a stream of packets
//! (exact lengths, cut or padded ones). Invariants: every push is counted
//! once (taken, rejected, or handed back as the next frame), every column
//! of a taken packet is counted once by reason, the received mask agrees
//! with the columns received, ranges stay within the 20-bit field and
//! columns never received stay 0.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg_core::packet::{
    AssemblerBuffers, ChannelMap, DonutAssembler, PacketFormat, Profile, Push, PIXELS_PER_COLUMN,
};
use oramg_core::rig::MAX_RANGE_MM;

fuzz_target!(|data: &[u8]| {
    let Some((&[choice, cols, map], mut rest)) = data.split_first_chunk::<3>().map(|(a, r)| (a, r))
    else {
        return;
    };
    let profile = Profile::ALL[usize::from(choice) % Profile::ALL.len()];
    let pixels = PIXELS_PER_COLUMN[usize::from(choice >> 4) % PIXELS_PER_COLUMN.len()];
    let channels = if map & 1 == 1 && pixels == 64 {
        ChannelMap {
            beams: 16,
            offset: 3,
            stride: 4,
        }
    } else {
        ChannelMap {
            beams: pixels as u32,
            offset: 0,
            stride: 1,
        }
    };
    // Any column count the assembler takes, small ones most often.
    let columns = [256u32, 512, 1024, 2048, 16, 48, 1, 100][usize::from(cols) % 8];
    let Ok(format) = PacketFormat::new(profile, pixels, 16, channels) else {
        return;
    };
    let (n, words) = AssemblerBuffers::sizes(columns, &format);
    let (mut ranges, mut reflectivity, mut received) =
        (vec![0u32; n], vec![0u16; n], vec![0u32; words]);
    let mut a = DonutAssembler::new(
        AssemblerBuffers {
            ranges: &mut ranges,
            reflectivity: &mut reflectivity,
            received: &mut received,
        },
        columns,
        &format,
    )
    .expect("the buffers have the sizes asked for");
    let bytes = format.packet_bytes();
    let (mut pushes, mut handed_back) = (0u32, 0u32);
    while let Some((&ctrl, tail)) = rest.split_first() {
        // ctrl: high bit set → a length off by the low bits; else exact.
        let len = if ctrl & 0x80 != 0 {
            bytes.saturating_sub(usize::from(ctrl & 0x3F)) + usize::from(ctrl & 0x40 != 0)
        } else {
            bytes
        };
        let take = len.min(tail.len());
        let mut packet = tail[..take].to_vec();
        packet.resize(len, 0);
        rest = &tail[take..];
        pushes += 1;
        let before = a.stats();
        match a.push(&packet) {
            Push::Taken => assert_eq!(a.stats().packets, before.packets + 1),
            Push::Rejected(_) => {
                assert_ne!(len, bytes, "a packet of the right length is never rejected");
                assert_eq!(a.stats().packets_rejected, before.packets_rejected + 1);
            }
            Push::NewFrame { finished, next } => {
                assert_ne!(finished, next);
                assert_eq!(
                    a.stats().packets,
                    before.packets,
                    "handed back, not counted"
                );
                handed_back += 1;
                if ctrl & 0x20 != 0 {
                    a.start_frame();
                    assert_eq!(a.columns_received(), 0);
                }
            }
        }
        let s = a.stats();
        let taken = s.packets - s.packets_rejected;
        assert_eq!(
            s.columns_placed
                + s.columns_bad_status
                + s.columns_bad_measurement_id
                + s.columns_duplicate
                + s.columns_other_frame,
            16 * taken,
            "{s:?}"
        );
        assert!(a.columns_received() <= columns);
        assert!(s.columns_out_of_order <= s.columns_placed);
        assert!(s.columns_encoder_mismatch <= s.columns_placed);
    }
    let s = a.stats();
    assert_eq!(s.packets + handed_back, pushes);
    let in_frame = a.columns_received();
    drop(a);
    let marked: u32 = received.iter().map(|w| w.count_ones()).sum();
    assert_eq!(marked, in_frame);
    let beams = format.beams() as usize;
    for c in 0..columns as usize {
        let got = received[c / 32] >> (c % 32) & 1 == 1;
        for b in 0..beams {
            let r = ranges[c * beams + b];
            assert!(r <= MAX_RANGE_MM);
            if !got {
                assert_eq!(r, 0);
                assert_eq!(reflectivity[c * beams + b], 0);
            }
        }
    }
});
