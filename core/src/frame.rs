//! The per-frame formulas. Every backend evaluates exactly these operations,
//! in this order, on the same `f32` plan tables: one multiply and one add per
//! coordinate, never fused, so CPU and GPU outputs agree bit for bit.

/// Whether a range (mm) gives a vertex, and if not, why.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RangeClass {
    /// Inside `[min, max]`: the point becomes a vertex.
    Valid,
    /// Zero: the sensor saw no return.
    Missing,
    /// Nonzero but outside `[min, max]` (the rig itself, the motor base, or
    /// beyond the trusted distance).
    OutOfRange,
}

/// Classifies a range with compares only.
#[inline(always)]
pub fn classify_range(range_mm: u32, min_mm: u32, max_mm: u32) -> RangeClass {
    if range_mm == 0 {
        RangeClass::Missing
    } else if range_mm < min_mm || range_mm > max_mm {
        RangeClass::OutOfRange
    } else {
        RangeClass::Valid
    }
}

/// `xyz = range · direction + origin` in metres: `range` converts to `f32`
/// exactly (it has at most 20 bits), then one multiply and one add per axis.
#[inline(always)]
pub fn point_xyz(range_mm: u32, direction: [f32; 3], origin: [f32; 3]) -> [f32; 3] {
    let r = range_mm as f32;
    [
        r * direction[0] + origin[0],
        r * direction[1] + origin[1],
        r * direction[2] + origin[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies() {
        assert_eq!(classify_range(0, 1, 100), RangeClass::Missing);
        assert_eq!(classify_range(1, 1, 100), RangeClass::Valid);
        assert_eq!(classify_range(100, 1, 100), RangeClass::Valid);
        assert_eq!(classify_range(101, 1, 100), RangeClass::OutOfRange);
        assert_eq!(classify_range(5, 10, 100), RangeClass::OutOfRange);
    }

    #[test]
    fn xyz_is_multiply_then_add() {
        let d = [0.000_3_f32, -0.000_7, 0.000_1];
        let o = [0.01_f32, 0.02, -0.03];
        let p = point_xyz(123_456, d, o);
        for a in 0..3 {
            let expected = 123_456.0f32 * d[a] + o[a];
            assert_eq!(p[a].to_bits(), expected.to_bits());
        }
        // The largest 20-bit range is exact in f32.
        assert_eq!(0x000F_FFFF_u32 as f32, 1_048_575.0);
    }
}
