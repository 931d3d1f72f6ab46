//! Zero-copy checked views over Ouster legacy lidar packets, and a per-donut
//! frame assembler that places columns into a range image.
//!
//! Legacy packet (no header or footer): 16 column blocks, each a 16-byte
//! header (timestamp u64 ns, measurement_id u16, frame_id u16,
//! encoder_count u32; little-endian), `N` pixels of 12 bytes (range u32 with
//! 20 valid bits, reflectivity u16, signal u16, ambient u16, 2 unused) and a
//! 4-byte status (`0xFFFF_FFFF` = valid). `N` is 16, 32, 64 or 128.
//!
//! Profile `RNG19_RFL8_SIG16_NIR16` (firmware 2.x and later): a 32-byte
//! packet header (frame_id u16 at byte 2) and footer around 16 columns of a
//! 12-byte header (timestamp u64, measurement_id u16, status u16 with bit 0
//! = valid) and `N` pixels of 12 bytes (range: 19 bits, mm; reflectivity
//! u8 at +4; signal u16 at +6; near-infrared u16 at +8).
//!
//! Nothing here panics on bad input: a view is created only after its length
//! checks, and every packet-level problem the assembler meets is counted in
//! [`AssemblerStats`].

use core::fmt;

/// Column blocks per legacy packet.
pub const COLUMNS_PER_PACKET: usize = 16;
/// Bytes of a column header.
pub const COLUMN_HEADER_BYTES: usize = 16;
/// Bytes of one pixel.
pub const PIXEL_BYTES: usize = 12;
/// Bytes of a column's status word.
pub const STATUS_BYTES: usize = 4;
/// Status of a valid column.
pub const STATUS_VALID: u32 = 0xFFFF_FFFF;
/// The range field's bits (mm).
pub const RANGE_MASK: u32 = 0x000F_FFFF;
/// Encoder ticks per turn of an OS1.
pub const ENCODER_TICKS_PER_TURN: u32 = 90_112;

/// The lidar packet profile.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Profile {
    /// The legacy profile.
    #[default]
    Legacy,
    /// `RNG19_RFL8_SIG16_NIR16`.
    Rng19Rfl8Sig16Nir16,
}

impl Profile {
    const fn packet_header(self) -> usize {
        match self {
            Profile::Legacy => 0,
            Profile::Rng19Rfl8Sig16Nir16 => 32,
        }
    }
    const fn column_header(self) -> usize {
        match self {
            Profile::Legacy => COLUMN_HEADER_BYTES,
            Profile::Rng19Rfl8Sig16Nir16 => 12,
        }
    }
    const fn status_bytes(self) -> usize {
        match self {
            Profile::Legacy => STATUS_BYTES,
            Profile::Rng19Rfl8Sig16Nir16 => 0,
        }
    }
    /// Bytes of one column block with `pixels` pixels.
    pub const fn column_bytes(self, pixels: usize) -> usize {
        self.column_header() + PIXEL_BYTES * pixels + self.status_bytes()
    }
    /// Bytes of a packet of 16 columns with `pixels` pixels each.
    pub const fn packet_bytes(self, pixels: usize) -> usize {
        2 * self.packet_header() + COLUMNS_PER_PACKET * self.column_bytes(pixels)
    }
}

/// Why bytes are not a packet of the expected format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PacketError {
    /// Pixels per column is not 16, 32, 64 or 128.
    UnsupportedPixelsPerColumn {
        /// The value given.
        pixels: usize,
    },
    /// The byte count does not match the format.
    WrongLength {
        /// Bytes a packet of this format has.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
}

impl fmt::Display for PacketError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PacketError::UnsupportedPixelsPerColumn { pixels } => write!(
                f,
                "{pixels} pixels per column is not a legacy format (16, 32, 64 or 128)"
            ),
            PacketError::WrongLength { expected, got } => {
                write!(f, "packet has {got} bytes, the format needs {expected}")
            }
        }
    }
}

impl core::error::Error for PacketError {}

/// Bytes of one legacy column block with `pixels` pixels.
pub const fn column_bytes(pixels: usize) -> usize {
    Profile::Legacy.column_bytes(pixels)
}

/// Bytes of a legacy packet with `pixels` pixels per column.
pub const fn packet_bytes(pixels: usize) -> usize {
    Profile::Legacy.packet_bytes(pixels)
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// A checked view of one lidar packet.
#[derive(Clone, Copy, Debug)]
pub struct LidarPacket<'a> {
    bytes: &'a [u8],
    pixels: usize,
    profile: Profile,
}

/// The legacy-profile view (see [`LidarPacket`]).
pub type LegacyPacket<'a> = LidarPacket<'a>;

impl<'a> LidarPacket<'a> {
    /// Checks `bytes` against the legacy format with `pixels` pixels per
    /// column.
    pub fn new_checked(bytes: &'a [u8], pixels: usize) -> Result<Self, PacketError> {
        Self::new_checked_profile(bytes, pixels, Profile::Legacy)
    }

    /// Checks `bytes` against `profile` with `pixels` pixels per column.
    pub fn new_checked_profile(
        bytes: &'a [u8],
        pixels: usize,
        profile: Profile,
    ) -> Result<Self, PacketError> {
        if !matches!(pixels, 16 | 32 | 64 | 128) {
            return Err(PacketError::UnsupportedPixelsPerColumn { pixels });
        }
        let expected = profile.packet_bytes(pixels);
        if bytes.len() != expected {
            return Err(PacketError::WrongLength {
                expected,
                got: bytes.len(),
            });
        }
        Ok(LidarPacket {
            bytes,
            pixels,
            profile,
        })
    }

    /// Pixels per column.
    pub fn pixels(&self) -> usize {
        self.pixels
    }

    /// The packet's profile.
    pub fn profile(&self) -> Profile {
        self.profile
    }

    /// Column block `i` (`i < 16`; larger indices wrap into range).
    pub fn column(&self, i: usize) -> Column<'a> {
        let size = self.profile.column_bytes(self.pixels);
        let at = self.profile.packet_header() + (i % COLUMNS_PER_PACKET) * size;
        let packet_frame = match self.profile {
            Profile::Legacy => None,
            Profile::Rng19Rfl8Sig16Nir16 => Some(u16_at(self.bytes, 2)),
        };
        Column {
            bytes: &self.bytes[at..at + size],
            pixels: self.pixels,
            profile: self.profile,
            packet_frame,
        }
    }

    /// The 16 column blocks in order.
    pub fn columns(&self) -> impl Iterator<Item = Column<'a>> + '_ {
        (0..COLUMNS_PER_PACKET).map(move |i| self.column(i))
    }
}

/// A view of one column block.
#[derive(Clone, Copy, Debug)]
pub struct Column<'a> {
    bytes: &'a [u8],
    pixels: usize,
    profile: Profile,
    packet_frame: Option<u16>,
}

impl Column<'_> {
    /// Timestamp, ns.
    pub fn timestamp_ns(&self) -> u64 {
        u64::from(u32_at(self.bytes, 0)) | (u64::from(u32_at(self.bytes, 4)) << 32)
    }
    /// Column index within the frame (0..columns).
    pub fn measurement_id(&self) -> u16 {
        u16_at(self.bytes, 8)
    }
    /// Frame counter (from the packet header in the RNG19 profile).
    pub fn frame_id(&self) -> u16 {
        self.packet_frame.unwrap_or_else(|| u16_at(self.bytes, 10))
    }
    /// Encoder count (90112 per turn); the RNG19 profile has none.
    pub fn encoder_count(&self) -> Option<u32> {
        match self.profile {
            Profile::Legacy => Some(u32_at(self.bytes, 12)),
            Profile::Rng19Rfl8Sig16Nir16 => None,
        }
    }
    /// Status word (legacy: 32 bits after the pixels; RNG19: 16 bits in the
    /// header).
    pub fn status(&self) -> u32 {
        match self.profile {
            Profile::Legacy => u32_at(self.bytes, COLUMN_HEADER_BYTES + PIXEL_BYTES * self.pixels),
            Profile::Rng19Rfl8Sig16Nir16 => u32::from(u16_at(self.bytes, 10)),
        }
    }
    /// Whether the status marks the column valid.
    pub fn is_valid(&self) -> bool {
        match self.profile {
            Profile::Legacy => self.status() == STATUS_VALID,
            Profile::Rng19Rfl8Sig16Nir16 => self.status() & 1 != 0,
        }
    }
    /// Pixels in the column.
    pub fn pixels(&self) -> usize {
        self.pixels
    }
    fn pixel(&self, p: usize) -> usize {
        self.profile.column_header() + PIXEL_BYTES * (p % self.pixels)
    }
    /// Range of pixel `p`, mm (masked to 20 bits, 19 in RNG19; 0 = no
    /// return).
    pub fn range_mm(&self, p: usize) -> u32 {
        let mask = match self.profile {
            Profile::Legacy => RANGE_MASK,
            Profile::Rng19Rfl8Sig16Nir16 => 0x0007_FFFF,
        };
        u32_at(self.bytes, self.pixel(p)) & mask
    }
    /// Reflectivity of pixel `p` (16 bits in legacy data, 8 in RNG19).
    pub fn reflectivity(&self, p: usize) -> u16 {
        match self.profile {
            Profile::Legacy => u16_at(self.bytes, self.pixel(p) + 4),
            Profile::Rng19Rfl8Sig16Nir16 => u16::from(self.bytes[self.pixel(p) + 4]),
        }
    }
    /// Signal photons of pixel `p`.
    pub fn signal(&self, p: usize) -> u16 {
        u16_at(self.bytes, self.pixel(p) + 6)
    }
    /// Ambient (legacy) or near-infrared (RNG19) photons of pixel `p`.
    pub fn ambient(&self, p: usize) -> u16 {
        u16_at(self.bytes, self.pixel(p) + 8)
    }
}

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
    /// Columns placed although their measurement_id went backwards.
    pub columns_out_of_order: u32,
    /// Columns whose encoder count disagrees with their measurement_id.
    pub columns_encoder_mismatch: u32,
    /// Frame changes whose frame_id was not the previous one plus 1.
    pub frame_id_jumps: u32,
}

/// The packet profile and progress of a [`DonutAssembler`] besides its
/// buffers, so that one can be suspended and resumed over the same buffers
/// (e.g. across C calls).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AssemblerState {
    profile: Profile,
    frame: Option<u16>,
    last_column: Option<u16>,
    columns_in_frame: u32,
    stats: AssemblerStats,
}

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

/// Assembles one donut's range image `[column][beam]` from legacy packets,
/// in caller buffers.
#[derive(Debug)]
pub struct DonutAssembler<'a> {
    ranges: &'a mut [u32],
    reflectivity: &'a mut [u16],
    received: &'a mut [u32],
    columns: u32,
    beams: u32,
    pixels: usize,
    profile: Profile,
    channel_offset: usize,
    channel_stride: usize,
    frame: Option<u16>,
    last_column: Option<u16>,
    columns_in_frame: u32,
    stats: AssemblerStats,
}

/// Why an assembler could not be set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AssemblerError {
    /// The buffers do not match `columns × beams` (and `columns / 32` words).
    BufferLength,
    /// The channel map reaches past the pixels of a column.
    ChannelMap,
    /// Pixels per column is not a legacy format.
    Format(PacketError),
}

impl fmt::Display for AssemblerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AssemblerError::BufferLength => {
                f.write_str("assembler buffers do not match columns × beams")
            }
            AssemblerError::ChannelMap => {
                f.write_str("beam channel map reaches past the pixels of a column")
            }
            AssemblerError::Format(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for AssemblerError {}

impl<'a> DonutAssembler<'a> {
    /// An assembler writing `columns × beams` ranges and reflectivities and a
    /// `columns / 32`-word received mask. Beam `b` is taken from pixel
    /// `channel_offset + channel_stride · b` (offset 0, stride 1 for packed
    /// formats; e.g. stride 4 for 16 beams in old 64-channel packets).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ranges: &'a mut [u32],
        reflectivity: &'a mut [u16],
        received: &'a mut [u32],
        columns: u32,
        beams: u32,
        pixels: usize,
        channel_offset: usize,
        channel_stride: usize,
    ) -> Result<Self, AssemblerError> {
        let mut a = Self::resume(
            ranges,
            reflectivity,
            received,
            columns,
            beams,
            pixels,
            channel_offset,
            channel_stride,
            AssemblerState::default(),
        )?;
        a.clear();
        Ok(a)
    }

    fn clear(&mut self) {
        self.ranges.fill(0);
        self.reflectivity.fill(0);
        self.received.fill(0);
        self.last_column = None;
        self.columns_in_frame = 0;
    }

    /// Resumes an assembler over buffers it filled before, with the state
    /// [`DonutAssembler::state`] returned; the buffers are not cleared.
    #[allow(clippy::too_many_arguments)]
    pub fn resume(
        ranges: &'a mut [u32],
        reflectivity: &'a mut [u16],
        received: &'a mut [u32],
        columns: u32,
        beams: u32,
        pixels: usize,
        channel_offset: usize,
        channel_stride: usize,
        state: AssemblerState,
    ) -> Result<Self, AssemblerError> {
        Self::check_format(beams, pixels, channel_offset, channel_stride)?;
        let n = columns as usize * beams as usize;
        if beams == 0
            || columns == 0
            || ranges.len() != n
            || reflectivity.len() != n
            || received.len() != (columns as usize).div_ceil(32)
        {
            return Err(AssemblerError::BufferLength);
        }
        Ok(DonutAssembler {
            ranges,
            reflectivity,
            received,
            columns,
            beams,
            pixels,
            profile: state.profile,
            channel_offset,
            channel_stride,
            frame: state.frame,
            last_column: state.last_column,
            columns_in_frame: state.columns_in_frame,
            stats: state.stats,
        })
    }

    /// Checks a packet format as [`DonutAssembler::new`] does: `pixels` per
    /// column is 16, 32, 64 or 128, and beam `beams − 1` maps to a channel
    /// below it.
    pub fn check_format(
        beams: u32,
        pixels: usize,
        channel_offset: usize,
        channel_stride: usize,
    ) -> Result<(), AssemblerError> {
        if !matches!(pixels, 16 | 32 | 64 | 128) {
            return Err(AssemblerError::Format(
                PacketError::UnsupportedPixelsPerColumn { pixels },
            ));
        }
        let last = (beams as usize).saturating_sub(1);
        if channel_stride == 0 || channel_offset + channel_stride * last >= pixels {
            return Err(AssemblerError::ChannelMap);
        }
        Ok(())
    }

    /// The state to [`DonutAssembler::resume`] from later.
    pub fn state(&self) -> AssemblerState {
        AssemblerState {
            profile: self.profile,
            frame: self.frame,
            last_column: self.last_column,
            columns_in_frame: self.columns_in_frame,
            stats: self.stats,
        }
    }

    /// Reads packets of `profile` instead of legacy ones.
    pub fn with_profile(mut self, profile: Profile) -> Self {
        self.profile = profile;
        self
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

    /// Whether every column of the current frame arrived.
    pub fn is_complete(&self) -> bool {
        self.columns_in_frame == self.columns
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
        let packet = match LidarPacket::new_checked_profile(bytes, self.pixels, self.profile) {
            Ok(p) => p,
            Err(e) => {
                self.stats.packets += 1;
                self.stats.packets_rejected += 1;
                return Push::Rejected(e);
            }
        };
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
        let ticks_per_column = ENCODER_TICKS_PER_TURN / self.columns;
        for col in packet.columns() {
            if !col.is_valid() {
                self.stats.columns_bad_status += 1;
                continue;
            }
            if self.frame.is_none() {
                self.frame = Some(col.frame_id());
            }
            if Some(col.frame_id()) != self.frame {
                // A column of another frame inside this packet.
                self.stats.frame_id_jumps += 1;
                continue;
            }
            let m = col.measurement_id();
            if u32::from(m) >= self.columns {
                self.stats.columns_bad_measurement_id += 1;
                continue;
            }
            let (word, bit) = (usize::from(m) / 32, 1u32 << (m % 32));
            if self.received[word] & bit != 0 {
                self.stats.columns_duplicate += 1;
                continue;
            }
            if let Some(last) = self.last_column {
                if m < last {
                    self.stats.columns_out_of_order += 1;
                }
            }
            if ENCODER_TICKS_PER_TURN % self.columns == 0
                && col
                    .encoder_count()
                    .is_some_and(|e| e != u32::from(m) * ticks_per_column)
            {
                self.stats.columns_encoder_mismatch += 1;
            }
            self.received[word] |= bit;
            self.last_column = Some(m);
            self.columns_in_frame += 1;
            self.stats.columns_placed += 1;
            let base = usize::from(m) * self.beams as usize;
            for b in 0..self.beams as usize {
                let p = self.channel_offset + self.channel_stride * b;
                self.ranges[base + b] = col.range_mm(p);
                self.reflectivity[base + b] = col.reflectivity(p);
            }
        }
        Push::Taken
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 16;
    const SIZE: usize = packet_bytes(N);

    /// A packet of 16 valid columns starting at `first`, range = 1000·col + beam.
    fn packet(frame: u16, first: u16) -> [u8; SIZE] {
        let mut b = [0u8; SIZE];
        for c in 0..16 {
            let at = c * column_bytes(N);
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
    fn sizes_match_the_format() {
        assert_eq!(packet_bytes(16), 3392);
        assert_eq!(packet_bytes(32), 6464);
        assert_eq!(packet_bytes(64), 12608);
        assert_eq!(packet_bytes(128), 24896);
    }

    #[test]
    fn views_are_checked() {
        let p = packet(3, 32);
        assert_eq!(
            LegacyPacket::new_checked(&p[..100], 16).unwrap_err(),
            PacketError::WrongLength {
                expected: 3392,
                got: 100
            }
        );
        assert_eq!(
            LegacyPacket::new_checked(&p, 24).unwrap_err(),
            PacketError::UnsupportedPixelsPerColumn { pixels: 24 }
        );
        let v = LegacyPacket::new_checked(&p, 16).unwrap();
        let c = v.column(2);
        assert_eq!(c.measurement_id(), 34);
        assert_eq!(c.frame_id(), 3);
        assert_eq!(c.encoder_count(), Some(34 * 352));
        assert!(c.is_valid());
        // The range is masked to 20 bits.
        assert_eq!(c.range_mm(5), 3405);
        assert_eq!(c.reflectivity(5), 12);
    }

    fn assembler<'a>(r: &'a mut [u32], f: &'a mut [u16], m: &'a mut [u32]) -> DonutAssembler<'a> {
        DonutAssembler::new(r, f, m, 256, 16, 16, 0, 1).unwrap()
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
            DonutAssembler::resume(&mut r, &mut f, &mut m, 256, 16, 16, 0, 1, state).unwrap();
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

    #[test]
    fn problems_are_counted_not_fatal() {
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m);
        let good = packet(1, 0);
        assert!(matches!(a.push(&good[..SIZE - 1]), Push::Rejected(_)));
        let mut bad = packet(1, 16);
        let st = 16 + 12 * N;
        bad[st] = 0; // column 16 invalid
        let mid = column_bytes(N) + 8;
        bad[mid..mid + 2].copy_from_slice(&999u16.to_le_bytes()); // column 1: bad id
        bad[2 * column_bytes(N) + 12] ^= 1; // column 2: encoder off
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

    #[test]
    fn rng19_packets_are_read() {
        let profile = Profile::Rng19Rfl8Sig16Nir16;
        assert_eq!(profile.packet_bytes(16), 64 + 16 * (12 + 12 * 16));
        let mut b = [0u8; 64 + 16 * (12 + 12 * 16)];
        b[2..4].copy_from_slice(&77u16.to_le_bytes()); // frame_id
        for c in 0..16 {
            let at = 32 + c * profile.column_bytes(16);
            b[at + 8..at + 10].copy_from_slice(&(c as u16 + 32).to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&u16::from(c != 5).to_le_bytes());
            for p in 0..16 {
                let px = at + 12 + 12 * p;
                let r = 0xFFF8_0000 | (1000 * c as u32 + p as u32);
                b[px..px + 4].copy_from_slice(&r.to_le_bytes());
                b[px + 4] = 200;
            }
        }
        let v = LidarPacket::new_checked_profile(&b, 16, profile).unwrap();
        let c = v.column(3);
        assert_eq!((c.measurement_id(), c.frame_id()), (35, 77));
        assert_eq!(c.range_mm(4), 3004); // 19 bits
        assert_eq!(c.reflectivity(4), 200);
        assert_eq!(c.encoder_count(), None);
        assert!(!v.column(5).is_valid());
        let (mut r, mut f, mut m) = ([0u32; 256 * 16], [0u16; 256 * 16], [0u32; 8]);
        let mut a = assembler(&mut r, &mut f, &mut m).with_profile(profile);
        assert_eq!(a.push(&b), Push::Taken);
        assert_eq!(a.frame_id(), Some(77));
        assert_eq!(a.columns_received(), 15);
        assert_eq!(a.stats().columns_bad_status, 1);
        assert!(matches!(a.push(&b[..100]), Push::Rejected(_)));
        // Suspended and resumed, it still reads this profile.
        let state = a.state();
        let _ = a;
        let mut a =
            DonutAssembler::resume(&mut r, &mut f, &mut m, 256, 16, 16, 0, 1, state).unwrap();
        assert_eq!(a.push(&b), Push::Taken);
        assert_eq!(a.stats().columns_bad_status, 2);
        assert_eq!(a.stats().packets_rejected, 1);
    }

    #[test]
    fn old_64_channel_packets_map_every_fourth_channel() {
        let mut r = [0u32; 256 * 16];
        let mut f = [0u16; 256 * 16];
        let mut m = [0u32; 8];
        assert_eq!(
            DonutAssembler::new(&mut r, &mut f, &mut m, 256, 16, 64, 3, 5).unwrap_err(),
            AssemblerError::ChannelMap
        );
        let mut a = DonutAssembler::new(&mut r, &mut f, &mut m, 256, 16, 64, 3, 4).unwrap();
        let mut b = [0u8; packet_bytes(64)];
        for c in 0..16 {
            let at = c * column_bytes(64);
            b[at + 8..at + 10].copy_from_slice(&(c as u16).to_le_bytes());
            for p in 0..64 {
                let px = at + 16 + 12 * p;
                b[px..px + 4].copy_from_slice(&(p as u32 + 1).to_le_bytes());
            }
            let st = at + 16 + 12 * 64;
            b[st..st + 4].copy_from_slice(&STATUS_VALID.to_le_bytes());
        }
        assert_eq!(a.push(&b), Push::Taken);
        // Beam 2 is channel 3 + 4·2 = 11, whose range is 12.
        assert_eq!(a.ranges()[2], 12);
        assert_eq!(a.stats().columns_encoder_mismatch, 15);
        let mut small = [0u32; 10];
        assert_eq!(
            DonutAssembler::new(&mut small, &mut f, &mut m, 256, 16, 16, 0, 1).unwrap_err(),
            AssemblerError::BufferLength
        );
    }
}
