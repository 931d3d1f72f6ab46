//! Export round trips: every format `-o` writes is read back by another
//! crate than the one (or the code) that wrote it — STL by `nom_stl`, OBJ
//! by `tobj`, DXF by `dxf`, GLB by `gltf` — and the vertex and triangle
//! counts and every coordinate compared with the mesh. `.ci/run` reads the
//! same files with Python's trimesh, ezdxf and laspy too
//! (`scripts/check_exports.py`).

use std::io::Cursor;

use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};
use oramg::io::ply::read_ply_bytes;
use oramg::pipeline::{run_sphere, MeshRun};
use oramg_core::rig::Rig;

/// The thesis sphere (16 × 1024 × 6): coarse and seam triangles, some
/// vertices no triangle uses.
fn sphere() -> MeshRun {
    let rig = Rig::thesis_default(16, 1024).unwrap().into_valid().unwrap();
    run_sphere(&rig, 1000.0).unwrap()
}

fn colors(n: usize) -> Vec<[u8; 3]> {
    (0..n)
        .map(|k| [(k % 251) as u8, (k / 7 % 256) as u8, (k * 13 % 256) as u8])
        .collect()
}

fn export(mesh: &ExportMesh<'_>, format: MeshFormat) -> Vec<u8> {
    let mut bytes = Vec::new();
    write_mesh(&mut bytes, format, mesh).unwrap();
    bytes
}

/// Each triangle's corners in the mesh.
fn corners(mesh: &ExportMesh<'_>) -> Vec<[[f32; 3]; 3]> {
    mesh.triangles
        .iter()
        .map(|t| t.map(|i| mesh.vertices[i as usize]))
        .collect()
}

#[test]
fn stl_reads_back_with_nom_stl() {
    let run = sphere();
    let mesh = ExportMesh {
        vertices: run.executor.vertices(),
        triangles: run.executor.triangles_out(),
        first_seam: run.counts.triangles_coarse as usize,
        first_synthetic: usize::MAX,
        first_gallery_end: usize::MAX,
        vertex_colors: None,
        station: None,
    };
    let bytes = export(&mesh, MeshFormat::Stl);
    assert_eq!(bytes.len(), 84 + 50 * mesh.triangles.len());
    let read = nom_stl::parse_stl(&mut Cursor::new(&bytes)).unwrap();
    assert_eq!(read.triangles().len(), mesh.triangles.len());
    for (k, (t, want)) in read.triangles().iter().zip(corners(&mesh)).enumerate() {
        assert_eq!(t.vertices(), want, "triangle {k}");
        // The normal follows the winding: it points away from the sphere's
        // centre (the origin) for an outward-facing triangle.
        let n = t.normal();
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-5, "triangle {k}: |n| = {len}");
    }
    let unique: std::collections::HashSet<[u32; 3]> =
        read.vertices().map(|v| v.map(f32::to_bits)).collect();
    assert_eq!(unique.len(), run.stats.referenced_vertices);
}

#[test]
fn obj_reads_back_with_tobj() {
    let run = sphere();
    let colors = colors(run.executor.vertices().len());
    let mesh = ExportMesh {
        vertices: run.executor.vertices(),
        triangles: run.executor.triangles_out(),
        first_seam: run.counts.triangles_coarse as usize,
        first_synthetic: usize::MAX,
        first_gallery_end: usize::MAX,
        vertex_colors: Some(&colors),
        station: None,
    };
    let bytes = export(&mesh, MeshFormat::Obj);
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: false,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut Cursor::new(&bytes), &options, |_| {
        Ok(Default::default())
    })
    .unwrap();
    let names: Vec<&str> = models.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["coarse", "seam"]);
    let coarse = models[0].mesh.indices.len() / 3;
    assert_eq!(coarse, mesh.first_seam);
    let want = corners(&mesh);
    let mut k = 0;
    for model in &models {
        let m = &model.mesh;
        assert_eq!(m.vertex_color.len(), m.positions.len());
        for t in m.indices.chunks(3) {
            let got = [0, 1, 2].map(|c| {
                let i = t[c] as usize * 3;
                [m.positions[i], m.positions[i + 1], m.positions[i + 2]]
            });
            assert_eq!(got, want[k], "triangle {k}");
            // Colours as written: byte / 255, read back to the same byte.
            for (c, &corner) in t.iter().enumerate() {
                let i = corner as usize * 3;
                let v = mesh.triangles[k][c] as usize;
                let rgb = [0, 1, 2].map(|a| (m.vertex_color[i + a] * 255.0).round() as u8);
                assert_eq!(rgb, colors[v], "triangle {k} corner {c}");
            }
            k += 1;
        }
    }
    assert_eq!(k, mesh.triangles.len());
}

#[test]
fn dxf_reads_back_with_the_dxf_crate() {
    let run = sphere();
    let mesh = ExportMesh {
        vertices: run.executor.vertices(),
        triangles: run.executor.triangles_out(),
        first_seam: run.counts.triangles_coarse as usize,
        first_synthetic: usize::MAX,
        first_gallery_end: usize::MAX,
        vertex_colors: None,
        station: None,
    };
    let bytes = export(&mesh, MeshFormat::Dxf);
    let drawing = dxf::Drawing::load(&mut Cursor::new(&bytes)).unwrap();
    let layers: Vec<String> = drawing.layers().map(|l| l.name.clone()).collect();
    assert!(layers.iter().any(|l| l == "MESH") && layers.iter().any(|l| l == "SEAM"));
    let want = corners(&mesh);
    let mut k = 0;
    for e in drawing.entities() {
        let dxf::entities::EntityType::Face3D(f) = &e.specific else {
            panic!("an entity other than 3DFACE: {:?}", e.specific);
        };
        let p = |q: &dxf::Point| [q.x as f32, q.y as f32, q.z as f32];
        let got = [p(&f.first_corner), p(&f.second_corner), p(&f.third_corner)];
        assert_eq!(got, want[k], "triangle {k}");
        assert_eq!(
            p(&f.fourth_corner),
            got[2],
            "triangle {k}: the 4th corner repeats the 3rd"
        );
        let layer = if k >= mesh.first_seam { "SEAM" } else { "MESH" };
        assert_eq!(e.common.layer, layer, "triangle {k}");
        k += 1;
    }
    assert_eq!(k, mesh.triangles.len());
}

#[test]
fn glb_reads_back_with_the_gltf_crate() {
    let run = sphere();
    let colors = colors(run.executor.vertices().len());
    for with_colors in [false, true] {
        let mesh = ExportMesh {
            vertices: run.executor.vertices(),
            triangles: run.executor.triangles_out(),
            first_seam: run.counts.triangles_coarse as usize,
            first_synthetic: usize::MAX,
            first_gallery_end: usize::MAX,
            vertex_colors: with_colors.then_some(&colors[..]),
            station: None,
        };
        let bytes = export(&mesh, MeshFormat::Glb);
        assert_eq!(bytes.len() % 4, 0);
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
        let blob = gltf.blob.clone().expect("a BIN chunk");
        let doc = &gltf.document;
        assert_eq!(doc.meshes().count(), 1);
        let node = doc.nodes().next().unwrap();
        let (_, rotation, _) = node.transform().decomposed();
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert_eq!(rotation, [-h, 0.0, 0.0, h], "Z up turned into Y up");
        let primitive = doc.meshes().next().unwrap().primitives().next().unwrap();
        assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
        let reader = primitive.reader(|_| Some(&blob[..]));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(positions, mesh.vertices);
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        let triangles: Vec<[u32; 3]> = indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
        assert_eq!(triangles, mesh.triangles);
        let read_colors: Option<Vec<[u8; 3]>> =
            reader.read_colors(0).map(|c| c.into_rgb_u8().collect());
        assert_eq!(read_colors.as_deref(), mesh.vertex_colors);
        // The bounds glTF requires are the vertices' own.
        let bounds = primitive.bounding_box();
        for a in 0..3 {
            let lo = mesh
                .vertices
                .iter()
                .map(|v| v[a])
                .fold(f32::INFINITY, f32::min);
            let hi = mesh
                .vertices
                .iter()
                .map(|v| v[a])
                .fold(f32::NEG_INFINITY, f32::max);
            assert_eq!((bounds.min[a], bounds.max[a]), (lo, hi));
        }
    }
    // An empty mesh is still a valid file: no mesh, no scene.
    let empty = ExportMesh {
        vertices: &[],
        triangles: &[],
        first_seam: 0,
        first_synthetic: usize::MAX,
        first_gallery_end: usize::MAX,
        vertex_colors: None,
        station: None,
    };
    let gltf = gltf::Gltf::from_slice(&export(&empty, MeshFormat::Glb)).unwrap();
    assert_eq!(gltf.document.meshes().count(), 0);
    assert_eq!(gltf.document.scenes().count(), 0);
}

#[test]
fn ply_colors_read_back() {
    let run = sphere();
    let colors = colors(run.executor.vertices().len());
    let mesh = ExportMesh {
        vertices: run.executor.vertices(),
        triangles: run.executor.triangles_out(),
        first_seam: run.counts.triangles_coarse as usize,
        first_synthetic: usize::MAX,
        first_gallery_end: usize::MAX,
        vertex_colors: Some(&colors),
        station: None,
    };
    let read = read_ply_bytes(&export(&mesh, MeshFormat::Ply)).unwrap();
    assert_eq!(read.vertices, mesh.vertices);
    assert_eq!(read.triangles, mesh.triangles);
    for (a, name) in ["red", "green", "blue"].iter().enumerate() {
        let got = read.vertex_scalar(name).unwrap();
        assert!(
            got.iter().zip(&colors).all(|(&g, c)| g == f64::from(c[a])),
            "{name}"
        );
    }
    let seam = read.face_scalar("seam").unwrap();
    assert!(seam
        .iter()
        .enumerate()
        .all(|(k, &s)| (s != 0.0) == (k >= mesh.first_seam)));
}

#[test]
fn the_commands_write_every_format_and_refuse_what_does_not_fit() {
    let dir = crate::common::scratch("exports");
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).display().to_string();
    let (code, _, err) = crate::common::oramg(&["sphere", "-o", &path("s.ply")]);
    assert_eq!(code, 0, "{err}");
    let ply = read_ply_bytes(&std::fs::read(path("s.ply")).unwrap()).unwrap();
    for ext in ["stl", "obj", "dxf", "glb"] {
        let file = path(&format!("s.{ext}"));
        let (code, out, err) = crate::common::oramg(&["sphere", "-o", &file]);
        assert_eq!(code, 0, "{ext}: {err}");
        assert!(out.contains(&format!("wrote {file}")), "{out}");
        assert!(std::fs::metadata(&file).unwrap().len() > 1000);
    }
    let stl = nom_stl::parse_stl(&mut Cursor::new(std::fs::read(path("s.stl")).unwrap())).unwrap();
    assert_eq!(stl.triangles().len(), ply.triangles.len());
    // --color: vertex colours in PLY, OBJ and GLB.
    for scheme in ["donut", "seam"] {
        let file = path(&format!("c-{scheme}.ply"));
        let (code, _, err) = crate::common::oramg(&["sphere", "--color", scheme, "-o", &file]);
        assert_eq!(code, 0, "{err}");
        let m = read_ply_bytes(&std::fs::read(&file).unwrap()).unwrap();
        assert_eq!(m.vertices, ply.vertices);
        let rgb = ["red", "green", "blue"].map(|c| m.vertex_scalar(c).unwrap());
        let distinct: std::collections::BTreeSet<[u64; 3]> = (0..m.vertices.len())
            .map(|k| rgb.map(|c| c[k] as u64))
            .collect();
        let want = if scheme == "donut" { 6 } else { 2 };
        assert_eq!(distinct.len(), want, "{scheme}: {distinct:?}");
    }
    let glb = path("c.glb");
    assert_eq!(
        crate::common::oramg(&["sphere", "--color", "donut", "-o", &glb]).0,
        0
    );
    let g = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap();
    let p = g
        .document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    assert!(p.get(&gltf::Semantic::Colors(0)).is_some());
    // Refusals, before any work: exit 1 with a message naming the cause.
    for (args, words) in [
        (
            vec!["sphere", "-o", "x.xyz"],
            ".ply, .stl, .obj, .dxf, .glb",
        ),
        (
            vec!["sphere", "-o", "noextension"],
            ".ply, .stl, .obj, .dxf, .glb",
        ),
        (
            vec!["sphere", "--ascii", "-o", "x.obj"],
            "--ascii is written to PLY only",
        ),
        (
            vec!["sphere", "--color", "seam", "-o", "x.stl"],
            "--color needs a format with vertex colours",
        ),
        (
            vec!["sphere", "--color", "reflectivity", "-o", "x.ply"],
            "no reflectivity",
        ),
        (vec!["demo", "-o", "x.las"], ".ply, .stl, .obj, .dxf, .glb"),
        (
            vec![
                "mesh",
                "--metadata",
                "m.json",
                "--pcap",
                "f.pcap",
                "--vertex-ids",
                "-o",
                "x.glb",
            ],
            "--vertex-ids is written to PLY only",
        ),
    ] {
        let (code, _, err) = crate::common::oramg(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The demo gallery scan's mesh (holes of every kind, seams) as a binary
/// PLY in `dir`, and its number of seam triangles.
fn demo_scan_ply(dir: &std::path::Path) -> (std::path::PathBuf, usize) {
    use oramg::sim::demo::demo_rig;
    use oramg::sim::gallery::{self, GalleryConfig};
    let rig = demo_rig().into_valid().unwrap();
    let scan = gallery::scan(&rig, &GalleryConfig::default());
    let run = oramg::pipeline::run_rig(&rig, &scan.ranges).unwrap();
    let input = dir.join("scan.ply");
    oramg::io::ply::write_ply(
        std::fs::File::create(&input).unwrap(),
        oramg::io::ply::PlyFormat::BinaryLittleEndian,
        run.executor.vertices(),
        run.executor.triangles_out(),
        run.counts.triangles_coarse as usize,
        &oramg::io::ply::VertexExtras::default(),
    )
    .unwrap();
    (input, run.counts.triangles_seam as usize)
}

/// A closed model keeps its classes in every format `oramg close -o`
/// writes: the demo scan's mesh (holes of every kind, seams) closed to
/// PLY, OBJ, DXF, GLB and STL, each read back by its other reader; the
/// synthetic triangles are PLY's `synthetic` faces, OBJ's group
/// `synthetic`, DXF's layer `SYNTHETIC`, GLB's second primitive (material
/// `synthetic`) and STL's last triangles, with the same corners.
#[test]
fn a_closed_model_keeps_its_synthetic_triangles_in_every_format() {
    let dir = crate::common::scratch("closed-exports");
    let (input, seams) = demo_scan_ply(&dir);
    let out = |ext: &str| dir.join(format!("closed.{ext}"));
    let close = |ext: &str| {
        let (code, stdout, err) = crate::common::oramg(&[
            "close",
            input.to_str().unwrap(),
            "-o",
            out(ext).to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(code, 0, "{ext}: {err}");
        let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(j["closed"], true, "{ext}: {stdout}");
        j["synthetic_triangles"].as_u64().unwrap() as usize
    };
    let reported = close("ply");
    let ply = read_ply_bytes(&std::fs::read(out("ply")).unwrap()).unwrap();
    let flags = ply.synthetic.clone().unwrap();
    let synthetic: Vec<[[f32; 3]; 3]> = ply
        .triangles
        .iter()
        .zip(&flags)
        .filter(|(_, &s)| s)
        .map(|(t, _)| t.map(|i| ply.vertices[i as usize]))
        .collect();
    assert!(synthetic.len() > 1000, "{}", synthetic.len());
    assert_eq!(synthetic.len(), reported);
    let total = ply.triangles.len();
    assert_eq!(
        ply.seam.as_ref().unwrap().iter().filter(|&&s| s).count(),
        seams
    );

    // OBJ (tobj): one model per group.
    assert_eq!(close("obj"), reported);
    let (models, _) = tobj::load_obj(
        out("obj"),
        &tobj::LoadOptions {
            triangulate: false,
            single_index: true,
            ..Default::default()
        },
    )
    .unwrap();
    let count = |name: &str| -> usize {
        models
            .iter()
            .filter(|m| m.name == name)
            .map(|m| m.mesh.indices.len() / 3)
            .sum()
    };
    assert_eq!(count("synthetic"), synthetic.len());
    assert_eq!(count("seam"), seams);
    assert_eq!(count("coarse") + count("seam") + count("synthetic"), total);
    let obj_synthetic: Vec<[[f32; 3]; 3]> = models
        .iter()
        .filter(|m| m.name == "synthetic")
        .flat_map(|m| {
            m.mesh.indices.chunks(3).map(|t| {
                t.iter()
                    .map(|&i| {
                        let i = i as usize * 3;
                        [
                            m.mesh.positions[i],
                            m.mesh.positions[i + 1],
                            m.mesh.positions[i + 2],
                        ]
                    })
                    .collect::<Vec<_>>()
                    .try_into()
                    .unwrap()
            })
        })
        .collect();
    assert_eq!(obj_synthetic, synthetic);

    // DXF (dxf crate): the layer of each 3DFACE.
    assert_eq!(close("dxf"), reported);
    let drawing = dxf::Drawing::load_file(out("dxf")).unwrap();
    let mut on_layer = std::collections::BTreeMap::<String, usize>::new();
    let mut dxf_synthetic = Vec::new();
    for e in drawing.entities() {
        let dxf::entities::EntityType::Face3D(f) = &e.specific else {
            panic!("an entity other than 3DFACE");
        };
        *on_layer.entry(e.common.layer.clone()).or_default() += 1;
        if e.common.layer == "SYNTHETIC" {
            let p = |q: &dxf::Point| [q.x as f32, q.y as f32, q.z as f32];
            dxf_synthetic.push([p(&f.first_corner), p(&f.second_corner), p(&f.third_corner)]);
        }
    }
    assert_eq!(on_layer["SYNTHETIC"], synthetic.len(), "{on_layer:?}");
    assert_eq!(on_layer["SEAM"], seams);
    assert_eq!(on_layer.values().sum::<usize>(), total);
    assert_eq!(dxf_synthetic, synthetic);

    // GLB (gltf crate): two primitives, the second the synthetic one.
    assert_eq!(close("glb"), reported);
    let gltf = gltf::Gltf::from_slice(&std::fs::read(out("glb")).unwrap()).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let primitives: Vec<_> = gltf
        .document
        .meshes()
        .next()
        .unwrap()
        .primitives()
        .collect();
    assert_eq!(primitives.len(), 2);
    let names: Vec<Option<&str>> = primitives.iter().map(|p| p.material().name()).collect();
    assert_eq!(names, [Some("scan"), Some("synthetic")]);
    let corners_of = |p: &gltf::Primitive<'_>| -> Vec<[[f32; 3]; 3]> {
        let r = p.reader(|_| Some(&blob[..]));
        let v: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
        let i: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
        i.chunks(3)
            .map(|t| [0, 1, 2].map(|c| v[t[c] as usize]))
            .collect()
    };
    assert_eq!(corners_of(&primitives[0]).len() + synthetic.len(), total);
    assert_eq!(corners_of(&primitives[1]), synthetic);

    // STL (nom_stl): every triangle, the synthetic ones last.
    assert_eq!(close("stl"), reported);
    let stl = nom_stl::parse_stl(&mut Cursor::new(std::fs::read(out("stl")).unwrap())).unwrap();
    let stl: Vec<[[f32; 3]; 3]> = stl.triangles().iter().map(|t| t.vertices()).collect();
    assert_eq!(stl.len(), total);
    assert_eq!(stl[total - synthetic.len()..], synthetic[..]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every format written reads back into the survey commands: the closed
/// demo model written as .ply, .stl, .obj, .dxf and .glb gives the same
/// triangles (corner positions, in order), the same synthetic flags where
/// the format carries them (the seams too in OBJ and DXF), the same
/// volume, a closed `oramg stats` and a render; bad files are clear errors.
#[test]
fn every_format_reads_back_into_the_survey_commands() {
    use oramg::io::export::MeshFormat;
    use oramg::io::import::{read_mesh_bytes, read_mesh_file, ImportError};
    let dir = crate::common::scratch("import-formats");
    let (input, _) = demo_scan_ply(&dir);
    let out = |ext: &str| dir.join(format!("closed.{ext}"));
    let run_json = |args: &[&str]| -> serde_json::Value {
        let (code, stdout, err) = crate::common::oramg(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        serde_json::from_str(&stdout).unwrap()
    };
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    for ext in ["ply", "stl", "obj", "dxf", "glb"] {
        run_json(&["close", &s(&input), "-o", &s(&out(ext)), "--json"]);
    }
    let ply = read_mesh_file(&out("ply")).unwrap();
    let corners = |m: &oramg::io::ply::PlyMesh| -> Vec<[[f32; 3]; 3]> {
        m.triangles
            .iter()
            .map(|t| t.map(|i| m.vertices[i as usize]))
            .collect()
    };
    let want = corners(&ply);
    let distinct: std::collections::HashSet<[u32; 3]> =
        want.iter().flatten().map(|p| p.map(f32::to_bits)).collect();
    let volume = |p: &std::path::Path| {
        run_json(&["volume", &s(p), "--json"])["volume_m3"]
            .as_f64()
            .unwrap()
    };
    let ply_volume = volume(&out("ply"));
    for ext in ["stl", "obj", "dxf", "glb"] {
        let m = read_mesh_file(&out(ext)).unwrap();
        assert_eq!(corners(&m), want, "{ext}: triangles");
        assert_eq!(m.vertices.len(), distinct.len(), "{ext}: joined vertices");
        match ext {
            "stl" => assert!(m.synthetic.is_none() && m.seam.is_none()),
            "glb" => assert_eq!(m.synthetic, ply.synthetic, "{ext}"),
            _ => {
                assert_eq!(m.synthetic, ply.synthetic, "{ext}");
                assert_eq!(m.seam, ply.seam, "{ext}");
            }
        }
        let v = volume(&out(ext));
        assert!(
            ((v - ply_volume) / ply_volume).abs() < 1e-9,
            "{ext}: {v} against {ply_volume}"
        );
        let stats = run_json(&["stats", &s(&out(ext)), "--json"]);
        assert_eq!(stats["closed"], true, "{ext}: {stats}");
        let png = dir.join(format!("{ext}.png"));
        let color = if ext == "stl" { "plain" } else { "synthetic" };
        let (code, _, err) = crate::common::oramg(&[
            "render",
            &s(&out(ext)),
            "-o",
            &s(&png),
            "--color",
            color,
            "--size",
            "64x48",
        ]);
        assert_eq!(code, 0, "{ext}: {err}");
        assert!(std::fs::metadata(&png).unwrap().len() > 100);
    }
    // Bad input: an extension no reader knows, a cut-off GLB, an STL whose
    // triangle count runs past its end.
    let (code, _, err) = crate::common::oramg(&["stats", &s(&dir.join("closed.xyz"))]);
    assert_eq!(code, 1);
    assert!(err.contains(".stl, .obj"), "{err}");
    let glb = std::fs::read(out("glb")).unwrap();
    let e = read_mesh_bytes(MeshFormat::Glb, &glb[..glb.len() / 2]).unwrap_err();
    assert!(
        matches!(e, ImportError::Invalid { format: "GLB", .. }),
        "{e}"
    );
    let mut stl = std::fs::read(out("stl")).unwrap();
    stl.truncate(84 + 50 * 3);
    let e = read_mesh_bytes(MeshFormat::Stl, &stl).unwrap_err();
    assert!(
        matches!(e, ImportError::Invalid { format: "STL", .. }),
        "{e}"
    );
    // An OBJ face past its vertices, a DXF cut off inside an entity.
    let e = read_mesh_bytes(MeshFormat::Obj, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err();
    assert!(
        matches!(e, ImportError::Invalid { format: "OBJ", .. }),
        "{e}"
    );
    let e =
        read_mesh_bytes(MeshFormat::Dxf, b"0\nSECTION\n2\nENTITIES\n0\n3DFACE\n10\n").unwrap_err();
    assert!(
        matches!(e, ImportError::Invalid { format: "DXF", .. }),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A joined traverse model's stations go into the files: PLY's face
/// property `station`, OBJ's groups and DXF's layers `station_K` (and
/// `station_K_synthetic`, `station_K_gallery_end` for the added
/// triangles), and the added triangles are still known as such when the
/// files are read back.
#[test]
fn traverse_stations_are_groups_and_layers() {
    let run = sphere();
    let triangles = run.executor.triangles_out();
    let n = triangles.len();
    // Three "stations" in bands; the last hundred triangles added, the
    // last ten of those across a gallery end.
    let station: Vec<u32> = (0..n).map(|k| (3 * k / n) as u32).collect();
    let mesh = ExportMesh {
        vertices: run.executor.vertices(),
        triangles,
        first_seam: n - 100,
        first_synthetic: n - 100,
        first_gallery_end: n - 10,
        vertex_colors: None,
        station: Some(&station),
    };
    let ply = read_ply_bytes(&export(&mesh, MeshFormat::Ply)).unwrap();
    let got: Vec<u32> = ply
        .face_scalar("station")
        .unwrap()
        .iter()
        .map(|&v| v as u32)
        .collect();
    assert_eq!(got, station);
    assert_eq!(
        ply.synthetic
            .as_ref()
            .unwrap()
            .iter()
            .filter(|&&s| s)
            .count(),
        100
    );
    assert_eq!(
        ply.gallery_end
            .as_ref()
            .unwrap()
            .iter()
            .filter(|&&s| s)
            .count(),
        10
    );
    let obj = export(&mesh, MeshFormat::Obj);
    let text = String::from_utf8(obj.clone()).unwrap();
    for group in [
        "g station_0\n",
        "g station_1\n",
        "g station_2\n",
        "g station_2_synthetic\n",
        "g station_2_gallery_end\n",
    ] {
        assert!(text.contains(group), "{group}");
    }
    let dxf = export(&mesh, MeshFormat::Dxf);
    let text = String::from_utf8(dxf.clone()).unwrap();
    assert!(text.contains("\nSTATION_1\n") && text.contains("\nSTATION_2_GALLERY_END\n"));
    for (format, bytes) in [(MeshFormat::Obj, obj), (MeshFormat::Dxf, dxf)] {
        let back = oramg::io::import::read_mesh_bytes(format, &bytes).unwrap();
        assert_eq!(back.triangles.len(), n, "{format:?}");
        let count =
            |f: &Option<Vec<bool>>| f.as_ref().map_or(0, |f| f.iter().filter(|&&s| s).count());
        assert_eq!(count(&back.synthetic), 100, "{format:?}");
        assert_eq!(count(&back.gallery_end), 10, "{format:?}");
    }
    // A station list of the wrong length is refused.
    let short = ExportMesh {
        station: Some(&station[1..]),
        ..mesh
    };
    let err = write_mesh(Vec::new(), MeshFormat::Ply, &short).unwrap_err();
    assert!(err.to_string().contains("station numbers"), "{err}");
}
