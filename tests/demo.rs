//! The simulated gallery end to end (simulate → legacy packets → assembly →
//! plan → mesh) against its ground truth.

use crate::common::{oramg, scratch};
use oramg::sim::demo::run_demo;
use oramg::sim::gallery::GalleryConfig;
use serde_json::Value;

#[test]
fn gallery_mesh_matches_the_ground_truth() {
    let config = GalleryConfig::default();
    let run = run_demo(&config).unwrap();
    let c = run.mesh.counts;
    let g = run.truth;
    // Every packet arrived: 6 donuts × 64 packets × 16 columns.
    assert_eq!(run.packets, 6 * 64);
    assert_eq!(run.assembler.columns_placed, 6 * 1024);
    assert_eq!(
        run.assembler.packets_rejected + run.assembler.columns_bad_status,
        0
    );
    // Wet patches and the motor base return nothing; those kept points are
    // counted missing, nothing else is lost.
    assert!(run.wet_rays > 0 && run.base_rays > 0);
    assert!(c.points_missing > 0);
    assert_eq!(
        c.points_total,
        c.points_removed + c.points_missing + c.points_out_of_range + c.vertices
    );
    // The pillar in front of the wall makes occlusion edges.
    assert!(c.triangles_dropped_discontinuity > 0);
    // The demo is deterministic (seeded noise): its counts are exact.
    assert_eq!((run.wet_rays, run.base_rays), (807, 15588));
    assert_eq!(
        (
            c.points_removed,
            c.points_missing,
            c.points_out_of_range,
            c.vertices
        ),
        (39181, 4772, 0, 54351)
    );
    assert_eq!(
        (
            c.triangles_coarse,
            c.triangles_seam,
            c.triangles_dropped_missing_vertex,
            c.triangles_dropped_discontinuity
        ),
        (98817, 8845, 9979, 601)
    );
    // So are its error figures, to the last digits f64 arithmetic keeps
    // (1e-12 m; 1e-12 of a ratio).
    let near = |ours: f64, pinned: f64| (ours - pinned).abs() <= 1e-12;
    assert!(
        near(g.median_vertex_error_m, 0.0036257867487564125),
        "{}",
        g.median_vertex_error_m
    );
    assert!(
        near(g.p95_vertex_error_m, 0.012220051359181883),
        "{}",
        g.p95_vertex_error_m
    );
    assert!(
        near(g.max_edge_per_range, 0.5012463849280812),
        "{}",
        g.max_edge_per_range
    );
    assert!(
        near(g.completeness, 0.9818863879957127),
        "{}",
        g.completeness
    );
    assert_eq!(g.completeness_samples, 18660);
    // Accuracy: median vertex error within twice the range noise.
    assert!(
        g.median_vertex_error_m <= 2.0 * config.noise_mm / 1000.0,
        "median vertex error {} m",
        g.median_vertex_error_m
    );
    // No triangle across a depth discontinuity.
    assert_eq!(
        g.triangles_over_edge_bound, 0,
        "longest edge {} × range",
        g.max_edge_per_range
    );
    assert!(g.max_edge_per_range <= g.edge_bound_per_range);
    // Completeness is reported; the gallery is well covered.
    assert!(g.completeness_samples > 10_000);
    assert!(g.completeness > 0.9, "completeness {}", g.completeness);
    let s = run.mesh.stats;
    assert_eq!(s.nonmanifold_edges, 0);
    assert_eq!(s.orientation_conflicts, 0);
    assert_eq!(s.degenerate_triangles, 0);
    println!(
        "gallery: median error {:.2} mm, p95 {:.2} mm, completeness {:.2} %, longest edge {:.3} × range",
        g.median_vertex_error_m * 1e3,
        g.p95_vertex_error_m * 1e3,
        g.completeness * 100.0,
        g.max_edge_per_range
    );
}

#[test]
fn without_the_discontinuity_test_triangles_cross_occlusions() {
    let mut rig = oramg::sim::demo::demo_rig();
    rig.max_range_ratio_permille = 0;
    let run = oramg::sim::demo::run_demo_on(
        rig,
        &GalleryConfig::default(),
        oramg::pipeline::Backend::Cpu,
    )
    .unwrap();
    assert_eq!(run.mesh.counts.triangles_dropped_discontinuity, 0);
    // The same bound as with the test on (ratio 1.5, seam limit 12°).
    let bound = oramg::sim::demo::edge_bound_per_range(&oramg::sim::demo::demo_rig());
    assert!(
        run.truth.max_edge_per_range > bound,
        "{}",
        run.truth.max_edge_per_range
    );
}

#[test]
fn noise_free_gallery_is_more_accurate() {
    let quiet = run_demo(&GalleryConfig {
        noise_mm: 0.0,
        ..GalleryConfig::default()
    })
    .unwrap();
    // Only mm rounding and the f32 plan remain.
    assert!(
        quiet.truth.median_vertex_error_m < 1e-3,
        "{}",
        quiet.truth.median_vertex_error_m
    );
}

#[test]
fn oramg_demo_runs_and_writes_the_mesh() {
    let dir = scratch("demo");
    let ply = dir.join("gallery.ply");
    let (code, out, err) = oramg(&["demo", "--json", "-o", ply.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    // stderr is a pipe: no progress bar, and --json leaves out the note.
    assert_eq!(err, "");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    let num = |k: &str| {
        v.get(k)
            .and_then(Value::as_f64)
            .unwrap_or_else(|| panic!("{k}"))
    };
    assert!(num("triangles_total") > 50_000.0);
    assert!(num("completeness_5cm") > 0.9);
    let timings = v.get("timings_ms").unwrap();
    for stage in [
        "simulate",
        "encode",
        "assemble",
        "plan",
        "points",
        "triangles",
        "write",
    ] {
        assert!(
            timings.get(stage).and_then(Value::as_f64).is_some(),
            "{stage}"
        );
    }
    let mesh =
        oramg::io::ply::read_ply(std::io::BufReader::new(std::fs::File::open(&ply).unwrap()))
            .unwrap();
    assert_eq!(mesh.triangles.len() as f64, num("triangles_total"));
    let (code, _, err) = oramg(&["demo", "--noise-mm", "-3"]);
    assert_eq!(code, 2, "{err}");
}
