//! Hostile inputs, one regression test each: bad PLY and other mesh files,
//! bad metadata, extreme packet formats, fragment floods and absurd survey
//! flags give clear errors (or counts) quickly, never a panic, an abort, a
//! runaway loop or allocation, or a silent NaN.

use std::time::{Duration, Instant};

use crate::common::{oramg, scratch};
use oramg::io::metadata::SensorInfo;
use oramg::io::pcap::{parse_udp, MAX_FRAGMENTS_PER_DATAGRAM, MAX_PENDING_DATAGRAMS};
use oramg::io::ply::read_ply_bytes;
use oramg::sim::faults::fragment_flood;
use oramg_core::packet::{ChannelMap, PacketFormat, Profile};

/// `oramg stats` on `text` fails with exit code 1 (not a panic or an
/// abort), within `limit`, saying `needle`.
fn stats_refuses(name: &str, text: &[u8], needle: &str, limit: Duration) {
    let dir = scratch(name);
    let path = dir.join("bad.ply");
    std::fs::write(&path, text).unwrap();
    let started = Instant::now();
    let (code, out, err) = oramg(&["stats", path.to_str().unwrap()]);
    let took = started.elapsed();
    assert_eq!(code, 1, "{name}: exit {code}, stdout {out}, stderr {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
    assert!(err.contains(needle), "{name}: want '{needle}' in: {err}");
    assert!(took < limit, "{name}: took {took:?}");
    let _ = std::fs::remove_dir_all(dir);
}

const HEADER: &str =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar int vertex_indices\n";

#[test]
fn a_ply_with_two_face_elements_is_an_error() {
    let body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    let twice = format!(
        "{HEADER}element face 1\nproperty list uchar int vertex_indices\nend_header\n{body}3 0 1 2\n"
    );
    stats_refuses(
        "two-faces",
        twice.as_bytes(),
        "face",
        Duration::from_secs(10),
    );
    let with_seam = format!(
        "{HEADER}element face 1\nproperty list uchar int vertex_indices\nproperty uchar seam\n\
         end_header\n{body}3 0 1 2 1\n"
    );
    stats_refuses(
        "two-faces-seam",
        with_seam.as_bytes(),
        "face",
        Duration::from_secs(10),
    );
    assert!(read_ply_bytes(twice.as_bytes()).is_err());
}

#[test]
fn a_ply_count_of_1e12_is_refused_before_allocating() {
    for (name, ply) in [
        (
            "count-1e12",
            "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n\
             property float y\nproperty float z\nend_header\n",
        ),
        (
            "faces-1e12",
            "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
             property float y\nproperty float z\nelement face 1000000000000\n\
             property list uchar int vertex_indices\nend_header\n",
        ),
    ] {
        stats_refuses(name, ply.as_bytes(), "PLY", Duration::from_secs(10));
    }
}

#[test]
fn an_element_without_properties_and_a_huge_count_returns_at_once() {
    let ply =
        format!("{HEADER}element junk 4000000000000\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    stats_refuses(
        "no-properties",
        ply.as_bytes(),
        "PLY",
        Duration::from_secs(10),
    );
}

#[test]
fn non_finite_vertex_coordinates_are_errors() {
    for (name, v) in [
        ("nan", "nan 0 0"),
        ("inf", "0 inf 0"),
        ("neg-inf", "0 0 -inf"),
    ] {
        let ply = format!("{HEADER}end_header\n{v}\n1 0 0\n0 1 0\n3 0 1 2\n");
        stats_refuses(name, ply.as_bytes(), "non-finite", Duration::from_secs(10));
    }
    // The same in binary: a NaN float.
    let mut bin = HEADER.replace("ascii", "binary_little_endian").into_bytes();
    bin.extend_from_slice(b"end_header\n");
    for x in [f32::NAN, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&x.to_le_bytes());
    }
    bin.push(3);
    for i in 0..3i32 {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    stats_refuses("nan-binary", &bin, "non-finite", Duration::from_secs(10));
}

/// A real sensor's metadata with `lidar_mode` (or another field) replaced.
fn metadata_with(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(
        crate::common::ouster_data_dir().join("OS-1-32-G_v2.1.1_1024x10.json"),
    )
    .unwrap();
    assert!(text.contains(from), "the metadata lacks {from}");
    text.replacen(from, to, 1)
}

#[test]
fn huge_lidar_modes_are_refused_before_anything_is_sized() {
    for mode in [
        "4294967295x10",
        "4294967280x10",
        "100000000x10",
        "134217728x10",
        "16384x10",
        "128x10",
        "1000x10",
        "1024x0",
    ] {
        let text = metadata_with("\"1024x10\"", &format!("\"{mode}\""));
        let err = SensorInfo::from_json(&text).expect_err(mode).to_string();
        assert!(err.contains("lidar_mode"), "{mode}: {err}");
    }
    // A legacy-form sensor without pixel_shift_by_row: the default shift is
    // computed from the column count, which must be bounded first.
    let legacy = std::fs::read_to_string(
        crate::common::ouster_data_dir().join("1_13_os1-991937000062-16A0_legacy.json"),
    )
    .unwrap();
    let mode = legacy
        .split("\"lidar_mode\"")
        .nth(1)
        .and_then(|rest| rest.split('"').nth(1))
        .expect("the legacy metadata has a lidar_mode")
        .to_string();
    let huge = legacy.replacen(&format!("\"{mode}\""), "\"2147483648x10\"", 1);
    assert!(!huge.contains("pixel_shift_by_row"));
    let err = SensorInfo::from_json(&huge).unwrap_err().to_string();
    assert!(err.contains("lidar_mode"), "{err}");

    // End to end: `oramg mesh` fails at once, not after gigabytes.
    let dir = scratch("huge-mode");
    let meta = dir.join("m.json");
    std::fs::write(&meta, metadata_with("\"1024x10\"", "\"100000000x10\"")).unwrap();
    let pcap = crate::common::ouster_data_dir().join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let started = Instant::now();
    let (code, _, err) = oramg(&[
        "mesh",
        "--metadata",
        meta.to_str().unwrap(),
        "--pcap",
        pcap.to_str().unwrap(),
        "-o",
        dir.join("o.ply").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("lidar_mode") && !err.contains("panicked"),
        "{err}"
    );
    assert!(started.elapsed() < Duration::from_secs(10));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_fractional_pixels_per_column_is_an_error() {
    let text = metadata_with("\"pixels_per_column\": 32", "\"pixels_per_column\": 32.7");
    let err = SensorInfo::from_json(&text).unwrap_err().to_string();
    assert!(err.contains("pixels_per_column"), "{err}");
}

#[test]
fn extreme_channel_maps_are_refused_without_overflow() {
    for (offset, stride, beams) in [
        (usize::MAX, 1, 16),
        (0, usize::MAX, 16),
        (usize::MAX, usize::MAX, u32::MAX),
        (1, usize::MAX / 2 + 1, 3),
        (0, 0, 16),
        (0, 1, 0),
    ] {
        for profile in [Profile::Legacy, Profile::Rng19Rfl8Sig16Nir16] {
            let r = PacketFormat::new(
                profile,
                128,
                16,
                ChannelMap {
                    beams,
                    offset,
                    stride,
                },
            );
            assert!(r.is_err(), "{offset} {stride} {beams}");
        }
    }
}

#[test]
fn one_fragment_set_that_never_completes_is_linear_and_counted() {
    let flood = fragment_flood(65536, true);
    let started = Instant::now();
    let (datagrams, stats) = parse_udp(&flood).unwrap();
    let took = started.elapsed();
    assert!(datagrams.is_empty());
    assert_eq!(stats.records, 65536);
    assert_eq!(stats.fragments, 65536);
    assert_eq!(stats.reassembled, 0);
    // A set is given up (over the limit) by the fragment after its
    // MAX_FRAGMENTS_PER_DATAGRAM-th, which goes with it; the last set,
    // incomplete at the end of the file, is given up too.
    let per_set = MAX_FRAGMENTS_PER_DATAGRAM as u64 + 1;
    let over_limit = 65536 / per_set;
    let last = u64::from(65536 % per_set != 0);
    assert_eq!(stats.fragments_over_limit, over_limit, "{stats:?}");
    assert_eq!(stats.fragments_dropped, over_limit + last, "{stats:?}");
    eprintln!("64 k fragments of one set: {took:?}");
    // 45 s before the bitmap; 50 ms is the goal on an idle machine (see
    // the README's reliability section), 2 s leaves room for a loaded one.
    assert!(took < Duration::from_secs(2), "took {took:?}");
}

#[test]
fn a_full_pending_set_evicts_the_oldest_and_counts_it() {
    let n = 65536;
    let flood = fragment_flood(n, false);
    let started = Instant::now();
    let (datagrams, stats) = parse_udp(&flood).unwrap();
    let took = started.elapsed();
    assert!(datagrams.is_empty());
    assert_eq!(stats.fragments, n as u64);
    // Every set is given up exactly once: evicted while the pending set
    // was full, or incomplete at the end.
    assert_eq!(stats.fragments_dropped, n as u64, "{stats:?}");
    assert_eq!(
        stats.fragments_over_limit,
        (n - MAX_PENDING_DATAGRAMS) as u64,
        "{stats:?}"
    );
    eprintln!("64 k fragments of 64 k sets: {took:?}");
    assert!(took < Duration::from_secs(2), "took {took:?}");
}

/// Found by the `ply` fuzz target: a face element whose index list has
/// another name gave seam flags for triangles that were never read (and
/// two index lists, two triangles per seam flag).
#[test]
fn a_face_element_needs_exactly_one_index_list() {
    let misnamed = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
        property float z\nelement face 1\nproperty list uchar int vertex_ijdices\n\
        property uchar seam\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 1\n";
    stats_refuses(
        "misnamed-list",
        misnamed.as_bytes(),
        "vertex_indices",
        Duration::from_secs(10),
    );
    let twice = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
        property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
        property list uchar int vertex_index\nproperty uchar seam\nend_header\n0 0 0\n1 0 0\n\
        0 1 0\n3 0 1 2 3 0 2 1 1\n";
    stats_refuses(
        "two-lists",
        twice.as_bytes(),
        "vertex_indices",
        Duration::from_secs(10),
    );
    // One list (of either name) still reads, seam flags one per triangle.
    for name in ["vertex_indices", "vertex_index"] {
        let ok = misnamed.replace("vertex_ijdices", name);
        let mesh = read_ply_bytes(ok.as_bytes()).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(mesh.seam, Some(vec![true]));
    }
}

/// Found by the `ply` fuzz target: a file without a `vertex` element (here
/// `ve%rtex`) read as a mesh whose faces refer to vertices it lacks.
#[test]
fn faces_referring_to_missing_vertices_are_errors() {
    let no_vertex =
        "ply\nformat ascii 1.0\nelement ve%rtex 3\nproperty float x\nproperty float y\n\
        property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
        property uchar seam\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 1\n";
    let err = read_ply_bytes(no_vertex.as_bytes())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("refers to vertex 0, but the file has 0 vertices"),
        "{err}"
    );
    stats_refuses(
        "no-vertex",
        no_vertex.as_bytes(),
        "refers to vertex",
        Duration::from_secs(10),
    );
    // Faces before vertices still read: the check waits for every element.
    let faces_first =
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n\
        element vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n\
        3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n";
    let mesh = read_ply_bytes(faces_first.as_bytes()).unwrap();
    assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (3, 1));
}

/// A closed model of a few cubic metres in OBJ (the synthetic sphere).
fn closed_obj(dir: &std::path::Path) -> String {
    let obj = dir.join("sphere.obj").to_str().unwrap().to_string();
    let (code, _, err) = oramg(&["sphere", "--radius", "1.5", "-o", &obj]);
    assert_eq!(code, 0, "{err}");
    obj
}

#[test]
fn absurd_station_steps_and_far_stations_are_refused_or_exact() {
    let dir = scratch("hostile-stations");
    let obj = closed_obj(&dir);
    let sections = dir.join("sections").to_str().unwrap().to_string();
    for every in ["1e-19", "1e-300", "5e-324"] {
        let started = Instant::now();
        let (code, _, err) = oramg(&[
            "section", &obj, "--every", every, "--axis", "x", "-o", &sections,
        ]);
        assert_eq!(code, 1, "--every {every}: {err}");
        assert!(err.contains("too many"), "--every {every}: {err}");
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "--every {every}"
        );
    }
    let volume = |extra: &[&str]| -> f64 {
        let mut args = vec!["volume", &obj, "--axis", "x", "--json"];
        args.extend(extra);
        let (code, out, err) = oramg(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["volume_m3"].as_f64().unwrap()
    };
    let whole = volume(&[]);
    assert!(whole > 10.0, "{whole}");
    for far in ["1e16", "1e300"] {
        let minus = format!("-{far}");
        let slab = volume(&["--from", &minus, "--to", far]);
        assert!(
            (slab - whole).abs() < 1e-9 * whole,
            "±{far}: {slab} vs {whole}"
        );
    }
    assert_eq!(volume(&["--from", "1e16", "--to", "2e16"]), 0.0);
}

#[test]
fn a_non_finite_vertex_in_an_obj_is_an_error_not_nan() {
    let dir = scratch("hostile-obj-nan");
    let obj = dir.join("nan.obj");
    std::fs::write(&obj, "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (code, out, err) = oramg(&["stats", obj.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(err.contains("not a finite number"), "{err}");
    assert!(!out.contains("NaN"), "{out}");
}

#[test]
fn a_motor_angle_of_1e308_is_refused_at_once() {
    let dir = scratch("hostile-motor");
    let (pcap, meta) = (dir.join("s.pcap"), dir.join("s.json"));
    let started = Instant::now();
    let (code, _, err) = oramg(&[
        "simulate",
        "--pcap",
        pcap.to_str().unwrap(),
        "--metadata",
        meta.to_str().unwrap(),
        "--motor-deg",
        "0,1e308",
    ]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("motor angle 1 is outside ±720°"), "{err}");
    assert!(started.elapsed() < Duration::from_secs(10));
    assert!(!pcap.exists());
}

/// A text input given as an endless file (`/dev/zero` as metadata or rig
/// file) is refused after 64 MiB, naming the limit, instead of reading
/// until memory runs out.
#[test]
fn an_endless_metadata_or_rig_file_is_refused_at_the_text_limit() {
    if !std::path::Path::new("/dev/zero").exists() {
        panic!("this test needs /dev/zero (Linux and macOS have it)");
    }
    let pcap = crate::common::ouster_data_dir().join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let pcap = pcap.to_str().unwrap();
    for args in [
        vec!["mesh", "--metadata", "/dev/zero", "--pcap", pcap],
        vec!["probe", "--metadata", "/dev/zero", "--pcap", pcap],
        vec!["mesh", "--rig", "/dev/zero", "--pcap", pcap],
    ] {
        let t = std::time::Instant::now();
        let (code, _, err) = crate::common::oramg(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains("more than 64 MiB"), "{args:?}: {err}");
        assert!(t.elapsed() < std::time::Duration::from_secs(20), "{args:?}");
    }
}

/// `simulate` bounds the recording it streams to disk before any work: a
/// motor of 1e-9 deg/s is refused at once, naming the limit, and nothing
/// is left on disk.
#[test]
fn a_simulation_past_the_memory_bound_is_refused_before_any_work() {
    let dir = crate::common::scratch("sim-bound");
    std::fs::create_dir_all(&dir).unwrap();
    let (pcap, meta) = (dir.join("s.pcap"), dir.join("s.json"));
    let t = std::time::Instant::now();
    let (code, _, err) = crate::common::oramg(&[
        "simulate",
        "--speed-deg-s",
        "1e-9",
        "--pcap",
        pcap.to_str().unwrap(),
        "--metadata",
        meta.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("more than the 64 GiB a simulated recording may hold"),
        "{err}"
    );
    assert!(t.elapsed() < std::time::Duration::from_secs(10));
    assert!(!pcap.exists() && !meta.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The traverse's numeric flags and files are bounded before any work
/// (issue 35): a spacing of 0, 1e9 or −1e308 (1e9 traced a gallery of a
/// billion steps and aborted at 3.25 GB), a section step of 1e-9 (hung
/// counting sections), `--positions /dev/zero` (read 2.1 GB), positions
/// stacked vertically (their frame was silently not applied) — each an
/// error in well under a second, on a 12-vertex mesh given twice.
#[test]
fn traverse_flags_and_files_are_bounded_before_any_work() {
    let dir = scratch("hostile-traverse");
    let obj = closed_obj(&dir);
    let out = dir.join("model.ply").display().to_string();
    // Positions stacked vertically: the level stations get no frame from
    // them (it was silently not applied).
    let vertical = dir.join("vertical.csv");
    std::fs::write(&vertical, "x,y,z\n0,0,0\n0,0,10\n").unwrap();
    let vertical = vertical.display().to_string();
    let cases: [(&[&str], &str); 7] = [
        (&["--spacing", "0"], "non-zero number of metres within"),
        (&["--spacing", "1e9"], "non-zero number of metres within"),
        (&["--spacing", "-1e308"], "non-zero number of metres within"),
        (&["--step", "1e-9"], "from 0.01 to 100"),
        (&["--step", "1e-4"], "from 0.01 to 100"),
        (&["--positions", "/dev/zero"], "more than 64 MiB"),
        (
            &["--positions", &vertical],
            "spread 0.000 m horizontally and 10.000 m vertically",
        ),
    ];
    for (flags, needle) in cases {
        let started = Instant::now();
        let mut args = vec!["traverse", &obj, &obj, "-o", &out];
        args.extend_from_slice(flags);
        let (code, _, err) = oramg(&args);
        assert!(code == 1 || code == 2, "{flags:?}: {code} {err}");
        assert!(err.contains(needle), "{flags:?}: {err}");
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "{flags:?}: {:?}",
            started.elapsed()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A flat box (no height: every section has no area) is sectioned with
/// its stations flagged and the bound said to be undefined, not printed
/// as "±inf%" (issue 35).
#[test]
fn a_section_without_area_says_so_instead_of_inf() {
    let dir = scratch("hostile-flat-section");
    let v = [[0.0, 0.0], [0.0, 1.0], [2.0, 0.0], [2.0, 1.0]];
    // The box's 12 triangles with its top pressed onto its bottom.
    let mut text = String::from(
        "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n",
    );
    for [x, y] in v {
        text += &format!("{x} {y} 0\n{x} {y} 0\n");
    }
    // Vertex 2k is (v[k], bottom), 2k + 1 (v[k], top).
    for t in [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ] {
        text += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    let ply = dir.join("flat.ply");
    std::fs::write(&ply, text).unwrap();
    let out = dir.join("out").display().to_string();
    let (code, stdout, err) = oramg(&[
        "section",
        ply.to_str().unwrap(),
        "--axis",
        "x",
        "--every",
        "1",
        "-o",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!stdout.contains("inf"), "{stdout}");
    assert!(
        stdout.contains("no area: bound undefined, FLAGGED"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A centreline is bounded before the work (issue 35): one that zigzags
/// across a 200 000-triangle tube (3 000 points, 6 km of arc) is refused
/// at once, naming the stations and the triangles (an 81 KB zigzag aborted
/// at 3.58 GB); a straight 50 km centreline through a 10 m tube costs
/// only the stations that meet the model (it tested every triangle at
/// every one of them) and cuts what `--axis x` cuts.
#[test]
fn a_centreline_is_bounded_before_any_work() {
    use oramg::survey::section::{sections, Axis, SectionError};
    let (v, t) = crate::survey::cylinder(1.5, 0.0, 60.0, 400, 250);
    assert!(t.len() >= 200_000);
    let zigzag: Vec<[f64; 3]> = (0..3000)
        .map(|k| {
            [
                0.02 * f64::from(k),
                if k % 2 == 0 { -1.0 } else { 1.0 },
                0.0,
            ]
        })
        .collect();
    let started = Instant::now();
    let err = sections(&v, &t, &Axis::centreline(&zigzag).unwrap(), 0.5).unwrap_err();
    assert!(
        matches!(err, SectionError::TooMuchWork { stations, triangles }
            if stations > 10_000 && triangles == t.len() as u64),
        "{err}"
    );
    assert!(err.to_string().contains("zigzags"), "{err}");
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );

    let (v, t) = crate::survey::cylinder(1.5, 0.0, 10.0, 64, 21);
    let line = [[-25_000.0, 0.0, 0.0], [25_000.0, 0.0, 0.0]];
    let started = Instant::now();
    let along = sections(&v, &t, &Axis::centreline(&line).unwrap(), 0.5).unwrap();
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    let straight = sections(&v, &t, &Axis::coordinate(0), 0.5).unwrap();
    let at: Vec<f64> = along.iter().map(|a| a.station_m - 25_000.0).collect();
    assert_eq!(along.len(), straight.len(), "{at:?}");
    assert_eq!(along.len(), 19);
    for (a, s) in along.iter().zip(&straight) {
        assert!((a.station_m - 25_000.0 - s.station_m).abs() < 1e-9);
        assert!((a.area_m2() - s.area_m2()).abs() < 1e-9 * s.area_m2());
    }
}
