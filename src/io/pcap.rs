//! Packet recordings → UDP datagrams, read as a stream: classic pcap (either
//! byte order, micro- or nanosecond timestamps) and pcapng, through
//! [`pcap_file`]; Ethernet (with VLAN tags), Linux cooked (SLL) and raw-IPv4
//! link types, IPv4 and UDP headers through [`etherparse`]; IPv4 fragment
//! reassembly here.
//!
//! Real 1500-MTU captures of Ouster lidar packets (3392 to 24896 bytes) are
//! IP-fragmented, so datagrams are reassembled from their fragments in any
//! order. Reassembly is bounded: at most [`MAX_PENDING_DATAGRAMS`] datagrams
//! wait for fragments, each of at most [`MAX_FRAGMENTS_PER_DATAGRAM`]
//! fragments, all of them together holding at most
//! [`MAX_BUFFERED_FRAGMENT_BYTES`]; past a limit the oldest set is given up
//! and counted. Its work is linear in the fragment bytes (coverage is kept
//! as a bitmap of 8-byte blocks, not re-sorted per fragment). Every record
//! that is not usable is counted in [`PcapStats`], never a panic; a file
//! that ends inside its last record keeps what came before it.

use std::collections::HashMap;
use std::io::{self, Read};

use byteorder_slice::{BigEndian, LittleEndian};
use etherparse::{NetSlice, SlicedPacket, TransportSlice, UdpSlice};
use pcap_file::pcap::PcapReader;
use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionOption;
use pcap_file::pcapng::{Block, PcapNgReader};
use pcap_file::{DataLink, Endianness, TsResolution};
use serde::Serialize;

/// Datagrams that may wait for fragments at once; past it the oldest set is
/// given up (a lost fragment must not keep its datagram forever).
pub const MAX_PENDING_DATAGRAMS: usize = 64;
/// Fragments one datagram may arrive in; a set with more is given up. A
/// 24896-byte Ouster packet needs 17 at a 1500-byte MTU and 45 at 576.
pub const MAX_FRAGMENTS_PER_DATAGRAM: usize = 128;
/// Bytes that all pending fragment sets may hold together (each set holds
/// at most one 65535-byte datagram).
pub const MAX_BUFFERED_FRAGMENT_BYTES: usize = 2 << 20;

/// The largest IPv4 datagram payload a fragment may reach (total length is
/// 16 bits and includes the 20-byte minimum header).
const MAX_REASSEMBLED_BYTES: usize = 65535 - 20;
/// The pcapng section header block type, which is also its magic.
const PCAPNG_MAGIC: u32 = 0x0A0D_0D0A;

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PcapError {
    /// Reading failed.
    #[error("reading the recording: {0}")]
    Io(#[from] io::Error),
    /// Neither a classic pcap nor a pcapng file.
    #[error("not a pcap or pcapng file (first four bytes {magic:#010x})")]
    NotPcap {
        /// The first four bytes, little-endian.
        magic: u32,
    },
    /// A classic pcap's link type other than Ethernet, Linux cooked or raw
    /// IPv4.
    #[error("pcap link type {0} is not supported (Ethernet, Linux cooked or raw IPv4)")]
    UnsupportedLinkType(u32),
    /// The file ends inside its file header (or section header).
    #[error("the recording ends inside its file header")]
    Truncated,
    /// The container is malformed (a bad header field, a packet for an
    /// interface never described, …).
    #[error("malformed recording: {0}")]
    Malformed(#[source] pcap_file::PcapError),
}

/// Counts of what a recording held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PcapStats {
    /// Packet records read.
    pub records: u64,
    /// Records that are not IPv4 (ARP, IPv6, …).
    pub not_ipv4: u64,
    /// IPv4 packets that are not UDP.
    pub not_udp: u64,
    /// Records too short for their headers, or with inconsistent lengths.
    pub malformed: u64,
    /// Records captured shorter than on the wire (snap length).
    pub truncated: u64,
    /// Records of a pcapng interface whose link type is not supported.
    pub other_link_type: u64,
    /// IPv4 fragments seen.
    pub fragments: u64,
    /// Datagrams reassembled from fragments.
    pub reassembled: u64,
    /// Incomplete fragment sets given up on (lost fragments, a limit hit, or
    /// still incomplete at the end of the file).
    pub fragments_dropped: u64,
    /// Of [`PcapStats::fragments_dropped`], the sets given up because a
    /// reassembly limit was hit.
    pub fragments_over_limit: u64,
    /// Whether the file ended inside a record, or a record claimed more
    /// bytes than the file holds (that record and the rest are lost; the
    /// records before it are kept).
    pub truncated_last_record: bool,
    /// UDP datagrams delivered.
    pub datagrams: u64,
}

/// One UDP datagram.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Datagram {
    /// Capture time, ns since the epoch.
    pub timestamp_ns: u64,
    /// Source port.
    pub src_port: u16,
    /// Destination port.
    pub dst_port: u16,
    /// Payload.
    pub payload: Vec<u8>,
}

/// The link layers this reader decodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Link {
    Ethernet,
    LinuxCooked,
    RawIpv4,
}

impl Link {
    fn from_datalink(link: DataLink) -> Option<Self> {
        match link {
            DataLink::ETHERNET => Some(Link::Ethernet),
            DataLink::LINUX_SLL => Some(Link::LinuxCooked),
            DataLink::RAW | DataLink::IPV4 => Some(Link::RawIpv4),
            _ => None,
        }
    }
}

/// A pcapng interface: its link layer and how its timestamps read as ns.
#[derive(Clone, Copy, Debug)]
struct Interface {
    link: Option<Link>,
    /// `if_tsresol`: bit 7 clear, 10^-n s per tick; set, 2^-n s.
    ts_resolution: u8,
    /// `if_tsoffset`, seconds.
    ts_offset_s: u64,
}

impl Interface {
    fn timestamp_ns(&self, ticks: u64) -> u64 {
        let ticks = u128::from(ticks);
        let exponent = u32::from(self.ts_resolution & 0x7F);
        let ns = if self.ts_resolution & 0x80 == 0 {
            match exponent {
                0..=9 => ticks * 10u128.pow(9 - exponent),
                // At most 10^-127 s per tick: the quotient fits; 10^38 is
                // the largest power of ten a u128 holds.
                _ => ticks / 10u128.pow((exponent - 9).min(38)),
            }
        } else if exponent < 64 {
            (ticks * 1_000_000_000) >> exponent
        } else {
            0
        };
        let offset = u128::from(self.ts_offset_s) * 1_000_000_000;
        u64::try_from(ns + offset).unwrap_or(u64::MAX)
    }
}

type Source<R> = io::Chain<io::Cursor<[u8; 4]>, R>;

enum Container<R: Read> {
    Pcap {
        reader: PcapReader<Source<R>>,
        link: Link,
        nanos: bool,
    },
    PcapNg {
        reader: PcapNgReader<Source<R>>,
        interfaces: Vec<Interface>,
    },
}

/// Fragments of one datagram being reassembled.
struct Partial {
    data: Vec<u8>,
    /// One bit per 8-byte block of `data` that a fragment has filled.
    covered: Vec<u64>,
    blocks_covered: usize,
    fragments: usize,
    /// The datagram's length, once its last fragment has arrived.
    total: Option<usize>,
    /// Record number of its first fragment (the oldest set goes first).
    first_seen: u64,
}

impl Partial {
    fn new(first_seen: u64) -> Self {
        Partial {
            data: Vec::new(),
            covered: Vec::new(),
            blocks_covered: 0,
            fragments: 0,
            total: None,
            first_seen,
        }
    }

    /// Copies one fragment in; false when it contradicts the others (data
    /// past the datagram's end).
    fn add(&mut self, offset: usize, body: &[u8], last: bool) -> bool {
        let end = offset + body.len();
        if let Some(total) = self.total {
            if end > total || (last && end != total) {
                return false;
            }
        }
        if last {
            if self.data.len() > end {
                return false;
            }
            self.total = Some(end);
        }
        if self.data.len() < end {
            self.data.resize(end, 0);
        }
        self.data[offset..end].copy_from_slice(body);
        let blocks = end.div_ceil(8);
        if self.covered.len() * 64 < blocks {
            self.covered.resize(blocks.div_ceil(64), 0);
        }
        for block in offset / 8..blocks {
            let (word, bit) = (block / 64, 1u64 << (block % 64));
            if self.covered[word] & bit == 0 {
                self.covered[word] |= bit;
                self.blocks_covered += 1;
            }
        }
        self.fragments += 1;
        true
    }

    fn complete(&self) -> bool {
        self.total
            .is_some_and(|total| self.blocks_covered == total.div_ceil(8))
    }
}

type FragmentKey = ([u8; 4], [u8; 4], u8, u16);

/// Bounded IPv4 fragment reassembly.
#[derive(Default)]
struct Reassembler {
    pending: HashMap<FragmentKey, Partial>,
    buffered_bytes: usize,
}

impl Reassembler {
    fn drop_set(&mut self, key: &FragmentKey, stats: &mut PcapStats, over_limit: bool) {
        if let Some(p) = self.pending.remove(key) {
            self.buffered_bytes -= p.data.len();
            stats.fragments_dropped += 1;
            stats.fragments_over_limit += u64::from(over_limit);
        }
    }

    /// Gives up the oldest set other than `keep`; false when there is none.
    fn drop_oldest(&mut self, keep: &FragmentKey, stats: &mut PcapStats) -> bool {
        // A scan of at most MAX_PENDING_DATAGRAMS sets: constant per call.
        let oldest = self
            .pending
            .iter()
            .filter(|(k, _)| *k != keep)
            .min_by_key(|(_, p)| p.first_seen)
            .map(|(k, _)| *k);
        match oldest {
            Some(k) => {
                self.drop_set(&k, stats, true);
                true
            }
            None => false,
        }
    }

    /// Takes one fragment; returns the datagram's IP payload once complete.
    fn push(
        &mut self,
        key: FragmentKey,
        offset: usize,
        body: &[u8],
        more: bool,
        stats: &mut PcapStats,
    ) -> Option<Vec<u8>> {
        stats.fragments += 1;
        let end = offset + body.len();
        // Every fragment but the last carries a multiple of 8 bytes; none
        // reaches past the largest datagram.
        if (more && body.len() % 8 != 0) || end > MAX_REASSEMBLED_BYTES || body.is_empty() {
            stats.malformed += 1;
            return None;
        }
        let (held, fragments) = self
            .pending
            .get(&key)
            .map_or((0, 0), |p| (p.data.len(), p.fragments));
        if fragments >= MAX_FRAGMENTS_PER_DATAGRAM {
            self.drop_set(&key, stats, true);
            return None;
        }
        if fragments == 0
            && self.pending.len() >= MAX_PENDING_DATAGRAMS
            && !self.pending.contains_key(&key)
        {
            self.drop_oldest(&key, stats);
        }
        let grows_by = end.saturating_sub(held);
        while self.buffered_bytes + grows_by > MAX_BUFFERED_FRAGMENT_BYTES {
            if !self.drop_oldest(&key, stats) {
                break;
            }
        }
        let part = self
            .pending
            .entry(key)
            .or_insert_with(|| Partial::new(stats.records));
        if !part.add(offset, body, !more) {
            // `add` changed nothing.
            stats.malformed += 1;
            self.drop_set(&key, stats, false);
            return None;
        }
        self.buffered_bytes += part.data.len() - held;
        if !part.complete() {
            return None;
        }
        let done = self.pending.remove(&key)?;
        self.buffered_bytes -= done.data.len();
        stats.reassembled += 1;
        Some(done.data)
    }
}

/// Reads the UDP datagrams of a recording one at a time, holding only the
/// current record and pending fragments in memory.
pub struct UdpReader<R: Read> {
    container: Container<R>,
    reassembly: Reassembler,
    stats: PcapStats,
    finished: bool,
}

impl<R: Read> std::fmt::Debug for UdpReader<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UdpReader")
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// What one record yielded.
enum Record {
    Datagram(Datagram),
    Nothing,
    End,
}

impl<R: Read> UdpReader<R> {
    /// Reads the file header (classic pcap or pcapng, told by its magic).
    pub fn new(mut input: R) -> Result<Self, PcapError> {
        let mut magic = [0u8; 4];
        let mut got = 0;
        while got < 4 {
            match input.read(&mut magic[got..]) {
                Ok(0) => return Err(PcapError::Truncated),
                Ok(n) => got += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(PcapError::Io(e)),
            }
        }
        let word = u32::from_le_bytes(magic);
        let source = io::Cursor::new(magic).chain(input);
        let container = match word {
            0xA1B2_C3D4 | 0xA1B2_3C4D | 0xD4C3_B2A1 | 0x4D3C_B2A1 => {
                let reader = PcapReader::new(source).map_err(header_error)?;
                let header = reader.header();
                let link = Link::from_datalink(header.datalink)
                    .ok_or(PcapError::UnsupportedLinkType(u32::from(header.datalink)))?;
                Container::Pcap {
                    nanos: header.ts_resolution == TsResolution::NanoSecond,
                    reader,
                    link,
                }
            }
            PCAPNG_MAGIC => Container::PcapNg {
                reader: PcapNgReader::new(source).map_err(header_error)?,
                interfaces: Vec::new(),
            },
            magic => return Err(PcapError::NotPcap { magic }),
        };
        Ok(UdpReader {
            container,
            reassembly: Reassembler::default(),
            stats: PcapStats::default(),
            finished: false,
        })
    }

    /// The next UDP datagram; `Ok(None)` at the end of the recording.
    /// An error ends the recording: later calls return `Ok(None)`.
    pub fn next_datagram(&mut self) -> Result<Option<Datagram>, PcapError> {
        while !self.finished {
            let record = self.next_record();
            if record.is_err() {
                self.finished = true;
            }
            match record? {
                Record::Datagram(d) => return Ok(Some(d)),
                Record::Nothing => {}
                Record::End => {
                    self.finished = true;
                    // Sets still waiting will never complete.
                    self.stats.fragments_dropped += self.reassembly.pending.len() as u64;
                    self.reassembly = Reassembler::default();
                }
            }
        }
        Ok(None)
    }

    /// Counts so far (final once [`UdpReader::next_datagram`] returned
    /// `Ok(None)`).
    pub fn stats(&self) -> PcapStats {
        self.stats
    }

    fn next_record(&mut self) -> Result<Record, PcapError> {
        let (link, timestamp_ns, orig_len, data) = match &mut self.container {
            Container::Pcap {
                reader,
                link,
                nanos,
            } => {
                let Some(raw) = reader.next_raw_packet() else {
                    return Ok(Record::End);
                };
                let raw = match raw {
                    Ok(raw) => raw,
                    Err(e) => return record_error(e, &mut self.stats),
                };
                let frac = u64::from(raw.ts_frac) * if *nanos { 1 } else { 1000 };
                let ts = u64::from(raw.ts_sec) * 1_000_000_000 + frac;
                (Some(*link), ts, raw.orig_len, raw.data)
            }
            Container::PcapNg { reader, interfaces } => {
                // The section's byte order, for every block but a new
                // section header (which the reader decodes itself).
                let order = reader.section().endianness;
                let Some(raw) = reader.next_raw_block() else {
                    return Ok(Record::End);
                };
                let raw = match raw {
                    Ok(raw) => raw,
                    Err(e) => return record_error(e, &mut self.stats),
                };
                let kind = raw.type_;
                if kind == PCAPNG_MAGIC {
                    // Interface numbers restart in each section.
                    interfaces.clear();
                    return Ok(Record::Nothing);
                }
                // Decoded here, block by block, so that a malformed block
                // is counted and passed over rather than ending the file.
                let block = match order {
                    Endianness::Big => raw.try_into_block::<BigEndian>(),
                    Endianness::Little => raw.try_into_block::<LittleEndian>(),
                };
                // (A malformed section header or interface description ends
                // the read: pcap-file decodes those itself, as Malformed.)
                let Ok(block) = block else {
                    const PACKET_BLOCKS: [u32; 3] = [2, 3, 6];
                    self.stats.records += u64::from(PACKET_BLOCKS.contains(&kind));
                    self.stats.malformed += 1;
                    return Ok(Record::Nothing);
                };
                let (interface_id, ticks, orig_len, data) = match block {
                    Block::InterfaceDescription(idb) => {
                        let mut i = Interface {
                            link: Link::from_datalink(idb.linktype),
                            ts_resolution: 6,
                            ts_offset_s: 0,
                        };
                        for option in &idb.options {
                            match option {
                                InterfaceDescriptionOption::IfTsResol(r) => i.ts_resolution = *r,
                                InterfaceDescriptionOption::IfTsOffset(o) => i.ts_offset_s = *o,
                                _ => {}
                            }
                        }
                        interfaces.push(i);
                        return Ok(Record::Nothing);
                    }
                    // pcap-file reads the raw tick count into a Duration as
                    // if it were ns; the interface says what a tick is.
                    Block::EnhancedPacket(epb) => (
                        epb.interface_id,
                        u64::try_from(epb.timestamp.as_nanos()).unwrap_or(u64::MAX),
                        epb.original_len,
                        epb.data,
                    ),
                    Block::Packet(pb) => (
                        u32::from(pb.interface_id),
                        pb.timestamp,
                        pb.original_len,
                        pb.data,
                    ),
                    // No timestamp; always interface 0.
                    Block::SimplePacket(spb) => (0, 0, spb.original_len, spb.data),
                    _ => return Ok(Record::Nothing),
                };
                let Some(i) = interfaces.get(interface_id as usize) else {
                    // A packet of an interface never described.
                    self.stats.records += 1;
                    self.stats.malformed += 1;
                    return Ok(Record::Nothing);
                };
                (i.link, i.timestamp_ns(ticks), orig_len, data)
            }
        };
        self.stats.records += 1;
        let Some(link) = link else {
            self.stats.other_link_type += 1;
            return Ok(Record::Nothing);
        };
        if (data.len() as u64) < u64::from(orig_len) {
            self.stats.truncated += 1;
            return Ok(Record::Nothing);
        }
        Ok(
            match decode(
                link,
                &data,
                timestamp_ns,
                &mut self.reassembly,
                &mut self.stats,
            ) {
                Some(d) => Record::Datagram(d),
                None => Record::Nothing,
            },
        )
    }
}

impl<R: Read> Iterator for UdpReader<R> {
    type Item = Result<Datagram, PcapError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_datagram().transpose()
    }
}

fn header_error(e: pcap_file::PcapError) -> PcapError {
    match e {
        pcap_file::PcapError::IoError(io) if io.kind() == io::ErrorKind::UnexpectedEof => {
            PcapError::Truncated
        }
        pcap_file::PcapError::IoError(io) => PcapError::Io(io),
        other => PcapError::Malformed(other),
    }
}

/// A failed record: the end of the file inside it ends the recording
/// (counted), anything else is an error.
fn record_error(e: pcap_file::PcapError, stats: &mut PcapStats) -> Result<Record, PcapError> {
    match e {
        pcap_file::PcapError::IoError(io) if io.kind() == io::ErrorKind::UnexpectedEof => {
            stats.truncated_last_record = true;
            Ok(Record::End)
        }
        pcap_file::PcapError::IoError(io) => Err(PcapError::Io(io)),
        other => Err(PcapError::Malformed(other)),
    }
}

/// One record's link frame → its UDP datagram, if it completes one.
fn decode(
    link: Link,
    frame: &[u8],
    timestamp_ns: u64,
    reassembly: &mut Reassembler,
    stats: &mut PcapStats,
) -> Option<Datagram> {
    let sliced = match link {
        Link::Ethernet => SlicedPacket::from_ethernet(frame),
        Link::LinuxCooked => SlicedPacket::from_linux_sll(frame),
        Link::RawIpv4 => SlicedPacket::from_ip(frame),
    };
    let Ok(packet) = sliced else {
        stats.malformed += 1;
        return None;
    };
    let Some(NetSlice::Ipv4(ipv4)) = &packet.net else {
        stats.not_ipv4 += 1;
        return None;
    };
    let payload = ipv4.payload();
    if payload.ip_number != etherparse::IpNumber::UDP {
        stats.not_udp += 1;
        return None;
    }
    if !payload.fragmented {
        return match &packet.transport {
            Some(TransportSlice::Udp(udp)) => Some(datagram(udp, timestamp_ns, stats)),
            _ => {
                stats.malformed += 1;
                None
            }
        };
    }
    let header = ipv4.header();
    let key = (
        header.source(),
        header.destination(),
        u8::from(payload.ip_number),
        header.identification(),
    );
    let offset = usize::from(header.fragments_offset().value()) * 8;
    let whole = reassembly.push(key, offset, payload.payload, header.more_fragments(), stats)?;
    match UdpSlice::from_slice(&whole) {
        Ok(udp) => Some(datagram(&udp, timestamp_ns, stats)),
        Err(_) => {
            stats.malformed += 1;
            None
        }
    }
}

fn datagram(udp: &UdpSlice<'_>, timestamp_ns: u64, stats: &mut PcapStats) -> Datagram {
    stats.datagrams += 1;
    Datagram {
        timestamp_ns,
        src_port: udp.source_port(),
        dst_port: udp.destination_port(),
        payload: udp.payload().to_vec(),
    }
}

/// Reads a whole recording (classic pcap or pcapng) as a stream and returns
/// its UDP datagrams.
pub fn read_udp<R: Read>(input: R) -> Result<(Vec<Datagram>, PcapStats), PcapError> {
    let mut reader = UdpReader::new(input)?;
    let mut out = Vec::new();
    while let Some(d) = reader.next_datagram()? {
        out.push(d);
    }
    Ok((out, reader.stats()))
}

/// [`read_udp`] on a recording held in memory.
pub fn parse_udp(bytes: &[u8]) -> Result<(Vec<Datagram>, PcapStats), PcapError> {
    read_udp(bytes)
}

/// Writes a classic little-endian Ethernet pcap holding one IPv4/UDP
/// datagram per payload, fragmented to `mtu` bytes of IP packet (test and
/// simulation helper).
pub fn write_udp_pcap(payloads: &[Vec<u8>], dst_port: u16, mtu: usize) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&0xA1B2_C3D4u32.to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&65535u32.to_le_bytes());
    out.extend_from_slice(&1u32.to_le_bytes());
    let step = (mtu.max(28) - 20) / 8 * 8;
    for (n, payload) in payloads.iter().enumerate() {
        let mut datagram = Vec::with_capacity(payload.len() + 8);
        datagram.extend_from_slice(&7502u16.to_be_bytes());
        datagram.extend_from_slice(&dst_port.to_be_bytes());
        datagram.extend_from_slice(&((payload.len() + 8) as u16).to_be_bytes());
        datagram.extend_from_slice(&[0, 0]);
        datagram.extend_from_slice(payload);
        let mut offset = 0;
        while offset < datagram.len() {
            let end = (offset + step).min(datagram.len());
            let more = end < datagram.len();
            let mut ip = vec![0x45, 0];
            ip.extend_from_slice(&((20 + end - offset) as u16).to_be_bytes());
            ip.extend_from_slice(&(n as u16).to_be_bytes());
            let flags = (u16::from(more) << 13) | (offset / 8) as u16;
            ip.extend_from_slice(&flags.to_be_bytes());
            ip.extend_from_slice(&[64, 17, 0, 0, 10, 5, 5, 1, 10, 5, 5, 2]);
            ip.extend_from_slice(&datagram[offset..end]);
            let mut frame = vec![0u8; 12];
            frame.extend_from_slice(&0x0800u16.to_be_bytes());
            frame.extend_from_slice(&ip);
            out.extend_from_slice(&(n as u32).to_le_bytes());
            out.extend_from_slice(&0u32.to_le_bytes());
            out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
            out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
            out.extend_from_slice(&frame);
            offset = end;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn payloads() -> Vec<Vec<u8>> {
        (0..3)
            .map(|k| (0..6464u32).map(|i| (i * 7 + k) as u8).collect())
            .collect()
    }

    /// The records of a classic little-endian pcap written by
    /// [`write_udp_pcap`], each with its 16-byte record header.
    fn records(pcap: &[u8]) -> Vec<Vec<u8>> {
        let mut records = Vec::new();
        let mut at = 24;
        while at < pcap.len() {
            let incl = u32::from_le_bytes(pcap[at + 8..at + 12].try_into().unwrap()) as usize;
            records.push(pcap[at..at + 16 + incl].to_vec());
            at += 16 + incl;
        }
        records
    }

    #[test]
    fn reassembles_fragments() {
        let p = payloads();
        let pcap = write_udp_pcap(&p, 7502, 1500);
        let (got, stats) = parse_udp(&pcap).unwrap();
        assert_eq!(got.len(), 3);
        assert_eq!(got[1].payload, p[1]);
        assert_eq!(got[0].dst_port, 7502);
        assert_eq!(got[2].timestamp_ns, 2_000_000_000);
        assert_eq!(stats.reassembled, 3);
        assert_eq!(stats.fragments, 3 * 5);
        assert_eq!(stats.fragments_dropped, 0);
    }

    #[test]
    fn reassembles_fragments_out_of_order() {
        let p = payloads();
        let pcap = write_udp_pcap(&p[..1], 7502, 1500);
        let mut shuffled = pcap[..24].to_vec();
        for r in records(&pcap).into_iter().rev() {
            shuffled.extend_from_slice(&r);
        }
        let (got, stats) = parse_udp(&shuffled).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].payload, p[0]);
        assert_eq!(stats.reassembled, 1);
    }

    #[test]
    fn duplicated_fragments_reassemble_once() {
        let p = payloads();
        let pcap = write_udp_pcap(&p[..1], 7502, 1500);
        let recs = records(&pcap);
        let mut doubled = pcap[..24].to_vec();
        // The first fragment three times, then the rest.
        for r in std::iter::repeat_n(&recs[0], 2).chain(&recs) {
            doubled.extend_from_slice(r);
        }
        let (got, stats) = parse_udp(&doubled).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].payload, p[0]);
        assert_eq!(stats.fragments, recs.len() as u64 + 2);
    }

    #[test]
    fn bad_files_are_errors_and_bad_records_counted() {
        assert!(matches!(
            parse_udp(b"\x0a\x0d\x0d\x0b0000000000000000000000"),
            Err(PcapError::NotPcap { .. })
        ));
        assert!(matches!(parse_udp(b"\xd4\xc3"), Err(PcapError::Truncated)));
        assert!(matches!(
            parse_udp(&write_udp_pcap(&[], 7502, 1500)[..20]),
            Err(PcapError::Truncated)
        ));
        let mut pcap = write_udp_pcap(&payloads()[..1], 7502, 9000);
        pcap[20] = 9; // link type
        assert!(matches!(
            parse_udp(&pcap),
            Err(PcapError::UnsupportedLinkType(9))
        ));
        // A lost fragment: the datagram is dropped and counted.
        let pcap = write_udp_pcap(&payloads()[..1], 7502, 1500);
        let recs = records(&pcap);
        let mut lossy = pcap[..24].to_vec();
        for r in &recs[1..] {
            lossy.extend_from_slice(r);
        }
        let (got, stats) = parse_udp(&lossy).unwrap();
        assert!(got.is_empty());
        assert_eq!(stats.fragments_dropped, 1);
        assert_eq!(stats.fragments_over_limit, 0);
    }

    #[test]
    fn a_cut_last_record_keeps_the_ones_before() {
        let p = payloads();
        let mut pcap = write_udp_pcap(&p, 7502, 9000);
        pcap.truncate(pcap.len() - 10);
        let (got, stats) = parse_udp(&pcap).unwrap();
        assert_eq!(got.len(), 2);
        assert_eq!(got[1].payload, p[1]);
        assert!(stats.truncated_last_record);
        assert_eq!(stats.records, 2);
        // Cut inside the record header too.
        let whole = write_udp_pcap(&p, 7502, 9000);
        let cut = whole.len() - records(&whole)[2].len() + 7;
        let (got, stats) = parse_udp(&whole[..cut]).unwrap();
        assert_eq!(got.len(), 2);
        assert!(stats.truncated_last_record);
        let (_, stats) = parse_udp(&whole).unwrap();
        assert!(!stats.truncated_last_record);
    }

    #[test]
    fn reassembly_stays_within_its_limits() {
        // Many datagrams whose last fragment never comes: at most
        // MAX_PENDING_DATAGRAMS wait, the others are given up and counted.
        let n = 3 * MAX_PENDING_DATAGRAMS;
        let p: Vec<Vec<u8>> = (0..n).map(|k| vec![k as u8; 6000]).collect();
        let pcap = write_udp_pcap(&p, 7502, 1500);
        let recs = records(&pcap);
        let per = recs.len() / n;
        let mut lossy = pcap[..24].to_vec();
        for (k, r) in recs.iter().enumerate() {
            if k % per != per - 1 {
                lossy.extend_from_slice(r);
            }
        }
        let (got, stats) = parse_udp(&lossy).unwrap();
        assert!(got.is_empty());
        assert_eq!(stats.fragments_dropped, n as u64);
        assert_eq!(
            stats.fragments_over_limit,
            (n - MAX_PENDING_DATAGRAMS) as u64
        );

        // One datagram in more fragments than allowed (8 bytes each).
        let pcap = write_udp_pcap(&[vec![7u8; 8 * MAX_FRAGMENTS_PER_DATAGRAM + 100]], 7502, 28);
        let (got, stats) = parse_udp(&pcap).unwrap();
        assert!(got.is_empty());
        assert_eq!(stats.fragments_over_limit, 1);

        // A reassembler fed past its byte limit keeps at most that much.
        let mut r = Reassembler::default();
        let mut stats = PcapStats::default();
        let body = vec![0u8; 60_000];
        for id in 0..200u16 {
            assert!(r
                .push(([1; 4], [2; 4], 17, id), 0, &body, true, &mut stats)
                .is_none());
            assert!(r.buffered_bytes <= MAX_BUFFERED_FRAGMENT_BYTES);
            assert_eq!(
                r.buffered_bytes,
                r.pending.values().map(|p| p.data.len()).sum::<usize>()
            );
        }
        // The byte limit, not the set count, bounded it.
        assert!(r.pending.len() < MAX_PENDING_DATAGRAMS);
        assert_eq!(stats.fragments_over_limit, 200 - r.pending.len() as u64);
    }

    #[test]
    fn contradicting_fragments_are_malformed() {
        let mut r = Reassembler::default();
        let mut stats = PcapStats::default();
        let key = ([1; 4], [2; 4], 17, 9);
        // A non-final fragment whose length is not a multiple of 8.
        assert!(r.push(key, 0, &[0; 12], true, &mut stats).is_none());
        assert_eq!(stats.malformed, 1);
        // A last fragment, then data past its end.
        assert!(r.push(key, 16, &[0; 8], false, &mut stats).is_none());
        assert!(r.push(key, 24, &[0; 8], true, &mut stats).is_none());
        assert_eq!(stats.malformed, 2);
        assert!(r.pending.is_empty());
        // Past the largest datagram.
        assert!(r.push(key, 65528, &[0; 8], false, &mut stats).is_none());
        assert_eq!(stats.malformed, 3);
    }

    #[test]
    fn pcapng_tick_resolutions() {
        let i = |r, o| Interface {
            link: None,
            ts_resolution: r,
            ts_offset_s: o,
        };
        assert_eq!(i(6, 0).timestamp_ns(1_500_000), 1_500_000_000);
        assert_eq!(i(9, 0).timestamp_ns(42), 42);
        assert_eq!(i(12, 0).timestamp_ns(42_000), 42);
        assert_eq!(i(0x80 | 10, 0).timestamp_ns(1024), 1_000_000_000);
        assert_eq!(i(3, 2).timestamp_ns(1), 2_001_000_000);
        assert_eq!(i(127, 0).timestamp_ns(u64::MAX), 0);
    }
}
