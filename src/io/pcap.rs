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
//! [`MAX_BUFFERED_FRAGMENT_BYTES`]; past a limit the oldest set (first begun,
//! found in constant time through a queue) is given up
//! and counted. Its work is linear in the fragment bytes (coverage is kept
//! as a bitmap of 8-byte blocks, not re-sorted per fragment). Every record
//! that is not usable is counted in [`PcapStats`], never a panic; a file
//! that ends inside its last record keeps what came before it.

use std::borrow::Cow;
use std::cell::{Cell, RefCell};
use std::collections::{HashMap, VecDeque};
use std::io::{self, Read};
use std::rc::Rc;

use byteorder_slice::{BigEndian, LittleEndian};
use etherparse::{Ipv6ExtensionSlice, NetSlice, SlicedPacket, TransportSlice, UdpSlice};
use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionOption;
use pcap_file::pcapng::{Block, PcapNgReader};
use pcap_file::{DataLink, Endianness};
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
/// The largest IPv6 datagram payload a fragment may reach (payload length
/// is 16 bits; jumbograms are never fragmented).
const MAX_REASSEMBLED_V6_BYTES: usize = 65535;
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

/// Where a recording is damaged: reading stops there, the records before
/// it are kept, and [`PcapStats::bytes_lost`] counts what follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Damage {
    /// The file ends inside a record (its header or its data): a capture
    /// cut off while it was written, or a length field claiming more bytes
    /// than the file holds.
    CutRecord,
    /// A classic pcap record header that no capture tool writes: a
    /// captured length beyond the snap length (and libpcap's largest),
    /// longer than the packet or too short for a link header, a packet
    /// longer than libpcap's largest, or a
    /// fraction of a second of one second or more. Garbage after the last
    /// record, or a length field that lied and could not be resynchronised,
    /// reads like this.
    BadRecordHeader,
    /// A pcapng block whose length fields are inconsistent.
    BadBlock,
}

impl Damage {
    /// What the damage is, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Damage::CutRecord => "the file ends inside a record",
            Damage::BadRecordHeader => {
                "a record header no capture tool writes (garbage or a lying length)"
            }
            Damage::BadBlock => "a pcapng block with inconsistent lengths",
        }
    }
}

/// Counts of what a recording held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PcapStats {
    /// Packet records read.
    pub records: u64,
    /// Records that are neither IPv4 nor IPv6 (ARP, …).
    pub not_ip: u64,
    /// IPv6 packets seen (fragments included).
    pub ipv6: u64,
    /// IP packets that are not UDP.
    pub not_udp: u64,
    /// Records too short for their headers, or with inconsistent lengths.
    pub malformed: u64,
    /// Records captured shorter than on the wire (snap length).
    pub truncated: u64,
    /// Records of a pcapng interface whose link type is not supported.
    pub other_link_type: u64,
    /// IPv4 and IPv6 fragments seen.
    pub fragments: u64,
    /// Datagrams reassembled from fragments.
    pub reassembled: u64,
    /// Incomplete fragment sets given up on (lost fragments, a limit hit, or
    /// still incomplete at the end of the file).
    pub fragments_dropped: u64,
    /// Of [`PcapStats::fragments_dropped`], the sets given up because a
    /// reassembly limit was hit.
    pub fragments_over_limit: u64,
    /// Fragments that covered bytes an earlier fragment of the same set had
    /// given (a repeated fragment, or a stale one of a reused IP id): the
    /// later bytes were kept. Counted, since the datagram may mix two.
    pub fragments_overlapping: u64,
    /// Whether the file ended inside a record, or a record claimed more
    /// bytes than the file holds (that record and the rest are lost; the
    /// records before it are kept).
    pub truncated_last_record: bool,
    /// The damage reading stopped at, if any.
    pub damage: Option<Damage>,
    /// The file offset of the damage (the first byte not read as a record).
    pub damage_offset: Option<u64>,
    /// Bytes from the damage to the end of the file, not read as records.
    pub bytes_lost: u64,
    /// Classic pcap records whose length field disagreed with their packet's
    /// own length and were read to the packet's end instead (a plausible
    /// record header, or the end of the file, follows there).
    pub records_length_mismatch: u64,
    /// UDP datagrams delivered.
    pub datagrams: u64,
}

impl PcapStats {
    /// Whether anything in the file was damaged or cut: a damaged tail, a
    /// record whose length field lied, or a record cut by the snap length
    /// (what `oramg mesh --strict` refuses).
    pub fn is_damaged(&self) -> bool {
        self.damage.is_some() || self.records_length_mismatch > 0 || self.truncated > 0
    }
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
    RawIp,
}

impl Link {
    fn from_datalink(link: DataLink) -> Option<Self> {
        match link {
            DataLink::ETHERNET => Some(Link::Ethernet),
            DataLink::LINUX_SLL => Some(Link::LinuxCooked),
            DataLink::RAW | DataLink::IPV4 | DataLink::IPV6 => Some(Link::RawIp),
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

/// Where the reader's bytes come from: the first bytes (already read to
/// tell the container) and the rest of the input, shared so that the bytes
/// after a damaged pcapng block can still be counted.
type Source<R> = io::Chain<io::Cursor<Vec<u8>>, Shared<R>>;

/// The input, shared between pcap-file's pcapng reader and this reader,
/// counting the bytes pcap-file pulls.
struct Shared<R> {
    input: Rc<RefCell<R>>,
    pulled: Rc<Cell<u64>>,
}

impl<R: Read> Read for Shared<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.input.borrow_mut().read(buf)?;
        self.pulled.set(self.pulled.get() + n as u64);
        Ok(n)
    }
}

// One per recording: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Container<R: Read> {
    Pcap(ClassicReader<R>),
    PcapNg {
        reader: PcapNgReader<Source<R>>,
        interfaces: Vec<Interface>,
        /// The input, for counting the bytes after damage.
        input: Rc<RefCell<R>>,
        /// Bytes read by pcap-file so far, and the bytes read before it.
        pulled: Rc<Cell<u64>>,
        prefix: u64,
        /// File bytes of the blocks read whole (their length fields).
        consumed: u64,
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
    /// When the set began, in sets begun so far (the oldest set goes
    /// first; it tells a live queue entry from a stale one).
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

    /// Copies one fragment in; `None` when it contradicts the others
    /// (data past the datagram's end), else whether it overlapped bytes
    /// already given.
    fn add(&mut self, offset: usize, body: &[u8], last: bool) -> Option<bool> {
        let end = offset + body.len();
        if let Some(total) = self.total {
            if end > total || (last && end != total) {
                return None;
            }
        }
        if last {
            if self.data.len() > end {
                return None;
            }
            self.total = Some(end);
        }
        let mut overlapped = false;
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
            } else {
                overlapped = true;
            }
        }
        self.fragments += 1;
        Some(overlapped)
    }

    fn complete(&self) -> bool {
        self.total
            .is_some_and(|total| self.blocks_covered == total.div_ceil(8))
    }
}

/// Source and destination (IPv4 ones mapped into IPv6), protocol,
/// identification.
type FragmentKey = ([u8; 16], [u8; 16], u8, u32);

/// Bounded IPv4 and IPv6 fragment reassembly (one table, one set of
/// limits).
#[derive(Default)]
struct Reassembler {
    /// Keyed with FxHash: at most [`MAX_PENDING_DATAGRAMS`] sets are
    /// pending, so colliding keys a hostile capture could craft cost at
    /// most a chain of that many, and SipHash's per-lookup cost (several
    /// lookups per fragment) was most of a fragment's time.
    pending: HashMap<FragmentKey, Partial, rustc_hash::FxBuildHasher>,
    /// The sets in the order they began, for eviction oldest first in
    /// constant time. Entries of sets that completed or were dropped stay
    /// until they reach the front or the queue is compacted (their
    /// `first_seen` no longer matches a pending set's).
    order: VecDeque<(FragmentKey, u64)>,
    /// Sets begun so far.
    sets_begun: u64,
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

    fn is_live(&self, key: &FragmentKey, began: u64) -> bool {
        self.pending.get(key).is_some_and(|p| p.first_seen == began)
    }

    /// Gives up the oldest set other than `keep`; false when there is none.
    /// Amortised constant time: each queue entry is popped once.
    fn drop_oldest(&mut self, keep: &FragmentKey, stats: &mut PcapStats) -> bool {
        let mut kept = None;
        let mut dropped = false;
        while let Some((key, began)) = self.order.pop_front() {
            if !self.is_live(&key, began) {
                continue; // completed or dropped since
            }
            if key == *keep {
                kept = Some((key, began));
                continue;
            }
            self.drop_set(&key, stats, true);
            dropped = true;
            break;
        }
        if let Some(entry) = kept {
            self.order.push_front(entry);
        }
        dropped
    }

    /// Starts the queue entry of a new set and returns its `first_seen`.
    fn begin_set(&mut self, key: FragmentKey) -> u64 {
        // Stale entries are bounded too: past twice the live ones (and the
        // limit), keep only the live ones, in order (linear, amortised
        // over the pushes since the last compaction).
        if self.order.len() >= 2 * (MAX_PENDING_DATAGRAMS + self.pending.len()) {
            let mut order = std::mem::take(&mut self.order);
            order.retain(|(k, began)| self.is_live(k, *began));
            self.order = order;
        }
        self.sets_begun += 1;
        self.order.push_back((key, self.sets_begun));
        self.sets_begun
    }

    /// Takes one fragment; returns the datagram's IP payload once complete.
    fn push(
        &mut self,
        key: FragmentKey,
        offset: usize,
        body: &[u8],
        more: bool,
        limit: usize,
        stats: &mut PcapStats,
    ) -> Option<Vec<u8>> {
        stats.fragments += 1;
        let end = offset + body.len();
        // Every fragment but the last carries a multiple of 8 bytes; none
        // reaches past the largest datagram (`limit` bytes).
        if (more && body.len() % 8 != 0) || end > limit || body.is_empty() {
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
        if !self.pending.contains_key(&key) {
            let began = self.begin_set(key);
            self.pending.insert(key, Partial::new(began));
        }
        let Some(part) = self.pending.get_mut(&key) else {
            return None; // inserted just above
        };
        match part.add(offset, body, !more) {
            None => {
                // `add` changed nothing.
                stats.malformed += 1;
                self.drop_set(&key, stats, false);
                return None;
            }
            Some(overlapped) => stats.fragments_overlapping += u64::from(overlapped),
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

/// Bytes of a classic pcap file header.
const PCAP_HEADER_BYTES: usize = 24;
/// Bytes of a classic pcap record header.
const RECORD_HEADER_BYTES: usize = 16;
/// The largest record a classic pcap may hold whatever its snap length
/// says (libpcap's largest snap length); a record header claiming more (or
/// a longer packet on the wire) is damage, not a record.
pub const MAX_RECORD_BYTES: u32 = 262_144;
/// The smallest record that can hold a link header and an IP header (a raw
/// IPv4 header): shorter records are damage (a run of zero bytes, say).
const MIN_RECORD_BYTES: u32 = 14;

/// Byte order of a classic pcap.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    Little,
    Big,
}

impl Order {
    fn u32(self, b: &[u8]) -> u32 {
        let w = [b[0], b[1], b[2], b[3]];
        match self {
            Order::Little => u32::from_le_bytes(w),
            Order::Big => u32::from_be_bytes(w),
        }
    }
}

/// One classic pcap record header.
#[derive(Clone, Copy, Debug)]
struct RecordHeader {
    ts_sec: u32,
    ts_frac: u32,
    incl_len: u32,
    orig_len: u32,
}

/// A classic pcap read here, record by record, so that a damaged record
/// (a cut, a length field that lies, garbage after the last record) is
/// found at its byte offset and what follows it is counted.
struct ClassicReader<R> {
    input: R,
    /// Bytes read but not yet consumed: `buf[start..]`.
    buf: Vec<u8>,
    start: usize,
    /// File offset of `buf[start]`.
    offset: u64,
    eof: bool,
    order: Order,
    nanos: bool,
    snaplen: u32,
    link: Link,
}

impl<R: Read> ClassicReader<R> {
    /// Makes at least `n` unconsumed bytes available, if the file has them;
    /// returns how many are.
    fn fill(&mut self, n: usize) -> io::Result<usize> {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        while self.buf.len() - self.start < n && !self.eof {
            let have = self.buf.len();
            let want = (n - (have - self.start)).max(64 << 10);
            self.buf.resize(have + want, 0);
            match self.input.read(&mut self.buf[have..]) {
                Ok(0) => {
                    self.buf.truncate(have);
                    self.eof = true;
                }
                Ok(got) => self.buf.truncate(have + got),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => self.buf.truncate(have),
                Err(e) => {
                    self.buf.truncate(have);
                    return Err(e);
                }
            }
        }
        Ok(self.buf.len() - self.start)
    }

    fn available(&self) -> &[u8] {
        &self.buf[self.start..]
    }

    fn consume(&mut self, n: usize) {
        self.start += n;
        self.offset += n as u64;
    }

    /// The record header at `at` bytes past the unconsumed start (which
    /// must be available).
    fn header_at(&self, at: usize) -> RecordHeader {
        let b = &self.available()[at..at + RECORD_HEADER_BYTES];
        RecordHeader {
            ts_sec: self.order.u32(&b[0..4]),
            ts_frac: self.order.u32(&b[4..8]),
            incl_len: self.order.u32(&b[8..12]),
            orig_len: self.order.u32(&b[12..16]),
        }
    }

    /// Whether a record header could have been written by a capture tool:
    /// a fraction of a second below one second, a captured length within
    /// the snap length (or libpcap's largest) and no longer than the
    /// packet, a packet no longer than libpcap's largest, and room for a
    /// link header.
    fn plausible(&self, h: &RecordHeader) -> bool {
        let second = if self.nanos { 1_000_000_000 } else { 1_000_000 };
        h.ts_frac < second
            && h.incl_len >= MIN_RECORD_BYTES
            && h.incl_len <= self.snaplen.max(MAX_RECORD_BYTES)
            && h.incl_len <= h.orig_len
            && h.orig_len <= MAX_RECORD_BYTES
    }

    /// Reads the unconsumed bytes to the end of the file; returns how many
    /// there were (the bytes lost to damage).
    fn drain(&mut self) -> u64 {
        let mut lost = (self.buf.len() - self.start) as u64;
        self.buf.clear();
        self.start = 0;
        if !self.eof {
            // A read error here only ends the count.
            lost += io::copy(&mut self.input, &mut io::sink()).unwrap_or(0);
            self.eof = true;
        }
        lost
    }

    /// The damage at the current offset: the rest of the file is counted
    /// and the recording ends.
    fn damaged(&mut self, kind: Damage, stats: &mut PcapStats) -> RawRecord {
        stats.damage = Some(kind);
        stats.damage_offset = Some(self.offset);
        stats.truncated_last_record = kind == Damage::CutRecord;
        stats.bytes_lost = self.drain();
        RawRecord::End
    }

    /// The next record's frame, with its time and on-the-wire length.
    fn next(&mut self, stats: &mut PcapStats) -> io::Result<RawRecord> {
        let got = self.fill(RECORD_HEADER_BYTES)?;
        if got == 0 {
            return Ok(RawRecord::End);
        }
        if got < RECORD_HEADER_BYTES {
            return Ok(self.damaged(Damage::CutRecord, stats));
        }
        let h = self.header_at(0);
        if !self.plausible(&h) {
            return Ok(self.damaged(Damage::BadRecordHeader, stats));
        }
        let claimed = h.incl_len as usize;
        let avail = self.fill(RECORD_HEADER_BYTES + claimed + RECORD_HEADER_BYTES)?;
        let got = (avail - RECORD_HEADER_BYTES).min(claimed);
        // Whether a record ending at `end` is followed by a plausible record
        // header, or by the end of the file.
        let next_fits = |r: &Self, end: usize| {
            if avail >= end + RECORD_HEADER_BYTES {
                r.plausible(&r.header_at(end))
            } else {
                avail == end && r.eof
            }
        };
        let mut length = claimed;
        // When what follows the claimed length is no record, the packet's
        // own length (link header plus IP total length) may tell where the
        // record really ends: a length field that lied is read to its
        // packet's end when a plausible record header (or the end of the
        // file) follows there.
        if h.incl_len == h.orig_len && !next_fits(self, RECORD_HEADER_BYTES + claimed) {
            let frame = &self.available()[RECORD_HEADER_BYTES..RECORD_HEADER_BYTES + got];
            if let Some(packet) = packet_length(self.link, frame) {
                // Ethernet pads frames to 60 bytes.
                for true_len in [packet, packet.max(60)] {
                    if true_len != claimed
                        && true_len <= avail - RECORD_HEADER_BYTES
                        && next_fits(self, RECORD_HEADER_BYTES + true_len)
                    {
                        stats.records_length_mismatch += 1;
                        length = true_len;
                        break;
                    }
                }
            }
        }
        if length == claimed && got < claimed {
            return Ok(self.damaged(Damage::CutRecord, stats));
        }
        let frac = u64::from(h.ts_frac) * if self.nanos { 1 } else { 1000 };
        let timestamp_ns = u64::from(h.ts_sec) * 1_000_000_000 + frac;
        let frame = self.available()[RECORD_HEADER_BYTES..RECORD_HEADER_BYTES + length].to_vec();
        self.consume(RECORD_HEADER_BYTES + length);
        // A resynced record is as long as its packet.
        let orig_len = if length == claimed {
            h.orig_len
        } else {
            length as u32
        };
        Ok(RawRecord::Frame {
            timestamp_ns,
            orig_len,
            frame,
        })
    }
}

/// The bytes a link frame's packet says it spans (link header plus IP
/// total length), when it is IPv4 or IPv6 and long enough to tell.
fn packet_length(link: Link, frame: &[u8]) -> Option<usize> {
    let mut at = match link {
        Link::Ethernet => 12,
        Link::LinuxCooked => 14,
        Link::RawIp => 0,
    };
    if link != Link::RawIp {
        // EtherType (after any VLAN tags) / SLL protocol.
        let mut kind = u16::from_be_bytes([*frame.get(at)?, *frame.get(at + 1)?]);
        at += 2;
        while link == Link::Ethernet && matches!(kind, 0x8100 | 0x88A8) {
            kind = u16::from_be_bytes([*frame.get(at + 2)?, *frame.get(at + 3)?]);
            at += 4;
        }
        if !matches!(kind, 0x0800 | 0x86DD) {
            return None;
        }
    }
    let ip = frame.get(at..)?;
    match ip.first()? >> 4 {
        4 => Some(at + usize::from(u16::from_be_bytes([*ip.get(2)?, *ip.get(3)?]))),
        6 => Some(at + 40 + usize::from(u16::from_be_bytes([*ip.get(4)?, *ip.get(5)?]))),
        _ => None,
    }
}

/// What a container yielded.
enum RawRecord {
    Frame {
        timestamp_ns: u64,
        orig_len: u32,
        frame: Vec<u8>,
    },
    End,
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

/// Reads up to `buf.len()` bytes; fewer only at the end of the input.
fn read_full<R: Read>(input: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match input.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

impl<R: Read> UdpReader<R> {
    /// Reads the file header (classic pcap or pcapng, told by its magic).
    pub fn new(mut input: R) -> Result<Self, PcapError> {
        let mut magic = [0u8; 4];
        if read_full(&mut input, &mut magic)? < 4 {
            return Err(PcapError::Truncated);
        }
        let word = u32::from_le_bytes(magic);
        let container = match word {
            0xA1B2_C3D4 | 0xA1B2_3C4D | 0xD4C3_B2A1 | 0x4D3C_B2A1 => {
                let mut header = [0u8; PCAP_HEADER_BYTES];
                header[..4].copy_from_slice(&magic);
                if read_full(&mut input, &mut header[4..])? < PCAP_HEADER_BYTES - 4 {
                    return Err(PcapError::Truncated);
                }
                let order = if matches!(word, 0xA1B2_C3D4 | 0xA1B2_3C4D) {
                    Order::Little
                } else {
                    Order::Big
                };
                let nanos = matches!(word, 0xA1B2_3C4D | 0x4D3C_B2A1);
                // The link type's low 16 bits (the upper ones may carry FCS
                // information).
                let linktype = order.u32(&header[20..24]) & 0xFFFF;
                let link = Link::from_datalink(DataLink::from(linktype))
                    .ok_or(PcapError::UnsupportedLinkType(linktype))?;
                Container::Pcap(ClassicReader {
                    input,
                    buf: Vec::new(),
                    start: 0,
                    offset: PCAP_HEADER_BYTES as u64,
                    eof: false,
                    order,
                    nanos,
                    snaplen: order.u32(&header[16..20]),
                    link,
                })
            }
            PCAPNG_MAGIC => {
                // The section header's length, in the byte order its magic
                // at bytes 8..12 gives.
                let mut head = [0u8; 12];
                head[..4].copy_from_slice(&magic);
                let got = read_full(&mut input, &mut head[4..])?;
                let len = [head[4], head[5], head[6], head[7]];
                let shb_len = if head[8..12] == 0x1A2B_3C4Du32.to_le_bytes() {
                    u32::from_le_bytes(len)
                } else {
                    u32::from_be_bytes(len)
                };
                let input = Rc::new(RefCell::new(input));
                let pulled = Rc::new(Cell::new(0));
                let source = io::Cursor::new(head[..4 + got].to_vec()).chain(Shared {
                    input: input.clone(),
                    pulled: pulled.clone(),
                });
                Container::PcapNg {
                    reader: PcapNgReader::new(source).map_err(header_error)?,
                    interfaces: Vec::new(),
                    input,
                    pulled,
                    prefix: (4 + got) as u64,
                    consumed: u64::from(shb_len),
                }
            }
            magic => return Err(PcapError::NotPcap { magic }),
        };
        Ok(UdpReader {
            container,
            reassembly: Reassembler::default(),
            stats: PcapStats::default(),
            finished: false,
        })
    }

    /// The next UDP datagram; `Ok(None)` at the end of the recording (or at
    /// damage, which [`PcapStats::damage`] then tells). An error ends the
    /// recording: later calls return `Ok(None)`.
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
            Container::Pcap(reader) => match reader.next(&mut self.stats)? {
                RawRecord::End => return Ok(Record::End),
                RawRecord::Frame {
                    timestamp_ns,
                    orig_len,
                    frame,
                } => (Some(reader.link), timestamp_ns, orig_len, Cow::Owned(frame)),
            },
            Container::PcapNg {
                reader,
                interfaces,
                input,
                pulled,
                prefix,
                consumed,
            } => {
                // The section's byte order, for every block but a new
                // section header (which the reader decodes itself).
                let order = reader.section().endianness;
                let Some(raw) = reader.next_raw_block() else {
                    return Ok(Record::End);
                };
                let raw = match raw {
                    Ok(raw) => raw,
                    Err(e) => {
                        let kind = match e {
                            pcap_file::PcapError::IoError(io)
                                if io.kind() != io::ErrorKind::UnexpectedEof =>
                            {
                                return Err(PcapError::Io(io))
                            }
                            pcap_file::PcapError::IoError(_) => Damage::CutRecord,
                            _ => Damage::BadBlock,
                        };
                        // Everything past the last whole block is lost.
                        let drained =
                            io::copy(&mut *input.borrow_mut(), &mut io::sink()).unwrap_or(0);
                        let total = *prefix + pulled.get() + drained;
                        let s = &mut self.stats;
                        s.damage = Some(kind);
                        s.damage_offset = Some(*consumed);
                        s.truncated_last_record = kind == Damage::CutRecord;
                        s.bytes_lost = total.saturating_sub(*consumed);
                        return Ok(Record::End);
                    }
                };
                let kind = raw.type_;
                if kind == PCAPNG_MAGIC {
                    // Interface numbers restart in each section.
                    interfaces.clear();
                    // (The first section header was counted in `new`.)
                    *consumed += u64::from(raw.initial_len);
                    return Ok(Record::Nothing);
                }
                *consumed += u64::from(raw.initial_len);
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
        Link::RawIp => SlicedPacket::from_ip(frame),
    };
    let Ok(packet) = sliced else {
        stats.malformed += 1;
        return None;
    };
    // The fragment key (addresses, protocol, identification), offset and
    // more-fragments flag of a fragmented packet.
    let (payload, fragment) = match &packet.net {
        Some(NetSlice::Ipv4(ipv4)) => {
            let payload = ipv4.payload();
            let h = ipv4.header();
            let fragment = payload.fragmented.then(|| {
                let key = (
                    v4_mapped(h.source()),
                    v4_mapped(h.destination()),
                    u8::from(payload.ip_number),
                    u32::from(h.identification()),
                );
                let offset = usize::from(h.fragments_offset().value()) * 8;
                (key, offset, h.more_fragments(), MAX_REASSEMBLED_BYTES)
            });
            (payload, fragment)
        }
        Some(NetSlice::Ipv6(ipv6)) => {
            stats.ipv6 += 1;
            let payload = ipv6.payload();
            let h = ipv6.header();
            let mut fragment = None;
            if payload.fragmented {
                for ext in ipv6.extensions().clone() {
                    if let Ipv6ExtensionSlice::Fragment(f) = ext {
                        let key = (
                            h.source(),
                            h.destination(),
                            u8::from(payload.ip_number),
                            f.identification(),
                        );
                        let offset = usize::from(f.fragment_offset().value()) * 8;
                        fragment =
                            Some((key, offset, f.more_fragments(), MAX_REASSEMBLED_V6_BYTES));
                    }
                }
                if fragment.is_none() {
                    stats.malformed += 1;
                    return None;
                }
            }
            (payload, fragment)
        }
        _ => {
            stats.not_ip += 1;
            return None;
        }
    };
    if payload.ip_number != etherparse::IpNumber::UDP {
        stats.not_udp += 1;
        return None;
    }
    let Some((key, offset, more, limit)) = fragment else {
        return match &packet.transport {
            Some(TransportSlice::Udp(udp)) => Some(datagram(udp, timestamp_ns, stats)),
            _ => {
                stats.malformed += 1;
                None
            }
        };
    };
    let whole = reassembly.push(key, offset, payload.payload, more, limit, stats)?;
    match UdpSlice::from_slice(&whole) {
        Ok(udp) => Some(datagram(&udp, timestamp_ns, stats)),
        Err(_) => {
            stats.malformed += 1;
            None
        }
    }
}

/// An IPv4 address as an IPv4-mapped IPv6 address (fragment keys of both
/// versions in one table).
fn v4_mapped(a: [u8; 4]) -> [u8; 16] {
    let mut m = [0u8; 16];
    m[10] = 0xFF;
    m[11] = 0xFF;
    m[12..].copy_from_slice(&a);
    m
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

    const L: usize = MAX_REASSEMBLED_BYTES;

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

    /// A fragment given twice (a repeat, or a stale fragment of a reused IP
    /// id replaced by a newer one) is counted; the later bytes are kept.
    #[test]
    fn overlapping_fragments_are_counted_and_the_later_kept() {
        let p = payloads();
        let pcap = write_udp_pcap(&p[..1], 7502, 1500);
        let recs = records(&pcap);
        assert!(recs.len() > 2);
        let mut stale = recs[0].clone();
        // A byte of the first fragment's UDP payload, changed (the
        // Ethernet and IPv4 headers and the UDP header come first).
        let at = stale.len() - 1;
        stale[at] ^= 0xFF;
        let mut twice = pcap[..24].to_vec();
        twice.extend_from_slice(&stale);
        for r in &recs {
            twice.extend_from_slice(r);
        }
        let (got, stats) = parse_udp(&twice).unwrap();
        assert_eq!(stats.fragments_overlapping, 1);
        assert_eq!((got.len(), stats.reassembled), (1, 1));
        assert_eq!(got[0].payload, p[0], "the later fragment's bytes");
        let (_, clean) = parse_udp(&pcap).unwrap();
        assert_eq!(clean.fragments_overlapping, 0);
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
    fn a_full_pending_set_evicts_the_set_begun_first() {
        let mut r = Reassembler::default();
        let mut stats = PcapStats::default();
        let key = |id: u32| ([1; 16], [2; 16], 17u8, id);
        let first = [0u8; 8];
        // Sets 0..64 begin; set 0 gets a second fragment later (eviction
        // goes by when a set began, not by when it was last touched).
        for id in 0..MAX_PENDING_DATAGRAMS as u32 {
            assert!(r.push(key(id), 0, &first, true, L, &mut stats).is_none());
        }
        assert!(r.push(key(0), 8, &first, true, L, &mut stats).is_none());
        // Set 1 completes: its queue entry goes stale, and is skipped.
        let done = r.push(key(1), 8, &[5u8; 3], false, L, &mut stats);
        assert_eq!(done.map(|d| d.len()), Some(11));
        // Two new sets fit one in the free place, then evict set 0, the
        // oldest live one (set 1 is gone already).
        for id in [100, 101] {
            assert!(r.push(key(id), 0, &first, true, L, &mut stats).is_none());
        }
        assert_eq!(stats.fragments_over_limit, 1);
        assert!(!r.pending.contains_key(&key(0)));
        assert!(r.pending.contains_key(&key(2)) && r.pending.contains_key(&key(101)));
        // Next evicted: set 2, then 3, … in order, each counted once.
        for (n, id) in (200..230).enumerate() {
            assert!(r.push(key(id), 0, &first, true, L, &mut stats).is_none());
            assert!(!r.pending.contains_key(&key(2 + n as u32)));
            assert!(r.pending.contains_key(&key(3 + n as u32)));
        }
        assert_eq!(stats.fragments_over_limit, 31);
        assert_eq!(r.pending.len(), MAX_PENDING_DATAGRAMS);
        // The queue holds no more than twice the live sets and the limit.
        assert!(r.order.len() <= 2 * (2 * MAX_PENDING_DATAGRAMS) + 1);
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
                .push(
                    ([1; 16], [2; 16], 17, u32::from(id)),
                    0,
                    &body,
                    true,
                    L,
                    &mut stats
                )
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
        let key = ([1; 16], [2; 16], 17, 9);
        // A non-final fragment whose length is not a multiple of 8.
        assert!(r.push(key, 0, &[0; 12], true, L, &mut stats).is_none());
        assert_eq!(stats.malformed, 1);
        // A last fragment, then data past its end.
        assert!(r.push(key, 16, &[0; 8], false, L, &mut stats).is_none());
        assert!(r.push(key, 24, &[0; 8], true, L, &mut stats).is_none());
        assert_eq!(stats.malformed, 2);
        assert!(r.pending.is_empty());
        // Past the largest datagram.
        assert!(r.push(key, 65528, &[0; 8], false, L, &mut stats).is_none());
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
