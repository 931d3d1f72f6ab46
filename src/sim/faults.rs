//! Hostile and damaged input, generated: the adversarial IPv4 fragment
//! floods the reassembly limits are measured on, and (for the soak) lidar
//! packet streams with loss, duplication, reordering, truncation and bit
//! flips.

/// A classic little-endian Ethernet pcap of `fragments` IPv4 fragments,
/// each carrying 8 bytes with "more fragments" set, so no datagram ever
/// completes. With `one_set` every fragment belongs to one datagram (same
/// id, offsets 0, 8, 16, … wrapping at the 13-bit offset field); otherwise
/// each fragment starts a datagram of its own (ids and sources counted
/// up), so the pending set is always full.
pub fn fragment_flood(fragments: usize, one_set: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(24 + fragments * 58);
    out.extend_from_slice(&0xA1B2_C3D4u32.to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&65535u32.to_le_bytes());
    out.extend_from_slice(&1u32.to_le_bytes());
    for k in 0..fragments {
        let (id, source, offset_blocks) = if one_set {
            (7u16, 1u16, (k % 8000) as u16)
        } else {
            (k as u16, (k >> 16) as u16, 0)
        };
        let mut frame = vec![0u8; 12];
        frame.extend_from_slice(&0x0800u16.to_be_bytes());
        frame.extend_from_slice(&[0x45, 0]);
        frame.extend_from_slice(&(20u16 + 8).to_be_bytes());
        frame.extend_from_slice(&id.to_be_bytes());
        frame.extend_from_slice(&((1u16 << 13) | offset_blocks).to_be_bytes());
        frame.extend_from_slice(&[64, 17, 0, 0, 10, 5]);
        frame.extend_from_slice(&source.to_be_bytes());
        frame.extend_from_slice(&[10, 5, 5, 2]);
        frame.extend_from_slice(&[0xAB; 8]);
        out.extend_from_slice(&(k as u32).to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
        out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
        out.extend_from_slice(&frame);
    }
    out
}
