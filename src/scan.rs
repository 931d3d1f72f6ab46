//! From recorded UDP datagrams to range frames: one donut's range image per
//! sensor frame, assembled by [`oramg_core::packet::DonutAssembler`].

use std::collections::BTreeMap;

use oramg_core::packet::{
    AssemblerBuffers, AssemblerError, AssemblerState, AssemblerStats, ColumnWindow, DonutAssembler,
    LidarPacket, PacketFormat, Profile, Push, SecondReturnBuffers, SensorStatus,
    MODE_CONTRADICTION_SHARE, PIXELS_PER_COLUMN,
};

use oramg_core::scan_frame::{
    all_columns_received, ScanAssembler, ScanBuffers, ScanPushError, ScanState, ScanTotals,
};

use crate::io::metadata::SensorInfo;
use crate::io::pcap::Datagram;

/// One assembled sensor frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeFrame {
    /// The frame's frame_id.
    pub frame_id: u16,
    /// Ranges `[column][beam]`, mm (0: no return or never received).
    pub ranges: Vec<u32>,
    /// Reflectivity `[column][beam]`.
    pub reflectivity: Vec<u16>,
    /// Columns that arrived.
    pub columns_received: u32,
    /// Columns a complete frame has (those of the column window, if the
    /// sensor is windowed).
    pub columns_expected: u32,
    /// The second return `[column][beam]` of a dual-return profile.
    pub second: Option<SecondReturn>,
    /// Columns whose measurement id is past the metadata's columns or
    /// whose encoder count is not the one the metadata's mode gives it.
    pub columns_off_mode: u32,
    /// The time between the frame's lowest and highest measurement ids
    /// placed, (ns, columns) (see [`DonutAssembler::column_span`]).
    pub column_span: Option<(u64, u32)>,
    /// Whether the frame's columns come at another pace than the
    /// metadata's mode gives ([`DonutAssembler::timing_contradicts_mode`]).
    pub timing_off_mode: bool,
    /// Returns in the packets' pixels the metadata's channel map leaves
    /// unused (an old OS1-16 table of 64 entries, every 4th used): a
    /// sensor of more beams than the metadata's.
    pub unused_channel_returns: u32,
    /// Whether those are more than 1 in [`MODE_CONTRADICTION_SHARE`] of
    /// the frame's used pixels: the frame is another sensor's, never
    /// complete.
    pub channels_off_mode: bool,
}

/// A frame's second-return image.
#[derive(Clone, Debug, PartialEq)]
pub struct SecondReturn {
    /// Ranges `[column][beam]`, mm (0: no second return).
    pub ranges: Vec<u32>,
    /// Reflectivity `[column][beam]`.
    pub reflectivity: Vec<u16>,
}

impl RangeFrame {
    /// Whether every expected column arrived and the frame is of the
    /// metadata's mode ([`RangeFrame::contradicts_mode`]).
    pub fn is_complete(&self) -> bool {
        self.columns_received == self.columns_expected && !self.contradicts_mode()
    }

    /// Whether more than 1 in [`MODE_CONTRADICTION_SHARE`] of the expected
    /// columns is off the metadata's mode, or the columns' timestamps are
    /// ([`RangeFrame::timing_off_mode`]): the sensor streams another
    /// `lidar_mode` in packets of the same size (a 2048-column stream read
    /// with 1024-column metadata places half a turn as a whole one). Such
    /// a frame is never complete, so never meshed.
    pub fn contradicts_mode(&self) -> bool {
        self.columns_contradict_mode() || self.timing_off_mode || self.channels_off_mode
    }

    /// Whether more than 1 in [`MODE_CONTRADICTION_SHARE`] of the expected
    /// columns had a measurement id or encoder count off the mode.
    pub fn columns_contradict_mode(&self) -> bool {
        u64::from(self.columns_off_mode) * u64::from(MODE_CONTRADICTION_SHARE)
            > u64::from(self.columns_expected)
    }

    /// The time from one column to the next, ns, measured over the frame
    /// ([`RangeFrame::column_span`]).
    pub fn column_period_ns(&self) -> Option<f64> {
        self.column_span
            .map(|(ns, columns)| ns as f64 / f64::from(columns))
    }
}

/// Frames whose completeness [`ScanStats::frames_seen`] keeps one by one
/// (later ones are only counted).
pub const MAX_FRAMES_LISTED: usize = 4096;
/// Distinct foreign sensor ids [`ScanStats::other_sensors`] keeps.
pub const MAX_OTHER_SENSORS: usize = 8;

/// The ids a packet header carries (profiles other than legacy).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
pub struct SensorIds {
    /// Initialization id (24 bits).
    pub init_id: u32,
    /// Serial number (40 bits).
    pub prod_sn: u64,
}

/// One frame seen: its frame_id and how many columns arrived.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct FrameSeen {
    /// The frame's frame_id.
    pub frame_id: u16,
    /// Columns that arrived.
    pub columns_received: u32,
}

/// Counts of a recording's frames, and of every datagram that was not
/// taken and why (for the diagnostics when no frame comes out).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ScanStats {
    /// Packet and column counts from the assembler.
    pub assembler: AssemblerStats,
    /// Datagrams on other ports (IMU, …), ignored.
    pub datagrams_other_port: u64,
    /// Datagrams on the lidar port whose length is not the metadata's
    /// packet size (IMU packets sent to one port, another sensor's
    /// packets, another profile or pixel count), not taken.
    pub datagrams_wrong_size: u64,
    /// Packets of the right size whose header names another sensor (its
    /// serial number, or its initialization id where the metadata gives no
    /// serial, differs from the metadata's), not taken.
    pub datagrams_other_sensor: u64,
    /// Packets taken although their initialization id differs from the
    /// metadata's while the serial number matches (the same sensor,
    /// restarted since the metadata was saved).
    pub packets_init_id_mismatch: u64,
    /// Packets taken whose header carries both ids as 0 (written by a tool
    /// that leaves them empty): nothing to match against the metadata's.
    pub packets_without_ids: u64,
    /// Frames seen.
    pub frames: u32,
    /// Frames with every column.
    pub frames_complete: u32,
    /// Frames refused because they contradict the metadata's mode
    /// ([`RangeFrame::contradicts_mode`]), complete or not.
    pub frames_off_mode: u32,
    /// Of those, the frames refused for their columns' timing
    /// ([`RangeFrame::timing_off_mode`]).
    pub frames_off_timing: u32,
    /// Of those, the frames refused for their columns' measurement ids or
    /// encoder counts ([`RangeFrame::columns_contradict_mode`]).
    pub frames_off_columns: u32,
    /// Of those, the frames refused for returns in the channels the
    /// metadata leaves unused ([`RangeFrame::channels_off_mode`]).
    pub frames_off_channels: u32,
    /// Valid columns from outside the metadata's column window by more
    /// than a packet's columns (a windowed sensor's packets straddle its
    /// window's ends by less): the sensor sends a wider window than the
    /// metadata says ([`window_text`]).
    pub columns_far_outside_window: u64,
    /// The column span of the last frame refused for its timing, (ns,
    /// columns) ([`RangeFrame::column_span`]).
    pub off_timing_span: Option<(u64, u32)>,
    /// Packets taken whose header says a thermal shutdown is imminent.
    pub packets_thermal_shutdown: u64,
    /// Packets taken whose header says the sensor limits its shots (lower
    /// laser power: ranges shorter and fewer than normal).
    pub packets_shot_limiting: u64,
    /// The last abnormal status a packet header carried.
    pub last_abnormal_status: Option<SensorStatus>,
    /// UDP datagrams per destination port.
    pub datagrams_by_port: BTreeMap<u16, u64>,
    /// Lengths of the datagrams on the lidar port (all of them), with
    /// their counts.
    pub sizes_on_lidar_port: BTreeMap<usize, u64>,
    /// Datagrams on other ports whose length is that of some lidar packet
    /// format (a profile and pixel count this reader knows), per port.
    pub lidar_sized_other_port: BTreeMap<u16, u64>,
    /// The ids in the headers of right-sized packets that differ from the
    /// metadata's (at most [`MAX_OTHER_SENSORS`]), with their counts.
    pub other_sensors: BTreeMap<SensorIds, u64>,
    /// For each entry of [`ScanStats::other_sensors`] whose size another
    /// header family shares (FUSA and the standard header place the ids
    /// differently), the profile of that family and the ids its header
    /// gives: a foreign-looking serial can be the reading of the wrong
    /// header.
    pub other_sensors_other_header: BTreeMap<SensorIds, (Profile, SensorIds)>,
    /// The first [`MAX_FRAMES_LISTED`] frames in order, with their columns.
    pub frames_seen: Vec<FrameSeen>,
}

/// The lidar packet formats (profile, pixels per column; 16 columns per
/// packet) whose packets are `len` bytes long.
pub fn lidar_formats_of_size(len: usize) -> Vec<(Profile, usize)> {
    let mut fits = Vec::new();
    for profile in Profile::ALL {
        for pixels in PIXELS_PER_COLUMN {
            if PacketFormat::packed(profile, pixels).is_ok_and(|f| f.packet_bytes() == len) {
                fits.push((profile, pixels));
            }
        }
    }
    fits
}

/// Bytes of an Ouster IMU packet (every firmware).
pub const IMU_PACKET_BYTES: usize = 48;

/// The format of `format`'s packet size whose header is of the other
/// family (the FUSA header for a standard profile, a standard one for
/// FUSA); `None` for legacy packets, which carry no ids, and sizes only
/// one family has.
fn other_header_format(format: &PacketFormat) -> Option<PacketFormat> {
    let fusa = |p: Profile| p == Profile::FusaRng15Rfl8Nir8Dual;
    let own = format.profile();
    if own == Profile::Legacy {
        return None;
    }
    lidar_formats_of_size(format.packet_bytes())
        .into_iter()
        .find(|&(p, _)| p != Profile::Legacy && fusa(p) != fusa(own))
        .and_then(|(p, n)| PacketFormat::packed(p, n).ok())
}

/// The lidar formats a datagram length fits, in words.
pub fn describe_formats(len: usize) -> String {
    let fits = lidar_formats_of_size(len);
    if fits.is_empty() {
        return if len == IMU_PACKET_BYTES {
            "no lidar packet format this reader knows (an IMU packet's size)".into()
        } else {
            "no lidar packet format this reader knows".into()
        };
    }
    let names: Vec<String> = fits
        .iter()
        .map(|(p, n)| format!("{p} with {n} pixels per column"))
        .collect();
    names.join(" or ")
}

impl ScanStats {
    /// Why no complete frame came out, in sentences built from the counts
    /// (empty when a frame is complete). `info` is the metadata the
    /// recording was read with.
    pub fn diagnose(&self, info: &SensorInfo) -> Vec<String> {
        let mut why = Vec::new();
        if self.frames_complete > 0 {
            return why;
        }
        let total: u64 = self.datagrams_by_port.values().sum();
        if total == 0 {
            why.push("the recording holds no UDP datagram (IPv4 or IPv6)".into());
            return why;
        }
        let ports: Vec<String> = self
            .datagrams_by_port
            .iter()
            .map(|(port, n)| format!("{n} on port {port}"))
            .collect();
        why.push(format!("UDP datagrams: {}", ports.join(", ")));
        let expected = info.packet_format().map(|f| f.packet_bytes()).unwrap_or(0);
        let on_port = self
            .datagrams_by_port
            .get(&info.udp_port_lidar)
            .copied()
            .unwrap_or(0);
        let right_size = self
            .sizes_on_lidar_port
            .get(&expected)
            .copied()
            .unwrap_or(0);
        why.push(format!(
            "the metadata's lidar port {} got {on_port}; {right_size} of them had the {expected} bytes of a {} packet with {} pixels per column",
            info.udp_port_lidar, info.profile, info.pixels_per_column
        ));
        for (&len, &n) in &self.sizes_on_lidar_port {
            if len != expected {
                why.push(format!(
                    "{n} datagram(s) of {len} bytes on port {}: {}",
                    info.udp_port_lidar,
                    describe_formats(len)
                ));
            }
        }
        for (&port, &n) in &self.lidar_sized_other_port {
            why.push(format!(
                "{n} lidar-sized packet(s) on port {port}, not the metadata's port {} (is the metadata from this recording?)",
                info.udp_port_lidar
            ));
        }
        for (ids, n) in &self.other_sensors {
            let mut line = format!(
                "{n} packet(s) from sensor serial {} (init_id {}), but the metadata is of serial {} (init_id {}): metadata from another sensor",
                ids.prod_sn,
                ids.init_id,
                info.prod_sn.map_or("not given".into(), |s| s.to_string()),
                info.init_id.map_or("not given".into(), |s| s.to_string()),
            );
            if let Some((profile, alt)) = self.other_sensors_other_header.get(ids) {
                let own = info.prod_sn == Some(alt.prod_sn);
                line.push_str(&format!(
                    " — or, read with the {profile} header of the same size, serial {} (init_id {}){}",
                    alt.prod_sn,
                    alt.init_id,
                    if own {
                        ": the metadata's own sensor, streaming another profile than the metadata says"
                    } else {
                        ""
                    }
                ));
            }
            why.push(line);
        }
        if self.packets_init_id_mismatch > 0 {
            why.push(format!(
                "{} packet(s) taken whose init_id differs from the metadata's {} (same serial: the sensor restarted)",
                self.packets_init_id_mismatch,
                info.init_id.unwrap_or(0)
            ));
        }
        let a = &self.assembler;
        if a.columns_bad_status > 0 {
            why.push(format!(
                "{} column(s) dropped for their status (not valid)",
                a.columns_bad_status
            ));
        }
        if a.columns_bad_measurement_id > 0 {
            why.push(format!(
                "{} column(s) dropped: measurement_id not below the metadata's {} columns",
                a.columns_bad_measurement_id, info.columns
            ));
        }
        if a.packets_bad_crc > 0 {
            why.push(crc_text(a.packets_bad_crc, info));
        }
        if self.frames_off_mode > 0 {
            why.push(off_mode_text(self, info));
        }
        if self.frames == 0 && a.packets > a.packets_rejected {
            why.push(format!(
                "no frame was seen: {} packet(s) were taken but not one of their columns was placed (see above)",
                a.packets - a.packets_rejected
            ));
        } else if self.frames == 0 {
            why.push("no frame was seen: not one packet was taken".into());
        } else {
            let listed: Vec<String> = self
                .frames_seen
                .iter()
                .take(8)
                .map(|f| {
                    format!(
                        "{} ({} of {})",
                        f.frame_id, f.columns_received, info.columns
                    )
                })
                .collect();
            let more = (self.frames as usize).saturating_sub(listed.len());
            why.push(format!(
                "{} frame(s) seen, none complete: frame_id (columns) {}{}",
                self.frames,
                listed.join(", "),
                if more > 0 {
                    format!(" and {more} more")
                } else {
                    String::new()
                }
            ));
        }
        why
    }
}

/// What columns from far outside the metadata's column window mean: the
/// sensor sends a wider azimuth window than the metadata says, so the
/// frames hold only part of what it sent (`None` where fewer than 1 in
/// [`MODE_CONTRADICTION_SHARE`] of the columns placed came from there:
/// stray measurement ids). A recording is refused for it, a live stream
/// warned.
pub fn window_text(s: &ScanStats, info: &SensorInfo) -> Option<String> {
    let w = info.column_window?;
    let placed = u64::from(s.assembler.columns_placed);
    if s.columns_far_outside_window * u64::from(MODE_CONTRADICTION_SHARE) <= placed.max(1) {
        return None;
    }
    Some(format!(
        "{} valid column(s) came from outside the metadata's column window {}..={} (more than a \
         packet past its ends; {placed} placed inside it): the sensor sends a wider azimuth \
         window than the metadata says, so its frames would hold only part of each turn — use \
         the metadata saved with this stream",
        s.columns_far_outside_window, w.first, w.last
    ))
}

/// What the sensor's abnormal header status means, for a warning (`None`
/// when every packet said normal).
pub fn sensor_status_text(s: &ScanStats) -> Option<String> {
    let last = s.last_abnormal_status?;
    let mut parts = Vec::new();
    if s.packets_thermal_shutdown > 0 {
        parts.push(format!(
            "{} packet(s) say a thermal shutdown is imminent (countdown {} s)",
            s.packets_thermal_shutdown, last.countdown_thermal_shutdown
        ));
    }
    if s.packets_shot_limiting > 0 {
        parts.push(format!(
            "{} packet(s) were sent while the sensor limits its shots (status {}; lower laser power: shorter and fewer ranges)",
            s.packets_shot_limiting, last.shot_limiting
        ));
    }
    Some(format!("the sensor is overheating: {}", parts.join("; ")))
}

/// What `packets` packets refused for their CRC mean.
pub fn crc_text(packets: u32, info: &SensorInfo) -> String {
    let per_packet = info.packet_format().map_or(16, |f| f.columns_per_packet());
    format!(
        "{packets} packet(s) refused: their CRC-64 does not match their bytes (damaged on the way); \
         their {} column(s) are missing from their frames",
        u64::from(packets) * per_packet as u64
    )
}

/// What the frames `s` counts as refused for contradicting `info`'s mode
/// mean, naming the mode the stream's own measurement ids and column
/// timing give where they tell it.
pub fn off_mode_text(s: &ScanStats, info: &SensorInfo) -> String {
    let own = format!("{}x{}", info.columns, info.frequency_hz);
    let mut reasons = Vec::new();
    if s.frames_off_columns > 0 {
        reasons.push(format!(
            "more than 1 in {MODE_CONTRADICTION_SHARE} of their columns had a measurement_id not \
             below the metadata's {} columns or an encoder count that mode does not give it",
            info.columns
        ));
    }
    let column_ns = s
        .off_timing_span
        .map(|(ns, columns)| ns as f64 / f64::from(columns.max(1)));
    if let (true, Some(ns)) = (s.frames_off_timing > 0, column_ns) {
        let expected = 1e9 / f64::from(info.frequency_hz.max(1)) / f64::from(info.columns.max(1));
        reasons.push(format!(
            "their columns came {:.1} µs apart where {own} gives {:.1} µs",
            ns / 1e3,
            expected / 1e3
        ));
    }
    if s.frames_off_channels > 0 {
        reasons.push(format!(
            "their packets carry returns in the {} of {} channels the metadata's table leaves \
             empty (an old OS1-16 table lists 64 and uses every 4th): a sensor of more beams",
            info.pixels_per_column.saturating_sub(info.beams() as usize),
            info.pixels_per_column
        ));
        if s.frames_off_columns == 0 && s.frames_off_timing == 0 {
            return format!(
                "{} frame(s) refused: {} — use the metadata saved with this stream",
                s.frames_off_mode,
                reasons.join("; and ")
            );
        }
    }
    let highest = u32::from(s.assembler.highest_measurement_id);
    let stream = stream_mode(highest, column_ns, info);
    let stream = match stream {
        Some(mode) if mode != own => format!("the stream is {mode}, not the metadata's {own}"),
        _ => format!(
            "the sensor streams another lidar_mode than the metadata's {own} (measurement ids up to {highest})"
        ),
    };
    format!(
        "{} frame(s) refused: {} — {stream} (in packets of the same size): use the metadata saved \
         with this stream",
        s.frames_off_mode,
        reasons.join("; and ")
    )
}

/// The lidar mode (`COLUMNSxHZ`) a stream whose measurement ids reach
/// `highest` and whose columns come `column_ns` apart is in, where one
/// Ouster mode fits both (the columns: the fewest of 512…4096 above
/// `highest`; the rate from the column period where measured, else the
/// metadata's).
fn stream_mode(highest: u32, column_ns: Option<f64>, info: &SensorInfo) -> Option<String> {
    let columns = [512u32, 1024, 2048, 4096]
        .into_iter()
        .find(|&c| highest < c)?;
    let hz = match column_ns {
        Some(ns) if ns > 0.0 => {
            let hz = 1e9 / (ns * f64::from(columns));
            [5u32, 10, 20]
                .into_iter()
                .find(|&f| (hz / f64::from(f) - 1.0).abs() < 0.25)?
        }
        _ => info.frequency_hz,
    };
    let known = matches!(
        (columns, hz),
        (512, 10 | 20) | (1024, 10 | 20) | (2048, 10) | (4096, 5)
    );
    known.then(|| format!("{columns}x{hz}"))
}

/// Why a recording could not be turned into frames.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScanError {
    /// The sensor description does not fit the assembler.
    #[error(transparent)]
    Assembler(AssemblerError),
}

/// Assembles sensor frames from datagrams given one at a time, so a
/// recording can be streamed: only the frame being assembled is held.
#[derive(Debug)]
pub struct FrameAssembler {
    format: PacketFormat,
    /// The format of the same packet size in the other header family
    /// (FUSA for a standard profile and the reverse), to read a foreign
    /// packet's ids both ways.
    other_header: Option<PacketFormat>,
    columns: u32,
    lidar_port: u16,
    window: Option<ColumnWindow>,
    /// The metadata mode's frame period, ns: each frame's column
    /// timestamps are checked against it.
    frame_period_ns: Option<u32>,
    prod_sn: Option<u64>,
    init_id: Option<u32>,
    ranges: Vec<u32>,
    reflectivity: Vec<u16>,
    received: Vec<u32>,
    /// Second-return ranges and reflectivities (empty: single return).
    second_ranges: Vec<u32>,
    second_reflectivity: Vec<u16>,
    state: AssemblerState,
    stats: ScanStats,
    /// Returns off the channel map in the frame in progress
    /// ([`RangeFrame::unused_channel_returns`]).
    frame_unused_returns: u32,
    /// The frame in progress was already given out, complete (its late
    /// packets still go to it, as duplicates).
    given_out: bool,
    /// A frame [`FrameAssembler::push`] has still to give out (the second
    /// of two one datagram finished).
    pending: Option<RangeFrame>,
    /// Image buffers of frames given back ([`FrameAssembler::recycle`]):
    /// a frame is given out by swapping its image for one of these, so
    /// neither a copy nor (once frames come back) an allocation is made
    /// per frame.
    spare: Vec<FrameImage>,
}

/// The image buffers of one frame (second return empty when single).
#[derive(Debug, Default)]
struct FrameImage {
    ranges: Vec<u32>,
    reflectivity: Vec<u16>,
    second_ranges: Vec<u32>,
    second_reflectivity: Vec<u16>,
}

/// Spare frame images a [`FrameAssembler`] keeps at most (more given
/// back are dropped): enough for the frames a consumer holds at once
/// between donuts.
pub const MAX_SPARE_FRAMES: usize = 4;

/// What a frame is, read from the assembler before its image is taken.
#[derive(Clone, Copy, Debug)]
struct FrameFacts {
    frame_id: u16,
    columns_received: u32,
    columns_expected: u32,
    columns_off_mode: u32,
    column_span: Option<(u64, u32)>,
    timing_off_mode: bool,
    unused_channel_returns: u32,
    channels_off_mode: bool,
}

/// What one datagram did to the frames ([`FrameAssembler::push_detailed`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pushed {
    /// The datagram began a new frame: the one in progress ended before it.
    pub new_frame: bool,
    /// The frame that ended before the datagram, if it had not been given
    /// out already (an incomplete frame).
    pub ended: Option<RangeFrame>,
    /// The frame the datagram completed (its last column arrived).
    pub completed: Option<RangeFrame>,
}

impl FrameAssembler {
    /// An assembler of `info`'s lidar packets (those on its lidar port).
    pub fn new(info: &SensorInfo) -> Result<Self, ScanError> {
        let format = info
            .packet_format()
            .map_err(|e| ScanError::Assembler(e.into()))?;
        let (n, words) = AssemblerBuffers::sizes(info.columns, &format);
        let n2 = if format.profile().is_dual() { n } else { 0 };
        let other_header = other_header_format(&format);
        let mut a = FrameAssembler {
            format,
            other_header,
            columns: info.columns,
            lidar_port: info.udp_port_lidar,
            window: info.column_window,
            frame_period_ns: (info.frequency_hz > 0).then(|| 1_000_000_000 / info.frequency_hz),
            prod_sn: info.prod_sn,
            init_id: info.init_id,
            ranges: vec![0u32; n],
            reflectivity: vec![0u16; n],
            received: vec![0u32; words],
            second_ranges: vec![0u32; n2],
            second_reflectivity: vec![0u16; n2],
            state: AssemblerState::default(),
            stats: ScanStats {
                // Listed frames never reallocate while streaming.
                frames_seen: Vec::with_capacity(MAX_FRAMES_LISTED),
                ..ScanStats::default()
            },
            frame_unused_returns: 0,
            given_out: false,
            pending: None,
            spare: Vec::new(),
        };
        // Checks the buffers, the format and the window once, and clears
        // the buffers.
        a.state = a.assembler(None).map_err(ScanError::Assembler)?.state();
        Ok(a)
    }

    /// The assembler over this one's buffers, resumed from `state` (new
    /// when `None`), with its second-return image and column window.
    fn assembler(
        &mut self,
        state: Option<AssemblerState>,
    ) -> Result<DonutAssembler<'_>, AssemblerError> {
        let buffers = AssemblerBuffers {
            ranges: &mut self.ranges,
            reflectivity: &mut self.reflectivity,
            received: &mut self.received,
        };
        let mut a = match state {
            None => DonutAssembler::new(buffers, self.columns, &self.format)?,
            Some(s) => DonutAssembler::resume(buffers, self.columns, &self.format, s)?,
        };
        if !self.second_ranges.is_empty() {
            a = a.with_second_return(SecondReturnBuffers {
                ranges: &mut self.second_ranges,
                reflectivity: &mut self.second_reflectivity,
            })?;
        }
        if let Some(w) = self.window {
            a = a.with_column_window(w)?;
        }
        if let Some(period) = self.frame_period_ns {
            a = a.with_frame_period_ns(period)?;
        }
        Ok(a)
    }

    /// Takes one datagram; returns the frame it finished: the frame it
    /// completed (its last column, or the column window's), or the
    /// incomplete frame it ended by beginning the next one. Datagrams on
    /// other ports, of another length than the metadata's packets, or whose
    /// packet header names another sensor are counted and not taken; bad
    /// columns are counted by the assembler. (Should one datagram finish
    /// two frames — an incomplete one and a one-packet window — the second
    /// comes with the next call or [`FrameAssembler::finish`].)
    pub fn push(&mut self, d: &Datagram) -> Option<RangeFrame> {
        let p = self.push_detailed(d);
        let mut frames = self
            .pending
            .take()
            .into_iter()
            .chain(p.ended)
            .chain(p.completed);
        let first = frames.next();
        self.pending = frames.next();
        first
    }

    /// [`FrameAssembler::push`], saying which frame is which and whether
    /// the datagram began a new frame (for the frame times of
    /// [`crate::motor::TimedAssembler`]).
    pub fn push_detailed(&mut self, d: &Datagram) -> Pushed {
        let none = Pushed::default();
        let len = d.payload.len();
        *self.stats.datagrams_by_port.entry(d.dst_port).or_default() += 1;
        if d.dst_port != self.lidar_port {
            self.stats.datagrams_other_port += 1;
            if !lidar_formats_of_size(len).is_empty() {
                *self
                    .stats
                    .lidar_sized_other_port
                    .entry(d.dst_port)
                    .or_default() += 1;
            }
            return none;
        }
        *self.stats.sizes_on_lidar_port.entry(len).or_default() += 1;
        let Ok(packet) = LidarPacket::new_checked(&d.payload, &self.format) else {
            self.stats.datagrams_wrong_size += 1;
            return none;
        };
        let ids = packet.init_id().zip(packet.serial_number());
        if ids == Some((0, 0)) {
            // Headers left empty (as some writers leave them): no ids to
            // match, the packet is taken and counted.
            self.stats.packets_without_ids += 1;
        } else if let Some((init_id, prod_sn)) = ids {
            let ids = SensorIds { init_id, prod_sn };
            // The serial decides which sensor a packet is from; the
            // initialization id only where the metadata gives no serial.
            let other = match (self.prod_sn, self.init_id) {
                (Some(sn), _) => sn != prod_sn,
                (None, Some(id)) => id != init_id,
                (None, None) => false,
            };
            if other {
                self.stats.datagrams_other_sensor += 1;
                let known = self.stats.other_sensors.len();
                if let Some(n) = self.stats.other_sensors.get_mut(&ids) {
                    *n += 1;
                } else if known < MAX_OTHER_SENSORS {
                    self.stats.other_sensors.insert(ids, 1);
                    let alt = self.other_header.as_ref().and_then(|f| {
                        let p = LidarPacket::new_checked(&d.payload, f).ok()?;
                        let (init_id, prod_sn) = p.init_id().zip(p.serial_number())?;
                        Some((f.profile(), SensorIds { init_id, prod_sn }))
                    });
                    if let Some(alt) = alt {
                        self.stats.other_sensors_other_header.insert(ids, alt);
                    }
                }
                return none;
            }
            if self.init_id.is_some_and(|id| id != init_id) {
                self.stats.packets_init_id_mismatch += 1;
            }
        }
        if let Some(status) = packet.sensor_status().filter(SensorStatus::is_abnormal) {
            self.stats.packets_thermal_shutdown += u64::from(status.thermal_shutdown != 0);
            self.stats.packets_shot_limiting += u64::from(status.shot_limiting != 0);
            self.stats.last_abnormal_status = Some(status);
        }
        if let Some(w) = self.window {
            let reach = self.format.columns_per_packet() as u32;
            let columns = self.columns;
            self.stats.columns_far_outside_window += packet
                .columns()
                .filter(|c| c.is_valid() && w.distance(c.measurement_id(), columns) > reach)
                .count() as u64;
        }
        let unused = self.unused_channel_returns(&packet);
        let prior_unused = self.frame_unused_returns;
        let state = self.state;
        let given_out = self.given_out;
        // The buffers and format were checked in `new`: resuming cannot fail.
        let Ok(mut a) = self.assembler(Some(state)) else {
            return none;
        };
        let mut out = Pushed::default();
        // The frame the datagram completed, read before the assembler's
        // borrow ends (no second resume per datagram).
        let completed;
        if let Push::NewFrame { .. } = a.push(&d.payload) {
            out.new_frame = true;
            let ended = (!given_out)
                .then(|| Self::facts_of(&a, prior_unused))
                .flatten();
            let state = a.state();
            // The ended frame's image is handed out (swapped for a spare),
            // then the assembler starts the next frame over the spare.
            out.ended = ended.map(|facts| self.give_out(facts));
            let Ok(mut a) = self.assembler(Some(state)) else {
                return out;
            };
            a.start_frame();
            let _ = a.push(&d.payload);
            completed = a
                .is_complete()
                .then(|| Self::facts_of(&a, unused))
                .flatten();
            self.state = a.state();
            self.frame_unused_returns = unused;
            self.given_out = false;
        } else {
            let unused = prior_unused.saturating_add(unused);
            completed = (!given_out && a.is_complete())
                .then(|| Self::facts_of(&a, unused))
                .flatten();
            self.state = a.state();
            self.frame_unused_returns = unused;
        }
        // A frame is finished at its last column, not when the next one
        // begins: it stays the frame in progress (later packets of it are
        // duplicates: their columns are skipped as received, so its image,
        // swapped out here, is not read again before the next frame
        // clears it) but is given out now.
        if let Some(facts) = completed {
            out.completed = Some(self.give_out(facts));
            self.given_out = true;
        }
        for f in out.ended.iter().chain(&out.completed) {
            self.count(f);
        }
        // The assembler's counts kept current (the mode's diagnosis while
        // a stream runs reads the highest measurement id).
        self.stats.assembler = self.state.stats();
        out
    }

    fn facts_of(a: &DonutAssembler<'_>, unused_channel_returns: u32) -> Option<FrameFacts> {
        let used = u64::from(a.columns_expected()) * u64::from(a.format().beams());
        a.frame_id().map(|frame_id| FrameFacts {
            frame_id,
            columns_received: a.columns_received(),
            columns_expected: a.columns_expected(),
            columns_off_mode: a.columns_off_mode(),
            column_span: a.column_span(),
            timing_off_mode: a.timing_contradicts_mode(),
            unused_channel_returns,
            channels_off_mode: u64::from(unused_channel_returns)
                * u64::from(MODE_CONTRADICTION_SHARE)
                > used,
        })
    }

    /// Returns in `packet`'s pixels off the channel map (none where the
    /// map takes every pixel).
    fn unused_channel_returns(&self, packet: &LidarPacket<'_>) -> u32 {
        let map = self.format.channels();
        if map.stride <= 1
            && map.offset == 0
            && map.beams as usize == self.format.pixels_per_column()
        {
            return 0;
        }
        let used = |p: usize| {
            p >= map.offset
                && (p - map.offset) % map.stride.max(1) == 0
                && (p - map.offset) / map.stride.max(1) < map.beams as usize
        };
        let mut n = 0u32;
        for col in packet.columns().filter(|c| c.is_valid()) {
            for p in (0..col.pixels()).filter(|&p| !used(p)) {
                n += u32::from(col.range_mm(p) != 0);
            }
        }
        n
    }

    /// The frame in the assembler's image, which is swapped for a spare
    /// (made, zeroed, when none was given back). The assembler's image is
    /// left with whatever the spare held: only a new frame's start, which
    /// clears it, may follow.
    fn give_out(&mut self, facts: FrameFacts) -> RangeFrame {
        let mut image = self.spare.pop().unwrap_or_else(|| FrameImage {
            ranges: vec![0; self.ranges.len()],
            reflectivity: vec![0; self.reflectivity.len()],
            second_ranges: vec![0; self.second_ranges.len()],
            second_reflectivity: vec![0; self.second_reflectivity.len()],
        });
        std::mem::swap(&mut image.ranges, &mut self.ranges);
        std::mem::swap(&mut image.reflectivity, &mut self.reflectivity);
        std::mem::swap(&mut image.second_ranges, &mut self.second_ranges);
        std::mem::swap(
            &mut image.second_reflectivity,
            &mut self.second_reflectivity,
        );
        let second = (!image.second_ranges.is_empty()).then(|| SecondReturn {
            ranges: std::mem::take(&mut image.second_ranges),
            reflectivity: std::mem::take(&mut image.second_reflectivity),
        });
        RangeFrame {
            frame_id: facts.frame_id,
            ranges: image.ranges,
            reflectivity: image.reflectivity,
            columns_received: facts.columns_received,
            columns_expected: facts.columns_expected,
            columns_off_mode: facts.columns_off_mode,
            column_span: facts.column_span,
            timing_off_mode: facts.timing_off_mode,
            unused_channel_returns: facts.unused_channel_returns,
            channels_off_mode: facts.channels_off_mode,
            second,
        }
    }

    /// Gives a frame's image back for a later frame (no allocation, no
    /// copy per frame once frames come back). Frames of another size are
    /// dropped, as are those past [`MAX_SPARE_FRAMES`].
    pub fn recycle(&mut self, frame: RangeFrame) {
        let (second_ranges, second_reflectivity) = match frame.second {
            Some(s) => (s.ranges, s.reflectivity),
            None => (Vec::new(), Vec::new()),
        };
        let fits = frame.ranges.len() == self.ranges.len()
            && frame.reflectivity.len() == self.reflectivity.len()
            && second_ranges.len() == self.second_ranges.len()
            && second_reflectivity.len() == self.second_reflectivity.len();
        if fits && self.spare.len() < MAX_SPARE_FRAMES {
            self.spare.push(FrameImage {
                ranges: frame.ranges,
                reflectivity: frame.reflectivity,
                second_ranges,
                second_reflectivity,
            });
        }
    }

    fn count(&mut self, f: &RangeFrame) {
        self.stats.frames += 1;
        if self.stats.frames_seen.len() < MAX_FRAMES_LISTED {
            self.stats.frames_seen.push(FrameSeen {
                frame_id: f.frame_id,
                columns_received: f.columns_received,
            });
        }
        if f.is_complete() {
            self.stats.frames_complete += 1;
        }
        if f.contradicts_mode() {
            self.stats.frames_off_mode += 1;
        }
        if f.columns_contradict_mode() {
            self.stats.frames_off_columns += 1;
        }
        if f.channels_off_mode {
            self.stats.frames_off_channels += 1;
        }
        if f.timing_off_mode {
            self.stats.frames_off_timing += 1;
            self.stats.off_timing_span = f.column_span;
        }
    }

    /// The counts so far (the assembler's own, in
    /// [`ScanStats::assembler`], as of the last datagram taken).
    pub fn stats(&self) -> &ScanStats {
        &self.stats
    }

    /// Ends the stream: the frame being assembled (if any packet of it
    /// arrived) and the counts.
    pub fn finish(mut self) -> (Option<RangeFrame>, ScanStats) {
        let state = self.state;
        let mut last = None;
        let mut assembler = AssemblerStats::default();
        let given_out = self.given_out;
        let mut facts = None;
        let unused = self.frame_unused_returns;
        if let Ok(a) = self.assembler(Some(state)) {
            if !given_out {
                facts = Self::facts_of(&a, unused);
            }
            assembler = a.stats();
        }
        if let Some(facts) = facts {
            last = Some(self.give_out(facts));
        }
        if let Some(f) = &last {
            self.count(f);
        }
        self.stats.assembler = assembler;
        // A frame still to give out comes before the last one.
        match self.pending.take() {
            Some(p) => {
                debug_assert!(last.is_none(), "a pending frame is complete and given out");
                (Some(p), self.stats)
            }
            None => (last, self.stats),
        }
    }
}

/// One scan's frame assembled in place: each datagram's columns written
/// straight into its donut's slice of the scan's range image, which a
/// [`crate::pipeline::Mesher`] of the rig's plan then meshes as it is — no
/// copy and no allocation per datagram or per scan. The path for a rig
/// whose controller says which donut a packet belongs to (what the C API's
/// frame object is, over the same core [`ScanAssembler`]); donuts picked
/// from the stream by the gyro or a schedule go through
/// [`crate::motor::DonutStream`] instead.
#[derive(Debug)]
pub struct ScanFrame {
    ranges: Vec<u32>,
    reflectivity: Vec<u16>,
    received: Vec<u32>,
    state: ScanState,
    donuts: u32,
    columns: u32,
    format: PacketFormat,
}

impl ScanFrame {
    /// An empty scan of `donuts` donuts of `info`'s sensor.
    pub fn new(info: &SensorInfo, donuts: u32) -> Result<Self, ScanError> {
        let format = info
            .packet_format()
            .map_err(|e| ScanError::Assembler(e.into()))?;
        let (n, words) = ScanBuffers::sizes(donuts, info.columns, &format);
        let mut scan = ScanFrame {
            ranges: vec![0; n],
            reflectivity: vec![0; n],
            received: vec![0; words],
            state: ScanState::default(),
            donuts,
            columns: info.columns,
            format,
        };
        // Checks the sizes once (donuts in 1..=64, columns above 0).
        scan.assembler().map_err(ScanError::Assembler)?;
        Ok(scan)
    }

    fn assembler(&mut self) -> Result<ScanAssembler<'_>, AssemblerError> {
        let buffers = ScanBuffers {
            ranges: &mut self.ranges,
            reflectivity: &mut self.reflectivity,
            received: &mut self.received,
        };
        ScanAssembler::new(
            buffers,
            &mut self.state,
            self.donuts,
            self.columns,
            &self.format,
        )
    }

    /// Places one lidar packet (a datagram's payload) in donut `donut`.
    pub fn push(&mut self, donut: u32, packet: &[u8]) -> Result<(), ScanPushError> {
        let donuts = self.donuts;
        // The sizes were checked in `new`.
        let Ok(mut a) = self.assembler() else {
            return Err(ScanPushError::NoSuchDonut { donut, donuts });
        };
        a.push(donut, packet)
    }

    /// Sets donut `donut`'s ranges (`columns × beams`, mm) as a whole.
    pub fn set_ranges(&mut self, donut: u32, ranges: &[u32]) -> Result<(), ScanPushError> {
        let donuts = self.donuts;
        let Ok(mut a) = self.assembler() else {
            return Err(ScanPushError::NoSuchDonut { donut, donuts });
        };
        a.set_ranges(donut, ranges)
    }

    /// Clears the scan for the next one (no allocation).
    pub fn reset(&mut self) {
        if let Ok(mut a) = self.assembler() {
            a.reset();
        }
    }

    /// Whether every donut has every column.
    pub fn is_complete(&self) -> bool {
        let words = self.received.len() / self.donuts.max(1) as usize;
        self.received
            .chunks(words.max(1))
            .all(|w| all_columns_received(w, self.columns))
    }

    /// The counts since the last reset.
    pub fn totals(&self) -> ScanTotals {
        self.state.totals(self.donuts)
    }

    /// The scan's ranges `[donut][column][beam]`, mm: what the rig's plan
    /// meshes.
    pub fn ranges(&self) -> &[u32] {
        &self.ranges
    }

    /// The reflectivities, in the ranges' order.
    pub fn reflectivity(&self) -> &[u16] {
        &self.reflectivity
    }
}

/// Assembles every frame of `datagrams` (those on the sensor's lidar port),
/// in arrival order; `progress(done, total)` is called now and then.
pub fn frames_from_datagrams(
    info: &SensorInfo,
    datagrams: &[Datagram],
    mut progress: impl FnMut(usize, usize),
) -> Result<(Vec<RangeFrame>, ScanStats), ScanError> {
    let mut assembler = FrameAssembler::new(info)?;
    let mut frames = Vec::new();
    for (k, d) in datagrams.iter().enumerate() {
        // Every 4096th datagram (a mask, no `%` per packet).
        if k & 4095 == 0 {
            progress(k, datagrams.len());
        }
        frames.extend(assembler.push(d));
    }
    let (last, stats) = assembler.finish();
    frames.extend(last);
    progress(datagrams.len(), datagrams.len());
    Ok((frames, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 16-beam, 512-column legacy sensor on port 7502.
    fn info() -> SensorInfo {
        let angles: Vec<String> = (0..16).map(|b| format!("{}", b as f64 - 8.0)).collect();
        let json = format!(
            r#"{{"beam_altitude_angles": [{a}], "beam_azimuth_angles": [{z}], "lidar_mode": "512x10"}}"#,
            a = angles.join(","),
            z = vec!["0"; 16].join(",")
        );
        SensorInfo::from_json(&json).unwrap()
    }

    /// One frame of legacy packets (every status valid).
    fn frame(info: &SensorInfo, frame_id: u16, port: u16) -> Vec<Datagram> {
        let format = info.packet_format().unwrap();
        (0..info.columns as u16)
            .step_by(16)
            .map(|first| {
                let mut b = vec![0u8; format.packet_bytes()];
                for c in 0..16 {
                    let at = format.column_offset(c);
                    let m = first + c as u16;
                    b[at + 8..at + 10].copy_from_slice(&m.to_le_bytes());
                    b[at + 10..at + 12].copy_from_slice(&frame_id.to_le_bytes());
                    for p in 0..16 {
                        let px = at + format.pixel_offset(p);
                        b[px..px + 4].copy_from_slice(&(1000 + u32::from(m)).to_le_bytes());
                    }
                    let st = at + format.column_footer_offset();
                    b[st..st + 4].copy_from_slice(&u32::MAX.to_le_bytes());
                }
                Datagram {
                    timestamp_ns: 0,
                    src_port: 7502,
                    dst_port: port,
                    payload: b,
                }
            })
            .collect()
    }

    #[test]
    fn recycled_images_give_the_same_frames_and_no_new_buffers() {
        // Frames 3..9, frame 5 missing its second packet, frame 7 ended by
        // frame 8 after one packet: with every frame given back (its image
        // scribbled over first) the frames are the same as without, the
        // missing columns zero, and the images are the recycled ones.
        let i = info();
        let mut stream = Vec::new();
        for f in 3u16..9 {
            let mut packets = frame(&i, f, 7502);
            match f {
                5 => drop(packets.remove(1)),
                7 => packets.truncate(1),
                _ => {}
            }
            stream.extend(packets);
        }
        let mut plain = FrameAssembler::new(&i).unwrap();
        let mut pooled = FrameAssembler::new(&i).unwrap();
        let (mut expected, mut got) = (Vec::new(), Vec::new());
        let mut reused = 0;
        let mut given_back: Vec<*const u32> = Vec::new();
        for d in &stream {
            expected.extend(plain.push(d));
            if let Some(mut f) = pooled.push(d) {
                got.push(f.clone());
                reused += usize::from(given_back.contains(&f.ranges.as_ptr()));
                given_back.push(f.ranges.as_ptr());
                f.ranges.fill(0xdead);
                f.reflectivity.fill(0xbeef);
                pooled.recycle(f);
            }
        }
        // An image of another size is not taken.
        let spares = pooled.spare.len();
        let mut other = got[0].clone();
        other.ranges.pop();
        pooled.recycle(other);
        assert_eq!(pooled.spare.len(), spares);
        expected.extend(plain.finish().0);
        got.extend(pooled.finish().0);
        assert_eq!(got, expected);
        assert_eq!(got.len(), 6);
        assert!(!got[2].is_complete() && got[2].ranges[16 * 16..32 * 16].iter().all(|&r| r == 0));
        // Two images alternate: every frame after the first two reuses one.
        assert_eq!(reused, got.len() - 2, "{given_back:?}");
    }

    #[test]
    fn a_fusa_sensor_read_with_a_standard_header_is_named_both_ways() {
        // The FUSA header places init_id at byte 1 and the serial at 11;
        // read with the standard header of the same size they are another
        // serial. The diagnosis gives both readings and recognises the
        // metadata's own sensor in the FUSA one.
        let fusa = PacketFormat::packed(Profile::FusaRng15Rfl8Nir8Dual, 16).unwrap();
        let other = other_header_format(&fusa).unwrap();
        assert_ne!(other.profile(), Profile::FusaRng15Rfl8Nir8Dual);
        assert_eq!(other.packet_bytes(), fusa.packet_bytes());
        // The metadata: a standard profile of the same size and 16 pixels.
        let (profile, _) = lidar_formats_of_size(fusa.packet_bytes())
            .into_iter()
            .find(|&(p, n)| n == 16 && p != Profile::FusaRng15Rfl8Nir8Dual)
            .unwrap();
        let standard = PacketFormat::packed(profile, 16).unwrap();
        assert_eq!(
            other_header_format(&standard).map(|f| f.profile()),
            Some(Profile::FusaRng15Rfl8Nir8Dual)
        );
        let legacy = PacketFormat::packed(Profile::Legacy, 16).unwrap();
        assert_eq!(other_header_format(&legacy), None);
        let mut i = info();
        i.profile = standard.profile();
        let serial = 122_247_000_785u64;
        i.prod_sn = Some(serial);
        let mut b = vec![0u8; fusa.packet_bytes()];
        b[1..4].copy_from_slice(&390_076u32.to_le_bytes()[..3]);
        b[11..16].copy_from_slice(&serial.to_le_bytes()[..5]);
        let d = Datagram {
            timestamp_ns: 0,
            src_port: 7502,
            dst_port: i.udp_port_lidar,
            payload: b,
        };
        let mut a = FrameAssembler::new(&i).unwrap();
        assert_eq!(a.push(&d), None);
        let stats = a.stats().clone();
        assert_eq!(stats.other_sensors.len(), 1, "{stats:?}");
        let (&ids, &n) = stats.other_sensors.iter().next().unwrap();
        assert_eq!(n, 1);
        assert_ne!(ids.prod_sn, serial);
        let fusa_ids = SensorIds {
            init_id: 390_076,
            prod_sn: serial,
        };
        assert_eq!(
            stats.other_sensors_other_header.get(&ids),
            Some(&(Profile::FusaRng15Rfl8Nir8Dual, fusa_ids))
        );
        let why = stats.diagnose(&i).join("\n");
        assert!(
            why.contains("serial 122247000785 (init_id 390076)"),
            "{why}"
        );
        assert!(why.contains("the metadata's own sensor"), "{why}");
        // A foreign sensor in either reading is not called the metadata's.
        i.prod_sn = Some(serial + 1);
        let mut a = FrameAssembler::new(&i).unwrap();
        a.push(&d);
        let why = a.stats().diagnose(&i).join("\n");
        assert!(
            why.contains("serial 122247000785") && !why.contains("own sensor"),
            "{why}"
        );
    }

    #[test]
    fn a_whole_frame_needs_no_diagnosis() {
        let i = info();
        let (frames, stats) = frames_from_datagrams(&i, &frame(&i, 3, 7502), |_, _| {}).unwrap();
        assert_eq!((frames.len(), stats.frames_complete), (1, 1));
        assert!(stats.diagnose(&i).is_empty());
        assert_eq!(
            stats.frames_seen,
            [FrameSeen {
                frame_id: 3,
                columns_received: 512
            }]
        );
    }

    #[test]
    fn packets_on_another_port_are_named() {
        let i = info();
        let (_, stats) = frames_from_datagrams(&i, &frame(&i, 3, 7777), |_, _| {}).unwrap();
        assert_eq!(stats.datagrams_other_port, 32);
        assert_eq!(stats.lidar_sized_other_port.get(&7777), Some(&32));
        let why = stats.diagnose(&i).join("\n");
        assert!(why.contains("32 on port 7777"), "{why}");
        assert!(
            why.contains("the metadata's lidar port 7502 got 0"),
            "{why}"
        );
        assert!(
            why.contains("32 lidar-sized packet(s) on port 7777"),
            "{why}"
        );
    }

    #[test]
    fn packets_of_another_size_are_named_with_the_formats_they_fit() {
        let i = info();
        let mut d = frame(&i, 3, 7502);
        // Half the frame, and packets of a 32-pixel sensor and IMU packets
        // on the same port.
        d.truncate(16);
        let first = d[0].clone();
        d.extend((0..3).map(|_| Datagram {
            payload: vec![0; 6464],
            ..first.clone()
        }));
        d.push(Datagram {
            payload: vec![0; 48],
            ..first
        });
        let (_, stats) = frames_from_datagrams(&i, &d, |_, _| {}).unwrap();
        assert_eq!(stats.datagrams_wrong_size, 4);
        assert_eq!(stats.assembler.packets, 16);
        let why = stats.diagnose(&i).join("\n");
        assert!(
            why.contains("3 datagram(s) of 6464 bytes on port 7502: LEGACY with 32 pixels"),
            "{why}"
        );
        assert!(why.contains("48 bytes"), "{why}");
        assert!(
            why.contains("1 frame(s) seen, none complete: frame_id (columns) 3 (256 of 512)"),
            "{why}"
        );
        assert_eq!(lidar_formats_of_size(48), []);
        assert_eq!(lidar_formats_of_size(12608), [(Profile::Legacy, 64)]);
    }

    #[test]
    fn an_empty_recording_says_so() {
        let i = info();
        let (_, stats) = frames_from_datagrams(&i, &[], |_, _| {}).unwrap();
        assert_eq!(
            stats.diagnose(&i),
            ["the recording holds no UDP datagram (IPv4 or IPv6)"]
        );
    }
}
