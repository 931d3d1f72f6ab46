//! Rig → plan → one frame: the fuzzer chooses a small rig (beams, columns,
//! donuts, motor step, offsets, range limits) and the frame's ranges.
//! Invariants: a rig either fails validation or plans; the frame's counts
//! add up (every point kept, removed, missing or out of range), the mesh
//! stays within the plan's limits, every index is a vertex, every vertex
//! finite, and executing the same frame twice gives the same mesh.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg_core::rig::{Rig, MAX_RANGE_MM};
use oramg_cpu_ref::{Executor, OwnedPlan};

fn take<const N: usize>(data: &mut &[u8]) -> [u8; N] {
    let mut out = [0u8; N];
    let n = N.min(data.len());
    out[..n].copy_from_slice(&data[..n]);
    *data = &data[n..];
    out
}

fuzz_target!(|input: &[u8]| {
    let mut data = input;
    let [b, c, d, flags] = take::<4>(&mut data);
    // Small rigs keep an execution in milliseconds.
    let beams = [8u32, 16, 32, 12][usize::from(b) % 4];
    let columns = [256u32, 512, 300][usize::from(c) % 3];
    let donuts = 1 + u32::from(d) % 6;
    let step = f64::from(i16::from_le_bytes(take::<2>(&mut data))) / 100.0;
    let Ok(mut rig) = Rig::thesis(beams, columns, donuts, step) else {
        return;
    };
    if flags & 1 != 0 {
        rig.beam_origin_offset_mm = f64::from(u16::from_le_bytes(take::<2>(&mut data))) / 10.0;
    }
    if flags & 2 != 0 {
        rig.min_range_mm = u32::from_le_bytes(take::<4>(&mut data));
        rig.max_range_mm = u32::from_le_bytes(take::<4>(&mut data));
    }
    if flags & 4 != 0 {
        rig.max_range_ratio_permille = u32::from(u16::from_le_bytes(take::<2>(&mut data)));
    }
    if flags & 8 != 0 {
        for s in rig.column_shift.iter_mut() {
            *s = i32::from(i8::from_le_bytes(take::<1>(&mut data)));
        }
    }
    if flags & 16 != 0 {
        rig.max_seam_edge_deg = f64::from(take::<1>(&mut data)[0]) / 4.0;
    }
    let Ok(valid) = rig.validate() else {
        return;
    };
    let Ok(plan) = OwnedPlan::build(&valid) else {
        return;
    };
    let points = (beams * columns * donuts) as usize;
    let mut ranges = vec![0u32; points];
    for (k, r) in ranges.iter_mut().enumerate() {
        let [lo, hi] = [data.get(2 * k).copied(), data.get(2 * k + 1).copied()];
        let raw = u32::from(lo.unwrap_or(0)) | u32::from(hi.unwrap_or(0)) << 8;
        // Some ranges up to the 20-bit limit, most near the scene.
        *r = if raw & 0x8000 != 0 {
            (raw * 31) & MAX_RANGE_MM
        } else {
            raw
        };
    }
    let h = plan.header();
    let mut executor = Executor::new(h);
    let counts = executor
        .execute(&plan.view(), &ranges)
        .expect("ranges are within the field");
    assert_eq!(counts.points_total as usize, points);
    assert_eq!(
        counts.vertices
            + counts.points_removed
            + counts.points_missing
            + counts.points_out_of_range,
        counts.points_total,
        "{counts:?}"
    );
    assert!(counts.vertices <= h.points_kept());
    let (v, t) = (
        executor.vertices().to_vec(),
        executor.triangles_out().to_vec(),
    );
    assert_eq!(v.len(), counts.vertices as usize);
    assert_eq!(
        t.len(),
        (counts.triangles_coarse + counts.triangles_seam) as usize
    );
    assert!(t.len() <= h.max_triangles() as usize);
    assert!(v.iter().flatten().all(|x| x.is_finite()));
    assert!(t.iter().flatten().all(|&i| i < counts.vertices));
    let again = executor.execute(&plan.view(), &ranges).unwrap();
    assert_eq!(again, counts);
    assert_eq!(executor.vertices(), &v[..]);
    assert_eq!(executor.triangles_out(), &t[..]);
    // A range past the 20-bit field is an error, not a wrap.
    ranges[0] = MAX_RANGE_MM + 1;
    assert!(executor.execute(&plan.view(), &ranges).is_err());
});
