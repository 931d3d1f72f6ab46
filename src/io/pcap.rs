//! Classic pcap recordings → UDP datagrams: Ethernet (with VLAN tags), Linux
//! cooked and raw-IPv4 link types, IPv4 with fragment reassembly, UDP.
//!
//! Real 1500-MTU captures of Ouster lidar packets (3392 to 24896 bytes) are
//! IP-fragmented, so datagrams are reassembled from their fragments in any
//! order. Every record that is not usable is counted in [`PcapStats`], never
//! a panic.

use std::collections::HashMap;
use std::fmt;
use std::io::{self, Read};

/// Why a recording could not be read.
#[derive(Debug)]
#[non_exhaustive]
pub enum PcapError {
    /// Reading failed.
    Io(io::Error),
    /// Not a classic pcap file (pcapng is not supported).
    NotPcap {
        /// The first four bytes.
        magic: u32,
    },
    /// A link type other than Ethernet, Linux cooked or raw IPv4.
    UnsupportedLinkType(u32),
    /// A record header claims more bytes than the file has.
    Truncated,
}

impl fmt::Display for PcapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PcapError::Io(e) => write!(f, "reading pcap: {e}"),
            PcapError::NotPcap { magic } => write!(
                f,
                "not a classic pcap file (magic {magic:#010x}; pcapng is not supported)"
            ),
            PcapError::UnsupportedLinkType(t) => write!(
                f,
                "pcap link type {t} is not supported (Ethernet, Linux cooked or raw IPv4)"
            ),
            PcapError::Truncated => f.write_str("pcap file ends inside a record"),
        }
    }
}

impl std::error::Error for PcapError {}

impl From<io::Error> for PcapError {
    fn from(e: io::Error) -> Self {
        PcapError::Io(e)
    }
}

/// Counts of what a recording held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PcapStats {
    /// Records read.
    pub records: u64,
    /// Records that are not IPv4 (ARP, IPv6, …).
    pub not_ipv4: u64,
    /// IPv4 packets that are not UDP.
    pub not_udp: u64,
    /// Records too short for their headers, or with inconsistent lengths.
    pub malformed: u64,
    /// Records captured shorter than on the wire (snap length).
    pub truncated: u64,
    /// IPv4 fragments seen.
    pub fragments: u64,
    /// Datagrams reassembled from fragments.
    pub reassembled: u64,
    /// Incomplete fragment sets given up on.
    pub fragments_dropped: u64,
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

#[derive(Default)]
struct Partial {
    data: Vec<u8>,
    covered: Vec<(usize, usize)>,
    total: Option<usize>,
    first_seen: u64,
}

impl Partial {
    fn complete(&self) -> bool {
        let Some(total) = self.total else {
            return false;
        };
        let mut spans = self.covered.clone();
        spans.sort_unstable();
        let mut reach = 0;
        for (s, e) in spans {
            if s > reach {
                return false;
            }
            reach = reach.max(e);
        }
        reach >= total
    }
}

/// Reads a whole classic pcap recording and returns its UDP datagrams.
pub fn read_udp<R: Read>(mut input: R) -> Result<(Vec<Datagram>, PcapStats), PcapError> {
    let mut bytes = Vec::new();
    input.read_to_end(&mut bytes)?;
    parse_udp(&bytes)
}

fn take<'a>(bytes: &'a [u8], at: &mut usize, n: usize) -> Option<&'a [u8]> {
    let s = bytes.get(*at..at.checked_add(n)?)?;
    *at += n;
    Some(s)
}

/// Parses a classic pcap recording held in memory.
pub fn parse_udp(bytes: &[u8]) -> Result<(Vec<Datagram>, PcapStats), PcapError> {
    let mut at = 0;
    let header = take(bytes, &mut at, 24).ok_or(PcapError::Truncated)?;
    let magic = u32::from_le_bytes([header[0], header[1], header[2], header[3]]);
    let (little, nanos) = match magic {
        0xA1B2_C3D4 => (true, false),
        0xA1B2_3C4D => (true, true),
        0xD4C3_B2A1 => (false, false),
        0x4D3C_B2A1 => (false, true),
        _ => return Err(PcapError::NotPcap { magic }),
    };
    let word = |b: &[u8]| {
        let a = [b[0], b[1], b[2], b[3]];
        if little {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        }
    };
    let link = word(&header[20..24]);
    if !matches!(link, 1 | 113 | 101 | 228) {
        return Err(PcapError::UnsupportedLinkType(link));
    }
    let mut stats = PcapStats::default();
    let mut out = Vec::new();
    let mut pending: HashMap<(u32, u32, u16), Partial> = HashMap::new();
    while at < bytes.len() {
        let rec = take(bytes, &mut at, 16).ok_or(PcapError::Truncated)?;
        let (sec, frac, incl, orig) = (
            word(&rec[0..4]),
            word(&rec[4..8]),
            word(&rec[8..12]) as usize,
            word(&rec[12..16]) as usize,
        );
        let frame = take(bytes, &mut at, incl).ok_or(PcapError::Truncated)?;
        stats.records += 1;
        if incl < orig {
            stats.truncated += 1;
            continue;
        }
        let ts = u64::from(sec) * 1_000_000_000 + u64::from(frac) * if nanos { 1 } else { 1000 };
        let ip = match link {
            1 => ethernet_payload(frame),
            113 => frame
                .get(14..)
                .filter(|_| {
                    frame.len() >= 16 && u16::from_be_bytes([frame[14], frame[15]]) == 0x0800
                })
                .map(|_| &frame[16..]),
            _ => Some(frame),
        };
        let Some(ip) = ip else {
            stats.not_ipv4 += 1;
            continue;
        };
        ipv4(ip, ts, &mut stats, &mut pending, &mut out);
        // Give up on fragment sets that wait for long (by record count).
        if pending.len() > 64 {
            let oldest = pending
                .iter()
                .min_by_key(|(_, p)| p.first_seen)
                .map(|(k, _)| *k);
            if let Some(k) = oldest {
                pending.remove(&k);
                stats.fragments_dropped += 1;
            }
        }
    }
    stats.fragments_dropped += pending.len() as u64;
    Ok((out, stats))
}

fn ethernet_payload(frame: &[u8]) -> Option<&[u8]> {
    let mut at = 12;
    loop {
        let ty = u16::from_be_bytes([*frame.get(at)?, *frame.get(at + 1)?]);
        match ty {
            0x8100 | 0x88A8 => at += 4, // VLAN tag
            0x0800 => return frame.get(at + 2..),
            _ => return None,
        }
    }
}

fn ipv4(
    ip: &[u8],
    ts: u64,
    stats: &mut PcapStats,
    pending: &mut HashMap<(u32, u32, u16), Partial>,
    out: &mut Vec<Datagram>,
) {
    if ip.len() < 20 || ip[0] >> 4 != 4 {
        stats.not_ipv4 += 1;
        return;
    }
    let ihl = usize::from(ip[0] & 0x0F) * 4;
    let total = usize::from(u16::from_be_bytes([ip[2], ip[3]]));
    if ihl < 20 || total < ihl || total > ip.len() {
        stats.malformed += 1;
        return;
    }
    if ip[9] != 17 {
        stats.not_udp += 1;
        return;
    }
    let id = u16::from_be_bytes([ip[4], ip[5]]);
    let flags = u16::from_be_bytes([ip[6], ip[7]]);
    let more = flags & 0x2000 != 0;
    let offset = usize::from(flags & 0x1FFF) * 8;
    let src = u32::from_be_bytes([ip[12], ip[13], ip[14], ip[15]]);
    let dst = u32::from_be_bytes([ip[16], ip[17], ip[18], ip[19]]);
    let body = &ip[ihl..total];
    if !more && offset == 0 {
        udp(body, ts, stats, out);
        return;
    }
    stats.fragments += 1;
    let key = (src, dst, id);
    let part = pending.entry(key).or_insert_with(|| Partial {
        first_seen: stats.records,
        ..Partial::default()
    });
    let end = offset + body.len();
    if part.data.len() < end {
        part.data.resize(end, 0);
    }
    part.data[offset..end].copy_from_slice(body);
    part.covered.push((offset, end));
    if !more {
        part.total = Some(end);
    }
    if part.complete() {
        if let Some(done) = pending.remove(&key) {
            stats.reassembled += 1;
            let total = done.total.unwrap_or(done.data.len());
            udp(&done.data[..total], ts, stats, out);
        }
    }
}

fn udp(body: &[u8], ts: u64, stats: &mut PcapStats, out: &mut Vec<Datagram>) {
    if body.len() < 8 {
        stats.malformed += 1;
        return;
    }
    let len = usize::from(u16::from_be_bytes([body[4], body[5]]));
    if len < 8 || len > body.len() {
        stats.malformed += 1;
        return;
    }
    stats.datagrams += 1;
    out.push(Datagram {
        timestamp_ns: ts,
        src_port: u16::from_be_bytes([body[0], body[1]]),
        dst_port: u16::from_be_bytes([body[2], body[3]]),
        payload: body[8..len].to_vec(),
    });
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

    #[test]
    fn reassembles_fragments() {
        let p = payloads();
        let pcap = write_udp_pcap(&p, 7502, 1500);
        let (got, stats) = parse_udp(&pcap).unwrap();
        assert_eq!(got.len(), 3);
        assert_eq!(got[1].payload, p[1]);
        assert_eq!(got[0].dst_port, 7502);
        assert_eq!(stats.reassembled, 3);
        assert_eq!(stats.fragments, 3 * 5);
    }

    #[test]
    fn reassembles_fragments_out_of_order() {
        let p = payloads();
        let pcap = write_udp_pcap(&p[..1], 7502, 1500);
        // Split into records and reverse them.
        let mut records = Vec::new();
        let mut at = 24;
        while at < pcap.len() {
            let incl = u32::from_le_bytes(pcap[at + 8..at + 12].try_into().unwrap()) as usize;
            records.push(pcap[at..at + 16 + incl].to_vec());
            at += 16 + incl;
        }
        records.reverse();
        let mut shuffled = pcap[..24].to_vec();
        for r in records {
            shuffled.extend_from_slice(&r);
        }
        let (got, stats) = parse_udp(&shuffled).unwrap();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].payload, p[0]);
        assert_eq!(stats.reassembled, 1);
    }

    #[test]
    fn bad_files_are_errors_and_bad_records_counted() {
        assert!(matches!(
            parse_udp(b"\x0a\x0d\x0d\x0a0000000000000000000000"),
            Err(PcapError::NotPcap { .. })
        ));
        let mut pcap = write_udp_pcap(&payloads()[..1], 7502, 9000);
        pcap.truncate(pcap.len() - 10);
        assert!(matches!(parse_udp(&pcap), Err(PcapError::Truncated)));
        let mut pcap = write_udp_pcap(&payloads()[..1], 7502, 9000);
        pcap[20] = 9; // link type
        assert!(matches!(
            parse_udp(&pcap),
            Err(PcapError::UnsupportedLinkType(9))
        ));
        // A lost fragment: the datagram is dropped and counted.
        let pcap = write_udp_pcap(&payloads()[..1], 7502, 1500);
        let incl = u32::from_le_bytes(pcap[24 + 8..24 + 12].try_into().unwrap()) as usize;
        let mut lossy = pcap[..24].to_vec();
        lossy.extend_from_slice(&pcap[24 + 16 + incl..]);
        let (got, stats) = parse_udp(&lossy).unwrap();
        assert!(got.is_empty());
        assert_eq!(stats.fragments_dropped, 1);
    }
}
