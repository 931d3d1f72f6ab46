//! Links oramg-core into a `#![no_std]` static library without an allocator.
#![no_std]

use core::panic::PanicInfo;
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
    let Ok(rig) = Rig::thesis(8, 256, 1, 0.0) else {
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
    match build_plan(&rig, storage) {
        Ok(h) => h.points_kept(),
        Err(_) => 0,
    }
}
