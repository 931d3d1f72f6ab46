//! The mesh importers (`oramg close`, `stats`, `section`, `volume`,
//! `render` read any format `-o` writes): the first byte picks the format
//! (PLY, STL, OBJ, DXF, GLB), the rest is the file. Invariants of an
//! accepted mesh: every coordinate finite, every index a vertex, no more
//! elements than the input could hold, finite statistics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::export::MeshFormat;
use oramg::io::import::read_mesh_bytes;

const FORMATS: [MeshFormat; 5] = [
    MeshFormat::Ply,
    MeshFormat::Stl,
    MeshFormat::Obj,
    MeshFormat::Dxf,
    MeshFormat::Glb,
];

fuzz_target!(|data: &[u8]| {
    let Some((&choice, file)) = data.split_first() else {
        return;
    };
    let format = FORMATS[usize::from(choice) % FORMATS.len()];
    let Ok(mesh) = read_mesh_bytes(format, file) else {
        return;
    };
    let n = mesh.vertices.len();
    assert!(mesh.vertices.iter().flatten().all(|c| c.is_finite()), "{format:?}");
    assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n), "{format:?}");
    assert!(n <= file.len(), "{format:?}: {n} vertices from {} bytes", file.len());
    assert!(mesh.triangles.len() <= file.len(), "{format:?}");
    if let Ok(stats) = oramg::mesh::mesh_stats(&mesh.vertices, &mesh.triangles) {
        assert!(stats.area_m2.is_finite(), "{format:?}: {}", stats.area_m2);
    }
});
