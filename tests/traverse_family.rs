//! Traverses of galleries the registration was not tuned on (issue 33):
//! a plain featureless box, and galleries of the seeded family
//! ([`oramg::sim::family`], the seeds reported, [`REPORTED_SEEDS`], kept
//! apart from the tuning ones). A pair is right (within 2 cm / 0.1° of the
//! truth) or says it cannot be (degenerate), and then its error lies
//! within 3σ of the guess's trust; never a slide to the search's limit.

use nalgebra::Isometry3;
use oramg::pipeline::run_rig;
use oramg::sim::family::{FamilyGallery, REPORTED_SEEDS};
use oramg::sim::gallery::{self, GalleryConfig, StationPose};
use oramg::sim::traverse::SimStation;
use oramg::traverse::{solve_spaced, Station, TraverseConfig};
use oramg_core::rig::ValidRig;

type Mesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// Each station of `gallery` scanned (8 mm noise, its own seed) and
/// meshed in its own frame, on both cores.
fn scan_stations(rig: &ValidRig, gallery: FamilyGallery, stations: &[SimStation]) -> Vec<Mesh> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut out: Vec<Option<Mesh>> = vec![None; stations.len()];
    let done = std::sync::Mutex::new(&mut out);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(s) = stations.get(k) else { break };
                let config = GalleryConfig {
                    scene: gallery.scene(),
                    noise_mm: 8.0,
                    seed: gallery
                        .seed
                        .wrapping_mul(31)
                        .wrapping_add(1000 * k as u64 + 1),
                    ..GalleryConfig::default()
                };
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

/// The pose error: translation (m) and rotation (degrees).
fn error(got: &Isometry3<f64>, want: &Isometry3<f64>) -> (f64, f64) {
    let d = want.inverse() * got;
    (d.translation.vector.norm(), d.rotation.angle().to_degrees())
}

/// What one pair came to.
#[derive(Debug)]
struct PairOutcome {
    from: usize,
    translation_m: f64,
    rotation_deg: f64,
    uncertain: bool,
    sigma_m: f64,
    sigma_deg: f64,
}

/// A traverse of `gallery`'s `stations` placed from per-pair spacings
/// (the truth's chainage steps plus a tape's error of ±0.2 m), every
/// consecutive pair's outcome.
fn traverse(
    rig: &ValidRig,
    gallery: FamilyGallery,
    stations: &[SimStation],
) -> Result<Outcome, oramg::traverse::TraverseError> {
    traverse_measured(rig, gallery, stations, false)
}

/// [`traverse`], and with `with_volume` the welded model's volume against
/// the visible truth.
fn traverse_measured(
    rig: &ValidRig,
    gallery: FamilyGallery,
    stations: &[SimStation],
    with_volume: bool,
) -> Result<Outcome, oramg::traverse::TraverseError> {
    let meshes = scan_stations(rig, gallery, stations);
    let st: Vec<Station<'_>> = meshes
        .iter()
        .map(|(v, t)| Station {
            vertices: v,
            triangles: t,
        })
        .collect();
    let spacings: Vec<f64> = stations
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let a = w[0].pose.translation;
            let b = w[1].pose.translation;
            let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            d + if k % 2 == 0 { 0.2 } else { -0.15 }
        })
        .collect();
    let config = TraverseConfig {
        overlap_m: 0.0,
        ..TraverseConfig::default()
    };
    let solution = solve_spaced(&st, &config, Some(&spacings))?;
    let trusted = (0..stations.len()).all(|k| {
        oramg::traverse::station_trust(&solution, k, None, 0.01)
            .0
            .is_trusted()
    });
    // The welded model against what the stations see (the goal holds
    // where every station is trusted; the others are shown too), between
    // the first and the last station's planes square to the gallery —
    // beyond them an open gallery's far ends are each one station's view
    // at the edge of its range. Only the table asks: it costs seconds.
    let volume_error = with_volume
        .then(|| {
            let model = oramg::traverse::model::build(
                &st,
                &solution.graph.poses,
                &oramg::traverse::model::ModelConfig::default(),
            )
            .ok()?;
            let plane = |s: &SimStation| {
                let t = s.pose.translation;
                let (c, _) = gallery.chainage_of(t[0], t[1]);
                let (p, n) = gallery.centreline_at(c);
                (n, n[0] * p[0] + n[1] * p[1] + n[2] * p[2])
            };
            let (lower, upper) = (plane(&stations[0]), plane(&stations[stations.len() - 1]));
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let inside = |x: [f64; 3]| dot(lower.0, x) >= lower.1 && dot(upper.0, x) <= upper.1;
            let poses: Vec<StationPose> = stations.iter().map(|s| s.pose).collect();
            let seen = gallery.visible_volume_m3(
                &poses,
                GalleryConfig::default().base_cone_deg,
                0.2,
                &inside,
            );
            // The planes in station 0's frame (the model's).
            let to_model = stations[0].pose.isometry().inverse();
            let moved = |(n, o): ([f64; 3], f64)| {
                let m = to_model.rotation * nalgebra::Vector3::from(n);
                let t = stations[0].pose.translation;
                ([m.x, m.y, m.z], o - dot(n, t))
            };
            let measured = oramg::survey::volume::volume_in_slab(
                &model.vertices,
                &model.triangles,
                Some(moved(lower)),
                Some(moved(upper)),
            )
            .ok()?;
            Some(measured / seen - 1.0)
        })
        .flatten();
    let last = stations.len() - 1;
    let truth = stations[0].pose.isometry().inverse() * stations[last].pose.isometry();
    let (end_m, _) = error(&solution.graph.poses[last], &truth);
    let (sigma, _) = solution.sigma(last);
    let end_sigma_m = (sigma[0] * sigma[0] + sigma[1] * sigma[1] + sigma[2] * sigma[2]).sqrt();
    let pairs = solution
        .pairs
        .iter()
        .filter(|p| p.to == p.from + 1)
        .map(|p| {
            let want = stations[p.from].pose.isometry().inverse() * stations[p.to].pose.isometry();
            let (t, r) = error(&p.registration.pose, &want);
            PairOutcome {
                from: p.from,
                translation_m: t,
                rotation_deg: r,
                uncertain: p.registration.is_uncertain(),
                sigma_m: if p.registration.is_degenerate() {
                    GUESS_SIGMA_M
                } else {
                    p.registration.translation_sigma_m()
                },
                sigma_deg: if p.registration.is_degenerate() {
                    GUESS_SIGMA_DEG
                } else {
                    p.registration.rotation_sigma_deg()
                },
            }
        })
        .collect();
    Ok(Outcome {
        pairs,
        end_m,
        end_sigma_m,
        volume_error,
        trusted,
    })
}

/// A traverse's pairs and its last station's error against its σ.
struct Outcome {
    pairs: Vec<PairOutcome>,
    /// The last station's distance from its true place, m.
    end_m: f64,
    /// Its position's σ from the pose graph (the three axes together), m.
    end_sigma_m: f64,
    /// The welded model's volume against the visible truth's, relative
    /// (when asked for).
    volume_error: Option<f64>,
    /// Whether every station is trusted.
    trusted: bool,
}

/// The guess's trust along a degenerate direction, m (the graph's
/// `guess_sigma_m`).
const GUESS_SIGMA_M: f64 = 0.5;

/// The guess's trust in rotation along a degenerate direction, degrees
/// (the graph's `guess_sigma_deg`).
const GUESS_SIGMA_DEG: f64 = 2.0;

/// Checks the rule on each pair: right (2 cm, 0.1°), or uncertain
/// (degenerate, or a σ above 2 cm / 3 or 0.1° / 3) with its error within
/// 3σ in translation and rotation (or within the goal there).
fn assert_right_or_uncertain(what: &str, pairs: &[PairOutcome]) {
    for p in pairs {
        let right = p.translation_m <= 0.02 && p.rotation_deg <= 0.1;
        let rotation_3sigma = (3.0 * p.sigma_deg).max(0.1);
        let uncertain = p.uncertain
            && p.translation_m <= (3.0 * p.sigma_m).max(0.02)
            && p.rotation_deg <= rotation_3sigma;
        assert!(
            right || uncertain,
            "{what}: pair {}>{}: {p:?}",
            p.from,
            p.from + 1
        );
    }
}

/// The plain box (4 × 3 m, smooth, no feature, no end wall in
/// reach), stations exactly 10 m apart with no yaw, offset or tilt: the
/// guess is exact, the walls fix nothing along the gallery. Every pair is
/// degenerate along it and stays at the spacing (within 5 cm), never slid
/// to the search's limit. With positions, they place it.
#[test]
fn a_plain_box_is_degenerate_along_its_axis_and_keeps_the_spacing() {
    let rig = oramg::sim::demo::demo_rig().into_valid().unwrap();
    let g = FamilyGallery::plain_box(4.0, 3.0, 400.0, false);
    let stations: Vec<SimStation> = (0..4)
        .map(|k| SimStation {
            pose: StationPose::from_yaw_pitch_roll(
                0.0,
                0.0,
                0.0,
                [150.0 + 10.0 * k as f64, 0.0, 0.0],
            ),
            chainage_m: 150.0 + 10.0 * k as f64,
            yaw_off_deg: 0.0,
        })
        .collect();
    let meshes = scan_stations(&rig, g, &stations);
    let st: Vec<Station<'_>> = meshes
        .iter()
        .map(|(v, t)| Station {
            vertices: v,
            triangles: t,
        })
        .collect();
    let config = TraverseConfig {
        overlap_m: 0.0,
        ..TraverseConfig::default()
    };
    let solution = solve_spaced(&st, &config, Some(&[10.0, 10.0, 10.0])).unwrap();
    for p in &solution.pairs {
        let r = &p.registration;
        assert!(
            r.is_degenerate_along([1.0, 0.0, 0.0]),
            "pair {}: {r:?}",
            p.from
        );
        assert!(r.texture.is_none(), "pair {}: slid {:?}", p.from, r.texture);
        let x = r.pose.translation.vector.x;
        assert!((x - 10.0).abs() < 0.05, "pair {}: {x} m", p.from);
    }
    // The end station where the spacings put it, its σ along the gallery
    // the guesses' (not centimetres).
    let last = solution.graph.poses[3].translation.vector;
    assert!((last.x - 30.0).abs() < 0.15, "{last:?}");
    let (sigma, _) = solution.sigma(3);
    assert!(sigma[0] >= 0.5, "{sigma:?}");
    // Each station after the first says so.
    for k in 1..4 {
        let (trust, why) = oramg::traverse::station_trust(&solution, k, None, 0.01);
        assert_eq!(trust, oramg::traverse::StationTrust::Degenerate, "{why:?}");
    }
    // Total-station positions (the truth 3 mm off per axis, in a frame of
    // their own) are constraints of the graph: along the gallery, where
    // the pairs fix nothing, they place every station (within 2 cm, σ
    // about theirs), and the stations are trusted.
    let world = Isometry3::from_parts(
        nalgebra::Translation3::new(1000.0, 2000.0, 50.0),
        nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
    );
    let jitter = [0.003, -0.002, 0.001, -0.003];
    let positions: Vec<[f64; 3]> = (0..4)
        .map(|k| {
            let p = world * nalgebra::Point3::new(10.0 * k as f64 + jitter[k], jitter[3 - k], 0.0);
            [p.x, p.y, p.z]
        })
        .collect();
    let c = oramg::traverse::constrain(&solution, &config, &positions, 0.01).unwrap();
    for k in 0..4 {
        let want = world * Isometry3::translation(10.0 * k as f64, 0.0, 0.0);
        let (off_m, off_deg) = error(&c.poses[k], &want);
        assert!(
            off_m < 0.02 && off_deg < 0.1,
            "station {k}: {off_m} m, {off_deg}°"
        );
        assert!(c.residuals_m[k] < 0.02, "station {k}: {:?}", c.residuals_m);
        let (sigma, _) = c.solution.sigma_in(k, &c.frame);
        let along = sigma.iter().fold(0.0f64, |a, &s| a.max(s));
        assert!(along < 0.02, "station {k}: σ {sigma:?}");
        let (trust, why) =
            oramg::traverse::station_trust(&c.solution, k, Some(c.residuals_m[k]), 0.01);
        assert_eq!(trust, oramg::traverse::StationTrust::Trusted, "{why:?}");
    }
}

/// The same box with the family's station placement (yaw ±15°, offsets,
/// tilts; 6–12 m apart): right or uncertain, pair by pair.
#[test]
fn a_plain_box_with_placed_stations_is_right_or_uncertain() {
    let rig = oramg::sim::demo::demo_rig().into_valid().unwrap();
    let mut g = FamilyGallery::plain_box(4.0, 3.0, 60.0, true);
    g.seed = 1001;
    let stations = g.stations();
    assert!(stations.len() >= 4);
    let pairs = traverse(&rig, g, &stations).unwrap().pairs;
    assert_right_or_uncertain("box with end walls", &pairs);
}

/// Tuning seed 10 (a rough arch with a pillar): its second pair's walls
/// fit best 0.65 m from the truth, and the truth's basin scores within
/// the sure contrast of it. The pair cannot tell them apart: it says so
/// (uncertain, its σ along the gallery the rivals' distance) and its
/// error lies within 3σ; the first pair's fit is right (4 mm, 0.03°)
/// with a σ a twentieth of the rival's or less along the gallery (its
/// rotation σ, 0.22°, is the conservative one every pair reports: it is
/// not "sure" by the 0.033° rule, as this test first claimed).
#[test]
fn a_rival_basin_along_the_gallery_makes_the_pair_uncertain() {
    let rig = oramg::sim::demo::demo_rig().into_valid().unwrap();
    let g = FamilyGallery::from_seed(10);
    let mut stations = g.stations();
    stations.truncate(3);
    let got = traverse(&rig, g, &stations).unwrap();
    let (sure, rival) = (&got.pairs[0], &got.pairs[1]);
    assert!(
        sure.translation_m <= 0.02
            && sure.rotation_deg <= 0.1
            && sure.sigma_m <= rival.sigma_m / 20.0
            && sure.translation_m <= 3.0 * sure.sigma_m
            && sure.rotation_deg <= 3.0 * sure.sigma_deg,
        "{sure:?}"
    );
    assert!(rival.uncertain && rival.sigma_m > 0.3, "{rival:?}");
    assert!(rival.translation_m <= 3.0 * rival.sigma_m, "{rival:?}");
    assert!(got.end_m <= 3.0 * got.end_sigma_m);
}

/// A few galleries of the reported seeds (section, bend, features and
/// end walls drawn from them): right or uncertain, pair by pair.
#[test]
fn galleries_of_reported_seeds_are_right_or_uncertain() {
    let rig = oramg::sim::demo::demo_rig().into_valid().unwrap();
    for seed in REPORTED_SEEDS.take(4) {
        let g = FamilyGallery::from_seed(seed);
        let mut stations = g.stations();
        stations.truncate(4);
        let got = traverse(&rig, g, &stations).unwrap();
        // The end station within its 3σ, or within the 2 cm goal.
        assert!(
            got.end_m <= (3.0 * got.end_sigma_m).max(0.02),
            "seed {seed}: end {} m, σ {} m",
            got.end_m,
            got.end_sigma_m
        );
        let pairs = got.pairs;
        assert_right_or_uncertain(&format!("seed {seed} {g:?}"), &pairs);
    }
}

/// The table of docs/traverse.md: every reported seed (the first
/// `ORAMG_FAMILY_SEEDS` of them after skipping `ORAMG_FAMILY_SKIP`,
/// default all 50; the beam table `ORAMG_FAMILY_TABLE`), at most 5 stations
/// each, a row per gallery: its shape, the pairs right, uncertain and
/// covering their error, and the worst of each. `--ignored`: minutes.
#[test]
#[ignore]
fn family_table() {
    // ORAMG_FAMILY_TABLE: thesis (the default), os1-16 (fw 1.14 table) or
    // os1-64 (fw 2.1.2 table), each with the thesis's motor angles.
    let table = std::env::var("ORAMG_FAMILY_TABLE").unwrap_or_else(|_| "thesis".into());
    let demo = oramg::sim::demo::demo_rig();
    let rig = match table.as_str() {
        "thesis" => demo.into_valid().unwrap(),
        "os1-16" | "os1-64" => {
            let file = if table == "os1-16" {
                "1_14_beta_os1-991937000062-16A0_legacy.json"
            } else {
                "2_1_2_os1-991913000010-64_legacy.json"
            };
            let text =
                std::fs::read_to_string(crate::common::ouster_data_dir().join(file)).unwrap();
            let info = oramg::io::metadata::SensorInfo::from_json(&text).unwrap();
            let mut rig = info.rig(&demo.motor_deg).unwrap();
            rig.min_range_mm = demo.min_range_mm;
            rig.into_valid().unwrap()
        }
        other => panic!("ORAMG_FAMILY_TABLE {other}: thesis, os1-16 or os1-64"),
    };
    println!("beam table: {table}");
    let n: usize = std::env::var("ORAMG_FAMILY_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50);
    println!("| seed | section | w × h m | bend | walls | features | ends | pairs | right | uncertain, covered | wrong | worst right mm | worst uncertain m (3σ) | end m (3σ) | volume vs visible |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let (mut volumes, mut all_volumes): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let (mut all, mut wrong_all, mut refused, mut ends_outside) = (0, 0, 0, 0);
    let skip: usize = std::env::var("ORAMG_FAMILY_SKIP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    // ORAMG_FAMILY_FIRST: the first seed (default the reported seeds'
    // first; the tuning seeds start at 1).
    let first: u64 = std::env::var("ORAMG_FAMILY_FIRST")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(REPORTED_SEEDS.start);
    println!("seeds from {first}");
    for seed in (first..).skip(skip).take(n) {
        let g = FamilyGallery::from_seed(seed);
        let mut stations = g.stations();
        stations.truncate(5);
        let got = match traverse_measured(&rig, g, &stations, true) {
            Ok(got) => got,
            Err(e) => {
                refused += 1;
                println!("| {seed} | {:?} | refused: {e} |", g.shape);
                continue;
            }
        };
        let pairs = &got.pairs;
        let end_ok = got.end_m <= (3.0 * got.end_sigma_m).max(0.02);
        ends_outside += usize::from(!end_ok);
        let (mut right, mut covered, mut wrong) = (0, 0, 0);
        let (mut worst_right, mut worst_unc, mut worst_unc_3s) = (0.0f64, 0.0f64, 0.0f64);
        for p in pairs {
            let rotation_3sigma = (3.0 * p.sigma_deg).max(0.1);
            if p.translation_m <= 0.02 && p.rotation_deg <= 0.1 {
                right += 1;
                worst_right = worst_right.max(p.translation_m);
            } else if p.uncertain
                && p.translation_m <= (3.0 * p.sigma_m).max(0.02)
                && p.rotation_deg <= rotation_3sigma
            {
                covered += 1;
                if p.translation_m > worst_unc {
                    worst_unc = p.translation_m;
                    worst_unc_3s = 3.0 * p.sigma_m;
                }
            } else {
                wrong += 1;
                println!("  seed {seed}: pair {}>{} wrong: {p:?}", p.from, p.from + 1);
            }
        }
        if std::env::var_os("ORAMG_FAMILY_DEBUG").is_some() {
            for p in pairs {
                println!("  debug {seed}: {p:?}");
            }
        }
        all += pairs.len();
        wrong_all += wrong;
        let features = match (g.niche.is_some(), g.pillar.is_some()) {
            (true, true) => "niche, pillar",
            (true, false) => "niche",
            (false, true) => "pillar",
            (false, false) => "none",
        };
        println!(
            "| {seed} | {:?} | {:.1} × {:.1} | {:.0}° | {} | {features} | {} | {} | {right} | {covered} | {wrong} | {:.1} | {:.3} ({:.3}) | {:.3} ({:.3}){} | {} |",
            g.shape,
            f64::from(g.width_mm) / 1000.0,
            f64::from(g.height_mm) / 1000.0,
            f64::from(g.bend_mdeg) / 1000.0,
            if g.rough_mm > 0 { "rough" } else { "smooth" },
            if g.end_walls { "end walls" } else { "open" },
            pairs.len(),
            worst_right * 1e3,
            worst_unc,
            worst_unc_3s,
            got.end_m,
            3.0 * got.end_sigma_m,
            if end_ok { "" } else { " OUTSIDE" },
            got.volume_error.map_or("—".to_string(), |e| format!(
                "{:+.2} %{}",
                100.0 * e,
                if got.trusted { " (all trusted)" } else { "" }
            )),
        );
        if got.trusted {
            volumes.extend(got.volume_error);
        }
        all_volumes.extend(got.volume_error);
    }
    println!(
        "\n{all} pairs, {wrong_all} wrong; {refused} traverse(s) refused; {ends_outside} end station(s) outside their 3σ"
    );
    for (what, v) in [
        ("with every station trusted", &mut volumes),
        ("in all", &mut all_volumes),
    ] {
        let worst = v.iter().fold(0.0f64, |a, &e| a.max(e.abs()));
        v.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        println!(
            "{} traverse(s) {what}: welded volume vs visible truth median |{:.2}| %, worst {:.2} %",
            v.len(),
            100.0 * v.get(v.len() / 2).copied().unwrap_or(f64::NAN).abs(),
            100.0 * worst
        );
    }
}

/// The box's stations through `oramg traverse` (as PLY meshes, from the
/// spacing): each station after the first is `degenerate` in the text, the
/// JSON and the sections CSV (whose sections from those slabs are
/// flagged), and `--strict` exits 1 after writing everything. With
/// positions one of which is 4 m aside, the traverse is refused unless
/// `--accept-residuals`, and then that station is `inconsistent`.
#[test]
fn oramg_traverse_names_untrusted_stations_and_strict_fails() {
    use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
    let rig = oramg::sim::demo::demo_rig().into_valid().unwrap();
    let g = FamilyGallery::plain_box(4.0, 3.0, 400.0, false);
    let stations: Vec<SimStation> = (0..3)
        .map(|k| SimStation {
            pose: StationPose::from_yaw_pitch_roll(
                0.0,
                0.0,
                0.0,
                [150.0 + 10.0 * k as f64, 0.0, 0.0],
            ),
            chainage_m: 150.0 + 10.0 * k as f64,
            yaw_off_deg: 0.0,
        })
        .collect();
    let meshes = scan_stations(&rig, g, &stations);
    let dir = crate::common::scratch("traverse-trust");
    let mut files = Vec::new();
    for (k, (v, t)) in meshes.iter().enumerate() {
        let path = dir.join(format!("s{k}.ply"));
        let mesh = ExportMesh {
            vertices: v,
            triangles: t,
            first_seam: t.len(),
            first_synthetic: t.len(),
            first_gallery_end: t.len(),
            vertex_colors: None,
            station: None,
        };
        let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        write_mesh(file, MeshFormat::from_path(&path).unwrap(), &mesh).unwrap();
        files.push(path.display().to_string());
    }
    let s = |p: std::path::PathBuf| p.display().to_string();
    let (model, csv) = (s(dir.join("model.ply")), s(dir.join("sections.csv")));
    let mut args: Vec<&str> = vec!["traverse"];
    args.extend(files.iter().map(String::as_str));
    args.extend([
        "-o",
        &model,
        "--sections",
        &csv,
        "--overlap-m",
        "0",
        "--strict",
    ]);
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        err.contains(
            "--strict: 2 of 3 station(s) not trusted: station 1 degenerate, station 2 degenerate"
        ),
        "{err}"
    );
    assert!(
        out.contains("station 1 (")
            && out.contains("): DEGENERATE (its pair onto station 0 is degenerate"),
        "{out}"
    );
    assert!(out.contains("2 of 3 station(s) not trusted"), "{out}");
    let table = std::fs::read_to_string(&csv).unwrap();
    assert!(
        table.lines().next().unwrap().ends_with(",station_trust"),
        "{table}"
    );
    assert!(table.lines().any(|l| l.ends_with(",degenerate")), "{table}");
    assert!(
        table.lines().skip(1).any(|l| l.ends_with(",trusted")),
        "{table}"
    );
    // Positions, the last 4 m aside (where the walls fix the stations:
    // the traverse cannot bend there): refused, then accepted and named.
    let positions = s(dir.join("positions.csv"));
    std::fs::write(&positions, "x,y,z\n150,0,0\n160,0,0\n170,4,0\n").unwrap();
    let mut args: Vec<&str> = vec!["traverse"];
    args.extend(files.iter().map(String::as_str));
    args.extend([
        "-o",
        &model,
        "--overlap-m",
        "0",
        "--positions",
        &positions,
        "--json",
    ]);
    let (code, _, err) = crate::common::oramg(&args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("lie more than 0.5 m from their given positions"),
        "{err}"
    );
    args.push("--accept-residuals");
    let (code, out, err) = crate::common::oramg(&args);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let trusts: Vec<&str> = v["stations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["trust"].as_str().unwrap())
        .collect();
    assert!(trusts.contains(&"inconsistent"), "{trusts:?}");
    assert_eq!(v["stations_untrusted"], 3, "{trusts:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
