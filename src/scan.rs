//! From recorded UDP datagrams to range frames: one donut's range image per
//! sensor frame, assembled by [`oramg_core::packet::DonutAssembler`].

use std::fmt;

use oramg_core::packet::{AssemblerError, AssemblerStats, DonutAssembler, Profile, Push};

use crate::io::metadata::{SensorInfo, UdpProfile};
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
    let profile = match info.profile {
        UdpProfile::Legacy => Profile::Legacy,
        UdpProfile::Rng19Rfl8Sig16Nir16 => Profile::Rng19Rfl8Sig16Nir16,
    };
    let n = info.columns as usize * info.beams() as usize;
    let mut ranges = vec![0u32; n];
    let mut reflectivity = vec![0u16; n];
    let mut received = vec![0u32; (info.columns as usize).div_ceil(32)];
    let mut a = DonutAssembler::new(
        &mut ranges,
        &mut reflectivity,
        &mut received,
        info.columns,
        info.beams(),
        info.pixels_per_column,
        info.channel_offset,
        info.channel_stride,
    )
    .map_err(ScanError::Assembler)?
    .with_profile(profile);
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
        if k % 4096 == 0 {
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
