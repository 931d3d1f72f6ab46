//! The fine mesh closes the synthetic sphere: one closed, consistently
//! oriented 2-manifold with Euler characteristic 2, `2 × kept − 4`
//! triangles, no degenerate, duplicate or inward triangle, and solid angles
//! summing to 4π — on the thesis configurations, other donut counts, real
//! Ouster beam tables and a seeded family of random rigs.

use crate::common::ouster_data_dir;
use oramg::io::metadata::BeamTable;
use oramg::pipeline::{run_sphere, MeshRun};
use oramg::rigs::{random_rig, Rng};
use oramg_core::rig::Rig;

const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;

/// Thesis Table 6 (fine-mesh triangles), beams-major like Table 7.
pub(crate) const TABLE6_FINE: [u32; 9] = [
    10036, 19943, 39757, 10195, 20114, 39970, 10530, 20456, 40348,
];

/// Every property of a closed sphere mesh; returns a description of the
/// first one violated.
pub(crate) fn check_closed(run: &MeshRun) -> Result<(), String> {
    let s = &run.stats;
    let kept = run.plan.header().points_kept() as usize;
    let checks: [(bool, &str); 10] = [
        (s.nonmanifold_edges == 0, "non-manifold edges"),
        (s.orientation_conflicts == 0, "orientation conflicts"),
        (s.degenerate_triangles == 0, "degenerate triangles"),
        (s.duplicate_triangles == 0, "duplicate triangles"),
        (s.inward_triangles == 0, "inward-facing triangles"),
        (s.boundary_edges == 0, "boundary edges"),
        (s.euler == 2, "Euler characteristic is not 2"),
        (s.triangles == 2 * kept - 4, "triangles != 2 * kept - 4"),
        (s.referenced_vertices == kept, "unreferenced vertices"),
        (
            (s.solid_angle_sr - FOUR_PI).abs() < 1e-6,
            "solid angle is not 4π",
        ),
    ];
    for (ok, what) in checks {
        if !ok {
            return Err(format!("{what}: {s:?}"));
        }
    }
    Ok(())
}

/// The defects that must never occur, closed or not.
fn check_sound(run: &MeshRun) -> Result<(), String> {
    let s = &run.stats;
    if s.nonmanifold_edges
        + s.orientation_conflicts
        + s.degenerate_triangles
        + s.duplicate_triangles
        + s.inward_triangles
        > 0
    {
        return Err(format!("unsound mesh: {s:?}"));
    }
    Ok(())
}

#[test]
fn seven_and_eight_donuts_close() {
    for donuts in [7u32, 8] {
        for columns in [1024u32, 2048] {
            let rig = Rig::thesis(16, columns, donuts, 201.222 / f64::from(donuts))
                .and_then(Rig::into_valid)
                .unwrap();
            let run = run_sphere(&rig, 1000.0).unwrap();
            check_closed(&run).unwrap_or_else(|e| panic!("16x{columns}x{donuts}: {e}"));
        }
    }
}

/// The rigs of real sensors, built by the one metadata reader as `sphere
/// --elevations` and `mesh --metadata` build them: closed and fold-free,
/// with their real beam-origin offset (12.163 mm on these OS1 units: the
/// beams do not start at the sphere's centre) and with the ideal sensor's
/// (offset 0). `tests/cli.rs` checks every beam table in the test data.
#[test]
fn real_os1_beam_tables_close() {
    let data = ouster_data_dir();
    for file in [
        "1_14_beta_os1-991937000062-16A0_legacy.json",
        "2_1_2_os1-991913000010-64_legacy.json",
        "2_1_2_os1-991913000010-64.json",
    ] {
        let text = std::fs::read_to_string(data.join(file)).unwrap();
        let table = BeamTable::from_json(&text).unwrap();
        let BeamTable::Sensor(info) = &table else {
            panic!("{file} is sensor metadata");
        };
        let motor: Vec<f64> = (0..6).map(|k| f64::from(k) * 33.537).collect();
        let rig = table.rig(1024, &motor).unwrap();
        assert_eq!(rig, info.rig(&motor).unwrap(), "{file}: one rig");
        let rig = rig.into_valid().unwrap();
        let run = run_sphere(&rig, 1000.0).unwrap_or_else(|e| panic!("{file}: {e}"));
        // With the beam-origin offset's parallax counted in overlap
        // removal (at the default 5 m parallax range) and the seams
        // triangulated where the points lie at 1 m, nothing folds: 6 of
        // 117 568 and 1 of 454 566 seam triangles did before the first,
        // 1–7 per sphere on the OS-0-128 and 512-column tables before the
        // second.
        check_closed(&run).unwrap_or_else(|e| panic!("{file} (its beam origins, 1 m): {e}"));
        let mut ideal = info.as_ref().clone();
        ideal.beam_origin_offset_mm = 0.0;
        let run = run_sphere(&ideal.rig(&motor).unwrap().into_valid().unwrap(), 1000.0).unwrap();
        check_closed(&run).unwrap_or_else(|e| panic!("{file} (ideal beam origin): {e}"));
    }
}

/// The synthetic sphere of every sensor's metadata in the test data, at
/// the rig's seam parallax range (5 m: from there on the seams are planned
/// to fold nowhere for the beam origins' parallax), at its own columns, 6
/// donuts: closed and outward-facing wherever the seams bridge the donuts;
/// where the plan dropped seam triangles past its edge limit (only a
/// vertical field of view narrower than the motor step leaves such gaps)
/// still outward-facing with no non-manifold edge; and a table whose beams
/// look to one side of the spin plane (but for a sliver) refused with the
/// typed error.
#[test]
fn every_sensor_metadata_sphere_is_outward_at_the_parallax_range() {
    use oramg::pipeline::PipelineError;
    use oramg_core::error::{PlanError, SeamError};
    const STEP_DEG: f64 = 33.537;
    let motor: Vec<f64> = (0..6).map(|k| f64::from(k) * STEP_DEG).collect();
    let (mut closed, mut open, mut refused) = (Vec::new(), Vec::new(), Vec::new());
    let mut files: Vec<_> = std::fs::read_dir(ouster_data_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(path).unwrap();
        let Ok(BeamTable::Sensor(info)) = BeamTable::from_json(&text) else {
            panic!("{name}: every JSON file of the test data is sensor metadata");
        };
        let rig = info.rig(&motor).unwrap().into_valid().unwrap();
        assert_eq!(rig.seam_parallax_range_mm(), 5000);
        let elevations = &info.elevation_deg;
        let (lo, hi) = elevations
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| {
                (a.min(e), b.max(e))
            });
        let run = match run_sphere(&rig, 5000.0) {
            Ok(run) => run,
            Err(PipelineError::Plan(PlanError::Seam(SeamError::BandDoesNotStraddleSpinPlane))) => {
                // (The caps' charts need the band to reach past the spin
                // plane on both sides by more than a sliver.)
                assert!(
                    lo > -1.0 || hi < 1.0,
                    "{name}: refused, elevations {lo}..{hi}"
                );
                refused.push(name);
                continue;
            }
            Err(e) => panic!("{name}: {e}"),
        };
        let s = &run.stats;
        assert_eq!(s.inward_triangles, 0, "{name}: {s:?}");
        assert_eq!(
            s.nonmanifold_edges + s.orientation_conflicts,
            0,
            "{name}: {s:?}"
        );
        // The fine mesh bridges gaps between the donuts up to its edge
        // limit; a plan that had to drop longer seam triangles says so.
        if run.plan.header().seams_dropped_long() == 0 {
            check_closed(&run).unwrap_or_else(|e| panic!("{name}: {e}"));
            closed.push(name);
        } else {
            assert!(s.boundary_edges > 0, "{name}: seams dropped but closed");
            assert!(
                hi - lo < STEP_DEG,
                "{name}: {lo}..{hi}° left gaps wider than the seams"
            );
            open.push(name);
        }
    }
    println!(
        "closed: {closed:?}\nopen (field of view below the step): {open:?}\nrefused: {refused:?}"
    );
    assert!(closed.len() >= 10, "{closed:?}");
}

#[test]
fn random_rigs_are_sound_and_close() {
    let mut rng = Rng(0x0DDB_1A5E_5BAD_5EED);
    let total = 200;
    let mut open = Vec::new();
    for i in 0..total {
        let (rig, label) = random_rig(&mut rng);
        let run = match run_sphere(&rig, 1000.0) {
            Ok(run) => run,
            Err(e) => {
                open.push(format!("#{i} ({label}): plan failed: {e}"));
                continue;
            }
        };
        check_sound(&run).unwrap_or_else(|e| panic!("#{i} ({label}): {e}"));
        if let Err(e) = check_closed(&run) {
            open.push(format!("#{i} ({label}): {e}"));
        }
    }
    println!(
        "random rigs: {} of {total} close ({:.1} %)",
        total - open.len(),
        100.0 * (total - open.len()) as f64 / total as f64
    );
    for line in &open {
        println!("  does not close: {line}");
    }
    assert!(
        open.is_empty(),
        "{} of {total} random rigs do not close:\n{}",
        open.len(),
        open.join("\n")
    );
}

/// Brute force over all coarse candidates: the boundary edges are exactly
/// the directed candidate edges whose reverse no candidate has, and the
/// referenced points exactly the candidates' corners.
#[test]
fn boundary_edges_and_references_match_brute_force() {
    use std::collections::HashSet;

    use oramg_core::cells::{for_each_boundary_edge, is_referenced};
    use oramg_core::plan::{CELL_LOWER, CELL_UPPER};

    let mut rig = Rig::thesis(16, 512, 6, 33.537).unwrap();
    for (b, s) in rig.column_shift.iter_mut().enumerate() {
        *s = [2, -1, 0, 3, -2, 1, 0, 1, -3, 2, 0, -1, 1, 0, 2, -2][b];
    }
    let rig = rig.into_valid().unwrap();
    let plan = oramg_cpu_ref::OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let h = plan.header();
    let mut directed = HashSet::new();
    let mut corners = HashSet::new();
    for (cell, &bits) in view.cell_triangles.iter().enumerate() {
        for (bit, upper) in [(CELL_LOWER, false), (CELL_UPPER, true)] {
            if bits & bit != 0 {
                let t = h.cell_triangle(cell as u32, upper);
                for k in 0..3 {
                    directed.insert((t[k], t[(k + 1) % 3]));
                    corners.insert(t[k]);
                }
            }
        }
    }
    let expected: HashSet<_> = directed
        .iter()
        .copied()
        .filter(|&(a, b)| !directed.contains(&(b, a)))
        .collect();
    let mut found = HashSet::new();
    for_each_boundary_edge(h.cells(), view.cell_triangles, |a, b| {
        assert!(found.insert((a, b)), "edge reported twice");
        Ok(())
    })
    .unwrap();
    assert!(!expected.is_empty());
    assert_eq!(found, expected);
    for id in 0..h.shape().points() {
        assert_eq!(
            is_referenced(h.cells(), view.cell_triangles, id),
            corners.contains(&id),
            "point {id}"
        );
    }
}

#[test]
fn fine_mesh_errors_are_typed() {
    use oramg_core::fine::{build_seams, SeamSizes, SeamStorage};
    use oramg_core::plan::{build_plan, PlanSizes, PlanStorage};
    use oramg_core::{PlanError, SeamError};

    // All beams above the spin plane: donut 0's caps are not charts.
    let elevations: Vec<f64> = (0..16).map(|b| 30.0 - f64::from(b)).collect();
    let motor: Vec<f64> = (0..6).map(|k| f64::from(k) * 33.537).collect();
    let rig = Rig::new(16, 512, &elevations, &[0.0; 16], &motor)
        .and_then(Rig::into_valid)
        .unwrap();
    assert!(matches!(
        oramg_cpu_ref::OwnedPlan::build(&rig),
        Err(PlanError::Seam(SeamError::BandDoesNotStraddleSpinPlane))
    ));

    // Scratch smaller than SeamSizes asks for.
    let rig = Rig::thesis(16, 512, 6, 33.537)
        .and_then(Rig::into_valid)
        .unwrap();
    let sizes = PlanSizes::for_rig(&rig);
    let mut direction = vec![[0.0f32; 3]; sizes.points];
    let mut origin = vec![[0.0f32; 3]; sizes.points];
    let mut keep = vec![0u8; sizes.points];
    let mut cells = vec![0u8; sizes.cells];
    let mut header = build_plan(
        &rig,
        PlanStorage {
            direction: &mut direction,
            origin: &mut origin,
            keep: &mut keep,
            cell_triangles: &mut cells,
        },
    )
    .unwrap();
    let s = SeamSizes::for_header(&header);
    assert!(s.gap_points > 0 && s.boundary_edges > 0);
    let keep_before = keep.clone();
    let err = build_seams(
        &rig,
        &mut header,
        &direction,
        &origin,
        &mut keep,
        &cells,
        SeamStorage {
            gap_ids: &mut vec![0; s.gap_points],
            cap_ids: &mut vec![0; s.gap_points],
            gap_local: &mut vec![0; s.gap_points],
            order: &mut vec![0; s.gap_points],
            edges: &mut vec![[0; 2]; s.boundary_edges],
            chart: &mut vec![[0; 2]; s.chart_points],
            triangles: &mut vec![Default::default(); s.cdt_triangles],
            vertex_triangle: &mut vec![0; s.chart_points],
            stack: &mut vec![0; s.stack],
            seams: &mut vec![[0; 3]; s.seam_triangles - 1],
        },
    );
    assert_eq!(err, Err(PlanError::Seam(SeamError::ScratchTooSmall)));
    assert_eq!(keep, keep_before, "the keep mask is left as it was");
    assert_eq!(header.seam_candidates(), 0);
}

/// With one donut there is nothing to stitch: its polar caps are unscanned,
/// and the fine mesh must not invent a surface over them.
#[test]
fn single_donut_caps_are_not_filled() {
    let rig = Rig::thesis(16, 1024, 1, 0.0)
        .and_then(Rig::into_valid)
        .unwrap();
    let run = run_sphere(&rig, 1000.0).unwrap();
    assert_eq!(run.plan.header().seam_candidates(), 0);
    assert_eq!(run.counts.triangles_coarse, 2 * 1024 * 15);
    // The band alone: two boundary loops of 1024 edges each.
    assert_eq!(run.stats.boundary_edges, 2 * 1024);
    check_sound(&run).unwrap();
}
