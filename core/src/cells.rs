//! Coarse cells: the two candidate-triangle bits of every grid cell, the
//! cell topology of the destaggered grid (corners, winding), byte-lane
//! reads of eight cells at a time, and the walks over coarse boundary
//! edges that the plan's size counts and the fine mesh share.
//!
//! Cell `(donut, u, b)` of the destaggered grid has corners
//! `v0 = (u, b)`, `v1 = (u+1, b)`, `v2 = (u+1, b+1)`, `v3 = (u, b+1)`
//! (columns wrap) and two candidate triangles `(v0, v1, v2)` and
//! `(v0, v2, v3)`.

use heapless::Vec;

use crate::error::SeamError;
use crate::index::{GridShape, PointId};
use crate::limits::MAX_BEAMS;

/// Cell bit: the lower candidate triangle `(v0, v1, v2)` is in the plan.
pub const CELL_LOWER: u8 = 1;
/// Cell bit: the upper candidate triangle `(v0, v2, v3)` is in the plan.
pub const CELL_UPPER: u8 = 2;

/// The cell topology of a plan: grid shape, per-beam destaggering and
/// winding. Cell ids are the point ids of their destaggered `(donut, u, b)`.
#[derive(Clone, Debug, PartialEq)]
pub struct CellGrid {
    shape: GridShape,
    /// Per beam: `(-shift) & mask`, so that raw column = `(u + unshift) & mask`.
    unshift: Vec<u32, MAX_BEAMS>,
    flip_winding: bool,
}

impl CellGrid {
    /// The topology of `shape` with per-beam destaggering shifts
    /// `column_shift` (one per beam, as in [`crate::rig::Rig::column_shift`])
    /// and the given winding.
    pub(crate) fn new(shape: GridShape, column_shift: &[i32], flip_winding: bool) -> Self {
        let mut unshift = Vec::new();
        for &shift in column_shift {
            // Cannot overflow: a valid rig has one shift per beam.
            let _ = unshift.push(shape.wrap_column((shift as u32).wrapping_neg()));
        }
        CellGrid {
            shape,
            unshift,
            flip_winding,
        }
    }
    pub(crate) fn set_flip_winding(&mut self, flip: bool) {
        self.flip_winding = flip;
    }
    /// Grid shape of the rig.
    pub fn shape(&self) -> GridShape {
        self.shape
    }
    /// Whether the grid's natural order is clockwise from outside, so the
    /// cell triangles are emitted with their last two corners swapped.
    pub fn flip_winding(&self) -> bool {
        self.flip_winding
    }
    /// Per beam: the column offset that maps a destaggered column to its raw
    /// column, `(-shift) & (columns - 1)`.
    pub fn column_unshift(&self) -> &[u32] {
        &self.unshift
    }
    /// Raw column of destaggered column `u` of `beam` (integer ops only).
    #[inline]
    pub fn raw_column(&self, u: u32, beam: u32) -> u32 {
        self.shape
            .wrap_column(u.wrapping_add(self.unshift[beam as usize]))
    }
    /// Corner point ids `[v0, v1, v2, v3]` of cell `cell` (its id is the
    /// point id of its destaggered `(donut, u, b)`, `b < beams - 1`).
    #[inline]
    pub fn cell_corners(&self, cell: u32) -> [PointId; 4] {
        let s = self.shape;
        let d = s.donut_of(cell);
        let u = s.column_of(cell);
        let b = s.beam_of(cell);
        let u1 = u.wrapping_add(1);
        [
            s.point_id(d, self.raw_column(u, b), b),
            s.point_id(d, self.raw_column(u1, b), b),
            s.point_id(d, self.raw_column(u1, b + 1), b + 1),
            s.point_id(d, self.raw_column(u, b + 1), b + 1),
        ]
    }
    /// The lower (`upper == false`) or upper candidate triangle of a cell,
    /// wound counter-clockwise seen from outside.
    pub fn cell_triangle(&self, cell: u32, upper: bool) -> [PointId; 3] {
        let [v0, v1, v2, v3] = self.cell_corners(cell);
        match (upper, self.flip_winding) {
            (false, false) => [v0, v1, v2],
            (false, true) => [v0, v2, v1],
            (true, false) => [v0, v2, v3],
            (true, true) => [v0, v3, v2],
        }
    }
}

/// Calls `f(a, b)` for every directed coarse boundary edge `a → b` (coarse
/// triangle on its left seen from outside, gap on its right).
pub fn for_each_boundary_edge(
    h: &CellGrid,
    cells: &[u8],
    mut f: impl FnMut(PointId, PointId) -> Result<(), SeamError>,
) -> Result<(), SeamError> {
    let s = h.shape();
    let beams = s.beams() as usize;
    let flip = h.flip_winding();
    let mut emit = |x: PointId, y: PointId| if flip { f(y, x) } else { f(x, y) };
    // Eight cells at a time, one byte lane each, flag the cells with an
    // edge that has no partner triangle; only those cells are looked at.
    for_each_column(h, cells, |d, u, c| {
        let (left_col, here_col, right_col) = (c.left, c.here, c.right);
        for k in 0..c.words {
            let w = c.here(k);
            if w == 0 {
                continue;
            }
            let [a, b, t, l, diagonal] = c.open_edges(k, w);
            let mut open = a | b | t | l | diagonal;
            while open != 0 {
                let at = 8 * k + (open.trailing_zeros() / 8) as usize;
                open &= open - 1;
                let here = here_col[at];
                let (lower, upper) = (here & CELL_LOWER != 0, here & CELL_UPPER != 0);
                let bottom = lower && (at == 0 || here_col[at - 1] & CELL_UPPER == 0);
                let right = lower && right_col[at] & CELL_UPPER == 0;
                let top = upper && (at + 2 >= beams || here_col[at + 1] & CELL_LOWER == 0);
                let left = upper && left_col[at] & CELL_LOWER == 0;
                let diagonal = lower != upper;
                let [v0, v1, v2, v3] = h.cell_corners(s.point_id(d, u, at as u32));
                if bottom {
                    emit(v0, v1)?;
                }
                if right {
                    emit(v1, v2)?;
                }
                if lower && diagonal {
                    emit(v2, v0)?;
                }
                if upper && diagonal {
                    emit(v0, v2)?;
                }
                if top {
                    emit(v2, v3)?;
                }
                if left {
                    emit(v3, v0)?;
                }
            }
        }
        Ok(())
    })
}

/// A column of cells (indexed like point ids: `beams` cells per column)
/// and its two neighbours, read eight cells at a time as byte lanes.
pub(crate) struct CellColumns<'a> {
    pub(crate) left: &'a [u8],
    pub(crate) here: &'a [u8],
    pub(crate) right: &'a [u8],
    /// Words of eight cells per column.
    pub(crate) words: usize,
}

impl CellColumns<'_> {
    /// Word `k` of this column, the last beam row (which holds no cell)
    /// masked off; 0 past the end.
    #[inline(always)]
    fn here(&self, k: usize) -> u64 {
        if k >= self.words {
            return 0;
        }
        let w = lanes(self.here, k);
        if k + 1 == self.words {
            w & (u64::MAX >> 8)
        } else {
            w
        }
    }

    /// Per lane of word `k` (bit 0; `w` is `self.here(k)`), the cells with
    /// a bottom, right, top, left or diagonal edge that has no partner
    /// triangle.
    #[inline(always)]
    fn open_edges(&self, k: usize, w: u64) -> [u64; 5] {
        let prev = if k == 0 { 0 } else { self.here(k - 1) };
        let (lower, upper) = (w & ONES, (w >> 1) & ONES);
        let upper_below = ((upper << 8) | ((prev >> 1) & ONES) >> 56) & ONES;
        let lower_above = ((lower >> 8) | ((self.here(k + 1) & ONES) << 56)) & ONES;
        let upper_right = (lanes(self.right, k) >> 1) & ONES;
        let lower_left = lanes(self.left, k) & ONES;
        [
            lower & !upper_below,
            lower & !upper_right,
            upper & !lower_above,
            upper & !lower_left,
            lower ^ upper,
        ]
    }
}

/// Calls `f(donut, column, cells)` for every cell column of the plan.
#[inline(always)]
pub(crate) fn for_each_column(
    h: &CellGrid,
    cells: &[u8],
    mut f: impl FnMut(u32, u32, CellColumns<'_>) -> Result<(), SeamError>,
) -> Result<(), SeamError> {
    let s = h.shape();
    let beams = s.beams() as usize;
    if cells.len() < s.points() as usize {
        return Err(SeamError::ScratchTooSmall);
    }
    let column = |d: u32, u: u32| {
        let at = s.point_id(d, u, 0) as usize;
        &cells[at..at + beams]
    };
    for d in 0..s.donuts() {
        for u in 0..s.columns() {
            f(
                d,
                u,
                CellColumns {
                    left: column(d, u.wrapping_sub(1)),
                    here: column(d, u),
                    right: column(d, u.wrapping_add(1)),
                    words: beams / 8,
                },
            )?;
        }
    }
    Ok(())
}

/// Byte lane `j` of this word holds bit 0 of some per-cell flag.
pub(crate) const ONES: u64 = 0x0101_0101_0101_0101;

/// Cells `8k .. 8k + 8` of a column as little-endian byte lanes.
pub(crate) fn lanes(column: &[u8], k: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&column[8 * k..8 * k + 8]);
    u64::from_le_bytes(b)
}

/// The lanes of the cells one beam lower: word `w` shifted up a lane, with
/// the top lane of the word before (`prev`; 0 below beam 0).
#[inline(always)]
pub(crate) fn below(w: u64, prev: u64) -> u64 {
    (w << 8) | (prev >> 56)
}

/// Per byte lane: 1 where the byte is nonzero.
pub(crate) fn nonzero(w: u64) -> u64 {
    let mut t = w | (w >> 4);
    t |= t >> 2;
    t |= t >> 1;
    t & ONES
}

/// Whether point `id` is a corner of some coarse candidate: it is `v0` of
/// cell `(u, b)`, `v1` of `(u−1, b)` (lower), `v2` of `(u−1, b−1)` and `v3`
/// of `(u, b−1)` (upper), `u` its destaggered column.
pub fn is_referenced(h: &CellGrid, cells: &[u8], id: PointId) -> bool {
    let s = h.shape();
    let (d, c, b) = (s.donut_of(id), s.column_of(id), s.beam_of(id));
    let u = c.wrapping_sub(h.column_unshift()[b as usize]);
    let at = |u: u32, b: u32| cells[s.point_id(d, u, b) as usize];
    let prev_u = u.wrapping_sub(1);
    at(u, b) != 0
        || at(prev_u, b) & CELL_LOWER != 0
        || (b > 0 && (at(prev_u, b - 1) != 0 || at(u, b - 1) & CELL_UPPER != 0))
}

/// Counts the gap points and boundary edges of a plan whose coarse
/// candidates are built (`points_kept` of them survived overlap removal).
///
/// Counted without marking: a kept point is *not* a gap point exactly when
/// all six grid triangles around it are candidates (then every edge at it
/// has both its triangles; otherwise, going round it, some present triangle
/// meets a missing one or the band's edge row across a boundary edge — or
/// none is present and it is a lone point). Removed points have no
/// triangle, so gap points = kept points − points with a full fan. The
/// boundary edges are counted with the flags of [`for_each_boundary_edge`].
pub(crate) fn count_gap_points(
    h: &CellGrid,
    points_kept: u32,
    cells: &[u8],
) -> Result<(u32, u32), SeamError> {
    let full = |w: u64| w & (w >> 1) & ONES;
    let (mut edges, mut full_fans) = (0u32, 0u32);
    for_each_column(h, cells, |_, _, c| {
        let mut left_prev = 0u64;
        for k in 0..c.words {
            let (w, lw) = (c.here(k), lanes(c.left, k));
            let prev = if k == 0 { 0 } else { c.here(k - 1) };
            let left_below = below(lw, left_prev);
            left_prev = lw;
            // Point (u, b): cells (u, b) and (u − 1, b − 1) full, the
            // lower of (u − 1, b) and the upper of (u, b − 1); never on
            // the band's edge rows (lane 0 of word 0 sees no cell below,
            // the last row no full cell).
            let here_below = below(w, prev);
            full_fans += (full(w) & (lw & ONES) & full(left_below) & ((here_below >> 1) & ONES))
                .count_ones();
            if w != 0 {
                edges += c
                    .open_edges(k, w)
                    .iter()
                    .map(|m| m.count_ones())
                    .sum::<u32>();
            }
        }
        Ok(())
    })?;
    let gap = points_kept
        .checked_sub(full_fans)
        .ok_or(SeamError::Internal)?;
    Ok((gap, edges))
}
