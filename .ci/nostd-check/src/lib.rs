//! Links oramg-core and oramg-cpu-ref (without its `alloc` feature) into a
//! `#![no_std]` static library without an allocator, for the host and for
//! bare metal (`thumbv7em-none-eabihf`, Cortex-M4F/M7): the whole path of a
//! firmware (rig, coarse plan, fine seams, packet format and assembler, and
//! meshing a frame) in caller memory.
#![no_std]

use core::panic::PanicInfo;
use oramg_core::cdt::{stack_needed, triangles_needed, CdtTriangle};
use oramg_core::fine::{build_seams, SeamSizes, SeamStorage};
use oramg_core::packet::{AssemblerBuffers, DonutAssembler, PacketFormat, Profile};
use oramg_core::plan::{build_plan, PlanStorage};
use oramg_core::frame::{FrameBuffers, FrameSizes};
use oramg_core::plan::{PlanRef, NO_VERTEX};
use oramg_core::rig::{Rig, THESIS_MOTOR_STEP_DEG};
use oramg_core::sphere::synthetic_sphere_ranges;

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}

const BEAMS: u32 = 8;
const COLUMNS: u32 = 256;
const DONUTS: u32 = 6;
const POINTS: usize = (BEAMS * COLUMNS * DONUTS) as usize;
/// Capacity of the fine stage's buffers: every point a gap point at most.
const GAP: usize = POINTS;

/// Seam triangles the fine stage may emit at most with these buffers.
const SEAMS: usize = 2 * GAP + 12;

/// Builds the plan of an 8-beam, 256-column, 6-donut rig (coarse and fine
/// stages) entirely in stack memory, a packet assembler, and meshes the
/// synthetic sphere with the CPU reference in caller buffers; returns the
/// mesh's triangles when they close the sphere (2 × kept points − 4), else
/// 0 (an error or a buffer too small included).
#[no_mangle]
pub extern "C" fn oramg_nostd_probe() -> u32 {
    let Ok(rig) =
        Rig::thesis(BEAMS, COLUMNS, DONUTS, THESIS_MOTOR_STEP_DEG).and_then(Rig::into_valid)
    else {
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
    let Ok(mut header) = build_plan(&rig, storage) else {
        return 0;
    };
    // The fine stage: its buffers are sized after the coarse stage; here
    // they are carved out of fixed-capacity arrays.
    let sizes = SeamSizes::for_header(&header);
    if sizes.gap_points > GAP || sizes.boundary_edges > 2 * GAP || sizes.seam_triangles > SEAMS {
        return 0;
    }
    let mut gap_ids = [0u32; GAP];
    let mut cap_ids = [0u32; GAP];
    let mut gap_local = [0u32; GAP];
    let mut order = [0u64; GAP];
    let mut edges = [[0u32; 2]; 2 * GAP];
    let mut chart = [[0i32; 2]; GAP + 3];
    let mut triangles = [CdtTriangle::default(); triangles_needed(GAP)];
    let mut vertex_triangle = [0u32; GAP + 3];
    let mut stack = [0u32; stack_needed(GAP)];
    let mut seams = [[0u32; 3]; SEAMS];
    let storage = SeamStorage {
        gap_ids: &mut gap_ids[..sizes.gap_points],
        cap_ids: &mut cap_ids[..sizes.gap_points],
        gap_local: &mut gap_local[..sizes.gap_points],
        order: &mut order[..sizes.gap_points],
        edges: &mut edges[..sizes.boundary_edges],
        chart: &mut chart[..sizes.chart_points],
        triangles: &mut triangles[..sizes.cdt_triangles],
        vertex_triangle: &mut vertex_triangle[..sizes.chart_points],
        stack: &mut stack[..sizes.stack],
        seams: &mut seams[..sizes.seam_triangles],
    };
    let Ok(seam_triangles) =
        build_seams(&rig, &mut header, &direction, &origin, &mut keep, &cells, storage)
    else {
        return 0;
    };
    // The packet format and the assembler of one donut, in caller memory too.
    let Ok(format) = PacketFormat::packed(Profile::Legacy, 16) else {
        return 0;
    };
    let mut ranges = [0u32; (COLUMNS * 16) as usize];
    let mut reflectivity = [0u16; (COLUMNS * 16) as usize];
    let mut received = [0u32; (COLUMNS / 32) as usize];
    let buffers = AssemblerBuffers {
        ranges: &mut ranges,
        reflectivity: &mut reflectivity,
        received: &mut received,
    };
    if DonutAssembler::new(buffers, COLUMNS, &format).is_err() {
        return 0;
    }
    // A frame meshed by the CPU reference, in caller memory too.
    let seams = &seams[..seam_triangles as usize];
    let Ok(plan) = PlanRef::new(&header, &direction, &origin, &keep, &cells, seams) else {
        return 0;
    };
    let mut ranges = [0u32; POINTS];
    if synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).is_err() {
        return 0;
    }
    let frame = FrameSizes::for_plan(&header);
    if frame.vertices > POINTS || frame.triangles > TRIANGLES {
        return 0;
    }
    let mut vertex_of_point = [NO_VERTEX; POINTS];
    let mut vertices = [[0f32; 3]; POINTS];
    let mut triangles = [[0u32; 3]; TRIANGLES];
    let mut out = FrameBuffers {
        vertex_of_point: &mut vertex_of_point,
        vertices: &mut vertices[..frame.vertices],
        triangles: &mut triangles[..frame.triangles],
    };
    match oramg_cpu_ref::execute_into(&plan, &ranges, &mut out) {
        Ok(c) if c.triangles() + 4 == 2 * c.vertices => c.triangles(),
        _ => 0,
    }
}

/// Output triangles the probe's frame buffers hold: the coarse candidates
/// (two per cell) and the seams.
const TRIANGLES: usize = 2 * POINTS + SEAMS;
