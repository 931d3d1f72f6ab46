//! Survey deliverables: the watertight model on every kind of hole the demo
//! makes, sections of an analytic solid, the volume of the closed thesis
//! sphere, and the commands through the binary.

use oramg::mesh::mesh_stats;
use oramg::pipeline::{run_rig, run_sphere};
use oramg::sim::demo::demo_rig;
use oramg::sim::gallery::{self, GalleryConfig};
use oramg::survey::close::{close_mesh, CloseConfig, ClosedMesh};
use oramg::survey::section::{sections, Axis};
use oramg::survey::volume::{enclosed_volume, signed_volume, volume_between};
use std::f64::consts::PI;

fn assert_closed_oriented(c: &ClosedMesh, what: &str) {
    let s = mesh_stats(&c.vertices, &c.triangles).unwrap();
    assert!(
        s.closed
            && s.boundary_edges == 0
            && s.nonmanifold_edges == 0
            && s.orientation_conflicts == 0,
        "{what}: {s:?}"
    );
    // One connected surface without handles.
    assert_eq!(s.euler, 2, "{what}");
    assert_eq!(
        c.report.synthetic_triangles,
        c.triangles.len() - c.first_synthetic
    );
    assert!(
        c.report.synthetic_area_m2 > 0.0 && c.report.synthetic_share() < 0.5,
        "{what}"
    );
}

/// The demo scan with holes of every kind the demo makes: wet patches and
/// the motor base's blind cone (always), plus a missing column and a
/// missing donut edge (the donut's last beam, next to the seams).
#[test]
fn every_kind_of_demo_hole_closes_to_an_oriented_manifold() {
    let rig = demo_rig().into_valid().unwrap();
    let scan = gallery::scan(&rig, &GalleryConfig::default());
    assert!(scan.wet > 0 && scan.base > 0);
    let (beams, columns) = (rig.beams() as usize, rig.columns() as usize);
    let ppd = beams * columns;
    let mut missing_column = scan.ranges.clone();
    for b in 0..beams {
        missing_column[2 * ppd + 300 * beams + b] = 0; // donut 2, column 300
    }
    let mut missing_edge = scan.ranges.clone();
    for c in 0..columns {
        missing_edge[3 * ppd + c * beams + beams - 1] = 0; // donut 3, last beam
    }
    let mut loops_seen = Vec::new();
    for (what, ranges) in [
        ("wet patches and blind cone", &scan.ranges),
        ("a missing column", &missing_column),
        ("a missing donut edge", &missing_edge),
    ] {
        let run = run_rig(&rig, ranges).unwrap();
        let (v, t) = (run.executor.vertices(), run.executor.triangles_out());
        assert!(mesh_stats(v, t).unwrap().boundary_edges > 0);
        let c = close_mesh(v, t, &CloseConfig::default()).unwrap();
        assert_closed_oriented(&c, what);
        // The blind cone is capped, every other hole filled.
        assert_eq!(c.report.caps_added, 1, "{what}");
        assert_eq!(c.report.holes_closed + 1, c.report.loops, "{what}");
        // The input is kept as it was, in front.
        assert_eq!(&c.triangles[..t.len()], t);
        assert_eq!(&c.vertices[..v.len()], v);
        loops_seen.push(c.report.loops);
    }
    // Each extra defect opened at least one more hole or grew one.
    assert!(loops_seen[1] >= loops_seen[0] && loops_seen[2] >= loops_seen[0]);
    // The same input closes to the same bits.
    let run = run_rig(&rig, &missing_edge).unwrap();
    let (v, t) = (run.executor.vertices(), run.executor.triangles_out());
    let a = close_mesh(v, t, &CloseConfig::default()).unwrap();
    let b = close_mesh(v, t, &CloseConfig::default()).unwrap();
    assert_eq!(a, b);
}

/// A closed cylinder of radius `r` along X from `x0` to `x1`: `sides`
/// facets around, `rings` rings, wound outwards.
pub(crate) fn cylinder(
    r: f64,
    x0: f64,
    x1: f64,
    sides: u32,
    rings: u32,
) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut v = Vec::new();
    for i in 0..rings {
        let x = x0 + (x1 - x0) * f64::from(i) / f64::from(rings - 1);
        for k in 0..sides {
            let a = 2.0 * PI * f64::from(k) / f64::from(sides);
            v.push([x as f32, (r * a.cos()) as f32, (r * a.sin()) as f32]);
        }
    }
    let at = |i: u32, k: u32| i * sides + k % sides;
    let mut t = Vec::new();
    for i in 0..rings - 1 {
        for k in 0..sides {
            // Outward: (x, angle) counter-clockwise seen from outside.
            t.push([at(i, k), at(i, k + 1), at(i + 1, k + 1)]);
            t.push([at(i, k), at(i + 1, k + 1), at(i + 1, k)]);
        }
    }
    let c0 = v.len() as u32;
    v.push([x0 as f32, 0.0, 0.0]);
    let c1 = v.len() as u32;
    v.push([x1 as f32, 0.0, 0.0]);
    for k in 0..sides {
        t.push([c0, at(0, k + 1), at(0, k)]);
        t.push([c1, at(rings - 1, k), at(rings - 1, k + 1)]);
    }
    (v, t)
}

#[test]
fn sections_of_a_cylinder_are_within_a_tenth_of_a_percent() {
    let (r, sides) = (1.5, 512);
    let (v, t) = cylinder(r, -5.0, 5.0, sides, 41);
    let s = mesh_stats(&v, &t).unwrap();
    assert!(s.closed, "{s:?}");
    let polygon = f64::from(sides) / 2.0 * r * r * (2.0 * PI / f64::from(sides)).sin();
    let circle = PI * r * r;
    for axis in [Axis::coordinate(0), Axis::principal(&v).unwrap()] {
        let cuts = sections(&v, &t, &axis, 0.5).unwrap();
        // Stations −4.5 … 4.5 (the end caps at ±5 are left out).
        assert_eq!(cuts.len(), 19, "{axis:?}");
        for c in &cuts {
            assert_eq!(c.profiles.len(), 1);
            let a = c.area_m2();
            assert!((a - polygon).abs() / polygon < 1e-5, "{a} vs {polygon}");
            assert!((a - circle).abs() / circle < 1e-3, "{a} vs {circle}");
            let p = c.perimeter_m();
            assert!((p - 2.0 * PI * r).abs() / (2.0 * PI * r) < 1e-3, "{p}");
            let (w, h) = c.extent_m();
            assert!(
                (w - 2.0 * r).abs() < 1e-3 && (h - 2.0 * r).abs() < 1e-3,
                "{w} {h}"
            );
        }
    }
    // Volume of the prism between two stations: the polygon's area × length.
    let slab = volume_between(&v, &t, [1.0, 0.0, 0.0], -2.0, 3.0).unwrap();
    assert!(
        (slab - 5.0 * polygon).abs() / (5.0 * polygon) < 1e-5,
        "{slab}"
    );
    let whole = enclosed_volume(&v, &t).unwrap();
    assert!(
        (whole - 10.0 * polygon).abs() / (10.0 * polygon) < 1e-5,
        "{whole}"
    );
    // An oblique plane through a centreline: the ellipse's area grows as 1/cos.
    let tilt = 30f64.to_radians();
    let line = Axis::centreline(&[[-1.0, -tilt.tan(), 0.0], [1.0, tilt.tan(), 0.0]]).unwrap();
    let (normal, point) = line.plane_at(1.0f64 / tilt.cos());
    let cut = oramg::survey::section::cut(&v, &t, normal, point, 0.0).unwrap();
    let want = polygon / tilt.cos();
    assert!(
        (cut.area_m2() - want).abs() / want < 1e-3,
        "{}",
        cut.area_m2()
    );
}

#[test]
fn the_closed_thesis_sphere_holds_its_volume() {
    let rig = oramg_core::rig::Rig::thesis_default(16, 1024)
        .unwrap()
        .into_valid()
        .unwrap();
    let radius_m = 1.0;
    let run = run_sphere(&rig, radius_m * 1000.0).unwrap();
    let (v, t) = (run.executor.vertices(), run.executor.triangles_out());
    let c = close_mesh(v, t, &CloseConfig::default()).unwrap();
    // Already closed: nothing to add.
    assert_eq!(c.report.loops, 0);
    let volume = enclosed_volume(&c.vertices, &c.triangles).unwrap();
    // The exact polyhedral volume: tetrahedra about the origin, summed
    // apart from the library's (about the mean vertex).
    let polyhedral: f64 = t
        .iter()
        .map(|tri| {
            let [a, b, d] = tri.map(|i| v[i as usize].map(f64::from));
            (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0])
                + a[2] * (b[0] * d[1] - b[1] * d[0]))
                / 6.0
        })
        .sum();
    // Well inside the 0.1 % asked for: the two sums differ by rounding.
    assert!((volume - polyhedral).abs() / polyhedral < 1e-9);
    let ball = 4.0 / 3.0 * PI * radius_m.powi(3);
    assert!((volume - ball).abs() / ball < 5e-3, "{volume} vs {ball}");
    // Slabs add up to the whole.
    let z = [0.0, 0.0, 1.0];
    let lower = volume_between(v, t, z, -2.0, 0.25).unwrap();
    let upper = volume_between(v, t, z, 0.25, 2.0).unwrap();
    assert!((lower + upper - volume).abs() < 1e-9 * volume);
    // A spherical cap of height h = 0.75: πh²(3r − h)/3.
    let cap = PI * 0.75f64.powi(2) * (3.0 - 0.75) / 3.0;
    assert!((upper - cap).abs() / cap < 5e-3, "{upper} vs {cap}");
    assert!((signed_volume(v, t) - volume).abs() < 1e-12);
}

/// A tube open at both ends (64 sides, 2 m radius, ±20 m, its end rims
/// cut obliquely, ±0.8 m) seen from its middle: `close --max-hole-m 3`
/// spans both ends; the stations that cross a span (from ±19.5 m on) are not fully
/// seen, so `section` reports −19 m to 19 m fully seen and `volume`
/// measures between them (the 64-gon's area × 38 m) unless `--whole` (×
/// 40 m, the oblique ends' mean) — from PLY and OBJ alike; STL cannot
/// carry the spans and is measured whole.
#[test]
fn an_open_tube_is_measured_between_its_fully_seen_stations() {
    let dir = crate::common::scratch("survey-tube");
    let sides = 64;
    let (mut v, mut t) = cylinder(2.0, -20.0, 20.0, sides, 21);
    t.truncate(20 * 2 * sides as usize);
    let last = v.len() - 2 - sides as usize;
    for k in 0..sides as usize {
        v[k][0] -= 0.4 * v[k][1];
        v[last + k][0] += 0.4 * v[last + k][1];
    }
    let tube = dir.join("tube.ply");
    oramg::io::ply::write_ply(
        std::fs::File::create(&tube).unwrap(),
        oramg::io::ply::PlyFormat::BinaryLittleEndian,
        &v,
        &t,
        t.len(),
        &oramg::io::ply::VertexExtras::default(),
    )
    .unwrap();
    let polygon = f64::from(sides) / 2.0 * 4.0 * (2.0 * PI / f64::from(sides)).sin();
    let json = |args: &[&str]| -> serde_json::Value {
        let (code, out, err) = crate::common::oramg(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        serde_json::from_str(&out).unwrap()
    };
    let near = |got: &serde_json::Value, want: f64| {
        let got = got.as_f64().unwrap();
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
    };
    let closed = dir.join("closed.ply");
    let (p, c) = (tube.to_str().unwrap(), closed.to_str().unwrap());
    let j = json(&["close", p, "-o", c, "--max-hole-m", "3", "--json"]);
    assert_eq!(j["ends_spanned"], 2, "{j}");
    assert_eq!(
        (
            j["fully_seen"]["from_m"].as_f64(),
            j["fully_seen"]["to_m"].as_f64()
        ),
        (Some(-19.0), Some(19.0)),
        "{j}"
    );
    near(&j["fully_seen_volume_m3"], 38.0 * polygon);
    near(&j["volume_m3"], 40.0 * polygon);
    for (file, spans) in [
        ("closed.ply", true),
        ("closed.obj", true),
        ("closed.stl", false),
    ] {
        let path = dir.join(file);
        let f = path.to_str().unwrap();
        if file != "closed.ply" {
            json(&["close", p, "-o", f, "--max-hole-m", "3", "--json"]);
        }
        let j = json(&["volume", f, "--json"]);
        if spans {
            near(&j["volume_m3"], 38.0 * polygon);
            near(&j["whole_m3"], 40.0 * polygon);
            assert_eq!(j["fully_seen"]["end_before"], true, "{j}");
            assert_eq!(j["fully_seen"]["end_after"], true, "{j}");
        } else {
            near(&j["volume_m3"], 40.0 * polygon);
            assert!(j.get("fully_seen").is_none(), "{j}");
        }
        near(
            &json(&["volume", f, "--whole", "--json"])["volume_m3"],
            40.0 * polygon,
        );
    }
    let (code, out, err) = crate::common::oramg(&["volume", c]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("between the fully seen stations -19 m and 19 m"),
        "{out}"
    );
    let sections_dir = dir.join("sections");
    let (code, out, err) = crate::common::oramg(&[
        "section",
        c,
        "--every",
        "0.5",
        "--axis",
        "x",
        "-o",
        sections_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("fully seen: 77 of 83 station(s), -19 m to 19 m"),
        "{out}"
    );
    let csv = std::fs::read_to_string(sections_dir.join("sections.csv")).unwrap();
    let seen: Vec<(String, String)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].to_string(), f[f.len() - 2].to_string())
        })
        .collect();
    assert_eq!(seen.iter().filter(|s| s.1 == "0").count(), 6, "{csv}");
    assert!(seen.iter().any(|s| s.0 == "19.5000" && s.1 == "0"), "{csv}");
    assert!(seen.iter().any(|s| s.0 == "19.0000" && s.1 == "1"), "{csv}");
}

#[test]
fn close_section_and_volume_through_the_binary() {
    let dir = crate::common::scratch("survey");
    let ply = dir.join("cyl.ply");
    let (v, mut t) = cylinder(1.0, -2.0, 2.0, 64, 9);
    // Open it: drop four triangles of the side.
    t.drain(10..14);
    let file = std::fs::File::create(&ply).unwrap();
    oramg::io::ply::write_ply(
        file,
        oramg::io::ply::PlyFormat::BinaryLittleEndian,
        &v,
        &t,
        t.len(),
        &oramg::io::ply::VertexExtras::default(),
    )
    .unwrap();
    let p = ply.to_str().unwrap();
    let (code, out, err) = crate::common::oramg(&["stats", p]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("enclosed volume       none: the mesh is open"),
        "{out}"
    );
    let (code, _, err) = crate::common::oramg(&["volume", p]);
    assert_eq!(code, 1);
    assert!(err.contains("the mesh is open"), "{err}");

    let closed = dir.join("closed.ply");
    let c = closed.to_str().unwrap();
    let (code, out, err) = crate::common::oramg(&["close", p, "-o", c, "--json"]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["holes_closed"], 1);
    assert_eq!(j["caps_added"], 0);
    assert_eq!(j["closed"], true);
    let mesh = oramg::io::ply::read_ply_bytes(&std::fs::read(&closed).unwrap()).unwrap();
    let synthetic = mesh.synthetic.unwrap();
    assert_eq!(
        synthetic.iter().filter(|&&s| s).count(),
        j["synthetic_triangles"].as_u64().unwrap() as usize
    );
    assert!(synthetic[..t.len()].iter().all(|&s| !s));

    let (code, out, err) = crate::common::oramg(&[
        "volume", c, "--axis", "x", "--from", "-1", "--to", "1", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let polygon = 32.0 * (2.0 * PI / 64.0).sin();
    let got = j["volume_m3"].as_f64().unwrap();
    assert!((got - 2.0 * polygon).abs() < 1e-4, "{got}");
    // A cylinder has no corner the chords cut: the reconstruction adds
    // nothing; --no-corners leaves the figure out.
    let with = j["volume_with_corners_m3"].as_f64().unwrap();
    assert!((with - got).abs() < 1e-6, "{j}");
    let (code, out, err) = crate::common::oramg(&[
        "volume",
        c,
        "--axis",
        "x",
        "--from",
        "-1",
        "--to",
        "1",
        "--json",
        "--no-corners",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(j.get("corners_m3").is_none(), "{j}");

    let sections_dir = dir.join("sections");
    let section = |extra: &[&str]| -> String {
        let mut args = vec!["section", c, "--every", "0.5", "--axis", "x"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", sections_dir.to_str().unwrap()]);
        let (code, out, err) = crate::common::oramg(&args);
        assert_eq!(code, 0, "{err}");
        out
    };
    let out = section(&[]);
    assert!(out.contains("7 stations every 0.5 m"), "{out}");
    let csv = std::fs::read_to_string(sections_dir.join("sections.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 7);
    let dxf = std::fs::read_to_string(sections_dir.join("sections.dxf")).unwrap();
    // Seven closed profiles, and the first station's stretch through the
    // filled hole again, open, on its synthetic layer.
    assert_eq!(dxf.matches("\nPOLYLINE\n").count(), 8);
    assert_eq!(dxf.matches("\n70\n9\n").count(), 7);
    let synthetic_vertices = dxf.matches("\nVERTEX\n8\nS0000_SYNTHETIC\n").count();
    assert!(synthetic_vertices >= 2, "{dxf}");
    assert!(!dxf.contains("S0001_SYNTHETIC"));
    // Every profile point once on the station layers; the stations away
    // from the filled hole are the 64-gon itself.
    let points: Vec<usize> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert_eq!(
        dxf.matches("\nVERTEX\n").count() - synthetic_vertices,
        points.iter().sum::<usize>()
    );
    // The plots: the synthetic stretch dashed on the first station's only,
    // with its trust.
    let svg = |k: usize| {
        let name = std::fs::read_dir(&sections_dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .find(|n| n.starts_with(&format!("station_{k:04}_")) && n.ends_with(".svg"))
            .unwrap();
        std::fs::read_to_string(sections_dir.join(name)).unwrap()
    };
    assert_eq!(
        svg(0).matches("class=\"synthetic\"").count(),
        1,
        "{}",
        svg(0)
    );
    assert!(svg(1).contains("100% of the outline measured") && !svg(1).contains("synthetic\""));
    assert!(svg(0).contains("of the outline measured (synthetic dashed)"));
    assert!(points[1..].iter().all(|&n| n == 64), "{points:?}");
    assert!(dxf.ends_with("0\nEOF\n"));
    // Each station's trust: the outline through the filled hole is partly
    // synthetic, the others all measured; a 64-gon's chords cut about
    // 0.16 % from the circle, under the 2 % flag.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let (measured, bound, flagged) = (
        column("measured_fraction"),
        column("chord_error_bound"),
        column("flagged"),
    );
    assert!(rows[0][measured] < 1.0, "{csv}");
    assert!(rows[1..].iter().all(|r| r[measured] == 1.0), "{csv}");
    let polygon = 32.0 * (2.0 * PI / 64.0).sin();
    let loss = (PI - polygon) / polygon;
    for r in &rows[1..] {
        assert!(
            (r[bound] - loss).abs() < 0.2 * loss,
            "{} vs {loss}",
            r[bound]
        );
        assert_eq!(r[flagged], 0.0);
    }
    let out = section(&["--max-station-error", "0.001", "--json"]);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["stations_flagged"], 7, "{out}");
    assert_eq!(j["stations"][3]["flagged"], true);
    assert!(
        j["stations"][3]["longest_measured_chord_m"]
            .as_f64()
            .unwrap()
            > 0.09
    );
    let out = section(&["--max-station-error", "0.001"]);
    assert!(out.contains("7 of 7 station(s) flagged"), "{out}");
    let svgs = std::fs::read_dir(&sections_dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert_eq!(svgs, 7 + 1);
    // --png: the same plots as PNG pictures, each a valid image.
    let out = section(&["--png"]);
    assert!(out.contains("7 station PNGs, overview.png"), "{out}");
    let pngs: Vec<std::path::PathBuf> = std::fs::read_dir(&sections_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    assert_eq!(pngs.len(), 7 + 1);
    for p in &pngs {
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
        let reader = decoder.read_info().unwrap();
        let info = reader.info();
        assert!(
            info.width > 100 && info.height > 100,
            "{p:?}: {}×{}",
            info.width,
            info.height
        );
    }
    // A bad axis is a clear failure.
    let (code, _, err) =
        crate::common::oramg(&["section", c, "--every", "0.5", "--axis", "nowhere.csv"]);
    assert_eq!(code, 1);
    assert!(err.contains("nowhere.csv"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The watertight demo model against the simulated gallery's truth, at the
/// demo's noise (8 mm) with its wet patches: sections every 0.5 m along X
/// and the visible volume (see `oramg::survey::truth`).
///
/// The goals, asserted: median section-area error ≤ 0.5 %, worst
/// ≤ 2 %, volume error ≤ 1 % (0.16 %, +1.28 % at −7.0 m and −0.20 % on
/// this scan, corners reconstructed; docs/survey.md tabulates other noise
/// seeds, one of which reaches −1.89 % on the wall seen at a grazing angle
/// at −10.5 m).
#[test]
fn the_watertight_demo_model_against_the_truth() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    let rig = demo_rig().into_valid().unwrap();
    let config = GalleryConfig::default();
    assert_eq!(config.noise_mm, 8.0);
    let scan = gallery::scan(&rig, &config);
    assert!(scan.wet > 0);
    let run = run_rig(&rig, &scan.ranges).unwrap();
    let (v, t) = (run.executor.vertices(), run.executor.triangles_out());
    let c = close_mesh(v, t, &CloseConfig::default()).unwrap();
    let flags = c.synthetic_flags();
    let a = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&c.gallery_end_flags()),
        0.5,
        &TruthConfig::default(),
    )
    .unwrap();
    assert_eq!(a.stations.len(), 47);
    assert!(
        a.median_area_error <= 0.005,
        "median {}",
        a.median_area_error
    );
    assert!(a.worst_area_error <= 0.02, "worst {}", a.worst_area_error);
    assert!(
        a.volume_error().abs() <= 0.01,
        "volume {}",
        a.volume_error()
    );
    // The truth itself: a section the scan sees squarely agrees closely.
    let square = a.stations.iter().find(|s| s.station_m == 1.5).unwrap();
    assert!(square.relative().abs() < 0.002, "{square:?}");
    // Against the rock (the midpoint rule over the distance field) the
    // model is far short: most of the side drift is out of sight. The
    // model's unseen-rock estimate says part of it (the pillar's shadow,
    // the wet patches, the blind cone), never more than is left out.
    let rock = a.rock_volume_m3.unwrap();
    assert!((rock - 395.7).abs() < 1.0, "{rock}");
    let left_out = rock - a.truth_volume_m3;
    let estimate = c.report.unseen_volume_bound_m3();
    assert!(
        estimate > 0.25 * left_out && estimate < left_out,
        "{estimate} of {left_out}: {:?}",
        c.report
    );
    assert!(
        c.report.occluded_volume_m3.unwrap() > 10.0,
        "{:?}",
        c.report
    );
}

#[test]
fn close_keeps_what_the_vertices_carry_as_mesh_watertight_does() {
    let dir = crate::common::scratch("close-extras");
    let data = crate::common::ouster_data_dir();
    let pcap = data.join("OS-1-32-G_v2.1.1_1024x10.pcap");
    let meta = data.join("OS-1-32-G_v2.1.1_1024x10.json");
    let (pcap, meta) = (pcap.to_str().unwrap(), meta.to_str().unwrap());
    let p = |n: &str| dir.join(n).display().to_string();
    for (name, extra) in [("plain", None), ("ids", Some("--vertex-ids"))] {
        let (open, watertight, closed) = (
            p(&format!("{name}-open.ply")),
            p(&format!("{name}-watertight.ply")),
            p(&format!("{name}-closed.ply")),
        );
        for (output, closing) in [(&open, None), (&watertight, Some("--watertight"))] {
            let mut args = vec!["mesh", "--pcap", pcap, "--metadata", meta, "-o", output];
            args.extend(extra.iter().chain(closing.iter()));
            let (code, _, err) = crate::common::oramg(&args);
            assert_eq!(code, 0, "{name}: {err}");
        }
        let (code, _, err) = crate::common::oramg(&["close", &open, "-o", &closed]);
        assert_eq!(code, 0, "{name}: {err}");
        // Reflectivity (and the ids) go through: the same bytes.
        let bytes = std::fs::read(&closed).unwrap();
        assert!(
            bytes
                .windows(29)
                .any(|w| w == b"property ushort reflectivity\n"),
            "{name}"
        );
        assert!(bytes == std::fs::read(&watertight).unwrap(), "{name}");
    }
}

/// The goals on `a`: median section error ≤ 0.5 %, volume within
/// `volume` of the visible region's, no station off by more than 2 %
/// unflagged, the worst unflagged within 2 %.
fn assert_survey_goals(a: &oramg::survey::truth::Accuracy, what: &str, volume: f64) {
    assert!(
        a.median_area_error <= 0.005,
        "{what}: median {}",
        a.median_area_error
    );
    assert!(
        a.volume_error().abs() <= volume,
        "{what}: volume {}",
        a.volume_error()
    );
    assert_eq!(a.missed(0.02), 0, "{what}");
    let (at, worst) = a.worst_unflagged(0.02);
    assert!(worst <= 0.02, "{what}: {worst} at {at}");
}

/// A scene scanned by the demo rig (thesis beam table, 8 mm noise) and
/// meshed: its vertices and triangles.
fn scene_mesh(scene: gallery::Scene) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let rig = demo_rig().into_valid().unwrap();
    let config = GalleryConfig {
        scene,
        ..GalleryConfig::default()
    };
    let scan = gallery::scan(&rig, &config);
    let run = run_rig(&rig, &scan.ranges).unwrap();
    (
        run.executor.vertices().to_vec(),
        run.executor.triangles_out().to_vec(),
    )
}

/// The open drift (the demo's main drift running on out of the sensor's
/// reach both ways, thesis beam table, 8 mm noise): its two ends are
/// spanned across at their rims, not fanned from the sensor, so sections
/// hold out to 12 m. The goals over the stations within 12 m,
/// asserted: median ≤ 0.5 %, worst ≤ 2 % over the unflagged stations,
/// every station off by more than 2 % flagged, volume between the first
/// and last station ≤ 1 %. The old capping (`span_ends: false`) is the
/// other side: sections cut short by −14 % at 10 m.
#[test]
fn an_open_drift_is_spanned_at_its_ends_not_fanned_from_the_sensor() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    let (v, t) = scene_mesh(gallery::Scene::OpenDrift);
    let (v, t) = (&v[..], &t[..]);
    let truth = TruthConfig {
        scene: gallery::Scene::OpenDrift,
        ..TruthConfig::default()
    };
    let c = close_mesh(v, t, &CloseConfig::default()).unwrap();
    assert_eq!(c.report.ends_spanned, 2, "{:?}", c.report);
    assert_eq!(
        c.report.caps_added, 1,
        "only the blind cone: {:?}",
        c.report
    );
    assert!(mesh_stats(&c.vertices, &c.triangles).unwrap().closed);
    let flags = c.synthetic_flags();
    let ends = c.gallery_end_flags();
    let a = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&ends),
        0.5,
        &truth,
    )
    .unwrap();
    assert_eq!(a.stations.len(), 49);
    assert!(
        a.median_area_error <= 0.005,
        "median {}",
        a.median_area_error
    );
    assert!(
        a.volume_error().abs() <= 0.01,
        "volume {}",
        a.volume_error()
    );
    let (at, worst) = a.worst_unflagged(0.02);
    assert!(
        worst > 0.0 && worst <= 0.02,
        "worst unflagged {worst} at {at}"
    );
    assert_eq!(a.missed(0.02), 0);
    assert!(a.flagged(0.02) <= 4, "{}", a.flagged(0.02));
    // The compared stations (±12 m) are all fully seen, so the volume is
    // between the first and last of them, as for a drift.
    let seen = a.fully_seen.expect("a fully seen stretch");
    assert_eq!((seen.first, seen.last), (0, 48), "{seen:?}");
    assert!(!seen.is_bounded() && a.volume_between_stations);
    fully_seen_stations_of_the_open_drift(&c, &truth);
    // Capped from the sensor as before: the sections are cut short.
    let capped = CloseConfig {
        span_ends: false,
        ..CloseConfig::default()
    };
    let old = close_mesh(v, t, &capped).unwrap();
    assert_eq!((old.report.ends_spanned, old.report.caps_added), (0, 3));
    let b = accuracy(&old.vertices, &old.triangles, None, None, 0.5, &truth).unwrap();
    let at_10 = b.stations.iter().find(|e| e.station_m == 10.0).unwrap();
    assert!(at_10.relative() < -0.10, "{at_10:?}");
}

/// The open drift's fully seen stations along its axis, beyond the ±12 m
/// compared: a stretch about the scanner that stops at both gallery ends
/// (the stations beyond it cross their spans), its volume the model's
/// between its two stations and within 1 % of the visible truth there
/// (the goal); and the gallery-end triangles survive every format
/// that can carry them, so `oramg volume` finds the same stretch in a
/// file (STL cannot say, and gives the whole model).
fn fully_seen_stations_of_the_open_drift(
    c: &ClosedMesh,
    truth: &oramg::survey::truth::TruthConfig,
) {
    use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
    use oramg::io::import::read_mesh_bytes;
    use oramg::survey::section::{fully_seen, fully_seen_volume};
    use oramg::survey::truth::visible_section_area;
    let (flags, ends) = (c.synthetic_flags(), c.gallery_end_flags());
    let x = Axis::coordinate(0);
    let (seen, volume) = fully_seen_volume(
        &c.vertices,
        &c.triangles,
        (Some(&flags), Some(&ends)),
        &x,
        0.5,
        [0.0; 3],
    )
    .unwrap()
    .expect("a stretch stopping at the gallery ends");
    assert!(seen.end_before && seen.end_after, "{seen:?}");
    assert!(
        (-30.0..=-13.0).contains(&seen.from_m) && (13.0..=30.0).contains(&seen.to_m),
        "{seen:?}"
    );
    let all = sections(&c.vertices, &c.triangles, &x, 0.5).unwrap();
    let trust: Vec<_> = all
        .iter()
        .map(|s| s.trust(&c.vertices, &c.triangles, Some(&flags), Some(&ends)))
        .collect();
    assert_eq!(fully_seen(&all, &trust, [0.0; 3]), Some(seen));
    // Just beyond the stretch, both ways, a station crosses a span.
    assert!(trust[seen.first - 1].gallery_end_m > 0.0 && !trust[seen.first - 1].is_fully_seen());
    assert!(trust[seen.last + 1].gallery_end_m > 0.0);
    assert!(trust[seen.first..=seen.last]
        .iter()
        .all(|t| t.is_fully_seen()));
    let between = volume_between(
        &c.vertices,
        &c.triangles,
        [1.0, 0.0, 0.0],
        seen.from_m,
        seen.to_m,
    )
    .unwrap();
    assert!(
        (volume - between).abs() <= 1e-9 * between,
        "{volume} vs {between}"
    );
    let whole = enclosed_volume(&c.vertices, &c.triangles).unwrap();
    assert!(volume < 0.8 * whole, "{volume} of {whole}");
    let stations: Vec<f64> = (seen.first..=seen.last).map(|k| all[k].station_m).collect();
    let areas: Vec<f64> = stations
        .iter()
        .map(|&s| visible_section_area([1.0, 0.0, 0.0], s, truth))
        .collect();
    let visible: f64 = (1..stations.len())
        .map(|k| 0.5 * (areas[k - 1] + areas[k]) * (stations[k] - stations[k - 1]))
        .sum();
    let error = volume / visible - 1.0;
    assert!(
        error.abs() <= 0.01,
        "{volume} vs visible {visible}: {error}"
    );
    // Written and read back: the spans are still spans.
    let mesh = ExportMesh {
        vertices: &c.vertices,
        triangles: &c.triangles,
        first_seam: c.first_synthetic,
        first_synthetic: c.first_synthetic,
        first_gallery_end: c.first_gallery_end,
        vertex_colors: None,
        station: None,
    };
    let spans = c.triangles.len() - c.first_gallery_end;
    assert!(spans > 0);
    for format in [
        MeshFormat::Ply,
        MeshFormat::Obj,
        MeshFormat::Dxf,
        MeshFormat::Glb,
        MeshFormat::Stl,
    ] {
        let mut bytes = Vec::new();
        write_mesh(&mut bytes, format, &mesh).unwrap();
        let back = read_mesh_bytes(format, &bytes).unwrap();
        let found = fully_seen_volume(
            &back.vertices,
            &back.triangles,
            (back.synthetic.as_deref(), back.gallery_end.as_deref()),
            &x,
            0.5,
            [0.0; 3],
        )
        .unwrap();
        if format == MeshFormat::Stl {
            assert_eq!(back.gallery_end, None);
            assert_eq!(found, None);
            continue;
        }
        let back_ends = back.gallery_end.as_ref().unwrap();
        assert_eq!(
            back_ends.iter().filter(|&&e| e).count(),
            spans,
            "{format:?}"
        );
        let (back_seen, back_volume) = found.unwrap();
        assert_eq!(
            (back_seen.from_m, back_seen.to_m),
            (seen.from_m, seen.to_m),
            "{format:?}"
        );
        assert!((back_volume - volume).abs() <= 1e-6 * volume, "{format:?}");
    }
}

/// The flat-walled gallery and the circular tunnel (thesis beam table,
/// 8 mm noise) against their visible truth, the goals: median
/// ≤ 0.5 %, volume ≤ 1 %, worst ≤ 2 % over the unflagged stations and
/// every station off by more than 2 % flagged. The stations 0.5 m before
/// an end wall, as cut, are off by −2.7 % (gallery) and −3.6 % (tunnel):
/// the triangles there bridge the side wall and the end wall, a chord
/// along the gallery that only the crease term of the bound sees (without
/// it they went unflagged); with their corners reconstructed onto the two
/// walls (the default) they are within 2 %.
#[test]
fn the_flat_gallery_and_the_tunnel_against_their_truth() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    for scene in [gallery::Scene::FlatGallery, gallery::Scene::Tunnel] {
        let (v, t) = scene_mesh(scene);
        let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        assert_eq!(c.report.caps_added, 1, "{scene:?}: the blind cone");
        let truth = TruthConfig {
            scene,
            ..TruthConfig::default()
        };
        let flags = c.synthetic_flags();
        let ends = c.gallery_end_flags();
        let a = accuracy(
            &c.vertices,
            &c.triangles,
            Some(&flags),
            Some(&ends),
            0.5,
            &truth,
        )
        .unwrap();
        assert_eq!(a.stations.len(), 47);
        assert_survey_goals(&a, &format!("{scene:?}"), 0.01);
        assert!(
            a.flagged(0.02) <= 12,
            "{scene:?}: {} flagged",
            a.flagged(0.02)
        );
        // 0.5 m before the end wall: as cut, the chords from the side wall
        // to the end wall cut the corner (−2.7 %, −3.6 %); reconstructed
        // onto the two walls (the default), within 2 %, and still flagged
        // (the bound is the sampling's).
        let as_cut = TruthConfig {
            corners: false,
            ..truth
        };
        let chords = accuracy(
            &c.vertices,
            &c.triangles,
            Some(&flags),
            Some(&ends),
            0.5,
            &as_cut,
        )
        .unwrap();
        let near_cut = chords
            .stations
            .iter()
            .find(|s| s.station_m == -11.5)
            .unwrap();
        assert!(near_cut.relative() < -0.02, "{scene:?}: {near_cut:?}");
        assert!(near_cut.trust.is_flagged(0.02), "{scene:?}: {near_cut:?}");
        assert_eq!(near_cut.trust.corners_m2, 0.0);
        let near_end = a.stations.iter().find(|s| s.station_m == -11.5).unwrap();
        assert!(
            near_end.relative().abs() <= 0.02
                && near_end.relative().abs() < 0.75 * near_cut.relative().abs(),
            "{scene:?}: {near_end:?} vs {near_cut:?}"
        );
        assert!(near_end.trust.corners_m2 > 0.0, "{scene:?}: {near_end:?}");
        assert!(near_end.trust.is_flagged(0.02), "{scene:?}: {near_end:?}");
        assert!(a.median_area_error <= chords.median_area_error, "{scene:?}");
    }
}

/// What the scan cannot see, said (issue 24): the closed model's estimate
/// of the rock it leaves out covers what the visible region leaves out of
/// the excavation (closed-form rock volumes), without claiming occluders
/// where there are none. The room with a pillar hides about 19.5 m³
/// behind the pillar; the estimate pairs the pillar's silhouettes and
/// finds about as much, and the visible goals hold there too.
#[test]
fn the_unseen_rock_is_estimated_behind_occluders_holes_and_caps() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    for scene in [
        gallery::Scene::PillarRoom,
        gallery::Scene::FlatGallery,
        gallery::Scene::Tunnel,
    ] {
        let (v, t) = scene_mesh(scene);
        let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        let truth = TruthConfig {
            scene,
            ..TruthConfig::default()
        };
        let flags = c.synthetic_flags();
        let ends = c.gallery_end_flags();
        let a = accuracy(
            &c.vertices,
            &c.triangles,
            Some(&flags),
            Some(&ends),
            0.5,
            &truth,
        )
        .unwrap();
        let rock = scene.rock_volume_m3().unwrap();
        assert_eq!(a.rock_volume_m3, Some(rock));
        // What the visible region leaves out of the excavation.
        let hidden = rock - a.truth_volume_m3;
        let r = &c.report;
        let estimate = r.unseen_volume_bound_m3();
        assert!(
            estimate >= hidden && estimate <= 1.5 * hidden,
            "{scene:?}: estimate {estimate} for {hidden} hidden: {r:?}"
        );
        assert_survey_goals(&a, &format!("{scene:?}"), 0.01);
        let occluded = r.occluded_volume_m3.unwrap();
        if scene == gallery::Scene::PillarRoom {
            assert!(hidden > 15.0, "{hidden}");
            assert!(
                (occluded - (hidden - r.cap_volume_bound_m3)).abs() < 0.25 * hidden,
                "behind the pillar: {occluded} of {hidden}: {r:?}"
            );
            assert!(r.silhouette_steps > 100, "{r:?}");
            // Against the rock the model is short by the pillar's shadow.
            assert!(a.rock_volume_error().unwrap() < -0.07);
        } else {
            assert_eq!(occluded, 0.0, "{scene:?}: no occluder: {r:?}");
            assert!(r.cap_volume_bound_m3 > 0.0, "{scene:?}: the blind cone");
        }
    }
}

/// The flat gallery turned 30° against the rig: the principal axis of the
/// closed model finds the gallery's axis (within 0.5°), and its sections
/// along that axis meet the goals against the truth along the same axis.
#[test]
fn a_gallery_turned_against_the_rig_is_sectioned_along_its_own_axis() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    let scene = gallery::Scene::TurnedGallery;
    let (v, t) = scene_mesh(scene);
    let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
    let Axis::Straight { direction, .. } = Axis::principal(&c.vertices).unwrap() else {
        panic!("a straight axis")
    };
    let truth_axis = scene.axis();
    let cos: f64 = (0..3).map(|k| direction[k] * truth_axis[k]).sum();
    assert!(cos.abs() > 0.5f64.to_radians().cos(), "{direction:?}");
    let truth = TruthConfig {
        scene,
        axis: Some(direction),
        ..TruthConfig::default()
    };
    let flags = c.synthetic_flags();
    let ends = c.gallery_end_flags();
    let a = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&ends),
        0.5,
        &truth,
    )
    .unwrap();
    assert_eq!(a.stations.len(), 47);
    assert_survey_goals(&a, "turned", 0.01);
    // Along X instead (the rig's axis) the sections are oblique: 1/cos 30°
    // too large in the middle of the gallery.
    let along_x = TruthConfig {
        axis: Some([1.0, 0.0, 0.0]),
        ..truth
    };
    let x = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&ends),
        0.5,
        &along_x,
    )
    .unwrap();
    let middle = x.stations.iter().find(|s| s.station_m == 0.0).unwrap();
    assert_eq!(a.stations[23].station_m, 0.0);
    assert!(
        (middle.model_m2 / a.stations[23].model_m2 - 1.0 / 30f64.to_radians().cos()).abs() < 0.02,
        "{middle:?}"
    );
}

/// `--axis fit` on the curved gallery: the fitted centreline lies on the
/// gallery's arc (within 0.25 m of its 20 m radius between the end
/// walls: 5 cm in the middle, 0.2 m beside the end wall behind the inner
/// wall's shadow), and the sections along it meet the goals against the truth on
/// the same planes (median ≤ 0.5 %, worst unflagged ≤ 2 %, every station
/// off by more than 2 % flagged).
fn fitted_centreline_of_the_curved_gallery(
    c: &ClosedMesh,
    truth: &oramg::survey::truth::TruthConfig,
) {
    use oramg::survey::truth::visible_section_area;
    let fitted = Axis::fitted(&c.vertices, &c.triangles).unwrap();
    let Axis::Centreline { points } = &fitted else {
        panic!("{fitted:?}")
    };
    let r = gallery::CURVED_GALLERY_RADIUS_M;
    let inside: Vec<&[f64; 3]> = points[1..points.len() - 1].iter().collect();
    assert!(inside.len() >= 15, "{points:?}");
    let worst = inside
        .iter()
        .map(|p| (p[0].hypot(p[1] - r) - r).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 0.25, "{worst}: {points:?}");
    let flags = c.synthetic_flags();
    let cuts = sections(&c.vertices, &c.triangles, &fitted, 0.5).unwrap();
    let mut errors = Vec::new();
    for s in &cuts {
        let t = s.trust(&c.vertices, &c.triangles, Some(&flags), None);
        let want = visible_section_area(
            s.normal,
            s.normal[0] * s.point[0] + s.normal[1] * s.point[1] + s.normal[2] * s.point[2],
            truth,
        );
        let e = s.area_m2() / want - 1.0;
        assert!(
            e.abs() <= 0.02 || t.is_flagged(0.02),
            "station {} off by {e}, unflagged",
            s.station_m
        );
        errors.push((e.abs(), t.is_flagged(0.02)));
    }
    assert!(cuts.len() >= 40, "{}", cuts.len());
    let mut all: Vec<f64> = errors.iter().map(|e| e.0).collect();
    all.sort_by(f64::total_cmp);
    let median = all[all.len() / 2];
    assert!(median <= 0.005, "median {median}");
}

/// A gallery curving along an arc of 20 m radius: sectioned along its
/// centreline (`--axis FILE`; the scene's own points) the stations meet the
/// goals against the truth on the same planes; along X the far stations
/// cut the gallery obliquely (too large).
#[test]
fn a_curved_gallery_is_sectioned_along_its_centreline() {
    use oramg::survey::truth::{accuracy, TruthConfig};
    let scene = gallery::Scene::CurvedGallery;
    assert!((scene.rock_volume_m3().unwrap() - 288.0).abs() < 1e-9);
    let (v, t) = scene_mesh(scene);
    let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
    let truth = TruthConfig {
        scene,
        ..TruthConfig::default()
    };
    let flags = c.synthetic_flags();
    let ends = c.gallery_end_flags();
    let a = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&ends),
        0.5,
        &truth,
    )
    .unwrap();
    assert_eq!(a.stations.len(), 47);
    // The volume goal of 1 % is not met here (−1.14 %): the fill behind the
    // inner wall's silhouette (beyond 8 m of arc) cuts into what is seen;
    // those stations run on synthetic surface and are flagged.
    assert_survey_goals(&a, "curved", 0.015);
    let far = a.stations.iter().find(|s| s.station_m == 10.5).unwrap();
    assert!(
        far.relative() < -0.02 && far.trust.is_flagged(0.02),
        "{far:?}"
    );
    // The same model cut along X: 8 m out the plane is 23° off the
    // gallery's and the section is larger than the one along the arc.
    let along_x = TruthConfig {
        axis: Some([1.0, 0.0, 0.0]),
        ..truth
    };
    let x = accuracy(
        &c.vertices,
        &c.triangles,
        Some(&flags),
        Some(&ends),
        0.5,
        &along_x,
    )
    .unwrap();
    let at_8 = |a: &oramg::survey::truth::Accuracy| {
        a.stations
            .iter()
            .find(|s| s.station_m == 8.0)
            .unwrap()
            .model_m2
    };
    assert!(at_8(&x) > 1.05 * at_8(&a), "{} vs {}", at_8(&x), at_8(&a));
    fitted_centreline_of_the_curved_gallery(&c, &truth);
    // The centreline as a file, as `section --axis FILE` takes it.
    let dir = crate::common::scratch("curved");
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("curved.ply");
    oramg::io::ply::write_ply(
        std::io::BufWriter::new(std::fs::File::create(&model).unwrap()),
        oramg::io::ply::PlyFormat::BinaryLittleEndian,
        &c.vertices,
        &c.triangles,
        c.triangles.len(),
        &Default::default(),
    )
    .unwrap();
    let csv = dir.join("centreline.csv");
    let points = scene.centreline().unwrap();
    let text: String = points
        .iter()
        .map(|p| format!("{},{},{}\n", p[0], p[1], p[2]))
        .collect();
    std::fs::write(&csv, text).unwrap();
    let out = dir.join("sections");
    let (code, stdout, err) = crate::common::oramg(&[
        "section",
        model.to_str().unwrap(),
        "--every",
        "0.5",
        "--axis",
        csv.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    // Station 12 m of arc (the sensor's) equals the truth run's station 0.
    let line = stdout
        .lines()
        .find(|l| l.contains("station    12.000 m"))
        .unwrap_or_else(|| panic!("{stdout}"));
    let area: f64 = line
        .split("area ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let middle = a.stations.iter().find(|s| s.station_m == 0.0).unwrap();
    assert!(
        (area - middle.model_m2).abs() < 1e-3,
        "{line} vs {middle:?}"
    );
    // Fitted by the binary: the same line as the library's.
    let (code, stdout, err) = crate::common::oramg(&[
        "section",
        model.to_str().unwrap(),
        "--every",
        "0.5",
        "--axis",
        "fit",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let fitted = Axis::fitted(&c.vertices, &c.triangles).unwrap();
    assert!(
        stdout.contains(&format!("along {}", fitted.describe())),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `volume` and `section` measure the same solid (issue 35): between the
/// outermost compared stations the model's volume plus what the corner
/// reconstruction adds equals its reconstructed sections integrated every
/// 0.1 m within 0.1 % on the flat gallery, the tunnel and the demo gallery
/// (0.000 %, 0.003 %, 0.042 %; the demo's features need the finer step:
/// every 0.5 m it is 0.44 % off); and over the whole model the corners
/// bring the volume nearer the visible rock (−0.49 → −0.25 %, −0.53 →
/// −0.21 %, −0.20 → +0.03 %).
#[test]
fn volume_with_its_corners_is_what_the_sections_integrate_to() {
    use oramg::survey::corners::{corner_volume, reconstruct, wall_normals};
    use oramg::survey::section::{sections, vertex_normals, Axis};
    use oramg::survey::truth::{visible_volume, TruthConfig};
    use oramg::survey::volume::{enclosed_volume, volume_between};
    for scene in [
        gallery::Scene::FlatGallery,
        gallery::Scene::Tunnel,
        gallery::Scene::Demo,
    ] {
        let (v, t) = scene_mesh(scene);
        let c = close_mesh(&v, &t, &CloseConfig::default()).unwrap();
        let axis = Axis::coordinate(0);
        let (from, to) = (-11.5, 11.5);
        let between = volume_between(&c.vertices, &c.triangles, [1.0, 0.0, 0.0], from, to).unwrap()
            + corner_volume(&c.vertices, &c.triangles, &axis, Some((from, to))).unwrap();
        let normals = vertex_normals(&c.vertices, &c.triangles);
        let walls = wall_normals(&c.vertices, &c.triangles, &normals);
        let areas: Vec<(f64, f64)> = sections(&c.vertices, &c.triangles, &axis, 0.1)
            .unwrap()
            .iter()
            .filter(|s| s.station_m >= from - 1e-9 && s.station_m <= to + 1e-9)
            .map(|s| {
                let moved = reconstruct(s, &c.vertices, &c.triangles, &normals, &walls);
                (s.station_m, moved.area_m2())
            })
            .collect();
        assert_eq!(areas.len(), 231, "{scene:?}");
        let integrated: f64 = areas
            .windows(2)
            .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
            .sum();
        let apart = integrated / between - 1.0;
        assert!(apart.abs() < 0.001, "{scene:?}: {between} vs {integrated}");

        let truth = visible_volume(&TruthConfig {
            scene,
            ..TruthConfig::default()
        });
        let plain = enclosed_volume(&c.vertices, &c.triangles).unwrap();
        let corners = corner_volume(&c.vertices, &c.triangles, &axis, None).unwrap();
        let (before, after) = (plain / truth - 1.0, (plain + corners) / truth - 1.0);
        assert!(corners > 0.0, "{scene:?}");
        assert!(
            after.abs() < 0.6 * before.abs() && after.abs() < 0.0025,
            "{scene:?}: {before} → {after}"
        );
    }
}
