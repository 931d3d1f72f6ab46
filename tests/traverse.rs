//! Registration of one station onto its neighbour (issue 25, first part):
//! two stations of the simulated demo gallery, and a featureless tunnel
//! whose axis the geometry cannot fix.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use oramg::pipeline::run_rig;
use oramg::sim::demo::demo_rig;
use oramg::sim::gallery::{self, GalleryConfig, StationPose};
use oramg::traverse::register::{register, thin, RegisterConfig, Target};

/// A station of `scene` at `pose`, meshed in its own frame.
fn station(scene: gallery::Scene, pose: &StationPose, seed: u64) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let rig = demo_rig().into_valid().unwrap();
    let config = GalleryConfig {
        scene,
        seed,
        ..GalleryConfig::default()
    };
    let scan = gallery::scan_from(&rig, &config, pose);
    let run = run_rig(&rig, &scan.ranges).unwrap();
    (
        run.executor.vertices().to_vec(),
        run.executor.triangles_out().to_vec(),
    )
}

fn isometry(p: &StationPose) -> Isometry3<f64> {
    p.isometry()
}

/// The pose error: translation (m) and rotation angle (degrees).
fn error(got: &Isometry3<f64>, want: &Isometry3<f64>) -> (f64, f64) {
    let d = want.inverse() * got;
    (d.translation.vector.norm(), d.rotation.angle().to_degrees())
}

/// Two stations of the demo gallery (thesis beam table, 8 mm noise, their
/// own noise), the second 4 m on with 10° of yaw, 0.3 m aside and small
/// tilts. From the guess a surveyor has — the spacing along the gallery,
/// the tilts from gravity, no yaw — ICP finds the second's pose within
/// 1 cm and 0.05° (the goal per pair), converged and not
/// degenerate: the side drift, the pillar and the end walls fix every
/// direction.
#[test]
fn two_demo_stations_register_within_a_centimetre() {
    let a = StationPose::default();
    let b = StationPose::from_yaw_pitch_roll(10.0, 1.0, -0.5, [4.0, 0.3, 0.05]);
    let (va, ta) = station(gallery::Scene::Demo, &a, 1);
    let (vb, _) = station(gallery::Scene::Demo, &b, 2);
    let target = Target::from_mesh(&va, &ta);
    let config = RegisterConfig::default();
    let source = thin(&vb, config.sample_m);
    assert!(source.len() > 5_000, "{}", source.len());
    let truth = isometry(&b);
    let tilts = isometry(&StationPose::from_yaw_pitch_roll(
        0.0,
        1.0,
        -0.5,
        [4.0, 0.0, 0.0],
    ));
    let r = register(&source, &target, &tilts, &config).unwrap();
    let (dt, da) = error(&r.pose, &truth);
    assert!(r.converged, "{r:?}");
    assert!(!r.is_degenerate(), "{r:?}");
    assert!(dt <= 0.01 && da <= 0.05, "{dt} m, {da}°: {r:?}");
    assert!(r.rmse_m < 0.03, "{r:?}");
    assert!(
        r.sigma[3..].iter().all(|&s| s > 0.0 && s < 0.005),
        "{:?}",
        r.sigma
    );
}

/// A straight round tunnel without features (a cylinder of 2 m radius,
/// 40 m long, no end walls in reach): nothing fixes the translation along
/// its axis (nor the rotation about it). Both are reported degenerate and
/// held at the initial guess — a spacing 0.5 m off stays 0.5 m off —
/// while the other directions converge.
#[test]
fn a_featureless_tunnel_is_degenerate_along_its_axis() {
    let cylinder = |offset: f64| -> (Vec<[f64; 3]>, Vec<Vector3<f64>>) {
        let mut points = Vec::new();
        let mut normals = Vec::new();
        for i in 0..400 {
            let x = -20.0 + 0.1 * (i as f64 + offset);
            for k in 0..90 {
                let a = (k as f64 + offset) * std::f64::consts::TAU / 90.0;
                points.push([x, 2.0 * a.cos(), 2.0 * a.sin()]);
                normals.push(Vector3::new(0.0, a.cos(), a.sin()));
            }
        }
        (points, normals)
    };
    let (tp, tn) = cylinder(0.0);
    let target = Target::from_points(tp, tn);
    // The moving station 5 m along, seeing the same tunnel from there.
    let truth = Isometry3::from_parts(
        Translation3::new(5.0, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.0),
    );
    let (sp, _) = cylinder(0.37);
    let source: Vec<[f64; 3]> = sp
        .iter()
        .filter(|p| p[0].abs() < 12.0)
        .map(|p| {
            let q = truth.inverse() * nalgebra::Point3::from(*p);
            [q.x, q.y, q.z]
        })
        .collect();
    // The guess: the spacing 0.5 m long, 0.1 m aside, 1° of yaw.
    let guess = Isometry3::from_parts(
        Translation3::new(5.5, 0.1, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 1f64.to_radians()),
    );
    let r = register(&source, &target, &guess, &RegisterConfig::default()).unwrap();
    assert!(r.is_degenerate_along([1.0, 0.0, 0.0]), "{r:?}");
    assert!(r.degenerate.len() <= 2, "{r:?}");
    let t = r.pose.translation.vector;
    // Held along the axis, found across it.
    assert!((t.x - 5.5).abs() < 0.005, "{t:?}");
    assert!(t.y.abs() < 0.005 && t.z.abs() < 0.005, "{t:?}");
    // The yaw is fixed by the walls (the tunnel's axis turns with it).
    let (roll, pitch, yaw) = r.pose.rotation.euler_angles();
    assert!(
        yaw.to_degrees().abs() < 0.02 && pitch.to_degrees().abs() < 0.02,
        "{roll} {pitch} {yaw}"
    );
    // Rotation about the axis is not fixed by a round tunnel either:
    // it stays at the guess's (0).
    assert!(roll.to_degrees().abs() < 0.01, "{roll}");
    // With the spacing right (a surveyor's tape, --spacing), the pair
    // registers within the goals: 1 cm and 0.05°.
    let guess = Isometry3::from_parts(
        Translation3::new(5.0, 0.1, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 1f64.to_radians()),
    );
    let r = register(&source, &target, &guess, &RegisterConfig::default()).unwrap();
    assert!(
        r.is_degenerate_along([1.0, 0.0, 0.0]) && r.texture.is_none(),
        "{r:?}"
    );
    let (dt, da) = error(&r.pose, &truth);
    assert!(dt <= 0.01 && da <= 0.05, "{dt} m, {da}°");
}

/// Bad input gets a typed error, not a panic.
#[test]
fn registration_refuses_bad_input() {
    use oramg::traverse::register::RegisterError;
    let target = Target::from_points(vec![[0.0; 3]; 3], vec![Vector3::z(); 3]);
    let err = register(
        &[[0.0; 3]; 2],
        &target,
        &Isometry3::identity(),
        &RegisterConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(err, RegisterError::TooFewPoints { .. }), "{err}");
    let bad = RegisterConfig {
        sample_m: f64::NAN,
        ..RegisterConfig::default()
    };
    let err = register(&[[0.0; 3]; 20], &target, &Isometry3::identity(), &bad).unwrap_err();
    assert_eq!(err, RegisterError::BadConfig("sample_m"));
    // Far apart: no pairs.
    let (points, normals): (Vec<[f64; 3]>, Vec<Vector3<f64>>) = (0..50)
        .map(|k| ([k as f64, 0.0, 0.0], Vector3::z()))
        .unzip();
    let target = Target::from_points(points.clone(), normals);
    let far = Isometry3::translation(0.0, 0.0, 100.0);
    let err = register(&points, &target, &far, &RegisterConfig::default()).unwrap_err();
    assert!(
        matches!(err, RegisterError::NoOverlap { pairs: 0, .. }),
        "{err}"
    );
}

/// `oramg traverse` over three demo stations 4 m apart, each with its own
/// yaw (−6° to 8°), offsets and tilts: from the spacing alone it places
/// the second and third in the first's frame within 1 cm and 0.05° per
/// station, says every pair converged and none degenerate, and writes the
/// three stations' slabs joined.
#[test]
fn oramg_traverse_places_three_demo_stations() {
    let dir = crate::common::scratch("traverse");
    let poses = [
        StationPose::from_yaw_pitch_roll(0.0, 0.0, 0.0, [-4.0, 0.0, 0.0]),
        StationPose::from_yaw_pitch_roll(8.0, 0.5, -0.3, [0.0, 0.2, 0.0]),
        StationPose::from_yaw_pitch_roll(-6.0, -0.4, 0.6, [4.0, -0.1, 0.02]),
    ];
    let mut files = Vec::new();
    let mut total = 0;
    for (k, pose) in poses.iter().enumerate() {
        let (v, t) = station(gallery::Scene::Demo, pose, 3 + k as u64);
        total += v.len();
        let path = dir.join(format!("s{k}.ply"));
        oramg::io::ply::write_ply(
            std::io::BufWriter::new(std::fs::File::create(&path).unwrap()),
            oramg::io::ply::PlyFormat::BinaryLittleEndian,
            &v,
            &t,
            t.len(),
            &Default::default(),
        )
        .unwrap();
        files.push(path.display().to_string());
    }
    let joined = dir.join("all.ply").display().to_string();
    let report = dir.join("traverse.json").display().to_string();
    let mut args = vec!["traverse"];
    args.extend(files.iter().map(String::as_str));
    args.extend([
        "--spacing",
        "4",
        "-o",
        &joined,
        "--report",
        &report,
        "--json",
    ]);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for k in 0..3 {
        for c in 0..3 {
            let at = |v: &serde_json::Value| v["stations"][k]["position_m"][c].as_f64().unwrap();
            assert_eq!(at(&written), at(&j), "station {k}");
        }
    }
    // The joined model: each station's closed model cut to its slab.
    let written_vertices = j["vertices"].as_u64().unwrap() as usize;
    assert!(
        written_vertices > total / 3 && written_vertices < total,
        "{written_vertices} of {total}"
    );
    assert!(
        j["volume_m3"].as_f64().unwrap() > 100.0,
        "{}",
        j["volume_m3"]
    );
    let first = isometry(&poses[0]);
    for k in 1..3 {
        let s = &j["stations"][k];
        let truth = first.inverse() * isometry(&poses[k]);
        let p: Vec<f64> = s["position_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let dt = (Vector3::new(p[0], p[1], p[2]) - truth.translation.vector).norm();
        let rpy: Vec<f64> = s["roll_pitch_yaw_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let got = UnitQuaternion::from_euler_angles(
            rpy[0].to_radians(),
            rpy[1].to_radians(),
            rpy[2].to_radians(),
        );
        let da = (truth.rotation.inverse() * got).angle().to_degrees();
        assert!(dt <= 0.01 && da <= 0.05, "station {k}: {dt} m, {da}°: {s}");
        assert_eq!(s["pair"]["converged"], true, "{s}");
        assert_eq!(s["pair"]["spacing_held"], false, "{s}");
        assert!(
            s["pair"]["degenerate"].as_array().unwrap().is_empty(),
            "{s}"
        );
    }
    let mesh = oramg::io::ply::read_ply_bytes(&std::fs::read(&joined).unwrap()).unwrap();
    assert_eq!(mesh.vertices.len(), written_vertices);
    // Bad input: one station is fine, a missing file is named.
    let (code, _, err) =
        crate::common::oramg(&["traverse", "nope.ply", "--spacing", "4", "-o", &joined]);
    assert_eq!(code, 1);
    assert!(err.contains("nope.ply"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The chain's bad input gets typed errors.
#[test]
fn a_chain_refuses_bad_input() {
    use oramg::traverse::{chain, ChainConfig, Station, TraverseError};
    assert_eq!(
        chain(&[], &ChainConfig::default()),
        Err(TraverseError::NoStations)
    );
    let v = [[0.0f32, 0.0, 0.0]; 3];
    let t = [[0u32, 1, 2]];
    let one = [Station {
        vertices: &v,
        triangles: &t,
    }];
    let bad = ChainConfig {
        spacing_m: f64::INFINITY,
        ..ChainConfig::default()
    };
    assert_eq!(
        chain(&one, &bad),
        Err(TraverseError::BadSpacing(f64::INFINITY))
    );
    // Zero, and past any sensor's reach (issue 35: 1e9 traced a gallery of
    // a billion steps), refused before any work.
    for spacing in [0.0, 1e9, -1e308, oramg::traverse::MAX_SPACING_M + 1.0] {
        let bad = ChainConfig {
            spacing_m: spacing,
            ..ChainConfig::default()
        };
        assert_eq!(chain(&one, &bad), Err(TraverseError::BadSpacing(spacing)));
    }
    // All in one point: no axis to start from.
    assert_eq!(
        chain(&one, &ChainConfig::default()),
        Err(TraverseError::NoAxis(0))
    );
}

/// A station's mesh in its own frame.
type Mesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// Scans every station of a simulated long-drift traverse with `rig`
/// (8 mm noise, each station its own noise), meshed in its own frame.
fn traverse_stations(
    rig: &oramg_core::rig::ValidRig,
    stations: &[oramg::sim::traverse::SimStation],
) -> Vec<Mesh> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut out: Vec<Option<Mesh>> = vec![None; stations.len()];
    let done = std::sync::Mutex::new(&mut out);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(s) = stations.get(k) else { break };
                let config = oramg::sim::traverse::station_gallery(8.0, 11, k);
                let scan = gallery::scan_from(rig, &config, &s.pose);
                let run = run_rig(rig, &scan.ranges).unwrap();
                let mesh = (
                    run.executor.vertices().to_vec(),
                    run.executor.triangles_out().to_vec(),
                );
                done.lock().unwrap()[k] = Some(mesh);
            });
        }
    });
    out.into_iter().map(Option::unwrap).collect()
}

/// The goals on a simulated traverse of the long drift (111 m,
/// a 40° bend, a side drift, a varying section; stations 8–12 m apart,
/// yaw ±15°, tilts ±1.5°, offsets ±0.3 m) from the spacing guess (10 m)
/// alone: consecutive pairs within 1 cm and 0.05° (median), the last
/// station within 10 cm of where it is, the joined model's volume within
/// 1 % of what the stations see, the sections' areas within 0.5 % of the
/// excavation's (median), and a pose uncertainty that grows along the
/// traverse.
fn a_simulated_traverse_meets_the_goals(rig: oramg_core::rig::ValidRig, table: &str) {
    use oramg::sim::traverse as sim;
    use oramg::traverse::{model, solve, Station, TraverseConfig};
    let stations = sim::stations(&sim::TraverseSimConfig::default());
    assert!(stations.len() >= 10);
    let meshes = traverse_stations(&rig, &stations);
    let st: Vec<Station<'_>> = meshes
        .iter()
        .map(|(v, t)| Station {
            vertices: v,
            triangles: t,
        })
        .collect();
    let solution = solve(&st, &TraverseConfig::default()).unwrap();
    let truth = |k: usize| stations[0].pose.isometry().inverse() * stations[k].pose.isometry();
    let mut translation: Vec<f64> = Vec::new();
    let mut rotation: Vec<f64> = Vec::new();
    for p in solution.pairs.iter().filter(|p| p.to == p.from + 1) {
        let want = stations[p.from].pose.isometry().inverse() * stations[p.to].pose.isometry();
        let (dt, da) = error(&p.registration.pose, &want);
        translation.push(dt);
        rotation.push(da);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mt, mr) = (median(&mut translation), median(&mut rotation));
    assert!(
        mt <= 0.01 && mr <= 0.05,
        "{table}: pairs {translation:?} m, {rotation:?}°"
    );
    // Some pairs needed the walls' texture along the gallery, and some
    // non-consecutive pairs joined the graph.
    assert!(solution
        .pairs
        .iter()
        .any(|p| p.registration.texture.is_some()));
    assert!(solution.pairs.iter().any(|p| p.to > p.from + 1 && p.used));
    let last = stations.len() - 1;
    // The traverse's length: its legs added up.
    let travelled: f64 = (1..stations.len())
        .map(|k| (truth(k).translation.vector - truth(k - 1).translation.vector).norm())
        .sum();
    assert!(travelled >= 100.0, "{travelled}");
    let (end, _) = error(&solution.graph.poses[last], &truth(last));
    assert!(end <= 0.10, "{table}: the last station {end} m off");
    let (sigma_first, _) = solution.sigma(1);
    let (sigma_last, _) = solution.sigma(last);
    let size = |s: [f64; 3]| (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    assert!(
        size(sigma_last) > 2.0 * size(sigma_first) && size(sigma_last) > 0.2 * end,
        "{table}: σ {sigma_first:?} → {sigma_last:?}, off {end}"
    );
    // The model, in station 0's frame; the truth in the drift's.
    let joined = model::build(&st, &solution.graph.poses, &model::ModelConfig::default()).unwrap();
    let world = stations[0].pose.isometry();
    let poses: Vec<StationPose> = stations.iter().map(|s| s.pose).collect();
    let seen = sim::visible_volume_m3(&poses, GalleryConfig::default().base_cone_deg, 0.2, &|_| {
        true
    });
    let volume_error = joined.volume_m3() / seen - 1.0;
    assert!(
        volume_error.abs() <= 0.01,
        "{table}: volume {} against {seen} m³",
        joined.volume_m3()
    );
    let mut errors: Vec<f64> = joined
        .sections
        .iter()
        .step_by(2)
        .map(|s| {
            let n = world.rotation * Vector3::from(s.section.normal);
            let p = world * nalgebra::Point3::from(s.section.point);
            let truth = sim::section_area_m2([n.x, n.y, n.z], [p.x, p.y, p.z], 16.0);
            (s.section.area_m2() / truth - 1.0).abs()
        })
        .collect();
    assert!(errors.len() > 100, "{}", errors.len());
    let section_median = median(&mut errors);
    assert!(
        section_median <= 0.005,
        "{table}: sections' median {section_median}"
    );
    // Every station owns a slab; the joined model carries each one's
    // triangles.
    assert_eq!(joined.slabs.len(), stations.len());
    for k in 0..stations.len() as u32 {
        assert!(joined.triangle_station.contains(&k));
    }
    eprintln!(
        "{table}: pairs median {:.2} mm {:.4}°, worst {:.2} mm {:.4}°; end {:.1} mm over {travelled:.1} m; volume {:+.2} %; sections median {:.3} %",
        mt * 1e3,
        mr,
        translation.last().unwrap() * 1e3,
        rotation.last().unwrap(),
        end * 1e3,
        volume_error * 100.0,
        section_median * 100.0
    );
}

#[test]
fn a_simulated_traverse_with_the_thesis_table_meets_the_goals() {
    a_simulated_traverse_meets_the_goals(demo_rig().into_valid().unwrap(), "thesis");
}

#[test]
fn a_simulated_traverse_with_a_real_os1_16_table_meets_the_goals() {
    let text = std::fs::read_to_string(
        crate::common::ouster_data_dir().join("1_14_beta_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    let info = oramg::io::metadata::SensorInfo::from_json(&text).unwrap();
    let mut rig = info.rig(&demo_rig().motor_deg).unwrap();
    rig.min_range_mm = demo_rig().min_range_mm;
    a_simulated_traverse_meets_the_goals(rig.into_valid().unwrap(), "OS-1-16");
}

/// `oramg simulate --traverse` writes a traverse's station recordings,
/// their metadata, the truth and total-station positions; `oramg
/// traverse` over the recordings places them (within 2 cm of the truth
/// with --positions, in the positions' frame), reports every pair, the
/// stations' uncertainty, the slabs' volumes and the sections, and refuses
/// bad input with the file named.
#[test]
fn oramg_traverse_over_simulated_recordings() {
    let dir = crate::common::scratch("traverse-sim");
    let d = dir.display().to_string();
    let (code, out, err) =
        crate::common::oramg(&["simulate", "--traverse", &d, "--stations", "3", "--json"]);
    assert_eq!(code, 0, "{err}");
    let truth: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(truth["stations"].as_array().unwrap().len(), 3);
    let seen = truth["visible_volume_m3"].as_f64().unwrap();
    assert!(seen > 100.0 && seen < truth["excavation_volume_m3"].as_f64().unwrap());
    let file = |f: &str| dir.join(f).display().to_string();
    let pcaps: Vec<String> = (0..3)
        .map(|k| file(&format!("station_{k:02}.pcap")))
        .collect();
    let (metadata, positions) = (file("metadata.json"), file("positions.csv"));
    let (model, report, sections) = (file("model.ply"), file("report.json"), file("sections.csv"));
    let mut args: Vec<&str> = vec!["traverse"];
    args.extend(pcaps.iter().map(String::as_str));
    args.extend([
        "--metadata",
        &metadata,
        "--positions",
        &positions,
        "-o",
        &model,
        "--report",
        &report,
        "--sections",
        &sections,
        "--json",
    ]);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in 0..3 {
        let s = &j["stations"][k];
        let want = &truth["stations"][k]["position_m"];
        let off: f64 = (0..3)
            .map(|c| (s["position_m"][c].as_f64().unwrap() - want[c].as_f64().unwrap()).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(off < 0.02, "station {k}: {off} m off: {s}");
        assert!(s["position_residual_m"].as_f64().unwrap() < 0.02, "{s}");
        assert!(s["slab_volume_m3"].as_f64().unwrap() > 50.0, "{s}");
        if k > 0 {
            assert_eq!(s["pair"]["converged"], true, "{s}");
            assert!(s["sigma_position_m"][0].as_f64().unwrap() > 0.0, "{s}");
        }
    }
    // Station 0 onto 2 overlaps too: three pairs in all.
    assert_eq!(j["pairs"].as_array().unwrap().len(), 3, "{}", j["pairs"]);
    // The slabs' volumes add up to the model's, near what the stations see
    // of the drift (the three stations see less than the whole).
    let sum: f64 = (0..3)
        .map(|k| j["stations"][k]["slab_volume_m3"].as_f64().unwrap())
        .sum();
    assert!((sum - j["volume_m3"].as_f64().unwrap()).abs() < 1e-6);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(written["volume_m3"], j["volume_m3"]);
    let csv = std::fs::read_to_string(&sections).unwrap();
    assert!(csv.starts_with("chainage_m,station,area_m2"), "{csv}");
    assert_eq!(
        csv.lines().count() - 1,
        j["sections"].as_array().unwrap().len()
    );
    let areas: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let mut sorted = areas.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    assert!((11.0..17.0).contains(&median), "{median} m²");
    let mesh = oramg::io::ply::read_ply_bytes(&std::fs::read(&model).unwrap()).unwrap();
    assert_eq!(mesh.vertices.len() as u64, j["vertices"].as_u64().unwrap());
    // Each triangle says its station; every station has some.
    let station = mesh.face_scalar("station").unwrap();
    assert!((0..3).all(|k| station.contains(&f64::from(k))), "stations");
    // One closed model (issue 33: the slabs were side by side, open at
    // their seams): `stats` says closed, `volume` measures it without
    // `close` to the report's figure, `section` cuts it.
    let (code, out, err) = crate::common::oramg(&["stats", &model, "--json"]);
    assert_eq!(code, 0, "{err}");
    let stats: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(stats["closed"], true, "{stats}");
    assert_eq!(stats["boundary_edges"], 0, "{stats}");
    let (code, out, err) = crate::common::oramg(&["volume", &model, "--whole", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (measured, reported) = (
        v["volume_m3"].as_f64().unwrap(),
        j["volume_m3"].as_f64().unwrap(),
    );
    assert!(
        (measured - reported).abs() < 1e-3 * reported,
        "volume {measured} m³, report {reported} m³"
    );
    let cuts = file("cuts");
    let (code, _, err) = crate::common::oramg(&["section", &model, "--every", "2", "-o", &cuts]);
    assert_eq!(code, 0, "{err}");
    // Bad input: a recording without metadata, positions for the wrong
    // number of stations, a position line that is not three numbers.
    let (code, _, err) = crate::common::oramg(&["traverse", &pcaps[0], &pcaps[1], "-o", &model]);
    assert_eq!(code, 1);
    assert!(
        err.contains("--metadata") && err.contains("station_00.pcap"),
        "{err}"
    );
    let mut args: Vec<&str> = vec!["traverse", &pcaps[0], &pcaps[1]];
    args.extend([
        "--metadata",
        &metadata,
        "--positions",
        &positions,
        "-o",
        &model,
    ]);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 1);
    assert!(err.contains("3 position(s) for 2 station(s)"), "{err}");
    let bad = file("bad.csv");
    std::fs::write(&bad, "x,y,z\n1,2,3\n4,five,6\n").unwrap();
    let mut args: Vec<&str> = vec!["traverse", &pcaps[0], &pcaps[1]];
    args.extend(["--metadata", &metadata, "--positions", &bad, "-o", &model]);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 1);
    assert!(err.contains("line 3"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
