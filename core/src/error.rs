//! Typed errors of the core. Every bad input maps to one variant; nothing in
//! the core panics on input it is given.

use core::fmt;

use crate::limits::{
    MAX_BEAMS, MAX_BEAM_ORIGIN_OFFSET_MM, MAX_COLUMNS, MAX_DONUTS, MAX_LEVER_ARM_MM, MAX_MOTOR_DEG,
    MAX_RANGE_MM, MIN_BEAMS, MIN_COLUMNS, MIN_DONUTS, MIN_RANGE_MM, MIN_RANGE_RATIO_PERMILLE,
};

/// Which per-beam or per-donut table a [`RigError`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AngleTable {
    /// Beam elevation (altitude) angles.
    Elevation,
    /// Beam azimuth offsets.
    AzimuthOffset,
    /// Per-beam destaggering column shifts.
    ColumnShift,
    /// Motor angles, one per donut.
    Motor,
}

impl fmt::Display for AngleTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AngleTable::Elevation => "beam elevation angles",
            AngleTable::AzimuthOffset => "beam azimuth offsets",
            AngleTable::ColumnShift => "beam column shifts",
            AngleTable::Motor => "motor angles",
        })
    }
}

/// Why a rig description was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum RigError {
    /// The beam count is not a power of two.
    BeamsNotPowerOfTwo {
        /// The rejected beam count.
        beams: u32,
    },
    /// The beam count is outside [`MIN_BEAMS`]..=[`MAX_BEAMS`].
    BeamsOutOfRange {
        /// The rejected beam count.
        beams: u32,
    },
    /// The column count is not a power of two.
    ColumnsNotPowerOfTwo {
        /// The rejected column count.
        columns: u32,
    },
    /// The column count is outside [`MIN_COLUMNS`]..=[`MAX_COLUMNS`].
    ColumnsOutOfRange {
        /// The rejected column count.
        columns: u32,
    },
    /// The donut count (number of motor angles) is outside
    /// [`MIN_DONUTS`]..=[`MAX_DONUTS`].
    DonutsOutOfRange {
        /// The rejected donut count.
        donuts: usize,
    },
    /// A table has the wrong number of entries.
    WrongCount {
        /// Which table.
        table: AngleTable,
        /// Entries the rig needs.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// An angle is NaN or infinite.
    NonFiniteAngle {
        /// Which table.
        table: AngleTable,
        /// Index of the bad entry.
        index: usize,
    },
    /// A motor angle's magnitude exceeds [`MAX_MOTOR_DEG`].
    MotorAngleOutOfRange {
        /// Donut index.
        index: usize,
    },
    /// A beam elevation is not strictly inside (-90°, 90°).
    ElevationOutOfRange {
        /// Beam index.
        index: usize,
    },
    /// Beam elevations are not strictly monotonic (all decreasing or all
    /// increasing), so the grid has no consistent orientation.
    ElevationNotMonotonic {
        /// First beam index that breaks the order.
        index: usize,
    },
    /// A beam azimuth offset is outside [-180°, 180°].
    AzimuthOffsetOutOfRange {
        /// Beam index.
        index: usize,
    },
    /// A destaggering column shift's magnitude is not below the column count.
    ColumnShiftOutOfRange {
        /// Beam index.
        beam: usize,
        /// The rejected shift.
        shift: i32,
    },
    /// The beam-origin offset is NaN, infinite, negative or not below
    /// [`MAX_BEAM_ORIGIN_OFFSET_MM`].
    BeamOriginOffsetInvalid,
    /// The valid range window is empty, starts below [`MIN_RANGE_MM`] or ends
    /// past [`MAX_RANGE_MM`].
    RangeLimitsInvalid {
        /// Minimum valid range in mm.
        min_mm: u32,
        /// Maximum valid range in mm.
        max_mm: u32,
    },
    /// The mounting matrix is not a proper rotation (orthonormal, det +1).
    MountingNotRotation,
    /// The depth-discontinuity ratio is neither 0 (off) nor at least
    /// [`MIN_RANGE_RATIO_PERMILLE`].
    RangeRatioInvalid {
        /// The rejected ratio, ‰.
        permille: u32,
    },
    /// The seam edge limit is not an angle in (0°, 180°].
    SeamEdgeLimitInvalid,
    /// A lever-arm component is NaN, infinite or larger in magnitude than
    /// [`MAX_LEVER_ARM_MM`].
    LeverArmInvalid {
        /// The component: 0 = x, 1 = y, 2 = z (motor frame).
        axis: usize,
    },
    /// The seam parallax range is outside [`MIN_RANGE_MM`]..=[`MAX_RANGE_MM`].
    ParallaxRangeInvalid {
        /// The rejected range, mm.
        range_mm: u32,
    },
}

impl fmt::Display for RigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            RigError::BeamsNotPowerOfTwo { beams } => {
                write!(f, "beam count {beams} is not a power of two")
            }
            RigError::BeamsOutOfRange { beams } => {
                write!(f, "beam count {beams} is outside {MIN_BEAMS}..={MAX_BEAMS}")
            }
            RigError::ColumnsNotPowerOfTwo { columns } => {
                write!(f, "column count {columns} is not a power of two")
            }
            RigError::ColumnsOutOfRange { columns } => {
                write!(
                    f,
                    "column count {columns} is outside {MIN_COLUMNS}..={MAX_COLUMNS}"
                )
            }
            RigError::DonutsOutOfRange { donuts } => {
                write!(f, "donut count {donuts} is outside {MIN_DONUTS}..={MAX_DONUTS}")
            }
            RigError::WrongCount {
                table,
                expected,
                got,
            } => {
                write!(f, "{table}: expected {expected} entries, got {got}")
            }
            RigError::NonFiniteAngle { table, index } => {
                write!(f, "{table}: entry {index} is not a finite number")
            }
            RigError::MotorAngleOutOfRange { index } => {
                write!(f, "motor angle {index} is outside ±{MAX_MOTOR_DEG}°")
            }
            RigError::ElevationOutOfRange { index } => {
                write!(f, "beam elevation {index} is not inside (-90°, 90°)")
            }
            RigError::ElevationNotMonotonic { index } => write!(
                f,
                "beam elevations are not strictly monotonic (breaks at beam {index})"
            ),
            RigError::AzimuthOffsetOutOfRange { index } => {
                write!(f, "beam azimuth offset {index} is outside [-180°, 180°]")
            }
            RigError::ColumnShiftOutOfRange { beam, shift } => write!(
                f,
                "column shift {shift} of beam {beam} is not smaller than the column count"
            ),
            RigError::BeamOriginOffsetInvalid => {
                write!(
                f,
                "beam-origin offset must be finite and in [0, {MAX_BEAM_ORIGIN_OFFSET_MM}) mm"
            )
            }
            RigError::RangeLimitsInvalid { min_mm, max_mm } => write!(
                f,
                "valid range window [{min_mm}, {max_mm}] mm must satisfy {MIN_RANGE_MM} <= min <= max <= {MAX_RANGE_MM}"
            ),
            RigError::MountingNotRotation => {
                f.write_str("mounting matrix is not a proper rotation (orthonormal, det +1)")
            }
            RigError::RangeRatioInvalid { permille } => write!(
                f,
                "depth-discontinuity ratio {permille}‰ must be 0 (off) or at least {MIN_RANGE_RATIO_PERMILLE}‰"
            ),
            RigError::SeamEdgeLimitInvalid => {
                f.write_str("seam edge limit must be an angle in (0°, 180°]")
            }
            RigError::LeverArmInvalid { axis } => write!(
                f,
                "lever arm {}: must be finite and within ±{MAX_LEVER_ARM_MM} mm",
                ["x", "y", "z"].get(axis).copied().unwrap_or("?")
            ),
            RigError::ParallaxRangeInvalid { range_mm } => write!(
                f,
                "seam parallax range {range_mm} mm is outside {MIN_RANGE_MM}..={MAX_RANGE_MM} mm"
            ),
        }
    }
}

/// Which caller buffer an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Buffer {
    /// Per-point directions of a plan.
    Directions,
    /// Per-point origins of a plan.
    Origins,
    /// Per-point keep mask of a plan.
    KeepMask,
    /// Per-cell candidate-triangle bits of a plan.
    CellTriangles,
    /// Seam candidate triangles of a plan.
    SeamTriangles,
    /// Range frame (input).
    Ranges,
    /// Per-point vertex index scratch of a frame.
    VertexOfPoint,
    /// Output vertices of a frame.
    Vertices,
    /// Output triangles of a frame.
    Triangles,
}

impl fmt::Display for Buffer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Buffer::Directions => "directions",
            Buffer::Origins => "origins",
            Buffer::KeepMask => "keep mask",
            Buffer::CellTriangles => "cell triangles",
            Buffer::SeamTriangles => "seam triangles",
            Buffer::Ranges => "ranges",
            Buffer::VertexOfPoint => "vertex-of-point scratch",
            Buffer::Vertices => "vertices",
            Buffer::Triangles => "triangles",
        })
    }
}

/// Why a plan could not be built or viewed (the rig itself was validated
/// before: see [`crate::rig::ValidRig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// A caller buffer has the wrong length.
    BufferLength {
        /// Which buffer.
        buffer: Buffer,
        /// Length needed.
        needed: usize,
        /// Length given.
        got: usize,
    },
    /// The fine mesh could not be built.
    Seam(SeamError),
    /// Overlap removal, its bands widened for the parallax of the lever
    /// arm and the beam-origin offset at the seam parallax range, removes
    /// more than half of what it would keep unwidened: the parallax range
    /// is too near for that lever arm (or the lever arm is not in
    /// millimetres).
    ParallaxRemovesPoints {
        /// Points kept.
        kept: u32,
        /// Points it would keep without the widening.
        unwidened: u32,
        /// The widest band widening of its points, in degrees.
        widening_deg: f64,
        /// The lever arm's length, in mm.
        lever_arm_mm: f64,
        /// The rig's seam parallax range, in mm.
        range_mm: u32,
    },
}

impl From<SeamError> for PlanError {
    fn from(e: SeamError) -> Self {
        PlanError::Seam(e)
    }
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::Seam(e) => e.fmt(f),
            PlanError::ParallaxRemovesPoints {
                kept,
                unwidened,
                widening_deg,
                lever_arm_mm,
                range_mm,
            } => write!(
                f,
                "the lever arm ({lever_arm_mm:.0} mm) seen at the seam parallax range \
                 ({range_mm} mm) widens the overlap bands by up to {widening_deg:.1}°, which \
                 leaves {kept} of the {unwidened} points overlap removal keeps: raise the seam \
                 parallax range (the parallax is lever arm / range) or check the lever arm \
                 (millimetres, the sensor origin in the motor frame)"
            ),
            PlanError::BufferLength {
                buffer,
                needed,
                got,
            } => {
                write!(
                    f,
                    "{buffer} buffer has {got} entries, the plan needs {needed}"
                )
            }
        }
    }
}

/// Why a frame could not be executed (or a synthetic frame generated).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ExecuteError {
    /// A buffer has the wrong length (input) or is too small (output).
    BufferLength {
        /// Which buffer.
        buffer: Buffer,
        /// Length needed (exact for inputs, minimum for outputs).
        needed: usize,
        /// Length given.
        got: usize,
    },
    /// A range exceeds the sensor's 20-bit millimetre field: the caller did
    /// not mask the raw word (`& 0xFFFFF`) or the data is corrupt.
    RangeTooLarge {
        /// Point id of the offending range.
        point: u32,
        /// The value given.
        value: u32,
    },
    /// A synthetic scene needs a range the sensor cannot report.
    SceneOutOfReach {
        /// Point id whose ray misses or reaches too far.
        point: u32,
    },
    /// A synthetic scene parameter (such as a sphere radius) is not usable.
    SceneInvalid,
}

impl fmt::Display for ExecuteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ExecuteError::BufferLength { buffer, needed, got } => {
                write!(f, "{buffer} buffer has {got} entries, {needed} needed")
            }
            ExecuteError::RangeTooLarge { point, value } => write!(
                f,
                "range {value} of point {point} exceeds the 20-bit range field (mask raw words with 0xFFFFF)"
            ),
            ExecuteError::SceneOutOfReach { point } => write!(
                f,
                "synthetic scene: the ray of point {point} does not hit the surface within the 20-bit range field"
            ),
            ExecuteError::SceneInvalid => f.write_str("synthetic scene parameters are invalid"),
        }
    }
}

/// Why the fine mesh (seam stitching) could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SeamError {
    /// A scratch or output buffer is too small.
    ScratchTooSmall,
    /// The reference donut's band does not straddle its spin plane
    /// (elevations must span both signs), so the seams cannot be charted.
    BandDoesNotStraddleSpinPlane,
    /// Two gap points project onto the same chart position.
    DuplicatePoint,
    /// A coarse boundary edge passes exactly through another gap point.
    ConstraintThroughVertex,
    /// Two coarse boundary edges cross.
    ConstraintsCross,
    /// The coarse boundaries do not separate gap from mesh consistently.
    RegionsInconsistent,
    /// An internal invariant failed (a bug: please report the rig).
    Internal,
}

impl fmt::Display for SeamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SeamError::ScratchTooSmall => "fine mesh: a scratch or output buffer is too small",
            SeamError::BandDoesNotStraddleSpinPlane => {
                "fine mesh: beam elevations must include both positive and negative angles"
            }
            SeamError::DuplicatePoint => "fine mesh: two gap points coincide",
            SeamError::ConstraintThroughVertex => {
                "fine mesh: a coarse boundary edge passes through another point"
            }
            SeamError::ConstraintsCross => "fine mesh: two coarse boundary edges cross",
            SeamError::RegionsInconsistent => {
                "fine mesh: coarse boundaries do not enclose the gaps consistently"
            }
            SeamError::Internal => "fine mesh: internal invariant failed (please report the rig)",
        })
    }
}

impl core::error::Error for SeamError {}
impl core::error::Error for RigError {}
impl core::error::Error for PlanError {}
impl core::error::Error for ExecuteError {}
