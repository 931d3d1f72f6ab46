//! Reading a C rig description (`oramg_rig`) into the core's [`ValidRig`]
//! and the plan's [`PacketFormat`], with failures that name the C field, the
//! table index, the value and the rule.

use oramg_core::error::{AngleTable, RigError};
use oramg_core::packet::{ChannelMap, PacketError, PacketFormat, Profile, COLUMNS_PER_PACKET};
use oramg_core::rig::{
    Mounting, Rig, ValidRig, MAX_BEAMS, MAX_COLUMNS, MAX_DONUTS, MAX_LEVER_ARM_MM, MAX_MOTOR_DEG,
    MAX_RANGE_MM, MIN_BEAMS, MIN_COLUMNS, MIN_RANGE_MM,
};

use crate::bindings::*;
use crate::error::{fail, Fail};
use crate::non_null;

/// The values a rig error is about, to quote them, and the prefix of the
/// field names (`"rig."` for an `oramg_rig`, empty for the arguments of
/// `oramg_thesis_rig`).
pub(crate) struct RigFields<'a> {
    pub(crate) prefix: &'static str,
    pub(crate) elevation: &'a [f64],
    pub(crate) azimuth: &'a [f64],
    pub(crate) motor: &'a [f64],
    pub(crate) beam_origin_offset_mm: f64,
    pub(crate) max_seam_edge_deg: f64,
    /// The mount's lever arm (for the messages).
    pub(crate) lever_arm_mm: [f64; 3],
}

fn table_name(t: AngleTable) -> &'static str {
    match t {
        AngleTable::Elevation => "elevation_deg",
        AngleTable::AzimuthOffset => "azimuth_offset_deg",
        AngleTable::ColumnShift => "column_shift",
        AngleTable::Motor => "motor_deg",
        _ => "table",
    }
}

/// Entry `i` of a table, displayed ("?" if the index is past it); no
/// allocation.
struct Entry<'a>(&'a [f64], usize);

impl std::fmt::Display for Entry<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.get(self.1) {
            Some(v) => v.fmt(f),
            None => f.write_str("?"),
        }
    }
}

fn entry(values: &[f64], i: usize) -> Entry<'_> {
    Entry(values, i)
}

/// `ORAMG_E_INVALID_RIG` for `e`, naming the field, the index and the value.
pub(crate) fn rig_fail(e: RigError, f: &RigFields<'_>) -> Fail {
    let p = f.prefix;
    let s = ORAMG_E_INVALID_RIG;
    match e {
        RigError::BeamsNotPowerOfTwo { beams } => {
            fail!(s, "{p}beams: {beams} is not a power of two")
        }
        RigError::BeamsOutOfRange { beams } => {
            fail!(s, "{p}beams: {beams} is outside {MIN_BEAMS}..={MAX_BEAMS}")
        }
        RigError::ColumnsNotPowerOfTwo { columns } => {
            fail!(s, "{p}columns: {columns} is not a power of two")
        }
        RigError::ColumnsOutOfRange { columns } => {
            fail!(
                s,
                "{p}columns: {columns} is outside {MIN_COLUMNS}..={MAX_COLUMNS}"
            )
        }
        RigError::DonutsOutOfRange { donuts } => {
            fail!(s, "{p}donuts: {donuts} is outside 1..={MAX_DONUTS}")
        }
        RigError::WrongCount {
            table,
            expected,
            got,
        } => fail!(
            s,
            "{p}{}: {got} entries, {expected} needed",
            table_name(table)
        ),
        RigError::NonFiniteAngle { table, index } => {
            let values = match table {
                AngleTable::Elevation => f.elevation,
                AngleTable::AzimuthOffset => f.azimuth,
                _ => f.motor,
            };
            fail!(
                s,
                "{p}{}[{index}]: {} is not a finite number",
                table_name(table),
                entry(values, index)
            )
        }
        RigError::MotorAngleOutOfRange { index } => fail!(
            s,
            "{p}motor_deg[{index}]: {} is outside ±{MAX_MOTOR_DEG} degrees",
            entry(f.motor, index)
        ),
        RigError::ElevationOutOfRange { index } => fail!(
            s,
            "{p}elevation_deg[{index}]: {} is not strictly inside (-90, 90)",
            entry(f.elevation, index)
        ),
        RigError::ElevationNotMonotonic { index } => fail!(
            s,
            "{p}elevation_deg[{index}]: {} breaks the strict order of {p}elevation_deg[{}] = {} \
             (elevations must all decrease or all increase)",
            entry(f.elevation, index),
            index.saturating_sub(1),
            entry(f.elevation, index.saturating_sub(1))
        ),
        RigError::AzimuthOffsetOutOfRange { index } => fail!(
            s,
            "{p}azimuth_offset_deg[{index}]: {} is outside [-180, 180]",
            entry(f.azimuth, index)
        ),
        RigError::ColumnShiftOutOfRange { beam, shift } => fail!(
            s,
            "{p}column_shift[{beam}]: {shift} is not smaller in magnitude than {p}columns"
        ),
        RigError::BeamOriginOffsetInvalid => fail!(
            s,
            "{p}beam_origin_offset_mm: {} is not a finite number in [0, 1000)",
            f.beam_origin_offset_mm
        ),
        RigError::RangeLimitsInvalid { min_mm, max_mm } => {
            if min_mm == 0 {
                fail!(
                    s,
                    "{p}min_range_mm: 0 is below 1 (a range of 0 means no return)"
                )
            } else if max_mm > MAX_RANGE_MM {
                fail!(
                    s,
                    "{p}max_range_mm: {max_mm} exceeds {MAX_RANGE_MM} (20 bits)"
                )
            } else {
                fail!(
                    s,
                    "{p}min_range_mm: {min_mm} exceeds {p}max_range_mm ({max_mm})"
                )
            }
        }
        RigError::RangeRatioInvalid { permille } => fail!(
            s,
            "{p}max_range_ratio_permille: {permille} is neither 0 (off) nor at least 1000"
        ),
        RigError::SeamEdgeLimitInvalid => fail!(
            s,
            "{p}max_seam_edge_deg: {} is not inside (0, 180]",
            f.max_seam_edge_deg
        ),
        RigError::MountingNotRotation => fail!(
            s,
            "mount.rotation: not a proper rotation (orthonormal with determinant +1, to 1e-9); \
             all zeros for the thesis mounting"
        ),
        RigError::LeverArmInvalid { axis } => fail!(
            s,
            "mount.lever_arm_mm[{axis}]: {} is not a finite number within ±{MAX_LEVER_ARM_MM}",
            f.lever_arm_mm.get(axis).copied().unwrap_or(f64::NAN)
        ),
        RigError::ParallaxRangeInvalid { range_mm } => fail!(
            s,
            "mount.seam_parallax_range_mm: {range_mm} is outside {MIN_RANGE_MM}..={MAX_RANGE_MM} \
             (0 for the default)"
        ),
        other => fail!(s, "rig: {other}"),
    }
}

/// Copies `out.len()` values from `p`, which needs no alignment.
///
/// # Safety
/// `p` must be non-null and readable for `out.len()` values.
unsafe fn read_table<T: Copy>(p: *const T, out: &mut [T]) {
    for (i, o) in out.iter_mut().enumerate() {
        // SAFETY: in bounds per the contract; read_unaligned assumes no
        // alignment.
        *o = unsafe { p.add(i).read_unaligned() };
    }
}

/// Reads and validates a C rig description. Nothing keeps a pointer into
/// it: the rig's tables are copied.
///
/// # Safety
/// `r` must be null or point to a readable `oramg_rig` whose non-null
/// tables hold at least `beams` (or `donuts`) values.
/// The core profile of an `ORAMG_PROFILE_*` value.
pub(crate) fn profile_of(value: u32) -> Option<Profile> {
    Some(match value {
        ORAMG_PROFILE_LEGACY => Profile::Legacy,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16 => Profile::Rng19Rfl8Sig16Nir16,
        ORAMG_PROFILE_RNG15_RFL8_NIR8 => Profile::Rng15Rfl8Nir8,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_DUAL => Profile::Rng19Rfl8Sig16Nir16Dual,
        ORAMG_PROFILE_RNG15_RFL8_NIR8_DUAL => Profile::Rng15Rfl8Nir8Dual,
        ORAMG_PROFILE_FUSA_RNG15_RFL8_NIR8_DUAL => Profile::FusaRng15Rfl8Nir8Dual,
        ORAMG_PROFILE_FIVE_WORD_PIXEL => Profile::FiveWordPixel,
        ORAMG_PROFILE_RNG15_RFL8_NIR8_ZONE16 => Profile::Rng15Rfl8Nir8Zone16,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_ZONE16 => Profile::Rng19Rfl8Sig16Nir16Zone16,
        ORAMG_PROFILE_RNG15_RFL8_WIN8 => Profile::Rng15Rfl8Win8,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_ZONE16_DUAL => Profile::Rng19Rfl8Sig16Zone16Dual,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16 => Profile::Rng19Rfl8Sig16Nir16Rgb16,
        ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL => Profile::Rng19Rfl8Sig16Nir16Rgb16Dual,
        _ => return None,
    })
}

pub(crate) unsafe fn rig_from_c(
    r: *const oramg_rig,
    mount: Option<*const oramg_mount>,
) -> Result<(ValidRig, PacketFormat), Fail> {
    let r = non_null(r, "rig")?;
    // The mount first: its size decides how much of it may be read.
    let mount = match mount {
        None => None,
        Some(m) => {
            let m = non_null(m, "mount")?;
            // SAFETY: non-null and, per the contract, a readable
            // oramg_mount; its first word is read alone before the rest so
            // that a struct of another size is refused without reading past
            // it.
            let size = unsafe { m.cast::<u32>().read_unaligned() };
            if size as usize != std::mem::size_of::<oramg_mount>() {
                return Err(fail!(
                    ORAMG_E_BAD_ARGUMENT,
                    "mount.struct_size: {size} is not sizeof(oramg_mount) = {} (a header of \
                     another version?)",
                    std::mem::size_of::<oramg_mount>()
                ));
            }
            // SAFETY: as above; the whole struct is there.
            let m = unsafe { m.read_unaligned() };
            for (i, &v) in m.reserved.iter().enumerate() {
                if v != 0 {
                    return Err(fail!(
                        ORAMG_E_RESERVED,
                        "mount.reserved[{i}]: {v} must be 0"
                    ));
                }
            }
            Some(m)
        }
    };
    // SAFETY: non-null and readable per the contract; read_unaligned
    // assumes no alignment.
    let r = unsafe { r.read_unaligned() };
    for (i, &v) in r.reserved.iter().enumerate() {
        if v != 0 {
            return Err(fail!(ORAMG_E_RESERVED, "rig.reserved[{i}]: {v} must be 0"));
        }
    }
    let profile = profile_of(r.packet_profile).ok_or_else(|| {
        fail!(
            ORAMG_E_INVALID_RIG,
            "rig.packet_profile: {} is not one of the ORAMG_PROFILE_* values (0..=12)",
            r.packet_profile
        )
    })?;
    let mut fields = RigFields {
        prefix: "rig.",
        elevation: &[],
        azimuth: &[],
        motor: &[],
        beam_origin_offset_mm: r.beam_origin_offset_mm,
        max_seam_edge_deg: r.max_seam_edge_deg,
        lever_arm_mm: mount.map_or([0.0; 3], |m| m.lever_arm_mm),
    };
    // The table lengths must be known before anything is read.
    if r.beams == 0 || r.beams as usize > MAX_BEAMS {
        let e = RigError::BeamsOutOfRange { beams: r.beams };
        return Err(rig_fail(e, &fields));
    }
    if r.donuts == 0 || r.donuts as usize > MAX_DONUTS {
        let e = RigError::DonutsOutOfRange {
            donuts: r.donuts as usize,
        };
        return Err(rig_fail(e, &fields));
    }
    let (b, d) = (r.beams as usize, r.donuts as usize);
    let (mut elevation, mut azimuth) = ([0.0f64; MAX_BEAMS], [0.0f64; MAX_BEAMS]);
    let (mut shift, mut motor) = ([0i32; MAX_BEAMS], [0.0f64; MAX_DONUTS]);
    // SAFETY: all four tables are non-null (checked, or skipped when NULL)
    // and `beams` (or `donuts`) long per the contract.
    unsafe {
        read_table(
            non_null(r.elevation_deg, "rig.elevation_deg")?,
            &mut elevation[..b],
        );
        read_table(non_null(r.motor_deg, "rig.motor_deg")?, &mut motor[..d]);
        if !r.azimuth_offset_deg.is_null() {
            read_table(r.azimuth_offset_deg, &mut azimuth[..b]);
        }
        if !r.column_shift.is_null() {
            read_table(r.column_shift, &mut shift[..b]);
        }
    }
    fields.elevation = &elevation[..b];
    fields.azimuth = &azimuth[..b];
    fields.motor = &motor[..d];
    let mut rig = Rig::new(
        r.beams,
        r.columns,
        &elevation[..b],
        &azimuth[..b],
        &motor[..d],
    )
    .map_err(|e| rig_fail(e, &fields))?;
    rig.column_shift.clear();
    for &s in &shift[..b] {
        // Cannot overflow: at most MAX_BEAMS entries.
        let _ = rig.column_shift.push(s);
    }
    rig.beam_origin_offset_mm = r.beam_origin_offset_mm;
    rig.min_range_mm = r.min_range_mm;
    rig.max_range_mm = r.max_range_mm;
    rig.max_range_ratio_permille = r.max_range_ratio_permille;
    rig.max_seam_edge_deg = r.max_seam_edge_deg;
    if let Some(m) = mount {
        if m.rotation.iter().flatten().any(|&v| v != 0.0) {
            rig.mounting = Mounting { rows: m.rotation };
        }
        rig.lever_arm_mm = m.lever_arm_mm;
        if m.seam_parallax_range_mm != 0 {
            rig.seam_parallax_range_mm = m.seam_parallax_range_mm;
        }
    }
    let rig = rig.into_valid().map_err(|e| rig_fail(e, &fields))?;
    let pixels = if r.pixels_per_column == 0 {
        b
    } else {
        r.pixels_per_column as usize
    };
    let channels = ChannelMap {
        beams: r.beams,
        offset: r.channel_offset as usize,
        stride: if r.channel_stride == 0 {
            1
        } else {
            r.channel_stride as usize
        },
    };
    let format = PacketFormat::new(profile, pixels, COLUMNS_PER_PACKET, channels).map_err(
        |e| match e {
            PacketError::UnsupportedPixelsPerColumn { pixels } => fail!(
                ORAMG_E_INVALID_RIG,
                "rig.pixels_per_column: {pixels} is not 16, 32, 64 or 128"
            ),
            PacketError::ChannelMap { offset, stride, pixels, .. } => fail!(
                ORAMG_E_INVALID_RIG,
                "rig.channel_offset + rig.channel_stride * (rig.beams - 1) = {offset} + {stride} * {} \
                 is not below {pixels} pixels per column",
                b - 1
            ),
            other => fail!(ORAMG_E_INVALID_RIG, "rig: packet format: {other}"),
        },
    )?;
    Ok((rig, format))
}
