//! Binary STL through the `stl_io` crate: an 80-byte header, the triangle
//! count, and per triangle its unit normal and three corners as `f32`.

use std::io::{self, Write};

use super::{unit_normal, ExportMesh};

/// Writes `mesh` as binary STL (normals from each triangle's winding).
pub fn write_stl<W: Write>(mut out: W, mesh: &ExportMesh<'_>) -> io::Result<()> {
    if u32::try_from(mesh.triangles.len()).is_err() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "binary STL counts at most 4294967295 triangles",
        ));
    }
    let triangles = mesh.triangles.iter().map(|t| {
        let c = mesh.corners(t);
        stl_io::Triangle {
            normal: stl_io::Normal::new(unit_normal(c)),
            vertices: c.map(stl_io::Vertex::new),
        }
    });
    stl_io::write_stl(&mut out, triangles)?;
    out.flush()
}
