//! Beam-angle tables from JSON files: a bare array of elevations, or an
//! object with Ouster's `beam_altitude_angles` (and optionally
//! `beam_azimuth_angles`), at the top level or under `beam_intrinsics`.

use crate::json::{self, Value};

/// Beam angles read from a file, degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamAngles {
    /// Elevation of every beam.
    pub elevation_deg: Vec<f64>,
    /// Azimuth offset of every beam, if the file has them.
    pub azimuth_offset_deg: Option<Vec<f64>>,
}

impl BeamAngles {
    /// A rig with these beams (thesis mounting) on `columns` columns and the
    /// given motor angles; without azimuth offsets in the file they are 0,
    /// with them the destaggering shift is derived from them. Not yet
    /// validated: [`oramg_core::Rig::validate`] it once before use.
    pub fn rig(
        &self,
        columns: u32,
        motor_deg: &[f64],
    ) -> Result<oramg_core::Rig, oramg_core::RigError> {
        let beams = self.elevation_deg.len();
        let zeros = vec![0.0; beams];
        let azimuths = self.azimuth_offset_deg.as_deref().unwrap_or(&zeros);
        let mut rig = oramg_core::Rig::new(
            beams as u32,
            columns,
            &self.elevation_deg,
            azimuths,
            motor_deg,
        )?;
        rig.derive_column_shift_from_azimuths();
        Ok(rig)
    }
}

fn numbers(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    v.as_f64_vec()
        .ok_or_else(|| format!("'{what}' must be an array of numbers"))
}

/// Reads beam angles from JSON text.
pub fn beam_angles_from_json(text: &str) -> Result<BeamAngles, String> {
    let doc = json::parse(text).map_err(|e| e.to_string())?;
    if doc.as_array().is_some() {
        return Ok(BeamAngles {
            elevation_deg: numbers(&doc, "elevations")?,
            azimuth_offset_deg: None,
        });
    }
    let holder = if doc.get("beam_altitude_angles").is_some() {
        &doc
    } else if let Some(inner) = doc.get("beam_intrinsics") {
        inner
    } else {
        return Err(
            "expected an array of elevations or an object with 'beam_altitude_angles'".into(),
        );
    };
    let elevation_deg = numbers(
        holder
            .get("beam_altitude_angles")
            .ok_or("'beam_intrinsics' lacks 'beam_altitude_angles'")?,
        "beam_altitude_angles",
    )?;
    let azimuth_offset_deg = holder
        .get("beam_azimuth_angles")
        .map(|v| numbers(v, "beam_azimuth_angles"))
        .transpose()?;
    if let Some(az) = &azimuth_offset_deg {
        if az.len() != elevation_deg.len() {
            return Err(format!(
                "{} altitude angles but {} azimuth angles",
                elevation_deg.len(),
                az.len()
            ));
        }
    }
    Ok(BeamAngles {
        elevation_deg,
        azimuth_offset_deg,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_all_forms() {
        let a = beam_angles_from_json("[1, 0, -1]").unwrap();
        assert_eq!(a.elevation_deg, vec![1.0, 0.0, -1.0]);
        assert_eq!(a.azimuth_offset_deg, None);
        let b = beam_angles_from_json(
            r#"{"beam_altitude_angles": [2, 1], "beam_azimuth_angles": [0.5, -0.5]}"#,
        )
        .unwrap();
        assert_eq!(b.azimuth_offset_deg, Some(vec![0.5, -0.5]));
        let c =
            beam_angles_from_json(r#"{"beam_intrinsics": {"beam_altitude_angles": [3]}}"#).unwrap();
        assert_eq!(c.elevation_deg, vec![3.0]);
    }

    #[test]
    fn explains_bad_files() {
        assert!(beam_angles_from_json("{}")
            .unwrap_err()
            .contains("beam_altitude_angles"));
        assert!(beam_angles_from_json("[1, \"x\"]")
            .unwrap_err()
            .contains("array of numbers"));
        assert!(beam_angles_from_json(
            r#"{"beam_altitude_angles": [2, 1], "beam_azimuth_angles": [0]}"#
        )
        .unwrap_err()
        .contains("2 altitude angles but 1 azimuth"));
        assert!(beam_angles_from_json("[1,")
            .unwrap_err()
            .contains("JSON error"));
    }
}
