//! Seeded families of rigs for tests, verification and benches.

use oramg_core::rig::{Rig, ValidRig};

/// xorshift64*: a tiny seeded generator, so families are reproducible.
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// One of `items`.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[(self.next_u64() % items.len() as u64) as usize]
    }
}

/// A random rig: beams 16/32/64, columns 512–2048, 5–10 donuts with a step
/// between 0.6 and 1.1 vertical fields of view and at least 180° in all,
/// jittered elevations and azimuth offsets; validated, with a description.
pub fn random_rig(rng: &mut Rng) -> (ValidRig, String) {
    let beams = rng.pick(&[16u32, 32, 64]);
    let columns = rng.pick(&[512u32, 1024, 2048]);
    let top = rng.uniform(12.0, 22.0);
    let bottom = -rng.uniform(12.0, 22.0);
    let spacing = (top - bottom) / f64::from(beams - 1);
    let mut elevations: Vec<f64> = (0..beams)
        .map(|b| top - spacing * f64::from(b) + rng.uniform(-0.3, 0.3) * spacing)
        .collect();
    elevations[0] = top;
    elevations[beams as usize - 1] = bottom;
    let common = rng.uniform(-3.5, 3.5);
    let azimuths: Vec<f64> = (0..beams)
        .map(|_| common + rng.uniform(-0.4, 0.4))
        .collect();
    let vfov = top - bottom;
    let (donuts, step) = loop {
        let donuts = 5 + (rng.next_u64() % 6) as u32;
        let lo = (0.6 * vfov).max(180.0 / f64::from(donuts));
        let hi = 1.1 * vfov;
        if lo <= hi {
            break (donuts, rng.uniform(lo, hi));
        }
    };
    let motor: Vec<f64> = (0..donuts).map(|k| f64::from(k) * step).collect();
    let mut rig = Rig::new(beams, columns, &elevations, &azimuths, &motor)
        .expect("the family's parameters are valid");
    rig.derive_column_shift_from_azimuths();
    let rig = rig.into_valid().expect("the family's parameters are valid");
    let label = format!(
        "beams {beams}, columns {columns}, donuts {donuts}, step {step:.3}°, elevations {top:.3}..{bottom:.3}°, azimuth ~{common:.3}°"
    );
    (rig, label)
}
