//! Ouster sensor metadata (legacy flat JSON and the newer nested JSON) into
//! what the pipeline needs: beam angles, packet format, destaggering,
//! beam-origin offset and UDP port, and from there a [`Rig`].

use std::fmt;

use oramg_core::rig::{Mounting, Rig};
use oramg_core::RigError;

use crate::json::{self, Value};

/// The shared Ouster recordings (in `../shared/data/ouster`, see its
/// `SOURCES.md`) that `oramg verify` and the tests mesh: pcap file, then
/// its metadata file.
pub const SHARED_RECORDINGS: [(&str, &str); 3] = [
    (
        "OS-1-64_1024x10_fw20.pcap",
        "OS-1-64_sensor_config_reduced.json",
    ),
    (
        "OS-1-32-G_v2.1.1_1024x10.pcap",
        "OS-1-32-G_v2.1.1_1024x10.json",
    ),
    (
        "OS-2-32-U0_v2.0.0_1024x10.pcap",
        "OS-2-32-U0_v2.0.0_1024x10.json",
    ),
];

/// The lidar UDP profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UdpProfile {
    /// Legacy packets (no header; 16 columns of 16-byte headers).
    Legacy,
    /// `RNG19_RFL8_SIG16_NIR16` (packet header and footer).
    Rng19Rfl8Sig16Nir16,
}

/// What the metadata says about the sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorInfo {
    /// Product line (e.g. `OS-1-64`), if given.
    pub prod_line: Option<String>,
    /// Firmware (`build_rev`), if given.
    pub firmware: Option<String>,
    /// Elevation of every used beam, degrees.
    pub elevation_deg: Vec<f64>,
    /// Azimuth offset of every used beam, degrees.
    pub azimuth_deg: Vec<f64>,
    /// Columns per frame.
    pub columns: u32,
    /// Frames per second.
    pub frequency_hz: u32,
    /// Pixels per column in the packets.
    pub pixels_per_column: usize,
    /// Beam `b` is packet pixel `channel_offset + channel_stride · b`.
    pub channel_offset: usize,
    /// See [`SensorInfo::channel_offset`].
    pub channel_stride: usize,
    /// Destaggering shift of every used beam, columns.
    pub pixel_shift_by_row: Vec<i32>,
    /// Lidar origin to beam origin, mm.
    pub beam_origin_offset_mm: f64,
    /// Lidar UDP port.
    pub udp_port_lidar: u16,
    /// Lidar UDP profile.
    pub profile: UdpProfile,
    /// `lidar_to_sensor_transform`, row-major 4×4, mm.
    pub lidar_to_sensor: [f64; 16],
}

/// Why metadata could not be used.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MetadataError {
    /// The text is not JSON.
    Json(json::JsonError),
    /// A required field is missing.
    Missing(&'static str),
    /// A field has the wrong type or an impossible value.
    Invalid {
        /// The field.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
}

impl fmt::Display for MetadataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MetadataError::Json(e) => write!(f, "metadata: {e}"),
            MetadataError::Missing(field) => write!(f, "metadata: '{field}' is missing"),
            MetadataError::Invalid { field, why } => write!(f, "metadata: '{field}': {why}"),
        }
    }
}

impl std::error::Error for MetadataError {}

/// The SDK's beam-origin offset for gen1 OS1 units whose metadata lacks it.
pub const DEFAULT_BEAM_ORIGIN_MM: f64 = 12.163;
/// The SDK's `lidar_to_sensor_transform` when the metadata lacks it.
pub const DEFAULT_LIDAR_TO_SENSOR: [f64; 16] = [
    -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 36.18, 0.0, 0.0, 0.0, 1.0,
];
/// The lidar port when the metadata does not name one.
pub const DEFAULT_LIDAR_PORT: u16 = 7502;

fn invalid(field: &'static str, why: impl Into<String>) -> MetadataError {
    MetadataError::Invalid {
        field,
        why: why.into(),
    }
}

fn numbers(v: Option<&Value>, field: &'static str) -> Result<Option<Vec<f64>>, MetadataError> {
    match v {
        None => Ok(None),
        Some(v) => v
            .as_f64_vec()
            .map(Some)
            .ok_or_else(|| invalid(field, "expected an array of numbers")),
    }
}

fn string(v: Option<&Value>) -> Option<String> {
    match v {
        Some(Value::String(s)) => Some(s.clone()),
        _ => None,
    }
}

/// Looks `key` up in the first of `objects` that has it.
fn find<'a>(objects: &[Option<&'a Value>], key: &str) -> Option<&'a Value> {
    objects.iter().flatten().find_map(|o| o.get(key))
}

impl SensorInfo {
    /// Parses legacy flat or nested metadata JSON.
    pub fn from_json(text: &str) -> Result<Self, MetadataError> {
        let doc = json::parse(text).map_err(MetadataError::Json)?;
        if doc.get("beam_altitude_angles").is_none() && doc.get("beam_intrinsics").is_none() {
            return Err(MetadataError::Missing("beam_altitude_angles"));
        }
        // Nested sections first, the flat top level as fallback.
        let sections = [
            doc.get("beam_intrinsics"),
            doc.get("lidar_data_format"),
            doc.get("config_params"),
            doc.get("sensor_info"),
            doc.get("lidar_intrinsics"),
            doc.get("data_format"),
            Some(&doc),
        ];
        let altitude = numbers(
            find(&sections, "beam_altitude_angles"),
            "beam_altitude_angles",
        )?
        .ok_or(MetadataError::Missing("beam_altitude_angles"))?;
        let azimuth = numbers(
            find(&sections, "beam_azimuth_angles"),
            "beam_azimuth_angles",
        )?
        .ok_or(MetadataError::Missing("beam_azimuth_angles"))?;
        if altitude.len() != azimuth.len() {
            return Err(invalid(
                "beam_azimuth_angles",
                format!(
                    "{} entries but {} altitude angles",
                    azimuth.len(),
                    altitude.len()
                ),
            ));
        }
        let mode =
            string(find(&sections, "lidar_mode")).ok_or(MetadataError::Missing("lidar_mode"))?;
        let (columns, frequency_hz) = mode
            .split_once('x')
            .and_then(|(c, f)| Some((c.parse::<u32>().ok()?, f.parse::<u32>().ok()?)))
            .ok_or_else(|| invalid("lidar_mode", format!("'{mode}' is not COLUMNSxHZ")))?;
        if let Some(cpf) = find(&sections, "columns_per_frame").and_then(Value::as_f64) {
            if cpf as u32 != columns {
                return Err(invalid(
                    "columns_per_frame",
                    format!("{cpf} disagrees with lidar_mode {mode}"),
                ));
            }
        }
        let prod_line = string(find(&sections, "prod_line"));
        let firmware = string(find(&sections, "build_rev"));
        let pixels = match find(&sections, "pixels_per_column").and_then(Value::as_f64) {
            Some(p) => p as usize,
            None => altitude.len(),
        };
        if !matches!(pixels, 16 | 32 | 64 | 128) {
            return Err(invalid(
                "pixels_per_column",
                format!("{pixels} is not 16, 32, 64 or 128"),
            ));
        }
        // Old OS1-16 firmware (1.12, 1.13) sends 64-channel packets and lists
        // 64 angles; the 16 used channels are every 4th, from channel 3 (the
        // nonzero entries of the unit's fw 1.13 table, equal to its 1.14
        // 16-beam table).
        let sixteen_in_64 = altitude.len() == 64
            && prod_line
                .as_deref()
                .is_some_and(|p| p.ends_with("-16") || p.contains("-16-"));
        let (offset, stride, beams) = if sixteen_in_64 {
            (3, 4, 16)
        } else {
            (0, 1, altitude.len())
        };
        if offset + stride * (beams.max(1) - 1) >= pixels {
            return Err(invalid(
                "pixels_per_column",
                format!("{pixels} pixels cannot hold {beams} beams"),
            ));
        }
        let pick = |v: &[f64]| -> Vec<f64> { (0..beams).map(|b| v[offset + stride * b]).collect() };
        let shift_all: Vec<i32> =
            match numbers(find(&sections, "pixel_shift_by_row"), "pixel_shift_by_row")? {
                Some(s) => {
                    if s.len() != altitude.len() && s.len() != pixels {
                        return Err(invalid(
                            "pixel_shift_by_row",
                            format!("{} entries for {} rows", s.len(), altitude.len()),
                        ));
                    }
                    s.iter().map(|&x| x as i32).collect()
                }
                // The gen1 default: {18, 12, 6, 0} repeating at 1024 columns,
                // proportional to the column count.
                None => (0..altitude.len())
                    .map(|r| [3, 2, 1, 0][r % 4] * 6 * columns as i32 / 1024)
                    .collect(),
            };
        let pixel_shift_by_row = (0..beams).map(|b| shift_all[offset + stride * b]).collect();
        let beam_origin_offset_mm = find(&sections, "lidar_origin_to_beam_origin_mm")
            .and_then(Value::as_f64)
            .unwrap_or(DEFAULT_BEAM_ORIGIN_MM);
        let udp_port_lidar = match find(&sections, "udp_port_lidar").and_then(Value::as_f64) {
            Some(p) if (1.0..=65535.0).contains(&p) => p as u16,
            Some(p) => return Err(invalid("udp_port_lidar", format!("{p} is not a port"))),
            None => DEFAULT_LIDAR_PORT,
        };
        let profile = match string(find(&sections, "udp_profile_lidar")).as_deref() {
            None | Some("LEGACY") => UdpProfile::Legacy,
            Some("RNG19_RFL8_SIG16_NIR16") => UdpProfile::Rng19Rfl8Sig16Nir16,
            Some(other) => {
                return Err(invalid(
                    "udp_profile_lidar",
                    format!("profile '{other}' is not supported"),
                ))
            }
        };
        let mut lidar_to_sensor = [0.0; 16];
        match numbers(
            find(&sections, "lidar_to_sensor_transform"),
            "lidar_to_sensor_transform",
        )? {
            Some(m) if m.len() == 16 => lidar_to_sensor.copy_from_slice(&m),
            Some(m) => {
                return Err(invalid(
                    "lidar_to_sensor_transform",
                    format!("{} numbers, not 16", m.len()),
                ))
            }
            // The SDK's default for gen1 OS1 units: x and y flipped, lidar
            // origin 36.18 mm above the sensor origin.
            None => lidar_to_sensor = DEFAULT_LIDAR_TO_SENSOR,
        }
        Ok(SensorInfo {
            prod_line,
            firmware,
            elevation_deg: pick(&altitude),
            azimuth_deg: pick(&azimuth),
            columns,
            frequency_hz,
            pixels_per_column: pixels,
            channel_offset: offset,
            channel_stride: stride,
            pixel_shift_by_row,
            beam_origin_offset_mm,
            udp_port_lidar,
            profile,
            lidar_to_sensor,
        })
    }

    /// Beams used.
    pub fn beams(&self) -> u32 {
        self.elevation_deg.len() as u32
    }

    /// The rig of this sensor on a motor at `motor_deg` (one angle per
    /// donut), mounted as in the thesis.
    pub fn rig(&self, motor_deg: &[f64]) -> Result<Rig, RigError> {
        self.rig_mounted(motor_deg, Mounting::THESIS)
    }

    /// [`SensorInfo::rig`] with another mounting.
    pub fn rig_mounted(&self, motor_deg: &[f64], mounting: Mounting) -> Result<Rig, RigError> {
        let mut rig = Rig::new(
            self.beams(),
            self.columns,
            &self.elevation_deg,
            &self.azimuth_deg,
            motor_deg,
        )?;
        rig.column_shift.clear();
        for &s in &self.pixel_shift_by_row {
            let _ = rig.column_shift.push(s);
        }
        rig.mounting = mounting;
        rig.beam_origin_offset_mm = self.beam_origin_offset_mm;
        rig.validate()?;
        Ok(rig)
    }
}
