//! The lever arm (the sensor origin off the motor axis): the synthetic
//! sphere ray-cast from the true origins stays closed, with no inward-facing
//! triangle and no seam gap or overlap seen from its centre, from the rig's
//! seam parallax range (5 m) on; the gallery demo keeps its ground-truth
//! figures with a 50 mm lever arm.

use oramg::coverage::coverage_from;
use oramg::pipeline::run_sphere;
use oramg::sim::demo::{demo_rig, run_demo_on};
use oramg::sim::gallery::GalleryConfig;
use oramg_core::rig::Rig;

fn sphere_case(lever_arm_mm: [f64; 3], radius_mm: f64) -> (bool, usize, f64, f64, u32) {
    let mut rig = Rig::thesis_default(16, 1024).unwrap();
    rig.lever_arm_mm = lever_arm_mm;
    let rig = rig.into_valid().unwrap();
    let run = run_sphere(&rig, radius_mm).unwrap();
    let c = coverage_from(
        [0.0; 3],
        run.executor.vertices(),
        run.executor.triangles_out(),
    );
    assert_eq!(
        c.gap_samples, 0,
        "{lever_arm_mm:?} at {radius_mm} mm: {c:?}"
    );
    (
        run.stats.closed,
        run.stats.inward_triangles,
        c.gap_fraction(),
        c.overlap_fraction(),
        run.counts.points_removed,
    )
}

#[test]
fn the_sphere_is_closed_and_faces_out_from_5_m() {
    let (_, _, _, _, removed_without) = sphere_case([0.0; 3], 5000.0);
    for lever in [[20.0, 0.0, 0.0], [50.0, 0.0, 0.0], [0.0, 50.0, 0.0]] {
        for radius in [5000.0, 20000.0] {
            let (closed, inward, gaps, overlaps, removed) = sphere_case(lever, radius);
            assert!(closed, "{lever:?} at {radius} mm");
            assert_eq!(inward, 0, "{lever:?} at {radius} mm");
            assert_eq!((gaps, overlaps), (0.0, 0.0), "{lever:?} at {radius} mm");
            // The bands were widened for the parallax: more points removed.
            assert!(removed > removed_without, "{lever:?}");
        }
    }
    // Below the parallax range the surface is still closed (the seams are
    // joined by the grid's topology), but seam triangles fold over.
    let (closed, inward, _, overlaps, _) = sphere_case([50.0, 0.0, 0.0], 1000.0);
    assert!(closed);
    assert!(inward > 0 && overlaps > 0.0, "{inward} {overlaps}");
}

#[test]
fn no_lever_arm_changes_nothing() {
    let rig = Rig::thesis_default(16, 1024).unwrap();
    let mut zero = rig.clone();
    // A parallax range without a lever arm is not used.
    zero.seam_parallax_range_mm = 1;
    let a = run_sphere(&rig.into_valid().unwrap(), 1000.0).unwrap();
    let b = run_sphere(&zero.into_valid().unwrap(), 1000.0).unwrap();
    assert_eq!(a.executor.vertices(), b.executor.vertices());
    assert_eq!(a.executor.triangles_out(), b.executor.triangles_out());
    assert_eq!(a.stats.inward_triangles, 0);
    assert!(a.stats.closed);
}

#[test]
fn the_gallery_keeps_its_ground_truth_with_a_50_mm_lever_arm() {
    let config = GalleryConfig::default();
    for lever in [[50.0, 0.0, 0.0], [0.0, -50.0, 0.0]] {
        let mut rig = demo_rig();
        rig.lever_arm_mm = lever;
        let run = run_demo_on(rig, &config, oramg::pipeline::Backend::Cpu).unwrap();
        let g = run.truth;
        // The same bounds as the demo without a lever arm (tests/demo.rs).
        assert!(
            g.median_vertex_error_m <= 2.0 * config.noise_mm / 1000.0,
            "{lever:?}: median vertex error {} m",
            g.median_vertex_error_m
        );
        assert!(
            g.p95_vertex_error_m <= 0.02,
            "{lever:?}: p95 {}",
            g.p95_vertex_error_m
        );
        assert_eq!(g.triangles_over_edge_bound, 0, "{lever:?}");
        assert!(
            g.completeness > 0.97,
            "{lever:?}: completeness {}",
            g.completeness
        );
        let s = run.mesh.stats;
        assert_eq!(s.nonmanifold_edges, 0, "{lever:?}");
        assert_eq!(s.orientation_conflicts, 0, "{lever:?}");
        assert_eq!(s.degenerate_triangles, 0, "{lever:?}");
        println!(
            "gallery, lever arm {lever:?} mm: median {:.2} mm, p95 {:.2} mm, completeness {:.2} %",
            g.median_vertex_error_m * 1e3,
            g.p95_vertex_error_m * 1e3,
            g.completeness * 100.0
        );
    }
}
