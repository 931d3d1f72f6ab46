//! A family of galleries drawn from seeds, for traverses the project did
//! not shape by hand (issue 33): each seed gives a section (box, arch,
//! circle, horseshoe) of 3–6 m, a centreline straight or bent by up to
//! 30°, smooth or rough walls, features or none (a niche, a pillar), end
//! walls in reach or not, and the stations a surveyor scans it from (6–12
//! m apart, yaw ±15°, offsets ±0.5 m, tilts ±1.5°).
//!
//! The gallery is [`Scene::Family`]: its parameters are integers (mm,
//! millidegrees) so that the scene stays `Copy + Eq`.
//!
//! **Frame.** The centreline starts at the origin along +X at the
//! sensors' height, runs straight for [`FamilyGallery::straight_mm`], then
//! bends (left for a positive angle) on a radius of
//! [`FamilyGallery::bend_radius_mm`] and runs straight on for
//! [`FamilyGallery::after_mm`]. With end walls they stand square to the
//! centreline at its two ends; without, the straights run on past the
//! sensor's reach both ways.

use super::gallery::{rough, Noise, Scene, StationPose};
use super::traverse::SimStation;

/// A gallery's section shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectionShape {
    /// Flat walls, floor and roof.
    Box,
    /// Vertical walls under a semicircular roof of the width's diameter.
    Arch,
    /// A circle of the width's diameter, its floor filled flat at a
    /// tenth of the radius up.
    Circle,
    /// A circle of the width's diameter on a flat floor 0.8 × the width
    /// wide, the circle's centre 0.55 × the width above it.
    Horseshoe,
}

/// A recess in one wall, floor to some height.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Niche {
    /// Its middle's chainage, mm.
    pub chainage_mm: u32,
    /// Along the gallery, mm.
    pub length_mm: u32,
    /// Into the wall, mm.
    pub depth_mm: u32,
    /// From the floor, mm.
    pub height_mm: u32,
    /// The left wall (else the right).
    pub left: bool,
}

/// A round pillar standing in the gallery.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pillar {
    /// Its axis's chainage, mm.
    pub chainage_mm: u32,
    /// Its axis's offset to the left of the centreline, mm.
    pub left_mm: i32,
    /// Its radius, mm.
    pub radius_mm: u32,
}

/// One gallery of the family (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FamilyGallery {
    /// The seed it was drawn from.
    pub seed: u64,
    /// Its section's shape.
    pub shape: SectionShape,
    /// The section's width, mm.
    pub width_mm: u32,
    /// The section's height (box and arch; the circle's and the
    /// horseshoe's follow from the width), mm.
    pub height_mm: u32,
    /// The floor's depth below the sensors' height, mm.
    pub floor_mm: u32,
    /// The straight before the bend, mm.
    pub straight_mm: u32,
    /// The bend's turn, millidegrees (positive: left; 0: straight).
    pub bend_mdeg: i32,
    /// The bend's centreline radius, mm.
    pub bend_radius_mm: u32,
    /// The straight after the bend, mm.
    pub after_mm: u32,
    /// End walls at both ends of the centreline.
    pub end_walls: bool,
    /// The walls' roughness (amplitude), mm (0: smooth).
    pub rough_mm: u32,
    /// A niche, if any.
    pub niche: Option<Niche>,
    /// A pillar, if any.
    pub pillar: Option<Pillar>,
}

/// The seeds the registration was tuned on; [`REPORTED_SEEDS`] are kept
/// apart from them and are the ones the tests and docs/traverse.md report.
pub const TUNING_SEEDS: std::ops::Range<u64> = 1..20;
/// The seeds reported (never tuned on).
pub const REPORTED_SEEDS: std::ops::Range<u64> = 1000..1050;

/// SplitMix64's finaliser: consecutive seeds give unrelated generator
/// states (the generator's first draws of nearby states are alike).
fn mixed(seed: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl FamilyGallery {
    /// The gallery of `seed`.
    pub fn from_seed(seed: u64) -> FamilyGallery {
        let mut noise = Noise(mixed(seed) | 1);
        let mut u = || noise.uniform();
        let shape = match (u() * 4.0) as u32 {
            0 => SectionShape::Box,
            1 => SectionShape::Arch,
            2 => SectionShape::Circle,
            _ => SectionShape::Horseshoe,
        };
        let width_m = 3.0 + 3.0 * u();
        let height_m = match shape {
            SectionShape::Box | SectionShape::Arch => (0.75 + 0.5 * u()) * width_m,
            SectionShape::Circle => 0.95 * width_m,
            SectionShape::Horseshoe => 1.05 * width_m,
        }
        .clamp(3.0, 6.0);
        let bent = u() < 0.5;
        let bend_deg = if bent {
            (10.0 + 20.0 * u()) * if u() < 0.5 { 1.0 } else { -1.0 }
        } else {
            0.0
        };
        let straight_m = 20.0 + 20.0 * u();
        let after_m = if bent { 15.0 + 15.0 * u() } else { 0.0 };
        let end_walls = u() < 0.5;
        let rough_mm = if u() < 0.5 {
            0
        } else {
            (20.0 + 60.0 * u()) as u32
        };
        let length_m = straight_m
            + after_m
            + if bent {
                30.0 * bend_deg.abs().to_radians()
            } else {
                0.0
            };
        let niche = (u() < 0.4).then(|| Niche {
            chainage_mm: ((0.2 + 0.6 * u()) * length_m * 1000.0) as u32,
            length_mm: ((1.5 + 1.5 * u()) * 1000.0) as u32,
            depth_mm: ((0.8 + 0.8 * u()) * 1000.0) as u32,
            height_mm: ((2.0 + 0.6 * u()) * 1000.0) as u32,
            left: u() < 0.5,
        });
        let pillar = (u() < 0.25).then(|| Pillar {
            chainage_mm: ((0.2 + 0.6 * u()) * length_m * 1000.0) as u32,
            left_mm: ((u() - 0.5) * 0.3 * width_m * 1000.0) as i32,
            radius_mm: ((0.25 + 0.2 * u()) * 1000.0) as u32,
        });
        FamilyGallery {
            seed,
            shape,
            width_mm: (width_m * 1000.0) as u32,
            height_mm: (height_m * 1000.0) as u32,
            floor_mm: 1300,
            straight_mm: (straight_m * 1000.0) as u32,
            bend_mdeg: (bend_deg * 1000.0) as i32,
            bend_radius_mm: 30_000,
            after_mm: (after_m * 1000.0) as u32,
            end_walls,
            rough_mm,
            niche,
            pillar,
        }
    }

    /// A plain box gallery: `width` × `height` m, straight, smooth, no
    /// feature, `length` m long with or without end walls.
    pub fn plain_box(width_m: f64, height_m: f64, length_m: f64, end_walls: bool) -> FamilyGallery {
        FamilyGallery {
            seed: 0,
            shape: SectionShape::Box,
            width_mm: (width_m * 1000.0) as u32,
            height_mm: (height_m * 1000.0) as u32,
            floor_mm: 1300,
            straight_mm: (length_m * 1000.0) as u32,
            bend_mdeg: 0,
            bend_radius_mm: 30_000,
            after_mm: 0,
            end_walls,
            rough_mm: 0,
            niche: None,
            pillar: None,
        }
    }

    fn bend_rad(&self) -> f64 {
        (f64::from(self.bend_mdeg) / 1000.0).to_radians()
    }

    fn radius_m(&self) -> f64 {
        f64::from(self.bend_radius_mm) / 1000.0
    }

    fn straight_m(&self) -> f64 {
        f64::from(self.straight_mm) / 1000.0
    }

    /// The centreline's length, end to end, m.
    pub fn length_m(&self) -> f64 {
        self.straight_m()
            + self.radius_m() * self.bend_rad().abs()
            + f64::from(self.after_mm) / 1000.0
    }

    /// The centreline at chainage `s` (its straights run on past both
    /// ends): the point (z 0) and the unit heading.
    pub fn centreline_at(&self, s: f64) -> ([f64; 3], [f64; 3]) {
        let (l0, r, bend) = (self.straight_m(), self.radius_m(), self.bend_rad());
        if s <= l0 || bend == 0.0 {
            return ([s, 0.0, 0.0], [1.0, 0.0, 0.0]);
        }
        let side = bend.signum();
        let arc = r * bend.abs();
        let phi = ((s - l0) / r).min(bend.abs());
        let point = [l0 + r * phi.sin(), side * (r - r * phi.cos())];
        let heading = [phi.cos(), side * phi.sin()];
        let u = (s - l0 - arc).max(0.0);
        (
            [point[0] + u * heading[0], point[1] + u * heading[1], 0.0],
            [heading[0], heading[1], 0.0],
        )
    }

    /// The chainage and the signed offset to the left (m) of a horizontal
    /// position: the nearest part of the centreline.
    pub fn chainage_of(&self, x: f64, y: f64) -> (f64, f64) {
        let (l0, r, bend) = (self.straight_m(), self.radius_m(), self.bend_rad());
        if x <= l0 || bend == 0.0 {
            return (x, y);
        }
        let side = bend.signum();
        // Mirrored onto a left bend.
        let ym = side * y;
        let (dx, dy) = (x - l0, ym - r);
        let phi = dx.atan2(-dy);
        let b = bend.abs();
        if phi <= b {
            let rho = (dx * dx + dy * dy).sqrt();
            return (l0 + r * phi, side * (r - rho));
        }
        let (sin, cos) = b.sin_cos();
        let start = [l0 + r * sin, r - r * cos];
        let (px, py) = (x - start[0], ym - start[1]);
        (
            l0 + r * b + px * cos + py * sin,
            side * (-px * sin + py * cos),
        )
    }

    /// The section's signed distance, positive inside, at offset `n` to the
    /// left and height `h` above the floor (m).
    fn section(&self, n: f64, h: f64) -> f64 {
        let w = f64::from(self.width_mm) / 1000.0;
        let height = f64::from(self.height_mm) / 1000.0;
        let half = w / 2.0;
        let disc = |cz: f64, r: f64| r - (n * n + (h - cz) * (h - cz)).sqrt();
        match self.shape {
            SectionShape::Box => (half - n.abs()).min(h).min(height - h),
            SectionShape::Arch => {
                let spring = height - half;
                let lower = (half - n.abs()).min(h).min(spring + 0.01 - h);
                lower.max(disc(spring, half))
            }
            SectionShape::Circle => disc(0.9 * half, half).min(h),
            SectionShape::Horseshoe => {
                let centre = 0.55 * w;
                let lower = (0.4 * w - n.abs()).min(h).min(centre - h);
                disc(centre, half).max(lower).min(h)
            }
        }
    }

    /// Signed distance to the rock, positive in free space (approximately
    /// Euclidean).
    pub fn free_space_distance(&self, p: [f64; 3]) -> f64 {
        let [x, y, z] = p;
        let (s, n) = self.chainage_of(x, y);
        let floor = -f64::from(self.floor_mm) / 1000.0;
        let a = f64::from(self.rough_mm) / 1000.0;
        let n_rough = n + a * rough(s, z, 2.9) * n.signum();
        let h = z - floor - a * rough(s, n, 0.4);
        let mut d = self.section(n_rough, h);
        if let Some(ni) = self.niche {
            let c = f64::from(ni.chainage_mm) / 1000.0;
            let half_len = f64::from(ni.length_mm) / 2000.0;
            let side = if ni.left { n } else { -n };
            let reach = f64::from(self.width_mm) / 2000.0 + f64::from(ni.depth_mm) / 1000.0;
            let recess = (half_len - (s - c).abs())
                .min(reach - side)
                .min(side + 0.1)
                .min(z - floor)
                .min(floor + f64::from(ni.height_mm) / 1000.0 - z);
            d = d.max(recess);
        }
        if let Some(pi) = self.pillar {
            let c = f64::from(pi.chainage_mm) / 1000.0;
            let off = f64::from(pi.left_mm) / 1000.0;
            let r = f64::from(pi.radius_mm) / 1000.0;
            d = d.min(((s - c).powi(2) + (n - off).powi(2)).sqrt() - r);
        }
        if self.end_walls {
            d = d.min(s).min(self.length_m() - s);
        }
        d
    }

    /// The stations a surveyor scans it from: the first at 3 m, then
    /// 6–12 m apart while at least 3 m before the end, each with its yaw
    /// off the heading (±15°), tilts (±1.5°), an offset across (±0.5 m,
    /// within the section) and up (±0.05 m); a station that would stand
    /// within 0.5 m of rock (a pillar) stands on the centreline, or a metre
    /// on. Drawn from the gallery's seed.
    pub fn stations(&self) -> Vec<SimStation> {
        let mut noise = Noise(mixed(self.seed ^ 0x5DEE_CE66) | 1);
        let mut uniform = |half: f64| half * (2.0 * noise.uniform() - 1.0);
        let across_max = (f64::from(self.width_mm) / 2000.0 - 1.0).clamp(0.0, 0.5);
        let mut out = Vec::new();
        let mut s = 3.0;
        while s <= self.length_m() - 3.0 {
            let (p, heading) = self.centreline_at(s);
            let yaw_off = uniform(15.0);
            let yaw = heading[1].atan2(heading[0]).to_degrees() + yaw_off;
            let (pitch, roll) = (uniform(1.5), uniform(1.5));
            let across = uniform(across_max);
            let up = uniform(0.05);
            let left = [-heading[1], heading[0]];
            let mut position = [p[0] + across * left[0], p[1] + across * left[1], p[2] + up];
            if self.free_space_distance(position) < 0.5 {
                // Beside a pillar or a narrow section's wall: on the
                // centreline, or a metre on.
                position = p;
                if self.free_space_distance(position) < 0.5 {
                    s += 1.0;
                    continue;
                }
            }
            out.push(SimStation {
                pose: StationPose::from_yaw_pitch_roll(yaw, pitch, roll, position),
                chainage_m: s,
                yaw_off_deg: yaw_off,
            });
            s += 9.0 + uniform(3.0);
        }
        out
    }

    /// The part of its free space some station at `stations` sees (within
    /// the sensor's range, outside the base's blind cone of
    /// `base_cone_deg`, no rock between) where `inside` holds, in cells of
    /// `cell_m`, m³: what a traverse's model of those stations should hold
    /// there (see [`crate::sim::traverse::visible_volume_in`]).
    pub fn visible_volume_m3(
        &self,
        stations: &[StationPose],
        base_cone_deg: f64,
        cell_m: f64,
        inside: &dyn Fn([f64; 3]) -> bool,
    ) -> f64 {
        if stations.is_empty() {
            return 0.0;
        }
        // The box: the centreline from the sensor's range before the
        // first station to its range past the last (within the end walls
        // where there are some), the widest reach of the section, a niche
        // and the roughness aside.
        let chainage: Vec<f64> = stations
            .iter()
            .map(|s| self.chainage_of(s.translation[0], s.translation[1]).0)
            .collect();
        let reach = super::gallery::MAX_RANGE_M;
        let (mut from, mut to) = (
            chainage.iter().copied().fold(f64::INFINITY, f64::min) - reach,
            chainage.iter().copied().fold(f64::NEG_INFINITY, f64::max) + reach,
        );
        if self.end_walls {
            from = from.max(0.0);
            to = to.min(self.length_m());
        }
        let aside = f64::from(self.width_mm) / 2000.0
            + self.niche.map_or(0.0, |n| f64::from(n.depth_mm) / 1000.0)
            + f64::from(self.rough_mm) / 1000.0
            + 0.5;
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let steps = ((to - from) / 0.5).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let (p, _) = self.centreline_at(from + (to - from) * k as f64 / steps as f64);
            for a in 0..2 {
                lo[a] = lo[a].min(p[a] - aside);
                hi[a] = hi[a].max(p[a] + aside);
            }
        }
        let floor = f64::from(self.floor_mm) / 1000.0;
        // (A horseshoe's crown stands at 1.05 of its width.)
        let top = 1.1 * f64::from(self.height_mm.max(self.width_mm)) / 1000.0;
        let rough = f64::from(self.rough_mm) / 1000.0;
        lo[2] = -floor - rough - 0.5;
        hi[2] = -floor + top + rough + 0.5;
        super::traverse::visible_volume_in(
            &|p| self.free_space_distance(p),
            (lo, hi),
            stations,
            base_cone_deg,
            cell_m,
            inside,
        )
    }

    /// The scene to scan it with.
    pub fn scene(self) -> Scene {
        Scene::Family(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every seed gives a gallery the sensor stands in (free space at the
    /// stations, rock a few metres aside), within the family's ranges.
    #[test]
    fn seeds_give_galleries_in_the_family() {
        let mut shapes = std::collections::BTreeSet::new();
        for seed in TUNING_SEEDS.chain(REPORTED_SEEDS) {
            let g = FamilyGallery::from_seed(seed);
            assert!((3000..=6000).contains(&g.width_mm), "{g:?}");
            assert!(g.bend_mdeg.abs() <= 30_000, "{g:?}");
            shapes.insert(format!("{:?}", g.shape));
            let stations = g.stations();
            assert!(stations.len() >= 2, "{g:?}");
            for st in &stations {
                let d = g.free_space_distance(st.pose.translation);
                assert!(d > 0.3, "seed {seed}: a station in rock ({d} m)");
                let (s, n) = g.chainage_of(st.pose.translation[0], st.pose.translation[1]);
                assert!((s - st.chainage_m).abs() < 0.6 && n.abs() < 0.6, "{s} {n}");
            }
            for w in stations.windows(2) {
                let gap = w[1].chainage_m - w[0].chainage_m;
                // 6–12 m, and a metre or two more where a pillar moved one.
                assert!((6.0..=14.0).contains(&gap), "{gap}");
            }
        }
        assert_eq!(shapes.len(), 4, "{shapes:?}");
    }
}
