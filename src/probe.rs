//! The inventory of any recording, with or without metadata: UDP ports,
//! datagram sizes, which lidar packet formats (profile, pixels per column)
//! each size fits, the sensor ids in the packet headers, and the frames
//! each port's packets make and how complete they are. With metadata, also
//! what [`FrameAssembler`] made of the recording and, when no frame is
//! complete, why ([`ScanStats::diagnose`]). `oramg probe` prints it.

use std::collections::btree_map::Entry;
use std::collections::BTreeMap;
use std::io::Read;

use oramg_core::packet::{LidarPacket, PacketFormat, Profile};
use serde::Serialize;

use crate::io::metadata::SensorInfo;
use crate::io::pcap::{Datagram, PcapError, PcapStats, UdpReader};
use crate::scan::{
    lidar_formats_of_size, FrameAssembler, FrameSeen, ScanStats, SensorIds, MAX_FRAMES_LISTED,
    MAX_OTHER_SENSORS,
};

/// Lidar modes (columns per frame) a sensor runs at, smallest first.
pub const LIDAR_MODE_COLUMNS: [u32; 4] = [512, 1024, 2048, 4096];
/// Ports the inventory lists one by one; datagrams to further ports are
/// only counted ([`Inventory::datagrams_unlisted`]), so a hostile file
/// cannot make it grow without bound.
pub const MAX_PORTS_LISTED: usize = 256;
/// Datagram sizes listed per port; further sizes are only counted.
pub const MAX_SIZES_PER_PORT: usize = 64;
/// Frames are tracked for measurement_ids below this (the largest lidar
/// mode); columns with larger ids are not counted into a frame.
pub const MAX_TRACKED_COLUMNS: usize = 4096;

/// A packet format a datagram size fits.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FormatFit {
    /// The profile's metadata name (`udp_profile_lidar`).
    pub profile: &'static str,
    /// Pixels per column.
    pub pixels_per_column: usize,
}

/// The datagrams of one size on one port.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SizeInventory {
    /// Datagrams of this size.
    pub datagrams: u64,
    /// The lidar packet formats of this size (empty: not a lidar packet,
    /// e.g. the 48-byte IMU packets).
    pub fits: Vec<FormatFit>,
    /// The sensor ids in the packet headers (profiles other than legacy),
    /// at most [`MAX_OTHER_SENSORS`], with their counts.
    pub sensors: Vec<(SensorIds, u64)>,
    /// Where the size fits the FUSA profile as well as a standard one
    /// (whose header [`SizeInventory::sensors`] is read with): the same
    /// packets' ids read with the FUSA header (init id at byte 1, serial
    /// at byte 11). Without metadata nothing tells the two headers apart,
    /// so both readings are given.
    pub sensors_if_fusa: Vec<(SensorIds, u64)>,
    /// Frames the packets make, read as the first fitting format: the
    /// first [`MAX_FRAMES_LISTED`] in order.
    pub frames: Vec<FrameSeen>,
    /// Frames seen in all.
    pub frames_total: u64,
    /// Where the size fits the FUSA profile too ([`SizeInventory::sensors_if_fusa`]):
    /// the frames read with the FUSA header (its 32-bit frame_id at byte
    /// 12), the first [`MAX_FRAMES_LISTED`].
    pub frames_if_fusa: Vec<FrameSeen>,
    /// Frames seen in all with the FUSA header.
    pub frames_total_if_fusa: u64,
    /// One more than the largest measurement_id seen.
    pub columns_seen: u32,
    /// The smallest lidar mode that holds every measurement_id seen.
    pub columns_per_frame_guess: Option<u32>,
    /// Frames with [`SizeInventory::columns_per_frame_guess`] columns.
    pub frames_complete_guess: u64,
}

/// The datagrams to one UDP port.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PortInventory {
    /// Destination port.
    pub port: u16,
    /// Datagrams to it.
    pub datagrams: u64,
    /// By length, in bytes (at most [`MAX_SIZES_PER_PORT`]).
    pub sizes: BTreeMap<usize, SizeInventory>,
}

/// What the metadata made of the recording.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct MetadataCheck {
    /// The metadata's lidar port.
    pub lidar_port: u16,
    /// Its profile.
    pub profile: &'static str,
    /// Its pixels per column.
    pub pixels_per_column: usize,
    /// The length of its lidar packets.
    pub packet_bytes: usize,
    /// Its columns per frame.
    pub columns: u32,
    /// Its serial number, if given.
    pub prod_sn: Option<u64>,
    /// Its initialization id, if given.
    pub init_id: Option<u32>,
    /// Packets taken.
    pub packets: u32,
    /// Packets refused because their CRC-64 did not match (firmware 3.x).
    pub packets_bad_crc: u32,
    /// What the refused packets mean (empty when none was).
    pub crc: Option<String>,
    /// Datagrams on the lidar port of another length.
    pub datagrams_wrong_size: u64,
    /// Right-sized packets of another sensor.
    pub datagrams_other_sensor: u64,
    /// Frames seen.
    pub frames: u32,
    /// Frames with every column.
    pub frames_complete: u32,
    /// Why no frame is complete (empty when one is).
    pub diagnosis: Vec<String>,
}

/// The inventory of a recording.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Inventory {
    /// What the reader counted (records, IPv6, fragments, damage).
    pub pcap: PcapStats,
    /// Every destination port, in port order (at most
    /// [`MAX_PORTS_LISTED`]).
    pub ports: Vec<PortInventory>,
    /// Datagrams to ports or of sizes past [`MAX_PORTS_LISTED`] and
    /// [`MAX_SIZES_PER_PORT`]: counted, not listed.
    pub datagrams_unlisted: u64,
    /// With metadata: what it made of the recording.
    pub metadata: Option<MetadataCheck>,
}

/// The frames of one packet format: each frame's columns, by frame_id.
struct FrameCounter {
    format: PacketFormat,
    frame: Option<u16>,
    /// One bit per measurement_id below [`MAX_TRACKED_COLUMNS`].
    received: Vec<u64>,
    columns: u32,
    max_column: Option<u16>,
    /// One more than the largest measurement_id of a finished frame.
    columns_seen: u32,
}

impl FrameCounter {
    fn new(format: PacketFormat) -> Self {
        FrameCounter {
            format,
            frame: None,
            received: vec![0; MAX_TRACKED_COLUMNS / 64],
            columns: 0,
            max_column: None,
            columns_seen: 0,
        }
    }

    /// Takes a packet; the frame it ended, if it began another.
    fn push(&mut self, payload: &[u8]) -> Option<FrameSeen> {
        let format = self.format;
        let packet = LidarPacket::new_checked(payload, &format).ok()?;
        let first = packet.column(0);
        // Packets as the SDK writes them carry the status in column 0 only.
        let first_only = first.is_valid() && packet.columns().skip(1).all(|c| c.status() == 0);
        let frame_id = packet
            .columns()
            .find(|c| c.is_valid())
            .map(|c| c.frame_id())?;
        let ended = if self.frame.is_some_and(|f| f != frame_id) {
            self.finish()
        } else {
            None
        };
        self.frame = Some(frame_id);
        for col in packet.columns() {
            if !(col.is_valid() || first_only) {
                continue;
            }
            let m = col.measurement_id();
            if usize::from(m) >= MAX_TRACKED_COLUMNS {
                continue;
            }
            let (word, bit) = (usize::from(m >> 6), 1u64 << (m & 63));
            if self.received[word] & bit == 0 {
                self.received[word] |= bit;
                self.columns += 1;
                self.max_column = Some(self.max_column.map_or(m, |x| x.max(m)));
            }
        }
        ended
    }

    /// Ends the frame in progress.
    fn finish(&mut self) -> Option<FrameSeen> {
        let frame_id = self.frame.take()?;
        let seen = FrameSeen {
            frame_id,
            columns_received: self.columns,
        };
        if let Some(m) = self.max_column {
            self.columns_seen = self.columns_seen.max(u32::from(m) + 1);
        }
        self.received.fill(0);
        self.columns = 0;
        self.max_column = None;
        Some(seen)
    }
}

/// Adds a finished frame to a listing (the first [`MAX_FRAMES_LISTED`]).
fn list_frame(frames: &mut Vec<FrameSeen>, total: &mut u64, f: Option<FrameSeen>) {
    if let Some(f) = f {
        *total += 1;
        if frames.len() < MAX_FRAMES_LISTED {
            frames.push(f);
        }
    }
}

/// Frames of one (port, size), read as one packet format (and, where the
/// size fits the FUSA profile too, as it).
struct FrameTracker {
    standard: FrameCounter,
    /// The FUSA format of the same size, where the first fitting format
    /// is another.
    fusa: Option<FrameCounter>,
}

impl FrameTracker {
    fn new(format: PacketFormat, fusa: Option<PacketFormat>) -> Self {
        FrameTracker {
            standard: FrameCounter::new(format),
            fusa: fusa.map(FrameCounter::new),
        }
    }

    fn push(&mut self, payload: &[u8], inv: &mut SizeInventory) {
        let count = |list: &mut Vec<(SensorIds, u64)>, p: &LidarPacket<'_>| {
            if let (Some(init_id), Some(prod_sn)) = (p.init_id(), p.serial_number()) {
                let ids = SensorIds { init_id, prod_sn };
                if let Some(e) = list.iter_mut().find(|(i, _)| *i == ids) {
                    e.1 += 1;
                } else if list.len() < MAX_OTHER_SENSORS {
                    list.push((ids, 1));
                }
            }
        };
        let format = self.standard.format;
        if let Ok(p) = LidarPacket::new_checked(payload, &format) {
            count(&mut inv.sensors, &p);
        }
        if let Some(fusa) = &mut self.fusa {
            let format = fusa.format;
            if let Ok(p) = LidarPacket::new_checked(payload, &format) {
                count(&mut inv.sensors_if_fusa, &p);
            }
            let ended = fusa.push(payload);
            list_frame(
                &mut inv.frames_if_fusa,
                &mut inv.frames_total_if_fusa,
                ended,
            );
        }
        let ended = self.standard.push(payload);
        list_frame(&mut inv.frames, &mut inv.frames_total, ended);
    }

    fn finish(&mut self, inv: &mut SizeInventory) {
        let ended = self.standard.finish();
        list_frame(&mut inv.frames, &mut inv.frames_total, ended);
        inv.columns_seen = inv.columns_seen.max(self.standard.columns_seen);
        if let Some(fusa) = &mut self.fusa {
            let ended = fusa.finish();
            list_frame(
                &mut inv.frames_if_fusa,
                &mut inv.frames_total_if_fusa,
                ended,
            );
        }
    }
}

/// Builds an [`Inventory`] from datagrams given one at a time.
pub struct Prober {
    ports: BTreeMap<u16, PortInventory>,
    unlisted: u64,
    trackers: BTreeMap<(u16, usize), FrameTracker>,
    assembler: Option<(FrameAssembler, SensorInfo)>,
}

impl std::fmt::Debug for Prober {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prober")
            .field("ports", &self.ports.len())
            .finish_non_exhaustive()
    }
}

impl Prober {
    /// A prober; with `info`, the recording is also assembled as that
    /// metadata reads it (an error if the metadata does not make a packet
    /// format).
    pub fn new(info: Option<&SensorInfo>) -> Result<Self, crate::scan::ScanError> {
        let assembler = match info {
            Some(i) => Some((FrameAssembler::new(i)?, i.clone())),
            None => None,
        };
        Ok(Prober {
            ports: BTreeMap::new(),
            unlisted: 0,
            trackers: BTreeMap::new(),
            assembler,
        })
    }

    /// Takes one datagram.
    pub fn push(&mut self, d: &Datagram) {
        if let Some((a, _)) = &mut self.assembler {
            // Frames come out of the assembler's counts; the images are
            // not needed here.
            let _ = a.push(d);
        }
        let len = d.payload.len();
        if !self.ports.contains_key(&d.dst_port) && self.ports.len() >= MAX_PORTS_LISTED {
            self.unlisted += 1;
            return;
        }
        let port = self
            .ports
            .entry(d.dst_port)
            .or_insert_with(|| PortInventory {
                port: d.dst_port,
                ..PortInventory::default()
            });
        port.datagrams += 1;
        if !port.sizes.contains_key(&len) && port.sizes.len() >= MAX_SIZES_PER_PORT {
            self.unlisted += 1;
            return;
        }
        let inv = port.sizes.entry(len).or_insert_with(|| SizeInventory {
            fits: lidar_formats_of_size(len)
                .iter()
                .map(|(p, n)| FormatFit {
                    profile: p.name(),
                    pixels_per_column: *n,
                })
                .collect(),
            ..SizeInventory::default()
        });
        inv.datagrams += 1;
        // Only sizes of a lidar format are tracked (bounded by the formats
        // and MAX_PORTS_LISTED).
        let key = (d.dst_port, len);
        let tracker = match self.trackers.entry(key) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(v) => {
                let fits = lidar_formats_of_size(len);
                let format = fits
                    .first()
                    .and_then(|&(p, n)| PacketFormat::packed(p, n).ok());
                let Some(format) = format else { return };
                let fusa = fits
                    .iter()
                    .skip(1)
                    .find(|(p, _)| *p == Profile::FusaRng15Rfl8Nir8Dual)
                    .and_then(|&(p, n)| PacketFormat::packed(p, n).ok());
                v.insert(FrameTracker::new(format, fusa))
            }
        };
        tracker.push(&d.payload, inv);
    }

    /// The inventory, with the reader's counts.
    pub fn finish(mut self, pcap: PcapStats) -> Inventory {
        for ((port, len), tracker) in &mut self.trackers {
            if let Some(inv) = self.ports.get_mut(port).and_then(|p| p.sizes.get_mut(len)) {
                tracker.finish(inv);
                let guess = LIDAR_MODE_COLUMNS
                    .into_iter()
                    .find(|&c| inv.columns_seen > 0 && c >= inv.columns_seen);
                inv.columns_per_frame_guess = guess;
                inv.frames_complete_guess = guess.map_or(0, |c| {
                    inv.frames
                        .iter()
                        .filter(|f| f.columns_received == c)
                        .count() as u64
                });
            }
        }
        let metadata = self.assembler.map(|(a, info)| {
            let (_, scan) = a.finish();
            check(&info, &scan)
        });
        Inventory {
            pcap,
            ports: self.ports.into_values().collect(),
            datagrams_unlisted: self.unlisted,
            metadata,
        }
    }
}

fn check(info: &SensorInfo, scan: &ScanStats) -> MetadataCheck {
    MetadataCheck {
        lidar_port: info.udp_port_lidar,
        profile: info.profile.name(),
        pixels_per_column: info.pixels_per_column,
        packet_bytes: info.packet_format().map_or(0, |f| f.packet_bytes()),
        columns: info.columns,
        prod_sn: info.prod_sn,
        init_id: info.init_id,
        packets: scan.assembler.packets,
        packets_bad_crc: scan.assembler.packets_bad_crc,
        crc: (scan.assembler.packets_bad_crc > 0)
            .then(|| crate::scan::crc_text(scan.assembler.packets_bad_crc, info)),
        datagrams_wrong_size: scan.datagrams_wrong_size,
        datagrams_other_sensor: scan.datagrams_other_sensor,
        frames: scan.frames,
        frames_complete: scan.frames_complete,
        diagnosis: scan.diagnose(info),
    }
}

/// Reads a recording and returns its inventory (with `info`, also what
/// that metadata makes of it).
pub fn probe<R: Read>(input: R, info: Option<&SensorInfo>) -> Result<Inventory, ProbeError> {
    let mut reader = UdpReader::new(input)?;
    let mut prober = Prober::new(info)?;
    while let Some(d) = reader.next_datagram()? {
        prober.push(&d);
    }
    Ok(prober.finish(reader.stats()))
}

/// Why a recording could not be probed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProbeError {
    /// The recording could not be read.
    #[error(transparent)]
    Pcap(#[from] PcapError),
    /// The metadata does not make a packet format.
    #[error(transparent)]
    Scan(#[from] crate::scan::ScanError),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::pcap::write_udp_pcap;
    use oramg_core::packet::Profile;

    /// Two frames of 512 columns of legacy 16-pixel packets (statuses in
    /// the first column only, as the SDK writes them), the second missing
    /// its last packet, plus IMU-sized datagrams.
    #[test]
    fn probe_lists_sizes_formats_and_frames() {
        let format = PacketFormat::packed(Profile::Legacy, 16).unwrap();
        let mut payloads = Vec::new();
        for frame_id in [7u16, 8] {
            let packets = if frame_id == 7 { 32 } else { 31 };
            for k in 0..packets {
                let mut b = vec![0u8; format.packet_bytes()];
                for c in 0..16 {
                    let at = format.column_offset(c);
                    b[at + 8..at + 10].copy_from_slice(&(16 * k + c as u16).to_le_bytes());
                    b[at + 10..at + 12].copy_from_slice(&frame_id.to_le_bytes());
                    if c == 0 {
                        let st = at + format.column_footer_offset();
                        b[st..st + 4].copy_from_slice(&u32::MAX.to_le_bytes());
                    }
                }
                payloads.push(b);
            }
        }
        let pcap = write_udp_pcap(&payloads, 7502, 1500);
        let inv = probe(&pcap[..], None).unwrap();
        assert_eq!(inv.ports.len(), 1);
        let port = &inv.ports[0];
        assert_eq!((port.port, port.datagrams), (7502, 63));
        let size = &port.sizes[&3392];
        assert_eq!(
            size.fits,
            [FormatFit {
                profile: "LEGACY",
                pixels_per_column: 16
            }]
        );
        assert_eq!(size.frames_total, 2);
        assert_eq!(
            size.frames
                .iter()
                .map(|f| f.columns_received)
                .collect::<Vec<_>>(),
            [512, 496]
        );
        assert_eq!(size.columns_per_frame_guess, Some(512));
        assert_eq!(size.frames_complete_guess, 1);
        assert!(inv.metadata.is_none());
        assert_eq!(inv.pcap.reassembled, 63);
        assert_eq!(inv.datagrams_unlisted, 0);
    }

    /// Datagrams to many ports and of many sizes: the inventory stays
    /// within its limits and counts the rest.
    #[test]
    fn the_inventory_is_bounded() {
        let mut prober = Prober::new(None).unwrap();
        let mut n = 0u64;
        for port in 0..(MAX_PORTS_LISTED as u16 + 10) {
            for len in 0..3 {
                prober.push(&Datagram {
                    timestamp_ns: 0,
                    src_port: 1,
                    dst_port: port,
                    payload: vec![0; len],
                });
                n += 1;
            }
        }
        for len in 0..(MAX_SIZES_PER_PORT + 5) {
            prober.push(&Datagram {
                timestamp_ns: 0,
                src_port: 1,
                dst_port: 0,
                payload: vec![0; 100 + len],
            });
            n += 1;
        }
        let inv = prober.finish(PcapStats::default());
        assert_eq!(inv.ports.len(), MAX_PORTS_LISTED);
        assert!(inv
            .ports
            .iter()
            .all(|p| p.sizes.len() <= MAX_SIZES_PER_PORT));
        let listed: u64 = inv
            .ports
            .iter()
            .flat_map(|p| p.sizes.values())
            .map(|s| s.datagrams)
            .sum();
        assert_eq!(listed + inv.datagrams_unlisted, n);
        assert_eq!(
            inv.datagrams_unlisted,
            10 * 3 + (3 + MAX_SIZES_PER_PORT + 5 - MAX_SIZES_PER_PORT) as u64
        );
    }
}
