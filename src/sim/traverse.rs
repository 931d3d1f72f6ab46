//! A simulated traverse with known truth (issue 25): the long drift
//! ([`crate::sim::gallery::Scene::LongDrift`]) and the stations a surveyor
//! scans it from, each with its own unknown yaw, small tilts and an offset
//! from the centreline, and the truth the traverse is compared with (the
//! poses, the excavation's volume, its sections).
//!
//! **The drift** (world frame, Z up): a centreline along +X for
//! [`STRAIGHT_M`], a bend turning left by [`BEND_DEG`] on a radius of
//! [`BEND_RADIUS_M`], then straight on for [`FINAL_STRAIGHT_M`]; end walls
//! at both ends of the centreline. The section varies along it (half
//! width 2 ± 0.35 m, height 3.4 ± 0.3 m, periods of 37 m and 23 m), walls,
//! floor and roof are rough, the floor rises by [`GRADE`]. A side drift
//! 3 m wide branches off to the right (−Y) at chainage [`JUNCTION_M`] and
//! ends after [`SIDE_DRIFT_M`].

use super::gallery::{self, GalleryConfig, Noise, Scene, StationPose};

/// The first straight's length, m.
pub const STRAIGHT_M: f64 = 50.0;
/// The bend's centreline radius, m.
pub const BEND_RADIUS_M: f64 = 30.0;
/// The bend's turn (to the left), degrees.
pub const BEND_DEG: f64 = 40.0;
/// The straight after the bend, m.
pub const FINAL_STRAIGHT_M: f64 = 40.0;
/// Where the side drift branches off, m of chainage.
pub const JUNCTION_M: f64 = 30.0;
/// The side drift's length from the main drift's centreline, m.
pub const SIDE_DRIFT_M: f64 = 12.0;
/// The floor's rise per metre of chainage.
pub const GRADE: f64 = 0.01;

/// The centreline's length, end wall to end wall, m.
pub fn length_m() -> f64 {
    STRAIGHT_M + BEND_RADIUS_M * BEND_DEG.to_radians() + FINAL_STRAIGHT_M
}

/// The centreline at chainage `s` (at the sensors' height, z = the grade's
/// rise): the point and the unit heading (horizontal).
pub fn centreline_at(s: f64) -> ([f64; 3], [f64; 3]) {
    let (r, bend) = (BEND_RADIUS_M, BEND_DEG.to_radians());
    let z = GRADE * s;
    if s <= STRAIGHT_M {
        return ([s, 0.0, z], [1.0, 0.0, 0.0]);
    }
    let arc = r * bend;
    if s <= STRAIGHT_M + arc {
        let phi = (s - STRAIGHT_M) / r;
        return (
            [STRAIGHT_M + r * phi.sin(), r - r * phi.cos(), z],
            [phi.cos(), phi.sin(), 0.0],
        );
    }
    let u = s - STRAIGHT_M - arc;
    let (sin, cos) = bend.sin_cos();
    let start = [STRAIGHT_M + r * sin, r - r * cos];
    ([start[0] + u * cos, start[1] + u * sin, z], [cos, sin, 0.0])
}

/// The centreline's chainage and the signed offset to its left (m) of a
/// horizontal position: the nearest part of the centreline (the straight
/// before the bend, the arc, or the straight after), extended past its
/// ends.
pub fn chainage_of(x: f64, y: f64) -> (f64, f64) {
    let (r, bend) = (BEND_RADIUS_M, BEND_DEG.to_radians());
    if x <= STRAIGHT_M {
        return (x, y);
    }
    let (dx, dy) = (x - STRAIGHT_M, y - r);
    // The angle about the bend's centre, from its start.
    let phi = dx.atan2(-dy);
    if phi <= bend {
        let rho = (dx * dx + dy * dy).sqrt();
        return (STRAIGHT_M + r * phi, r - rho);
    }
    let (sin, cos) = bend.sin_cos();
    let start = [STRAIGHT_M + r * sin, r - r * cos];
    let (px, py) = (x - start[0], y - start[1]);
    (
        STRAIGHT_M + r * bend + px * cos + py * sin,
        -px * sin + py * cos,
    )
}

/// [`Scene::LongDrift`]'s signed distance to the rock, positive in free
/// space (approximately Euclidean).
pub(crate) fn free_space_distance(p: [f64; 3]) -> f64 {
    let [x, y, z] = p;
    let (s, n) = chainage_of(x, y);
    let rise = GRADE * s;
    let tau = std::f64::consts::TAU;
    let floor = rise - 1.3 + 0.05 * gallery::rough(s, n, 0.4);
    let ceiling =
        rise + 2.1 + 0.3 * (tau * s / 23.0 + 1.0).sin() + 0.06 * gallery::rough(s, n, 1.7)
            - 0.15 * (n / 2.0) * (n / 2.0);
    let half_width = 2.0 + 0.35 * (tau * s / 37.0).sin() + 0.08 * gallery::rough(s, z - rise, 2.9);
    let main = (half_width - n.abs())
        .min(z - floor)
        .min(ceiling - z)
        .min(s)
        .min(length_m() - s);
    // The side drift: along −Y from the main drift at x = JUNCTION_M.
    let (along, across) = (-y, x - JUNCTION_M);
    let side_rise = GRADE * JUNCTION_M;
    let side_floor = side_rise - 1.3 + 0.05 * gallery::rough(x, y, 0.4);
    let side_ceiling = side_rise + 1.9 + 0.05 * gallery::rough(x, y, 5.3);
    let side = (1.5 + 0.06 * gallery::rough(along, z, 4.1) - across.abs())
        .min(z - side_floor)
        .min(side_ceiling - z)
        .min(SIDE_DRIFT_M - along)
        .min(along + 1.0);
    main.max(side)
}

/// The box [`Scene::LongDrift`]'s free space lies in, m.
pub fn free_box() -> ([f64; 3], [f64; 3]) {
    let (end, _) = centreline_at(length_m());
    (
        [-0.5, -SIDE_DRIFT_M - 0.5, -1.5],
        [end[0] + 3.0, end[1] + 3.0, end[2] + 2.6],
    )
}

/// The excavation's volume (all of the long drift's free space), m³: its
/// box in blocks of 0.8 m, a block wholly in free space or rock (its
/// centre's distance beyond its half-diagonal) counted whole or not at
/// all, the others in cells of `cell_m` each counting the free share
/// `½ + d / cell` (clamped) of its centre's distance `d`.
pub fn excavation_volume_m3(cell_m: f64) -> f64 {
    excavation_volume_where(cell_m, &|_| true)
}

/// [`excavation_volume_m3`] of the part where `inside` holds (tested at
/// each cell's centre; a block is counted whole only where it holds at
/// all eight corners and the centre, and left out where it holds at none
/// of them: `inside` should be an intersection of half-spaces, a slab),
/// m³.
pub fn excavation_volume_where(cell_m: f64, inside: &dyn Fn([f64; 3]) -> bool) -> f64 {
    let (lo, hi) = free_box();
    let block = 0.8;
    let cells = (block / cell_m).round().max(1.0) as usize;
    let cell = block / cells as f64;
    let half_diagonal = block * 3f64.sqrt() / 2.0;
    let counts = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / block).ceil() as usize);
    let mut volume = 0.0;
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for k in 0..counts[2] {
                let corner = [
                    lo[0] + i as f64 * block,
                    lo[1] + j as f64 * block,
                    lo[2] + k as f64 * block,
                ];
                let centre = corner.map(|c| c + block / 2.0);
                let d = free_space_distance(centre);
                let corners_inside = (0..8).all(|m| {
                    inside([0, 1, 2].map(|a| corner[a] + block * f64::from((m >> a) & 1)))
                }) && inside(centre);
                // Neither the corners nor the centre inside: the block is
                // left out (for the half-spaces of a slab, a block whose
                // corners are all beyond one plane is wholly beyond it).
                let corners_outside = !(0..8).any(|m| {
                    inside([0, 1, 2].map(|a| corner[a] + block * f64::from((m >> a) & 1)))
                }) && !inside(centre);
                if corners_outside {
                    continue;
                }
                if d > 1.2 * half_diagonal && corners_inside {
                    volume += block * block * block;
                    continue;
                }
                if d < -1.2 * half_diagonal {
                    continue;
                }
                let mut free = 0.0;
                for a in 0..cells {
                    for b in 0..cells {
                        for c in 0..cells {
                            let p = [
                                corner[0] + (a as f64 + 0.5) * cell,
                                corner[1] + (b as f64 + 0.5) * cell,
                                corner[2] + (c as f64 + 0.5) * cell,
                            ];
                            if inside(p) {
                                free += (0.5 + free_space_distance(p) / cell).clamp(0.0, 1.0);
                            }
                        }
                    }
                }
                volume += free * cell * cell * cell;
            }
        }
    }
    volume
}

/// Whether a station at `pose` sees the free-space point `p` of the long
/// drift: within [`gallery::MAX_RANGE_M`], outside the motor base's blind
/// cone of `base_cone_deg` about the rig's own down, and no rock between
/// (sphere tracing; a point within 0.15 m of where the trace stops counts
/// as reached, so cells at the walls are seen from where their surface is).
pub fn seen_from(pose: &StationPose, base_cone_deg: f64, p: [f64; 3]) -> bool {
    seen_in(&free_space_distance, pose, base_cone_deg, p)
}

/// [`seen_from`] in any scene whose free space is `free` (its signed
/// distance to the rock, positive in free space).
pub fn seen_in(
    free: &dyn Fn([f64; 3]) -> f64,
    pose: &StationPose,
    base_cone_deg: f64,
    p: [f64; 3],
) -> bool {
    let o = pose.translation;
    let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if len > gallery::MAX_RANGE_M {
        return false;
    }
    if len < 1e-9 {
        return true;
    }
    let u = d.map(|c| c / len);
    // The rig's down in the scene is −(its z axis): the rotation's third
    // column.
    let r = &pose.rotation;
    let down = [-r[0][2], -r[1][2], -r[2][2]];
    if u[0] * down[0] + u[1] * down[1] + u[2] * down[2] > base_cone_deg.to_radians().cos() {
        return false;
    }
    let mut t = 0.0;
    for _ in 0..2000 {
        if len - t < 0.15 {
            return true;
        }
        let s = free([o[0] + t * u[0], o[1] + t * u[1], o[2] + t * u[2]]);
        if s < 1e-3 {
            return false;
        }
        t += 0.9 * s;
    }
    false
}

/// The part of the long drift's free space that some station sees
/// ([`seen_from`]) and where `inside` holds, m³: cells of `cell_m`, each
/// counting its centre's free share (as [`excavation_volume_where`]) where
/// a station sees the centre (the nearest stations tried first).
pub fn visible_volume_m3(
    stations: &[StationPose],
    base_cone_deg: f64,
    cell_m: f64,
    inside: &dyn Fn([f64; 3]) -> bool,
) -> f64 {
    visible_volume_in(
        &free_space_distance,
        free_box(),
        stations,
        base_cone_deg,
        cell_m,
        inside,
    )
}

/// [`visible_volume_m3`] in any scene: its free space `free` (signed
/// distance, positive in free space) within the box `(lo, hi)`, m³.
pub fn visible_volume_in(
    free: &dyn Fn([f64; 3]) -> f64,
    (lo, hi): ([f64; 3], [f64; 3]),
    stations: &[StationPose],
    base_cone_deg: f64,
    cell_m: f64,
    inside: &dyn Fn([f64; 3]) -> bool,
) -> f64 {
    let counts = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell_m).ceil() as usize);
    let mut volume = 0.0;
    let mut order: Vec<usize> = (0..stations.len()).collect();
    for i in 0..counts[0] {
        let x = lo[0] + (i as f64 + 0.5) * cell_m;
        for j in 0..counts[1] {
            let y = lo[1] + (j as f64 + 0.5) * cell_m;
            // A column far from the free space is skipped whole.
            if free([x, y, 0.5 * (lo[2] + hi[2])]) < -(hi[2] - lo[2]) {
                continue;
            }
            order.sort_by(|&a, &b| {
                let d = |k: usize| {
                    let t = stations[k].translation;
                    (t[0] - x).powi(2) + (t[1] - y).powi(2)
                };
                d(a).total_cmp(&d(b))
            });
            for k in 0..counts[2] {
                let p = [x, y, lo[2] + (k as f64 + 0.5) * cell_m];
                let share = (0.5 + free(p) / cell_m).clamp(0.0, 1.0);
                if share <= 0.0 || !inside(p) {
                    continue;
                }
                if order
                    .iter()
                    .any(|&s| seen_in(free, &stations[s], base_cone_deg, p))
                {
                    volume += share * cell_m * cell_m * cell_m;
                }
            }
        }
    }
    volume
}

/// The area of the long drift's free space cut by the plane through
/// `point` with unit `normal`, within `reach` metres of `point`, m²: rays
/// in the plane every 0.5° about `point`, each's free stretches.
pub fn section_area_m2(normal: [f64; 3], point: [f64; 3], reach: f64) -> f64 {
    let (w, h) = crate::survey::section::plane_frame(normal);
    let rays = 720;
    let dpsi = std::f64::consts::TAU / rays as f64;
    let mut area = 0.0;
    for k in 0..rays {
        let psi = (k as f64 + 0.5) * dpsi;
        let (s, c) = psi.sin_cos();
        let e = [0, 1, 2].map(|a| w[a] * c + h[a] * s);
        for (t0, t1) in crate::survey::truth::free_intervals(Scene::LongDrift, point, e, reach) {
            area += 0.5 * (t1 * t1 - t0 * t0) * dpsi;
        }
    }
    area
}

/// How the simulated stations stand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraverseSimConfig {
    /// The first station's chainage, m.
    pub first_m: f64,
    /// Stations are spaced uniformly at random within this range, m.
    pub spacing_m: (f64, f64),
    /// No station beyond this chainage from the far end wall, m.
    pub last_clearance_m: f64,
    /// Each station's yaw off the gallery's heading: uniform within ±, degrees.
    pub yaw_deg: f64,
    /// Roll and pitch: uniform within ±, degrees.
    pub tilt_deg: f64,
    /// Offset from the centreline, across and up: uniform within ±, m.
    pub offset_m: f64,
    /// Seed of the stations' placement (the scans' noise has its own).
    pub seed: u64,
}

impl Default for TraverseSimConfig {
    /// Stations 8–12 m apart from 3 m to at least 3 m before the far end,
    /// yaw ±15°, tilts ±1.5°, offsets ±0.3 m across (±0.05 m up).
    fn default() -> Self {
        TraverseSimConfig {
            first_m: 3.0,
            spacing_m: (8.0, 12.0),
            last_clearance_m: 3.0,
            yaw_deg: 15.0,
            tilt_deg: 1.5,
            offset_m: 0.3,
            seed: 25,
        }
    }
}

/// A simulated station: its true pose in the drift and its chainage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimStation {
    /// The rig's pose in the drift's frame (the truth).
    pub pose: StationPose,
    /// Its chainage along the centreline, m.
    pub chainage_m: f64,
    /// Its yaw off the gallery's heading there, degrees.
    pub yaw_off_deg: f64,
}

/// The stations of a traverse of the long drift (see [`TraverseSimConfig`]).
pub fn stations(config: &TraverseSimConfig) -> Vec<SimStation> {
    let mut noise = Noise(config.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut uniform = |half: f64| half * (2.0 * noise.uniform() - 1.0);
    let (lo, hi) = config.spacing_m;
    let end = length_m() - config.last_clearance_m;
    let mut out = Vec::new();
    let mut s = config.first_m;
    while s <= end {
        let (p, heading) = centreline_at(s);
        let yaw_off = uniform(config.yaw_deg);
        let yaw = heading[1].atan2(heading[0]).to_degrees() + yaw_off;
        let (pitch, roll) = (uniform(config.tilt_deg), uniform(config.tilt_deg));
        let across = uniform(config.offset_m);
        let up = uniform(config.offset_m / 6.0);
        let left = [-heading[1], heading[0]];
        let position = [p[0] + across * left[0], p[1] + across * left[1], p[2] + up];
        out.push(SimStation {
            pose: StationPose::from_yaw_pitch_roll(yaw, pitch, roll, position),
            chainage_m: s,
            yaw_off_deg: yaw_off,
        });
        s += lo + (hi - lo) * (0.5 + uniform(0.5));
    }
    out
}

/// The gallery configuration a traverse's station `k` is scanned with:
/// the long drift, `noise_mm`, each station its own noise seed.
pub fn station_gallery(noise_mm: f64, seed: u64, k: usize) -> GalleryConfig {
    GalleryConfig {
        scene: Scene::LongDrift,
        noise_mm,
        seed: seed.wrapping_add(1000 * k as u64 + 1),
        ..GalleryConfig::default()
    }
}

/// A station's scan as a recording: its donuts' frames one after the
/// other (legacy packets, 10 frames a second, frame ids from 1), each
/// packet a datagram to `lidar_port` — what `oramg mesh` meshes with the
/// rig's motor angles (no `--motor`).
pub fn station_datagrams(
    rig: &oramg_core::rig::ValidRig,
    scan: &gallery::GalleryScan,
    lidar_port: u16,
) -> Vec<crate::io::pcap::Datagram> {
    let (columns, beams) = (rig.columns(), rig.beams());
    let per_donut = (columns * beams) as usize;
    let mut out = Vec::new();
    // 2026-12-24 00:00 UTC, in ns.
    let start_ns: u64 = 1_798_070_400_000_000_000;
    for d in 0..rig.donuts() as usize {
        let span = d * per_donut..(d + 1) * per_donut;
        let packets = gallery::encode_packets(
            &scan.ranges[span.clone()],
            &scan.reflectivity[span],
            columns,
            beams,
            1 + d as u16,
        );
        let count = packets.len().max(1) as u64;
        for (i, payload) in packets.into_iter().enumerate() {
            out.push(crate::io::pcap::Datagram {
                timestamp_ns: start_ns + d as u64 * 100_000_000 + i as u64 * 100_000_000 / count,
                src_port: lidar_port,
                dst_port: lidar_port,
                payload,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centreline_and_its_chainage_agree() {
        for s in [1.0, 10.0, 49.9, 50.1, 60.0, 70.0, 70.9, 71.0, 90.0, 110.0] {
            let (p, heading) = centreline_at(s);
            for off in [-2.0, 0.0, 1.5] {
                let left = [-heading[1], heading[0]];
                let (x, y) = (p[0] + off * left[0], p[1] + off * left[1]);
                let (cs, n) = chainage_of(x, y);
                assert!((cs - s).abs() < 1e-9, "{s} {off}: {cs}");
                assert!((n - off).abs() < 1e-9, "{s} {off}: {n}");
            }
            assert!(
                free_space_distance(p) > 0.5,
                "{s}: {}",
                free_space_distance(p)
            );
        }
        assert!((length_m() - 110.943_951).abs() < 1e-5, "{}", length_m());
        // End walls and the side drift.
        assert!(free_space_distance([-0.2, 0.0, 0.0]) < 0.0);
        let (end, _) = centreline_at(length_m() + 0.2);
        assert!(free_space_distance(end) < 0.0);
        assert!(free_space_distance([JUNCTION_M, -8.0, 0.3]) > 0.5);
        assert!(free_space_distance([JUNCTION_M, -12.5, 0.3]) < 0.0);
        assert!(free_space_distance([JUNCTION_M + 6.0, -8.0, 0.3]) < 0.0);
    }

    #[test]
    fn stations_run_the_length_of_the_drift() {
        let s = stations(&TraverseSimConfig::default());
        assert!(s.len() >= 10, "{}", s.len());
        for w in s.windows(2) {
            let step = w[1].chainage_m - w[0].chainage_m;
            assert!((8.0..=12.0).contains(&step), "{step}");
        }
        let last = s.last().unwrap().chainage_m;
        assert!(last - s[0].chainage_m >= 90.0, "{last}");
        assert!(s.iter().all(|t| t.yaw_off_deg.abs() <= 15.0));
        assert!(s.iter().any(|t| t.yaw_off_deg.abs() > 7.0));
    }
}
