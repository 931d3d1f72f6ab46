//! Registration of one pair of stations (issue 25): two demo-gallery
//! stations (16 beams × 1024 columns × 6 donuts each, the second 4 m on
//! with 10° of yaw), target built and source thinned once, then one
//! `register` from the spacing-and-gravity guess, single-threaded; and a
//! pair of the simulated long drift in its bend placed by `chain` (the
//! slide along the gallery searched). Goal: at most 1 s per pair on one
//! core of the developers' machine.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use oramg::pipeline::run_rig;
use oramg::sim::demo::demo_rig;
use oramg::sim::gallery::{scan_from, GalleryConfig, StationPose};
use oramg::traverse::register::{register, thin, RegisterConfig, Target};
use oramg::traverse::{chain, ChainConfig, Station};

fn isometry(p: &StationPose) -> Isometry3<f64> {
    p.isometry()
}

fn pair(c: &mut Criterion) {
    let rig = demo_rig().into_valid().expect("the demo rig is valid");
    let mesh = |pose: &StationPose, seed: u64| {
        let config = GalleryConfig {
            seed,
            ..GalleryConfig::default()
        };
        let frame = scan_from(&rig, &config, pose);
        let run = run_rig(&rig, &frame.ranges).expect("the demo scan meshes");
        (
            run.executor.vertices().to_vec(),
            run.executor.triangles_out().to_vec(),
        )
    };
    let b_pose = StationPose::from_yaw_pitch_roll(10.0, 1.0, -0.5, [4.0, 0.3, 0.05]);
    let (va, ta) = mesh(&StationPose::default(), 1);
    let (vb, _) = mesh(&b_pose, 2);
    let config = RegisterConfig::default();
    let target = Target::from_mesh(&va, &ta);
    let source = thin(&vb, config.sample_m);
    let guess = isometry(&StationPose::from_yaw_pitch_roll(
        0.0,
        1.0,
        -0.5,
        [4.0, 0.0, 0.0],
    ));
    let once = register(&source, &target, &guess, &config).expect("registers");
    let error = isometry(&b_pose).inverse() * once.pose;
    eprintln!(
        "pair: {} source points, {} target vertices, {} iterations, error {:.2} mm / {:.4}°",
        source.len(),
        target.len(),
        once.iterations,
        error.translation.vector.norm() * 1e3,
        error.rotation.angle().to_degrees()
    );
    let mut g = c.benchmark_group("traverse");
    g.sample_size(10);
    g.bench_function("register_demo_pair_16x1024x6", |b| {
        b.iter(|| register(&source, &target, &guess, &config).expect("registers"))
    });
    g.bench_function("target_and_thinning_16x1024x6", |b| {
        b.iter(|| {
            (
                Target::from_mesh(&va, &ta).len(),
                thin(&vb, config.sample_m).len(),
            )
        })
    });
    // A pair of the simulated long drift in its bend (stations 4 and 5 of
    // the default traverse, 8–9 m apart against the 10 m guess): the
    // gallery traced from the first, the slide along it searched (25 short
    // registrations), the second pass; the target and thinning included.
    let stations = oramg::sim::traverse::stations(&Default::default());
    type Mesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);
    let long: Vec<Mesh> = [4usize, 5]
        .iter()
        .map(|&k| {
            let config = oramg::sim::traverse::station_gallery(8.0, 11, k);
            let frame = scan_from(&rig, &config, &stations[k].pose);
            let run = run_rig(&rig, &frame.ranges).expect("the station meshes");
            (
                run.executor.vertices().to_vec(),
                run.executor.triangles_out().to_vec(),
            )
        })
        .collect();
    let pair: Vec<Station<'_>> = long
        .iter()
        .map(|(v, t)| Station {
            vertices: v,
            triangles: t,
        })
        .collect();
    let chained = chain(&pair, &ChainConfig::default()).expect("the pair registers");
    let truth = stations[4].pose.isometry().inverse() * stations[5].pose.isometry();
    let error = truth.inverse() * chained[1].pose;
    eprintln!(
        "long-drift pair: slid {:?} m, error {:.2} mm / {:.4}°",
        chained[1]
            .pair
            .as_ref()
            .and_then(|p| p.texture)
            .map(|t| t.offset_m),
        error.translation.vector.norm() * 1e3,
        error.rotation.angle().to_degrees()
    );
    g.bench_function("chain_long_drift_bend_pair_16x1024x6", |b| {
        b.iter(|| chain(&pair, &ChainConfig::default()).expect("the pair registers"))
    });
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, pair);
}
criterion_main!(group::benches);
