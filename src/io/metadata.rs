//! Ouster sensor metadata (legacy flat JSON and the newer nested JSON) into
//! what the pipeline needs: beam angles, packet format, destaggering,
//! beam-origin offset and UDP port, and from there a [`Rig`].
//!
//! This is the one metadata reader: `mesh --metadata` and
//! `sphere --elevations` both go through [`SensorInfo::from_json`] (the
//! latter through [`BeamTable`], which also takes a bare array of
//! elevations), so one file gives one rig.
//!
//! The JSON is read strictly: [`serde_json`] rejects what RFC 8259 does
//! (`-016.06`, trailing commas, lone surrogates, numbers beyond `f64`),
//! [`strict_json`] also rejects a key given twice in any object, and the
//! typed models ([`LegacyMetadata`], [`NestedMetadata`]) reject a field of
//! the wrong type, a fraction where an integer is meant, or an integer out
//! of its type's range, naming the field.

use oramg_core::packet::{ChannelMap, ColumnWindow, PacketError, PacketFormat, Profile};
use oramg_core::rig::{Mounting, Rig, MAX_COLUMNS, MIN_COLUMNS};
use oramg_core::RigError;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_json::{Map, Number, Value};

/// The public Ouster recordings (in the repository's `tests/data/ouster`,
/// see its `SOURCES.md`) that `oramg verify` and the tests mesh: pcap file, then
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

/// Columns in every lidar packet the packet reader takes
/// ([`oramg_core::packet::COLUMNS_PER_PACKET`]).
pub const COLUMNS_PER_PACKET: u32 = oramg_core::packet::COLUMNS_PER_PACKET as u32;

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
    /// Columns per lidar packet (always [`COLUMNS_PER_PACKET`]: other
    /// values are refused).
    pub columns_per_packet: u32,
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
    pub profile: Profile,
    /// `lidar_to_sensor_transform`, row-major 4×4, mm.
    pub lidar_to_sensor: [f64; 16],
    /// The firmware image (`image_rev`), if given.
    pub firmware_image: Option<String>,
    /// The columns a windowed sensor sends (`column_window`), where they
    /// are not the whole frame.
    pub column_window: Option<ColumnWindow>,
    /// `config_params.azimuth_window`, millidegrees, where given and not
    /// the whole turn (the columns sent are `column_window`'s).
    pub azimuth_window_mdeg: Option<[u32; 2]>,
    /// Whether the packets' CRC is checked: firmware 3 and later fill it
    /// in the profiles whose footer carries one.
    pub check_crc: bool,
    /// The sensor's serial number (`prod_sn`), if given: packets whose
    /// header carries another are another sensor's.
    pub prod_sn: Option<u64>,
    /// The sensor's initialization id (`initialization_id`), if given.
    pub init_id: Option<u32>,
}

/// A serial number as metadata writes it: a string of digits (or, in some
/// tools' output, a number).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum SerialNumber {
    /// `"122239000672"`.
    Text(String),
    /// `122239000672`.
    Number(u64),
}

/// Why metadata could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MetadataError {
    /// The text is not strict JSON (a syntax error, a key given twice, a
    /// lone surrogate, a number beyond `f64`).
    #[error("metadata: not valid JSON{}: {source}", at(.path))]
    Json {
        /// Where in the document, e.g. `beam_intrinsics` (empty at the top).
        path: String,
        /// The parser's error (with line and column).
        #[source]
        source: serde_json::Error,
    },
    /// A field has the wrong type (a string for a number, a fraction for an
    /// integer, an integer out of range, an array of the wrong length).
    #[error("metadata: '{field}': {source}")]
    Type {
        /// The field's path, e.g. `lidar_data_format.pixels_per_column`.
        field: String,
        /// What serde found.
        #[source]
        source: serde_json::Error,
    },
    /// A required field is missing.
    #[error("metadata: '{0}' is missing")]
    Missing(&'static str),
    /// A field has an impossible value.
    #[error("metadata: '{field}': {why}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// What is wrong.
        why: String,
    },
    /// The tables do not make a valid rig.
    #[error("metadata: the beam tables do not make a valid rig: {0}")]
    Rig(#[from] RigError),
}

fn at(path: &str) -> String {
    if path.is_empty() || path == "." {
        String::new()
    } else {
        format!(" at '{path}'")
    }
}

/// The SDK's beam-origin offset for gen1 OS1 units whose metadata lacks it.
pub const DEFAULT_BEAM_ORIGIN_MM: f64 = 12.163;
/// The SDK's `lidar_to_sensor_transform` when the metadata lacks it.
pub const DEFAULT_LIDAR_TO_SENSOR: [f64; 16] = [
    -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 36.18, 0.0, 0.0, 0.0, 1.0,
];
/// The lidar port when the metadata does not name one.
pub const DEFAULT_LIDAR_PORT: u16 = 7502;

/// A JSON value read with duplicate keys refused (serde's derive catches
/// duplicates of the fields a struct names; this catches them everywhere,
/// in the parts a model ignores too).
struct Strict(Value);

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(StrictVisitor).map(Strict)
    }
}

struct StrictVisitor;

impl<'de> Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| E::custom(format!("{v} is not a finite number")))
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(Strict(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut members = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if members.contains_key(&key) {
                return Err(de::Error::custom(format!("duplicate key '{key}'")));
            }
            let Strict(v) = map.next_value()?;
            members.insert(key, v);
        }
        Ok(Value::Object(members))
    }
}

/// Parses strict JSON: RFC 8259 as [`serde_json`] reads it, with no key
/// given twice in any object.
pub fn strict_json(text: &str) -> Result<Value, MetadataError> {
    let mut de = serde_json::Deserializer::from_str(text);
    let json_error = |e: serde_path_to_error::Error<serde_json::Error>| MetadataError::Json {
        path: e.path().to_string(),
        source: e.into_inner(),
    };
    let Strict(value) = serde_path_to_error::deserialize(&mut de).map_err(json_error)?;
    de.end().map_err(|source| MetadataError::Json {
        path: String::new(),
        source,
    })?;
    Ok(value)
}

/// Deserializes a typed model from a strictly parsed value, naming the
/// field a type error is in.
fn typed<T: de::DeserializeOwned>(value: Value) -> Result<T, MetadataError> {
    serde_path_to_error::deserialize(value).map_err(|e| MetadataError::Type {
        field: e.path().to_string(),
        source: e.into_inner(),
    })
}

/// `data_format` (legacy) / `lidar_data_format` (nested): the packet and
/// image layout.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct DataFormat {
    /// Columns per frame (must agree with `lidar_mode`).
    pub columns_per_frame: Option<u32>,
    /// Columns per lidar packet.
    pub columns_per_packet: Option<u32>,
    /// Pixels per column in the packets.
    pub pixels_per_column: Option<u32>,
    /// Destaggering shift of every row, columns.
    pub pixel_shift_by_row: Option<Vec<i32>>,
    /// First and last column sent.
    pub column_window: Option<[u32; 2]>,
    /// Lidar UDP profile name.
    pub udp_profile_lidar: Option<String>,
    /// Frames per second (nested form, newer firmware).
    pub fps: Option<u32>,
}

/// The legacy flat metadata form: everything at the top level but the
/// optional `data_format`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct LegacyMetadata {
    /// Elevation of every beam, degrees.
    pub beam_altitude_angles: Option<Vec<f64>>,
    /// Azimuth offset of every beam, degrees.
    pub beam_azimuth_angles: Option<Vec<f64>>,
    /// `COLUMNSxHZ`, e.g. `1024x10`.
    pub lidar_mode: Option<String>,
    /// Lidar origin to beam origin, mm.
    pub lidar_origin_to_beam_origin_mm: Option<f64>,
    /// Lidar to sensor frame, row-major 4×4, mm.
    pub lidar_to_sensor_transform: Option<[f64; 16]>,
    /// Product line, e.g. `OS-1-64`.
    pub prod_line: Option<String>,
    /// Firmware revision.
    pub build_rev: Option<String>,
    /// Firmware image.
    pub image_rev: Option<String>,
    /// Serial number.
    pub prod_sn: Option<SerialNumber>,
    /// Initialization id (changes each time the sensor starts).
    pub initialization_id: Option<u32>,
    /// Lidar UDP port (newer legacy files).
    pub udp_port_lidar: Option<u16>,
    /// Packet and image layout.
    pub data_format: Option<DataFormat>,
}

/// The nested form's `sensor_info`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct SensorInfoSection {
    /// Product line, e.g. `OS-1-64`.
    pub prod_line: Option<String>,
    /// Firmware revision.
    pub build_rev: Option<String>,
    /// Firmware image.
    pub image_rev: Option<String>,
    /// Serial number.
    pub prod_sn: Option<SerialNumber>,
    /// Initialization id (changes each time the sensor starts).
    pub initialization_id: Option<u32>,
}

/// The nested form's `beam_intrinsics`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct BeamIntrinsics {
    /// Elevation of every beam, degrees.
    pub beam_altitude_angles: Option<Vec<f64>>,
    /// Azimuth offset of every beam, degrees.
    pub beam_azimuth_angles: Option<Vec<f64>>,
    /// Lidar origin to beam origin, mm.
    pub lidar_origin_to_beam_origin_mm: Option<f64>,
    /// Beam to lidar frame, row-major 4×4, mm (newer firmware).
    pub beam_to_lidar_transform: Option<[f64; 16]>,
}

/// The nested form's `lidar_intrinsics`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct LidarIntrinsics {
    /// Lidar to sensor frame, row-major 4×4, mm.
    pub lidar_to_sensor_transform: Option<[f64; 16]>,
}

/// The nested form's `config_params` (the sensor's configuration).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct ConfigParams {
    /// `COLUMNSxHZ`, e.g. `1024x10`.
    pub lidar_mode: Option<String>,
    /// Lidar UDP port.
    pub udp_port_lidar: Option<u16>,
    /// Lidar UDP profile name.
    pub udp_profile_lidar: Option<String>,
    /// Columns per lidar packet.
    pub columns_per_packet: Option<u32>,
    /// Azimuth range sent, millidegrees.
    pub azimuth_window: Option<[u32; 2]>,
}

/// One calibration's state in `calibration_status`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CalibrationState {
    /// Whether it is valid.
    pub valid: Option<bool>,
    /// When it was made.
    pub timestamp: Option<String>,
}

/// The nested form's `calibration_status`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CalibrationStatus {
    /// The reflectivity calibration.
    pub reflectivity: Option<CalibrationState>,
}

/// The nested metadata form (firmware 2.x and later, SDK 0.2+).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct NestedMetadata {
    /// Product and firmware.
    pub sensor_info: Option<SensorInfoSection>,
    /// Beam angles and origin offset.
    pub beam_intrinsics: Option<BeamIntrinsics>,
    /// Lidar frame.
    pub lidar_intrinsics: Option<LidarIntrinsics>,
    /// Packet and image layout.
    pub lidar_data_format: Option<DataFormat>,
    /// The sensor's configuration.
    pub config_params: Option<ConfigParams>,
    /// Calibration state.
    pub calibration_status: Option<CalibrationStatus>,
}

/// A metadata document in one of its two forms.
#[derive(Clone, Debug, PartialEq)]
pub enum Metadata {
    /// The flat form.
    Legacy(Box<LegacyMetadata>),
    /// The nested form.
    Nested(Box<NestedMetadata>),
}

/// The top-level sections that mark the nested form.
const NESTED_SECTIONS: [&str; 5] = [
    "sensor_info",
    "beam_intrinsics",
    "lidar_intrinsics",
    "lidar_data_format",
    "config_params",
];

/// The legacy form's fields that the nested form keeps in its sections.
const LEGACY_FIELDS: [&str; 6] = [
    "beam_altitude_angles",
    "beam_azimuth_angles",
    "lidar_mode",
    "data_format",
    "lidar_origin_to_beam_origin_mm",
    "lidar_to_sensor_transform",
];

impl Metadata {
    /// Parses metadata JSON strictly into its typed model; a document with
    /// any of the nested form's sections is nested, one without is legacy.
    pub fn from_json(text: &str) -> Result<Self, MetadataError> {
        Self::from_value(strict_json(text)?)
    }

    fn from_value(doc: Value) -> Result<Self, MetadataError> {
        let Value::Object(members) = &doc else {
            return Err(MetadataError::Invalid {
                field: "(document)",
                why: "metadata must be a JSON object".into(),
            });
        };
        if NESTED_SECTIONS.iter().any(|s| members.contains_key(*s)) {
            // A legacy field beside the nested sections would be ignored
            // silently (the nested model does not read it): refuse the mix.
            if let Some(field) = LEGACY_FIELDS.iter().find(|f| members.contains_key(**f)) {
                return Err(MetadataError::Invalid {
                    field,
                    why: "a legacy flat field in a nested-form document".into(),
                });
            }
            typed(doc).map(|m| Metadata::Nested(Box::new(m)))
        } else {
            typed(doc).map(|m| Metadata::Legacy(Box::new(m)))
        }
    }

    /// The fields the pipeline uses, wherever the form keeps them.
    fn fields(self) -> Fields {
        match self {
            Metadata::Legacy(m) => {
                let m = *m;
                let f = m.data_format.unwrap_or_default();
                Fields {
                    altitude: m.beam_altitude_angles,
                    azimuth: m.beam_azimuth_angles,
                    lidar_mode: m.lidar_mode,
                    prod_line: m.prod_line,
                    firmware: m.build_rev,
                    firmware_image: m.image_rev,
                    column_window: f.column_window,
                    azimuth_window: None,
                    prod_sn: m.prod_sn,
                    init_id: m.initialization_id,
                    beam_origin_mm: m.lidar_origin_to_beam_origin_mm,
                    lidar_to_sensor: m.lidar_to_sensor_transform,
                    udp_port_lidar: m.udp_port_lidar,
                    profiles: vec![f.udp_profile_lidar],
                    columns_per_packet: vec![f.columns_per_packet],
                    columns_per_frame: f.columns_per_frame,
                    pixels_per_column: f.pixels_per_column,
                    pixel_shift_by_row: f.pixel_shift_by_row,
                }
            }
            Metadata::Nested(m) => {
                let m = *m;
                let beams = m.beam_intrinsics.unwrap_or_default();
                let format = m.lidar_data_format.unwrap_or_default();
                let config = m.config_params.unwrap_or_default();
                let sensor = m.sensor_info.unwrap_or_default();
                Fields {
                    altitude: beams.beam_altitude_angles,
                    azimuth: beams.beam_azimuth_angles,
                    lidar_mode: config.lidar_mode,
                    prod_line: sensor.prod_line,
                    firmware: sensor.build_rev,
                    firmware_image: sensor.image_rev,
                    column_window: format.column_window,
                    azimuth_window: config.azimuth_window,
                    prod_sn: sensor.prod_sn,
                    init_id: sensor.initialization_id,
                    beam_origin_mm: beams.lidar_origin_to_beam_origin_mm,
                    lidar_to_sensor: m.lidar_intrinsics.and_then(|l| l.lidar_to_sensor_transform),
                    udp_port_lidar: config.udp_port_lidar,
                    profiles: vec![format.udp_profile_lidar, config.udp_profile_lidar],
                    columns_per_packet: vec![format.columns_per_packet, config.columns_per_packet],
                    columns_per_frame: format.columns_per_frame,
                    pixels_per_column: format.pixels_per_column,
                    pixel_shift_by_row: format.pixel_shift_by_row,
                }
            }
        }
    }
}

/// The pipeline's fields, gathered from either form; where both a format
/// section and the configuration may say something, every place's value.
struct Fields {
    altitude: Option<Vec<f64>>,
    azimuth: Option<Vec<f64>>,
    lidar_mode: Option<String>,
    prod_line: Option<String>,
    firmware: Option<String>,
    firmware_image: Option<String>,
    column_window: Option<[u32; 2]>,
    azimuth_window: Option<[u32; 2]>,
    prod_sn: Option<SerialNumber>,
    init_id: Option<u32>,
    beam_origin_mm: Option<f64>,
    lidar_to_sensor: Option<[f64; 16]>,
    udp_port_lidar: Option<u16>,
    profiles: Vec<Option<String>>,
    columns_per_packet: Vec<Option<u32>>,
    columns_per_frame: Option<u32>,
    pixels_per_column: Option<u32>,
    pixel_shift_by_row: Option<Vec<i32>>,
}

/// The major version of a firmware name such as `v3.1.0` or
/// `ousteros-image-prod-bootes-v3.2.0-alpha.1+2024`: the number after the
/// first `v` that a digit follows.
fn firmware_major(name: Option<&str>) -> Option<u32> {
    let name = name?;
    name.match_indices('v').find_map(|(at, _)| {
        let digits: String = name[at + 1..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        let rest = &name[at + 1 + digits.len()..];
        (!digits.is_empty() && rest.starts_with('.'))
            .then(|| digits.parse().ok())
            .flatten()
    })
}

fn invalid(field: &'static str, why: impl Into<String>) -> MetadataError {
    MetadataError::Invalid {
        field,
        why: why.into(),
    }
}

/// The one value that every place giving `field` agrees on.
fn agreed<T: PartialEq + Clone + std::fmt::Debug>(
    field: &'static str,
    values: &[Option<T>],
) -> Result<Option<T>, MetadataError> {
    let mut found: Option<&T> = None;
    for v in values.iter().flatten() {
        match found {
            Some(f) if f != v => {
                return Err(invalid(field, format!("{f:?} and {v:?} disagree")));
            }
            _ => found = Some(v),
        }
    }
    Ok(found.cloned())
}

fn check_angles(field: &'static str, angles: &[f64], limit: f64) -> Result<(), MetadataError> {
    match angles.iter().position(|a| !(-limit..=limit).contains(a)) {
        Some(k) => Err(invalid(
            field,
            format!("entry {k} is {}°, not within ±{limit}°", angles[k]),
        )),
        None => Ok(()),
    }
}

impl SensorInfo {
    /// Parses legacy flat or nested metadata JSON (strictly: see the module
    /// documentation).
    pub fn from_json(text: &str) -> Result<Self, MetadataError> {
        Self::from_metadata(Metadata::from_json(text)?)
    }

    /// What a parsed metadata document says about the sensor.
    pub fn from_metadata(metadata: Metadata) -> Result<Self, MetadataError> {
        let f = metadata.fields();
        let altitude = f
            .altitude
            .ok_or(MetadataError::Missing("beam_altitude_angles"))?;
        let azimuth = f
            .azimuth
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
        check_angles("beam_altitude_angles", &altitude, 90.0)?;
        check_angles("beam_azimuth_angles", &azimuth, 360.0)?;
        let mode = f.lidar_mode.ok_or(MetadataError::Missing("lidar_mode"))?;
        let (columns, frequency_hz) = mode
            .split_once('x')
            .and_then(|(c, f)| Some((c.parse::<u32>().ok()?, f.parse::<u32>().ok()?)))
            .ok_or_else(|| invalid("lidar_mode", format!("'{mode}' is not COLUMNSxHZ")))?;
        // Bounded before anything is sized or multiplied by the column
        // count (the frame buffers, the default pixel shifts): a rig has
        // at most MAX_COLUMNS columns, a power of two.
        if !(MIN_COLUMNS..=MAX_COLUMNS).contains(&columns) || !columns.is_power_of_two() {
            return Err(invalid(
                "lidar_mode",
                format!(
                    "'{mode}': {columns} columns is not a power of two in \
                     {MIN_COLUMNS}..={MAX_COLUMNS}"
                ),
            ));
        }
        if frequency_hz == 0 {
            return Err(invalid("lidar_mode", format!("'{mode}': 0 Hz")));
        }
        if let Some(cpf) = f.columns_per_frame {
            if cpf != columns {
                return Err(invalid(
                    "columns_per_frame",
                    format!("{cpf} disagrees with lidar_mode {mode}"),
                ));
            }
        }
        let columns_per_packet =
            agreed("columns_per_packet", &f.columns_per_packet)?.unwrap_or(COLUMNS_PER_PACKET);
        if columns_per_packet != COLUMNS_PER_PACKET {
            return Err(invalid(
                "columns_per_packet",
                format!(
                    "{columns_per_packet} is not supported (the packet reader takes \
                     {COLUMNS_PER_PACKET} columns per packet)"
                ),
            ));
        }
        if columns % columns_per_packet != 0 {
            return Err(invalid(
                "columns_per_packet",
                format!("{columns} columns are not whole packets of {columns_per_packet}"),
            ));
        }
        let pixels = match f.pixels_per_column {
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
            && f.prod_line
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
        let shift_all: Vec<i32> = match f.pixel_shift_by_row {
            Some(s) => {
                if s.len() != altitude.len() && s.len() != pixels {
                    return Err(invalid(
                        "pixel_shift_by_row",
                        format!("{} entries for {} rows", s.len(), altitude.len()),
                    ));
                }
                if let Some(k) = s.iter().position(|x| x.unsigned_abs() > columns) {
                    return Err(invalid(
                        "pixel_shift_by_row",
                        format!("entry {k} ({}) is more than {columns} columns", s[k]),
                    ));
                }
                s
            }
            // The gen1 default: {18, 12, 6, 0} repeating at 1024 columns,
            // proportional to the column count.
            None => (0..altitude.len())
                .map(|r| [3, 2, 1, 0][r % 4] * 6 * columns as i32 / 1024)
                .collect(),
        };
        let pixel_shift_by_row = (0..beams).map(|b| shift_all[offset + stride * b]).collect();
        let beam_origin_offset_mm = f.beam_origin_mm.unwrap_or(DEFAULT_BEAM_ORIGIN_MM);
        if !(0.0..=1000.0).contains(&beam_origin_offset_mm) {
            return Err(invalid(
                "lidar_origin_to_beam_origin_mm",
                format!("{beam_origin_offset_mm} mm is not within 0..=1000"),
            ));
        }
        let udp_port_lidar = match f.udp_port_lidar {
            Some(0) => return Err(invalid("udp_port_lidar", "0 is not a port")),
            Some(p) => p,
            None => DEFAULT_LIDAR_PORT,
        };
        let profile = match agreed("udp_profile_lidar", &f.profiles)?.as_deref() {
            None => Profile::Legacy,
            Some(name) => Profile::from_name(name).ok_or_else(|| {
                invalid(
                    "udp_profile_lidar",
                    format!("profile '{name}' is not supported"),
                )
            })?,
        };
        let column_window = match f.column_window {
            None => None,
            Some([first, last]) if first >= columns || last >= columns => {
                return Err(invalid(
                    "column_window",
                    format!("[{first}, {last}] reaches past {columns} columns"),
                ));
            }
            // The whole frame (or its wrapped equivalent) is no window.
            Some([first, last]) if last + 1 == first || (first == 0 && last + 1 == columns) => None,
            Some([first, last]) => Some(ColumnWindow {
                first: first as u16,
                last: last as u16,
            }),
        };
        let check_crc = firmware_major(f.firmware_image.as_deref())
            .or_else(|| firmware_major(f.firmware.as_deref()))
            .is_some_and(|major| major >= 3);
        // The SDK's default for gen1 OS1 units: x and y flipped, lidar
        // origin 36.18 mm above the sensor origin.
        let lidar_to_sensor = f.lidar_to_sensor.unwrap_or(DEFAULT_LIDAR_TO_SENSOR);
        let prod_sn = match f.prod_sn {
            None => None,
            Some(SerialNumber::Number(n)) => Some(n),
            // An empty or non-numeric serial says nothing to match packets
            // against (packet headers carry a number).
            Some(SerialNumber::Text(t)) => t.trim().parse::<u64>().ok(),
        };
        Ok(SensorInfo {
            prod_sn,
            init_id: f.init_id,
            prod_line: f.prod_line,
            firmware: f.firmware,
            elevation_deg: pick(&altitude),
            azimuth_deg: pick(&azimuth),
            columns,
            frequency_hz,
            columns_per_packet,
            pixels_per_column: pixels,
            channel_offset: offset,
            channel_stride: stride,
            pixel_shift_by_row,
            beam_origin_offset_mm,
            udp_port_lidar,
            profile,
            lidar_to_sensor,
            firmware_image: f.firmware_image,
            column_window,
            // The whole turn is no window (so both forms of one sensor agree).
            azimuth_window_mdeg: f.azimuth_window.filter(|&w| w != [0, 360_000]),
            check_crc,
        })
    }

    /// Beams used.
    pub fn beams(&self) -> u32 {
        self.elevation_deg.len() as u32
    }

    /// The packet format of this sensor's lidar packets (CRC checked where
    /// [`SensorInfo::check_crc`]).
    pub fn packet_format(&self) -> Result<PacketFormat, PacketError> {
        Ok(PacketFormat::new(
            self.profile,
            self.pixels_per_column,
            self.columns_per_packet as usize,
            ChannelMap {
                beams: self.beams(),
                offset: self.channel_offset,
                stride: self.channel_stride,
            },
        )?
        .with_crc_check(self.check_crc))
    }

    /// The rig of this sensor on a motor at `motor_deg` (one angle per
    /// donut), mounted as in the thesis; not yet validated
    /// ([`Rig::validate`] it once, after any edits).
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
        Ok(rig)
    }
}

/// A beam table for `sphere --elevations`: a bare array of elevations, or
/// sensor metadata (through the same reader as `mesh --metadata`).
#[derive(Clone, Debug, PartialEq)]
pub enum BeamTable {
    /// Elevations only, degrees (azimuth offsets 0, no destaggering, no
    /// beam-origin offset).
    Elevations(Vec<f64>),
    /// A sensor's metadata.
    Sensor(Box<SensorInfo>),
}

impl BeamTable {
    /// Reads a bare JSON array of elevations, or metadata in either form.
    pub fn from_json(text: &str) -> Result<Self, MetadataError> {
        let doc = strict_json(text)?;
        if doc.is_array() {
            let elevations: Vec<f64> = typed(doc)?;
            check_angles("elevations", &elevations, 90.0)?;
            return Ok(BeamTable::Elevations(elevations));
        }
        let info = SensorInfo::from_metadata(Metadata::from_value(doc)?)?;
        Ok(BeamTable::Sensor(Box::new(info)))
    }

    /// Beams in the table.
    pub fn beams(&self) -> usize {
        match self {
            BeamTable::Elevations(e) => e.len(),
            BeamTable::Sensor(s) => s.elevation_deg.len(),
        }
    }

    /// The rig of these beams (thesis mounting) on `columns` columns and
    /// the given motor angles; a sensor's rig is exactly
    /// [`SensorInfo::rig`], so `columns` must be the sensor's. Not yet
    /// validated: [`Rig::validate`] it once before use.
    pub fn rig(&self, columns: u32, motor_deg: &[f64]) -> Result<Rig, MetadataError> {
        match self {
            BeamTable::Elevations(e) => {
                let zeros = vec![0.0; e.len()];
                Ok(Rig::new(e.len() as u32, columns, e, &zeros, motor_deg)?)
            }
            BeamTable::Sensor(s) if s.columns != columns => Err(invalid(
                "lidar_mode",
                format!(
                    "the sensor has {} columns, not the {columns} asked for",
                    s.columns
                ),
            )),
            BeamTable::Sensor(s) => Ok(s.rig(motor_deg)?),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Legacy metadata of a 16-beam sensor, the first elevation given.
    fn minimal_with(first_elevation: f64) -> String {
        let mut elevations: Vec<f64> = (0..16).map(|b| 15.0 - 2.0 * f64::from(b)).collect();
        elevations[0] = first_elevation;
        format!(
            r#"{{"beam_altitude_angles": {elevations:?}, "beam_azimuth_angles": {:?}, "lidar_mode": "1024x10", "prod_line": "OS-1-16"}}"#,
            [1.5; 16]
        )
    }

    fn minimal() -> String {
        minimal_with(15.0)
    }

    #[test]
    fn reads_a_minimal_legacy_file() {
        let i = SensorInfo::from_json(&minimal()).unwrap();
        assert_eq!(i.elevation_deg[..2], [15.0, 13.0]);
        assert_eq!(i.columns, 1024);
        assert_eq!(i.columns_per_packet, 16);
        assert_eq!(i.pixels_per_column, 16);
        assert_eq!(i.prod_line.as_deref(), Some("OS-1-16"));
        // The gen1 default destaggering.
        assert_eq!(i.pixel_shift_by_row[..4], [18, 12, 6, 0]);
    }

    #[test]
    fn rejects_what_json_does_not_allow() {
        for bad in [
            r#"{"beam_altitude_angles": [-016.06]}"#,
            r#"{"beam_altitude_angles": [1,]}"#,
            r#"{"beam_altitude_angles": [1e999]}"#,
            r#"{"beam_altitude_angles": [NaN]}"#,
            r#"{"prod_line": "\ud800"}"#,
            r#"{"a": 1} x"#,
            "{'a': 1}",
        ] {
            let e = SensorInfo::from_json(bad).unwrap_err();
            assert!(matches!(e, MetadataError::Json { .. }), "{bad}: {e}");
        }
    }

    #[test]
    fn duplicate_keys_are_errors_everywhere() {
        // A field the model reads, one it ignores, and one in a section.
        for (text, key) in [
            (
                r#"{"lidar_mode": "1024x10", "lidar_mode": "2048x10"}"#,
                "lidar_mode",
            ),
            (r#"{"hostname": "a", "hostname": "b"}"#, "hostname"),
            (
                r#"{"config_params": {"udp_dest": "x", "udp_dest": "y"}}"#,
                "udp_dest",
            ),
            (r#"[{"a": 1, "a": 1}]"#, "a"),
        ] {
            let e = strict_json(text).unwrap_err();
            assert!(
                e.to_string().contains(&format!("duplicate key '{key}'")),
                "{text}: {e}"
            );
        }
        let e =
            strict_json(r#"{"config_params": {"udp_dest": "x", "udp_dest": "y"}}"#).unwrap_err();
        assert!(e.to_string().contains("at 'config_params'"), "{e}");
    }

    #[test]
    fn surrogate_pairs_decode() {
        let text = minimal().replace("OS-1-16", r"OS-\ud83d\ude00-16");
        let i = SensorInfo::from_json(&text).unwrap();
        assert_eq!(i.prod_line.as_deref(), Some("OS-\u{1F600}-16"));
    }

    #[test]
    fn integers_and_ranges_are_checked_naming_the_field() {
        let with = |extra: &str| minimal().replacen('{', &format!("{{{extra}, "), 1);
        let shifts = |last: i32| {
            let mut s = [0; 16];
            s[15] = last;
            format!(r#""data_format": {{"pixel_shift_by_row": {s:?}}}"#)
        };
        for (extra, field) in [
            (
                r#""data_format": {"pixels_per_column": 16.5}"#,
                "data_format.pixels_per_column",
            ),
            (
                shifts(0).replacen(", 0]", ", 2.5]", 1).as_str(),
                "data_format.pixel_shift_by_row[15]",
            ),
            (r#""udp_port_lidar": 70000"#, "udp_port_lidar"),
            (r#""udp_port_lidar": -1"#, "udp_port_lidar"),
            (
                r#""data_format": {"columns_per_packet": "16"}"#,
                "data_format.columns_per_packet",
            ),
            (
                r#""lidar_to_sensor_transform": [1, 2, 3]"#,
                "lidar_to_sensor_transform",
            ),
        ] {
            let e = SensorInfo::from_json(&with(extra)).unwrap_err();
            match &e {
                MetadataError::Type { field: f, .. } => assert_eq!(f, field, "{extra}"),
                other => panic!("{extra}: {other}"),
            }
        }
        for (extra, field) in [
            (r#""udp_port_lidar": 0"#, "udp_port_lidar"),
            (
                r#""lidar_origin_to_beam_origin_mm": -3"#,
                "lidar_origin_to_beam_origin_mm",
            ),
            (
                r#""data_format": {"columns_per_packet": 8}"#,
                "columns_per_packet",
            ),
            (shifts(5000).as_str(), "pixel_shift_by_row"),
        ] {
            let e = SensorInfo::from_json(&with(extra)).unwrap_err();
            match &e {
                MetadataError::Invalid { field: f, .. } => assert_eq!(*f, field, "{extra}"),
                other => panic!("{extra}: {other}"),
            }
        }
        let e = SensorInfo::from_json(&minimal_with(-95.0)).unwrap_err();
        assert!(e.to_string().contains("entry 0 is -95°"), "{e}");
        // In range again, the same text parses.
        assert!(SensorInfo::from_json(&with(&shifts(1023))).is_ok());
    }

    #[test]
    fn forms_do_not_mix() {
        let nested = r#"{"lidar_mode": "1024x10", "config_params": {"lidar_mode": "1024x10"}}"#;
        assert!(matches!(
            Metadata::from_json(nested),
            Err(MetadataError::Invalid {
                field: "lidar_mode",
                ..
            })
        ));
        let only_nested = r#"{"client_version": "x", "config_params": {"lidar_mode": "1024x10"}}"#;
        assert!(matches!(
            Metadata::from_json(only_nested),
            Ok(Metadata::Nested(_))
        ));
        assert!(matches!(
            Metadata::from_json(&minimal()),
            Ok(Metadata::Legacy(_))
        ));
        assert!(matches!(
            Metadata::from_json("[1, 2]"),
            Err(MetadataError::Invalid { .. })
        ));
    }

    #[test]
    fn nested_columns_per_packet_must_agree() {
        let nested = r#"{"beam_intrinsics": {"beam_altitude_angles": [1, 0], "beam_azimuth_angles": [0, 0]},
            "config_params": {"lidar_mode": "1024x10", "columns_per_packet": 16},
            "lidar_data_format": {"columns_per_packet": 32, "pixels_per_column": 16}}"#;
        let e = SensorInfo::from_json(nested).unwrap_err();
        assert!(e.to_string().contains("32 and 16 disagree"), "{e}");
        let i = SensorInfo::from_json(&nested.replace("32", "16")).unwrap();
        assert_eq!(i.columns_per_packet, 16);
    }

    #[test]
    fn beam_tables_of_both_kinds() {
        let t = BeamTable::from_json("[1, 0, -1]").unwrap();
        assert_eq!(t, BeamTable::Elevations(vec![1.0, 0.0, -1.0]));
        assert!(matches!(
            BeamTable::from_json("[1, \"x\"]"),
            Err(MetadataError::Type { .. })
        ));
        assert!(matches!(
            BeamTable::from_json("[1, 100]"),
            Err(MetadataError::Invalid { .. })
        ));
        // An object is metadata, read in full: a partial one is refused.
        assert!(matches!(
            BeamTable::from_json(r#"{"beam_altitude_angles": [2, 1]}"#),
            Err(MetadataError::Missing("beam_azimuth_angles"))
        ));
        let t = BeamTable::from_json(&minimal()).unwrap();
        assert_eq!(t.beams(), 16);
        let info = SensorInfo::from_json(&minimal()).unwrap();
        assert_eq!(
            t.rig(1024, &[0.0, 30.0]).unwrap(),
            info.rig(&[0.0, 30.0]).unwrap()
        );
        let e = t.rig(2048, &[0.0]).unwrap_err();
        assert!(e.to_string().contains("1024 columns"), "{e}");
    }
}
