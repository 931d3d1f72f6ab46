//! From recorded UDP datagrams to range frames: one donut's range image per
//! sensor frame, assembled by [`oramg_core::packet::DonutAssembler`].

use std::fmt;

use oramg_core::packet::{AssemblerBuffers, AssemblerError, AssemblerStats, DonutAssembler, Push};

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
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ScanError {
    /// The sensor description does not fit the assembler.
    Assembler(AssemblerError),
}

impl fmt::Display for ScanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScanError::Assembler(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ScanError {}

/// Assembles every frame of `datagrams` (those on the sensor's lidar port),
/// in arrival order; `progress(done, total)` is called now and then.
pub fn frames_from_datagrams(
    info: &SensorInfo,
    datagrams: &[Datagram],
    mut progress: impl FnMut(usize, usize),
) -> Result<(Vec<RangeFrame>, ScanStats), ScanError> {
    let format = info
        .packet_format()
        .map_err(|e| ScanError::Assembler(e.into()))?;
    let (n, words) = AssemblerBuffers::sizes(info.columns, &format);
    let mut ranges = vec![0u32; n];
    let mut reflectivity = vec![0u16; n];
    let mut received = vec![0u32; words];
    let buffers = AssemblerBuffers {
        ranges: &mut ranges,
        reflectivity: &mut reflectivity,
        received: &mut received,
    };
    let mut a =
        DonutAssembler::new(buffers, info.columns, &format).map_err(ScanError::Assembler)?;
    let mut frames = Vec::new();
    let mut stats = ScanStats::default();
    let take = |a: &DonutAssembler<'_>, frames: &mut Vec<RangeFrame>| {
        if let Some(frame_id) = a.frame_id() {
            frames.push(RangeFrame {
                frame_id,
                ranges: a.ranges().to_vec(),
                reflectivity: a.reflectivity().to_vec(),
                columns_received: a.columns_received(),
            });
        }
    };
    for (k, d) in datagrams.iter().enumerate() {
        // Every 4096th datagram (a mask, no `%` per packet).
        if k & 4095 == 0 {
            progress(k, datagrams.len());
        }
        if d.dst_port != info.udp_port_lidar {
            stats.datagrams_other_port += 1;
            continue;
        }
        if let Push::NewFrame { .. } = a.push(&d.payload) {
            take(&a, &mut frames);
            a.start_frame();
            let _ = a.push(&d.payload);
        }
    }
    take(&a, &mut frames);
    progress(datagrams.len(), datagrams.len());
    stats.assembler = a.stats();
    stats.frames = frames.len() as u32;
    stats.frames_complete = frames
        .iter()
        .filter(|f| f.columns_received == info.columns)
        .count() as u32;
    Ok((frames, stats))
}
