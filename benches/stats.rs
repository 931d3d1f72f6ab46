//! Mesh statistics after every scan: `mesh_stats` + `with_kinds` on a
//! simulated OS1-64 2048×10 scan of the gallery (6 donuts, noise, wet
//! patches, the blind cone; about 870 k triangles), on one core. The old
//! implementation (a sort of all 3T edge uses, the angles computed twice),
//! kept as `oramg::mesh::reference`, is timed in the same run, so the
//! ratio is measured under the same load.
//! `mesh_stats_by_kind` is what the pipeline runs (the angles once);
//! `mesh_topology` the edge and manifold part alone.
//!
//! `cargo bench --bench stats -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, Criterion};
use oramg::mesh::{mesh_stats, mesh_stats_by_kind, mesh_topology, reference, MeshStats};
use oramg::pipeline::run_rig;
use oramg::sim::gallery::{scan, GalleryConfig};
use oramg_core::rig::Rig;

/// The OS1-64 2048×10 scan of the gallery, meshed on the CPU: vertices,
/// triangles and the index of the first seam triangle.
fn scan_mesh() -> (Vec<[f32; 3]>, Vec<[u32; 3]>, usize) {
    let mut rig = Rig::thesis_default(64, 2048).expect("the thesis rig is valid");
    rig.min_range_mm = 300;
    let rig = rig.into_valid().expect("the thesis rig is valid");
    let frame = scan(&rig, &GalleryConfig::default());
    let run = run_rig(&rig, &frame.ranges).expect("the scan meshes");
    let first_seam = run.counts.triangles_coarse as usize;
    (
        run.executor.vertices().to_vec(),
        run.executor.triangles_out().to_vec(),
        first_seam,
    )
}

fn stats(c: &mut Criterion) {
    let (v, t, first_seam) = scan_mesh();
    let new = |v: &[[f32; 3]], t: &[[u32; 3]]| -> MeshStats {
        mesh_stats(v, t)
            .expect("the scan mesh is consistent")
            .with_kinds(v, t, |k| k >= first_seam)
    };
    let one_pass = |v: &[[f32; 3]], t: &[[u32; 3]]| -> MeshStats {
        mesh_stats_by_kind(v, t, |k| k >= first_seam).expect("the scan mesh is consistent")
    };
    // The comparison is only meaningful if both give the same answer.
    let expected = reference::with_kinds(reference::mesh_stats(&v, &t).unwrap(), &v, &t, |k| {
        k >= first_seam
    });
    assert_eq!(new(&v, &t), expected, "old and new statistics differ");
    assert_eq!(
        one_pass(&v, &t),
        expected,
        "old and one-pass statistics differ"
    );
    eprintln!(
        "stats bench mesh: {} vertices, {} triangles ({} seam)",
        v.len(),
        t.len(),
        t.len() - first_seam
    );

    let mut g = c.benchmark_group("stats_os1_64_2048x6");
    g.sample_size(20);
    g.bench_function("old_mesh_stats+with_kinds", |b| {
        b.iter(|| {
            reference::with_kinds(reference::mesh_stats(&v, &t).unwrap(), &v, &t, |k| {
                k >= first_seam
            })
        })
    });
    g.bench_function("mesh_stats+with_kinds", |b| b.iter(|| new(&v, &t)));
    g.bench_function("mesh_stats_by_kind", |b| b.iter(|| one_pass(&v, &t)));
    g.bench_function("old_topology", |b| b.iter(|| reference::topology(&v, &t)));
    g.bench_function("mesh_topology", |b| {
        b.iter(|| mesh_topology(v.len(), &t).expect("the scan mesh is consistent"))
    });
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, stats);
}
criterion_main!(group::benches);
