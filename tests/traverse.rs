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
    let r = p.rotation;
    let m = nalgebra::Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    );
    let rotation = UnitQuaternion::from_matrix(&m);
    Isometry3::from_parts(Translation3::from(Vector3::from(p.translation)), rotation)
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
