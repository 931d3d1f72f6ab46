//! Wavefront OBJ, written here (the format is a few lines of text and no
//! crate writes it better): `v x y z` per vertex (`v x y z r g b` with
//! colours, components in 0..=1, the extension MeshLab, Blender and
//! CloudCompare read), `f a b c` per triangle (1-based), the coarse
//! triangles in group `coarse` and the seams in group `seam`.

use std::io::{self, BufWriter, Write};

use super::ExportMesh;

/// Writes `mesh` as OBJ. Coordinates print as the shortest decimal that
/// reads back to the same `f32`.
pub fn write_obj<W: Write>(out: W, mesh: &ExportMesh<'_>) -> io::Result<()> {
    let mut out = BufWriter::new(out);
    writeln!(
        out,
        "# oramg {}: {} vertices, {} triangles ({} seam), metres, Z up",
        env!("CARGO_PKG_VERSION"),
        mesh.vertices.len(),
        mesh.triangles.len(),
        mesh.triangles.len().saturating_sub(mesh.first_seam)
    )?;
    writeln!(out, "o oramg")?;
    for (k, v) in mesh.vertices.iter().enumerate() {
        write!(out, "v {} {} {}", v[0], v[1], v[2])?;
        if let Some(c) = mesh.vertex_colors {
            let [r, g, b] = c[k].map(|x| f32::from(x) / 255.0);
            write!(out, " {r} {g} {b}")?;
        }
        writeln!(out)?;
    }
    for (k, t) in mesh.triangles.iter().enumerate() {
        if k == 0 && !mesh.is_seam(0) {
            writeln!(out, "g coarse")?;
        }
        if k == mesh.first_seam {
            writeln!(out, "g seam")?;
        }
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()
}
