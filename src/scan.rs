//! From recorded UDP datagrams to range frames: one donut's range image per
//! sensor frame, assembled by [`oramg_core::packet::DonutAssembler`].

use oramg_core::packet::{
    AssemblerBuffers, AssemblerError, AssemblerState, AssemblerStats, ColumnWindow, DonutAssembler,
    PacketFormat, Push, SecondReturnBuffers,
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
    /// Whether every expected column arrived.
    pub fn is_complete(&self) -> bool {
        self.columns_received == self.columns_expected
    }
}

/// Counts of a recording's frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScanStats {
    /// Packet and column counts from the assembler.
    pub assembler: AssemblerStats,
    /// Datagrams on other ports (IMU, …), ignored.
    pub datagrams_other_port: u64,
    /// Frames seen.
    pub frames: u32,
    /// Frames with every column.
    pub frames_complete: u32,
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
    columns: u32,
    lidar_port: u16,
    window: Option<ColumnWindow>,
    ranges: Vec<u32>,
    reflectivity: Vec<u16>,
    received: Vec<u32>,
    /// Second-return ranges and reflectivities (empty: single return).
    second_ranges: Vec<u32>,
    second_reflectivity: Vec<u16>,
    state: AssemblerState,
    stats: ScanStats,
}

impl FrameAssembler {
    /// An assembler of `info`'s lidar packets (those on its lidar port).
    pub fn new(info: &SensorInfo) -> Result<Self, ScanError> {
        let format = info
            .packet_format()
            .map_err(|e| ScanError::Assembler(e.into()))?;
        let (n, words) = AssemblerBuffers::sizes(info.columns, &format);
        let n2 = if format.profile().is_dual() { n } else { 0 };
        let mut a = FrameAssembler {
            format,
            columns: info.columns,
            lidar_port: info.udp_port_lidar,
            window: info.column_window,
            ranges: vec![0u32; n],
            reflectivity: vec![0u16; n],
            received: vec![0u32; words],
            second_ranges: vec![0u32; n2],
            second_reflectivity: vec![0u16; n2],
            state: AssemblerState::default(),
            stats: ScanStats::default(),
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
        Ok(a)
    }

    /// Takes one datagram; returns the frame it finished, if it starts the
    /// next one. Datagrams on other ports are counted and ignored; bad
    /// packets are counted by the assembler.
    pub fn push(&mut self, d: &Datagram) -> Option<RangeFrame> {
        if d.dst_port != self.lidar_port {
            self.stats.datagrams_other_port += 1;
            return None;
        }
        let state = self.state;
        // The buffers and format were checked in `new`: resuming cannot fail.
        let Ok(mut a) = self.assembler(Some(state)) else {
            return None;
        };
        let mut finished = None;
        if let Push::NewFrame { .. } = a.push(&d.payload) {
            finished = Self::frame_of(&a);
            a.start_frame();
            let _ = a.push(&d.payload);
        }
        let state = a.state();
        self.state = state;
        if let Some(f) = &finished {
            self.count(f);
        }
        finished
    }

    fn frame_of(a: &DonutAssembler<'_>) -> Option<RangeFrame> {
        a.frame_id().map(|frame_id| RangeFrame {
            frame_id,
            ranges: a.ranges().to_vec(),
            reflectivity: a.reflectivity().to_vec(),
            columns_received: a.columns_received(),
            columns_expected: a.columns_expected(),
            second: a
                .second_ranges()
                .zip(a.second_reflectivity())
                .map(|(r, f)| SecondReturn {
                    ranges: r.to_vec(),
                    reflectivity: f.to_vec(),
                }),
        })
    }

    fn count(&mut self, f: &RangeFrame) {
        self.stats.frames += 1;
        if f.is_complete() {
            self.stats.frames_complete += 1;
        }
    }

    /// Ends the stream: the frame being assembled (if any packet of it
    /// arrived) and the counts.
    pub fn finish(mut self) -> (Option<RangeFrame>, ScanStats) {
        let state = self.state;
        let mut last = None;
        let mut assembler = AssemblerStats::default();
        if let Ok(a) = self.assembler(Some(state)) {
            last = Self::frame_of(&a);
            assembler = a.stats();
        }
        if let Some(f) = &last {
            self.count(f);
        }
        self.stats.assembler = assembler;
        (last, self.stats)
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
