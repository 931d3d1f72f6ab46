//! `oramg bench --backend cpu`: the CPU reference on the nine thesis
//! configurations (plan build once per rig, then frames), beside the
//! thesis's RTX 2070 times. The GPU table is in [`crate::gpu`] (feature
//! `cuda`).

use std::time::Instant;

use oramg_core::rig::{Rig, THESIS_CONFIGS};
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};

/// Thesis Table 7 total times on the RTX 2070, ms, beams-major (64×4096
/// from the text: 21.7 ms).
pub const THESIS_RTX2070_MS: [f64; 9] = [
    1.630545, 3.478869, 6.255273, 3.013435, 6.385485, 12.101261, 5.649737, 11.546504, 21.7,
];

/// The median of `v` (the upper one for even lengths); 0 when empty.
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One CPU bench row: medians over the runs, ms.
#[derive(Clone, Copy, Debug, Default)]
pub struct CpuBenchRow {
    /// Beams.
    pub beams: u32,
    /// Columns.
    pub columns: u32,
    /// Plan build, fine mesh and allocation included.
    pub plan_ms: f64,
    /// One frame of the synthetic sphere: ranges → compacted mesh.
    pub frame_ms: f64,
    /// Vertices of that frame.
    pub vertices: u32,
    /// Triangles of that frame.
    pub triangles: u32,
}

/// Times the CPU reference on the nine configurations, `runs` plan builds
/// and `runs` frames each (on the calling thread), reporting each
/// configuration on stderr as it finishes.
pub fn bench_cpu(runs: usize) -> Result<Vec<CpuBenchRow>, String> {
    let runs = runs.max(1);
    let mut rows = Vec::new();
    for (beams, columns) in THESIS_CONFIGS {
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .map_err(|e| e.to_string())?;
        let mut plan_ms = Vec::new();
        let mut plan = None;
        for _ in 0..runs {
            let t = Instant::now();
            let p = OwnedPlan::build(&rig).map_err(|e| e.to_string())?;
            plan_ms.push(t.elapsed().as_secs_f64() * 1e3);
            plan = Some(p);
        }
        let plan = plan.ok_or("no plan")?;
        let view = plan.view();
        let mut ranges = vec![0; plan.header().shape().points() as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).map_err(|e| e.to_string())?;
        let mut ex = Executor::new(plan.header());
        let mut frame_ms = Vec::new();
        let mut counts = None;
        for _ in 0..runs {
            let t = Instant::now();
            let c = ex.execute(&view, &ranges).map_err(|e| e.to_string())?;
            frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
            counts = Some(c);
        }
        let c = counts.ok_or("no frame")?;
        let row = CpuBenchRow {
            beams,
            columns,
            plan_ms: median(plan_ms),
            frame_ms: median(frame_ms),
            vertices: c.vertices,
            triangles: c.triangles(),
        };
        eprintln!(
            "bench {beams}×{columns}×6: plan {:.3} ms, frame {:.3} ms",
            row.plan_ms, row.frame_ms
        );
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_takes_the_middle() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(Vec::new()), 0.0);
    }
}
