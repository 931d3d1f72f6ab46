//! The grid limits of every rig, defined once: the rig validation, the
//! point-id packing and the error messages all quote these constants.

/// Fewest beams a rig may have (a power of two).
pub const MIN_BEAMS: usize = 8;
/// Most beams a rig may have (a power of two).
pub const MAX_BEAMS: usize = 128;
/// Fewest columns per donut (a power of two).
pub const MIN_COLUMNS: u32 = 256;
/// Most columns per donut (a power of two).
pub const MAX_COLUMNS: u32 = 8192;
/// Fewest donuts (motor positions) per frame.
pub const MIN_DONUTS: usize = 1;
/// Most donuts (motor positions) per frame.
pub const MAX_DONUTS: usize = 64;
/// Bits of the sensor's range field (mm).
pub const RANGE_BITS: u32 = 20;
/// Largest range the sensor reports: its range field has [`RANGE_BITS`]
/// bits (mm).
pub const MAX_RANGE_MM: u32 = (1 << RANGE_BITS) - 1;
/// Smallest valid range a rig may set, mm (0 means "no return").
pub const MIN_RANGE_MM: u32 = 1;
/// Largest beam-origin offset, mm (exclusive).
pub const MAX_BEAM_ORIGIN_OFFSET_MM: f64 = 1000.0;
/// Largest magnitude of each lever-arm component, mm (inclusive): a sensor
/// bracket, not a boom.
pub const MAX_LEVER_ARM_MM: f64 = 1000.0;
/// Largest magnitude of a motor angle, degrees (inclusive): two turns
/// either way. A rig turns less than one; the bound keeps a typo such as
/// 1e308 from reaching the schedule and the simulator's move times.
pub const MAX_MOTOR_DEG: f64 = 720.0;
/// Smallest nonzero depth-discontinuity ratio, ‰ (0 turns the test off).
pub const MIN_RANGE_RATIO_PERMILLE: u32 = 1000;

/// Largest number of points any valid rig can have (64 × 8192 × 128 = 2^26).
pub const MAX_POINTS: u64 = (MAX_DONUTS as u64) * (MAX_COLUMNS as u64) * (MAX_BEAMS as u64);

// The limits keep every point id, and the `u32::MAX` "no vertex" sentinel,
// inside `u32`: checked at compile time so no runtime path can overflow.
const _: () = assert!(MAX_POINTS < u32::MAX as u64);
const _: () = assert!(MIN_BEAMS.is_power_of_two() && MAX_BEAMS.is_power_of_two());
const _: () = assert!(MIN_COLUMNS.is_power_of_two() && MAX_COLUMNS.is_power_of_two());
