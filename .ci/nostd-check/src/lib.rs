//! Links oramg-core into a `#![no_std]` static library without an allocator.
#![no_std]

use core::panic::PanicInfo;
use oramg_core::packet::{AssemblerBuffers, DonutAssembler, PacketFormat, Profile};
use oramg_core::plan::{build_plan, PlanStorage};
use oramg_core::rig::Rig;

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

const POINTS: usize = 8 * 256;

/// Builds a small plan entirely in caller (static) memory; returns the kept
/// point count, or 0 on error.
#[no_mangle]
pub extern "C" fn oramg_nostd_probe() -> u32 {
    let Ok(rig) = Rig::thesis(8, 256, 1, 0.0).and_then(Rig::into_valid) else {
        return 0;
    };
    let mut direction = [[0f32; 3]; POINTS];
    let mut origin = [[0f32; 3]; POINTS];
    let mut keep = [0u8; POINTS];
    let mut cells = [0u8; POINTS];
    let storage = PlanStorage {
        direction: &mut direction,
        origin: &mut origin,
        keep: &mut keep,
        cell_triangles: &mut cells,
    };
    let kept = match build_plan(&rig, storage) {
        Ok(h) => h.points_kept(),
        Err(_) => return 0,
    };
    // The packet format and the assembler, in caller memory too.
    let Ok(format) = PacketFormat::packed(Profile::Legacy, 16) else {
        return 0;
    };
    let mut ranges = [0u32; 256 * 16];
    let mut reflectivity = [0u16; 256 * 16];
    let mut received = [0u32; 8];
    let buffers = AssemblerBuffers {
        ranges: &mut ranges,
        reflectivity: &mut reflectivity,
        received: &mut received,
    };
    match DonutAssembler::new(buffers, 256, &format) {
        Ok(_) => kept,
        Err(_) => 0,
    }
}
