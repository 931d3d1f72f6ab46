//! The `oramg` command line end to end: `sphere` and `stats`, JSON output,
//! PLY files, real beam tables, clear errors for bad input, and the
//! behaviour of a Unix tool (help, version, usage errors with exit code 2,
//! a closed stdout).

use crate::common::{oramg, oramg_stdout_closed, ouster_data_dir, scratch};
use serde_json::Value;

fn num(v: &Value, key: &str) -> f64 {
    v.get(key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("JSON lacks number '{key}'"))
}

/// Stdout as one JSON object.
fn parse(out: &str) -> Value {
    let v: Value = serde_json::from_str(out.trim())
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}): {out}"));
    assert!(v.is_object(), "{out}");
    v
}

#[test]
fn sphere_json_has_every_field_and_stats_agree() {
    let dir = scratch("sphere-json");
    let ply = dir.join("s.ply");
    let (code, out, err) = oramg(&["sphere", "--json", "-o", ply.to_str().unwrap()]);
    assert_eq!(code, 0, "stderr: {err}");
    let v = parse(&out);
    for key in [
        "points_total",
        "points_removed",
        "points_kept",
        "triangles_coarse",
        "triangles_fine",
        "triangles_total",
        "boundary_edges",
        "nonmanifold_edges",
        "euler",
    ] {
        num(&v, key);
    }
    assert_eq!(v.get("closed"), Some(&Value::Bool(true)));
    assert_eq!(
        num(&v, "triangles_total"),
        2.0 * num(&v, "points_kept") - 4.0
    );
    assert_eq!(num(&v, "points_total"), 98304.0);
    assert_eq!(
        num(&v, "points_removed") + num(&v, "points_kept"),
        num(&v, "points_total")
    );
    assert_eq!(
        num(&v, "triangles_coarse") + num(&v, "triangles_fine"),
        num(&v, "triangles_total")
    );
    let timings = v.get("timings_ms").expect("timings_ms");
    for stage in ["plan", "sphere", "points", "triangles", "stats", "write"] {
        assert!(num(timings, stage) >= 0.0);
    }

    // `oramg stats` on the written file reports the same mesh.
    let (code, out, err) = oramg(&["stats", ply.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "stderr: {err}");
    let s = parse(&out);
    assert_eq!(num(&s, "triangles"), num(&v, "triangles_total"));
    assert_eq!(num(&s, "vertices"), num(&v, "points_kept"));
    assert_eq!(num(&s, "boundary_edges"), num(&v, "boundary_edges"));
    assert_eq!(num(&s, "euler"), num(&v, "euler"));
    assert_eq!(num(&s, "inward_triangles"), 0.0);
    // The PLY's seam flags let `stats` report coarse and seam quality apart.
    assert_eq!(
        num(&s, "triangles_seam_measured"),
        num(&v, "triangles_fine")
    );
    assert_eq!(
        num(&s, "triangles_coarse_measured"),
        num(&v, "triangles_coarse")
    );
    for key in [
        "min_angle_coarse_p1_deg",
        "min_angle_coarse_median_deg",
        "min_angle_seam_p1_deg",
        "min_angle_seam_median_deg",
    ] {
        assert_eq!(num(&s, key), num(&v, key), "{key}");
        assert!(num(&s, key) > 0.0 && num(&s, key) < 60.0, "{key}");
    }
    // Seam triangles by the donuts they join add up to the fine count.
    assert_eq!(
        num(&v, "seam_one_donut") + num(&v, "seam_two_donut") + num(&v, "seam_three_donut"),
        num(&v, "triangles_fine")
    );
    assert!(num(&v, "seam_three_donut") > 0.0);
}

#[test]
fn ascii_and_binary_files_hold_the_same_mesh() {
    let dir = scratch("ascii");
    let bin = dir.join("b.ply");
    let asc = dir.join("a.ply");
    let args = [
        "sphere",
        "--beams",
        "32",
        "--columns",
        "512",
        "--donuts",
        "5",
        "--step-deg",
        "36",
    ];
    let mut with_bin = args.to_vec();
    with_bin.extend(["-o", bin.to_str().unwrap()]);
    let mut with_asc = args.to_vec();
    with_asc.extend(["--ascii", "-o", asc.to_str().unwrap()]);
    assert_eq!(oramg(&with_bin).0, 0);
    assert_eq!(oramg(&with_asc).0, 0);
    let text = std::fs::read_to_string(&asc).unwrap();
    assert!(text.starts_with("ply\nformat ascii 1.0\n"));
    let a = oramg::io::ply::read_ply_bytes(text.as_bytes()).unwrap();
    let b = oramg::io::ply::read_ply(std::io::BufReader::new(std::fs::File::open(&bin).unwrap()))
        .unwrap();
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.vertices.len(), b.vertices.len());
    for (p, q) in a.vertices.iter().zip(&b.vertices) {
        // ASCII prints the shortest round-tripping decimal of each f32.
        assert_eq!(p, q);
    }
}

#[test]
fn human_output_names_the_counts() {
    let dir = scratch("human");
    let ply = dir.join("h.ply");
    let (code, out, _) = oramg(&["sphere", "-o", ply.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("98304 total"), "{out}");
    assert!(out.contains("removed as overlap"), "{out}");
    assert!(out.contains("wrote"), "{out}");
}

/// The synthetic sphere of every beam table in the test data (with its
/// sensor's 12.163 mm beam-origin offset, the rig `mesh --metadata`
/// builds) is a closed, outward-oriented surface: no folded triangle. The
/// seams are triangulated where the points lie at the sphere's default
/// radius; on the directions alone the beams' offset folded 1 to 7 seam
/// slivers per sphere (OS-0-128, the 512-column recordings). (The OS-2's
/// 22° field of view, narrower than the motor step, leaves gaps no seam
/// bridges: `tests/fine_mesh.rs` checks it outward, not closed.)
#[test]
fn real_beam_tables_mesh_cleanly() {
    let data = ouster_data_dir();
    let dir = scratch("real");
    for (file, beams, columns) in [
        ("2_1_2_os1-991913000010-64_legacy.json", 64.0, "1024"),
        ("1_14_beta_os1-991937000062-16A0_legacy.json", 16.0, "1024"),
        ("1_12_os1-991937000062-16A0_legacy.json", 16.0, "1024"),
        ("2_1_2_os1-991913000010-64.json", 64.0, "1024"),
        ("OS-0-128-U1_v2.3.0_1024x10.json", 128.0, "1024"),
        ("OS-0-32-U1_v2.2.0_1024x10.json", 32.0, "1024"),
        ("OS-1-32-G_v2.1.1_1024x10.json", 32.0, "1024"),
        ("OS-1-64_sensor_config_reduced.json", 64.0, "1024"),
        ("meta.json", 16.0, "1024"),
        ("same_ports.1.json", 128.0, "1024"),
        ("crc_test.json", 128.0, "512"),
        ("windowed_frame1_0.json", 128.0, "512"),
    ] {
        let ply = dir.join("r.ply");
        let meta = data.join(file);
        let (code, out, err) = oramg(&[
            "sphere",
            "--json",
            "--elevations",
            meta.to_str().unwrap(),
            "--columns",
            columns,
            "-o",
            ply.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{file}: {err}");
        let v = parse(&out);
        assert_eq!(num(&v, "beams"), beams, "{file}");
        assert_eq!(num(&v, "nonmanifold_edges"), 0.0, "{file}");
        assert_eq!(num(&v, "orientation_conflicts"), 0.0, "{file}");
        assert_eq!(num(&v, "inward_triangles"), 0.0, "{file}");
        assert_eq!(v.get("closed"), Some(&Value::Bool(true)), "{file}");
        assert_eq!(
            num(&v, "triangles_total"),
            2.0 * num(&v, "points_kept") - 4.0,
            "{file}"
        );
        // The OS1's 33° band overlaps its neighbours as the thesis's does
        // (other sensors' bands are wider or narrower).
        let pct = num(&v, "points_removed") / num(&v, "points_total");
        assert!(
            !file.contains("os1-99") || (0.35..0.45).contains(&pct),
            "{file}: removed {pct}"
        );
    }
}

#[test]
fn bad_arguments_are_usage_errors() {
    for args in [
        vec![],
        vec!["frobnicate"],
        vec!["sphere", "--beams"],
        vec!["sphere", "--beams", "many"],
        vec!["sphere", "--wat"],
        vec!["stats"],
        vec!["stats", "a.ply", "b.ply"],
        vec!["sphere", "--step-deg", "inf"],
        vec!["mesh", "--pcap", "x.pcap"],
    ] {
        let (code, out, err) = oramg(&args);
        assert_eq!(code, 2, "{args:?} should be a usage error");
        // The usage line, or where to find it.
        assert!(
            err.contains("Usage: oramg") || err.contains("try '--help'"),
            "{args:?}: {err}"
        );
        assert!(out.is_empty(), "{args:?}: {out}");
    }
}

#[test]
fn help_and_version_go_to_stdout() {
    for args in [vec!["--help"], vec!["help"], vec!["-h"]] {
        let (code, out, err) = oramg(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        for cmd in ["demo", "sphere", "mesh", "verify", "bench", "stats"] {
            assert!(
                out.contains(&format!("\n  {cmd} ")),
                "{args:?} lists {cmd}: {out}"
            );
        }
        assert!(out.contains("oramg sphere --beams 32"), "{out}");
    }
    // Per-command help names the command's flags and their defaults, the
    // same through `help CMD`.
    let (code, out, err) = oramg(&["mesh", "--help"]);
    assert_eq!(code, 0, "{err}");
    for flag in [
        "--metadata <M.json>",
        "--pcap <F.pcap>",
        "--donuts <N>",
        "--step-deg <F>",
        "--motor-deg <a,b,…>",
        "-o, --output <FILE>",
        "--ascii",
        "--json",
        "--vertex-ids",
        "--max-range-ratio <F>",
        "--min-range-mm <N>",
        "--max-range-mm <N>",
        "--backend <BACKEND>",
        "else 33.537]",
    ] {
        assert!(out.contains(flag), "mesh --help lacks {flag}: {out}");
    }
    let (code, via_help, _) = oramg(&["help", "mesh"]);
    assert_eq!(code, 0);
    assert_eq!(via_help, out);
    let (code, out, _) = oramg(&["sphere", "-h"]);
    assert_eq!(code, 0);
    assert!(out.contains("--elevations <thesis|FILE.json>"), "{out}");
    assert!(out.contains("--radius-mm <F>"), "{out}");
    for args in [["--version"], ["-V"]] {
        let (code, out, _) = oramg(&args);
        assert_eq!(code, 0);
        assert_eq!(out, format!("oramg {}\n", env!("CARGO_PKG_VERSION")));
    }
}

#[test]
fn typos_get_a_suggestion() {
    let (code, _, err) = oramg(&["sphere", "--beam", "16"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("unexpected argument '--beam'") && err.contains("'--beams'"),
        "{err}"
    );
    let (code, _, err) = oramg(&["mesh", "--metdata", "m.json", "--pcap", "f.pcap"]);
    assert_eq!(code, 2);
    assert!(err.contains("'--metadata'"), "{err}");
    let (code, _, err) = oramg(&["mseh"]);
    assert_eq!(code, 2);
    assert!(err.contains("'mesh'"), "{err}");
}

#[test]
fn a_repeated_flag_is_a_usage_error() {
    for args in [
        vec!["sphere", "--beams", "16", "--beams", "32"],
        vec!["sphere", "--beams=16", "--beams=32"],
        vec!["sphere", "-o", "a.ply", "--output", "b.ply"],
        vec!["stats", "a.ply", "--json", "--json"],
    ] {
        let (code, _, err) = oramg(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(
            err.contains("cannot be used multiple times"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn conflicting_flags_are_usage_errors() {
    for other in [["--step-deg", "30"], ["--donuts", "2"]] {
        let mut args = vec!["mesh", "--metadata", "m.json", "--pcap", "f.pcap"];
        args.extend(other);
        args.extend(["--motor-deg", "0,30"]);
        let (code, _, err) = oramg(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains("cannot be used with"), "{args:?}: {err}");
        assert!(err.contains("--motor-deg"), "{args:?}: {err}");
    }
}

#[test]
fn out_of_range_values_are_usage_errors() {
    for (args, needle) in [
        (vec!["sphere", "--beams", "12"], "power of two in 8..=128"),
        (vec!["sphere", "--beams", "256"], "power of two in 8..=128"),
        (
            vec!["sphere", "--columns", "16384"],
            "power of two in 256..=8192",
        ),
        (
            vec!["sphere", "--columns", "1000"],
            "power of two in 256..=8192",
        ),
        (vec!["sphere", "--donuts", "0"], "1..=64"),
        (vec!["sphere", "--donuts", "65"], "1..=64"),
        (vec!["sphere", "--radius-mm", "-5"], "above 0"),
        (vec!["sphere", "--radius-mm", "0"], "above 0"),
        (vec!["sphere", "--radius-mm", "nan"], "above 0"),
        (vec!["sphere", "--step-deg", "nan"], "finite"),
        (vec!["demo", "--noise-mm", "-3"], "between 0 and 1000"),
        (
            vec![
                "mesh",
                "--metadata",
                "m",
                "--pcap",
                "p",
                "--max-range-ratio",
                "0.5",
            ],
            "0 (off)",
        ),
        (
            vec![
                "mesh",
                "--metadata",
                "m",
                "--pcap",
                "p",
                "--min-range-mm",
                "0",
            ],
            "1..=1048575",
        ),
        (
            vec!["mesh", "--metadata", "m", "--pcap", "p", "--donuts", "99"],
            "1..=64",
        ),
        (
            vec![
                "mesh",
                "--metadata",
                "m",
                "--pcap",
                "p",
                "--motor-deg",
                "0,x",
            ],
            "list of angles",
        ),
        (vec!["bench", "--backend", "cpu", "--runs", "0"], "--runs"),
        (
            vec!["verify", "--backend", "cpu"],
            "possible values: cuda, auto",
        ),
    ] {
        let (code, _, err) = oramg(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("invalid value"), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // Negative numbers are values, not flags, where they can be valid.
    let dir = scratch("negative");
    let ply = dir.join("n.ply");
    let (code, out, err) = oramg(&[
        "sphere",
        "--step-deg",
        "-33.537",
        "--json",
        "-o",
        ply.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(num(&parse(&out), "step_deg"), -33.537);
}

#[test]
fn a_closed_stdout_ends_quietly_with_success() {
    let dir = scratch("pipe");
    let ply = dir.join("s.ply");
    let ply = ply.to_str().unwrap();
    // `oramg sphere --json -o s.ply | true`
    let (code, err) = oramg_stdout_closed(&["sphere", "--json", "-o", ply]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err, "");
    // The file was written before the report.
    assert!(std::fs::metadata(ply).unwrap().len() > 1000);
    // `oramg stats s.ply | head -c1`, text and JSON.
    for args in [vec!["stats", ply], vec!["stats", ply, "--json"]] {
        let (code, err) = oramg_stdout_closed(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert_eq!(err, "", "{args:?}");
    }
    // A failure still says so when nobody reads stdout.
    let missing = dir.join("missing.ply");
    let (code, err) = oramg_stdout_closed(&["stats", missing.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("cannot open"), "{err}");
}

#[test]
fn failures_say_what_was_being_done_and_why() {
    let dir = scratch("chain");
    let meta = dir.join("m.json");
    let (code, out, err) = oramg(&[
        "mesh",
        "--metadata",
        meta.to_str().unwrap(),
        "--pcap",
        "f.pcap",
    ]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert!(
        err.starts_with(&format!(
            "oramg: error: cannot read metadata {}: ",
            meta.display()
        )),
        "{err}"
    );
    assert!(err.contains("No such file"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    std::fs::write(&meta, "{\"beam_altitude_angles\": [1, 2}").unwrap();
    let (code, _, err) = oramg(&[
        "mesh",
        "--metadata",
        meta.to_str().unwrap(),
        "--pcap",
        "f.pcap",
    ]);
    assert_eq!(code, 1);
    assert!(
        err.starts_with(&format!(
            "oramg: error: reading metadata {}: ",
            meta.display()
        )),
        "{err}"
    );
}

#[test]
fn no_progress_output_in_pipes() {
    let data = ouster_data_dir();
    let dir = scratch("quiet");
    let ply = dir.join("m.ply");
    let (code, out, err) = oramg(&[
        "mesh",
        "--metadata",
        data.join("OS-1-64_sensor_config_reduced.json")
            .to_str()
            .unwrap(),
        "--pcap",
        data.join("OS-1-64_1024x10_fw20.pcap").to_str().unwrap(),
        "-o",
        ply.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    // stderr is a pipe here: no bar, no carriage returns, nothing at all.
    assert_eq!(err, "");
}

#[test]
fn bad_rigs_and_files_are_clear_failures() {
    let dir = scratch("bad");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["sphere".into(), "--radius-mm".into(), "2000000".into()],
            "synthetic scene",
        ),
        (
            vec![
                "sphere".into(),
                "--elevations".into(),
                dir.join("missing.json").display().to_string(),
            ],
            "cannot read",
        ),
        (
            vec![
                "stats".into(),
                dir.join("missing.ply").display().to_string(),
            ],
            "cannot open",
        ),
    ];
    for (args, needle) in cases {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = oramg(&refs);
        assert_eq!(code, 1, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let flat = dir.join("flat.json");
    std::fs::write(&flat, "[1, 2, 2, 3, 4, 5, 6, 7]").unwrap();
    let (code, _, err) = oramg(&["sphere", "--elevations", flat.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("not strictly monotonic"), "{err}");
    let mismatch = dir.join("eight.json");
    std::fs::write(&mismatch, "[8, 6, 4, 2, 0, -2, -4, -6]").unwrap();
    let (code, _, err) = oramg(&[
        "sphere",
        "--beams",
        "16",
        "--elevations",
        mismatch.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("lists 8 elevations"), "{err}");
    let junk = dir.join("junk.ply");
    std::fs::write(
        &junk,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n",
    )
    .unwrap();
    let (code, _, err) = oramg(&["stats", junk.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("lacks x, y or z"), "{err}");
    let out_of_range = dir.join("oor.ply");
    std::fs::write(
        &out_of_range,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 1 2\n",
    )
    .unwrap();
    let (code, _, err) = oramg(&["stats", out_of_range.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("refers to vertex 1"), "{err}");
}

#[test]
fn cpu_bench_prints_every_configuration() {
    let (code, out, err) =
        crate::common::oramg(&["bench", "--backend", "cpu", "--runs", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = parse(&out);
    let rows = v.get("rows").and_then(Value::as_array).expect("rows");
    assert_eq!(rows.len(), 9);
    let field = |r: &Value, k: &str| r.get(k).and_then(Value::as_f64).expect(k);
    for (r, (beams, columns)) in rows.iter().zip(oramg_core::rig::THESIS_CONFIGS) {
        assert_eq!(field(r, "beams"), f64::from(beams));
        assert_eq!(field(r, "columns"), f64::from(columns));
        assert!(field(r, "plan_ms") > 0.0 && field(r, "frame_ms") > 0.0);
        // The full sphere closes in every configuration.
        assert_eq!(field(r, "triangles"), 2.0 * field(r, "vertices") - 4.0);
        assert!(field(r, "thesis_rtx2070_ms") > 1.0);
    }
    // Progress on stderr, one line per configuration.
    assert_eq!(err.lines().filter(|l| l.starts_with("bench ")).count(), 9);
    let (code, _, err) = crate::common::oramg(&["bench", "--backend", "cpu", "--runs", "x"]);
    assert_eq!(code, 2, "{err}");
}

/// `stats` text and JSON agree on open and closed (issue 33): an open
/// mesh has no volume in either (JSON `null`), a closed one its volume in
/// both; `close` refuses a mesh without triangles (issue 35: it printed
/// "volume NaN m³" and exited 0).
#[test]
fn stats_gives_a_volume_only_for_a_closed_mesh_and_close_refuses_an_empty_one() {
    let dir = scratch("stats-open-closed");
    let ply = |name: &str, triangles: &[[u32; 3]]| {
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut text = format!(
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
            triangles.len()
        );
        for p in v {
            text += &format!("{} {} {}\n", p[0], p[1], p[2]);
        }
        for t in triangles {
            text += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
        }
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    };
    let tetra = ply("tetra.ply", &[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]);
    let open = ply("open.ply", &[[0, 2, 1], [0, 1, 3]]);
    let empty = ply("empty.ply", &[]);
    let json = |f: &str| -> serde_json::Value {
        let (code, out, err) = oramg(&["stats", f, "--json"]);
        assert_eq!(code, 0, "{err}");
        parse(&out)
    };
    let closed = json(&tetra);
    assert_eq!(closed["closed"], true);
    assert!(
        (closed["volume_m3"].as_f64().unwrap() - 1.0 / 6.0).abs() < 1e-6,
        "{closed}"
    );
    let (_, text, _) = oramg(&["stats", &tetra]);
    assert!(text.contains("0.166667 m³"), "{text}");
    let v = json(&open);
    assert_eq!(v["closed"], false);
    assert!(v["volume_m3"].is_null(), "{v}");
    let (_, text, _) = oramg(&["stats", &open]);
    assert!(text.contains("none: the mesh is open"), "{text}");
    let out = dir.join("closed.ply").display().to_string();
    let (code, _, err) = oramg(&["close", &empty, "-o", &out]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("holds no triangle"), "{err}");
    assert!(!err.contains("NaN"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
