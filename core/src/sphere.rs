//! The thesis's synthetic sphere (Algorithm 1) as a frame of ranges.
//!
//! Every ray of the rig is intersected with a sphere of the given radius
//! centred on the motor axis at the motor frame's origin, from the ray's
//! true origin (beam-origin offset and lever arm included), and the range
//! rounded to whole millimetres, as the sensor reports it. With no
//! beam-origin offset and no lever arm every range equals the radius.

use crate::error::{Buffer, ExecuteError};
use crate::geometry::SensorModel;
use crate::limits::{MAX_RANGE_MM, MIN_RANGE_MM};
use crate::rig::ValidRig;

/// Fills `ranges` (laid out `[donut][column][beam]`, one per point id) with
/// the synthetic sphere of `radius_mm`.
pub fn synthetic_sphere_ranges(
    rig: &ValidRig,
    radius_mm: f64,
    ranges: &mut [u32],
) -> Result<(), ExecuteError> {
    let shape = rig.shape();
    let needed = shape.points() as usize;
    if ranges.len() != needed {
        return Err(ExecuteError::BufferLength {
            buffer: Buffer::Ranges,
            needed,
            got: ranges.len(),
        });
    }
    if !radius_mm.is_finite() || radius_mm <= 0.0 {
        return Err(ExecuteError::SceneInvalid);
    }
    let model = SensorModel::new(rig);
    // In the motor frame (the motor's turn about the sphere's centre changes
    // no range): origin = lever arm + mounting · origin, direction =
    // mounting · direction. Without a lever arm the sensor frame gives the
    // same ranges, and is kept so that they stay bit for bit as before.
    let lever = glam::DVec3::from_array(rig.lever_arm_mm());
    let mounting = rig.mounting().to_mat3();
    let ppd = shape.points_per_donut() as usize;
    let (first, rest) = ranges.split_at_mut(ppd);
    for c in 0..shape.columns() {
        for b in 0..shape.beams() {
            let (mut dir, mut origin) = model.ray(c, b);
            if lever != glam::DVec3::ZERO {
                (dir, origin) = (mounting * dir, lever + mounting * origin);
            }
            // |origin + t·dir| = R, dir is unit: t = −o·d + sqrt((o·d)² − |o|² + R²).
            let od = origin.dot(dir);
            let disc = od * od - origin.length_squared() + radius_mm * radius_mm;
            let id = shape.point_id(0, c, b);
            if disc < 0.0 {
                return Err(ExecuteError::SceneOutOfReach { point: id });
            }
            let t = libm::round(-od + libm::sqrt(disc));
            if !(f64::from(MIN_RANGE_MM)..=f64::from(MAX_RANGE_MM)).contains(&t) {
                return Err(ExecuteError::SceneOutOfReach { point: id });
            }
            first[id as usize] = t as u32;
        }
    }
    // The sphere is centred on the motor axis, so every donut sees the same
    // ranges (the lever arm turns with the motor).
    for donut in rest.chunks_exact_mut(ppd) {
        donut.copy_from_slice(first);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    #[test]
    fn ideal_sphere_has_constant_range() {
        let rig = Rig::thesis(8, 256, 2, 30.0).unwrap().validate().unwrap();
        let mut r = [0u32; 2 * 8 * 256];
        synthetic_sphere_ranges(&rig, 1000.0, &mut r).unwrap();
        assert!(r.iter().all(|&x| x == 1000));
    }

    #[test]
    fn beam_origin_offset_is_accounted_for() {
        // Steep beams, where the offset changes ranges by millimetres.
        let elev = [45.0, 30.0, 15.0, 0.0, -15.0, -30.0, -45.0, -60.0];
        let mut rig = Rig::new(8, 256, &elev, &[0.0; 8], &[0.0]).unwrap();
        rig.beam_origin_offset_mm = 12.163;
        let rig = rig.validate().unwrap();
        let mut r = [0u32; 8 * 256];
        synthetic_sphere_ranges(&rig, 1000.0, &mut r).unwrap();
        // The point is origin + range · dir; it must lie on the sphere to
        // within the 0.5 mm rounding of the range.
        let model = SensorModel::new(&rig);
        let mut differs = false;
        for c in 0..256 {
            for b in 0..8 {
                let (dir, origin) = model.ray(c, b);
                let range = r[(c * 8 + b) as usize];
                differs |= range != 1000;
                let p = origin + dir * f64::from(range);
                assert!((p.length() - 1000.0).abs() <= 0.5 + 1e-9);
            }
        }
        assert!(differs, "the offset must change some ranges");
    }

    #[test]
    fn lever_arm_is_accounted_for() {
        let mut rig = Rig::thesis(8, 256, 3, 60.0).unwrap();
        rig.lever_arm_mm = [50.0, -20.0, 10.0];
        rig.beam_origin_offset_mm = 12.163;
        let rig = rig.validate().unwrap();
        let mut r = [0u32; 3 * 8 * 256];
        synthetic_sphere_ranges(&rig, 1000.0, &mut r).unwrap();
        // Every world point (true origin + range · direction) lies on the
        // sphere about the motor frame's origin, within the range rounding.
        let mut spread = (u32::MAX, 0);
        crate::geometry::for_each_world_ray(&rig, |id, d, o| {
            let range = r[id as usize];
            spread = (spread.0.min(range), spread.1.max(range));
            let p = glam::DVec3::from_array(o) + glam::DVec3::from_array(d) * f64::from(range);
            assert!(
                (p.length() - 1000.0).abs() <= 0.5 + 1e-9,
                "{id}: {}",
                p.length()
            );
        });
        assert!(
            spread.1 - spread.0 > 50,
            "the lever arm must change ranges: {spread:?}"
        );
    }

    #[test]
    fn bad_inputs_are_errors() {
        let rig = Rig::thesis(8, 256, 1, 30.0).unwrap().validate().unwrap();
        let mut r = [0u32; 8 * 256];
        assert_eq!(
            synthetic_sphere_ranges(&rig, 1000.0, &mut r[..5]),
            Err(ExecuteError::BufferLength {
                buffer: Buffer::Ranges,
                needed: 2048,
                got: 5
            })
        );
        for radius in [0.0, -1.0, f64::NAN] {
            assert_eq!(
                synthetic_sphere_ranges(&rig, radius, &mut r),
                Err(ExecuteError::SceneInvalid)
            );
        }
        assert!(matches!(
            synthetic_sphere_ranges(&rig, 2.0e6, &mut r),
            Err(ExecuteError::SceneOutOfReach { .. })
        ));
    }
}
