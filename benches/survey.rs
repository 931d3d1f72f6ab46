//! The watertight stage on the demo scan (16 beams × 1024 columns × 6
//! donuts, 108 k triangles, wet patches, shadows and the blind cone): one
//! call of `close_mesh`, single-threaded. Goal: at most 5 ms.

use criterion::{criterion_group, criterion_main, Criterion};
use oramg::pipeline::run_rig;
use oramg::sim::demo::demo_rig;
use oramg::sim::gallery::{scan, GalleryConfig};
use oramg::survey::close::{close_mesh, CloseConfig};

fn watertight(c: &mut Criterion) {
    let rig = demo_rig().into_valid().expect("the demo rig is valid");
    let frame = scan(&rig, &GalleryConfig::default());
    let run = run_rig(&rig, &frame.ranges).expect("the demo scan meshes");
    let (v, t) = (run.executor.vertices(), run.executor.triangles_out());
    let mut g = c.benchmark_group("survey");
    g.sample_size(50);
    g.bench_function("close_demo_16x1024x6", |b| {
        b.iter(|| {
            let closed = close_mesh(v, t, &CloseConfig::default()).expect("closes");
            assert_eq!(closed.report.caps_added, 1);
            closed
        })
    });
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, watertight);
}
criterion_main!(group::benches);
