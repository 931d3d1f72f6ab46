//! Prints, as a Markdown table, the memory a plan and a frame take (the
//! core's size queries: `PlanSizes`, `SeamSizes`, `FrameSizes`) for the
//! thesis's nine Table-7 configurations and for small rigs that fit a
//! microcontroller's RAM. The README's "Bare metal" table is its output:
//! `cargo run --release --example plan_sizes`.

use oramg_core::fine::SeamSizes;
use oramg_core::frame::FrameSizes;
use oramg_core::plan::PlanSizes;
use oramg_core::rig::{Rig, THESIS_CONFIGS, THESIS_DONUTS, THESIS_MOTOR_STEP_DEG};
use oramg_cpu_ref::OwnedPlan;

/// Bytes a firmware holds for one rig: kept for good (plan tables, seam
/// list, one frame's buffers) and only while planning (fine-stage scratch).
struct Footprint {
    plan_tables: usize,
    seams: usize,
    scratch: usize,
    frame: usize,
}

fn footprint(
    beams: u32,
    columns: u32,
    donuts: u32,
) -> Result<Footprint, Box<dyn std::error::Error>> {
    let rig = Rig::thesis(beams, columns, donuts, THESIS_MOTOR_STEP_DEG)?.into_valid()?;
    let plan = OwnedPlan::build(&rig)?;
    let seams = SeamSizes::for_header(plan.header());
    let frame = FrameSizes::for_plan(plan.header());
    Ok(Footprint {
        plan_tables: PlanSizes::for_rig(&rig).bytes(),
        seams: seams.seam_bytes(),
        scratch: seams.scratch_bytes(),
        // Ranges and the point → vertex table (4 bytes per point), vertices
        // (3 × f32) and triangles (3 × u32).
        frame: 8 * frame.points + 12 * frame.vertices + 12 * frame.triangles,
    })
}

fn kib(bytes: usize) -> String {
    format!("{:.1}", bytes as f64 / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("| rig (beams × columns × donuts) | points | plan tables KiB | seam list KiB | frame KiB | kept in RAM KiB | planning scratch KiB |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let small = [(8, 256, 2), (8, 256, 3), (16, 256, 3)];
    let thesis = THESIS_CONFIGS.map(|(b, c)| (b, c, THESIS_DONUTS));
    for (beams, columns, donuts) in small.into_iter().chain(thesis) {
        let f = footprint(beams, columns, donuts)?;
        println!(
            "| {beams} × {columns} × {donuts} | {} | {} | {} | {} | {} | {} |",
            beams * columns * donuts,
            kib(f.plan_tables),
            kib(f.seams),
            kib(f.frame),
            kib(f.plan_tables + f.seams + f.frame),
            kib(f.scratch)
        );
    }
    Ok(())
}
