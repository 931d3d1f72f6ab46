//! Plan compilation: everything a frame needs that depends only on the rig.
//!
//! A plan holds, per point id, the world-frame direction (scaled per mm of
//! range) and the beam origin (the rig's lever arm included, see
//! [`crate::rig`]), the keep mask of overlap removal, and the
//! candidate triangles: two bits per grid cell for the coarse mesh and an
//! explicit list of seam triangles, built by [`crate::fine::build_seams`]
//! after this module's [`build_plan`]. Executing a frame is then pure
//! streaming over these tables.
//!
//! All buffers are the caller's; [`PlanSizes::for_rig`] says how long each
//! must be. Building uses `libm` trigonometry in `f64`; the stored tables are
//! `f32`, so every backend reads exactly the same numbers.
//!
//! ## Overlap removal (thesis Algorithm 2, generalised)
//! Donut `k` covers the band of directions `d` whose elevation above its spin
//! plane, `asin(d · a_k)` with `a_k` the donut's spin axis, lies within the
//! beams' elevation span `[e_min, e_max]`. A point of donut `i` is redundant
//! iff its direction lies in the band of any earlier donut `k < i`; donut 0
//! keeps everything. The test uses directions only (no unit-sphere planes),
//! so it holds for any range. `asin` is monotonic, so the plan compares
//! `d · a_k` with `sin e_min` and `sin e_max` instead, each widened by the
//! sagitta `(2π/W)²/8` of the band's edge-row chords (+1e-6): a kept point
//! closer than that to an earlier band's edge would lie under that band's
//! edge triangles, and no stitching could then close the surface.
//!
//! ## Coarse mesh (thesis Algorithm 3)
//! Cell `(donut, u, b)` of the destaggered grid has corners
//! `v0 = (u, b)`, `v1 = (u+1, b)`, `v2 = (u+1, b+1)`, `v3 = (u, b+1)`
//! (columns wrap) and two candidate triangles `(v0, v1, v2)` and
//! `(v0, v2, v3)`, wound counter-clockwise seen from outside. A candidate is
//! kept in the plan only where all three corners are kept points.

use glam::{DMat3, DVec3};
use heapless::Vec;

pub use crate::cells::{CellGrid, CELL_LOWER, CELL_UPPER};
use crate::error::{Buffer, PlanError};
use crate::geometry::{donut_lever_arms, donut_rotations, world_origin, SensorModel};
use crate::index::{GridShape, PointId};
use crate::limits::MAX_DONUTS;
use crate::rig::ValidRig;
/// Marker in a point → vertex table for a point that produced no vertex.
pub const NO_VERTEX: u32 = u32::MAX;

/// Lengths of every buffer a plan for one rig needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlanSizes {
    /// Entries of the per-point tables (directions, origins, keep mask).
    pub points: usize,
    /// Entries of the per-cell candidate table (one per point id; the cells
    /// of the last beam row are always empty).
    pub cells: usize,
}

impl PlanSizes {
    /// Sizes for `rig`.
    pub fn for_rig(rig: &ValidRig) -> Self {
        Self::for_shape(rig.shape())
    }

    /// Sizes for a grid of `shape`.
    pub fn for_shape(shape: GridShape) -> Self {
        let points = shape.points() as usize;
        PlanSizes {
            points,
            cells: points,
        }
    }

    /// Bytes of the per-point and per-cell tables (the seam list is sized
    /// after the coarse stage, by [`crate::fine::SeamSizes`]).
    pub fn bytes(&self) -> usize {
        self.points * (12 + 12 + 1) + self.cells
    }
}

/// The caller's buffers a plan is built into; lengths from [`PlanSizes`].
#[derive(Debug)]
pub struct PlanStorage<'a> {
    /// Per point: world direction divided by 1000, so that
    /// `xyz_m = range_mm · direction + origin`.
    pub direction: &'a mut [[f32; 3]],
    /// Per point: world position of the beam origin, metres.
    pub origin: &'a mut [[f32; 3]],
    /// Per point: 1 if kept, 0 if removed as overlap.
    pub keep: &'a mut [u8],
    /// Per cell: [`CELL_LOWER`] | [`CELL_UPPER`] bits of candidates.
    pub cell_triangles: &'a mut [u8],
}

/// Everything about a built plan that is not a big table.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanHeader {
    cells: CellGrid,
    min_range_mm: u32,
    max_range_mm: u32,
    points_kept: u32,
    coarse_candidates: u32,
    seam_candidates: u32,
    gap_points: u32,
    boundary_edges: u32,
    max_range_ratio_permille: u32,
    seams_dropped_long: u32,
}

impl PlanHeader {
    /// The depth-discontinuity ratio, ‰ (0: off).
    pub fn max_range_ratio_permille(&self) -> u32 {
        self.max_range_ratio_permille
    }
    /// Seam triangles left out of the plan for an edge over the rig's limit.
    pub fn seams_dropped_long(&self) -> u32 {
        self.seams_dropped_long
    }
    pub(crate) fn set_seams_dropped_long(&mut self, n: u32) {
        self.seams_dropped_long = n;
    }
    /// Directed boundary edges of the coarse mesh (they size the fine-mesh
    /// scratch).
    pub fn boundary_edges(&self) -> u32 {
        self.boundary_edges
    }
    /// Points on the seams: coarse boundary corners and kept points that no
    /// coarse triangle uses. They size the fine-mesh buffers.
    pub fn gap_points(&self) -> u32 {
        self.gap_points
    }
    pub(crate) fn set_seam_candidates(&mut self, n: u32) {
        self.seam_candidates = n;
    }
    /// Grid shape of the rig.
    pub fn shape(&self) -> GridShape {
        self.cells.shape()
    }
    /// The cell topology (corners, winding) of the plan.
    pub fn cells(&self) -> &CellGrid {
        &self.cells
    }
    /// Smallest valid range, mm.
    pub fn min_range_mm(&self) -> u32 {
        self.min_range_mm
    }
    /// Largest valid range, mm.
    pub fn max_range_mm(&self) -> u32 {
        self.max_range_mm
    }
    /// Points that survive overlap removal (the most vertices a frame gives).
    pub fn points_kept(&self) -> u32 {
        self.points_kept
    }
    /// Points removed as overlap.
    pub fn points_removed(&self) -> u32 {
        self.shape().points() - self.points_kept
    }
    /// Coarse candidate triangles in the plan.
    pub fn coarse_candidates(&self) -> u32 {
        self.coarse_candidates
    }
    /// Seam candidate triangles in the plan.
    pub fn seam_candidates(&self) -> u32 {
        self.seam_candidates
    }
    /// The most triangles a frame can give.
    pub fn max_triangles(&self) -> u32 {
        self.coarse_candidates + self.seam_candidates
    }
    /// Whether the grid's natural order is clockwise from outside, so the
    /// cell triangles are emitted with their last two corners swapped.
    pub fn flip_winding(&self) -> bool {
        self.cells.flip_winding()
    }
    /// Per beam: the column offset that maps a destaggered column to its raw
    /// column, `(-shift) & (columns - 1)`.
    pub fn column_unshift(&self) -> &[u32] {
        self.cells.column_unshift()
    }
    /// Raw column of destaggered column `u` of `beam` (integer ops only).
    #[inline]
    pub fn raw_column(&self, u: u32, beam: u32) -> u32 {
        self.cells.raw_column(u, beam)
    }
    /// Corner point ids `[v0, v1, v2, v3]` of cell `cell` (see
    /// [`CellGrid::cell_corners`]).
    #[inline]
    pub fn cell_corners(&self, cell: u32) -> [PointId; 4] {
        self.cells.cell_corners(cell)
    }
    /// The lower (`upper == false`) or upper candidate triangle of a cell,
    /// wound counter-clockwise seen from outside.
    pub fn cell_triangle(&self, cell: u32, upper: bool) -> [PointId; 3] {
        self.cells.cell_triangle(cell, upper)
    }
}

/// A built plan: its header and read-only views of its tables.
#[derive(Clone, Copy, Debug)]
pub struct PlanRef<'a> {
    /// Header of the plan.
    pub header: &'a PlanHeader,
    /// Per-point direction per mm.
    pub direction: &'a [[f32; 3]],
    /// Per-point beam origin, metres.
    pub origin: &'a [[f32; 3]],
    /// Per-point keep mask.
    pub keep: &'a [u8],
    /// Per-cell candidate bits.
    pub cell_triangles: &'a [u8],
    /// Seam candidates (exactly `header.seam_candidates()` entries).
    pub seam_triangles: &'a [[PointId; 3]],
}

impl<'a> PlanRef<'a> {
    /// Views tables built by [`build_plan`] for `header`, checking lengths.
    pub fn new(
        header: &'a PlanHeader,
        direction: &'a [[f32; 3]],
        origin: &'a [[f32; 3]],
        keep: &'a [u8],
        cell_triangles: &'a [u8],
        seam_triangles: &'a [[PointId; 3]],
    ) -> Result<Self, PlanError> {
        let sizes = PlanSizes::for_shape(header.shape());
        check_len(Buffer::Directions, sizes.points, direction.len())?;
        check_len(Buffer::Origins, sizes.points, origin.len())?;
        check_len(Buffer::KeepMask, sizes.points, keep.len())?;
        check_len(Buffer::CellTriangles, sizes.cells, cell_triangles.len())?;
        check_len(
            Buffer::SeamTriangles,
            header.seam_candidates as usize,
            seam_triangles.len(),
        )?;
        Ok(PlanRef {
            header,
            direction,
            origin,
            keep,
            cell_triangles,
            seam_triangles,
        })
    }
}

fn check_len(buffer: Buffer, needed: usize, got: usize) -> Result<(), PlanError> {
    if needed == got {
        Ok(())
    } else {
        Err(PlanError::BufferLength {
            buffer,
            needed,
            got,
        })
    }
}

fn to_f32(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Builds the plan of `rig` into `storage`.
pub fn build_plan(rig: &ValidRig, storage: PlanStorage<'_>) -> Result<PlanHeader, PlanError> {
    let shape = rig.shape();
    let sizes = PlanSizes::for_shape(shape);
    check_len(Buffer::Directions, sizes.points, storage.direction.len())?;
    check_len(Buffer::Origins, sizes.points, storage.origin.len())?;
    check_len(Buffer::KeepMask, sizes.points, storage.keep.len())?;
    check_len(
        Buffer::CellTriangles,
        sizes.cells,
        storage.cell_triangles.len(),
    )?;

    let model = SensorModel::new(rig);
    let rotations = donut_rotations(rig);
    let mut axes: Vec<DVec3, MAX_DONUTS> = Vec::new();
    for r in &rotations {
        // The sensor spins about its own z axis.
        let _ = axes.push(*r * DVec3::Z);
    }
    let (e_min, e_max) = rig.elevation_span_deg();
    // The band is widened by the sagitta of its edge rows: a coarse triangle
    // along an edge row is a chord that bulges up to (2π/W)²/8 beyond the
    // row's circle, so no kept point of a later donut may sit closer than
    // that (plus f32 rounding) to the edge, or it would fall under it.
    let column_step = core::f64::consts::TAU / f64::from(rig.columns());
    let margin = column_step * column_step / 8.0 + 1e-6;
    let band_lo = libm::sin(e_min.to_radians()) - margin;
    let band_hi = libm::sin(e_max.to_radians()) + margin;

    // Directions, origins and the keep mask in one pass over (column, beam),
    // rotating each sensor-frame ray into every donut.
    // With no beam-origin offset and no lever arm every beam starts at the
    // sensor centre on the motor axis: the origin table is exactly zero and
    // needs no rotation. Otherwise each (donut, beam) origin is
    // Rz(motor) · (lever arm + mounting · beam origin), folded in here.
    let levers = donut_lever_arms(rig);
    let centred = rig.beam_origin_offset_mm() == 0.0 && levers.is_none();
    // With a lever arm, donut i's points seen from the motor axis are
    // displaced from their rays by up to |l_i| / r, donut k's by |l_k| / r:
    // their relative parallax is at most |l_i − l_k| / r. At ranges from
    // the rig's parallax range on, a band widened by twice that keeps the
    // pieces apart and the seam strips wider than the parallax moves their
    // corners, so no seam triangle folds over (README, *Lever arm*).
    // (Computed per test rather than tabled: a table of every donut pair
    // would put 32 KiB on a firmware's stack.)
    // Beam origins off the sensor centre give every ray its own origin
    // too: two rays of different donuts that see one direction start up to
    // twice the offset apart (each origin lies within the offset of its
    // donut's sensor centre), on top of the lever arms' difference; the
    // bands are widened for both (OS1-16 fw 1.14 metadata on the 1 m
    // sphere: 6 folded seam triangles without it, none with it).
    let offset_mm = rig.beam_origin_offset_mm().abs();
    let zero_levers: Vec<DVec3, MAX_DONUTS> = rig.motor_deg().iter().map(|_| DVec3::ZERO).collect();
    let parallax = (!centred).then(|| {
        (
            levers.as_ref().unwrap_or(&zero_levers),
            f64::from(rig.seam_parallax_range_mm()),
        )
    });
    let mut points_kept = 0u32;
    // Points each donut would keep without the parallax widening, and its
    // widest band widening (rad).
    let mut kept_unwidened = [0u32; MAX_DONUTS];
    let mut widest = [0.0f64; MAX_DONUTS];
    for c in 0..shape.columns() {
        let column_trig = model.column_trig(c);
        for b in 0..shape.beams() {
            let (dir, origin) = model.ray_with(column_trig, b);
            for (d, rot) in rotations.iter().enumerate() {
                let id = shape.point_id(d as u32, c, b) as usize;
                let world = *rot * dir;
                storage.direction[id] = to_f32(world * 1e-3);
                // `+ 0.0` turns −0.0 into +0.0: a rig without beam-origin
                // offsets has an all-(+0.0) origin table, which a backend
                // may replace by the constant without changing a bit.
                storage.origin[id] = if centred {
                    [0.0; 3]
                } else {
                    to_f32(world_origin(rot, levers.as_ref(), d, origin) * 1e-3).map(|x| x + 0.0)
                };
                let redundant = match &parallax {
                    None => axes[..d].iter().any(|a| {
                        let s = world.dot(*a);
                        s >= band_lo && s <= band_hi
                    }),
                    Some((l, range)) => axes[..d].iter().enumerate().any(|(k, a)| {
                        let s = world.dot(*a);
                        let w = 2.0 * ((l[d] - l[k]).length() + 2.0 * offset_mm) / range;
                        widest[d] = widest[d].max(w);
                        s >= band_lo - w && s <= band_hi + w
                    }),
                };
                storage.keep[id] = u8::from(!redundant);
                points_kept += u32::from(!redundant);
                if parallax.is_some() {
                    let plain = redundant
                        && axes[..d].iter().any(|a| {
                            let s = world.dot(*a);
                            s >= band_lo && s <= band_hi
                        });
                    kept_unwidened[d] += u32::from(!plain);
                }
            }
        }
    }

    // Without parallax every donut keeps its band. A widening that takes
    // more than half of what overlap removal would keep is a parallax
    // range far too near for the lever arm (a 1 m arm at 1 mm kept donut
    // 0 alone, and the fine mesh failed later blaming the elevations).
    // A donut whose ring repeats an earlier one's (180°, 360°) keeps next
    // to nothing either way: not this.
    let unwidened: u32 = kept_unwidened[..shape.donuts() as usize].iter().sum();
    if parallax.is_some() && u64::from(points_kept) * 2 < u64::from(unwidened) {
        let widest_deg = widest.iter().fold(0.0f64, |a, &w| a.max(w)).to_degrees();
        return Err(PlanError::ParallaxRemovesPoints {
            kept: points_kept,
            unwidened,
            widening_deg: widest_deg,
            lever_arm_mm: DVec3::from_array(rig.lever_arm_mm()).length(),
            range_mm: rig.seam_parallax_range_mm(),
        });
    }

    let mut header = PlanHeader {
        cells: CellGrid::new(shape, rig.column_shift(), false),
        min_range_mm: rig.min_range_mm(),
        max_range_mm: rig.max_range_mm(),
        points_kept,
        coarse_candidates: 0,
        seam_candidates: 0,
        gap_points: 0,
        boundary_edges: 0,
        max_range_ratio_permille: rig.max_range_ratio_permille(),
        seams_dropped_long: 0,
    };
    let flip = grid_is_clockwise(&header.cells, &model, &rotations);
    header.cells.set_flip_winding(flip);

    // Coarse candidates: a triangle whose three corners are all kept.
    // Cell (d, u, b) has corners in raw columns u + unshift[b] (v0),
    // u + 1 + unshift[b] (v1), u + 1 + unshift[b + 1] (v2) and
    // u + unshift[b + 1] (v3), as `PlanHeader::cell_corners` says.
    let mut coarse = 0u32;
    let beams = shape.beams() as usize;
    let (keep, cells) = (&*storage.keep, &mut *storage.cell_triangles);
    let unshift = header.cells.column_unshift();
    let unstaggered = unshift.iter().all(|&x| x == 0);
    for d in 0..shape.donuts() {
        for u in 0..shape.columns() {
            let at = shape.point_id(d, u, 0) as usize;
            if unstaggered {
                // Corners in the same and the next column, same beams: the
                // cells of eight beams at a time, one byte lane each (keep
                // bytes are 0 or 1 here).
                let next = shape.point_id(d, u.wrapping_add(1), 0) as usize;
                let word = |at: usize, k: usize| crate::cells::lanes(&keep[at..], k);
                let words = beams / 8;
                for k in 0..words {
                    let (k0, k1) = (word(at, k), word(next, k));
                    let (n0, n1) = if k + 1 < words {
                        (word(at, k + 1), word(next, k + 1))
                    } else {
                        (0, 0)
                    };
                    // Lane b: the corners of beam b + 1 (v3, v2).
                    let (k3, k2) = ((k0 >> 8) | (n0 << 56), (k1 >> 8) | (n1 << 56));
                    let base = k0 & k2;
                    let (lower, upper) = (base & k1, base & k3);
                    coarse += lower.count_ones() + upper.count_ones();
                    let bits = (lower * u64::from(CELL_LOWER)) | (upper * u64::from(CELL_UPPER));
                    cells[at + 8 * k..at + 8 * k + 8].copy_from_slice(&bits.to_le_bytes());
                }
                // The last beam row holds no cell.
                cells[at + beams - 1] = 0;
                continue;
            }
            let column = &mut cells[at..at + beams];
            let corner = |b: usize, du: u32| {
                let c = u.wrapping_add(du).wrapping_add(unshift[b]);
                keep[shape.point_id(d, c, b as u32) as usize] != 0
            };
            let (mut k0, mut k1) = (corner(0, 0), corner(0, 1));
            for (b, cell) in column[..beams - 1].iter_mut().enumerate() {
                let (k3, k2) = (corner(b + 1, 0), corner(b + 1, 1));
                let mut bits = 0u8;
                if k0 && k2 {
                    bits = (u8::from(k1) * CELL_LOWER) | (u8::from(k3) * CELL_UPPER);
                }
                coarse += u32::from(k0 && k2) * (u32::from(k1) + u32::from(k3));
                *cell = bits;
                (k0, k1) = (k3, k2);
            }
            column[beams - 1] = 0;
        }
    }
    header.coarse_candidates = coarse;
    let (gap_points, boundary_edges) =
        crate::cells::count_gap_points(&header.cells, points_kept, storage.cell_triangles)?;
    header.gap_points = gap_points;
    header.boundary_edges = boundary_edges;
    Ok(header)
}

/// Whether `(v0, v1, v2)` of the first cell faces inward, i.e. the grid's
/// natural corner order is clockwise seen from outside. All cells share the
/// handedness of the grid, so one cell decides for the whole rig.
fn grid_is_clockwise(grid: &CellGrid, model: &SensorModel, rotations: &[DMat3]) -> bool {
    let s = grid.shape();
    let corner = |id: PointId| {
        let (dir, _) = model.ray(s.column_of(id), s.beam_of(id));
        rotations[0] * dir
    };
    let [v0, v1, v2, _] = grid.cell_corners(0);
    let (p0, p1, p2) = (corner(v0), corner(v1), corner(v2));
    let normal = (p1 - p0).cross(p2 - p0);
    normal.dot(p0 + p1 + p2) < 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    struct Owned {
        direction: [[f32; 3]; 3 * 8 * 256],
        origin: [[f32; 3]; 3 * 8 * 256],
        keep: [u8; 3 * 8 * 256],
        cells: [u8; 3 * 8 * 256],
    }

    fn small_rig() -> Rig {
        Rig::thesis(8, 256, 3, 33.0).unwrap()
    }

    fn build(rig: &Rig, o: &mut Owned) -> Result<PlanHeader, PlanError> {
        build_plan(
            &rig.validate().unwrap(),
            PlanStorage {
                direction: &mut o.direction,
                origin: &mut o.origin,
                keep: &mut o.keep,
                cell_triangles: &mut o.cells,
            },
        )
    }

    fn owned() -> Owned {
        Owned {
            direction: [[0.0; 3]; 3 * 8 * 256],
            origin: [[0.0; 3]; 3 * 8 * 256],
            keep: [0; 3 * 8 * 256],
            cells: [0; 3 * 8 * 256],
        }
    }

    #[test]
    fn sizes_follow_the_rig() {
        let s = PlanSizes::for_rig(&small_rig().validate().unwrap());
        assert_eq!(s.points, 3 * 8 * 256);
        assert_eq!(s.cells, s.points);
        assert_eq!(s.bytes(), s.points * 26);
    }

    #[test]
    fn wrong_buffers_are_reported() {
        let rig = small_rig().validate().unwrap();
        let mut o = owned();
        let err = build_plan(
            &rig,
            PlanStorage {
                direction: &mut o.direction[..10],
                origin: &mut o.origin,
                keep: &mut o.keep,
                cell_triangles: &mut o.cells,
            },
        );
        assert_eq!(
            err,
            Err(PlanError::BufferLength {
                buffer: Buffer::Directions,
                needed: 6144,
                got: 10
            })
        );
    }

    #[test]
    fn donut_zero_keeps_everything_and_directions_are_unit() {
        let rig = small_rig();
        let mut o = owned();
        let h = build(&rig, &mut o).unwrap();
        let ppd = h.shape().points_per_donut() as usize;
        assert!(o.keep[..ppd].iter().all(|&k| k == 1));
        assert!(h.points_removed() > 0);
        for d in &o.direction {
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * 1000.0;
            assert!((n - 1.0).abs() < 1e-5, "norm {n}");
        }
        // Without beam-origin offsets every origin is +0.0, bit for bit
        // (backends may then add the constant instead of the table).
        assert!(o.origin.iter().flatten().all(|x| x.to_bits() == 0));
        // Every candidate is backed by kept corners.
        for cell in 0..h.shape().points() {
            for (bit, upper) in [(CELL_LOWER, false), (CELL_UPPER, true)] {
                if o.cells[cell as usize] & bit != 0 {
                    for v in h.cell_triangle(cell, upper) {
                        assert_eq!(o.keep[v as usize], 1);
                    }
                }
            }
        }
    }

    #[test]
    fn beam_origin_offsets_widen_the_bands_for_their_parallax() {
        // Two donuts' rays that see one direction start up to twice the
        // offset apart: overlap removal keeps a subset of the centred
        // rig's points, donut 0 whole, and the widening shrinks with the
        // seam parallax range.
        let centred = small_rig();
        let mut offset = centred.clone();
        offset.beam_origin_offset_mm = 15.806;
        let mut near = offset.clone();
        near.seam_parallax_range_mm = 2000;
        let (mut c, mut o, mut n) = (owned(), owned(), owned());
        let hc = build(&centred, &mut c).unwrap();
        let ho = build(&offset, &mut o).unwrap();
        let hn = build(&near, &mut n).unwrap();
        assert_eq!(c.direction, o.direction);
        for (wider, narrower) in [(&o.keep, &c.keep), (&n.keep, &o.keep)] {
            assert!(wider.iter().zip(narrower).all(|(&k, &kn)| k <= kn));
        }
        assert!(hn.points_kept() < ho.points_kept() && ho.points_kept() < hc.points_kept());
        let ppd = hc.shape().points_per_donut() as usize;
        assert_eq!(n.keep[..ppd], c.keep[..ppd], "donut 0 keeps everything");
    }

    /// A parallax range far too near for the lever arm widens the bands
    /// until donuts keep nothing: refused, naming the arm and the range (it built, and the fine mesh failed later blaming the
    /// elevations); the same arm from 20 m, and 50 mm from 5 m, build.
    #[test]
    fn a_parallax_that_removes_a_donut_is_refused() {
        let mut rig = small_rig();
        rig.lever_arm_mm = [1000.0, 0.0, 0.0];
        rig.seam_parallax_range_mm = 1;
        let mut storage = owned();
        match build(&rig, &mut storage) {
            Err(PlanError::ParallaxRemovesPoints {
                kept,
                unwidened,
                lever_arm_mm,
                range_mm,
                widening_deg,
            }) => {
                assert_eq!((lever_arm_mm, range_mm), (1000.0, 1));
                assert_eq!(kept, 8 * 256, "donut 0 alone");
                assert!(
                    unwidened > 2 * kept && widening_deg > 90.0,
                    "{widening_deg}"
                );
            }
            other => panic!("{other:?}"),
        }
        // A donut whose ring repeats an earlier one's (motor 360° = 0°)
        // keeps nothing with or without the widening: not the parallax's
        // doing, so not this refusal.
        let mut repeated = Rig::thesis(8, 256, 3, 180.0).unwrap();
        repeated.lever_arm_mm = [50.0, 0.0, 0.0];
        let mut storage = owned();
        let built = build(&repeated, &mut storage);
        assert!(built.is_ok(), "{built:?}");
        for (lever, range) in [(1000.0, 20_000), (50.0, 5000)] {
            rig.lever_arm_mm = [lever, 0.0, 0.0];
            rig.seam_parallax_range_mm = range;
            let mut storage = owned();
            assert!(
                build(&rig, &mut storage).is_ok(),
                "{lever} mm at {range} mm"
            );
        }
    }

    #[test]
    fn lever_arm_is_folded_into_the_origins() {
        // origin(donut k, beam) = Rz(motor_k) · (lever + mounting · beam
        // origin), computed here independently from the rig's numbers.
        let mut rig = small_rig();
        rig.lever_arm_mm = [50.0, -20.0, 7.0];
        rig.beam_origin_offset_mm = 12.163;
        let mut o = owned();
        let h = build(&rig, &mut o).unwrap();
        let mut plain = rig.clone();
        plain.lever_arm_mm = [0.0; 3];
        let mut p = owned();
        let hp = build(&plain, &mut p).unwrap();
        // Directions do not depend on the lever arm; overlap removal widens
        // the bands for the parallax, so it keeps a subset of the points.
        assert_eq!(o.direction, p.direction);
        assert!(o.keep.iter().zip(&p.keep).all(|(&k, &kp)| k <= kp));
        assert!(h.points_kept() < hp.points_kept());
        let ppd = h.shape().points_per_donut() as usize;
        assert_eq!(o.keep[..ppd], p.keep[..ppd], "donut 0 keeps everything");
        let n = 12.163;
        for (c, b) in [(0u32, 0u32), (17, 3), (200, 7)] {
            let theta = core::f64::consts::TAU * (1.0 - f64::from(c) / 256.0);
            let e = rig.elevation_deg[b as usize].to_radians();
            let dir = [theta.cos() * e.cos(), theta.sin() * e.cos(), e.sin()];
            let sensor = [
                theta.cos() * n - dir[0] * n,
                theta.sin() * n - dir[1] * n,
                -dir[2] * n,
            ];
            // Thesis mounting: motor = (z, y, −x) of the sensor frame.
            let motor = [
                rig.lever_arm_mm[0] + sensor[2],
                rig.lever_arm_mm[1] + sensor[1],
                rig.lever_arm_mm[2] - sensor[0],
            ];
            for d in 0..3u32 {
                let a = rig.motor_deg[d as usize].to_radians();
                let world = [
                    a.cos() * motor[0] - a.sin() * motor[1],
                    a.sin() * motor[0] + a.cos() * motor[1],
                    motor[2],
                ];
                let got = o.origin[h.shape().point_id(d, c, b) as usize];
                for k in 0..3 {
                    let err = (f64::from(got[k]) - world[k] * 1e-3).abs();
                    assert!(err < 1e-7, "donut {d} ({c}, {b}) axis {k}: {err}");
                }
            }
        }
    }

    #[test]
    fn thesis_spin_axis_is_motor_x() {
        // With the thesis mounting, beam elevation e gives world x = sin e on
        // donut 0, matching thesis Algorithm 1.1.
        let rig = small_rig();
        let mut o = owned();
        let h = build(&rig, &mut o).unwrap();
        for b in 0..8 {
            let id = h.shape().point_id(0, 17, b) as usize;
            let expect = libm::sin(rig.elevation_deg[b as usize].to_radians()) as f32 * 1e-3;
            assert!((o.direction[id][0] - expect).abs() < 1e-9);
        }
    }

    #[test]
    fn destagger_shift_moves_neighbours() {
        let mut rig = small_rig();
        rig.column_shift[1] = 5;
        let mut o = owned();
        let h = build(&rig, &mut o).unwrap();
        // Destaggered column 10 of beam 1 is raw column 5.
        assert_eq!(h.raw_column(10, 1), 5);
        assert_eq!(h.raw_column(2, 1), 256 - 3);
        let [v0, _, _, v3] = h.cell_corners(h.shape().point_id(0, 10, 0));
        assert_eq!(v0, h.shape().point_id(0, 10, 0));
        assert_eq!(v3, h.shape().point_id(0, 5, 1));
    }
}
