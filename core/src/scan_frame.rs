//! One scan's frame assembled in place: every donut's packets written
//! straight into that donut's slice of the scan's range image, in caller
//! memory, with no copy and no allocation — the zero-copy acquisition path
//! of a rig whose controller says which donut a packet belongs to (the C
//! API's frame object is this type behind the boundary).
//!
//! The scan's image is `donuts × columns × beams` ranges and
//! reflectivities (donut-major, then `[column][beam]`, the plan's point
//! order) and `donuts × ⌈columns / 32⌉` received-column words. What a
//! donut's [`DonutAssembler`] keeps between packets is in a [`ScanState`],
//! a small `Copy` value the caller keeps beside the buffers, so a
//! [`ScanAssembler`] can be made over them for each call (as a C boundary
//! does) or kept.

use core::fmt;

use crate::limits::MAX_DONUTS;
use crate::packet::{
    AssemblerBuffers, AssemblerError, AssemblerState, AssemblerStats, DonutAssembler, PacketError,
    PacketFormat, Push, COLUMNS_PER_PACKET,
};
use crate::rig::MAX_RANGE_MM;

/// The caller's buffers of one scan (see the module documentation).
#[derive(Debug)]
pub struct ScanBuffers<'a> {
    /// Ranges, mm, `donuts × columns × beams`.
    pub ranges: &'a mut [u32],
    /// Reflectivities, as many.
    pub reflectivity: &'a mut [u16],
    /// Received-column bits, `donuts × ⌈columns / 32⌉` words.
    pub received: &'a mut [u32],
}

impl ScanBuffers<'_> {
    /// The lengths `(ranges and reflectivities, received words)` a scan of
    /// `donuts` donuts of `columns` columns in `format`'s packets needs.
    pub fn sizes(donuts: u32, columns: u32, format: &PacketFormat) -> (usize, usize) {
        let (n, words) = AssemblerBuffers::sizes(columns, format);
        (donuts as usize * n, donuts as usize * words)
    }
}

/// What a scan's donut assemblers keep between calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScanState {
    donuts: [AssemblerState; MAX_DONUTS],
    packets_other_frame: u32,
}

impl Default for ScanState {
    /// A new scan's state.
    fn default() -> Self {
        ScanState {
            donuts: [AssemblerState::default(); MAX_DONUTS],
            packets_other_frame: 0,
        }
    }
}

/// A scan's counts over every donut since the last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScanTotals {
    /// Packets taken.
    pub packets_taken: u32,
    /// Packets rejected (wrong length, bad CRC).
    pub packets_rejected: u32,
    /// Packets of another frame than the donut's, handed back.
    pub packets_other_frame: u32,
    /// Columns placed.
    pub columns_placed: u32,
    /// Columns of taken packets that were not placed (bad status or
    /// measurement id, duplicates, outside the window, another frame).
    pub columns_dropped: u32,
}

/// Why a packet or a donut's ranges were not taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ScanPushError {
    /// The donut is not one of the scan's.
    NoSuchDonut {
        /// The donut given.
        donut: u32,
        /// Donuts in the scan.
        donuts: u32,
    },
    /// The packet is not one of the format's (counted in
    /// [`ScanTotals::packets_rejected`]).
    Rejected(PacketError),
    /// The packet belongs to another frame than the one the donut is
    /// being assembled from: not taken (counted in
    /// [`ScanTotals::packets_other_frame`]); reset the scan to take it.
    OtherFrame {
        /// The donut.
        donut: u32,
        /// The frame being assembled.
        assembling: u16,
        /// The packet's frame.
        packet: u16,
    },
    /// A donut's ranges are not `columns × beams` values.
    WrongCount {
        /// Values given.
        got: usize,
        /// Values a donut has.
        expected: usize,
    },
    /// A range exceeds the 20-bit range field.
    RangeTooLarge {
        /// Its index in the donut.
        index: usize,
        /// The value.
        range: u32,
    },
}

impl fmt::Display for ScanPushError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ScanPushError::NoSuchDonut { donut, donuts } => {
                write!(f, "donut {donut} is not below the scan's {donuts} donuts")
            }
            ScanPushError::Rejected(e) => write!(f, "packet rejected: {e}"),
            ScanPushError::OtherFrame {
                donut,
                assembling,
                packet,
            } => write!(
                f,
                "donut {donut}: a packet of frame_id {packet} while frame_id {assembling} is \
                 being assembled"
            ),
            ScanPushError::WrongCount { got, expected } => write!(
                f,
                "{got} ranges, but a donut has columns × beams = {expected}"
            ),
            ScanPushError::RangeTooLarge { index, range } => write!(
                f,
                "range {index}: {range} exceeds {MAX_RANGE_MM} (the 20-bit range field)"
            ),
        }
    }
}

/// One scan's frame over caller buffers (see the module documentation).
#[derive(Debug)]
pub struct ScanAssembler<'a> {
    buffers: ScanBuffers<'a>,
    state: &'a mut ScanState,
    donuts: u32,
    columns: u32,
    format: PacketFormat,
    /// Points per donut and received words per donut.
    ppd: usize,
    words: usize,
}

impl<'a> ScanAssembler<'a> {
    /// A scan of `donuts` donuts of `columns` columns in `format`'s packets
    /// over `buffers` (of [`ScanBuffers::sizes`]) and `state` (default for a
    /// new scan, or the one a previous assembler over the same buffers
    /// left). Nothing is cleared: a new scan's buffers start zeroed, or use
    /// [`ScanAssembler::reset`].
    pub fn new(
        buffers: ScanBuffers<'a>,
        state: &'a mut ScanState,
        donuts: u32,
        columns: u32,
        format: &PacketFormat,
    ) -> Result<Self, AssemblerError> {
        let (n, words) = ScanBuffers::sizes(donuts, columns, format);
        if donuts == 0
            || donuts as usize > MAX_DONUTS
            || columns == 0
            || buffers.ranges.len() != n
            || buffers.reflectivity.len() != n
            || buffers.received.len() != words
        {
            return Err(AssemblerError::BufferLength);
        }
        let (ppd, words) = AssemblerBuffers::sizes(columns, format);
        Ok(ScanAssembler {
            buffers,
            state,
            donuts,
            columns,
            format: *format,
            ppd,
            words,
        })
    }

    fn check_donut(&self, donut: u32) -> Result<usize, ScanPushError> {
        if donut < self.donuts {
            Ok(donut as usize)
        } else {
            Err(ScanPushError::NoSuchDonut {
                donut,
                donuts: self.donuts,
            })
        }
    }

    /// Places `packet`'s columns in donut `donut`'s slice. A packet of
    /// another frame than the donut's is handed back, not taken.
    pub fn push(&mut self, donut: u32, packet: &[u8]) -> Result<(), ScanPushError> {
        let d = self.check_donut(donut)?;
        let (ppd, words) = (self.ppd, self.words);
        let buffers = AssemblerBuffers {
            ranges: &mut self.buffers.ranges[d * ppd..(d + 1) * ppd],
            reflectivity: &mut self.buffers.reflectivity[d * ppd..(d + 1) * ppd],
            received: &mut self.buffers.received[d * words..(d + 1) * words],
        };
        // The slices have the sizes `new` checked: resuming cannot fail.
        let Ok(mut a) =
            DonutAssembler::resume(buffers, self.columns, &self.format, self.state.donuts[d])
        else {
            return Err(ScanPushError::NoSuchDonut {
                donut,
                donuts: self.donuts,
            });
        };
        let result = match a.push(packet) {
            Push::Taken => Ok(()),
            Push::Rejected(e) => Err(ScanPushError::Rejected(e)),
            Push::NewFrame { finished, next } => {
                self.state.packets_other_frame = self.state.packets_other_frame.saturating_add(1);
                Err(ScanPushError::OtherFrame {
                    donut,
                    assembling: finished,
                    packet: next,
                })
            }
        };
        self.state.donuts[d] = a.state();
        result
    }

    /// Sets donut `donut`'s ranges from `count` values `range(0..count)`
    /// gives (read twice: every value is checked before any is written, so
    /// a failure leaves the scan unchanged), and marks every column of it
    /// received.
    pub fn set_ranges_with(
        &mut self,
        donut: u32,
        count: usize,
        range: impl Fn(usize) -> u32,
    ) -> Result<(), ScanPushError> {
        let d = self.check_donut(donut)?;
        if count != self.ppd {
            return Err(ScanPushError::WrongCount {
                got: count,
                expected: self.ppd,
            });
        }
        if let Some((index, range)) = (0..count)
            .map(|i| (i, range(i)))
            .find(|&(_, r)| r > MAX_RANGE_MM)
        {
            return Err(ScanPushError::RangeTooLarge { index, range });
        }
        let (ppd, words) = (self.ppd, self.words);
        for (i, r) in self.buffers.ranges[d * ppd..(d + 1) * ppd]
            .iter_mut()
            .enumerate()
        {
            *r = range(i);
        }
        self.buffers.received[d * words..(d + 1) * words].fill(u32::MAX);
        Ok(())
    }

    /// [`ScanAssembler::set_ranges_with`] from a slice.
    pub fn set_ranges(&mut self, donut: u32, ranges: &[u32]) -> Result<(), ScanPushError> {
        self.set_ranges_with(donut, ranges.len(), |i| ranges[i])
    }

    /// Clears the scan for the next one: zero ranges, reflectivities and
    /// received bits, fresh assembler states and counts.
    pub fn reset(&mut self) {
        self.buffers.ranges.fill(0);
        self.buffers.reflectivity.fill(0);
        self.buffers.received.fill(0);
        *self.state = ScanState::default();
    }

    /// The scan's ranges, `donuts × columns × beams` (what a plan of the
    /// rig meshes).
    pub fn ranges(&self) -> &[u32] {
        self.buffers.ranges
    }

    /// The scan's reflectivities, in the ranges' order.
    pub fn reflectivity(&self) -> &[u16] {
        self.buffers.reflectivity
    }

    /// Donut `donut`'s assembler counts.
    pub fn donut_stats(&self, donut: u32) -> Option<AssemblerStats> {
        let d = self.check_donut(donut).ok()?;
        Some(self.state.donuts[d].stats())
    }

    /// Whether donut `donut` has every column (by its packets or its
    /// ranges).
    pub fn is_donut_complete(&self, donut: u32) -> bool {
        let Ok(d) = self.check_donut(donut) else {
            return false;
        };
        let words = &self.buffers.received[d * self.words..(d + 1) * self.words];
        all_columns_received(words, self.columns)
    }

    /// The counts over every donut since the last reset.
    pub fn totals(&self) -> ScanTotals {
        self.state.totals(self.donuts)
    }
}

impl ScanState {
    /// The counts over the first `donuts` donuts since the last reset.
    pub fn totals(&self, donuts: u32) -> ScanTotals {
        let mut t = ScanTotals {
            packets_other_frame: self.packets_other_frame,
            ..ScanTotals::default()
        };
        for s in &self.donuts[..(donuts as usize).min(MAX_DONUTS)] {
            let a = s.stats();
            let taken = a.packets.saturating_sub(a.packets_rejected);
            let columns = taken.saturating_mul(COLUMNS_PER_PACKET as u32);
            t.packets_rejected = t.packets_rejected.saturating_add(a.packets_rejected);
            t.packets_taken = t.packets_taken.saturating_add(taken);
            t.columns_placed = t.columns_placed.saturating_add(a.columns_placed);
            t.columns_dropped = t
                .columns_dropped
                .saturating_add(columns.saturating_sub(a.columns_placed));
        }
        t
    }
}

/// Whether `words` (one donut's received-column bits) mark every one of
/// `columns` columns received.
pub fn all_columns_received(words: &[u32], columns: u32) -> bool {
    let (full, rest) = ((columns / 32) as usize, columns % 32);
    let mask = if rest == 0 { 0 } else { (1u32 << rest) - 1 };
    words.len() >= full + usize::from(rest != 0)
        && words[..full].iter().all(|&w| w == u32::MAX)
        && (rest == 0 || words[full] & mask == mask)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packet::Profile;

    const BEAMS: usize = 16;
    const COLUMNS: u32 = 512;
    const DONUTS: u32 = 3;
    const PPD: usize = COLUMNS as usize * BEAMS;
    const SIZE: usize = Profile::Legacy
        .layout()
        .packet_bytes(BEAMS, COLUMNS_PER_PACKET);

    /// Packet `n` of frame `frame` of donut `donut`: range 1000·donut +
    /// column + 1 in every beam, every column valid.
    fn packet(format: &PacketFormat, donut: u32, frame: u16, n: usize) -> [u8; SIZE] {
        let mut b = [0u8; SIZE];
        for c in 0..COLUMNS_PER_PACKET {
            let at = format.column_offset(c);
            let m = (n * COLUMNS_PER_PACKET + c) as u16;
            b[at + 8..at + 10].copy_from_slice(&m.to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&frame.to_le_bytes());
            for p in 0..BEAMS {
                let px = at + format.pixel_offset(p);
                let r = 1000 * donut + u32::from(m) + 1;
                b[px..px + 4].copy_from_slice(&r.to_le_bytes());
            }
            let st = at + format.column_footer_offset();
            b[st..st + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        }
        b
    }

    #[test]
    fn packets_land_in_their_donuts_slice_and_errors_are_typed() {
        let format = PacketFormat::packed(Profile::Legacy, BEAMS).unwrap();
        assert_eq!(
            ScanBuffers::sizes(DONUTS, COLUMNS, &format),
            (3 * PPD, 3 * 16)
        );
        let mut ranges = [0u32; 3 * PPD];
        let mut reflectivity = [0u16; 3 * PPD];
        let mut received = [0u32; 3 * 16];
        let mut state = ScanState::default();
        let buffers = ScanBuffers {
            ranges: &mut ranges,
            reflectivity: &mut reflectivity,
            received: &mut received,
        };
        let mut scan = ScanAssembler::new(buffers, &mut state, DONUTS, COLUMNS, &format).unwrap();
        // Donuts 0 and 2 by packets (frames 7 and 9), donut 1 by ranges.
        for (donut, frame) in [(0u32, 7u16), (2, 9)] {
            for n in 0..COLUMNS as usize / COLUMNS_PER_PACKET {
                scan.push(donut, &packet(&format, donut, frame, n)).unwrap();
            }
            assert!(scan.is_donut_complete(donut));
        }
        assert!(!scan.is_donut_complete(1));
        let mut own = [0u32; PPD];
        for (i, r) in own.iter_mut().enumerate() {
            *r = 5000 + i as u32;
        }
        scan.set_ranges(1, &own).unwrap();
        assert!(scan.is_donut_complete(1));
        for d in 0..3usize {
            for (i, &r) in scan.ranges()[d * PPD..(d + 1) * PPD].iter().enumerate() {
                let expected = match d {
                    1 => 5000 + i as u32,
                    _ => 1000 * d as u32 + (i / BEAMS) as u32 + 1,
                };
                assert_eq!(r, expected, "donut {d} point {i}");
            }
        }
        let t = scan.totals();
        assert_eq!(
            (t.packets_taken, t.columns_placed, t.columns_dropped),
            (64, 1024, 0)
        );
        // A packet of another frame is handed back and counted.
        assert_eq!(
            scan.push(0, &packet(&format, 0, 8, 0)),
            Err(ScanPushError::OtherFrame {
                donut: 0,
                assembling: 7,
                packet: 8
            })
        );
        assert_eq!(scan.totals().packets_other_frame, 1);
        assert!(matches!(
            scan.push(0, &[0u8; 10]),
            Err(ScanPushError::Rejected(_))
        ));
        assert_eq!(scan.totals().packets_rejected, 1);
        assert_eq!(
            scan.push(3, &packet(&format, 0, 7, 0)),
            Err(ScanPushError::NoSuchDonut {
                donut: 3,
                donuts: 3
            })
        );
        // Bad ranges change nothing.
        let before = scan.ranges()[PPD];
        own[17] = MAX_RANGE_MM + 1;
        assert_eq!(
            scan.set_ranges(1, &own),
            Err(ScanPushError::RangeTooLarge {
                index: 17,
                range: MAX_RANGE_MM + 1
            })
        );
        assert_eq!(
            scan.set_ranges(1, &own[1..]),
            Err(ScanPushError::WrongCount {
                got: PPD - 1,
                expected: PPD
            })
        );
        assert_eq!(scan.ranges()[PPD], before);
        // Reset: empty, and frame 8 is taken now.
        scan.reset();
        assert!(scan.ranges().iter().all(|&r| r == 0));
        assert_eq!(scan.totals(), ScanTotals::default());
        scan.push(0, &packet(&format, 0, 8, 0)).unwrap();
        assert_eq!(scan.donut_stats(0).unwrap().columns_placed, 16);
    }

    #[test]
    fn buffers_of_another_size_are_refused() {
        let format = PacketFormat::packed(Profile::Legacy, BEAMS).unwrap();
        let mut ranges = [0u32; 3 * PPD];
        let mut reflectivity = [0u16; 3 * PPD];
        let mut received = [0u32; 3 * 16];
        let mut state = ScanState::default();
        for (donuts, columns) in [(2, COLUMNS), (3, 1024), (0, COLUMNS), (65, COLUMNS)] {
            let buffers = ScanBuffers {
                ranges: &mut ranges,
                reflectivity: &mut reflectivity,
                received: &mut received,
            };
            assert_eq!(
                ScanAssembler::new(buffers, &mut state, donuts, columns, &format).err(),
                Some(AssemblerError::BufferLength),
                "{donuts} × {columns}"
            );
        }
    }
}
