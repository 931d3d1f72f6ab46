//! Wavefront OBJ, written here (the format is a few lines of text and no
//! crate writes it better): `v x y z` per vertex (`v x y z r g b` with
//! colours, components in 0..=1, the extension MeshLab, Blender and
//! CloudCompare read), `f a b c` per triangle (1-based), the coarse
//! triangles in group `coarse`, the seams in group `seam` and a closed
//! model's added triangles in group `synthetic` (those spanning a gallery
//! end in group `gallery_end`); a traverse's stations in groups
//! `station_K` (`station_K_synthetic`, `station_K_gallery_end`).

use std::io::{self, BufWriter, Write};

use super::ExportMesh;

/// Writes `mesh` as OBJ. Coordinates print as the shortest decimal that
/// reads back to the same `f32`.
pub fn write_obj<W: Write>(out: W, mesh: &ExportMesh<'_>) -> io::Result<()> {
    let mut out = BufWriter::new(out);
    writeln!(
        out,
        "# oramg {}: {} vertices, {} triangles ({} seam, {} synthetic), metres, Z up",
        env!("CARGO_PKG_VERSION"),
        mesh.vertices.len(),
        mesh.triangles.len(),
        (0..mesh.triangles.len())
            .filter(|&k| mesh.is_seam(k))
            .count(),
        mesh.synthetic_count()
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
    let mut group = String::new();
    for (k, t) in mesh.triangles.iter().enumerate() {
        let now = mesh.group_name(k);
        if now != group {
            writeln!(out, "g {now}")?;
            group = now;
        }
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()
}
