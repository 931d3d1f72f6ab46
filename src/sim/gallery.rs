//! A procedural underground gallery with known ground truth, scanned by a
//! simulated rig and encoded as real legacy Ouster packets: the input of
//! `oramg demo` and of the end-to-end tests.
//!
//! The scene (world frame, Z up, lidar origin at the motor axis, 1.3 m above
//! the floor), [`Scene::Demo`]: a main drift along X (4 m wide, walls and
//! floor rough), a side drift branching off along +Y, a pillar, and the end
//! walls. Wet patches on the walls return nothing, and the motor base
//! blocks a cone straight down. Ranges get Gaussian noise and are rounded
//! to mm. [`Scene::OpenDrift`] is the main drift alone with no end within
//! the sensor's reach: its two openings are gallery ends, not holes.

use oramg_core::packet::{Profile, COLUMNS_PER_PACKET, STATUS_VALID};
use oramg_core::rig::ValidRig;

/// What the simulated rig scans.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Scene {
    /// The demo gallery: main drift, side drift, pillar, end walls at
    /// ±12 m, wet patches.
    #[default]
    Demo,
    /// The demo's main drift (the same rough walls, floor and ceiling)
    /// running on past the sensor's reach both ways: no end wall, no side
    /// drift, no pillar, no wet patches.
    OpenDrift,
    /// A straight gallery of flat, smooth walls, 4 m wide and 3 m high
    /// (floor 1.3 m below the sensor), end walls at ±12 m: its walls are
    /// seen at grazing angles far along, where chords cut the corners.
    FlatGallery,
    /// A circular tunnel of 2 m radius (its axis 0.2 m above the sensor),
    /// end walls at ±12 m.
    Tunnel,
    /// A room of flat walls, 10 × 8 m and 3 m high (floor 1.3 m below the
    /// sensor), with a round pillar of 0.6 m radius 2 m ahead of the
    /// sensor: the wall behind the pillar is in its shadow.
    PillarRoom,
    /// [`Scene::FlatGallery`] turned 30° about the vertical through the
    /// sensor: its axis is (cos 30°, sin 30°, 0), not a coordinate axis.
    TurnedGallery,
    /// A gallery of the flat gallery's section (4 m wide, 3 m high) curving
    /// left along an arc of [`CURVED_GALLERY_RADIUS_M`] about the vertical
    /// through (0, R, 0), the sensor on its centreline heading +X, end walls
    /// at ±12 m of arc: sections belong along its centreline.
    CurvedGallery,
    /// A drift of 111 m for traverses ([`crate::sim::traverse`]): straight
    /// for 50 m along +X, a bend of 40° to the left, straight on for 40 m,
    /// its section varying along it, rough walls, a 1 % grade, a side
    /// drift to −Y at 30 m, end walls at both ends.
    LongDrift,
    /// A gallery of the seeded family ([`crate::sim::family`]): its
    /// section, bend, roughness, features and end walls drawn from a seed.
    Family(crate::sim::family::FamilyGallery),
}

/// The radius of [`Scene::CurvedGallery`]'s centreline, m.
pub const CURVED_GALLERY_RADIUS_M: f64 = 20.0;
/// Half the arc length of [`Scene::CurvedGallery`]'s centreline, m.
pub const CURVED_GALLERY_HALF_ARC_M: f64 = 12.0;

/// The angle [`Scene::TurnedGallery`] is turned by, degrees.
pub const TURNED_GALLERY_DEG: f64 = 30.0;

/// The pillar of [`Scene::PillarRoom`]: its axis's (x, y) and radius, m.
pub const PILLAR_ROOM_PILLAR: ([f64; 2], f64) = ([2.0, 0.5], 0.6);

impl Scene {
    /// Signed distance to the rock, positive in free space (approximately
    /// Euclidean: the roughness is gentle).
    pub fn free_space_distance(self, p: [f64; 3]) -> f64 {
        let [x, y, z] = p;
        match self {
            Scene::FlatGallery => {
                return (2.0 - y.abs())
                    .min(z + 1.3)
                    .min(1.7 - z)
                    .min(12.0 - x.abs());
            }
            Scene::Tunnel => {
                let r = (y * y + (z - 0.2) * (z - 0.2)).sqrt();
                return (2.0 - r).min(12.0 - x.abs());
            }
            Scene::PillarRoom => {
                let ([px, py], radius) = PILLAR_ROOM_PILLAR;
                let pillar = ((x - px).powi(2) + (y - py).powi(2)).sqrt() - radius;
                return (5.0 - x.abs())
                    .min(4.0 - y.abs())
                    .min(z + 1.3)
                    .min(1.7 - z)
                    .min(pillar);
            }
            Scene::TurnedGallery => {
                // The flat gallery in its own frame: p turned back.
                let (sin, cos) = TURNED_GALLERY_DEG.to_radians().sin_cos();
                let along = cos * x + sin * y;
                let across = -sin * x + cos * y;
                return Scene::FlatGallery.free_space_distance([along, across, z]);
            }
            Scene::CurvedGallery => {
                let r = CURVED_GALLERY_RADIUS_M;
                let (dx, dy) = (x, y - r);
                let rho = (dx * dx + dy * dy).sqrt();
                // The angle about the centre from the sensor's side.
                let phi = dx.atan2(-dy);
                let half = CURVED_GALLERY_HALF_ARC_M / r;
                let to_end = rho * (half - phi.abs()).min(std::f64::consts::FRAC_PI_2).sin();
                return (2.0 - (rho - r).abs())
                    .min(z + 1.3)
                    .min(1.7 - z)
                    .min(to_end);
            }
            Scene::LongDrift => return crate::sim::traverse::free_space_distance(p),
            Scene::Family(g) => return g.free_space_distance(p),
            Scene::Demo | Scene::OpenDrift => {}
        }
        let floor = -1.3 + 0.05 * rough(x, y, 0.4);
        let ceiling = 2.1 + 0.06 * rough(x, y, 1.7) - 0.15 * (y / 2.0) * (y / 2.0);
        let half_width = 2.0 + 0.08 * rough(x, z, 2.9);
        let drift_section = (half_width - y.abs()).min(z - floor).min(ceiling - z);
        if self == Scene::OpenDrift {
            return drift_section;
        }
        let main = drift_section.min(12.0 - x.abs());
        let drift_half = 1.5 + 0.06 * rough(y, z, 4.1);
        let drift_ceiling = 1.9 + 0.05 * rough(x, y, 5.3);
        let drift = (drift_half - (x - 4.0).abs())
            .min(z - floor)
            .min(drift_ceiling - z)
            .min(10.0 - y)
            .min(y + 1.0);
        let pillar = ((x + 4.0).powi(2) + (y - 0.6).powi(2)).sqrt() - 0.5;
        main.max(drift).min(pillar)
    }

    /// Distance from `p` to the rock surface (first-order: SDF over its
    /// gradient's length).
    pub fn distance_to_surface(self, p: [f64; 3]) -> f64 {
        let h = 1e-4;
        let d = self.free_space_distance(p);
        let g = [0, 1, 2].map(|a| {
            let mut q = p;
            q[a] += h;
            (self.free_space_distance(q) - d) / h
        });
        let n = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        (d / n.max(1e-6)).abs()
    }

    /// Casts a ray from `o` along unit `d`; the distance to the first hit,
    /// if any within [`MAX_RANGE_M`].
    pub fn cast(self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        let at = |t: f64| [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
        let mut t = 0.0;
        for _ in 0..400 {
            let s = self.free_space_distance(at(t));
            if s < 1e-4 {
                // Refine by bisection between the last two steps.
                let (mut lo, mut hi) = ((t - 0.5).max(0.0), t);
                if self.free_space_distance(at(lo)) <= 0.0 {
                    return Some(t);
                }
                for _ in 0..40 {
                    let mid = 0.5 * (lo + hi);
                    if self.free_space_distance(at(mid)) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return Some(0.5 * (lo + hi));
            }
            t += (0.7 * s).max(1e-4);
            if t > MAX_RANGE_M {
                return None;
            }
        }
        None
    }

    /// The gallery's axis as built (unit, horizontal): stations are
    /// measured along it.
    pub fn axis(self) -> [f64; 3] {
        match self {
            Scene::TurnedGallery => {
                let (sin, cos) = TURNED_GALLERY_DEG.to_radians().sin_cos();
                [cos, sin, 0.0]
            }
            _ => [1.0, 0.0, 0.0],
        }
    }

    /// The centreline of a curved gallery, end wall to end wall, at the
    /// sensor's height, a point every 0.25 m of arc; `None` for straight
    /// ones (their axis is [`Scene::axis`]).
    pub fn centreline(self) -> Option<Vec<[f64; 3]>> {
        if self != Scene::CurvedGallery {
            return None;
        }
        let (r, half) = (CURVED_GALLERY_RADIUS_M, CURVED_GALLERY_HALF_ARC_M);
        let n = (2.0 * half / 0.25).round() as usize;
        Some(
            (0..=n)
                .map(|k| {
                    let phi = (-half + 2.0 * half * k as f64 / n as f64) / r;
                    [r * phi.sin(), r - r * phi.cos(), 0.0]
                })
                .collect(),
        )
    }

    /// The volume of the whole excavation (the rock's void), m³, in
    /// closed form where the scene has one (flat walls, circles); `None`
    /// for the rough galleries and the open drift, which has no end.
    pub fn rock_volume_m3(self) -> Option<f64> {
        use std::f64::consts::PI;
        match self {
            Scene::FlatGallery | Scene::TurnedGallery => Some(24.0 * 4.0 * 3.0),
            Scene::CurvedGallery => {
                // An annular sector of 2·half-arc / R radians, 3 m high.
                let r = CURVED_GALLERY_RADIUS_M;
                let angle = 2.0 * CURVED_GALLERY_HALF_ARC_M / r;
                Some(angle * ((r + 2.0).powi(2) - (r - 2.0).powi(2)) / 2.0 * 3.0)
            }
            Scene::Tunnel => Some(PI * 2.0 * 2.0 * 24.0),
            Scene::PillarRoom => {
                let (_, r) = PILLAR_ROOM_PILLAR;
                Some(10.0 * 8.0 * 3.0 - PI * r * r * 3.0)
            }
            Scene::Demo | Scene::OpenDrift | Scene::LongDrift | Scene::Family(_) => None,
        }
    }

    /// The wet patches (centre, radius), metres: hits within return nothing.
    fn wet_patches(self) -> &'static [([f64; 3], f64)] {
        match self {
            Scene::Demo => &WET,
            _ => &[],
        }
    }
}

/// How far the simulated sensor sees, m: a ray that hits nothing closer
/// returns nothing.
pub const MAX_RANGE_M: f64 = 40.0;

/// Parameters of the simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GalleryConfig {
    /// What is scanned.
    pub scene: Scene,
    /// Range noise standard deviation, mm.
    pub noise_mm: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Half-angle of the cone straight down blocked by the motor base, degrees.
    pub base_cone_deg: f64,
}

impl Default for GalleryConfig {
    fn default() -> Self {
        GalleryConfig {
            scene: Scene::Demo,
            noise_mm: 8.0,
            seed: 2026,
            base_cone_deg: 30.0,
        }
    }
}

/// Wet patches (centre, radius), metres: hits within return nothing.
const WET: [([f64; 3], f64); 5] = [
    ([6.0, -2.0, 0.2], 0.6),
    ([-7.0, 2.0, -0.4], 0.5),
    ([1.0, 2.0, 1.0], 0.4),
    ([-2.0, -1.0, -1.3], 0.5),
    ([4.0, 7.0, 0.0], 0.6),
];

pub(crate) fn rough(a: f64, b: f64, phase: f64) -> f64 {
    0.5 * (1.3 * a + 0.7 * b + phase).sin()
        + 0.3 * (3.1 * a - 2.3 * b + 2.0 * phase).sin()
        + 0.2 * (7.7 * a + 5.1 * b + 3.0 * phase).sin()
}

/// [`Scene::free_space_distance`] of the demo gallery.
pub fn free_space_distance(p: [f64; 3]) -> f64 {
    Scene::Demo.free_space_distance(p)
}

/// [`Scene::distance_to_surface`] of the demo gallery.
pub fn distance_to_surface(p: [f64; 3]) -> f64 {
    Scene::Demo.distance_to_surface(p)
}

/// [`Scene::cast`] in the demo gallery.
pub fn cast(o: [f64; 3], d: [f64; 3]) -> Option<f64> {
    Scene::Demo.cast(o, d)
}

/// xorshift64* with Box–Muller: reproducible noise (the ranges' here, the
/// IMU's in `sim::field`). The state must not be 0.
pub(crate) struct Noise(pub(crate) u64);

impl Noise {
    /// A uniform sample in (0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// A standard normal sample.
    pub(crate) fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A simulated scan: per donut, ranges and reflectivity `[column][beam]`.
#[derive(Clone, Debug)]
pub struct GalleryScan {
    /// Ranges of all donuts, `[donut][column][beam]`, mm (0: no return).
    pub ranges: Vec<u32>,
    /// Noise-free ranges (0 where the ray missed or was blanked), mm.
    pub true_ranges_mm: Vec<f64>,
    /// Reflectivity, same layout.
    pub reflectivity: Vec<u16>,
    /// Rays that returned nothing: wet patches.
    pub wet: u32,
    /// Rays blocked by the motor base.
    pub base: u32,
}

/// Scans the gallery with `rig` (its mounting and motor angles place each
/// beam; its ray model is Ouster's, beam-origin offset included).
pub fn scan(rig: &ValidRig, config: &GalleryConfig) -> GalleryScan {
    scan_from(rig, config, &StationPose::default())
}

/// Where a station's rig stands in the scene: the rotation taking the
/// rig's frame into the scene's (its columns are the rig's x, y, z axes in
/// the scene) and the rig's origin, metres. The default is the scene's own
/// frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StationPose {
    /// Rotation from the rig's frame into the scene's (row-major).
    pub rotation: [[f64; 3]; 3],
    /// The rig's origin in the scene, m.
    pub translation: [f64; 3],
}

impl Default for StationPose {
    fn default() -> Self {
        StationPose {
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.0; 3],
        }
    }
}

impl StationPose {
    /// A pose from yaw (about the scene's z), then pitch (about y) and
    /// roll (about x), degrees, at `translation`.
    pub fn from_yaw_pitch_roll(
        yaw_deg: f64,
        pitch_deg: f64,
        roll_deg: f64,
        translation: [f64; 3],
    ) -> Self {
        let (y, p, r) = (
            yaw_deg.to_radians(),
            pitch_deg.to_radians(),
            roll_deg.to_radians(),
        );
        let (cy, sy, cp, sp, cr, sr) = (y.cos(), y.sin(), p.cos(), p.sin(), r.cos(), r.sin());
        // R = Rz(yaw) · Ry(pitch) · Rx(roll).
        StationPose {
            rotation: [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ],
            translation,
        }
    }

    /// The same pose as a rigid transform (rig frame → scene), as the
    /// traverse's registration gives poses.
    pub fn isometry(&self) -> nalgebra::Isometry3<f64> {
        let r = self.rotation;
        let m = nalgebra::Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        );
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(nalgebra::Vector3::from(self.translation)),
            nalgebra::UnitQuaternion::from_matrix(&m),
        )
    }

    /// A point of the rig's frame in the scene.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        let t = self.translation;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2],
        ]
    }

    /// A direction of the rig's frame in the scene.
    pub fn rotate(&self, d: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [
            r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
            r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
            r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
        ]
    }
}

/// [`scan`] from a station standing at `pose` in the scene (a traverse's
/// stations): every ray leaves the rig's frame through the pose, the
/// ranges are the rig's own. The motor base's blind cone stays the rig's
/// (about its own down).
pub fn scan_from(rig: &ValidRig, config: &GalleryConfig, pose: &StationPose) -> GalleryScan {
    let n = rig.shape().points() as usize;
    let mut rays = vec![([0.0; 3], [0.0; 3]); n];
    oramg_core::geometry::for_each_world_ray(rig, |id, d, o| rays[id as usize] = (d, o));
    let mut noise = Noise(config.seed | 1);
    let mut out = GalleryScan {
        ranges: vec![0; n],
        true_ranges_mm: vec![0.0; n],
        reflectivity: vec![0; n],
        wet: 0,
        base: 0,
    };
    let base_cos = config.base_cone_deg.to_radians().cos();
    for (p, (dir, origin_mm)) in rays.into_iter().enumerate() {
        if -dir[2] > base_cos {
            out.base += 1;
            continue;
        }
        // Ouster's model: xyz = range · dir + origin, origin in mm.
        let o = pose.apply(origin_mm.map(|v| v / 1000.0));
        let dir = pose.rotate(dir);
        let Some(t) = config.scene.cast(o, dir) else {
            continue;
        };
        let hit = [o[0] + t * dir[0], o[1] + t * dir[1], o[2] + t * dir[2]];
        if config.scene.wet_patches().iter().any(|(c, r)| {
            (hit[0] - c[0]).powi(2) + (hit[1] - c[1]).powi(2) + (hit[2] - c[2]).powi(2) < r * r
        }) {
            out.wet += 1;
            continue;
        }
        let range_mm = t * 1000.0;
        let noisy = (range_mm + config.noise_mm * noise.gaussian()).round();
        out.true_ranges_mm[p] = range_mm;
        out.ranges[p] = noisy.clamp(1.0, 1_048_575.0) as u32;
        let shade = 60.0 + 40.0 * rough(hit[0], hit[1] + hit[2], 0.9) + 5.0 * noise.gaussian();
        out.reflectivity[p] = shade.clamp(0.0, 255.0) as u16;
    }
    out
}

/// Encodes one donut's image as legacy packets (16 pixels per column when
/// the rig has 16 beams, etc.) of frame `frame_id`.
pub fn encode_packets(
    ranges: &[u32],
    reflectivity: &[u16],
    columns: u32,
    beams: u32,
    frame_id: u16,
) -> Vec<Vec<u8>> {
    let pixels = beams as usize;
    // The layout's sizes, not a validated format: a pixel count no sensor
    // sends still gives packets, which the assembler then rejects.
    let layout = Profile::Legacy.layout();
    let column_bytes = layout.column_bytes(pixels);
    let ticks = 90_112 / columns;
    let mut packets = Vec::new();
    for first in (0..columns).step_by(16) {
        let mut b = vec![0u8; layout.packet_bytes(pixels, COLUMNS_PER_PACKET)];
        for k in 0..16u32 {
            let m = first + k;
            let at = k as usize * column_bytes;
            let ts = 1_000_000_000u64 + u64::from(frame_id) * 100_000_000 + u64::from(m) * 97_656;
            b[at..at + 8].copy_from_slice(&ts.to_le_bytes());
            b[at + 8..at + 10].copy_from_slice(&(m as u16).to_le_bytes());
            b[at + 10..at + 12].copy_from_slice(&frame_id.to_le_bytes());
            b[at + 12..at + 16].copy_from_slice(&(m * ticks).to_le_bytes());
            for px in 0..pixels {
                let i = (m as usize) * pixels + px;
                let o = at + 16 + 12 * px;
                b[o..o + 4].copy_from_slice(&ranges[i].to_le_bytes());
                b[o + 4..o + 6].copy_from_slice(&reflectivity[i].to_le_bytes());
            }
            let st = at + 16 + 12 * pixels;
            b[st..st + 4].copy_from_slice(&STATUS_VALID.to_le_bytes());
        }
        packets.push(b);
    }
    packets
}
