//! Criterion benches on the nine thesis configurations (16/32/64 beams ×
//! 1024/2048/4096 columns, 6 donuts, 33.537°), on one core:
//! `plan_coarse` (directions, keep mask, coarse candidates), `plan_build`
//! (the whole plan including the fine mesh, allocation included) and
//! `execute` (one frame on the CPU reference).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use oramg_core::plan::{build_plan, PlanSizes, PlanStorage};
use oramg_core::rig::{Rig, THESIS_CONFIGS as CONFIGS};
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};

fn plan_coarse(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan_coarse");
    g.sample_size(20);
    for (beams, columns) in CONFIGS {
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .unwrap();
        let sizes = PlanSizes::for_rig(&rig);
        let mut direction = vec![[0.0f32; 3]; sizes.points];
        let mut origin = vec![[0.0f32; 3]; sizes.points];
        let mut keep = vec![0u8; sizes.points];
        let mut cells = vec![0u8; sizes.cells];
        g.throughput(Throughput::Elements(u64::from(beams * columns * 6)));
        g.bench_function(
            BenchmarkId::from_parameter(format!("{beams}x{columns}x6")),
            |b| {
                b.iter(|| {
                    build_plan(
                        &rig,
                        PlanStorage {
                            direction: &mut direction,
                            origin: &mut origin,
                            keep: &mut keep,
                            cell_triangles: &mut cells,
                        },
                    )
                    .unwrap()
                    .points_kept()
                })
            },
        );
    }
    g.finish();
}

fn plan_build(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan_build");
    g.sample_size(20);
    for (beams, columns) in CONFIGS {
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .unwrap();
        g.throughput(Throughput::Elements(u64::from(beams * columns * 6)));
        g.bench_function(
            BenchmarkId::from_parameter(format!("{beams}x{columns}x6")),
            |b| b.iter(|| OwnedPlan::build(&rig).unwrap()),
        );
    }
    g.finish();
}

fn execute(c: &mut Criterion) {
    let mut g = c.benchmark_group("execute");
    g.sample_size(30);
    for (beams, columns) in CONFIGS {
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .unwrap();
        let plan = OwnedPlan::build(&rig).unwrap();
        let mut ranges = vec![0; plan.header().shape().points() as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
        let view = plan.view();
        let mut ex = Executor::new(plan.header());
        g.throughput(Throughput::Elements(ranges.len() as u64));
        g.bench_function(
            BenchmarkId::from_parameter(format!("{beams}x{columns}x6")),
            |b| b.iter(|| ex.execute(&view, &ranges).unwrap().triangles()),
        );
    }
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, plan_coarse, plan_build, execute);
}
criterion_main!(group::benches);
