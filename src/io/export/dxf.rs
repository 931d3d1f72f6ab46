//! AutoCAD DXF, release 12 ASCII (`AC1009`, the version every CAD and
//! mine-planning package imports), written here: the `dxf` crate writes
//! the newer releases' handles and object tables a 3DFACE list does not
//! need, and reads DXF back in the round-trip test, as a reader
//! independent of this writer.
//!
//! One 3DFACE per triangle (its fourth corner repeats the third, as DXF
//! marks a triangle), coarse triangles on layer `MESH`, seams on layer
//! `SEAM`, a closed model's added triangles on layer `SYNTHETIC` (those
//! spanning a gallery end on `GALLERY_END`); a traverse's stations on
//! layers `STATION_K` (`STATION_K_SYNTHETIC`, `STATION_K_GALLERY_END`);
//! metres, Z up.

use std::io::{self, BufWriter, Write};

use super::ExportMesh;

/// Layer of the coarse triangles.
pub const LAYER_MESH: &str = "MESH";
/// Layer of the seam triangles.
pub const LAYER_SEAM: &str = "SEAM";
/// Layer of a closed model's added triangles (hole fills and caps).
pub const LAYER_SYNTHETIC: &str = "SYNTHETIC";
/// Layer of a closed model's added triangles that span a gallery end.
pub const LAYER_GALLERY_END: &str = "GALLERY_END";

/// Writes `mesh` as DXF R12 with one 3DFACE per triangle.
pub fn write_dxf<W: Write>(out: W, mesh: &ExportMesh<'_>) -> io::Result<()> {
    let mut out = BufWriter::new(out);
    let mut pair = |code: u16, value: &dyn std::fmt::Display| -> io::Result<()> {
        writeln!(out, "{code:>3}\n{value}")
    };
    pair(999, &format!("oramg {}", env!("CARGO_PKG_VERSION")))?;
    pair(0, &"SECTION")?;
    pair(2, &"HEADER")?;
    pair(9, &"$ACADVER")?;
    pair(1, &"AC1009")?;
    pair(0, &"ENDSEC")?;
    pair(0, &"SECTION")?;
    pair(2, &"TABLES")?;
    pair(0, &"TABLE")?;
    pair(2, &"LTYPE")?;
    pair(70, &1)?;
    pair(0, &"LTYPE")?;
    pair(2, &"CONTINUOUS")?;
    pair(70, &0)?;
    pair(3, &"Solid line")?;
    pair(72, &65)?;
    pair(73, &0)?;
    pair(40, &0.0)?;
    pair(0, &"ENDTAB")?;
    pair(0, &"TABLE")?;
    pair(2, &"LAYER")?;
    // Coarse triangles white/black (ACI 7), seams red (ACI 1), synthetic
    // ones orange (ACI 30), gallery ends grey (ACI 8); a traverse's
    // stations' layers take colours in turn (ACI 2–6, 9–13), their added
    // triangles orange and grey.
    let mut layers: Vec<(String, u16)> = vec![
        (LAYER_MESH.into(), 7),
        (LAYER_SEAM.into(), 1),
        (LAYER_SYNTHETIC.into(), 30),
        (LAYER_GALLERY_END.into(), 8),
    ];
    if let Some(stations) = mesh.station {
        let mut seen: Vec<u32> = stations.to_vec();
        seen.sort_unstable();
        seen.dedup();
        const PALETTE: [u16; 10] = [2, 3, 4, 5, 6, 9, 10, 11, 12, 13];
        for (i, n) in seen.iter().enumerate() {
            layers.push((format!("STATION_{n}"), PALETTE[i % PALETTE.len()]));
            layers.push((format!("STATION_{n}_SYNTHETIC"), 30));
            layers.push((format!("STATION_{n}_GALLERY_END"), 8));
        }
    }
    pair(70, &layers.len())?;
    for (name, color) in &layers {
        pair(0, &"LAYER")?;
        pair(2, name)?;
        pair(70, &0)?;
        pair(62, &color)?;
        pair(6, &"CONTINUOUS")?;
    }
    pair(0, &"ENDTAB")?;
    pair(0, &"ENDSEC")?;
    pair(0, &"SECTION")?;
    pair(2, &"ENTITIES")?;
    for (k, t) in mesh.triangles.iter().enumerate() {
        let c = mesh.corners(t);
        pair(0, &"3DFACE")?;
        let layer = if mesh.station.is_some() {
            mesh.group_name(k).to_ascii_uppercase()
        } else if mesh.is_gallery_end(k) {
            LAYER_GALLERY_END.to_string()
        } else if mesh.is_synthetic(k) {
            LAYER_SYNTHETIC.to_string()
        } else if mesh.is_seam(k) {
            LAYER_SEAM.to_string()
        } else {
            LAYER_MESH.to_string()
        };
        pair(8, &layer)?;
        for (corner, p) in [c[0], c[1], c[2], c[2]].iter().enumerate() {
            let corner = corner as u16;
            // f32's Display: the shortest decimal that reads back exactly.
            pair(10 + corner, &p[0])?;
            pair(20 + corner, &p[1])?;
            pair(30 + corner, &p[2])?;
        }
    }
    pair(0, &"ENDSEC")?;
    pair(0, &"EOF")?;
    out.flush()
}
