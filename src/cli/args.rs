//! Argument types and value checks shared by the commands: a bad value is
//! a usage error (exit 2) named by clap, before any work starts.

use clap::ValueEnum;
use oramg::pipeline::{Backend, Engine};
use oramg_core::rig::{MAX_BEAMS, MAX_COLUMNS, MAX_DONUTS, MAX_RANGE_MM, MIN_BEAMS, MIN_COLUMNS};
use oramg_cuda::GpuMemory;

/// Where frames are meshed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendChoice {
    /// The CPU reference.
    Cpu,
    /// The CUDA backend (a build with `--features cuda`).
    Cuda,
    /// CUDA when it is available, else the CPU (saying so on stderr).
    Auto,
}

impl From<BackendChoice> for Backend {
    fn from(b: BackendChoice) -> Self {
        match b {
            BackendChoice::Cpu => Backend::Cpu,
            BackendChoice::Cuda => Backend::Cuda,
            BackendChoice::Auto => Backend::Auto,
        }
    }
}

/// What the simulator scans (`--scene`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum SceneChoice {
    /// The demo gallery: main drift, side drift, pillar, end walls at
    /// ±12 m, wet patches
    #[default]
    Demo,
    /// The demo's main drift running on out of the sensor's reach both
    /// ways (no end wall, side drift, pillar or wet patch)
    OpenDrift,
    /// A straight gallery of flat smooth walls, 4 × 3 m, end walls at
    /// ±12 m
    FlatGallery,
    /// A circular tunnel of 2 m radius, end walls at ±12 m
    Tunnel,
    /// A 10 × 8 × 3 m room with a round pillar 2 m ahead of the sensor
    PillarRoom,
    /// The flat gallery turned 30° about the vertical
    TurnedGallery,
    /// The flat gallery's section along an arc of 20 m radius
    CurvedGallery,
}

impl From<SceneChoice> for oramg::sim::gallery::Scene {
    fn from(s: SceneChoice) -> Self {
        match s {
            SceneChoice::Demo => oramg::sim::gallery::Scene::Demo,
            SceneChoice::OpenDrift => oramg::sim::gallery::Scene::OpenDrift,
            SceneChoice::FlatGallery => oramg::sim::gallery::Scene::FlatGallery,
            SceneChoice::Tunnel => oramg::sim::gallery::Scene::Tunnel,
            SceneChoice::PillarRoom => oramg::sim::gallery::Scene::PillarRoom,
            SceneChoice::TurnedGallery => oramg::sim::gallery::Scene::TurnedGallery,
            SceneChoice::CurvedGallery => oramg::sim::gallery::Scene::CurvedGallery,
        }
    }
}

/// Where a CUDA frame's ranges and mesh live (`--gpu-memory`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GpuMemoryChoice {
    /// Mapped when the GPU is integrated (a Jetson), else device.
    Auto,
    /// Device buffers, copied to and from pinned host memory.
    Device,
    /// Zero-copy: host memory mapped into the GPU, no copies.
    Mapped,
}

impl From<GpuMemoryChoice> for GpuMemory {
    fn from(m: GpuMemoryChoice) -> Self {
        match m {
            GpuMemoryChoice::Auto => GpuMemory::Auto,
            GpuMemoryChoice::Device => GpuMemory::Device,
            GpuMemoryChoice::Mapped => GpuMemory::Mapped,
        }
    }
}

/// The engine of `--backend` and `--gpu-memory`.
pub fn engine(backend: BackendChoice, memory: GpuMemoryChoice) -> Engine {
    Engine {
        backend: backend.into(),
        gpu_memory: memory.into(),
    }
}

/// A power of two in `min..=max`: the grid sizes the core accepts.
fn power_of_two_in(text: &str, min: u32, max: u32) -> Result<u32, String> {
    let n: u32 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number"))?;
    if !(min..=max).contains(&n) || !n.is_power_of_two() {
        return Err(format!("must be a power of two in {min}..={max}"));
    }
    Ok(n)
}

/// `--beams`: a power of two in the core's beam range.
pub fn beams(text: &str) -> Result<u32, String> {
    power_of_two_in(text, MIN_BEAMS as u32, MAX_BEAMS as u32)
}

/// `--columns`: a power of two in the core's column range.
pub fn columns(text: &str) -> Result<u32, String> {
    power_of_two_in(text, MIN_COLUMNS, MAX_COLUMNS)
}

/// `--donuts`: 1 up to the core's most donuts.
pub fn donuts(text: &str) -> Result<u32, String> {
    let n: u32 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number"))?;
    if !(1..=MAX_DONUTS as u32).contains(&n) {
        return Err(format!("must be in 1..={MAX_DONUTS}"));
    }
    Ok(n)
}

/// A range limit in mm: 1 up to the largest range the sensor reports.
pub fn range_mm(text: &str) -> Result<u32, String> {
    let n: u32 = text
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number of mm"))?;
    if !(1..=MAX_RANGE_MM).contains(&n) {
        return Err(format!("must be in 1..={MAX_RANGE_MM} mm"));
    }
    Ok(n)
}

fn number(text: &str) -> Result<f64, String> {
    text.parse()
        .map_err(|_| format!("'{text}' is not a number"))
}

/// Any finite number (angles).
pub fn finite(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if !v.is_finite() {
        return Err("must be a finite number".into());
    }
    Ok(v)
}

/// A finite number above zero (radii).
pub fn positive(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if !(v.is_finite() && v > 0.0) {
        return Err("must be a finite number above 0".into());
    }
    Ok(v)
}

/// A traverse's station spacing: finite, non-zero, within ±250 m
/// (`oramg::traverse::MAX_SPACING_M`: no sensor sees further, and the
/// gallery is traced for its length).
pub fn spacing(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    let most = oramg::traverse::MAX_SPACING_M;
    if !(v.is_finite() && v != 0.0 && v.abs() <= most) {
        return Err(format!(
            "must be a non-zero number of metres within ±{most}"
        ));
    }
    Ok(v)
}

/// A section step along a traverse: 0.01 m to 100 m (finer would cut
/// sections closer than the scan's own point spacing).
pub fn section_step(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if !(v.is_finite() && (0.01..=100.0).contains(&v)) {
        return Err("must be a number of metres from 0.01 to 100".into());
    }
    Ok(v)
}

/// `--noise-mm`: 0 to 1000 mm.
pub fn noise_mm(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if !(v.is_finite() && (0.0..=1000.0).contains(&v)) {
        return Err("must be between 0 and 1000".into());
    }
    Ok(v)
}

/// `--max-range-ratio`: 0 (off) or a factor of at least 1 (the rig keeps
/// it in permille, up to 4000).
pub fn range_ratio(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if !(v == 0.0 || (1.0..=4000.0).contains(&v)) {
        return Err("must be 0 (off) or a factor from 1 to 4000".into());
    }
    Ok(v)
}

/// `--motor-deg a,b,…`: one finite angle per donut, in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorAngles(pub Vec<f64>);

/// Parses a comma-separated list of motor angles.
pub fn motor_angles(text: &str) -> Result<MotorAngles, String> {
    let angles: Option<Vec<f64>> = text
        .split(',')
        .map(|a| a.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match angles {
        Some(a) if !a.is_empty() && a.len() <= MAX_DONUTS => Ok(MotorAngles(a)),
        Some(a) if a.len() > MAX_DONUTS => Err(format!(
            "{} angles, but a rig has at most {MAX_DONUTS} donuts",
            a.len()
        )),
        _ => Err(format!("'{text}' is not a comma-separated list of angles")),
    }
}

/// Elevations of `sphere`: the thesis table or a JSON file.
#[derive(Clone, Debug, PartialEq)]
pub enum Elevations {
    /// The thesis's OS1-16 table (and its 32/64-beam siblings).
    Thesis,
    /// A JSON array of degrees or Ouster metadata.
    File(std::path::PathBuf),
}

/// Parses `thesis` or a path.
pub fn elevations(text: &str) -> Result<Elevations, String> {
    Ok(match text {
        "thesis" => Elevations::Thesis,
        "" => return Err("needs 'thesis' or a file".into()),
        path => Elevations::File(path.into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_sizes_are_powers_of_two_within_the_core_limits() {
        assert_eq!(beams("16"), Ok(16));
        assert!(beams("12").unwrap_err().contains("power of two in 8..=128"));
        assert!(beams("256").is_err());
        assert!(beams("4").is_err());
        assert_eq!(columns("8192"), Ok(8192));
        assert!(columns("16384").is_err());
        assert!(donuts("0").is_err());
        assert_eq!(donuts("64"), Ok(64));
        assert!(donuts("65").is_err());
    }

    #[test]
    fn numbers_are_checked() {
        assert!(positive("-5").is_err());
        assert!(positive("0").is_err());
        assert!(positive("nan").is_err());
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(finite("inf").is_err());
        assert!(range_ratio("0.5").is_err());
        assert_eq!(range_ratio("0"), Ok(0.0));
        assert!(range_mm("0").is_err());
        assert!(range_mm("1048576").is_err());
        assert!(noise_mm("-3").is_err());
    }

    #[test]
    fn motor_angles_are_a_finite_list() {
        assert_eq!(
            motor_angles("0, 30,60.5"),
            Ok(MotorAngles(vec![0.0, 30.0, 60.5]))
        );
        assert!(motor_angles("").is_err());
        assert!(motor_angles("0,,30").is_err());
        assert!(motor_angles("0,inf").is_err());
        let many = vec!["1"; 65].join(",");
        assert!(motor_angles(&many).unwrap_err().contains("at most 64"));
    }
}
