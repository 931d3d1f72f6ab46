//! One model of a placed traverse: each station's closed model cut to its
//! slab, sections along the traverse, volumes per slab and in all.
//!
//! **The line.** The traverse's centreline runs through the stations'
//! positions (station 0's frame), on past the first and the last by
//! [`ModelConfig::run_on_m`] along their end legs, corners cut by
//! [`ModelConfig::smoothing_rounds`] rounds of Chaikin's scheme (so a bend
//! is a curve, and the planes square to it turn smoothly). Each station's
//! *chainage* is its nearest point's arc length along it.
//!
//! **Slabs.** Station `k` owns the stretch between the planes square to
//! the line halfway (in chainage) to its neighbours; the first and the
//! last run on to the model's ends. Each station's model is closed in its
//! own frame ([`crate::survey::close::close_mesh`], gallery ends spanned)
//! and placed by its pose; its slab's volume is that closed model's between
//! the slab's planes ([`crate::survey::volume::volume_in_slab`]), its
//! sections are cut from it, and that closed model clipped to the slab's
//! planes and capped there ([`crate::survey::clip::clip_closed`]) is its
//! part of the joined model: every slab a closed solid, so the model is
//! closed and `oramg volume` / `oramg section` measure it as it is (the
//! caps of two neighbours lie in the same plane, facing each other; they
//! are marked synthetic).
//!
//! **Sections** every [`ModelConfig::step_m`] of chainage, square to the
//! line, each from the model of the station whose slab it lies in, with
//! that model's trust ([`crate::survey::section::StationTrust`]).

use nalgebra::{Isometry3, Point3};

use crate::survey::clip::{clip_closed, Clipped};
use crate::survey::close::{close_mesh, CloseConfig, CloseError, ClosedMesh};
use crate::survey::section::{cut, vertex_normals, Axis, Section, SectionError, StationTrust};
use crate::survey::vec3::{add, dot, norm, sub, unit, V3};
use crate::survey::volume::{volume_in_slab, VolumeError};

use super::Station;

/// Holes subtending up to this solid angle are filled in a traverse's
/// station models (the default closing caps those beyond 0.35 sr from the
/// sensor): the motor base's blind cone of 30° half-angle, 0.84 sr.
pub const BLIND_CONE_FILL_SR: f64 = 1.0;

/// How the joined model is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelConfig {
    /// Section spacing along the line, m.
    pub step_m: f64,
    /// How far the line runs on past the first and last stations, m.
    pub run_on_m: f64,
    /// Rounds of corner cutting of the line.
    pub smoothing_rounds: usize,
    /// How each station's mesh is closed (in its own frame; the sensor at
    /// its origin).
    pub close: CloseConfig,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            step_m: 0.5,
            run_on_m: 20.0,
            smoothing_rounds: 4,
            // The floor under a station (the motor base's blind cone,
            // 0.84 sr) is seen by its neighbours: filled across, not
            // capped from the sensor (which would cut a cone out of every
            // slab's floor).
            close: CloseConfig {
                max_hole_sr: BLIND_CONE_FILL_SR,
                ..CloseConfig::default()
            },
        }
    }
}

/// The most sections a model cuts (as `oramg section` allows).
pub const MAX_SECTIONS: usize = 100_000;

/// Why the model could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The stations and poses differ in number, or there are none.
    #[error("{stations} station mesh(es) and {poses} pose(s): a model needs one pose per station, and at least one")]
    Mismatch {
        /// Stations given.
        stations: usize,
        /// Poses given.
        poses: usize,
    },
    /// A setting is out of range.
    #[error("model setting {0} must be a positive finite number")]
    BadSetting(&'static str),
    /// The section step gives more than [`MAX_SECTIONS`] sections over the
    /// traverse's line.
    #[error("sections every {step_m} m over the traverse's {length_m:.1} m would be more than 100000: use a larger step")]
    TooManySections {
        /// The line's length, m.
        length_m: f64,
        /// The step asked for, m.
        step_m: f64,
    },
    /// A station's mesh could not be closed.
    #[error("closing station {station}'s mesh: {source}")]
    Close {
        /// The station.
        station: usize,
        /// Why.
        source: CloseError,
    },
    /// A slab's volume could not be measured.
    #[error("station {station}'s slab volume: {source}")]
    Volume {
        /// The station.
        station: usize,
        /// Why.
        source: VolumeError,
    },
    /// A section could not be cut.
    #[error("the section at chainage {chainage_m} m: {source}")]
    Section {
        /// Where.
        chainage_m: f64,
        /// Why.
        source: SectionError,
    },
}

/// A section of the traverse.
#[derive(Clone, Debug, PartialEq)]
pub struct TraverseSection {
    /// The section (its `station_m` is the chainage).
    pub section: Section,
    /// The station whose model it was cut from.
    pub station: usize,
    /// How far it can be trusted, from that model.
    pub trust: StationTrust,
}

/// One station's part of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Slab {
    /// Its station's chainage, m.
    pub chainage_m: f64,
    /// Where its slab begins and ends, m of chainage (the model's own ends
    /// for the first and last: ±∞).
    pub from_m: f64,
    /// See [`Slab::from_m`].
    pub to_m: f64,
    /// The slab's volume, m³.
    pub volume_m3: f64,
    /// The station's closed model, placed (station 0's frame).
    pub closed: ClosedMesh,
}

/// The joined model of a traverse.
#[derive(Clone, Debug, PartialEq)]
pub struct TraverseModel {
    /// The traverse's centreline (an [`Axis::Centreline`]).
    pub line: Axis,
    /// Each station's slab.
    pub slabs: Vec<Slab>,
    /// The sections along the line.
    pub sections: Vec<TraverseSection>,
    /// The joined model's vertices (station 0's frame).
    pub vertices: Vec<[f32; 3]>,
    /// Its triangles: every station's measured ones, then the synthetic
    /// ones, then those spanning gallery ends.
    pub triangles: Vec<[u32; 3]>,
    /// Triangles from this index on are synthetic.
    pub first_synthetic: usize,
    /// Triangles from this index on span gallery ends.
    pub first_gallery_end: usize,
    /// The station each triangle comes from.
    pub triangle_station: Vec<u32>,
}

impl TraverseModel {
    /// The volume of all slabs, m³.
    pub fn volume_m3(&self) -> f64 {
        self.slabs.iter().map(|s| s.volume_m3).sum()
    }
}

/// Chaikin's corner cutting, the ends kept.
fn chaikin(points: &[V3], rounds: usize) -> Vec<V3> {
    let mut line = points.to_vec();
    for _ in 0..rounds {
        if line.len() < 3 {
            break;
        }
        let mut next = vec![line[0]];
        for w in line.windows(2) {
            next.push(add(w[0].map(|c| 0.75 * c), w[1], 0.25));
            next.push(add(w[0].map(|c| 0.25 * c), w[1], 0.75));
        }
        next.push(line[line.len() - 1]);
        // The first and last halves of the end legs stay straight.
        next.remove(1);
        next.remove(next.len() - 2);
        line = next;
    }
    line
}

/// The arc length along `points` of the point of the polyline nearest `p`.
fn chainage_of(points: &[V3], p: V3) -> f64 {
    let (mut best, mut best_d, mut run) = (0.0, f64::INFINITY, 0.0);
    for w in points.windows(2) {
        let seg = sub(w[1], w[0]);
        let len = norm(seg);
        if len > 0.0 {
            let t = (dot(sub(p, w[0]), seg) / (len * len)).clamp(0.0, 1.0);
            let d = norm(sub(p, add(w[0], seg, t)));
            if d < best_d {
                (best, best_d) = (run + t * len, d);
            }
        }
        run += len;
    }
    best
}

/// The traverse's line through the station positions (see the module
/// documentation).
pub fn traverse_line(positions: &[V3], config: &ModelConfig) -> Result<Axis, SectionError> {
    let mut points: Vec<V3> = Vec::with_capacity(positions.len() + 2);
    for p in positions {
        if points.last().is_none_or(|q| norm(sub(*p, *q)) > 1e-6) {
            points.push(*p);
        }
    }
    if points.len() < 2 {
        return Err(SectionError::Axis(
            "a traverse's line needs at least two stations apart".into(),
        ));
    }
    let n = points.len();
    let first = unit(sub(points[0], points[1]));
    let last = unit(sub(points[n - 1], points[n - 2]));
    if let (Some(a), Some(b)) = (first, last) {
        let (start, end) = (points[0], points[n - 1]);
        points.insert(0, add(start, a, config.run_on_m));
        points.push(add(end, b, config.run_on_m));
    }
    Axis::centreline(&chaikin(&points, config.smoothing_rounds))
}

/// Joins a placed traverse into one model (see the module documentation):
/// `stations[k]` in its own frame, `poses[k]` its frame → station 0's.
pub fn build(
    stations: &[Station<'_>],
    poses: &[Isometry3<f64>],
    config: &ModelConfig,
) -> Result<TraverseModel, ModelError> {
    if stations.is_empty() || stations.len() != poses.len() {
        return Err(ModelError::Mismatch {
            stations: stations.len(),
            poses: poses.len(),
        });
    }
    for (name, v) in [("step_m", config.step_m), ("run_on_m", config.run_on_m)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ModelError::BadSetting(name));
        }
    }
    let positions: Vec<V3> = poses
        .iter()
        .map(|p| {
            let t = p.translation.vector;
            [t.x, t.y, t.z]
        })
        .collect();
    let line = if positions.len() >= 2 {
        traverse_line(&positions, config).map_err(|source| ModelError::Section {
            chainage_m: 0.0,
            source,
        })?
    } else {
        // One station: a line through it along its own x.
        let p = positions[0];
        let d = poses[0].rotation * nalgebra::Vector3::x();
        Axis::centreline(&[
            add(p, [d.x, d.y, 0.0], -config.run_on_m),
            add(p, [d.x, d.y, 0.0], config.run_on_m),
        ])
        .map_err(|source| ModelError::Section {
            chainage_m: 0.0,
            source,
        })?
    };
    let Axis::Centreline { points } = &line else {
        return Err(ModelError::Section {
            chainage_m: 0.0,
            source: SectionError::Axis("a traverse's line must be a centreline".into()),
        });
    };
    let length: f64 = points.windows(2).map(|w| norm(sub(w[1], w[0]))).sum();
    // Bounded before any station is closed: as `oramg section` bounds its
    // stations.
    let sections = length / config.step_m;
    if !(sections.is_finite() && sections <= MAX_SECTIONS as f64) {
        return Err(ModelError::TooManySections {
            length_m: length,
            step_m: config.step_m,
        });
    }
    let chainage: Vec<f64> = positions.iter().map(|p| chainage_of(points, *p)).collect();
    let n = stations.len();
    let bounds: Vec<f64> = (0..n.saturating_sub(1))
        .map(|k| 0.5 * (chainage[k] + chainage[k + 1]))
        .collect();
    let plane = |s: f64| {
        let (normal, point) = line.plane_at(s);
        (normal, dot(normal, point))
    };
    let mut slabs = Vec::with_capacity(n);
    for (k, (station, pose)) in stations.iter().zip(poses).enumerate() {
        let mut closed = close_mesh(station.vertices, station.triangles, &config.close)
            .map_err(|source| ModelError::Close { station: k, source })?;
        for v in &mut closed.vertices {
            let q = pose * Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            *v = [q.x as f32, q.y as f32, q.z as f32];
        }
        let from_m = if k == 0 {
            f64::NEG_INFINITY
        } else {
            bounds[k - 1]
        };
        let to_m = if k + 1 == n { f64::INFINITY } else { bounds[k] };
        let lower = from_m.is_finite().then(|| plane(from_m));
        let upper = to_m.is_finite().then(|| plane(to_m));
        let volume_m3 = volume_in_slab(&closed.vertices, &closed.triangles, lower, upper)
            .map_err(|source| ModelError::Volume { station: k, source })?;
        slabs.push(Slab {
            chainage_m: chainage[k],
            from_m,
            to_m,
            volume_m3,
            closed,
        });
    }
    // The sections, each from its slab's station.
    let mut sections = Vec::new();
    let normals: Vec<Vec<V3>> = slabs
        .iter()
        .map(|s| vertex_normals(&s.closed.vertices, &s.closed.triangles))
        .collect();
    let flags: Vec<(Vec<bool>, Vec<bool>)> = slabs
        .iter()
        .map(|s| (s.closed.synthetic_flags(), s.closed.gallery_end_flags()))
        .collect();
    let count = (length / config.step_m).floor() as usize;
    for i in 1..count {
        let s = i as f64 * config.step_m;
        let k = slabs
            .iter()
            .position(|slab| s >= slab.from_m && s < slab.to_m)
            .unwrap_or(n - 1);
        let c = &slabs[k].closed;
        let (normal, point) = line.plane_at(s);
        let section = cut(&c.vertices, &c.triangles, normal, point, s).map_err(|source| {
            ModelError::Section {
                chainage_m: s,
                source,
            }
        })?;
        if section.profiles.is_empty() {
            continue;
        }
        let trust = section.trust_with(
            &c.vertices,
            &c.triangles,
            Some(&flags[k].0),
            Some(&flags[k].1),
            &normals[k],
        );
        sections.push(TraverseSection {
            section,
            station: k,
            trust,
        });
    }
    // The joined model: each slab's closed model clipped to the slab's two
    // planes and capped there (`survey::clip`), so every slab is a closed
    // solid of its own and the model is closed: its volume is the slabs'.
    let mut vertices = Vec::new();
    let mut parts: [Vec<([u32; 3], u32)>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (k, slab) in slabs.iter().enumerate() {
        let c = &slab.closed;
        let lower = slab.from_m.is_finite().then(|| plane(slab.from_m));
        let upper = slab.to_m.is_finite().then(|| plane(slab.to_m));
        let mut piece = Clipped {
            vertices: c.vertices.clone(),
            triangles: c.triangles.clone(),
            origin: (0..c.triangles.len() as u32).map(Some).collect(),
        };
        for (normal, offset) in lower
            .into_iter()
            .chain(upper.map(|(n, o)| (n.map(|x| -x), -o)))
        {
            let cut = clip_closed(&piece.vertices, &piece.triangles, normal, offset);
            // Origins through both cuts: back to the station's triangles.
            let origin = cut
                .origin
                .iter()
                .map(|o| o.and_then(|t| piece.origin[t as usize]))
                .collect();
            piece = Clipped { origin, ..cut };
        }
        let base = vertices.len() as u32;
        for (tri, origin) in piece.triangles.iter().zip(&piece.origin) {
            let kind = match origin {
                // A cap where the slab was cut: synthetic surface.
                None => 1,
                Some(t) if *t as usize >= c.first_gallery_end => 2,
                Some(t) if *t as usize >= c.first_synthetic => 1,
                Some(_) => 0,
            };
            parts[kind].push((tri.map(|i| base + i), k as u32));
        }
        vertices.extend(piece.vertices);
    }
    let first_synthetic = parts[0].len();
    let first_gallery_end = first_synthetic + parts[1].len();
    let (triangles, triangle_station) = parts.into_iter().flatten().unzip();
    Ok(TraverseModel {
        line,
        slabs,
        sections,
        vertices,
        triangles,
        first_synthetic,
        first_gallery_end,
        triangle_station,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_runs_through_the_stations_and_on() {
        let stations = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 5.0, 0.0]];
        let line = traverse_line(&stations, &ModelConfig::default()).unwrap();
        let Axis::Centreline { points } = &line else {
            panic!()
        };
        // The ends run on 20 m straight along the end legs.
        assert!((points[0][0] + 20.0).abs() < 1e-9, "{:?}", points[0]);
        let c: Vec<f64> = stations.iter().map(|p| chainage_of(points, *p)).collect();
        assert!((c[0] - 20.0).abs() < 1e-6, "{c:?}");
        assert!(c[1] > c[0] + 9.5 && c[2] > c[1] + 10.0, "{c:?}");
        // The corner is cut: the middle station lies a little off the line.
        let (_, at) = line.plane_at(c[1]);
        let off = norm(sub(at, stations[1]));
        assert!(off > 0.01 && off < 1.0, "{off}");
    }
}
