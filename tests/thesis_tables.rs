//! The synthetic sphere on the nine thesis configurations against the
//! thesis's own tables.
//!
//! Thesis Table 4 (points removed) is labelled consistently. Table 5
//! (coarse triangles) lists its counts in the beams-major order of Table 7
//! (16×1024, 16×2048, 16×4096, 32×1024, …) although its column labels are
//! permuted: Table 7 repeats the same counts under the right labels, and
//! there 16×1024's 108226 coarse + 10036 fine = 118262 = 2 × 59133 − 4.

use oramg::pipeline::run_sphere;
use oramg_core::rig::Rig;
use oramg_core::rig::THESIS_CONFIGS;

/// Thesis Table 4, points removed, by (beams, columns).
const TABLE4_REMOVED: [((u32, u32), u32); 9] = [
    ((16, 1024), 39171),
    ((16, 2048), 78346),
    ((32, 1024), 77895),
    ((16, 4096), 156706),
    ((32, 2048), 155789),
    ((64, 1024), 155233),
    ((32, 4096), 311585),
    ((64, 2048), 310498),
    ((64, 4096), 620963),
];

/// Thesis Tables 5 and 7, coarse-mesh triangles, beams-major.
const TABLE5_COARSE: [u32; 9] = [
    108226, 216579, 433259, 227227, 454736, 909716, 465430, 931400, 1863432,
];

/// (beams, columns), points removed, points kept, coarse triangles, fine
/// triangles.
type OurCounts = ((u32, u32), u32, u32, u32, u32);

/// This implementation's own counts on the nine configurations, exact (the
/// plan is deterministic): (beams, columns), points removed, points kept,
/// coarse triangles, fine (seam) triangles. One triangle more or less
/// anywhere fails the test.
const OURS: [OurCounts; 9] = [
    ((16, 1024), 39181, 59123, 108214, 10028),
    ((16, 2048), 78365, 118243, 216547, 19935),
    ((16, 4096), 156725, 236491, 433227, 39751),
    ((32, 1024), 77885, 118723, 227246, 10196),
    ((32, 2048), 155757, 237459, 454793, 20121),
    ((32, 4096), 311563, 474869, 909770, 39964),
    ((64, 1024), 155265, 237951, 465370, 10528),
    ((64, 2048), 310493, 475939, 931420, 20454),
    ((64, 4096), 620953, 951911, 1863472, 40346),
];

fn within_half_percent(ours: u32, thesis: u32) -> bool {
    (f64::from(ours) - f64::from(thesis)).abs() <= 0.005 * f64::from(thesis)
}

#[test]
fn nine_configurations_match_tables_4_5_and_6_exactly_ours_and_close() {
    for (i, &(beams, columns)) in THESIS_CONFIGS.iter().enumerate() {
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .unwrap();
        let run = run_sphere(&rig, 1000.0).unwrap();
        let h = run.plan.header();
        let removed_thesis = TABLE4_REMOVED
            .iter()
            .find(|(cfg, _)| *cfg == (beams, columns))
            .unwrap()
            .1;
        let label = format!("{beams}x{columns}x6");
        // Exact: this implementation's counts.
        let &(_, removed, kept, coarse, fine) = OURS
            .iter()
            .find(|(cfg, ..)| *cfg == (beams, columns))
            .unwrap();
        assert_eq!(
            (
                h.points_removed(),
                h.points_kept(),
                run.counts.triangles_coarse,
                run.counts.triangles_seam
            ),
            (removed, kept, coarse, fine),
            "{label}: removed, kept, coarse, fine"
        );
        // The closed sphere: triangles = 2 × kept points − 4.
        assert_eq!(coarse + fine, 2 * kept - 4, "{label}");
        // Against the thesis: within 0.5 % (its implementation differs in
        // detail; see the module notes).
        assert!(
            within_half_percent(h.points_removed(), removed_thesis),
            "{label}: removed {} vs thesis {removed_thesis}",
            h.points_removed()
        );
        assert!(
            within_half_percent(run.counts.triangles_coarse, TABLE5_COARSE[i]),
            "{label}: coarse {} vs thesis {}",
            run.counts.triangles_coarse,
            TABLE5_COARSE[i]
        );
        // Our seam count lands within 1 % of the thesis's fine-mesh count.
        let (fine, thesis) = (
            f64::from(run.counts.triangles_seam),
            f64::from(crate::fine_mesh::TABLE6_FINE[i]),
        );
        assert!(
            (fine - thesis).abs() < 0.01 * thesis,
            "{label}: {fine} vs {thesis}"
        );
        // Every property of a closed sphere (one sweep for both files).
        crate::fine_mesh::check_closed(&run).unwrap_or_else(|e| panic!("{label}: {e}"));
        // Removal is about 39–40 % everywhere, as in the thesis.
        let pct = 100.0 * f64::from(h.points_removed()) / f64::from(h.shape().points());
        assert!((39.0..40.5).contains(&pct), "{label}: {pct}% removed");

        let s = run.stats;
        assert_eq!(s.nonmanifold_edges, 0, "{label}");
        assert_eq!(s.orientation_conflicts, 0, "{label}");
        assert_eq!(
            s.inward_triangles, 0,
            "{label}: every face must face outward"
        );
        assert_eq!(s.degenerate_triangles, 0, "{label}");
        assert_eq!(s.duplicate_triangles, 0, "{label}");
        // The full sphere frame has every kept point valid.
        assert_eq!(run.counts.vertices, h.points_kept(), "{label}");
        assert_eq!(run.counts.triangles_dropped_missing_vertex, 0, "{label}");
        // With the seams stitched the sphere closes exactly (see tests/fine_mesh.rs).
        assert!(s.closed, "{label}");
    }
}

#[test]
fn every_kept_vertex_lies_on_the_sphere() {
    let rig = Rig::thesis_default(32, 1024)
        .and_then(Rig::into_valid)
        .unwrap();
    let run = run_sphere(&rig, 2500.0).unwrap();
    for v in run.executor.vertices() {
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        assert!((r - 2.5).abs() < 1e-5, "radius {r}");
    }
}

#[test]
fn no_kept_point_of_a_later_donut_lies_in_an_earlier_band() {
    // Overlap removal is defined on directions: check it independently in
    // f64 from the rig (not the plan's own code path) on a small rig.
    let rig = Rig::thesis(16, 512, 7, 201.222 / 7.0)
        .and_then(Rig::into_valid)
        .unwrap();
    let run = run_sphere(&rig, 1000.0).unwrap();
    let view = run.plan.view();
    let shape = run.plan.header().shape();
    let (lo, hi) = rig.elevation_span_deg();
    for id in 0..shape.points() {
        let d = view.direction[id as usize].map(|c| f64::from(c) * 1000.0);
        let donut = shape.donut_of(id);
        let inside_earlier = (0..donut).any(|k| {
            let a = rig.motor_deg()[k as usize].to_radians();
            // Thesis mounting: donut k spins about (cos a, sin a, 0).
            let s = d[0] * a.cos() + d[1] * a.sin();
            let e = s.clamp(-1.0, 1.0).asin().to_degrees();
            // f32 directions: allow a hair at the band edges.
            e > lo + 1e-4 && e < hi - 1e-4
        });
        let clearly_outside = (0..donut).all(|k| {
            let a = rig.motor_deg()[k as usize].to_radians();
            let s = d[0] * a.cos() + d[1] * a.sin();
            let e = s.clamp(-1.0, 1.0).asin().to_degrees();
            // The plan widens bands by the edge-row sagitta, (2π/W)²/8
            // (about 0.001° at 512 columns).
            e < lo - 5e-3 || e > hi + 5e-3
        });
        let kept = view.keep[id as usize] != 0;
        if inside_earlier {
            assert!(!kept, "point {id} lies inside an earlier band but is kept");
        }
        if clearly_outside {
            assert!(
                kept,
                "point {id} lies outside every earlier band but is removed"
            );
        }
    }
}
