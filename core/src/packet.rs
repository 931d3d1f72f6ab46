//! Zero-copy checked views over Ouster lidar packets, and a per-donut frame
//! assembler that places columns into a range image.
//!
//! A [`PacketFormat`] says everything about the packets of one sensor: the
//! profile (whose [`ProfileLayout`] names the byte range of every field),
//! pixels per column, columns per packet and the channel map from beams to
//! pixels. It is validated once, by [`PacketFormat::new`]; the views and the
//! assembler take it by reference.
//!
//! Legacy packet (no header or footer): 16 column blocks, each a 16-byte
//! header (timestamp u64 ns, measurement_id u16, frame_id u16,
//! encoder_count u32; little-endian), `N` pixels of 12 bytes (range u32 with
//! 20 valid bits, reflectivity u8 (the low byte of
//! a u16 word, as the SDK reads it), signal u16, ambient u16, 2 unused) and a
//! 4-byte status (`0xFFFF_FFFF` = valid). `N` is 16, 32, 64 or 128.
//!
//! Profile `RNG19_RFL8_SIG16_NIR16` (firmware 2.x and later): a 32-byte
//! packet header (frame_id u16 at byte 2) and footer around 16 columns of a
//! 12-byte header (timestamp u64, measurement_id u16, status u16 with bit 0
//! = valid) and `N` pixels of 12 bytes (range: 19 bits, mm; reflectivity
//! u8 at +4; signal u16 at +6; near-infrared u16 at +8).
//!
//! Profile `RNG15_RFL8_NIR8` (low bandwidth): the same packet header and
//! footer, 4-byte pixels (range u16 with 15 bits in units of 8 mm at +0,
//! reflectivity u8 at +2, near-infrared u8 at +3 in units of 16). The dual
//! return profiles `RNG19_RFL8_SIG16_NIR16_DUAL` (16-byte pixels) and
//! `RNG15_RFL8_NIR8_DUAL` / `FUSA_RNG15_RFL8_NIR8_DUAL` (8-byte pixels)
//! carry a second return per pixel; the FUSA profile has the fw 3.x FUSA
//! packet header (init id at byte 1, frame_id u32 at byte 4, serial number
//! at byte 11) and no CRC. The standard header's footer ends in a CRC-64
//! (ECMA-182, reflected, as CRC-64/XZ) of the rest of the packet; firmware
//! 3.x fills it, older firmware leaves a placeholder, so it is checked only
//! where the [`PacketFormat`] says so ([`PacketFormat::with_crc_check`]).
//! The SDK's other lidar profiles (`FIVE_WORD_PIXEL`, the `ZONE16`,
//! `WIN8` and `RGB16` variants) are read too; their zone masks and colour
//! are not. Layouts were learnt from the Ouster SDK's published format
//! tables (`ouster-sdk` 1.0.1's `PacketFormat`), one [`ProfileLayout`] per
//! profile.
//!
//! Nothing here panics on bad input: a view is created only after its length
//! checks, and every packet-level problem the assembler meets is counted in
//! [`AssemblerStats`]. Per packet there is no division or `%`: pixel and
//! column indices wrap with power-of-two masks, the received-column mask is
//! split with shifts, and the encoder step is computed once per assembler.

use core::fmt;

use crate::limits::MAX_RANGE_MM;

/// Column blocks per packet of every profile this crate reads.
pub const COLUMNS_PER_PACKET: usize = 16;
/// Most columns per packet a [`PacketFormat`] may have (a power of two).
pub const MAX_COLUMNS_PER_PACKET: usize = 64;
/// Pixels per column a packet may have.
pub const PIXELS_PER_COLUMN: [usize; 4] = [16, 32, 64, 128];
/// Bytes of one pixel of the legacy and `RNG19_RFL8_SIG16_NIR16` profiles
/// (other profiles: [`ProfileLayout::pixel_bytes`]).
pub const PIXEL_BYTES: usize = 12;
/// Status of a valid legacy column.
pub const STATUS_VALID: u32 = 0xFFFF_FFFF;
/// Status of a valid legacy column as the Ouster SDK writes it when it
/// saves a scan as legacy packets (its validity bit only): read as valid,
/// as the SDK reads it.
pub const STATUS_VALID_SDK_WRITTEN: u32 = 0x0000_0001;
/// The legacy range field's bits (mm): the rig's [`MAX_RANGE_MM`].
pub const RANGE_MASK: u32 = MAX_RANGE_MM;
/// The RNG19 range field's bits (mm).
pub const RNG19_RANGE_MASK: u32 = 0x0007_FFFF;
/// The RNG15 range field's bits (units of 8 mm).
pub const RNG15_RANGE_MASK: u32 = 0x7FFF;
/// Encoder ticks per turn of an OS1.
pub const ENCODER_TICKS_PER_TURN: u32 = 90_112;
/// The sensor's initialization id (24 bits) in the firmware 2.x packet
/// header (`RNG19_RFL8_SIG16_NIR16` and the other non-FUSA profiles).
pub const FW2_HEADER_INIT_ID: ByteRange = ByteRange::at(4, 3);
/// The sensor's serial number (40 bits) in the firmware 2.x packet header.
pub const FW2_HEADER_PROD_SN: ByteRange = ByteRange::at(7, 5);

/// The thermal and shot-limiting fields of a firmware 2.x/3.x packet
/// header (bytes 16 to 19 in the standard and the FUSA header alike).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SensorStatus {
    /// Seconds until a thermal shutdown (counting down from 30).
    pub countdown_thermal_shutdown: u8,
    /// Seconds until shot limiting begins (counting down from 30).
    pub countdown_shot_limiting: u8,
    /// 0: normal; otherwise a thermal shutdown is imminent (4 bits).
    pub thermal_shutdown: u8,
    /// 0: normal operation; otherwise the sensor limits its shots (lower
    /// laser power: fewer and shorter returns) (4 bits).
    pub shot_limiting: u8,
}

impl SensorStatus {
    /// Whether anything is other than normal.
    pub fn is_abnormal(&self) -> bool {
        self.thermal_shutdown != 0 || self.shot_limiting != 0
    }
}

/// Where a field lies: `len` bytes from `offset` within its block (the
/// packet, a column or a pixel, as the field says).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ByteRange {
    /// First byte.
    pub offset: usize,
    /// Bytes (at most 8).
    pub len: usize,
}

impl ByteRange {
    const fn at(offset: usize, len: usize) -> Self {
        ByteRange { offset, len }
    }
    /// One past the last byte.
    pub const fn end(self) -> usize {
        self.offset + self.len
    }
}

/// Which block a column-level field is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldPlace {
    /// In the packet header, shared by all its columns.
    PacketHeader(ByteRange),
    /// In the column header.
    ColumnHeader(ByteRange),
    /// In the column footer, after the pixel block.
    ColumnFooter(ByteRange),
}

/// The byte layout of a packet profile: every field by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProfileLayout {
    /// The packet header, before the first column (empty in legacy).
    pub packet_header: ByteRange,
    /// Bytes of the packet footer, after the last column.
    pub packet_footer_bytes: usize,
    /// The column header, from the start of a column.
    pub column_header: ByteRange,
    /// Bytes of the column footer, after the pixel block.
    pub column_footer_bytes: usize,
    /// Timestamp, ns, in the column header.
    pub timestamp: ByteRange,
    /// measurement_id (the column index), in the column header.
    pub measurement_id: ByteRange,
    /// frame_id.
    pub frame_id: FieldPlace,
    /// Encoder count, in the column header, where the profile has one.
    pub encoder_count: Option<ByteRange>,
    /// Column status.
    pub status: FieldPlace,
    /// A column is valid when all these status bits are set.
    pub status_valid_bits: u32,
    /// Bytes of one pixel.
    pub pixel_bytes: usize,
    /// The first return of a pixel.
    pub first: ReturnLayout,
    /// The second return of a pixel, in the dual-return profiles.
    pub second: Option<ReturnLayout>,
    /// Ambient (legacy) or near-infrared photons within a pixel, where the
    /// profile has them.
    pub near_infrared: Option<ByteRange>,
    /// Near-infrared is the field shifted left by this many bits (4 where
    /// the field counts units of 16, as the SDK decodes it).
    pub near_infrared_shift: u32,
    /// The sensor's initialization id, in the packet header.
    pub init_id: Option<ByteRange>,
    /// The sensor's serial number, in the packet header.
    pub serial_number: Option<ByteRange>,
    /// The CRC-64 of the packet's other bytes, within the packet footer.
    pub crc: Option<ByteRange>,
}

/// Where one return's fields lie within a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReturnLayout {
    /// Range, masked with `range_mask`, then shifted left by `range_shift`
    /// bits to mm.
    pub range: ByteRange,
    /// The range field's bits.
    pub range_mask: u32,
    /// Range units are `1 << range_shift` mm (3 in the RNG15 profiles).
    pub range_shift: u32,
    /// Reflectivity.
    pub reflectivity: ByteRange,
    /// Signal photons, where the profile has them.
    pub signal: Option<ByteRange>,
}

impl ProfileLayout {
    /// Bytes of one column block with `pixels` pixels.
    pub const fn column_bytes(&self, pixels: usize) -> usize {
        self.column_header.len + self.pixel_bytes * pixels + self.column_footer_bytes
    }
    /// Bytes of a packet of `columns` columns with `pixels` pixels each.
    pub const fn packet_bytes(&self, pixels: usize, columns: usize) -> usize {
        self.packet_header.len + columns * self.column_bytes(pixels) + self.packet_footer_bytes
    }
}

const LEGACY_LAYOUT: ProfileLayout = ProfileLayout {
    packet_header: ByteRange::at(0, 0),
    packet_footer_bytes: 0,
    column_header: ByteRange::at(0, 16),
    column_footer_bytes: 4,
    timestamp: ByteRange::at(0, 8),
    measurement_id: ByteRange::at(8, 2),
    frame_id: FieldPlace::ColumnHeader(ByteRange::at(10, 2)),
    encoder_count: Some(ByteRange::at(12, 4)),
    status: FieldPlace::ColumnFooter(ByteRange::at(0, 4)),
    status_valid_bits: STATUS_VALID,
    pixel_bytes: PIXEL_BYTES,
    first: ReturnLayout {
        range: ByteRange::at(0, 4),
        range_mask: RANGE_MASK,
        range_shift: 0,
        // The low byte of the 16-bit word at +4, as the SDK decodes every
        // legacy packet: fw 2.x leaves the high byte zero, fw 1.x fills it
        // with bits that are not the calibrated reflectivity.
        reflectivity: ByteRange::at(4, 1),
        signal: Some(ByteRange::at(6, 2)),
    },
    second: None,
    near_infrared: Some(ByteRange::at(8, 2)),
    near_infrared_shift: 0,
    init_id: None,
    serial_number: None,
    crc: None,
};

/// The packet header and footer of the firmware 2.x/3.x profiles other
/// than FUSA: packet type u16 at 0, frame_id u16 at 2, init id u24 at 4,
/// serial number u40 at 7; CRC-64 in the last 8 of the 32 footer bytes.
const STANDARD_HEADER: ProfileLayout = ProfileLayout {
    packet_header: ByteRange::at(0, 32),
    packet_footer_bytes: 32,
    column_header: ByteRange::at(0, 12),
    column_footer_bytes: 0,
    timestamp: ByteRange::at(0, 8),
    measurement_id: ByteRange::at(8, 2),
    frame_id: FieldPlace::PacketHeader(ByteRange::at(2, 2)),
    encoder_count: None,
    status: FieldPlace::ColumnHeader(ByteRange::at(10, 2)),
    status_valid_bits: 1,
    pixel_bytes: PIXEL_BYTES,
    first: RNG19_FIRST,
    second: None,
    near_infrared: Some(ByteRange::at(8, 2)),
    near_infrared_shift: 0,
    init_id: Some(FW2_HEADER_INIT_ID),
    serial_number: Some(FW2_HEADER_PROD_SN),
    crc: Some(ByteRange::at(24, 8)),
};

const RNG19_FIRST: ReturnLayout = ReturnLayout {
    range: ByteRange::at(0, 4),
    range_mask: RNG19_RANGE_MASK,
    range_shift: 0,
    reflectivity: ByteRange::at(4, 1),
    signal: Some(ByteRange::at(6, 2)),
};

const RNG19_LAYOUT: ProfileLayout = STANDARD_HEADER;

const RNG15_FIRST: ReturnLayout = ReturnLayout {
    range: ByteRange::at(0, 2),
    range_mask: RNG15_RANGE_MASK,
    range_shift: 3,
    reflectivity: ByteRange::at(2, 1),
    signal: None,
};

const RNG15_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 4,
    first: RNG15_FIRST,
    near_infrared: Some(ByteRange::at(3, 1)),
    near_infrared_shift: 4,
    ..STANDARD_HEADER
};

const RNG19_DUAL_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 16,
    first: RNG19_DUAL_FIRST,
    second: Some(RNG19_DUAL_SECOND),
    near_infrared: Some(ByteRange::at(12, 2)),
    ..STANDARD_HEADER
};

const RNG15_DUAL_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 8,
    first: RNG15_FIRST,
    second: Some(ReturnLayout {
        range: ByteRange::at(4, 2),
        reflectivity: ByteRange::at(6, 1),
        ..RNG15_FIRST
    }),
    near_infrared: Some(ByteRange::at(3, 1)),
    near_infrared_shift: 4,
    ..STANDARD_HEADER
};

/// The dual-return pixel of the RNG19 dual profiles: range 19 bits at 0,
/// reflectivity at 3, second range at 4, its reflectivity at 7, signal at
/// 8, second signal at 10.
const RNG19_DUAL_FIRST: ReturnLayout = ReturnLayout {
    range: ByteRange::at(0, 3),
    range_mask: RNG19_RANGE_MASK,
    range_shift: 0,
    reflectivity: ByteRange::at(3, 1),
    signal: Some(ByteRange::at(8, 2)),
};

const RNG19_DUAL_SECOND: ReturnLayout = ReturnLayout {
    range: ByteRange::at(4, 3),
    reflectivity: ByteRange::at(7, 1),
    signal: Some(ByteRange::at(10, 2)),
    ..RNG19_DUAL_FIRST
};

/// `FIVE_WORD_PIXEL`: the RNG19 dual pixel in 20 bytes (near-infrared at
/// 12; bytes 14..20 unused).
const FIVE_WORD_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 20,
    ..RNG19_DUAL_LAYOUT
};

/// `RNG15_RFL8_NIR8_ZONE16`: the RNG15 pixel and a zone mask (bytes 4..6)
/// and window byte, 8 bytes.
const RNG15_ZONE16_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 8,
    ..RNG15_LAYOUT
};

/// `RNG19_RFL8_SIG16_NIR16_ZONE16`: the RNG19 pixel with a zone mask in
/// its last two bytes.
const RNG19_ZONE16_LAYOUT: ProfileLayout = RNG19_LAYOUT;

/// `RNG15_RFL8_WIN8`: range and reflectivity as RNG15, a window byte
/// instead of near-infrared.
const RNG15_WIN8_LAYOUT: ProfileLayout = ProfileLayout {
    near_infrared: None,
    near_infrared_shift: 0,
    ..RNG15_LAYOUT
};

/// `RNG19_RFL8_SIG16_ZONE16_DUAL`: the RNG19 dual pixel with a zone mask
/// where near-infrared was.
const RNG19_ZONE16_DUAL_LAYOUT: ProfileLayout = ProfileLayout {
    near_infrared: None,
    ..RNG19_DUAL_LAYOUT
};

/// `RNG19_RFL8_SIG16_NIR16_RGB16`: range 19 bits at 0, reflectivity at 3,
/// signal at 4, near-infrared at 6, then red, green, blue u16 at 8..14.
const RNG19_RGB16_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 16,
    first: ReturnLayout {
        range: ByteRange::at(0, 3),
        range_mask: RNG19_RANGE_MASK,
        range_shift: 0,
        reflectivity: ByteRange::at(3, 1),
        signal: Some(ByteRange::at(4, 2)),
    },
    second: None,
    near_infrared: Some(ByteRange::at(6, 2)),
    ..STANDARD_HEADER
};

/// `RNG19_RFL8_SIG16_NIR16_RGB16_DUAL`: the RNG19 dual pixel, then red,
/// green, blue u16 at 14..20.
const RNG19_RGB16_DUAL_LAYOUT: ProfileLayout = ProfileLayout {
    pixel_bytes: 20,
    ..RNG19_DUAL_LAYOUT
};

/// The fw 3.x FUSA packet header: packet type u8 at 0, init id u24 at 1,
/// frame_id u32 at 4 (its low 16 bits are the frame_id read here), serial
/// number u40 at 11; the footer carries no CRC.
const FUSA_RNG15_DUAL_LAYOUT: ProfileLayout = ProfileLayout {
    frame_id: FieldPlace::PacketHeader(ByteRange::at(4, 2)),
    init_id: Some(ByteRange::at(1, 3)),
    serial_number: Some(ByteRange::at(11, 5)),
    crc: None,
    ..RNG15_DUAL_LAYOUT
};

/// The lidar packet profile.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Profile {
    /// The legacy profile.
    #[default]
    Legacy,
    /// `RNG19_RFL8_SIG16_NIR16`.
    Rng19Rfl8Sig16Nir16,
    /// `RNG15_RFL8_NIR8` (low bandwidth; range in 8 mm units).
    Rng15Rfl8Nir8,
    /// `RNG19_RFL8_SIG16_NIR16_DUAL` (two returns).
    Rng19Rfl8Sig16Nir16Dual,
    /// `RNG15_RFL8_NIR8_DUAL` (two returns, low bandwidth).
    Rng15Rfl8Nir8Dual,
    /// `FUSA_RNG15_RFL8_NIR8_DUAL` (two returns, FUSA packet header).
    FusaRng15Rfl8Nir8Dual,
    /// `FIVE_WORD_PIXEL` (two returns in 20-byte pixels).
    FiveWordPixel,
    /// `RNG15_RFL8_NIR8_ZONE16` (low bandwidth with a zone mask).
    Rng15Rfl8Nir8Zone16,
    /// `RNG19_RFL8_SIG16_NIR16_ZONE16` (with a zone mask).
    Rng19Rfl8Sig16Nir16Zone16,
    /// `RNG15_RFL8_WIN8` (low bandwidth, no near-infrared).
    Rng15Rfl8Win8,
    /// `RNG19_RFL8_SIG16_ZONE16_DUAL` (two returns, a zone mask, no
    /// near-infrared).
    Rng19Rfl8Sig16Zone16Dual,
    /// `RNG19_RFL8_SIG16_NIR16_RGB16` (with colour; the colour is not read).
    Rng19Rfl8Sig16Nir16Rgb16,
    /// `RNG19_RFL8_SIG16_NIR16_RGB16_DUAL` (two returns, with colour).
    Rng19Rfl8Sig16Nir16Rgb16Dual,
}

impl Profile {
    /// Every profile this crate reads.
    pub const ALL: [Profile; 13] = [
        Profile::Legacy,
        Profile::Rng19Rfl8Sig16Nir16,
        Profile::Rng15Rfl8Nir8,
        Profile::Rng19Rfl8Sig16Nir16Dual,
        Profile::Rng15Rfl8Nir8Dual,
        Profile::FusaRng15Rfl8Nir8Dual,
        Profile::FiveWordPixel,
        Profile::Rng15Rfl8Nir8Zone16,
        Profile::Rng19Rfl8Sig16Nir16Zone16,
        Profile::Rng15Rfl8Win8,
        Profile::Rng19Rfl8Sig16Zone16Dual,
        Profile::Rng19Rfl8Sig16Nir16Rgb16,
        Profile::Rng19Rfl8Sig16Nir16Rgb16Dual,
    ];

    /// The byte layout of the profile's packets.
    pub const fn layout(self) -> &'static ProfileLayout {
        match self {
            Profile::Legacy => &LEGACY_LAYOUT,
            Profile::Rng19Rfl8Sig16Nir16 => &RNG19_LAYOUT,
            Profile::Rng15Rfl8Nir8 => &RNG15_LAYOUT,
            Profile::Rng19Rfl8Sig16Nir16Dual => &RNG19_DUAL_LAYOUT,
            Profile::Rng15Rfl8Nir8Dual => &RNG15_DUAL_LAYOUT,
            Profile::FusaRng15Rfl8Nir8Dual => &FUSA_RNG15_DUAL_LAYOUT,
            Profile::FiveWordPixel => &FIVE_WORD_LAYOUT,
            Profile::Rng15Rfl8Nir8Zone16 => &RNG15_ZONE16_LAYOUT,
            Profile::Rng19Rfl8Sig16Nir16Zone16 => &RNG19_ZONE16_LAYOUT,
            Profile::Rng15Rfl8Win8 => &RNG15_WIN8_LAYOUT,
            Profile::Rng19Rfl8Sig16Zone16Dual => &RNG19_ZONE16_DUAL_LAYOUT,
            Profile::Rng19Rfl8Sig16Nir16Rgb16 => &RNG19_RGB16_LAYOUT,
            Profile::Rng19Rfl8Sig16Nir16Rgb16Dual => &RNG19_RGB16_DUAL_LAYOUT,
        }
    }

    /// The profile's name in Ouster metadata (`udp_profile_lidar`).
    pub const fn name(self) -> &'static str {
        match self {
            Profile::Legacy => "LEGACY",
            Profile::Rng19Rfl8Sig16Nir16 => "RNG19_RFL8_SIG16_NIR16",
            Profile::Rng15Rfl8Nir8 => "RNG15_RFL8_NIR8",
            Profile::Rng19Rfl8Sig16Nir16Dual => "RNG19_RFL8_SIG16_NIR16_DUAL",
            Profile::Rng15Rfl8Nir8Dual => "RNG15_RFL8_NIR8_DUAL",
            Profile::FusaRng15Rfl8Nir8Dual => "FUSA_RNG15_RFL8_NIR8_DUAL",
            Profile::FiveWordPixel => "FIVE_WORD_PIXEL",
            Profile::Rng15Rfl8Nir8Zone16 => "RNG15_RFL8_NIR8_ZONE16",
            Profile::Rng19Rfl8Sig16Nir16Zone16 => "RNG19_RFL8_SIG16_NIR16_ZONE16",
            Profile::Rng15Rfl8Win8 => "RNG15_RFL8_WIN8",
            Profile::Rng19Rfl8Sig16Zone16Dual => "RNG19_RFL8_SIG16_ZONE16_DUAL",
            Profile::Rng19Rfl8Sig16Nir16Rgb16 => "RNG19_RFL8_SIG16_NIR16_RGB16",
            Profile::Rng19Rfl8Sig16Nir16Rgb16Dual => "RNG19_RFL8_SIG16_NIR16_RGB16_DUAL",
        }
    }

    /// Whether the profile's pixels carry a second return.
    pub const fn is_dual(self) -> bool {
        self.layout().second.is_some()
    }

    /// The profile of a metadata name, if this crate reads it.
    pub fn from_name(name: &str) -> Option<Profile> {
        Profile::ALL.into_iter().find(|p| p.name() == name)
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which packet pixel each beam is read from: beam `b` is pixel
/// `offset + stride · b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelMap {
    /// Beams taken from each column.
    pub beams: u32,
    /// Pixel of beam 0.
    pub offset: usize,
    /// Pixels from one beam to the next.
    pub stride: usize,
}

impl ChannelMap {
    /// `beams` beams in the first `beams` pixels (offset 0, stride 1).
    pub const fn packed(beams: u32) -> Self {
        ChannelMap {
            beams,
            offset: 0,
            stride: 1,
        }
    }
}

/// Why a packet format or a packet was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PacketError {
    /// Pixels per column is not one of [`PIXELS_PER_COLUMN`].
    UnsupportedPixelsPerColumn {
        /// The value given.
        pixels: usize,
    },
    /// Columns per packet is not a power of two up to
    /// [`MAX_COLUMNS_PER_PACKET`].
    UnsupportedColumnsPerPacket {
        /// The value given.
        columns: usize,
    },
    /// The channel map takes no beam, a stride of 0, or reaches past the
    /// pixels of a column.
    ChannelMap {
        /// Beams of the map.
        beams: u32,
        /// Pixel of beam 0.
        offset: usize,
        /// Pixel stride.
        stride: usize,
        /// Pixels per column.
        pixels: usize,
    },
    /// The byte count does not match the format.
    WrongLength {
        /// Bytes a packet of this format has.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// The packet's CRC-64 does not match its bytes.
    BadCrc {
        /// The CRC of the packet's bytes.
        computed: u64,
        /// The CRC the packet carries.
        carried: u64,
    },
}

impl fmt::Display for PacketError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PacketError::UnsupportedPixelsPerColumn { pixels } => write!(
                f,
                "{pixels} pixels per column is not a packet format (one of {PIXELS_PER_COLUMN:?})"
            ),
            PacketError::UnsupportedColumnsPerPacket { columns } => write!(
                f,
                "{columns} columns per packet is not a power of two in 1..={MAX_COLUMNS_PER_PACKET}"
            ),
            PacketError::ChannelMap {
                beams,
                offset,
                stride,
                pixels,
            } => write!(
                f,
                "channel map of {beams} beams from pixel {offset} every {stride} pixels does not fit {pixels} pixels per column"
            ),
            PacketError::WrongLength { expected, got } => {
                write!(f, "packet has {got} bytes, the format needs {expected}")
            }
            PacketError::BadCrc { computed, carried } => write!(
                f,
                "packet CRC-64 is {carried:#018x}, its bytes give {computed:#018x}"
            ),
        }
    }
}

impl core::error::Error for PacketError {}

/// A validated packet format: profile, pixels per column, columns per
/// packet and channel map, with the sizes they give.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketFormat {
    profile: Profile,
    pixels: usize,
    columns: usize,
    channels: ChannelMap,
    column_bytes: usize,
    packet_bytes: usize,
    check_crc: bool,
}

impl PacketFormat {
    /// Checks a format: `pixels_per_column` is one of
    /// [`PIXELS_PER_COLUMN`], `columns_per_packet` a power of two up to
    /// [`MAX_COLUMNS_PER_PACKET`], and the channel map takes at least one
    /// beam, with a nonzero stride, and its last beam's pixel
    /// `offset + stride · (beams − 1)` exists (computed without overflow:
    /// any offset and stride are accepted as input).
    pub fn new(
        profile: Profile,
        pixels_per_column: usize,
        columns_per_packet: usize,
        channels: ChannelMap,
    ) -> Result<Self, PacketError> {
        let pixels = pixels_per_column;
        if !PIXELS_PER_COLUMN.contains(&pixels) {
            return Err(PacketError::UnsupportedPixelsPerColumn { pixels });
        }
        let columns = columns_per_packet;
        if !columns.is_power_of_two() || columns > MAX_COLUMNS_PER_PACKET {
            return Err(PacketError::UnsupportedColumnsPerPacket { columns });
        }
        let last_pixel = (channels.beams as usize)
            .checked_sub(1)
            .and_then(|last| channels.stride.checked_mul(last))
            .and_then(|reach| reach.checked_add(channels.offset));
        if channels.stride == 0 || last_pixel.is_none_or(|p| p >= pixels) {
            return Err(PacketError::ChannelMap {
                beams: channels.beams,
                offset: channels.offset,
                stride: channels.stride,
                pixels,
            });
        }
        // Bounded above (128 pixels, 64 columns): no overflow.
        let layout = profile.layout();
        Ok(PacketFormat {
            profile,
            pixels,
            columns,
            channels,
            column_bytes: layout.column_bytes(pixels),
            packet_bytes: layout.packet_bytes(pixels, columns),
            check_crc: false,
        })
    }

    /// The format with the packet CRC checked (`true`) or not. Only
    /// firmware 3.x fills the CRC (older firmware leaves a placeholder), so
    /// it is off unless asked for; it has effect only where the profile's
    /// footer carries one ([`ProfileLayout::crc`]).
    pub fn with_crc_check(mut self, check: bool) -> Self {
        self.check_crc = check && self.profile.layout().crc.is_some();
        self
    }

    /// Whether packets' CRCs are checked.
    pub fn checks_crc(&self) -> bool {
        self.check_crc
    }

    /// `profile` packets of 16 columns whose every pixel is a beam (the
    /// packed format of firmware 1.14 and later).
    pub fn packed(profile: Profile, pixels_per_column: usize) -> Result<Self, PacketError> {
        let beams = u32::try_from(pixels_per_column).unwrap_or(u32::MAX);
        Self::new(
            profile,
            pixels_per_column,
            COLUMNS_PER_PACKET,
            ChannelMap::packed(beams),
        )
    }

    /// The profile.
    pub fn profile(&self) -> Profile {
        self.profile
    }
    /// The profile's byte layout.
    pub fn layout(&self) -> &'static ProfileLayout {
        self.profile.layout()
    }
    /// Pixels per column.
    pub fn pixels_per_column(&self) -> usize {
        self.pixels
    }
    /// Columns per packet.
    pub fn columns_per_packet(&self) -> usize {
        self.columns
    }
    /// The channel map.
    pub fn channels(&self) -> ChannelMap {
        self.channels
    }
    /// Beams taken from each column.
    pub fn beams(&self) -> u32 {
        self.channels.beams
    }
    /// The pixel of beam `beam` (`beam < beams`; in range by construction).
    #[inline]
    pub fn channel_of_beam(&self, beam: u32) -> usize {
        self.channels.offset + self.channels.stride * beam as usize
    }
    /// Bytes of one column block.
    pub fn column_bytes(&self) -> usize {
        self.column_bytes
    }
    /// Bytes of one packet.
    pub fn packet_bytes(&self) -> usize {
        self.packet_bytes
    }
    /// Where column block `i` starts in a packet (`i` wraps into
    /// `0..columns_per_packet`).
    #[inline]
    pub fn column_offset(&self, i: usize) -> usize {
        self.layout().packet_header.len + (i & (self.columns - 1)) * self.column_bytes
    }
    /// Where pixel `p` starts in a column block (`p` wraps into
    /// `0..pixels_per_column`).
    #[inline]
    pub fn pixel_offset(&self, p: usize) -> usize {
        let l = self.layout();
        l.column_header.len + l.pixel_bytes * (p & (self.pixels - 1))
    }
    /// Where the column footer starts in a column block.
    pub fn column_footer_offset(&self) -> usize {
        let l = self.layout();
        l.column_header.len + l.pixel_bytes * self.pixels
    }
}

/// A little-endian unsigned field of at most 8 bytes.
#[inline]
fn field(b: &[u8], at: usize, len: usize) -> u64 {
    let mut v = 0u64;
    for (k, &byte) in b[at..at + len].iter().enumerate() {
        v |= u64::from(byte) << (8 * k);
    }
    v
}

/// [`field`] for the widths the profiles use, one load each (the hot
/// path's reads; other widths fall back to the byte loop).
#[inline(always)]
fn read_le(b: &[u8], r: ByteRange) -> u64 {
    let at = r.offset;
    match r.len {
        1 => u64::from(b[at]),
        2 => u64::from(u16::from_le_bytes([b[at], b[at + 1]])),
        4 => u64::from(u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])),
        _ => field(b, at, r.len),
    }
}

/// A checked view of one lidar packet.
#[derive(Clone, Copy, Debug)]
pub struct LidarPacket<'a> {
    bytes: &'a [u8],
    format: &'a PacketFormat,
}

impl<'a> LidarPacket<'a> {
    /// Checks the length of `bytes` against `format`.
    pub fn new_checked(bytes: &'a [u8], format: &'a PacketFormat) -> Result<Self, PacketError> {
        let expected = format.packet_bytes;
        if bytes.len() != expected {
            return Err(PacketError::WrongLength {
                expected,
                got: bytes.len(),
            });
        }
        Ok(LidarPacket { bytes, format })
    }

    /// The packet's format.
    pub fn format(&self) -> &'a PacketFormat {
        self.format
    }

    fn header_field(&self, r: Option<ByteRange>) -> Option<u64> {
        r.map(|r| field(self.bytes, r.offset, r.len))
    }

    /// The sensor's initialization id, where the profile's header has one.
    pub fn init_id(&self) -> Option<u32> {
        self.header_field(self.format.layout().init_id)
            .map(|v| v as u32)
    }

    /// The sensor's serial number, where the profile's header has one.
    pub fn serial_number(&self) -> Option<u64> {
        self.header_field(self.format.layout().serial_number)
    }

    /// The sensor's thermal and shot-limiting status in the packet header
    /// (the firmware 2.x/3.x headers, standard and FUSA alike; `None` for
    /// legacy packets, which have no header).
    pub fn sensor_status(&self) -> Option<SensorStatus> {
        if self.format.layout().packet_header.len < 20 {
            return None;
        }
        let b = self.bytes;
        Some(SensorStatus {
            countdown_thermal_shutdown: b[16],
            countdown_shot_limiting: b[17],
            thermal_shutdown: b[18] & 0x0F,
            // The low nibble, as the Ouster SDK reads it (its high
            // nibble is reserved).
            shot_limiting: b[19] & 0x0F,
        })
    }

    /// The CRC-64 the packet carries, where the profile's footer has one.
    pub fn carried_crc(&self) -> Option<u64> {
        let r = self.format.layout().crc?;
        let footer = self.bytes.len() - self.format.layout().packet_footer_bytes;
        Some(field(self.bytes, footer + r.offset, r.len))
    }

    /// The CRC-64 of the bytes the carried CRC covers (all but the CRC
    /// itself), where the profile's footer has one.
    pub fn computed_crc(&self) -> Option<u64> {
        let r = self.format.layout().crc?;
        let footer = self.bytes.len() - self.format.layout().packet_footer_bytes;
        Some(crc64(&self.bytes[..footer + r.offset]))
    }

    /// Checks the CRC where the profile carries one: `Err(BadCrc)` when it
    /// does not match; `Ok` where there is none.
    pub fn check_crc(&self) -> Result<(), PacketError> {
        match (self.computed_crc(), self.carried_crc()) {
            (Some(computed), Some(carried)) if computed != carried => {
                Err(PacketError::BadCrc { computed, carried })
            }
            _ => Ok(()),
        }
    }

    /// Column block `i` (`i < columns_per_packet`; larger indices wrap into
    /// range).
    pub fn column(&self, i: usize) -> Column<'a> {
        let f = self.format;
        let at = f.column_offset(i);
        let packet_frame = match f.layout().frame_id {
            FieldPlace::PacketHeader(r) => Some(field(self.bytes, r.offset, r.len) as u16),
            _ => None,
        };
        Column {
            bytes: &self.bytes[at..at + f.column_bytes],
            format: f,
            packet_frame,
        }
    }

    /// The column blocks in order.
    pub fn columns(&self) -> impl Iterator<Item = Column<'a>> + '_ {
        (0..self.format.columns).map(move |i| self.column(i))
    }
}

/// A view of one column block.
#[derive(Clone, Copy, Debug)]
pub struct Column<'a> {
    bytes: &'a [u8],
    format: &'a PacketFormat,
    packet_frame: Option<u16>,
}

impl Column<'_> {
    fn place(&self, place: FieldPlace) -> Option<u64> {
        match place {
            FieldPlace::PacketHeader(_) => None,
            FieldPlace::ColumnHeader(r) => Some(field(self.bytes, r.offset, r.len)),
            FieldPlace::ColumnFooter(r) => {
                let at = self.format.column_footer_offset() + r.offset;
                Some(field(self.bytes, at, r.len))
            }
        }
    }
    /// Timestamp, ns.
    pub fn timestamp_ns(&self) -> u64 {
        let r = self.format.layout().timestamp;
        field(self.bytes, r.offset, r.len)
    }
    /// Column index within the frame (0..columns).
    pub fn measurement_id(&self) -> u16 {
        let r = self.format.layout().measurement_id;
        field(self.bytes, r.offset, r.len) as u16
    }
    /// Frame counter (from the packet header in the RNG19 profile).
    pub fn frame_id(&self) -> u16 {
        match self.packet_frame {
            Some(f) => f,
            None => self.place(self.format.layout().frame_id).unwrap_or(0) as u16,
        }
    }
    /// Encoder count (90112 per turn); the RNG19 profile has none.
    pub fn encoder_count(&self) -> Option<u32> {
        let r = self.format.layout().encoder_count?;
        Some(field(self.bytes, r.offset, r.len) as u32)
    }
    /// Status word (legacy: 32 bits after the pixels; RNG19: 16 bits in the
    /// header).
    pub fn status(&self) -> u32 {
        self.place(self.format.layout().status).unwrap_or(0) as u32
    }
    /// Whether the status marks the column valid.
    pub fn is_valid(&self) -> bool {
        let bits = self.format.layout().status_valid_bits;
        let status = self.status();
        status & bits == bits || (bits == STATUS_VALID && status == STATUS_VALID_SDK_WRITTEN)
    }
    /// Pixels in the column.
    pub fn pixels(&self) -> usize {
        self.format.pixels
    }
    fn pixel_field(&self, p: usize, r: ByteRange) -> u64 {
        field(self.bytes, self.format.pixel_offset(p) + r.offset, r.len)
    }
    /// One return of every beam of the format's channel map: beam `b`'s
    /// range into `ranges[b]` and reflectivity into `reflectivity[b]`, the
    /// values [`Column::range_mm`] and [`Column::reflectivity`] give for
    /// pixel `channel_of_beam(b)`, with the layout looked up once per
    /// column instead of per field (the assembler's inner loop).
    fn return_into(&self, r: &ReturnLayout, ranges: &mut [u32], reflectivity: &mut [u16]) {
        // The field widths as constants: each read is one load, not a loop
        // over a run-time width (the profiles use these four pairs).
        match (r.range.len, r.reflectivity.len) {
            (4, 2) => self.return_of::<4, 2>(r, ranges, reflectivity),
            (4, 1) => self.return_of::<4, 1>(r, ranges, reflectivity),
            (3, 1) => self.return_of::<3, 1>(r, ranges, reflectivity),
            (2, 1) => self.return_of::<2, 1>(r, ranges, reflectivity),
            _ => self.return_of::<0, 0>(r, ranges, reflectivity),
        }
    }
    /// [`Column::return_into`] with the range field `RANGE` bytes wide and
    /// the reflectivity `REFL` bytes (0: read at the layout's width).
    #[inline(always)]
    fn return_of<const RANGE: usize, const REFL: usize>(
        &self,
        r: &ReturnLayout,
        ranges: &mut [u32],
        reflectivity: &mut [u16],
    ) {
        let f = self.format;
        let l = f.layout();
        let (header, pixel_bytes, mask) = (l.column_header.len, l.pixel_bytes, f.pixels - 1);
        let (offset, stride) = (f.channels.offset, f.channels.stride);
        let (range_at, refl_at) = (r.range.offset, r.reflectivity.offset);
        for (b, (range, refl)) in ranges.iter_mut().zip(reflectivity.iter_mut()).enumerate() {
            let at = header + pixel_bytes * ((offset + stride * b) & mask);
            let pixel = &self.bytes[at..at + pixel_bytes];
            let raw_range = if RANGE == 0 {
                read_le(pixel, r.range) as u32
            } else {
                let mut w = [0u8; 4];
                w[..RANGE].copy_from_slice(&pixel[range_at..range_at + RANGE]);
                u32::from_le_bytes(w)
            };
            // Masked to at most 20 bits, shifted by at most 3: no overflow.
            *range = (raw_range & r.range_mask) << r.range_shift;
            *refl = if REFL == 0 {
                read_le(pixel, r.reflectivity) as u16
            } else {
                let mut w = [0u8; 2];
                w[..REFL].copy_from_slice(&pixel[refl_at..refl_at + REFL]);
                u16::from_le_bytes(w)
            };
        }
    }
    fn return_range(&self, p: usize, r: &ReturnLayout) -> u32 {
        // Masked to at most 20 bits, shifted by at most 3: no overflow.
        (self.pixel_field(p, r.range) as u32 & r.range_mask) << r.range_shift
    }
    /// Range of pixel `p`'s first return, mm (legacy: masked to 20 bits;
    /// RNG19: 19 bits; RNG15: 15 bits of 8 mm; 0 = no return). `p` wraps
    /// into the column's pixels.
    pub fn range_mm(&self, p: usize) -> u32 {
        self.return_range(p, &self.format.layout().first)
    }
    /// Reflectivity of pixel `p`'s first return (16 bits in legacy data,
    /// 8 in the other profiles).
    pub fn reflectivity(&self, p: usize) -> u16 {
        self.pixel_field(p, self.format.layout().first.reflectivity) as u16
    }
    /// Signal photons of pixel `p`'s first return, where the profile has
    /// them.
    pub fn signal(&self, p: usize) -> Option<u16> {
        let r = self.format.layout().first.signal?;
        Some(self.pixel_field(p, r) as u16)
    }
    /// Range of pixel `p`'s second return, mm, in the dual-return profiles.
    pub fn second_range_mm(&self, p: usize) -> Option<u32> {
        let r = self.format.layout().second.as_ref()?;
        Some(self.return_range(p, r))
    }
    /// Reflectivity of pixel `p`'s second return, in the dual-return
    /// profiles.
    pub fn second_reflectivity(&self, p: usize) -> Option<u16> {
        let r = self.format.layout().second?;
        Some(self.pixel_field(p, r.reflectivity) as u16)
    }
    /// Signal photons of pixel `p`'s second return, where the profile has
    /// them.
    pub fn second_signal(&self, p: usize) -> Option<u16> {
        let r = self.format.layout().second?.signal?;
        Some(self.pixel_field(p, r) as u16)
    }
    /// Ambient (legacy) or near-infrared photons of pixel `p`, where the
    /// profile has them (RNG15: the 8-bit field in units of 16, as the SDK
    /// decodes it).
    pub fn ambient(&self, p: usize) -> Option<u16> {
        let l = self.format.layout();
        let r = l.near_infrared?;
        Some((self.pixel_field(p, r) as u16) << l.near_infrared_shift)
    }
}

/// The CRC-64 of the packet CRC (ECMA-182 polynomial, reflected, initial
/// value and final xor all ones: the parameters known as CRC-64/XZ).
pub fn crc64(bytes: &[u8]) -> u64 {
    let mut crc = u64::MAX;
    for &b in bytes {
        crc = CRC64_TABLE[((crc ^ u64::from(b)) & 0xFF) as usize] ^ (crc >> 8);
    }
    !crc
}

/// The ECMA-182 polynomial, bit-reversed.
const CRC64_POLY_REFLECTED: u64 = 0xC96C_5795_D787_0F42;

const CRC64_TABLE: [u64; 256] = {
    let mut table = [0u64; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u64;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ CRC64_POLY_REFLECTED
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
};

/// Counts of everything the assembler saw or dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AssemblerStats {
    /// Packets offered.
    pub packets: u32,
    /// Packets rejected for their length (or format).
    pub packets_rejected: u32,
    /// Columns placed into the image.
    pub columns_placed: u32,
    /// Columns dropped: status not valid.
    pub columns_bad_status: u32,
    /// Columns dropped: measurement_id not below the column count.
    pub columns_bad_measurement_id: u32,
    /// Columns dropped: their column was already received in this frame.
    pub columns_duplicate: u32,
    /// Columns dropped: their frame_id is not the frame being assembled
    /// (inside a packet taken for that frame; also a frame_id jump). With
    /// the four drop counts above, every column of a taken packet is
    /// counted once: `columns_placed + columns_bad_status +
    /// columns_bad_measurement_id + columns_duplicate + columns_other_frame
    /// = columns_per_packet × (packets − packets_rejected)`.
    pub columns_other_frame: u32,
    /// Columns placed although their measurement_id went backwards.
    pub columns_out_of_order: u32,
    /// Columns whose encoder count disagrees with their measurement_id
    /// (other than [`AssemblerStats::columns_encoder_zero`]).
    pub columns_encoder_mismatch: u32,
    /// Frame changes whose frame_id was not the previous one plus 1.
    pub frame_id_jumps: u32,
    /// Packets dropped because their CRC did not match (counted in
    /// `packets_rejected` too).
    pub packets_bad_crc: u32,
    /// Columns outside the sensor's column window (azimuth window): not
    /// placed, and missing returns rather than losses.
    pub columns_outside_window: u32,
    /// Columns placed although their status is 0, tolerated as packets
    /// written by the Ouster SDK are: the packet's first column is valid
    /// and every other one's status is 0, and this column's measurement_id
    /// follows the first's in step.
    pub columns_status_tolerated: u32,
    /// Columns whose encoder count is 0 although their measurement_id is
    /// not (packets written by the Ouster SDK, firmware without an encoder
    /// field): placed by measurement_id, as every column is.
    pub columns_encoder_zero: u32,
    /// Columns placed although their frame_id is 0 while the packet's
    /// first column carries the frame's, tolerated as packets written by
    /// the Ouster SDK are: every column after the first has frame_id 0 and
    /// this column's measurement_id follows the first's in step.
    pub columns_frame_id_tolerated: u32,
    /// The highest measurement_id a column of a taken packet carried
    /// (placed or not): past the metadata's columns, it tells the
    /// stream's own column count.
    pub highest_measurement_id: u16,
}

/// The progress of a [`DonutAssembler`] besides its buffers, so that one
/// can be suspended and resumed over the same buffers (e.g. across C calls).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AssemblerState {
    frame: Option<u16>,
    last_column: Option<u16>,
    columns_in_frame: u32,
    columns_off_mode: u32,
    timing: FrameTiming,
    stats: AssemblerStats,
}

/// The timestamps of the lowest and highest measurement ids placed in the
/// current frame: how far apart the sensor's columns are in time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct FrameTiming {
    /// (measurement id, timestamp ns) of the lowest id placed.
    low: Option<(u16, u64)>,
    /// (measurement id, timestamp ns) of the highest id placed.
    high: Option<(u16, u64)>,
}

impl FrameTiming {
    fn place(&mut self, m: u16, t: u64) {
        if self.low.is_none_or(|(lm, _)| m < lm) {
            self.low = Some((m, t));
        }
        if self.high.is_none_or(|(hm, _)| m > hm) {
            self.high = Some((m, t));
        }
    }

    /// (ns, columns) between the lowest and highest id placed, where they
    /// are at least [`MIN_TIMED_COLUMNS`] apart and their timestamps rise
    /// (timestamps all 0, or going back, tell nothing).
    fn span(&self) -> Option<(u64, u32)> {
        let ((lm, lt), (hm, ht)) = (self.low?, self.high?);
        // A state resumed from elsewhere may hold any pair: no overflow.
        // (`then_some` would evaluate its argument even where the
        // timestamps go back: the difference is checked, not assumed.)
        let columns = u32::from(hm.saturating_sub(lm));
        let ns = ht.checked_sub(lt).filter(|&ns| ns > 0)?;
        (columns >= MIN_TIMED_COLUMNS).then_some((ns, columns))
    }
}

/// Columns between the lowest and highest measurement id of a frame
/// below which its timestamps are not compared with the mode's column
/// period (too few to tell a mode from the jitter of a clock).
pub const MIN_TIMED_COLUMNS: u32 = 32;

/// A frame's columns are off the mode's timing when they come more than
/// this many quarters of the mode's column period apart, or less than
/// the inverse: `3/4 ≤ measured / expected ≤ 4/3` fits. Lidar modes'
/// column periods differ by factors of 2 (1024×10 vs 2048×10 or 1024×20),
/// so the band catches a mode mismatch and no clock's jitter.
pub const TIMING_TOLERANCE_QUARTERS: u64 = 3;

impl AssemblerState {
    /// The counts accumulated so far.
    pub fn stats(&self) -> AssemblerStats {
        self.stats
    }
}

/// What [`DonutAssembler::push`] did with a packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Push {
    /// The packet's columns were taken into the current frame.
    Taken,
    /// The packet belongs to a new frame: it was not taken. Read the
    /// current frame out, then [`DonutAssembler::start_frame`] and push the
    /// packet again.
    NewFrame {
        /// frame_id of the finished frame.
        finished: u16,
        /// frame_id of the packet.
        next: u16,
    },
    /// The packet was rejected (counted in the stats).
    Rejected(PacketError),
}

/// The caller buffers of a [`DonutAssembler`]: `columns × beams` ranges and
/// reflectivities (`[column][beam]`) and a `columns / 32`-word (rounded up)
/// received-column mask; see [`AssemblerBuffers::sizes`].
#[derive(Debug)]
pub struct AssemblerBuffers<'a> {
    /// Ranges, mm.
    pub ranges: &'a mut [u32],
    /// Reflectivities.
    pub reflectivity: &'a mut [u16],
    /// One bit per column: received in this frame.
    pub received: &'a mut [u32],
}

impl AssemblerBuffers<'_> {
    /// Entries of (`ranges` and `reflectivity`, `received`) for `columns`
    /// columns of `format`'s beams.
    pub fn sizes(columns: u32, format: &PacketFormat) -> (usize, usize) {
        (
            columns as usize * format.beams() as usize,
            (columns as usize).div_ceil(32),
        )
    }
}

/// The columns an azimuth-windowed sensor sends: `first..=last`, wrapping
/// past the last column of the frame when `first > last` (as Ouster's
/// `column_window` does for a window across 0°).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnWindow {
    /// First column sent.
    pub first: u16,
    /// Last column sent (inclusive).
    pub last: u16,
}

impl ColumnWindow {
    /// Whether column `m` lies inside the window.
    #[inline]
    pub fn contains(&self, m: u16) -> bool {
        if self.first <= self.last {
            self.first <= m && m <= self.last
        } else {
            m >= self.first || m <= self.last
        }
    }

    /// How many columns column `m` lies outside the window of a
    /// `columns`-column frame, the shorter way round (0 inside it).
    pub fn distance(&self, m: u16, columns: u32) -> u32 {
        if self.contains(m) || columns == 0 {
            return 0;
        }
        let (m, first, last) = (u32::from(m), u32::from(self.first), u32::from(self.last));
        let before = (first + columns - m % columns) % columns;
        let after = (m % columns + columns - last) % columns;
        before.min(after)
    }

    /// Columns inside the window of a `columns`-column frame (both ends
    /// below `columns`).
    pub fn len(&self, columns: u32) -> u32 {
        let (first, last) = (u32::from(self.first), u32::from(self.last));
        if first <= last {
            last - first + 1
        } else {
            columns - first + last + 1
        }
    }

    /// Whether the window holds no column (never: it is inclusive).
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// A second-return image `[column][beam]` (ranges, mm, and
/// reflectivities) for a [`DonutAssembler`] of a dual-return profile.
#[derive(Debug)]
pub struct SecondReturnBuffers<'a> {
    /// Second-return ranges, mm.
    pub ranges: &'a mut [u32],
    /// Second-return reflectivities.
    pub reflectivity: &'a mut [u16],
}

/// Assembles one donut's range image `[column][beam]` from lidar packets,
/// in caller buffers.
#[derive(Debug)]
pub struct DonutAssembler<'a> {
    ranges: &'a mut [u32],
    reflectivity: &'a mut [u16],
    received: &'a mut [u32],
    second: Option<SecondReturnBuffers<'a>>,
    window: Option<ColumnWindow>,
    columns: u32,
    format: PacketFormat,
    /// Encoder ticks from one column to the next, where whole.
    ticks_per_column: Option<u32>,
    frame: Option<u16>,
    last_column: Option<u16>,
    columns_in_frame: u32,
    /// Columns of the current frame whose measurement id is past the
    /// mode's columns or whose encoder count is not the mode's.
    columns_off_mode: u32,
    /// The mode's frame period in ns (`1e9 / frequency`), where the frame's
    /// column timestamps are to be checked against it.
    frame_period_ns: Option<u32>,
    timing: FrameTiming,
    stats: AssemblerStats,
}

/// A frame contradicts the metadata's mode (the sensor streams another
/// `lidar_mode` in packets of the same size) when more than one in this
/// many of its expected columns carries a measurement id past the mode's
/// columns or an encoder count the mode does not give that column. Fewer
/// are single damaged columns: they are dropped or placed as before.
pub const MODE_CONTRADICTION_SHARE: u32 = 64;

/// Why an assembler could not be set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AssemblerError {
    /// The buffers do not match `columns × beams` (and `columns / 32` words),
    /// or there are no columns.
    BufferLength,
    /// The packet format is not valid.
    Format(PacketError),
    /// A second-return image was given for a profile without one, or its
    /// buffers do not match `columns × beams`.
    SecondReturn,
    /// A frame period of 0 ns was given to check the columns' timing by.
    FramePeriod,
    /// The column window reaches past the frame's columns.
    ColumnWindow {
        /// First column of the window.
        first: u16,
        /// Last column of the window.
        last: u16,
        /// Columns per frame.
        columns: u32,
    },
}

impl From<PacketError> for AssemblerError {
    fn from(e: PacketError) -> Self {
        AssemblerError::Format(e)
    }
}

impl fmt::Display for AssemblerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AssemblerError::BufferLength => {
                f.write_str("assembler buffers do not match columns × beams")
            }
            AssemblerError::Format(e) => e.fmt(f),
            AssemblerError::SecondReturn => f.write_str(
                "second-return buffers need a dual-return profile and columns × beams entries",
            ),
            AssemblerError::FramePeriod => f.write_str("a frame period must be above 0 ns"),
            AssemblerError::ColumnWindow {
                first,
                last,
                columns,
            } => write!(
                f,
                "column window {first}..={last} does not fit {columns} columns"
            ),
        }
    }
}

impl core::error::Error for AssemblerError {}

/// Encoder ticks per column of a `columns`-column frame, where the turn
/// divides into whole steps (a multiply checks the division, no `%`).
fn ticks_per_column(columns: u32) -> Option<u32> {
    let ticks = ENCODER_TICKS_PER_TURN.checked_div(columns)?;
    (ticks * columns == ENCODER_TICKS_PER_TURN).then_some(ticks)
}

/// Whether column `i` of a packet whose statuses follow the SDK's pattern
/// (a valid first column, every other status 0) is taken: its
/// measurement_id is the first's plus `i`. (A sensor's packet at the end of
/// its azimuth window can match the pattern when its first column alone is
/// inside; the columns outside then hold no returns and are placed as
/// columns without returns, counted here too.)
fn tolerated_status(first: &Column<'_>, col: &Column<'_>, i: usize) -> bool {
    i > 0 && usize::from(col.measurement_id()) == usize::from(first.measurement_id()) + i
}

/// The received-mask word and bit of column `m` (shifts and a mask).
#[inline]
fn received_bit(m: u16) -> (usize, u32) {
    (usize::from(m >> 5), 1u32 << (m & 31))
}

impl<'a> DonutAssembler<'a> {
    /// An assembler of `columns`-column frames of `format` packets into
    /// `buffers` (cleared). Beam `b` is taken from pixel
    /// [`PacketFormat::channel_of_beam`].
    pub fn new(
        buffers: AssemblerBuffers<'a>,
        columns: u32,
        format: &PacketFormat,
    ) -> Result<Self, AssemblerError> {
        let mut a = Self::resume(buffers, columns, format, AssemblerState::default())?;
        a.clear();
        Ok(a)
    }

    fn clear(&mut self) {
        self.ranges.fill(0);
        self.reflectivity.fill(0);
        self.received.fill(0);
        if let Some(s) = &mut self.second {
            s.ranges.fill(0);
            s.reflectivity.fill(0);
        }
        self.last_column = None;
        self.columns_in_frame = 0;
        self.columns_off_mode = 0;
        self.timing = FrameTiming::default();
    }

    /// Resumes an assembler over buffers it filled before, with the state
    /// [`DonutAssembler::state`] returned; the buffers are not cleared.
    pub fn resume(
        buffers: AssemblerBuffers<'a>,
        columns: u32,
        format: &PacketFormat,
        state: AssemblerState,
    ) -> Result<Self, AssemblerError> {
        let (n, words) = AssemblerBuffers::sizes(columns, format);
        let AssemblerBuffers {
            ranges,
            reflectivity,
            received,
        } = buffers;
        if columns == 0 || ranges.len() != n || reflectivity.len() != n || received.len() != words {
            return Err(AssemblerError::BufferLength);
        }
        Ok(DonutAssembler {
            ranges,
            reflectivity,
            received,
            second: None,
            window: None,
            columns,
            format: *format,
            ticks_per_column: ticks_per_column(columns),
            frame: state.frame,
            last_column: state.last_column,
            columns_in_frame: state.columns_in_frame,
            columns_off_mode: state.columns_off_mode,
            frame_period_ns: None,
            timing: state.timing,
            stats: state.stats,
        })
    }

    /// Keeps the second return of a dual-return profile in `buffers`
    /// (`columns × beams` each). Cleared when no frame is being assembled,
    /// kept as they are (like [`DonutAssembler::resume`]) otherwise.
    pub fn with_second_return(
        mut self,
        buffers: SecondReturnBuffers<'a>,
    ) -> Result<Self, AssemblerError> {
        let n = self.ranges.len();
        if !self.format.profile().is_dual()
            || buffers.ranges.len() != n
            || buffers.reflectivity.len() != n
        {
            return Err(AssemblerError::SecondReturn);
        }
        self.second = Some(buffers);
        if self.frame.is_none() && self.columns_in_frame == 0 {
            if let Some(s) = &mut self.second {
                s.ranges.fill(0);
                s.reflectivity.fill(0);
            }
        }
        Ok(self)
    }

    /// Takes only the columns of `window` (a windowed sensor's
    /// `column_window`): a frame is complete when every column inside it
    /// arrived; columns outside are counted in
    /// [`AssemblerStats::columns_outside_window`] and not placed.
    pub fn with_column_window(mut self, window: ColumnWindow) -> Result<Self, AssemblerError> {
        if u32::from(window.first) >= self.columns || u32::from(window.last) >= self.columns {
            return Err(AssemblerError::ColumnWindow {
                first: window.first,
                last: window.last,
                columns: self.columns,
            });
        }
        self.window = Some(window);
        Ok(self)
    }

    /// Checks each frame's column timestamps against a frame period of
    /// `period_ns` (the metadata mode's `1e9 / frequency`): a frame whose
    /// columns come at another pace ([`DonutAssembler::timing_contradicts_mode`])
    /// is of another lidar mode, never complete. What catches a profile
    /// without encoder counts streaming more columns per turn (its first
    /// `columns` measurement ids complete a frame before the ids past them
    /// arrive) or another frame rate. `period_ns` 0 is refused.
    pub fn with_frame_period_ns(mut self, period_ns: u32) -> Result<Self, AssemblerError> {
        if period_ns == 0 {
            return Err(AssemblerError::FramePeriod);
        }
        self.frame_period_ns = Some(period_ns);
        Ok(self)
    }

    /// The measured time between the current frame's lowest and highest
    /// measurement ids placed: (ns, columns), where they are at least
    /// [`MIN_TIMED_COLUMNS`] apart and their timestamps rise.
    pub fn column_span(&self) -> Option<(u64, u32)> {
        self.timing.span()
    }

    /// Whether the current frame's columns come at another pace than the
    /// mode's (outside `3/4…4/3` of `period / columns`; only with
    /// [`DonutAssembler::with_frame_period_ns`] and a
    /// [`DonutAssembler::column_span`]).
    pub fn timing_contradicts_mode(&self) -> bool {
        let (Some(period), Some((ns, columns))) = (self.frame_period_ns, self.timing.span()) else {
            return false;
        };
        // measured / expected = ns · self.columns / (columns · period).
        let measured = u128::from(ns) * u128::from(self.columns);
        let expected = u128::from(columns) * u128::from(period);
        let q = u128::from(TIMING_TOLERANCE_QUARTERS);
        let four = q + 1;
        measured * four < expected * q || measured * q > expected * four
    }

    /// The column window, if any.
    pub fn column_window(&self) -> Option<ColumnWindow> {
        self.window
    }

    /// Columns a complete frame has: the window's, or all.
    pub fn columns_expected(&self) -> u32 {
        self.window.map_or(self.columns, |w| w.len(self.columns))
    }

    /// The second-return range image `[column][beam]`, mm, where kept.
    pub fn second_ranges(&self) -> Option<&[u32]> {
        self.second.as_ref().map(|s| &*s.ranges)
    }

    /// The second-return reflectivity image `[column][beam]`, where kept.
    pub fn second_reflectivity(&self) -> Option<&[u16]> {
        self.second.as_ref().map(|s| &*s.reflectivity)
    }

    /// The state to [`DonutAssembler::resume`] from later.
    pub fn state(&self) -> AssemblerState {
        AssemblerState {
            frame: self.frame,
            last_column: self.last_column,
            columns_in_frame: self.columns_in_frame,
            columns_off_mode: self.columns_off_mode,
            timing: self.timing,
            stats: self.stats,
        }
    }

    /// The packet format read.
    pub fn format(&self) -> &PacketFormat {
        &self.format
    }

    /// Empties the image for the next frame (stats are kept).
    pub fn start_frame(&mut self) {
        self.clear();
        self.frame = None;
    }

    /// The frame being assembled, if any packet was taken.
    pub fn frame_id(&self) -> Option<u16> {
        self.frame
    }

    /// Columns received in the current frame.
    pub fn columns_received(&self) -> u32 {
        self.columns_in_frame
    }

    /// Whether every column of the current frame arrived (every column
    /// inside the column window, where there is one) and the frame does
    /// not contradict the mode ([`DonutAssembler::contradicts_mode`]).
    pub fn is_complete(&self) -> bool {
        self.columns_in_frame == self.columns_expected() && !self.contradicts_mode()
    }

    /// Columns of the current frame whose measurement id is past the
    /// mode's columns or whose encoder count is not the one the mode gives
    /// their measurement id.
    pub fn columns_off_mode(&self) -> u32 {
        self.columns_off_mode
    }

    /// Whether the current frame is of another mode than the assembler's
    /// (more than 1 in [`MODE_CONTRADICTION_SHARE`] of its expected
    /// columns off the mode, or its columns' timing off the mode's:
    /// [`DonutAssembler::timing_contradicts_mode`]): such a frame is never
    /// complete.
    pub fn contradicts_mode(&self) -> bool {
        u64::from(self.columns_off_mode) * u64::from(MODE_CONTRADICTION_SHARE)
            > u64::from(self.columns_expected())
            || self.timing_contradicts_mode()
    }

    /// The range image `[column][beam]`, mm (0 where nothing arrived).
    pub fn ranges(&self) -> &[u32] {
        self.ranges
    }

    /// The reflectivity image `[column][beam]`.
    pub fn reflectivity(&self) -> &[u16] {
        self.reflectivity
    }

    /// Counts so far.
    pub fn stats(&self) -> AssemblerStats {
        self.stats
    }

    /// Offers one packet. Columns of the current frame are placed by
    /// measurement_id; see [`Push`].
    pub fn push(&mut self, bytes: &[u8]) -> Push {
        let format = self.format;
        let packet = match LidarPacket::new_checked(bytes, &format) {
            Ok(p) => p,
            Err(e) => {
                self.stats.packets += 1;
                self.stats.packets_rejected += 1;
                return Push::Rejected(e);
            }
        };
        if format.checks_crc() {
            if let Err(e) = packet.check_crc() {
                self.stats.packets += 1;
                self.stats.packets_rejected += 1;
                self.stats.packets_bad_crc += 1;
                return Push::Rejected(e);
            }
        }
        // The frame is decided by the first valid column.
        if let (Some(current), Some(first)) = (self.frame, packet.columns().find(|c| c.is_valid()))
        {
            let next = first.frame_id();
            if next != current {
                if next != current.wrapping_add(1) {
                    self.stats.frame_id_jumps += 1;
                }
                return Push::NewFrame {
                    finished: current,
                    next,
                };
            }
        }
        self.stats.packets += 1;
        let beams = format.beams() as usize;
        let first = packet.column(0);
        // The SDK's pattern: a valid first column, every other status 0.
        let status_in_first_only =
            first.is_valid() && packet.columns().skip(1).all(|c| c.status() == 0);
        // The SDK's other pattern: the frame_id in the first column only.
        let frame_in_first_only = first.is_valid()
            && first.frame_id() != 0
            && packet.columns().skip(1).all(|c| c.frame_id() == 0);
        for (i, col) in packet.columns().enumerate() {
            if let Some(w) = self.window {
                if !w.contains(col.measurement_id()) {
                    self.stats.columns_outside_window += 1;
                    continue;
                }
            }
            let mut frame_id = col.frame_id();
            if !col.is_valid() {
                if !(status_in_first_only && tolerated_status(&first, &col, i)) {
                    self.stats.columns_bad_status += 1;
                    continue;
                }
                // Written with the first column's status: its frame too.
                self.stats.columns_status_tolerated += 1;
                frame_id = first.frame_id();
            }
            if frame_in_first_only && frame_id == 0 && tolerated_status(&first, &col, i) {
                // Written with the first column's frame_id: its frame.
                self.stats.columns_frame_id_tolerated += 1;
                frame_id = first.frame_id();
            }
            if self.frame.is_none() {
                self.frame = Some(frame_id);
            }
            if Some(frame_id) != self.frame {
                // A column of another frame inside this packet.
                self.stats.frame_id_jumps += 1;
                self.stats.columns_other_frame += 1;
                continue;
            }
            let m = col.measurement_id();
            self.stats.highest_measurement_id = self.stats.highest_measurement_id.max(m);
            if u32::from(m) >= self.columns {
                self.stats.columns_bad_measurement_id += 1;
                self.columns_off_mode += 1;
                continue;
            }
            let (word, bit) = received_bit(m);
            if self.received[word] & bit != 0 {
                self.stats.columns_duplicate += 1;
                continue;
            }
            if let Some(last) = self.last_column {
                if m < last {
                    self.stats.columns_out_of_order += 1;
                }
            }
            if let (Some(step), Some(encoder)) = (self.ticks_per_column, col.encoder_count()) {
                // m < columns, so m · step < 90112: no overflow.
                if encoder == 0 && m != 0 {
                    self.stats.columns_encoder_zero += 1;
                } else if encoder != u32::from(m) * step {
                    self.stats.columns_encoder_mismatch += 1;
                    self.columns_off_mode += 1;
                }
            }
            self.received[word] |= bit;
            self.last_column = Some(m);
            self.timing.place(m, col.timestamp_ns());
            self.columns_in_frame += 1;
            self.stats.columns_placed += 1;
            let cells = usize::from(m) * beams..(usize::from(m) + 1) * beams;
            let layout = format.layout();
            col.return_into(
                &layout.first,
                &mut self.ranges[cells.clone()],
                &mut self.reflectivity[cells.clone()],
            );
            if let Some(s) = &mut self.second {
                match &layout.second {
                    Some(second) => col.return_into(
                        second,
                        &mut s.ranges[cells.clone()],
                        &mut s.reflectivity[cells],
                    ),
                    None => {
                        s.ranges[cells.clone()].fill(0);
                        s.reflectivity[cells].fill(0);
                    }
                }
            }
        }
        Push::Taken
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_column_read_whole_gives_every_field_read_alone() {
        // Every profile, every pixel count, packed and strided channel
        // maps, pseudo-random bytes: the assembler's one-pass read of a
        // column equals range_mm / reflectivity (and the second return's
        // accessors) pixel by pixel.
        let mut bytes = [0u8; 65536];
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for b in bytes.iter_mut() {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *b = (x >> 24) as u8;
        }
        for profile in Profile::ALL {
            for pixels in PIXELS_PER_COLUMN {
                for (offset, stride) in [(0, 1), (1, 2), (3, 4)] {
                    let channels = ChannelMap {
                        beams: ((pixels - offset - 1) / stride + 1) as u32,
                        offset,
                        stride,
                    };
                    let Ok(f) = PacketFormat::new(profile, pixels, COLUMNS_PER_PACKET, channels)
                    else {
                        continue;
                    };
                    let b = f.beams() as usize;
                    let packet = LidarPacket::new_checked(&bytes[..f.packet_bytes()], &f).unwrap();
                    let returns = [Some(f.layout().first), f.layout().second];
                    for col in packet.columns() {
                        for (k, r) in returns.iter().enumerate() {
                            let Some(r) = r else { continue };
                            let (mut ranges, mut refl) = ([0u32; 128], [0u16; 128]);
                            col.return_into(r, &mut ranges[..b], &mut refl[..b]);
                            for beam in 0..b {
                                let p = f.channel_of_beam(beam as u32);
                                let (range, reflectivity) = if k == 0 {
                                    (col.range_mm(p), col.reflectivity(p))
                                } else {
                                    (
                                        col.second_range_mm(p).unwrap(),
                                        col.second_reflectivity(p).unwrap(),
                                    )
                                };
                                assert_eq!(ranges[beam], range, "{profile:?} {pixels} {beam}");
                                assert_eq!(refl[beam], reflectivity, "{profile:?} {pixels} {beam}");
                            }
                        }
                    }
                }
            }
        }
    }

    const N: usize = 16;
    const SIZE: usize = LEGACY_LAYOUT.packet_bytes(N, COLUMNS_PER_PACKET);
    const COLUMN: usize = LEGACY_LAYOUT.column_bytes(N);

    fn legacy(pixels: usize) -> PacketFormat {
        PacketFormat::packed(Profile::Legacy, pixels).unwrap()
    }

    /// A packet of 16 valid columns starting at `first`, range = 1000·col + beam.
    fn packet(frame: u16, first: u16) -> [u8; SIZE] {
        let mut b = [0u8; SIZE];
        for c in 0..16 {
            let at = c * COLUMN;
            let m = first + c as u16;
            b[at + 8..at + 10].copy_from_slice(&m.to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&frame.to_le_bytes());
            b[at + 12..at + 16].copy_from_slice(&(u32::from(m) * 352).to_le_bytes());
            for p in 0..N {
                let px = at + 16 + 12 * p;
                let r = 0xFFF0_0000 | (u32::from(m) * 100 + p as u32);
                b[px..px + 4].copy_from_slice(&r.to_le_bytes());
                b[px + 4..px + 6].copy_from_slice(&(p as u16 + 7).to_le_bytes());
            }
            let st = at + 16 + 12 * N;
            b[st..st + 4].copy_from_slice(&STATUS_VALID.to_le_bytes());
        }
        b
    }

    #[test]
    fn legacy_reflectivity_is_the_low_byte_as_the_sdk_reads_it() {
        // fw 1.x fills the whole u16 word at +4 (11704 = 0x2DB8 on a real
        // unit); the SDK's legacy table reads 8 bits at bit 32: 184.
        let mut b = packet(5, 0);
        let px = 16 + 12 * 3;
        b[px + 4..px + 6].copy_from_slice(&11704u16.to_le_bytes());
        let f = legacy(N);
        let view = LidarPacket::new_checked(&b[..], &f).unwrap();
        let col = view.column(0);
        assert_eq!(col.reflectivity(3), 184);
        assert_eq!(col.reflectivity(2), 9);
    }

    #[test]
    fn sizes_match_the_format() {
        let sizes = [16, 32, 64, 128].map(|n| legacy(n).packet_bytes());
        assert_eq!(sizes, [3392, 6464, 12608, 24896]);
        let f = legacy(64);
        assert_eq!(f.column_bytes(), 16 + 12 * 64 + 4);
        assert_eq!(f.column_offset(3), 3 * f.column_bytes());
        assert_eq!(f.pixel_offset(2), 16 + 24);
        assert_eq!(f.column_footer_offset(), 16 + 12 * 64);
        let r = PacketFormat::packed(Profile::Rng19Rfl8Sig16Nir16, 16).unwrap();
        assert_eq!(r.packet_bytes(), 64 + 16 * (12 + 12 * 16));
        // Sensor ids lie inside the packet header of every profile.
        for p in Profile::ALL {
            let l = p.layout();
            for id in [l.init_id, l.serial_number].into_iter().flatten() {
                assert!(id.end() <= l.packet_header.end(), "{p}");
            }
            assert_eq!(l.init_id.is_some(), l.serial_number.is_some(), "{p}");
        }
        assert_eq!(r.column_offset(0), 32);
    }

    #[test]
    fn formats_are_validated_without_overflow() {
        let map = ChannelMap::packed(16);
        assert_eq!(
            PacketFormat::new(Profile::Legacy, 24, 16, map),
            Err(PacketError::UnsupportedPixelsPerColumn { pixels: 24 })
        );
        for columns in [0, 3, 12, 128, usize::MAX] {
            assert_eq!(
                PacketFormat::new(Profile::Legacy, 16, columns, map),
                Err(PacketError::UnsupportedColumnsPerPacket { columns })
            );
        }
        let bad = |beams, offset, stride| {
            PacketFormat::new(
                Profile::Legacy,
                64,
                16,
                ChannelMap {
                    beams,
                    offset,
                    stride,
                },
            )
        };
        for (beams, offset, stride) in [
            (0, 0, 1),
            (16, 0, 0),
            (16, 3, 5),
            (16, 64, 1),
            (2, usize::MAX, 1),
            (2, 1, usize::MAX),
            (u32::MAX, 0, 2),
            (u32::MAX, usize::MAX, usize::MAX),
        ] {
            assert_eq!(
                bad(beams, offset, stride),
                Err(PacketError::ChannelMap {
                    beams,
                    offset,
                    stride,
                    pixels: 64
                }),
                "{beams} {offset} {stride}"
            );
        }
        let f = bad(16, 3, 4).unwrap();
        assert_eq!(f.channel_of_beam(15), 63);
        // One beam needs no stride room.
        assert!(bad(1, 63, usize::MAX).is_ok());
        assert_eq!(
            Profile::from_name("RNG19_RFL8_SIG16_NIR16"),
            Some(Profile::Rng19Rfl8Sig16Nir16)
        );
        assert_eq!(Profile::from_name("LEGACY"), Some(Profile::Legacy));
        assert_eq!(
            Profile::from_name("RNG15_RFL8_NIR8"),
            Some(Profile::Rng15Rfl8Nir8)
        );
    }

    /// The per-packet index arithmetic uses masks and shifts; on the edge
    /// values it equals the `%` and `/` it replaces.
    #[test]
    fn masks_equal_the_remainders_they_replace() {
        let edges = |n: usize| [0, 1, n - 1, n, n + 1, 2 * n - 1, usize::MAX - 1, usize::MAX];
        for pixels in PIXELS_PER_COLUMN {
            let f = legacy(pixels);
            for p in edges(pixels) {
                assert_eq!(f.pixel_offset(p), 16 + PIXEL_BYTES * (p % pixels), "{p}");
                let g = PacketFormat::packed(Profile::Rng15Rfl8Nir8, pixels).unwrap();
                assert_eq!(g.pixel_offset(p), 12 + 4 * (p % pixels), "{p}");
            }
        }
        for columns in [1, 2, 8, 16, 64] {
            let f =
                PacketFormat::new(Profile::Legacy, 16, columns, ChannelMap::packed(16)).unwrap();
            for i in edges(columns) {
                assert_eq!(f.column_offset(i), (i % columns) * f.column_bytes(), "{i}");
            }
        }
        for m in [0u16, 1, 31, 32, 33, 63, 64, 8191, u16::MAX - 1, u16::MAX] {
            let (word, bit) = received_bit(m);
            assert_eq!(word, usize::from(m) / 32);
            assert_eq!(bit, 1u32 << (m % 32));
        }
        for columns in [
            0u32,
            1,
            3,
            7,
            11,
            256,
            512,
            1000,
            1024,
            2048,
            4096,
            8192,
            16384,
            90_112,
            90_113,
            u32::MAX,
        ] {
            let expected = (columns != 0 && ENCODER_TICKS_PER_TURN % columns == 0)
                .then(|| ENCODER_TICKS_PER_TURN / columns);
            assert_eq!(ticks_per_column(columns), expected, "{columns}");
        }
    }

    #[test]
    fn views_are_checked() {
        let p = packet(3, 32);
        let f = legacy(16);
        assert_eq!(
            LidarPacket::new_checked(&p[..100], &f).unwrap_err(),
            PacketError::WrongLength {
                expected: 3392,
                got: 100
            }
        );
        assert!(LidarPacket::new_checked(&p, &legacy(32)).is_err());
        let v = LidarPacket::new_checked(&p, &f).unwrap();
        let c = v.column(2);
        assert_eq!(c.measurement_id(), 34);
        assert_eq!(c.frame_id(), 3);
        assert_eq!(c.encoder_count(), Some(34 * 352));
        assert!(c.is_valid());
        // The range is masked to 20 bits.
        assert_eq!(c.range_mm(5), 3405);
        assert_eq!(c.reflectivity(5), 12);
        // Indices wrap: column 18 is column 2, pixel 21 is pixel 5.
        assert_eq!(v.column(18).measurement_id(), 34);
        assert_eq!(c.range_mm(21), 3405);
    }

    fn buffers<'a>(r: &'a mut [u32], f: &'a mut [u16], m: &'a mut [u32]) -> AssemblerBuffers<'a> {
        AssemblerBuffers {
            ranges: r,
            reflectivity: f,
            received: m,
        }
    }

    fn assembler<'a>(r: &'a mut [u32], f: &'a mut [u16], m: &'a mut [u32]) -> DonutAssembler<'a> {
        DonutAssembler::new(buffers(r, f, m), 256, &legacy(16)).unwrap()
    }

    #[test]
    fn assembles_a_frame_and_detects_the_next() {
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m);
        for k in 0..16 {
            assert_eq!(a.push(&packet(9, 16 * k)), Push::Taken);
        }
        assert!(a.is_complete());
        assert_eq!(a.ranges()[17 * 16 + 3], 1703);
        assert_eq!(
            a.push(&packet(10, 0)),
            Push::NewFrame {
                finished: 9,
                next: 10
            }
        );
        a.start_frame();
        assert_eq!(a.push(&packet(10, 0)), Push::Taken);
        assert_eq!(a.columns_received(), 16);
        // Suspend and resume over the same buffers.
        let state = a.state();
        let _ = a;
        let mut a =
            DonutAssembler::resume(buffers(&mut r, &mut f, &mut m), 256, &legacy(16), state)
                .unwrap();
        assert_eq!(a.columns_received(), 16);
        assert_eq!(a.push(&packet(10, 16)), Push::Taken);
        assert_eq!(a.columns_received(), 32);
        assert_eq!(a.ranges()[3 * 16], 300);
        let s = a.stats();
        assert_eq!(s.columns_placed, 16 * 18);
        assert_eq!(s.frame_id_jumps, 0);
        // Encoder 352 ticks per column matches 256 columns.
        assert_eq!(s.columns_encoder_mismatch, 0);
    }

    /// A frame whose columns carry another mode's encoder counts (a
    /// 512-column stream read as 256 columns, same packet size) is never
    /// complete; a few damaged columns (at most 1 in 64) do not refuse it.
    #[test]
    fn a_frame_of_another_mode_is_never_complete() {
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        for off in [4u32, 5, 256] {
            let mut a = assembler(&mut r, &mut f, &mut m);
            let mut changed = 0;
            for k in 0..16 {
                let mut p = packet(9, 16 * k);
                for c in 0..16 {
                    let mid = 16 * k + c;
                    if changed < off && mid != 0 {
                        // 176 ticks per column: the 512-column encoder step.
                        let at = c as usize * COLUMN + 12;
                        p[at..at + 4].copy_from_slice(&(u32::from(mid) * 176).to_le_bytes());
                        changed += 1;
                    }
                }
                assert_eq!(a.push(&p), Push::Taken);
            }
            assert_eq!(a.columns_received(), 256);
            assert_eq!(a.columns_off_mode(), off.min(255));
            // 4 of 256 is 1 in 64: still the mode's frame.
            assert_eq!(a.contradicts_mode(), off > 4, "{off}");
            assert_eq!(a.is_complete(), off <= 4, "{off}");
            a.start_frame();
            assert_eq!(a.columns_off_mode(), 0);
        }
    }

    #[test]
    fn problems_are_counted_not_fatal() {
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m);
        let good = packet(1, 0);
        assert!(matches!(a.push(&good[..SIZE - 1]), Push::Rejected(_)));
        let mut bad = packet(1, 16);
        let st = 16 + 12 * N;
        bad[st] = 0; // column 16 invalid
        let mid = COLUMN + 8;
        bad[mid..mid + 2].copy_from_slice(&999u16.to_le_bytes()); // column 1: bad id
        bad[2 * COLUMN + 12] ^= 1; // column 2: encoder off
        assert_eq!(a.push(&bad), Push::Taken);
        assert_eq!(a.push(&good), Push::Taken);
        assert_eq!(a.push(&good), Push::Taken); // duplicates
        let s = a.stats();
        assert_eq!(s.packets, 4);
        assert_eq!(s.packets_rejected, 1);
        assert_eq!(s.columns_bad_status, 1);
        assert_eq!(s.columns_bad_measurement_id, 1);
        assert_eq!(s.columns_encoder_mismatch, 1);
        assert_eq!(s.columns_out_of_order, 1); // one step backwards, 31 → 0
        assert_eq!(s.columns_duplicate, 16);
        assert_eq!(a.columns_received(), 14 + 16);
        // Columns never received stay empty.
        assert_eq!(a.ranges()[16 * 16], 0);
        assert!(!a.is_complete());
        // A frame_id jump is counted.
        assert!(matches!(a.push(&packet(5, 32)), Push::NewFrame { .. }));
        assert_eq!(a.stats().frame_id_jumps, 1);
    }

    /// Packets as the Ouster SDK writes them: the status word in the first
    /// column only, encoder counts 0. They assemble by measurement_id and
    /// what was tolerated is counted; columns a sensor left out (status 0,
    /// no return) are still not taken.
    #[test]
    fn sdk_written_packets_assemble_and_are_counted() {
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m);
        for k in 0..16u16 {
            let mut p = packet(4, 16 * k);
            for c in 0..16 {
                let at = c * COLUMN;
                p[at + 12..at + 16].fill(0); // encoder 0
                if c > 0 {
                    let st = at + 16 + 12 * N;
                    p[st..st + 4].fill(0); // status only in column 0
                }
            }
            assert_eq!(a.push(&p), Push::Taken);
        }
        assert!(a.is_complete());
        assert_eq!(a.ranges()[17 * 16 + 3], 1703);
        let s = a.stats();
        assert_eq!(s.columns_status_tolerated, 16 * 15);
        assert_eq!(s.columns_bad_status, 0);
        // Column 0 of the frame has encoder 0 rightly.
        assert_eq!(s.columns_encoder_zero, 16 * 16 - 1);
        assert_eq!(s.columns_encoder_mismatch, 0);

        // A sensor's packet at the edge of its azimuth window: columns 8..16
        // with status 0 and no return are left out, not tolerated.
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m);
        let mut p = packet(4, 0);
        for c in 8..16 {
            let at = c * COLUMN;
            p[at + 16..at + 16 + 12 * N + 4].fill(0);
        }
        // And one status-0 column whose measurement_id is out of step.
        let at = 3 * COLUMN;
        p[at + 16 + 12 * N..at + 20 + 12 * N].fill(0);
        p[at + 8..at + 10].copy_from_slice(&200u16.to_le_bytes());
        assert_eq!(a.push(&p), Push::Taken);
        assert_eq!(a.columns_received(), 7);
        assert_eq!(a.stats().columns_bad_status, 9);
        assert_eq!(a.stats().columns_status_tolerated, 0);
    }

    #[test]
    fn rng19_packets_are_read() {
        let profile = Profile::Rng19Rfl8Sig16Nir16;
        let format = PacketFormat::packed(profile, 16).unwrap();
        let mut b = [0u8; 64 + 16 * (12 + 12 * 16)];
        assert_eq!(format.packet_bytes(), b.len());
        b[2..4].copy_from_slice(&77u16.to_le_bytes()); // frame_id
        for c in 0..16 {
            let at = format.column_offset(c);
            assert_eq!(at, 32 + c * (12 + 12 * 16));
            b[at + 8..at + 10].copy_from_slice(&(c as u16 + 32).to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&u16::from(c != 5).to_le_bytes());
            for p in 0..16 {
                let px = at + 12 + 12 * p;
                let r = 0xFFF8_0000 | (1000 * c as u32 + p as u32);
                b[px..px + 4].copy_from_slice(&r.to_le_bytes());
                b[px + 4] = 200;
            }
        }
        b[4..7].copy_from_slice(&[0xFC, 0xDF, 0x52]); // init_id
        b[7..12].copy_from_slice(&122_150_000_150u64.to_le_bytes()[..5]); // prod_sn
        let v = LidarPacket::new_checked(&b, &format).unwrap();
        assert_eq!(v.init_id(), Some(5_431_292));
        assert_eq!(v.serial_number(), Some(122_150_000_150));
        let legacy_packet = packet(1, 0);
        let legacy_format = legacy(16);
        let legacy_view = LidarPacket::new_checked(&legacy_packet, &legacy_format).unwrap();
        assert_eq!(
            (legacy_view.init_id(), legacy_view.serial_number()),
            (None, None)
        );
        let c = v.column(3);
        assert_eq!((c.measurement_id(), c.frame_id()), (35, 77));
        assert_eq!(c.range_mm(4), 3004); // 19 bits
        assert_eq!(c.reflectivity(4), 200);
        assert_eq!(c.encoder_count(), None);
        assert!(!v.column(5).is_valid());
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &format).unwrap();
        assert_eq!(a.push(&b), Push::Taken);
        assert_eq!(a.frame_id(), Some(77));
        assert_eq!(a.columns_received(), 15);
        assert_eq!(a.stats().columns_bad_status, 1);
        assert!(matches!(a.push(&b[..100]), Push::Rejected(_)));
        // Suspended and resumed, it still reads this profile.
        let state = a.state();
        let _ = a;
        let mut a =
            DonutAssembler::resume(buffers(&mut r, &mut f, &mut m), 256, &format, state).unwrap();
        assert_eq!(a.push(&b), Push::Taken);
        assert_eq!(a.stats().columns_bad_status, 2);
        assert_eq!(a.stats().packets_rejected, 1);
    }

    #[test]
    fn old_64_channel_packets_map_every_fourth_channel() {
        let mut r = [0u32; 256 * 16];
        let mut f = [0u16; 256 * 16];
        let mut m = [0u32; 8];
        let map = ChannelMap {
            beams: 16,
            offset: 3,
            stride: 4,
        };
        let format = PacketFormat::new(Profile::Legacy, 64, 16, map).unwrap();
        let mut a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &format).unwrap();
        let mut b = [0u8; LEGACY_LAYOUT.packet_bytes(64, 16)];
        for c in 0..16 {
            let at = format.column_offset(c);
            b[at + 8..at + 10].copy_from_slice(&(c as u16).to_le_bytes());
            for p in 0..64 {
                let px = at + format.pixel_offset(p);
                b[px..px + 4].copy_from_slice(&(p as u32 + 1).to_le_bytes());
            }
            let st = at + format.column_footer_offset();
            b[st..st + 4].copy_from_slice(&STATUS_VALID.to_le_bytes());
        }
        assert_eq!(a.push(&b), Push::Taken);
        // Beam 2 is channel 3 + 4·2 = 11, whose range is 12.
        assert_eq!(a.ranges()[2], 12);
        // Encoder counts left 0: counted as such, not as mismatches.
        assert_eq!(a.stats().columns_encoder_zero, 15);
        assert_eq!(a.stats().columns_encoder_mismatch, 0);
        let mut small = [0u32; 10];
        assert_eq!(
            DonutAssembler::new(buffers(&mut small, &mut f, &mut m), 256, &legacy(16)).unwrap_err(),
            AssemblerError::BufferLength
        );
        assert_eq!(
            DonutAssembler::new(buffers(&mut r, &mut f, &mut m[..7]), 256, &legacy(16))
                .unwrap_err(),
            AssemblerError::BufferLength
        );
        assert_eq!(
            DonutAssembler::new(buffers(&mut [], &mut [], &mut []), 0, &legacy(16)).unwrap_err(),
            AssemblerError::BufferLength
        );
    }

    /// A packet of `profile` (16 pixels, 16 columns from `first`) whose
    /// every pixel holds raw range `0x7000 | 10·col + pixel` in both
    /// returns, reflectivity 9 / 5 and near-infrared 0x21; all columns valid.
    fn profile_packet(profile: Profile, frame: u16, first: u16) -> ([u8; 4352], PacketFormat) {
        let format = PacketFormat::packed(profile, 16).unwrap();
        let l = format.layout();
        let mut b = [0u8; 4352];
        let put = |b: &mut [u8], at: usize, r: ByteRange, v: u64| {
            for k in 0..r.len {
                b[at + r.offset + k] = (v >> (8 * k)) as u8;
            }
        };
        if let FieldPlace::PacketHeader(r) = l.frame_id {
            put(&mut b, 0, r, u64::from(frame));
        }
        put(&mut b, 0, l.init_id.unwrap(), 0xABCDEF);
        put(&mut b, 0, l.serial_number.unwrap(), 122_247_000_785);
        for c in 0..16 {
            let at = format.column_offset(c);
            put(&mut b, at, l.measurement_id, u64::from(first) + c as u64);
            if let FieldPlace::ColumnHeader(r) = l.status {
                put(&mut b, at, r, 1);
            }
            for p in 0..16 {
                let px = at + format.pixel_offset(p);
                let raw = 0x7000 | (10 * c as u64 + p as u64);
                put(&mut b, px, l.first.range, raw);
                put(&mut b, px, l.first.reflectivity, 9);
                put(&mut b, px, l.near_infrared.unwrap(), 0x21);
                if let Some(s) = l.second {
                    put(&mut b, px, s.range, raw + 1);
                    put(&mut b, px, s.reflectivity, 5);
                }
            }
        }
        let n = format.packet_bytes();
        if let Some(r) = l.crc {
            let footer = n - l.packet_footer_bytes;
            let crc = crc64(&b[..footer + r.offset]);
            put(&mut b, footer, r, crc);
        }
        (b, format)
    }

    #[test]
    fn crc64_is_the_xz_crc() {
        // The published check value of CRC-64/XZ.
        assert_eq!(crc64(b"123456789"), 0x995D_C9BB_DF19_39FA);
        assert_eq!(crc64(b""), 0);
    }

    #[test]
    fn every_profile_has_the_sdk_sizes() {
        // Packet sizes of 16 pixels, 16 columns, as the Ouster SDK's
        // PacketFormat gives them.
        let sizes = Profile::ALL.map(|p| PacketFormat::packed(p, 16).unwrap().packet_bytes());
        assert_eq!(
            sizes,
            [3392, 3328, 1280, 4352, 2304, 2304, 5376, 2304, 3328, 1280, 4352, 4352, 5376]
        );
        let big = PacketFormat::packed(Profile::Rng15Rfl8Nir8, 128).unwrap();
        assert_eq!(big.packet_bytes(), 8448);
        let fusa = PacketFormat::packed(Profile::FusaRng15Rfl8Nir8Dual, 128).unwrap();
        assert_eq!(fusa.packet_bytes(), 16640);
        for p in Profile::ALL {
            assert_eq!(Profile::from_name(p.name()), Some(p));
            let dual = p.name().ends_with("_DUAL") || p == Profile::FiveWordPixel;
            assert_eq!(p.is_dual(), dual, "{p}");
        }
        assert_eq!(
            Profile::from_name("RNG15_RFL8_WIN8"),
            Some(Profile::Rng15Rfl8Win8)
        );
        assert_eq!(Profile::from_name("RNG15_RFL8_NIR8_DUAL_X"), None);
    }

    #[test]
    fn low_bandwidth_and_dual_packets_are_decoded() {
        for profile in [
            Profile::Rng15Rfl8Nir8,
            Profile::Rng19Rfl8Sig16Nir16Dual,
            Profile::Rng15Rfl8Nir8Dual,
            Profile::FusaRng15Rfl8Nir8Dual,
        ] {
            let (b, format) = profile_packet(profile, 300, 32);
            let v = LidarPacket::new_checked(&b[..format.packet_bytes()], &format).unwrap();
            assert_eq!(v.init_id(), Some(0xABCDEF), "{profile}");
            assert_eq!(v.serial_number(), Some(122_247_000_785), "{profile}");
            let c = v.column(3);
            assert_eq!((c.measurement_id(), c.frame_id()), (35, 300), "{profile}");
            assert!(c.is_valid());
            let raw = 0x7000 + 34;
            let rng15 = format.layout().first.range_shift == 3;
            // RNG15 counts 8 mm units; the RNG19 fields are mm.
            let mm = if rng15 { raw * 8 } else { raw };
            assert_eq!(c.range_mm(4), mm, "{profile}");
            assert_eq!(c.reflectivity(4), 9, "{profile}");
            let nir = if rng15 { 0x210 } else { 0x21 };
            assert_eq!(c.ambient(4), Some(nir), "{profile}");
            assert_eq!(c.signal(4).is_some(), !rng15, "{profile}");
            if profile.is_dual() {
                let mm2 = if rng15 { (raw + 1) * 8 } else { raw + 1 };
                assert_eq!(c.second_range_mm(4), Some(mm2), "{profile}");
                assert_eq!(c.second_reflectivity(4), Some(5), "{profile}");
            } else {
                assert_eq!(c.second_range_mm(4), None);
            }
            // The CRC: right where it is carried, absent in the FUSA header.
            assert_eq!(v.check_crc(), Ok(()));
            assert_eq!(
                v.carried_crc().is_some(),
                profile != Profile::FusaRng15Rfl8Nir8Dual
            );
        }
    }

    #[test]
    fn a_bad_crc_drops_the_packet_when_checked() {
        let (mut b, format) = profile_packet(Profile::Rng15Rfl8Nir8, 7, 0);
        let n = format.packet_bytes();
        let checked = format.with_crc_check(true);
        assert!(checked.checks_crc());
        // The FUSA header has no CRC: nothing to check.
        let fusa = PacketFormat::packed(Profile::FusaRng15Rfl8Nir8Dual, 16).unwrap();
        assert!(!fusa.with_crc_check(true).checks_crc());
        b[100] ^= 0x40;
        let v = LidarPacket::new_checked(&b[..n], &checked).unwrap();
        assert!(matches!(v.check_crc(), Err(PacketError::BadCrc { .. })));
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &checked).unwrap();
        assert!(matches!(
            a.push(&b[..n]),
            Push::Rejected(PacketError::BadCrc { .. })
        ));
        assert_eq!(a.stats().packets_bad_crc, 1);
        assert_eq!(a.stats().packets_rejected, 1);
        assert_eq!(a.columns_received(), 0);
        b[100] ^= 0x40;
        assert_eq!(a.push(&b[..n]), Push::Taken);
        assert_eq!(a.columns_received(), 16);
        // Unchecked, the damaged packet is taken.
        b[100] ^= 0x40;
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &format).unwrap();
        assert_eq!(a.push(&b[..n]), Push::Taken);
        assert_eq!(a.stats().packets_bad_crc, 0);
    }

    #[test]
    fn the_second_return_is_kept_in_its_image() {
        let (b, format) = profile_packet(Profile::Rng19Rfl8Sig16Nir16Dual, 1, 16);
        let n = format.packet_bytes();
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let (mut r2, mut f2) = ([7u32; 256 * 16], [7u16; 256 * 16]);
        let a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &format).unwrap();
        let mut a = a
            .with_second_return(SecondReturnBuffers {
                ranges: &mut r2,
                reflectivity: &mut f2,
            })
            .unwrap();
        // Cleared: no frame was being assembled.
        assert_eq!(a.second_ranges().unwrap()[0], 0);
        assert_eq!(a.push(&b[..n]), Push::Taken);
        let at = 17 * 16 + 2; // column 17 (block 1), beam 2
        assert_eq!(a.ranges()[at], 0x7000 + 12);
        assert_eq!(a.second_ranges().unwrap()[at], 0x7000 + 13);
        assert_eq!(a.second_reflectivity().unwrap()[at], 5);
        // A single-return profile has no second image.
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let (mut r2, mut f2) = ([0u32; 256 * 16], [0u16; 256 * 16]);
        let a = DonutAssembler::new(buffers(&mut r, &mut f, &mut m), 256, &legacy(16)).unwrap();
        let second = SecondReturnBuffers {
            ranges: &mut r2,
            reflectivity: &mut f2,
        };
        assert_eq!(
            a.with_second_return(second).unwrap_err(),
            AssemblerError::SecondReturn
        );
    }

    #[test]
    fn a_windowed_frame_is_complete_inside_its_window() {
        let window = ColumnWindow { first: 1, last: 40 };
        assert_eq!(window.len(256), 40);
        let wrapped = ColumnWindow {
            first: 250,
            last: 3,
        };
        assert_eq!(wrapped.len(256), 10);
        assert!(wrapped.contains(255) && wrapped.contains(0) && !wrapped.contains(4));
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let a = assembler(&mut r, &mut f, &mut m);
        let mut a = a.with_column_window(window).unwrap();
        assert_eq!(a.columns_expected(), 40);
        for k in 0..2 {
            assert_eq!(a.push(&packet(4, 16 * k)), Push::Taken);
            assert!(!a.is_complete());
        }
        let mut last = packet(4, 32);
        // Columns outside the window come with an invalid status.
        for c in 9..16 {
            last[c * COLUMN + 16 + 12 * N] = 0;
        }
        assert_eq!(a.push(&last), Push::Taken);
        assert!(a.is_complete());
        assert_eq!(a.columns_received(), 40);
        // Column 0 and columns 41..47 are outside: not losses.
        assert_eq!(a.stats().columns_outside_window, 1 + 7);
        assert_eq!(a.stats().columns_bad_status, 0);
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let bad = ColumnWindow {
            first: 0,
            last: 256,
        };
        assert_eq!(
            assembler(&mut r, &mut f, &mut m)
                .with_column_window(bad)
                .unwrap_err(),
            AssemblerError::ColumnWindow {
                first: 0,
                last: 256,
                columns: 256
            }
        );
    }

    #[test]
    fn a_frame_timing_of_any_resumed_pair_gives_a_span_or_none_never_a_panic() {
        // The fuzzed live stream found a state (resumed from the C API)
        // with the low id above the high one and the timestamps going
        // back: the span must refuse it, not subtract past zero.
        let pairs = [
            (0u16, 0u64),
            (5, 10),
            (1000, 1),
            (u16::MAX, u64::MAX),
            (40, 0),
        ];
        for low in pairs {
            for high in pairs {
                let t = FrameTiming {
                    low: Some(low),
                    high: Some(high),
                };
                if let Some((ns, columns)) = t.span() {
                    assert!(ns > 0 && high.1 > low.1);
                    assert!(columns >= MIN_TIMED_COLUMNS && high.0 > low.0);
                }
            }
        }
        let mut t = FrameTiming::default();
        t.place(10, 1_000);
        t.place(10 + MIN_TIMED_COLUMNS as u16, 1_000 + 32 * 24_414);
        assert_eq!(t.span(), Some((32 * 24_414, MIN_TIMED_COLUMNS)));
        t.place(1, 2_000_000);
        assert_eq!(
            t.span(),
            None,
            "the lowest id's timestamp is after the highest's"
        );
    }
}
