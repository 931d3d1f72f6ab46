//! Mesh statistics after every scan: `mesh_stats` + `with_kinds` on a
//! simulated OS1-64 2048×10 scan of the gallery (6 donuts, noise, wet
//! patches, the blind cone; about 870 k triangles), on one core. The old
//! implementation (a sort of all 3T edge uses, three `acos` per triangle,
//! the angles computed twice) is copied below as `old_mesh_stats` and
//! timed in the same run, so the ratio is measured under the same load.
//! `mesh_stats_by_kind` is what the pipeline runs (the angles once);
//! `mesh_topology` the edge and manifold part alone.
//!
//! `cargo bench --bench stats -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, Criterion};
use oramg::mesh::{mesh_stats, mesh_stats_by_kind, mesh_topology, MeshStats};
use oramg::pipeline::run_rig;
use oramg::sim::gallery::{scan, GalleryConfig};
use oramg_core::rig::Rig;

/// The old implementation, verbatim but for the names: the baseline.
mod old {
    use oramg::mesh::{AngleQuality, MeshStats};

    fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    fn norm(a: [f64; 3]) -> f64 {
        dot(a, a).sqrt()
    }
    fn widen(v: [f32; 3]) -> [f64; 3] {
        [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
    }

    fn min_angle_deg(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> f64 {
        let (a, b, c) = (widen(a), widen(b), widen(c));
        let angle = |p: [f64; 3], q: [f64; 3], r: [f64; 3]| {
            let (u, v) = (sub(q, p), sub(r, p));
            let (nu, nv) = (norm(u), norm(v));
            if nu == 0.0 || nv == 0.0 {
                return 0.0;
            }
            (dot(u, v) / (nu * nv)).clamp(-1.0, 1.0).acos().to_degrees()
        };
        angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
    }

    fn angle_quality(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> AngleQuality {
        let mut mins: Vec<f64> = triangles
            .iter()
            .map(|t| {
                min_angle_deg(
                    vertices[t[0] as usize],
                    vertices[t[1] as usize],
                    vertices[t[2] as usize],
                )
            })
            .collect();
        if mins.is_empty() {
            return AngleQuality::default();
        }
        mins.sort_unstable_by(f64::total_cmp);
        let pick = |q: f64| mins[((mins.len() - 1) as f64 * q).round() as usize];
        AngleQuality {
            triangles: mins.len(),
            p1_deg: pick(0.01),
            median_deg: pick(0.5),
        }
    }

    /// The old topology part alone (index check, edges, duplicates,
    /// referenced vertices): the counterpart of `mesh_topology`.
    pub fn old_topology(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> [usize; 6] {
        for t in triangles {
            assert!(t.iter().all(|&i| (i as usize) < vertices.len()));
        }
        let mut edges: Vec<(u64, bool)> = Vec::with_capacity(triangles.len() * 3);
        let mut referenced = vec![false; vertices.len()];
        let mut sorted_sets: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                referenced[a as usize] = true;
                if a != b {
                    let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                    edges.push((key, a < b));
                }
            }
            let mut set = *t;
            set.sort_unstable();
            sorted_sets.push(set);
        }
        edges.sort_unstable();
        let [mut n, mut boundary, mut conflicts, mut nonmanifold] = [0usize; 4];
        let mut i = 0;
        while i < edges.len() {
            let key = edges[i].0;
            let mut j = i;
            let mut forward = 0usize;
            while j < edges.len() && edges[j].0 == key {
                forward += usize::from(edges[j].1);
                j += 1;
            }
            n += 1;
            match j - i {
                1 => boundary += 1,
                2 if forward != 1 => conflicts += 1,
                2 => {}
                _ => nonmanifold += 1,
            }
            i = j;
        }
        sorted_sets.sort_unstable();
        let duplicates = sorted_sets.windows(2).filter(|w| w[0] == w[1]).count();
        let referenced = referenced.iter().filter(|&&r| r).count();
        [n, boundary, nonmanifold, conflicts, duplicates, referenced]
    }

    pub fn old_mesh_stats(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> MeshStats {
        for t in triangles {
            assert!(t.iter().all(|&i| (i as usize) < vertices.len()));
        }
        let mut s = MeshStats {
            vertices: vertices.len(),
            triangles: triangles.len(),
            ..MeshStats::default()
        };
        let mut edges: Vec<(u64, bool)> = Vec::with_capacity(triangles.len() * 3);
        let mut referenced = vec![false; vertices.len()];
        let mut sorted_sets: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
        for t in triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                referenced[a as usize] = true;
                if a != b {
                    let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                    edges.push((key, a < b));
                }
            }
            let mut set = *t;
            set.sort_unstable();
            sorted_sets.push(set);

            let (p0, p1, p2) = (
                widen(vertices[t[0] as usize]),
                widen(vertices[t[1] as usize]),
                widen(vertices[t[2] as usize]),
            );
            let n = cross(sub(p1, p0), sub(p2, p0));
            let twice_area = norm(n);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || twice_area == 0.0 {
                s.degenerate_triangles += 1;
            }
            s.area_m2 += twice_area / 2.0;
            let triple = dot(p0, cross(p1, p2));
            s.volume_m3 += triple / 6.0;
            let centroid = [
                (p0[0] + p1[0] + p2[0]) / 3.0,
                (p0[1] + p1[1] + p2[1]) / 3.0,
                (p0[2] + p1[2] + p2[2]) / 3.0,
            ];
            if dot(n, centroid) <= 0.0 {
                s.inward_triangles += 1;
            }
            let (l0, l1, l2) = (norm(p0), norm(p1), norm(p2));
            let den = l0 * l1 * l2 + dot(p0, p1) * l2 + dot(p0, p2) * l1 + dot(p1, p2) * l0;
            s.solid_angle_sr += 2.0 * triple.atan2(den);
        }
        edges.sort_unstable();
        let mut i = 0;
        while i < edges.len() {
            let key = edges[i].0;
            let mut j = i;
            let mut forward = 0usize;
            while j < edges.len() && edges[j].0 == key {
                forward += usize::from(edges[j].1);
                j += 1;
            }
            let uses = j - i;
            s.edges += 1;
            match uses {
                1 => s.boundary_edges += 1,
                2 if forward != 1 => s.orientation_conflicts += 1,
                2 => {}
                _ => s.nonmanifold_edges += 1,
            }
            i = j;
        }
        sorted_sets.sort_unstable();
        s.duplicate_triangles = sorted_sets.windows(2).filter(|w| w[0] == w[1]).count();
        s.referenced_vertices = referenced.iter().filter(|&&r| r).count();
        s.euler = s.referenced_vertices as i64 - s.edges as i64 + s.triangles as i64;
        s.closed = !triangles.is_empty()
            && s.boundary_edges == 0
            && s.nonmanifold_edges == 0
            && s.orientation_conflicts == 0;
        s.min_angle = angle_quality(vertices, triangles);
        s
    }

    pub fn old_with_kinds(
        mut s: MeshStats,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        is_seam: impl Fn(usize) -> bool,
    ) -> MeshStats {
        let (mut coarse, mut seam) = (Vec::new(), Vec::new());
        for (k, t) in triangles.iter().enumerate() {
            if is_seam(k) {
                seam.push(*t);
            } else {
                coarse.push(*t);
            }
        }
        s.min_angle_coarse = Some(angle_quality(vertices, &coarse));
        s.min_angle_seam = Some(angle_quality(vertices, &seam));
        s
    }
}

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
    let reference = old::old_with_kinds(old::old_mesh_stats(&v, &t), &v, &t, |k| k >= first_seam);
    assert_eq!(new(&v, &t), reference, "old and new statistics differ");
    assert_eq!(
        one_pass(&v, &t),
        reference,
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
        b.iter(|| old::old_with_kinds(old::old_mesh_stats(&v, &t), &v, &t, |k| k >= first_seam))
    });
    g.bench_function("mesh_stats+with_kinds", |b| b.iter(|| new(&v, &t)));
    g.bench_function("mesh_stats_by_kind", |b| b.iter(|| one_pass(&v, &t)));
    g.bench_function("old_topology", |b| b.iter(|| old::old_topology(&v, &t)));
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
