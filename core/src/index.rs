//! Index math: a point id packs (donut, column, beam) as
//! `donut << (column_bits + beam_bits) | column << beam_bits | beam`.
//!
//! Beams and columns are powers of two, so every split is a shift and a mask
//! and a column wraps with `& (columns - 1)`: the same integer operations on
//! every backend, and none of the cost of `%` on small GPUs.

use crate::error::RigError;
pub use crate::limits::MAX_POINTS;
use crate::limits::{MAX_BEAMS, MAX_COLUMNS, MAX_DONUTS, MIN_BEAMS, MIN_COLUMNS, MIN_DONUTS};

/// A packed point id: `(donut, column, beam)` in one `u32`.
pub type PointId = u32;

/// The shape of the point grid of a rig: beams × columns per donut, donuts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridShape {
    beam_bits: u32,
    column_bits: u32,
    donuts: u32,
}

impl GridShape {
    /// A grid of `beams` × `columns` points per donut and `donuts` donuts.
    ///
    /// Beams must be a power of two in [`MIN_BEAMS`]..=[`MAX_BEAMS`],
    /// columns a power of two in [`MIN_COLUMNS`]..=[`MAX_COLUMNS`], donuts
    /// in [`MIN_DONUTS`]..=[`MAX_DONUTS`].
    pub const fn new(beams: u32, columns: u32, donuts: u32) -> Result<Self, RigError> {
        if !beams.is_power_of_two() {
            return Err(RigError::BeamsNotPowerOfTwo { beams });
        }
        if beams < MIN_BEAMS as u32 || beams > MAX_BEAMS as u32 {
            return Err(RigError::BeamsOutOfRange { beams });
        }
        if !columns.is_power_of_two() {
            return Err(RigError::ColumnsNotPowerOfTwo { columns });
        }
        if columns < MIN_COLUMNS || columns > MAX_COLUMNS {
            return Err(RigError::ColumnsOutOfRange { columns });
        }
        if donuts < MIN_DONUTS as u32 || donuts > MAX_DONUTS as u32 {
            return Err(RigError::DonutsOutOfRange {
                donuts: donuts as usize,
            });
        }
        Ok(Self {
            beam_bits: beams.trailing_zeros(),
            column_bits: columns.trailing_zeros(),
            donuts,
        })
    }

    /// Beams per column.
    pub const fn beams(&self) -> u32 {
        1 << self.beam_bits
    }
    /// Columns per donut.
    pub const fn columns(&self) -> u32 {
        1 << self.column_bits
    }
    /// Number of donuts.
    pub const fn donuts(&self) -> u32 {
        self.donuts
    }
    /// log2 of the beam count (the shift of the column field).
    pub const fn beam_bits(&self) -> u32 {
        self.beam_bits
    }
    /// log2 of the column count.
    pub const fn column_bits(&self) -> u32 {
        self.column_bits
    }
    /// Mask that wraps a column index: `columns - 1`.
    pub const fn column_mask(&self) -> u32 {
        self.columns() - 1
    }
    /// Points in one donut.
    pub const fn points_per_donut(&self) -> u32 {
        1 << (self.beam_bits + self.column_bits)
    }
    /// Points in all donuts.
    pub const fn points(&self) -> u32 {
        self.donuts << (self.beam_bits + self.column_bits)
    }
    /// Wraps any column index (also one that went below zero through
    /// `wrapping_sub`) into `0..columns`.
    pub const fn wrap_column(&self, column: u32) -> u32 {
        column & self.column_mask()
    }
    /// Packs `(donut, column, beam)`; the column is wrapped, the beam and
    /// donut must already be in range.
    pub const fn point_id(&self, donut: u32, column: u32, beam: u32) -> PointId {
        (donut << (self.beam_bits + self.column_bits))
            | (self.wrap_column(column) << self.beam_bits)
            | beam
    }
    /// The donut of a point id.
    pub const fn donut_of(&self, id: PointId) -> u32 {
        id >> (self.beam_bits + self.column_bits)
    }
    /// The column of a point id.
    pub const fn column_of(&self, id: PointId) -> u32 {
        (id >> self.beam_bits) & self.column_mask()
    }
    /// The beam of a point id.
    pub const fn beam_of(&self, id: PointId) -> u32 {
        id & (self.beams() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_shapes() {
        assert_eq!(
            GridShape::new(12, 1024, 6),
            Err(RigError::BeamsNotPowerOfTwo { beams: 12 })
        );
        assert_eq!(
            GridShape::new(4, 1024, 6),
            Err(RigError::BeamsOutOfRange { beams: 4 })
        );
        assert_eq!(
            GridShape::new(256, 1024, 6),
            Err(RigError::BeamsOutOfRange { beams: 256 })
        );
        assert_eq!(
            GridShape::new(16, 1000, 6),
            Err(RigError::ColumnsNotPowerOfTwo { columns: 1000 })
        );
        assert_eq!(
            GridShape::new(16, 128, 6),
            Err(RigError::ColumnsOutOfRange { columns: 128 })
        );
        assert_eq!(
            GridShape::new(16, 16384, 6),
            Err(RigError::ColumnsOutOfRange { columns: 16384 })
        );
        assert_eq!(
            GridShape::new(16, 1024, 0),
            Err(RigError::DonutsOutOfRange { donuts: 0 })
        );
        assert_eq!(
            GridShape::new(16, 1024, 65),
            Err(RigError::DonutsOutOfRange { donuts: 65 })
        );
        assert_eq!(
            GridShape::new(0, 1024, 6),
            Err(RigError::BeamsNotPowerOfTwo { beams: 0 })
        );
    }

    #[test]
    fn packs_fields_with_shifts() {
        let g = GridShape::new(16, 1024, 6).unwrap();
        assert_eq!(g.points_per_donut(), 16 * 1024);
        assert_eq!(g.points(), 6 * 16 * 1024);
        assert_eq!(g.point_id(0, 0, 0), 0);
        assert_eq!(g.point_id(0, 1, 0), 16);
        assert_eq!(g.point_id(1, 0, 0), 16 * 1024);
        assert_eq!(g.point_id(2, 3, 5), 2 * 16384 + 3 * 16 + 5);
    }

    #[test]
    fn columns_wrap_both_ways() {
        let g = GridShape::new(16, 1024, 6).unwrap();
        assert_eq!(g.wrap_column(1024), 0);
        assert_eq!(g.wrap_column(1025), 1);
        assert_eq!(g.wrap_column(0u32.wrapping_sub(1)), 1023);
        assert_eq!(g.point_id(1, 1024, 3), g.point_id(1, 0, 3));
        assert_eq!(
            g.point_id(1, 0u32.wrapping_sub(2), 3),
            g.point_id(1, 1022, 3)
        );
    }

    #[test]
    fn exhaustive_round_trip_on_small_rigs() {
        for (beams, columns, donuts) in [(8, 256, 1), (8, 256, 3), (16, 512, 5), (32, 256, 2)] {
            let g = GridShape::new(beams, columns, donuts).unwrap();
            let mut expected = 0u32;
            for d in 0..donuts {
                for c in 0..columns {
                    for b in 0..beams {
                        let id = g.point_id(d, c, b);
                        // Ids are dense and follow [donut][column][beam] order.
                        assert_eq!(id, expected);
                        expected += 1;
                        assert_eq!(g.donut_of(id), d);
                        assert_eq!(g.column_of(id), c);
                        assert_eq!(g.beam_of(id), b);
                    }
                }
            }
            assert_eq!(expected, g.points());
        }
    }

    #[test]
    fn largest_rig_fits_u32() {
        let g = GridShape::new(128, 8192, 64).unwrap();
        assert_eq!(u64::from(g.points()), MAX_POINTS);
        let last = g.point_id(63, 8191, 127);
        assert_eq!(last, g.points() - 1);
        assert_eq!(g.donut_of(last), 63);
    }
}
