//! The rig calibration file (`rig.toml`): the committed example loads, the
//! metadata's `lidar_to_sensor_transform` places points where the Ouster
//! SDK does, the lever arm places them where the rig's geometry says, bad
//! fields are named and the commands' flags beat the file.
//!
//! The SDK's values are `tests/data/sdk_xyz.json`, made by
//! `tests/data/make_sdk_xyz.py` with ouster-sdk 1.0.1 (`XYZLut(info)`:
//! sensor-frame XYZ, the transform applied) from the shared recordings.

use std::path::PathBuf;

use crate::common::{oramg, ouster_data_dir, scratch};
use oramg::io::metadata::SensorInfo;
use oramg::io::rigfile::{MotorSpec, RigFile, RigFileError};
use oramg_core::geometry::for_each_world_ray;
use oramg_core::rig::Mounting;
use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The XYZ budget of `tests/profiles.rs`: 1e-7 × range + 1 µm.
fn budget_m(range_mm: u32) -> f64 {
    1e-7 * f64::from(range_mm) / 1000.0 + 1e-6
}

fn sdk_cases() -> Vec<Value> {
    let text = std::fs::read_to_string(repo().join("tests/data/sdk_xyz.json")).unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    doc["cases"].as_array().unwrap().clone()
}

fn info_of(case: &Value) -> SensorInfo {
    let meta = case["metadata"].as_str().unwrap();
    let text = std::fs::read_to_string(ouster_data_dir().join(meta)).unwrap();
    SensorInfo::from_json(&text).unwrap()
}

fn xyz_of(sample: &Value) -> [f64; 3] {
    let v = sample["xyz_m"].as_array().unwrap();
    [0, 1, 2].map(|k| v[k].as_f64().unwrap())
}

#[test]
fn the_example_rig_file_loads() {
    let path = repo().join("examples/rig.toml");
    let file = RigFile::load(&path).unwrap();
    assert_eq!(
        file.motor,
        Some(MotorSpec::Step {
            step_deg: 33.537,
            count: 6
        })
    );
    assert_eq!(file.lever_arm_mm, [50.0, 0.0, 0.0]);
    assert_eq!(file.mounting, Mounting::THESIS);
    assert_eq!(
        (file.min_range_mm, file.max_range_mm),
        (Some(300), Some(120_000))
    );
    assert_eq!(file.max_range_ratio_permille, Some(1500));
    assert!(file.lidar_to_sensor);
    assert_eq!(file.sensor.as_deref(), Some("os-122201000998.local"));
    // The metadata path is relative to the rig file: the test recordings'.
    let meta = file.metadata.clone().unwrap();
    assert_eq!(
        meta,
        repo().join("examples/../tests/data/ouster/OS-1-32-G_v2.1.1_1024x10.json")
    );
    // The same metadata, read where the tests keep the recordings.
    let info = SensorInfo::from_json(
        &std::fs::read_to_string(ouster_data_dir().join(meta.file_name().unwrap())).unwrap(),
    )
    .unwrap();
    let rig = file
        .sensor_rig(&info, &file.motor_deg().unwrap())
        .unwrap()
        .into_valid()
        .unwrap();
    assert_eq!((rig.beams(), rig.columns(), rig.donuts()), (32, 1024, 6));
    assert_eq!(rig.min_range_mm(), 300);
    // The lever arm plus the transform's 36.18 mm along the spin axis
    // (sensor z is motor x in the thesis mounting).
    let l = rig.lever_arm_mm();
    assert!(
        (l[0] - (50.0 + info.lidar_to_sensor[11])).abs() < 1e-12,
        "{l:?}"
    );
}

/// With the identity mounting, no lever arm and one donut at 0°, the
/// plan's points are the SDK's sensor-frame XYZ: the transform is applied
/// as the SDK applies it.
#[test]
fn lidar_to_sensor_transform_matches_the_sdk() {
    let cases = sdk_cases();
    assert_eq!(cases.len(), 3);
    for case in &cases {
        let info = info_of(case);
        let name = case["metadata"].as_str().unwrap();
        // The recordings' transform is the SDK default's rotation (x and y
        // flipped) and a translation: a test that it matters.
        assert_ne!(info.lidar_to_sensor[11], 0.0, "{name}");
        let rig = info
            .rig_in_sensor_frame(&[0.0], Mounting::IDENTITY, [0.0; 3])
            .unwrap()
            .into_valid()
            .unwrap();
        let mut rays = vec![([0.0; 3], [0.0; 3]); rig.shape().points() as usize];
        for_each_world_ray(&rig, |id, d, o| rays[id as usize] = (d, o));
        let plan = oramg_cpu_ref::OwnedPlan::build(&rig).ok();
        let samples = case["samples"].as_array().unwrap();
        assert!(samples.len() >= 50, "{name}");
        let mut checked = 0;
        for s in samples {
            let n = |k: &str| s[k].as_f64().unwrap() as u32;
            let (beam, column, range) = (n("beam"), n("column"), n("range_mm"));
            if range == 0 {
                continue;
            }
            let id = rig.shape().point_id(0, column, beam) as usize;
            let (d, o) = rays[id];
            let expect = xyz_of(s);
            for k in 0..3 {
                let p = (f64::from(range) * d[k] + o[k]) / 1000.0;
                let e = (p - expect[k]).abs();
                assert!(
                    e <= budget_m(range),
                    "{name} ({column}, {beam}): off by {e} m"
                );
            }
            // The f32 tables the mesh is made from.
            if let Some(plan) = &plan {
                let v = plan.view();
                let p = oramg_core::frame::point_xyz(range, v.direction[id], v.origin[id]);
                for k in 0..3 {
                    let e = (f64::from(p[k]) - expect[k]).abs();
                    assert!(e <= budget_m(range), "{name} f32 ({column}, {beam}): {e} m");
                }
            }
            checked += 1;
        }
        assert!(checked >= 50, "{name}: {checked}");
    }
}

/// On a turned, side-mounted rig with a lever arm, each point is
/// `Rz(motor) · (lever arm + mounting · sdk_xyz)`, computed here from the
/// SDK's sensor-frame XYZ alone.
#[test]
fn lever_arm_and_mounting_place_the_sdk_points() {
    let lever = [50.0, -20.0, 35.0];
    let motor = [0.0, 33.537, 200.0];
    for case in &sdk_cases() {
        let info = info_of(case);
        let rig = info
            .rig_in_sensor_frame(&motor, Mounting::THESIS, lever)
            .unwrap()
            .into_valid()
            .unwrap();
        let mut rays = vec![([0.0; 3], [0.0; 3]); rig.shape().points() as usize];
        for_each_world_ray(&rig, |id, d, o| rays[id as usize] = (d, o));
        for s in case["samples"].as_array().unwrap().iter().take(40) {
            let n = |k: &str| s[k].as_f64().unwrap() as u32;
            let (beam, column, range) = (n("beam"), n("column"), n("range_mm"));
            if range == 0 {
                continue;
            }
            let q = xyz_of(s).map(|x| x * 1000.0);
            // Thesis mounting: motor = (z, y, −x) of the sensor frame.
            let m = [lever[0] + q[2], lever[1] + q[1], lever[2] - q[0]];
            for (k, deg) in motor.iter().enumerate() {
                let (sin, cos) = deg.to_radians().sin_cos();
                let expect = [cos * m[0] - sin * m[1], sin * m[0] + cos * m[1], m[2]];
                let id = rig.shape().point_id(k as u32, column, beam) as usize;
                let (d, o) = rays[id];
                for a in 0..3 {
                    let e = (f64::from(range) * d[a] + o[a] - expect[a]).abs() / 1000.0;
                    assert!(e <= budget_m(range), "donut {k} ({column}, {beam}): {e} m");
                }
            }
        }
    }
}

#[test]
fn bad_rig_files_name_the_field() {
    let dir = scratch("bad-rig");
    for (i, (text, field)) in [
        ("[motor]\nstep_deg = 30.0\ncount = 0\n", "motor.count"),
        (
            "[motor]\nstep_deg = 30.0\ncount = 2\nangles_deg = [0, 1]\n",
            "motor.angles_deg",
        ),
        ("lever_arm_mm = [0, 0, inf]\n", "lever_arm_mm"),
        ("[range]\nmin_mm = 900\nmax_mm = 800\n", "range.max_mm"),
        ("[motor]\ncount = 2\nturn = 3\n", "motor.turn"),
        ("metadata = 3\n", "metadata"),
    ]
    .into_iter()
    .enumerate()
    {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let e = RigFile::load(&path).unwrap_err();
        let named = match &e {
            RigFileError::Toml { field, .. } => field.clone(),
            RigFileError::Invalid { field, .. } => (*field).to_owned(),
            other => panic!("{text}: {other}"),
        };
        assert_eq!(named, field, "{text}");
        // The commands fail with 1 and say which file and field.
        let (code, _, err) = oramg(&["sphere", "--rig", path.to_str().unwrap()]);
        assert_eq!(code, 1, "{text}: {err}");
        assert!(err.contains(&format!("'{field}'")), "{text}: {err}");
        assert!(err.contains(path.to_str().unwrap()), "{err}");
    }
    let (code, _, err) = oramg(&["demo", "--rig", "/nonexistent/rig.toml"]);
    assert_eq!(code, 1);
    assert!(err.contains("cannot read /nonexistent/rig.toml"), "{err}");
    // A metadata file the rig file names but that is not there.
    let path = dir.join("missing-meta.toml");
    std::fs::write(&path, "metadata = \"nowhere.json\"\n").unwrap();
    let (code, _, err) = oramg(&["sphere", "--rig", path.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("nowhere.json"), "{err}");
}

fn json_of(args: &[&str]) -> Value {
    let (code, out, err) = oramg(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn flags_beat_the_rig_file() {
    let dir = scratch("rig-overrides");
    let rig = dir.join("rig.toml");
    std::fs::write(
        &rig,
        "lever_arm_mm = [20, 0, 0]\n[motor]\nstep_deg = 40.0\ncount = 4\n",
    )
    .unwrap();
    let rig = rig.to_str().unwrap();
    let ply = dir.join("s.ply");
    let ply = ply.to_str().unwrap();
    let base = [
        "sphere",
        "--beams",
        "8",
        "--columns",
        "256",
        "--json",
        "-o",
        ply,
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        json_of(&a)
    };
    // The file's motor and lever arm. (The 20 mm arm moves the points at
    // the 1 m radius further than overlap removal allows for at its 5 m
    // parallax range: the seams are charted there instead, and it is said.)
    let mut args = base.to_vec();
    args.extend_from_slice(&["--rig", rig]);
    let (code, _, err) = oramg(&args);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("charted at the seam parallax range, 5000 mm"),
        "{err}"
    );
    let j = with(&["--rig", rig]);
    assert_eq!(
        (j["donuts"].as_u64(), j["step_deg"].as_f64()),
        (Some(4), Some(40.0))
    );
    assert_eq!(j["lever_arm_mm"][0].as_f64(), Some(20.0));
    // Each flag beats its field, the others stay the file's.
    let j = with(&["--rig", rig, "--donuts", "3"]);
    assert_eq!(
        (j["donuts"].as_u64(), j["step_deg"].as_f64()),
        (Some(3), Some(40.0))
    );
    let j = with(&["--rig", rig, "--step-deg", "50"]);
    assert_eq!(
        (j["donuts"].as_u64(), j["step_deg"].as_f64()),
        (Some(4), Some(50.0))
    );
    let j = with(&["--rig", rig, "--lever-arm-mm", "0,7,0"]);
    assert_eq!(j["lever_arm_mm"][1].as_f64(), Some(7.0));
    assert_eq!(j["lever_arm_mm"][0].as_f64(), Some(0.0));
    // Without the file: the thesis defaults, no lever arm.
    let j = with(&[]);
    assert_eq!(
        (j["donuts"].as_u64(), j["step_deg"].as_f64()),
        (Some(6), Some(33.537))
    );
    assert_eq!(j["lever_arm_mm"][0].as_f64(), Some(0.0));
    assert!(j.get("seams").is_none());

    // `mesh`: the example's 6 donuts need 6 frames; --donuts 1 beats it,
    // and --max-range-ratio beats its 1.5.
    let d = ouster_data_dir();
    let pcap = d.join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let pcap = pcap.to_str().unwrap();
    let meta = d.join("OS-1-32-G_v2.1.1_1024x10.json");
    let meta = meta.to_str().unwrap();
    let example = repo().join("examples/rig.toml");
    let example = example.to_str().unwrap();
    let mesh = dir.join("m.ply");
    let mesh = mesh.to_str().unwrap();
    let (code, _, err) = oramg(&[
        "mesh",
        "--rig",
        example,
        "--metadata",
        meta,
        "--pcap",
        pcap,
        "-o",
        mesh,
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("6 donut(s) were asked for"), "{err}");
    let m = |extra: &[&str]| {
        let mut a = vec![
            "mesh",
            "--rig",
            example,
            "--metadata",
            meta,
            "--pcap",
            pcap,
            "--json",
            "-o",
            mesh,
        ];
        a.extend_from_slice(extra);
        json_of(&a)
    };
    let j = m(&["--donuts", "1"]);
    assert_eq!(j["donuts"].as_u64(), Some(1));
    let off = m(&["--donuts", "1", "--max-range-ratio", "0"]);
    assert!(j["triangles_dropped_discontinuity"].as_u64().unwrap() > 0);
    assert_eq!(off["triangles_dropped_discontinuity"].as_u64(), Some(0));
    // The rig file's range window (from 0.3 m) leaves more points out of
    // range than the plain metadata's (from 1 mm).
    let plain = json_of(&[
        "mesh",
        "--metadata",
        meta,
        "--pcap",
        pcap,
        "--json",
        "-o",
        mesh,
    ]);
    assert!(
        j["points_out_of_range"].as_u64() > plain["points_out_of_range"].as_u64(),
        "{} vs {}",
        j["points_out_of_range"],
        plain["points_out_of_range"]
    );
    // Rigid motion (transform, mounting, lever arm) moves the mesh but
    // leaves its area: the same recording, one donut, both ways.
    let same = m(&[
        "--donuts",
        "1",
        "--min-range-mm",
        "1",
        "--max-range-mm",
        "1048575",
    ]);
    let (a, b) = (
        same["area_m2"].as_f64().unwrap(),
        plain["area_m2"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-3 * b, "{a} vs {b}");
    // A rig file without metadata needs --metadata.
    let bare = dir.join("bare.toml");
    std::fs::write(&bare, "lever_arm_mm = [1, 0, 0]\n").unwrap();
    let (code, _, err) = oramg(&[
        "mesh",
        "--rig",
        bare.to_str().unwrap(),
        "--pcap",
        pcap,
        "-o",
        mesh,
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("give --metadata or a rig file that names one"),
        "{err}"
    );

    // `demo`: the file's motor (4 donuts, 256 packets) and lever arm, the
    // flag's lever arm beating it; the ground truth still holds.
    let demo_rig = dir.join("demo.toml");
    std::fs::write(
        &demo_rig,
        "lever_arm_mm = [30, 0, 0]\n[motor]\nstep_deg = 45.0\ncount = 4\n",
    )
    .unwrap();
    let gallery = dir.join("g.ply");
    let j = json_of(&[
        "demo",
        "--rig",
        demo_rig.to_str().unwrap(),
        "--lever-arm-mm",
        "0,40,0",
        "--json",
        "-o",
        gallery.to_str().unwrap(),
    ]);
    assert_eq!(j["packets"].as_u64(), Some(4 * 64));
    // Deterministic (seeded noise): the figures are exact (88 837
    // triangles with the seams charted on the rays' directions; charted
    // where the points lie at the 5 m parallax range, 8 more seam
    // triangles).
    let median = j["median_vertex_error_m"].as_f64().unwrap();
    assert!((median - 0.0036670401317018386).abs() <= 1e-12, "{j}");
    assert_eq!(
        (j["vertices"].as_u64(), j["triangles_total"].as_u64()),
        (Some(45787), Some(88845)),
        "{j}"
    );
    assert_eq!(j["triangles_over_edge_bound"].as_u64(), Some(0));
}

/// `oramg mesh --lidar-to-sensor` without a rig file applies the
/// metadata's transform as a rig file naming only the metadata does (the
/// same PLY bytes), which differs from the lidar-frame mesh; with a rig
/// file that turns the transform off, the flag is a contradiction.
#[test]
fn the_lidar_to_sensor_flag_is_a_rig_file_of_the_metadata() {
    let dir = scratch("lidar-to-sensor");
    let data = ouster_data_dir();
    let meta = data.join("OS-1-32-G_v2.1.1_1024x10.json");
    let pcap = data.join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let (meta, pcap) = (meta.to_str().unwrap(), pcap.to_str().unwrap());
    let out = |n: &str| dir.join(n).display().to_string();
    let mesh = |extra: &[&str], ply: &str| {
        let mut args = vec!["mesh", "--pcap", pcap, "-o", ply];
        args.extend(extra);
        let (code, _, err) = oramg(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        std::fs::read(ply).unwrap()
    };
    let lidar_frame = mesh(&["--metadata", meta], &out("lidar.ply"));
    let flagged = mesh(&["--metadata", meta, "--lidar-to-sensor"], &out("flag.ply"));
    let rig = dir.join("rig.toml");
    std::fs::write(&rig, format!("metadata = {meta:?}\n")).unwrap();
    let rig = rig.to_str().unwrap();
    let from_file = mesh(&["--rig", rig], &out("file.ply"));
    assert!(
        flagged == from_file,
        "--lidar-to-sensor differs from the rig file"
    );
    assert!(flagged != lidar_frame, "the transform changed nothing");
    std::fs::write(
        dir.join("off.toml"),
        format!("metadata = {meta:?}\nlidar_to_sensor = false\n"),
    )
    .unwrap();
    let off = dir.join("off.toml").display().to_string();
    let (code, _, err) = oramg(&[
        "mesh",
        "--pcap",
        pcap,
        "--rig",
        &off,
        "--lidar-to-sensor",
        "-o",
        &out("x.ply"),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--lidar-to-sensor contradicts"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A lever arm inside ±1000 mm in the rig file that leaves the bound only
/// once the metadata's lidar_to_sensor translation is added says so,
/// with both parts and the sum (OS-1-32: 36.18 mm along the motor
/// frame's x for the thesis mounting).
#[test]
fn a_lever_arm_out_of_bounds_only_with_the_transform_says_why() {
    let dir = scratch("rig-lever-sum");
    std::fs::create_dir_all(&dir).unwrap();
    let meta = ouster_data_dir().join("OS-1-32-G_v2.1.1_1024x10.json");
    let pcap = ouster_data_dir().join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let rig = dir.join("rig.toml");
    let ply = dir.join("m.ply");
    for (x, ok) in [(990.0, false), (960.0, true)] {
        std::fs::write(
            &rig,
            format!(
                "metadata = {:?}\nlever_arm_mm = [{x:.1}, 0.0, 0.0]\n",
                meta.to_str().unwrap()
            ),
        )
        .unwrap();
        let (code, _, err) = oramg(&[
            "mesh",
            "--rig",
            rig.to_str().unwrap(),
            "--pcap",
            pcap.to_str().unwrap(),
            "-o",
            ply.to_str().unwrap(),
        ]);
        if ok {
            assert_eq!(code, 0, "{err}");
        } else {
            assert_eq!(code, 1, "{err}");
            assert!(
                err.contains("lever arm x: the rig file's 990 mm plus the metadata's lidar_to_sensor translation (36.180 mm"),
                "{err}"
            );
            assert!(err.contains("is 1026.180 mm, outside ±1000 mm"), "{err}");
            // The synthetic commands (sphere, demo, simulate) say it too.
            let (code, _, err) = oramg(&[
                "sphere",
                "--rig",
                rig.to_str().unwrap(),
                "-o",
                ply.to_str().unwrap(),
            ]);
            assert_eq!(code, 1, "{err}");
            assert!(
                err.contains(
                    "the rig file's 990 mm plus the metadata's lidar_to_sensor translation"
                ),
                "{err}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
