//! The PLY reader: any bytes. Invariants of an accepted mesh: every
//! coordinate finite, every index a vertex, the seam flags one per
//! triangle, and no more elements than the input could hold.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::ply::read_ply_bytes;

fuzz_target!(|data: &[u8]| {
    let Ok(mesh) = read_ply_bytes(data) else {
        return;
    };
    let n = mesh.vertices.len();
    assert!(mesh.vertices.iter().flatten().all(|c| c.is_finite()));
    assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n));
    if let Some(seam) = &mesh.seam {
        assert_eq!(seam.len(), mesh.triangles.len());
    }
    // ASCII needs 2 bytes a number at least, binary 4 bytes a coordinate.
    assert!(n <= data.len(), "{n} vertices from {} bytes", data.len());
    assert!(mesh.triangles.len() <= data.len());
    // Statistics of an accepted mesh are finite.
    if let Ok(stats) = oramg::mesh::mesh_stats(&mesh.vertices, &mesh.triangles) {
        assert!(stats.area_m2.is_finite(), "{}", stats.area_m2);
        assert!(stats.referenced_vertices <= n);
    }
});
