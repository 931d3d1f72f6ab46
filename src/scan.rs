//! From recorded UDP datagrams to range frames: one donut's range image per
//! sensor frame, assembled by [`oramg_core::packet::DonutAssembler`].

use oramg_core::packet::{
    AssemblerBuffers, AssemblerError, AssemblerState, AssemblerStats, DonutAssembler, PacketFormat,
    Push,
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
    ranges: Vec<u32>,
    reflectivity: Vec<u16>,
    received: Vec<u32>,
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
        let mut a = FrameAssembler {
            format,
            columns: info.columns,
            lidar_port: info.udp_port_lidar,
            ranges: vec![0u32; n],
            reflectivity: vec![0u16; n],
            received: vec![0u32; words],
            state: AssemblerState::default(),
            stats: ScanStats::default(),
        };
        // Checks the buffers and the format once, and clears the buffers.
        let columns = a.columns;
        let format = a.format;
        a.state = DonutAssembler::new(a.buffers(), columns, &format)
            .map_err(ScanError::Assembler)?
            .state();
        Ok(a)
    }

    fn buffers(&mut self) -> AssemblerBuffers<'_> {
        AssemblerBuffers {
            ranges: &mut self.ranges,
            reflectivity: &mut self.reflectivity,
            received: &mut self.received,
        }
    }

    /// Takes one datagram; returns the frame it finished, if it starts the
    /// next one. Datagrams on other ports are counted and ignored; bad
    /// packets are counted by the assembler.
    pub fn push(&mut self, d: &Datagram) -> Option<RangeFrame> {
        if d.dst_port != self.lidar_port {
            self.stats.datagrams_other_port += 1;
            return None;
        }
        let (columns, format, state) = (self.columns, self.format, self.state);
        let buffers = AssemblerBuffers {
            ranges: &mut self.ranges,
            reflectivity: &mut self.reflectivity,
            received: &mut self.received,
        };
        // The buffers and format were checked in `new`: resuming cannot fail.
        let Ok(mut a) = DonutAssembler::resume(buffers, columns, &format, state) else {
            return None;
        };
        let mut finished = None;
        if let Push::NewFrame { .. } = a.push(&d.payload) {
            finished = Self::frame_of(&a);
            a.start_frame();
            let _ = a.push(&d.payload);
        }
        self.state = a.state();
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
        })
    }

    fn count(&mut self, f: &RangeFrame) {
        self.stats.frames += 1;
        if f.columns_received == self.columns {
            self.stats.frames_complete += 1;
        }
    }

    /// Ends the stream: the frame being assembled (if any packet of it
    /// arrived) and the counts.
    pub fn finish(mut self) -> (Option<RangeFrame>, ScanStats) {
        let (columns, format, state) = (self.columns, self.format, self.state);
        let buffers = AssemblerBuffers {
            ranges: &mut self.ranges,
            reflectivity: &mut self.reflectivity,
            received: &mut self.received,
        };
        let mut last = None;
        let mut assembler = AssemblerStats::default();
        if let Ok(a) = DonutAssembler::resume(buffers, columns, &format, state) {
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
