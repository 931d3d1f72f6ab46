//! `--rig FILE` and `--lever-arm-mm` of the commands that build a rig
//! (`mesh`, `demo`, `sphere`): the rig file read once, the lever arm
//! parsed. A command's own flags beat the file.

use std::path::PathBuf;

use anyhow::Context;
use oramg::io::rigfile::RigFile;
use oramg_core::rig::MAX_LEVER_ARM_MM;

/// `--lever-arm-mm X` (along the motor frame's x axis) or `X,Y,Z`: the
/// sensor origin in the motor frame, mm, each within ±1000.
pub fn lever_arm(text: &str) -> Result<[f64; 3], String> {
    let parts: Option<Vec<f64>> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok())
        .collect();
    let v = match parts.as_deref() {
        Some(&[x]) => [x, 0.0, 0.0],
        Some(&[x, y, z]) => [x, y, z],
        _ => return Err(format!("'{text}' is not X or X,Y,Z in mm")),
    };
    if v.iter()
        .any(|c| !(c.is_finite() && c.abs() <= MAX_LEVER_ARM_MM))
    {
        return Err(format!(
            "each component must be a finite number within ±{MAX_LEVER_ARM_MM} mm"
        ));
    }
    Ok(v)
}

/// Reads `--rig FILE` where given; without one, `--lidar-to-sensor` is a
/// rig file with nothing in it (whose `lidar_to_sensor` is on by default),
/// and with one it must agree with the file's `lidar_to_sensor`.
pub fn load_with_transform(
    path: Option<&PathBuf>,
    lidar_to_sensor: bool,
) -> anyhow::Result<Option<RigFile>> {
    let file = load(path)?;
    if !lidar_to_sensor {
        return Ok(file);
    }
    match file {
        Some(f) if !f.lidar_to_sensor => anyhow::bail!(
            "--lidar-to-sensor contradicts the rig file's `lidar_to_sensor = false`: drop one"
        ),
        Some(f) => Ok(Some(f)),
        None => Ok(Some(
            RigFile::parse("", std::path::Path::new("")).context("an empty rig file")?,
        )),
    }
}

/// Reads `--rig FILE` where given.
pub fn load(path: Option<&PathBuf>) -> anyhow::Result<Option<RigFile>> {
    path.map(|p: &PathBuf| {
        RigFile::load(p).with_context(|| format!("reading the rig file {}", p.display()))
    })
    .transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_arms_are_one_or_three_finite_components() {
        assert_eq!(lever_arm("50"), Ok([50.0, 0.0, 0.0]));
        assert_eq!(lever_arm("1, -2,3.5"), Ok([1.0, -2.0, 3.5]));
        for bad in ["", "1,2", "1,2,3,4", "nan", "1001", "x"] {
            assert!(lever_arm(bad).is_err(), "{bad}");
        }
    }
}
