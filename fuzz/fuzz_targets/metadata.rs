//! Sensor metadata, both forms (legacy flat and nested), and beam tables:
//! any text. Invariants of what is accepted: the column count is a power of
//! two within the rig limits, the beams fit the pixels, every angle is
//! finite, the packet format is valid, and a frame assembler can be sized
//! from it (bounded memory).
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::metadata::{BeamTable, SensorInfo};
use oramg::scan::FrameAssembler;
use oramg_core::rig::{MAX_BEAMS, MAX_COLUMNS, MIN_COLUMNS};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(info) = SensorInfo::from_json(text) {
        assert!(
            (MIN_COLUMNS..=MAX_COLUMNS).contains(&info.columns) && info.columns.is_power_of_two()
        );
        assert!(info.frequency_hz > 0);
        let beams = info.beams() as usize;
        assert!(beams >= 1 && beams <= MAX_BEAMS && beams <= info.pixels_per_column);
        assert_eq!(info.azimuth_deg.len(), beams);
        assert_eq!(info.pixel_shift_by_row.len(), beams);
        assert!(info
            .elevation_deg
            .iter()
            .chain(&info.azimuth_deg)
            .all(|a| a.is_finite()));
        assert!(info.beam_origin_offset_mm.is_finite());
        let format = info
            .packet_format()
            .expect("accepted metadata has a valid format");
        assert_eq!(format.beams() as usize, beams);
        FrameAssembler::new(&info).expect("accepted metadata can be assembled");
        // The rig may still be refused (e.g. beams not a power of two), but
        // never with a panic.
        let _ = info.rig(&[0.0, 33.5]).map(|r| r.validate());
    }
    if let Ok(table) = BeamTable::from_json(text) {
        assert!(table.beams() <= 4096 || matches!(table, BeamTable::Elevations(_)));
        let _ = table.rig(1024, &[0.0]).map(|r| r.validate());
    }
});
