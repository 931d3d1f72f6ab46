//! LAS 1.4 point clouds through the `las` crate: the kept points of a scan
//! (the mesh's vertices: one per point that survived overlap removal and
//! returned a range), point format 6, the sensor's reflectivity as
//! intensity, and per point its donut, beam and column as extra bytes
//! described by the standard Extra Bytes VLR (LASF_Spec, record 4), so
//! CloudCompare, PDAL and laspy show them as named fields.
//!
//! Coordinates in metres at 10 µm steps (the `las` crate rounds to the
//! header's scale; ±21 km fit), origin the sensor's; no CRS: a scan has
//! its own frame. The file date is left unset so a scan gives the same
//! bytes every time.

use std::io::{self, Cursor, Write};

/// Coordinate step of the written files, metres.
pub const LAS_SCALE_M: f64 = 1e-5;

/// One kept point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScanPoint {
    /// Position, metres.
    pub xyz: [f32; 3],
    /// Reflectivity as the sensor reported it (LAS intensity).
    pub intensity: u16,
    /// The donut (motor position).
    pub donut: u8,
    /// The beam (row of the range image).
    pub beam: u8,
    /// The column (azimuth step).
    pub column: u16,
}

/// Why a LAS file could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LasError {
    /// The `las` crate refused the header or a point (a coordinate beyond
    /// the range the scale allows, a write that failed).
    #[error("writing LAS: {0}")]
    Las(#[from] las::Error),
    /// A coordinate beyond what the scale's 32-bit integers hold.
    #[error("point {point}: a coordinate beyond ±{limit_m} m, more than LAS holds at {LAS_SCALE_M} m steps")]
    OutOfRange {
        /// The point.
        point: usize,
        /// The largest magnitude that fits, m.
        limit_m: f64,
    },
    /// Writing the file failed.
    #[error("writing LAS: {0}")]
    Io(#[from] io::Error),
}

/// Names, LAS data types (1: unsigned char, 3: unsigned short) and
/// descriptions of the extra bytes, in record order.
const EXTRA: [(&str, u8, &str); 3] = [
    ("donut", 1, "motor position of the scan"),
    ("beam", 1, "laser beam (range image row)"),
    ("column", 3, "azimuth column"),
];

/// The Extra Bytes VLR's payload: one 192-byte descriptor per field
/// (LAS 1.4 R15, table 24): reserved, data type, options, name, unused,
/// no-data/min/max (unused here), scale, offset, description.
fn extra_bytes_descriptors() -> Vec<u8> {
    let mut data = Vec::with_capacity(192 * EXTRA.len());
    for (name, data_type, description) in EXTRA {
        let start = data.len();
        data.extend_from_slice(&[0, 0, data_type, 0]);
        let mut field = [0u8; 32];
        field[..name.len()].copy_from_slice(name.as_bytes());
        data.extend_from_slice(&field);
        data.extend_from_slice(&[0u8; 4]); // unused
        data.extend_from_slice(&[0u8; 8 + 16 + 8 + 16 + 8 + 16]); // no_data, min, max
        data.extend_from_slice(&[0u8; 8 + 16 + 8 + 16]); // scale, offset (options 0: unused)
        let mut text = [0u8; 32];
        text[..description.len()].copy_from_slice(description.as_bytes());
        data.extend_from_slice(&text);
        debug_assert_eq!(data.len() - start, 192);
    }
    data
}

/// Writes `points` as LAS 1.4 (point format 6 and 4 extra bytes).
///
/// The file is made in memory and then written: the `las` writer panics
/// when a write fails as it is dropped, so it only ever writes to a
/// buffer here, and every coordinate is checked against the scale first.
pub fn write_las<W: Write>(mut out: W, points: &[ScanPoint]) -> Result<(), LasError> {
    let limit_m = f64::from(i32::MAX) * LAS_SCALE_M;
    if let Some(point) = points.iter().position(|p| {
        p.xyz
            .iter()
            .any(|c| !c.is_finite() || f64::from(*c).abs() >= limit_m)
    }) {
        return Err(LasError::OutOfRange { point, limit_m });
    }
    let mut builder = las::Builder::from((1, 4));
    builder.point_format = las::point::Format::new(6)?;
    builder.point_format.extra_bytes = 4;
    builder.date = None;
    builder.generating_software = format!("oramg {}", env!("CARGO_PKG_VERSION"));
    builder.system_identifier = "oramg scan".into();
    let step = las::Transform {
        scale: LAS_SCALE_M,
        offset: 0.0,
    };
    builder.transforms = las::Vector {
        x: step,
        y: step,
        z: step,
    };
    builder.vlrs.push(las::Vlr {
        user_id: "LASF_Spec".into(),
        record_id: 4,
        description: "donut, beam, column".into(),
        data: extra_bytes_descriptors(),
    });
    let header = builder.into_header()?;
    let mut writer = las::Writer::new(Cursor::new(Vec::new()), header)?;
    for p in points {
        let [x, y, z] = p.xyz.map(f64::from);
        let column = p.column.to_le_bytes();
        writer.write_point(las::Point {
            x,
            y,
            z,
            intensity: p.intensity,
            return_number: 1,
            number_of_returns: 1,
            gps_time: Some(0.0),
            extra_bytes: vec![p.donut, p.beam, column[0], column[1]],
            ..Default::default()
        })?;
    }
    let bytes = writer.into_inner()?.into_inner();
    out.write_all(&bytes)?;
    out.flush()?;
    Ok(())
}

/// The kept points of a meshed frame, with the reflectivity of every
/// vertex.
pub fn scan_points(run: &crate::pipeline::MeshRun, reflectivity: &[u16]) -> Vec<ScanPoint> {
    let shape = run.plan.header().shape();
    let vertices = run.executor.vertices();
    let mut points: Vec<ScanPoint> = vertices
        .iter()
        .enumerate()
        .map(|(k, &xyz)| ScanPoint {
            xyz,
            intensity: reflectivity.get(k).copied().unwrap_or(0),
            ..ScanPoint::default()
        })
        .collect();
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if let Some(point) = points.get_mut(v as usize) {
            let p = p as u32;
            point.donut = shape.donut_of(p) as u8;
            point.beam = shape.beam_of(p) as u8;
            point.column = shape.column_of(p) as u16;
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptors_are_192_bytes_each_with_their_names() {
        let d = extra_bytes_descriptors();
        assert_eq!(d.len(), 3 * 192);
        assert_eq!(&d[4..9], b"donut");
        assert_eq!(d[2], 1);
        assert_eq!(&d[192 + 4..192 + 8], b"beam");
        assert_eq!(d[2 * 192 + 2], 3);
        assert_eq!(&d[2 * 192 + 4..2 * 192 + 10], b"column");
    }

    #[test]
    fn out_of_range_coordinates_are_errors() {
        let far = ScanPoint {
            xyz: [1e6, 0.0, 0.0],
            ..ScanPoint::default()
        };
        let mut out = Vec::new();
        assert!(matches!(
            write_las(&mut out, &[far]),
            Err(LasError::OutOfRange { point: 0, .. })
        ));
        let nan = ScanPoint {
            xyz: [0.0, f32::NAN, 0.0],
            ..ScanPoint::default()
        };
        assert!(write_las(&mut out, &[ScanPoint::default(), nan]).is_err());
        assert!(out.is_empty());
    }
}
