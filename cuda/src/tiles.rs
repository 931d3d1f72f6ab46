//! The tile tables of the single-pass scans: which items each block
//! compacts. Pure host logic, tested without a GPU.

use crate::kernel_args::{OramgTile, ORAMG_BLOCK};

/// The tiles of one scan chain, and where each segment's tiles start.
pub struct Tiles {
    /// The tiles, in chain order.
    pub tiles: Vec<OramgTile>,
    /// First tile of each segment, plus the total at the end.
    pub first: Vec<u32>,
}

impl Tiles {
    /// Tiles of at most ORAMG_BLOCK items over consecutive segments given
    /// by their item ranges; an empty segment still gets one (empty) tile
    /// so that its running total is written.
    pub fn new(segments: impl Iterator<Item = (u32, u32)>, first_segment: u32) -> Self {
        let mut tiles = Vec::new();
        let mut first = Vec::new();
        for (s, (begin, end)) in segments.enumerate() {
            first.push(tiles.len() as u32);
            let mut b = begin;
            loop {
                let e = end.min(b.saturating_add(ORAMG_BLOCK));
                tiles.push(OramgTile {
                    begin: b,
                    end: e,
                    segment: first_segment + s as u32,
                    last: u32::from(e == end),
                });
                if e == end {
                    break;
                }
                b = e;
            }
        }
        first.push(tiles.len() as u32);
        Tiles { tiles, first }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_every_segment_without_straddling() {
        let b = ORAMG_BLOCK;
        let segments = [
            (0, 2 * b + 5),
            (2 * b + 5, 2 * b + 5),
            (2 * b + 5, 3 * b + 5),
        ];
        let t = Tiles::new(segments.iter().copied(), 7);
        assert_eq!(t.first, vec![0, 3, 4, 5]);
        for (s, &(begin, end)) in segments.iter().enumerate() {
            let tiles = &t.tiles[t.first[s] as usize..t.first[s + 1] as usize];
            assert_eq!(tiles[0].begin, begin);
            assert_eq!(tiles.last().unwrap().end, end);
            for (i, tile) in tiles.iter().enumerate() {
                assert!(tile.end - tile.begin <= b);
                assert_eq!(tile.segment, 7 + s as u32);
                assert_eq!(tile.last, u32::from(i + 1 == tiles.len()));
                if i > 0 {
                    assert_eq!(tile.begin, tiles[i - 1].end);
                }
            }
        }
        // The empty segment still has its one (empty) tile.
        assert_eq!(t.tiles[3].begin, t.tiles[3].end);
    }
}
