//! `oramg points`: LAS 1.4 read back by a reader written here from the
//! specification (not the `las` crate that wrote it; `.ci/run` also reads
//! the files with laspy): header fields, the Extra Bytes VLR, and every
//! point against the vertices of the PLY `oramg mesh` / `oramg demo` write
//! for the same scan. Uses the shared OS-1-32 recording.

use oramg::io::ply::read_ply_bytes;

struct Las {
    version: (u8, u8),
    format: u8,
    record_length: u16,
    points: Vec<([f64; 3], u16, [u8; 4])>,
    extra_names: Vec<String>,
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes(b[at..at + 2].try_into().unwrap())
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}
fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// LAS 1.4 R15: the public header block's fields at their offsets, the
/// VLRs after it, point records of format 6 (X Y Z as scaled i32, then
/// intensity) and their extra bytes after the 30 standard ones.
fn read_las(b: &[u8]) -> Las {
    assert_eq!(&b[0..4], b"LASF");
    let version = (b[24], b[25]);
    let header_size = u16_at(b, 94) as usize;
    let offset_to_points = u32_at(b, 96) as usize;
    let vlr_count = u32_at(b, 100) as usize;
    let format = b[104] & 0x3f;
    let record_length = u16_at(b, 105);
    let count = u64::from_le_bytes(b[247..255].try_into().unwrap()) as usize;
    let scale = [f64_at(b, 131), f64_at(b, 139), f64_at(b, 147)];
    let offset = [f64_at(b, 155), f64_at(b, 163), f64_at(b, 171)];
    let mut extra_names = Vec::new();
    let mut at = header_size;
    for _ in 0..vlr_count {
        let user = String::from_utf8_lossy(&b[at + 2..at + 18])
            .trim_end_matches('\0')
            .to_owned();
        let record = u16_at(b, at + 18);
        let length = u16_at(b, at + 20) as usize;
        let data = &b[at + 54..at + 54 + length];
        if user == "LASF_Spec" && record == 4 {
            for d in data.chunks(192) {
                extra_names.push(
                    String::from_utf8_lossy(&d[4..36])
                        .trim_end_matches('\0')
                        .to_owned(),
                );
            }
        }
        at += 54 + length;
    }
    assert!(at <= offset_to_points);
    let points = (0..count)
        .map(|k| {
            let r = &b[offset_to_points + k * record_length as usize..];
            let xyz = [0, 1, 2].map(|a| {
                f64::from(i32::from_le_bytes(r[a * 4..a * 4 + 4].try_into().unwrap())) * scale[a]
                    + offset[a]
            });
            (xyz, u16_at(r, 12), [r[30], r[31], r[32], r[33]])
        })
        .collect();
    Las {
        version,
        format,
        record_length,
        points,
        extra_names,
    }
}

fn check_header(las: &Las) {
    assert_eq!(las.version, (1, 4));
    assert_eq!(las.format, 6);
    assert_eq!(las.record_length, 30 + 4);
    assert_eq!(las.extra_names, ["donut", "beam", "column"]);
}

#[test]
fn a_recording_s_kept_points_with_intensity_and_ids() {
    let d = crate::common::ouster_data_dir();
    let meta = d
        .join("OS-1-32-G_v2.1.1_1024x10.json")
        .display()
        .to_string();
    let pcap = d
        .join("OS-1-32-G_v2.1.1_1024x10.pcap")
        .display()
        .to_string();
    let dir = crate::common::scratch("points");
    std::fs::create_dir_all(&dir).unwrap();
    let las_path = dir.join("cloud.las").display().to_string();
    let ply_path = dir.join("mesh.ply").display().to_string();
    let (code, out, err) = crate::common::oramg(&[
        "points",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "-o",
        &las_path,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("written"), "{out}");
    let (code, _, err) = crate::common::oramg(&[
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--vertex-ids",
        "-o",
        &ply_path,
    ]);
    assert_eq!(code, 0, "{err}");
    let las = read_las(&std::fs::read(&las_path).unwrap());
    check_header(&las);
    let ply = read_ply_bytes(&std::fs::read(&ply_path).unwrap()).unwrap();
    assert_eq!(las.points.len(), ply.vertices.len());
    assert!(las.points.len() > 20_000);
    let [refl, donut, beam, column] =
        ["reflectivity", "donut", "beam", "column"].map(|n| ply.vertex_scalar(n).unwrap());
    for (k, (xyz, intensity, extra)) in las.points.iter().enumerate() {
        for a in 0..3 {
            let want = f64::from(ply.vertices[k][a]);
            // Half a 10 µm step, plus the f32's own rounding.
            assert!(
                (xyz[a] - want).abs() <= 5e-6 + want.abs() * 1e-7,
                "point {k}: {xyz:?}"
            );
        }
        assert_eq!(f64::from(*intensity), refl[k], "point {k}");
        assert_eq!(f64::from(extra[0]), donut[k], "point {k}");
        assert_eq!(f64::from(extra[1]), beam[k], "point {k}");
        assert_eq!(
            f64::from(u16::from_le_bytes([extra[2], extra[3]])),
            column[k],
            "point {k}"
        );
    }
    // Too many donuts asked for: an error, not an empty file.
    let (code, _, err) = crate::common::oramg(&[
        "points",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--donuts",
        "2",
        "-o",
        &las_path,
    ]);
    assert_eq!(code, 1);
    assert!(
        err.contains("holds 1 complete frame(s) of 1") && err.contains("2 donut(s) were asked for"),
        "{err}"
    );
    // The rig flags `mesh` takes: a range window keeps the points inside
    // it, as `mesh` keeps its vertices.
    let near = dir.join("near.las").display().to_string();
    let near_ply = dir.join("near.ply").display().to_string();
    let window = ["--min-range-mm", "2000", "--max-range-mm", "20000"];
    let mut args = vec!["points", "--metadata", &meta, "--pcap", &pcap, "-o", &near];
    args.extend(window);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let mut args = vec![
        "mesh",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "-o",
        &near_ply,
    ];
    args.extend(window);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let near = read_las(&std::fs::read(&near).unwrap());
    let near_ply = read_ply_bytes(&std::fs::read(&near_ply).unwrap()).unwrap();
    assert_eq!(near.points.len(), near_ply.vertices.len());
    assert!(near.points.len() < las.points.len() && !near.points.is_empty());
    for (xyz, _, _) in &near.points {
        let r = (xyz[0] * xyz[0] + xyz[1] * xyz[1] + xyz[2] * xyz[2]).sqrt();
        assert!((1.9..=20.1).contains(&r), "{xyz:?}");
    }
    // With --demo the rig flags mean nothing: refused, not ignored.
    let (code, _, err) =
        crate::common::oramg(&["points", "--demo", "--donuts", "2", "-o", &las_path]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("are for a recording"), "{err}");
    let (code, _, err) =
        crate::common::oramg(&["points", "--demo", "--motor", "imu", "-o", &las_path]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("are for a recording"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A field recording (frames while the motor turns as well as the six
/// donuts): `points --motor imu` takes the donuts `mesh --motor imu` takes
/// (the same points as the mesh's vertices), and without `--motor` the
/// first frames are not silently taken as donuts.
#[test]
fn points_of_a_field_recording_take_the_donuts_mesh_takes() {
    let dir = crate::common::scratch("points-field");
    let p = |f: &str| dir.join(f).display().to_string();
    let motor = crate::common::QUICK_MOTOR;
    let (pcap, meta) = (p("scan.pcap"), p("scan.json"));
    let mut args = vec![
        "simulate",
        "--beams",
        "16",
        "--columns",
        "512",
        "--pcap",
        &pcap,
        "--metadata",
        &meta,
    ];
    args.extend(motor);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let recording = ["--metadata", &meta, "--pcap", &pcap, "--motor", "imu"];
    let (las_path, ply_path) = (p("scan.las"), p("scan.ply"));
    let mut args = vec!["points", "-o", &las_path];
    args.extend(recording);
    args.extend(motor);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let mut args = vec!["mesh", "-o", &ply_path];
    args.extend(recording);
    args.extend(motor);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let las = read_las(&std::fs::read(&las_path).unwrap());
    let ply = read_ply_bytes(&std::fs::read(&ply_path).unwrap()).unwrap();
    assert_eq!(las.points.len(), ply.vertices.len());
    assert!(las.points.len() > 20_000, "{}", las.points.len());
    for (k, (xyz, _, _)) in las.points.iter().enumerate() {
        let v = ply.vertices[k].map(f64::from);
        assert!(
            (0..3).all(|c| (xyz[c] - v[c]).abs() < 1e-3),
            "point {k}: {xyz:?} vs {v:?}"
        );
    }
    // `--donuts 6` without --motor: the first six complete frames, which
    // a field recording's motor turned through — different points.
    let other = p("first.las");
    let (code, _, err) = crate::common::oramg(&[
        "points",
        "--metadata",
        &meta,
        "--pcap",
        &pcap,
        "--donuts",
        "6",
        "-o",
        &other,
    ]);
    assert_eq!(code, 0, "{err}");
    let first = read_las(&std::fs::read(&other).unwrap());
    assert_ne!(first.points.len(), las.points.len());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_demo_s_points_are_its_mesh_s_vertices_and_the_same_bytes_twice() {
    let dir = crate::common::scratch("points-demo");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    for name in ["a.las", "b.las"] {
        let (code, _, err) = crate::common::oramg(&["points", "--demo", "-o", &p(name)]);
        assert_eq!(code, 0, "{err}");
    }
    let bytes = std::fs::read(p("a.las")).unwrap();
    assert!(
        bytes == std::fs::read(p("b.las")).unwrap(),
        "two runs differ"
    );
    assert_eq!(crate::common::oramg(&["demo", "-o", &p("g.ply")]).0, 0);
    let las = read_las(&bytes);
    check_header(&las);
    let ply = read_ply_bytes(&std::fs::read(p("g.ply")).unwrap()).unwrap();
    assert_eq!(las.points.len(), ply.vertices.len());
    let donuts: std::collections::BTreeSet<u8> = las.points.iter().map(|p| p.2[0]).collect();
    assert_eq!(donuts.into_iter().collect::<Vec<_>>(), [0, 1, 2, 3, 4, 5]);
    let refl = ply.vertex_scalar("reflectivity").unwrap();
    assert!(las
        .points
        .iter()
        .zip(refl)
        .all(|(p, &r)| f64::from(p.1) == r));
    // Neither a recording nor --demo: a usage error.
    assert_eq!(crate::common::oramg(&["points", "-o", &p("c.las")]).0, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}
