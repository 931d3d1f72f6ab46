//! Cross-sections of a closed model: the planes perpendicular to the
//! gallery's axis, every `step` metres, cut the model into closed
//! profiles, each with its area, perimeter, width and height.
//!
//! **Axis.** `x`, `y`, `z`, the principal axis of the vertices (the
//! eigenvector of their covariance with the largest eigenvalue, in f64, by
//! Jacobi rotations; its sign makes the largest component positive), or a
//! centreline polyline (station = arc length along it; the plane at a
//! station is perpendicular to the segment it lies on). Stations of a
//! straight axis are measured from the sensor origin (`direction · x`).
//!
//! **Profiles.** A triangle whose corners lie on both sides of the plane
//! (a corner exactly on the plane counts as above it, so every crossing is
//! on an edge's interior or at its upper end and is found once) gives one
//! segment, from the edge it crosses downwards to the edge it crosses
//! upwards in its own winding. The triangle across that edge winds it the
//! other way, so its segment starts where this one ends: in a closed,
//! consistently oriented mesh the segments chain into closed profiles, each
//! crossing point computed from its edge alone (the same bits from both
//! triangles). A profile's signed area (shoelace in the plane's 2D frame)
//! is positive for an outer boundary and negative for a hole in the
//! section; a station's area is their sum.
//!
//! **Plane frame.** `height` runs along the world's up (Z) projected into
//! the plane, `width` along `height × normal`; for a vertical axis, width
//! is X and height is Y.

use crate::survey::volume::{check_closed, VolumeError};

use super::vec3::{add, cross, dot, norm, sub, unit, widen, V3};

/// Why sections could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SectionError {
    /// The model is not closed, or inconsistent.
    #[error(transparent)]
    Volume(#[from] VolumeError),
    /// The axis could not be defined (no vertices, all in one point, a
    /// centreline of fewer than two distinct points).
    #[error("the section axis is undefined: {0}")]
    Axis(String),
    /// The step between stations is not a positive finite number.
    #[error("the station step must be a finite number above 0, not {0}")]
    BadStep(f64),
    /// More stations than this would be made.
    #[error(
        "{0} stations is too many (at most 100000, with station numbers below 9e15): \
         choose a larger --every"
    )]
    TooManyStations(u64),
    /// A centreline's stations would test more triangles than
    /// [`MAX_CENTRELINE_TESTS`] (each plane of a centreline is tested
    /// against every triangle; a straight axis sweeps instead).
    #[error(
        "{stations} stations of the centreline meet the model, each tested against its \
         {triangles} triangles: more than {MAX_CENTRELINE_TESTS:.0e} tests (a centreline \
         that zigzags, or a step too small); choose a larger --every, a smoother centreline \
         or a straight axis"
    )]
    TooMuchWork {
        /// Stations whose plane meets the model's bounding box.
        stations: u64,
        /// Triangles of the model.
        triangles: u64,
    },
    /// The sections would hold more profile points than
    /// [`MAX_SECTION_POINTS`].
    #[error(
        "the sections reached {points} profile points by station {station_m} m (at most \
         {MAX_SECTION_POINTS}: a centreline that zigzags through the model cuts it again and \
         again); choose a larger --every or a smoother centreline"
    )]
    TooLarge {
        /// Profile points when the limit was passed.
        points: usize,
        /// The station that passed it.
        station_m: f64,
    },
    /// A chain of segments did not close (the mesh is not a closed
    /// manifold after all).
    #[error("a section profile at station {0} m does not close")]
    Broken(f64),
}

/// The line stations are measured along.
#[derive(Clone, Debug, PartialEq)]
pub enum Axis {
    /// A straight axis: stations `direction · (x − origin)`.
    Straight {
        /// Unit direction.
        direction: V3,
        /// Where station 0 is.
        origin: V3,
        /// How it was chosen (for reports).
        name: String,
    },
    /// A centreline: stations are arc lengths along the polyline.
    Centreline {
        /// The polyline's points (consecutive duplicates removed).
        points: Vec<V3>,
    },
}

impl Axis {
    /// A coordinate axis through the origin (0 = X, 1 = Y, 2 = Z).
    pub fn coordinate(k: usize) -> Axis {
        let mut direction = [0.0; 3];
        direction[k.min(2)] = 1.0;
        Axis::Straight {
            direction,
            origin: [0.0; 3],
            name: ["x", "y", "z"][k.min(2)].into(),
        }
    }

    /// The principal axis of `vertices`, through the origin.
    pub fn principal(vertices: &[[f32; 3]]) -> Result<Axis, SectionError> {
        if vertices.is_empty() {
            return Err(SectionError::Axis("the mesh has no vertices".into()));
        }
        let n = vertices.len() as f64;
        let mut mean = [0.0; 3];
        for v in vertices {
            mean = add(mean, widen(*v), 1.0);
        }
        let mean = mean.map(|c| c / n);
        let mut cov = [[0.0f64; 3]; 3];
        for v in vertices {
            let d = sub(widen(*v), mean);
            for (i, row) in cov.iter_mut().enumerate() {
                for (j, c) in row.iter_mut().enumerate() {
                    *c += d[i] * d[j];
                }
            }
        }
        let (values, vectors) = jacobi_eigen(cov);
        let k = (0..3)
            .max_by(|&a, &b| values[a].total_cmp(&values[b]))
            .unwrap_or(0);
        if values[k] <= 0.0 {
            return Err(SectionError::Axis(
                "the vertices do not spread along any direction".into(),
            ));
        }
        let mut d = [vectors[0][k], vectors[1][k], vectors[2][k]];
        let big = (0..3)
            .max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()))
            .unwrap_or(0);
        if d[big] < 0.0 {
            d = d.map(|c| -c);
        }
        let d = unit(d).ok_or_else(|| SectionError::Axis("no principal direction".into()))?;
        Ok(Axis::Straight {
            direction: d,
            origin: [0.0; 3],
            name: "principal axis of the vertices".into(),
        })
    }

    /// A centreline through `points`.
    pub fn centreline(points: &[V3]) -> Result<Axis, SectionError> {
        let mut kept: Vec<V3> = Vec::new();
        for p in points {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(SectionError::Axis(
                    "a centreline point is not finite".into(),
                ));
            }
            if kept.last().is_none_or(|q| norm(sub(*p, *q)) > 0.0) {
                kept.push(*p);
            }
        }
        if kept.len() < 2 {
            return Err(SectionError::Axis(
                "a centreline needs at least two distinct points".into(),
            ));
        }
        Ok(Axis::Centreline { points: kept })
    }

    /// A centreline fitted to a closed model of a gallery (`--axis fit`):
    /// stations every [`FIT_STEP_M`] along the principal axis, each's
    /// profile's area centroid (the largest profile first; then the one
    /// nearest the line), the first and last dropped (end walls cut at a
    /// grazing angle), a moving average over [`FIT_WINDOW`] of them, the
    /// ends run on by a step along their tangents; then again along that
    /// line, [`FIT_ROUNDS`] times, so the planes end up perpendicular to
    /// the gallery. For a curved gallery; a side drift or a chamber pulls
    /// the line towards itself where it opens (the principal axis, `auto`,
    /// is the better choice for a straight drift with branches).
    pub fn fitted(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Result<Axis, SectionError> {
        let mut axis = Axis::principal(vertices)?;
        for round in 0..FIT_ROUNDS {
            let cuts = sections(vertices, triangles, &axis, FIT_STEP_M)?;
            let mut centres: Vec<V3> = cuts
                .iter()
                .filter_map(|s| {
                    let centroid = |p: &Profile| {
                        let c = area_centroid(&p.points_2d)?;
                        Some(add(add(s.point, s.width_dir, c[0]), s.height_dir, c[1]))
                    };
                    if round == 0 {
                        s.profiles
                            .iter()
                            .max_by(|a, b| a.area_m2.total_cmp(&b.area_m2))
                            .and_then(centroid)
                    } else {
                        s.profiles
                            .iter()
                            .filter(|p| p.area_m2 > 0.0)
                            .filter_map(centroid)
                            .min_by(|a, b| {
                                norm(sub(*a, s.point)).total_cmp(&norm(sub(*b, s.point)))
                            })
                    }
                })
                .collect();
            if centres.len() < 2 + 3 {
                return Err(SectionError::Axis(format!(
                    "a centreline needs at least 5 stations {FIT_STEP_M} m apart to fit; the model gives {}",
                    centres.len()
                )));
            }
            centres = centres[1..centres.len() - 1].to_vec();
            let half = FIT_WINDOW / 2;
            let mut line: Vec<V3> = (0..centres.len())
                .map(|k| {
                    // Symmetric about k (narrower at the ends), so the
                    // ends are not pulled inwards.
                    let w = half.min(k).min(centres.len() - 1 - k);
                    let (a, b) = (k - w, k + w);
                    let mut sum = [0.0; 3];
                    for c in &centres[a..=b] {
                        sum = add(sum, *c, 1.0);
                    }
                    sum.map(|c| c / (b - a + 1) as f64)
                })
                .collect();
            let n = line.len();
            // Run on along the end tangents past the model's farthest
            // vertex that way, so the next round's stations cover it all.
            let beyond = |end: V3, d: V3| {
                vertices
                    .iter()
                    .map(|v| dot(sub(widen(*v), end), d))
                    .fold(0.0, f64::max)
            };
            if let (Some(d0), Some(d1)) = (
                unit(sub(line[0], line[1])),
                unit(sub(line[n - 1], line[n - 2])),
            ) {
                let (first, last) = (line[0], line[n - 1]);
                line.insert(0, add(first, d0, beyond(first, d0) + FIT_STEP_M));
                line.push(add(last, d1, beyond(last, d1) + FIT_STEP_M));
            }
            axis = Axis::centreline(&line)?;
        }
        Ok(axis)
    }

    /// The station range the vertices cover: `(first, last)` metres.
    pub fn extent(&self, vertices: &[[f32; 3]]) -> (f64, f64) {
        match self {
            Axis::Straight {
                direction, origin, ..
            } => {
                let mut lo = f64::INFINITY;
                let mut hi = f64::NEG_INFINITY;
                for v in vertices {
                    let s = dot(*direction, sub(widen(*v), *origin));
                    lo = lo.min(s);
                    hi = hi.max(s);
                }
                (lo, hi)
            }
            Axis::Centreline { points } => (0.0, polyline_length(points)),
        }
    }

    /// The plane at station `s`: `(unit normal, a point on it)`.
    pub fn plane_at(&self, s: f64) -> (V3, V3) {
        match self {
            Axis::Straight {
                direction, origin, ..
            } => (*direction, add(*origin, *direction, s)),
            Axis::Centreline { points } => {
                let mut left = s.max(0.0);
                for w in points.windows(2) {
                    let seg = sub(w[1], w[0]);
                    let len = norm(seg);
                    let d = seg.map(|c| c / len);
                    if left <= len {
                        return (d, add(w[0], d, left));
                    }
                    left -= len;
                }
                // Past the end: the last segment's plane, extended.
                let n = points.len();
                let seg = sub(points[n - 1], points[n - 2]);
                let len = norm(seg);
                let d = seg.map(|c| c / len);
                (d, add(points[n - 1], d, left))
            }
        }
    }

    /// In words.
    pub fn describe(&self) -> String {
        match self {
            Axis::Straight {
                direction, name, ..
            } => format!(
                "{name} ({:.4}, {:.4}, {:.4})",
                direction[0], direction[1], direction[2]
            ),
            Axis::Centreline { points } => format!(
                "a centreline of {} points, {:.3} m long",
                points.len(),
                polyline_length(points)
            ),
        }
    }
}

/// Station spacing of [`Axis::fitted`], m.
pub const FIT_STEP_M: f64 = 1.0;
/// Stations averaged into each point of [`Axis::fitted`]'s line.
pub const FIT_WINDOW: usize = 5;
/// Fitting rounds of [`Axis::fitted`] (the first along the principal axis).
pub const FIT_ROUNDS: usize = 3;

/// The area centroid of a closed polygon, `None` where it has no area.
fn area_centroid(p: &[[f64; 2]]) -> Option<[f64; 2]> {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for k in 0..p.len() {
        let (u, v) = (p[k], p[(k + 1) % p.len()]);
        let w = u[0] * v[1] - v[0] * u[1];
        a += w;
        cx += (u[0] + v[0]) * w;
        cy += (u[1] + v[1]) * w;
    }
    if a.abs() <= f64::MIN_POSITIVE || !a.is_finite() {
        return None;
    }
    Some([cx / (3.0 * a), cy / (3.0 * a)])
}

fn polyline_length(points: &[V3]) -> f64 {
    points.windows(2).map(|w| norm(sub(w[1], w[0]))).sum()
}

/// Eigenvalues and eigenvectors (columns) of a symmetric 3×3 matrix by
/// cyclic Jacobi rotations.
#[allow(clippy::needless_range_loop)] // rows and columns of one matrix
fn jacobi_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..64 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A ← Jᵀ A J with the rotation in the (p, q) plane.
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// One closed profile of a section.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The profile's points in the world, in order (closed: the last joins
    /// the first).
    pub points: Vec<V3>,
    /// The same points in the plane's frame: `(width, height)`, metres.
    pub points_2d: Vec<[f64; 2]>,
    /// Signed area, m²: positive for an outer boundary, negative for a hole.
    pub area_m2: f64,
    /// Length of the profile, m.
    pub perimeter_m: f64,
    /// Extent along the plane's width direction, m.
    pub width_m: f64,
    /// Extent along the plane's height direction, m.
    pub height_m: f64,
    /// The mesh triangle each segment lies on: segment `i` runs from
    /// `points[i]` to `points[i + 1]` (the last back to the first), on
    /// triangle `triangles[i]` of the mesh that was cut.
    pub triangles: Vec<u32>,
}

impl Profile {
    /// A profile through `points` (closed), segment `i` on triangle
    /// `triangles[i]`, measured in the plane frame at `origin`.
    fn in_frame(points: Vec<V3>, triangles: Vec<u32>, origin: V3, frame: (V3, V3)) -> Profile {
        let (width_dir, height_dir) = frame;
        let points_2d: Vec<[f64; 2]> = points
            .iter()
            .map(|p| {
                let d = sub(*p, origin);
                [dot(d, width_dir), dot(d, height_dir)]
            })
            .collect();
        let n = points.len();
        let mut twice_area = 0.0;
        let mut perimeter = 0.0;
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for i in 0..n {
            let (a, b) = (points_2d[i], points_2d[(i + 1) % n]);
            twice_area += a[0] * b[1] - a[1] * b[0];
            perimeter += norm(sub(points[(i + 1) % n], points[i]));
            for c in 0..2 {
                lo[c] = lo[c].min(a[c]);
                hi[c] = hi[c].max(a[c]);
            }
        }
        Profile {
            points,
            points_2d,
            area_m2: twice_area / 2.0,
            perimeter_m: perimeter,
            width_m: hi[0] - lo[0],
            height_m: hi[1] - lo[1],
            triangles,
        }
    }

    /// A profile through `points` in `section`'s plane frame (its areas
    /// signed as the section's: outer boundaries positive).
    pub(crate) fn measured(points: Vec<V3>, triangles: Vec<u32>, section: &Section) -> Profile {
        Profile::in_frame(
            points,
            triangles,
            section.point,
            (section.width_dir, section.height_dir),
        )
    }
}

/// The chord error bound above which a station is flagged by default
/// (`section --max-station-error`, the demo's accuracy report): 2 %.
pub const DEFAULT_MAX_STATION_ERROR: f64 = 0.02;

/// How far a station's figures can be trusted: how its outline was
/// obtained and the area its chords can miss.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StationTrust {
    /// Share of the outline's length on measured (not synthetic)
    /// triangles, 0..=1.
    pub measured_fraction: f64,
    /// Length of the outline on synthetic triangles (closed holes, caps),
    /// m.
    pub synthetic_m: f64,
    /// The longest chord on measured triangles (the sample spacing along
    /// the outline), m.
    pub longest_measured_chord_m: f64,
    /// The longest chord on synthetic triangles, m (0 without any).
    pub longest_synthetic_chord_m: f64,
    /// Length of the outline on triangles spanning a gallery end (part of
    /// `synthetic_m`), m: where it is not 0 the station lies beyond what
    /// the scan saw all round (see [`StationTrust::is_fully_seen`]).
    pub gallery_end_m: f64,
    /// Area the section gained where its corners were reconstructed
    /// ([`crate::survey::corners`]: the outline moved from the chords out
    /// onto the walls that meet there), m²; 0 where none was (or as cut).
    pub corners_m2: f64,
    /// Bound on the relative area error the sampling allows: the area the
    /// outline's chords can cut from a wall curved no tighter than the
    /// profile's own equivalent circle (radius `R` = √(|area| / π)), over
    /// the station's area — `Σ C³ / (12 R)` for chords of length `C` (a
    /// chord: the span of the samples, its triangle's corners, along the
    /// outline), exact for a circular tunnel. A straight wall seen at
    /// grazing incidence is where it is large: one 2.7 m chord across a
    /// 4 × 3 m gallery's corner gives 7 %. Where a crease runs through a
    /// crossed triangle across the gallery (an end wall's corner: its
    /// corners' normals more than [`CREASE_DEG`] apart), the segment counts
    /// the area the surface can stand off the triangle there instead, if
    /// larger (see `crease_depth_m`). On synthetic triangles (closed holes,
    /// caps, spanned ends) nothing was measured: such a segment counts its
    /// length times its chord, the outline as far off as the fill is wide
    /// (a fill behind a curved gallery's inner wall cut the seen section
    /// by 5 % unflagged while counted as a chord). It does not cover range
    /// noise, nor rock the scan did not see.
    pub chord_error_bound: f64,
}

impl StationTrust {
    /// Whether the station was seen all round: its outline runs on
    /// measured surface, or on fills and caps between measured surface,
    /// but nowhere across a gallery end (a drift running on beyond the
    /// scan, spanned at its rim), and it has an outline.
    pub fn is_fully_seen(&self) -> bool {
        self.gallery_end_m == 0.0 && self.measured_fraction > 0.0
    }

    /// Whether the chord error bound exceeds `max_error` (or is not a
    /// number: a station without area).
    pub fn is_flagged(&self, max_error: f64) -> bool {
        !matches!(
            self.chord_error_bound.partial_cmp(&max_error),
            Some(core::cmp::Ordering::Less | core::cmp::Ordering::Equal)
        )
    }
}

/// The section at one station.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Station, metres along the axis.
    pub station_m: f64,
    /// The plane's unit normal.
    pub normal: V3,
    /// The plane's point at the station (origin of the 2D frame).
    pub point: V3,
    /// Width direction of the 2D frame.
    pub width_dir: V3,
    /// Height direction of the 2D frame.
    pub height_dir: V3,
    /// The closed profiles, longest first.
    pub profiles: Vec<Profile>,
}

/// Corners whose normals differ by more than this (degrees) put a crease
/// inside their triangle (a wall meeting an end wall, a floor meeting a
/// wall), not the curvature a rock wall or a tunnel has between samples.
pub const CREASE_DEG: f64 = 20.0;

/// Each vertex's normal: the sum of the cross products (twice the area
/// times the unit normal) of the triangles at it, not normalised; zero for
/// a vertex no triangle uses. Computed once per mesh for
/// [`Section::trust_with`].
pub fn vertex_normals(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<V3> {
    let mut normals = vec![[0.0; 3]; vertices.len()];
    for t in triangles {
        let Some(p) = t
            .iter()
            .map(|&v| vertices.get(v as usize).map(|q| widen(*q)))
            .collect::<Option<Vec<V3>>>()
        else {
            continue;
        };
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        for &v in t {
            let sum = &mut normals[v as usize];
            *sum = [sum[0] + n[0], sum[1] + n[1], sum[2] + n[2]];
        }
    }
    normals
}

/// How far the surface can stand off triangle `tri` where a crease runs
/// through it: its corners' normals more than [`CREASE_DEG`] apart (by
/// `φ`, the largest angle between two of them), the sampled surface on
/// either side of the crease may turn by `φ` over the triangle, so it can
/// lie up to `L sin(φ / 2) / 2` off its plane (`L` the triangle's reach
/// across the crease, which runs along the cross product of the two
/// normals: a floor meeting a wall along the gallery is crossed by the
/// section's own short chords, an end wall by the long ones along the
/// gallery), times the sine of the angle between the crease and the
/// section's normal (a crease along the gallery is the in-plane chords'
/// business); 0 where the corners agree. Multiplied by the outline's length on the
/// triangle, it is the area a chord across the crease can miss, whichever
/// way it runs (across the section, or along the gallery towards an end
/// wall, which the in-plane chords do not see).
fn crease_depth_m(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normals: &[V3],
    tri: u32,
    section_normal: V3,
) -> f64 {
    let Some(corners) = triangles.get(tri as usize) else {
        return 0.0;
    };
    let n: Vec<V3> = corners
        .iter()
        .filter_map(|&v| normals.get(v as usize).copied().and_then(unit))
        .collect();
    if n.len() != 3 {
        return 0.0;
    }
    let pairs = [(0, 1), (1, 2), (0, 2)];
    let (a, b) = pairs
        .into_iter()
        .min_by(|x, y| dot(n[x.0], n[x.1]).total_cmp(&dot(n[y.0], n[y.1])))
        .unwrap_or((0, 1));
    let min_cos = dot(n[a], n[b]);
    if min_cos >= CREASE_DEG.to_radians().cos() {
        return 0.0;
    }
    let phi = min_cos.clamp(-1.0, 1.0).acos();
    let p: Vec<V3> = corners
        .iter()
        .filter_map(|&v| vertices.get(v as usize).map(|q| widen(*q)))
        .collect();
    if p.len() != 3 {
        return 0.0;
    }
    // The crease runs along both normals' planes; what matters is how far
    // the triangle reaches across it.
    let Some(along) = unit(cross(n[a], n[b])) else {
        return 0.0;
    };
    let across = |u: V3, v: V3| {
        let d = sub(u, v);
        norm(sub(d, along.map(|c| c * dot(d, along))))
    };
    let reach = across(p[0], p[1])
        .max(across(p[1], p[2]))
        .max(across(p[0], p[2]));
    // A crease running along the section's normal is crossed by chords in
    // the section's plane, which the curvature term covers; what runs
    // across the gallery (an end wall's corner) counts in full.
    let off_axis = norm(cross(along, section_normal));
    reach * (phi / 2.0).sin() / 2.0 * off_axis
}

impl Section {
    /// The half-space beyond this station, after it along the axis or
    /// before it, as `(normal, offset)`: the part on `normal · x >=
    /// offset` (a cut of [`crate::survey::volume::volume_within`]).
    pub fn beyond(&self, after: bool) -> (V3, f64) {
        let n = if after {
            self.normal
        } else {
            self.normal.map(|c| -c)
        };
        (n, dot(n, self.point))
    }

    /// How far the station can be trusted (see [`StationTrust`]), for the
    /// mesh it was cut from; `synthetic[t]`: triangle `t` is synthetic
    /// (added when closing holes; `None`: every triangle measured);
    /// `gallery_end[t]`: triangle `t` spans a gallery end (`None`: none
    /// does).
    pub fn trust(
        &self,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        synthetic: Option<&[bool]>,
        gallery_end: Option<&[bool]>,
    ) -> StationTrust {
        self.trust_with(
            vertices,
            triangles,
            synthetic,
            gallery_end,
            &vertex_normals(vertices, triangles),
        )
    }

    /// [`Section::trust`] with the mesh's [`vertex_normals`] computed once
    /// for every station.
    pub fn trust_with(
        &self,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        synthetic: Option<&[bool]>,
        gallery_end: Option<&[bool]>,
        normals: &[V3],
    ) -> StationTrust {
        let flag = |f: Option<&[bool]>, tri: u32| {
            f.is_some_and(|f| f.get(tri as usize).copied().unwrap_or(false))
        };
        let mut t = StationTrust {
            measured_fraction: 0.0,
            synthetic_m: 0.0,
            longest_measured_chord_m: 0.0,
            longest_synthetic_chord_m: 0.0,
            gallery_end_m: 0.0,
            corners_m2: 0.0,
            chord_error_bound: 0.0,
        };
        let (mut measured_m, mut cut_m2) = (0.0, 0.0);
        for p in &self.profiles {
            let n = p.points.len();
            // The wall's curvature is bounded by the profile's own: its
            // equivalent circle's radius.
            let radius = (p.area_m2.abs() / core::f64::consts::PI).sqrt();
            for i in 0..n {
                let step = sub(p.points[(i + 1) % n], p.points[i]);
                let length = norm(step);
                let Some(&tri) = p.triangles.get(i) else {
                    continue;
                };
                // The samples the segment is drawn between are its
                // triangle's corners: the chord is their span along it.
                let chord = match (unit(step), triangles.get(tri as usize)) {
                    (Some(d), Some(corners)) => {
                        let along = corners
                            .map(|k| vertices.get(k as usize).map_or(0.0, |v| dot(widen(*v), d)));
                        let hi = along[0].max(along[1]).max(along[2]);
                        let lo = along[0].min(along[1]).min(along[2]);
                        (hi - lo).max(length)
                    }
                    _ => length,
                };
                let on_end = flag(gallery_end, tri);
                let on_synthetic = on_end || flag(synthetic, tri);
                if on_end {
                    t.gallery_end_m += length;
                }
                if on_synthetic {
                    t.synthetic_m += length;
                    t.longest_synthetic_chord_m = t.longest_synthetic_chord_m.max(chord);
                } else {
                    measured_m += length;
                    t.longest_measured_chord_m = t.longest_measured_chord_m.max(chord);
                }
                // A chord of length C cuts C³ / (12 R) from a wall of
                // radius R; this segment's share of it, by its length.
                let curved = if radius > 0.0 {
                    length * chord * chord / (12.0 * radius)
                } else {
                    0.0
                };
                let crease = crease_depth_m(vertices, triangles, normals, tri, self.normal);
                // Where the outline runs on synthetic surface nothing was
                // measured: the rock (or the edge of what is seen) can lie
                // anywhere across the fill, as far as its chord is long.
                let unseen = if on_synthetic { length * chord } else { 0.0 };
                cut_m2 += curved.max(length * crease).max(unseen);
            }
        }
        let length = measured_m + t.synthetic_m;
        t.measured_fraction = if length > 0.0 {
            measured_m / length
        } else {
            0.0
        };
        let area = self.area_m2().abs();
        t.chord_error_bound = if area > 0.0 {
            cut_m2 / area
        } else {
            f64::INFINITY
        };
        t
    }

    /// The section's area (sum of the profiles' signed areas), m².
    pub fn area_m2(&self) -> f64 {
        self.profiles.iter().map(|p| p.area_m2).sum()
    }
    /// The profiles' total length, m.
    pub fn perimeter_m(&self) -> f64 {
        self.profiles.iter().map(|p| p.perimeter_m).sum()
    }
    /// Width and height of all profiles together, m.
    pub fn extent_m(&self) -> (f64, f64) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &self.profiles {
            for q in &p.points_2d {
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
        }
        if lo[0].is_finite() {
            (hi[0] - lo[0], hi[1] - lo[1])
        } else {
            (0.0, 0.0)
        }
    }
}

/// The 2D frame of a plane with unit `normal`: `(width, height)`.
pub fn plane_frame(normal: V3) -> (V3, V3) {
    let up = [0.0, 0.0, 1.0];
    let height = unit(add(up, normal, -dot(up, normal))).unwrap_or([0.0, 1.0, 0.0]);
    let width = cross(height, normal);
    (width, height)
}

/// Cuts the mesh (closed, not checked here) by the plane through `point`
/// with unit `normal`.
pub fn cut(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normal: V3,
    point: V3,
    station_m: f64,
) -> Result<Section, SectionError> {
    cut_some(
        vertices,
        (0u32..).zip(triangles.iter()),
        normal,
        point,
        station_m,
    )
}

/// [`cut`] over some of a mesh's triangles, in the mesh's order: the
/// triangles left out must be ones the plane does not cross, so the
/// section is the same, bit for bit, as the whole mesh's.
fn cut_some<'t>(
    vertices: &[[f32; 3]],
    triangles: impl Iterator<Item = (u32, &'t [u32; 3])>,
    normal: V3,
    point: V3,
    station_m: f64,
) -> Result<Section, SectionError> {
    let offset = dot(normal, point);
    let (width_dir, height_dir) = plane_frame(normal);
    let above = |v: u32| dot(normal, widen(vertices[v as usize])) - offset >= 0.0;
    let crossing = |a: u32, b: u32| -> V3 {
        // From the lower index, so both triangles get the same bits.
        let (i, j) = (a.min(b), a.max(b));
        let (pi, pj) = (widen(vertices[i as usize]), widen(vertices[j as usize]));
        let (di, dj) = (dot(normal, pi) - offset, dot(normal, pj) - offset);
        // A corner on the plane is the crossing itself, bit for bit.
        if dj == 0.0 {
            return pj;
        }
        if di == 0.0 {
            return pi;
        }
        let t = di / (di - dj);
        add(pi, sub(pj, pi), t)
    };
    let key = |a: u32, b: u32| (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
    // Segments: (start edge, end edge); start = the edge crossed downwards.
    let mut segments: Vec<(u64, u64, u32, u32, u32, u32, u32)> = Vec::new();
    for (index, t) in triangles {
        let up = t.map(above);
        if up[0] == up[1] && up[1] == up[2] {
            continue;
        }
        let (mut down_edge, mut up_edge) = (None, None);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            match (up[k], up[(k + 1) % 3]) {
                (true, false) => down_edge = Some((a, b)),
                (false, true) => up_edge = Some((a, b)),
                _ => {}
            }
        }
        if let (Some(d), Some(u)) = (down_edge, up_edge) {
            segments.push((key(d.0, d.1), key(u.0, u.1), d.0, d.1, u.0, u.1, index));
        }
    }
    let mut by_start: std::collections::HashMap<u64, usize> =
        std::collections::HashMap::with_capacity(segments.len());
    for (k, s) in segments.iter().enumerate() {
        if by_start.insert(s.0, k).is_some() {
            return Err(SectionError::Broken(station_m));
        }
    }
    let mut used = vec![false; segments.len()];
    let mut profiles = Vec::new();
    for first in 0..segments.len() {
        if used[first] {
            continue;
        }
        let mut points = Vec::new();
        let mut on = Vec::new();
        let mut k = first;
        loop {
            used[k] = true;
            let s = segments[k];
            // A plane through a vertex meets it from every edge below it:
            // the same point, kept once (the segment leaving it lies on
            // the last of those triangles).
            let q = crossing(s.2, s.3);
            if points.last() != Some(&q) {
                points.push(q);
                on.push(s.6);
            } else if let Some(t) = on.last_mut() {
                *t = s.6;
            }
            let Some(&next) = by_start.get(&s.1) else {
                return Err(SectionError::Broken(station_m));
            };
            if next == first {
                break;
            }
            if used[next] {
                return Err(SectionError::Broken(station_m));
            }
            k = next;
        }
        while points.len() > 1 && points.first() == points.last() {
            // The chain's last point is its first: the segment leaving it
            // is the first one's.
            points.pop();
            on.pop();
        }
        if points.len() < 3 {
            continue; // a plane touching the model at a point or an edge
        }
        profiles.push(Profile::in_frame(
            points,
            on,
            point,
            (width_dir, height_dir),
        ));
    }
    // Outer boundaries (positive area) come out positive with this frame
    // for an outward-wound model; a model wound inwards gives negative
    // areas throughout and is turned over here.
    let total: f64 = profiles.iter().map(|p| p.area_m2).sum();
    if total < 0.0 {
        for p in &mut profiles {
            p.area_m2 = -p.area_m2;
            p.points.reverse();
            p.points_2d.reverse();
            // Segment i now runs from old point n-1-i to n-2-i: the old
            // segment n-2-i (the closing one last).
            p.triangles.reverse();
            if !p.triangles.is_empty() {
                p.triangles.rotate_left(1);
            }
        }
    }
    profiles.sort_by(|a, b| {
        b.perimeter_m
            .total_cmp(&a.perimeter_m)
            .then(b.area_m2.total_cmp(&a.area_m2))
    });
    Ok(Section {
        station_m,
        normal,
        point,
        width_dir,
        height_dir,
        profiles,
    })
}

/// The stretch of stations seen all round about the sensor (see
/// [`StationTrust::is_fully_seen`]): from the fully seen station nearest
/// the sensor, on along the axis both ways while the stations stay fully
/// seen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FullySeen {
    /// Index of its first station in the sections.
    pub first: usize,
    /// Index of its last station.
    pub last: usize,
    /// Its first station, metres along the axis.
    pub from_m: f64,
    /// Its last station, metres along the axis.
    pub to_m: f64,
    /// Whether a station before the first crosses a gallery end (else the
    /// stretch runs to the model's own end there: an end wall, or the
    /// last station the model reaches).
    pub end_before: bool,
    /// Whether a station after the last crosses a gallery end.
    pub end_after: bool,
}

impl FullySeen {
    /// Whether the stretch stops short of the model at a gallery end on
    /// either side: volumes are then taken between its stations.
    pub fn is_bounded(&self) -> bool {
        self.end_before || self.end_after
    }

    /// The planes beyond which the model is not fully seen: for each side
    /// that stops at a gallery end, `(normal, offset)` with the unseen part
    /// on `normal · x >= offset` (see [`crate::survey::volume::volume_within`]).
    pub fn cuts(&self, sections: &[Section]) -> Vec<(V3, f64)> {
        let mut cuts = Vec::with_capacity(2);
        if let (true, Some(s)) = (self.end_before, sections.get(self.first)) {
            cuts.push(s.beyond(false));
        }
        if let (true, Some(s)) = (self.end_after, sections.get(self.last)) {
            cuts.push(s.beyond(true));
        }
        cuts
    }
}

/// The stations seen all round about `sensor` (see [`FullySeen`]), or
/// `None` where no station is fully seen. `trust[k]` is station `k`'s.
pub fn fully_seen(sections: &[Section], trust: &[StationTrust], sensor: V3) -> Option<FullySeen> {
    let n = sections.len().min(trust.len());
    let seen = |k: usize| trust[k].is_fully_seen();
    let start = (0..n).filter(|&k| seen(k)).min_by(|&a, &b| {
        let off = |k: usize| dot(sections[k].normal, sub(sensor, sections[k].point)).abs();
        off(a).total_cmp(&off(b))
    })?;
    let (mut first, mut last) = (start, start);
    while first > 0 && seen(first - 1) {
        first -= 1;
    }
    while last + 1 < n && seen(last + 1) {
        last += 1;
    }
    let crosses_end = |k: usize| trust[k].gallery_end_m > 0.0;
    Some(FullySeen {
        first,
        last,
        from_m: sections[first].station_m,
        to_m: sections[last].station_m,
        end_before: (0..first).any(crosses_end),
        end_after: (last + 1..n).any(crosses_end),
    })
}

/// The volume of a closed model between its fully seen stations, where
/// it spans gallery ends: the stations every `step` metres along `axis`,
/// each's trust from the `synthetic` and `gallery_end` flags, the stretch
/// about `sensor` ([`fully_seen`]), and the model cut at the stretch's
/// ends where a gallery end lies beyond them
/// ([`crate::survey::volume::volume_within`]). `None` where no station
/// crosses a gallery end (the whole model is the figure) or none is fully
/// seen.
pub fn fully_seen_volume(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    flags: (Option<&[bool]>, Option<&[bool]>),
    axis: &Axis,
    step: f64,
    sensor: V3,
) -> Result<Option<(FullySeen, f64)>, SectionError> {
    let (synthetic, gallery_end) = flags;
    if !gallery_end.is_some_and(|e| e.contains(&true)) {
        return Ok(None);
    }
    let cut = sections(vertices, triangles, axis, step)?;
    let normals = vertex_normals(vertices, triangles);
    let trust: Vec<StationTrust> = cut
        .iter()
        .map(|s| s.trust_with(vertices, triangles, synthetic, gallery_end, &normals))
        .collect();
    let Some(seen) = fully_seen(&cut, &trust, sensor).filter(FullySeen::is_bounded) else {
        return Ok(None);
    };
    let volume = crate::survey::volume::volume_within(vertices, triangles, &seen.cuts(&cut))?;
    Ok(Some((seen, volume)))
}

/// Most triangle tests the stations of a centreline may take: stations
/// whose plane meets the model's bounding box × the model's triangles,
/// checked before any work (about 5 s on one core of the developers'
/// VM). A straight axis sweeps, so its work follows the crossings.
pub const MAX_CENTRELINE_TESTS: f64 = 2.0e9;

/// Most profile points all stations' sections may hold together (40 bytes
/// each: about 400 MB), checked as they are cut.
pub const MAX_SECTION_POINTS: usize = 10_000_000;

/// Whether the plane `normal · x = offset` passes through the box
/// `lo..hi`: corners strictly on both sides (a plane on the model's very
/// end cuts nothing, as a straight axis leaves out its end stations).
fn plane_meets_box(normal: V3, offset: f64, lo: V3, hi: V3) -> bool {
    let (mut below, mut above) = (false, false);
    for k in 0..8 {
        let corner = [0, 1, 2].map(|a| if k >> a & 1 == 0 { lo[a] } else { hi[a] });
        let h = dot(normal, corner) - offset;
        below |= h < 0.0;
        above |= h > 0.0;
    }
    below && above
}

/// A centreline's planes at rising stations, each found from the last
/// (not by walking the polyline from its start: a long centreline's
/// stations cost its points each).
struct CentrelineWalk<'a> {
    points: &'a [V3],
    /// The segment the last station was on, and its start's arc length.
    segment: usize,
    start_m: f64,
}

impl CentrelineWalk<'_> {
    /// The plane at `s` (no less than the last): as [`Axis::plane_at`].
    fn plane_at(&mut self, s: f64) -> (V3, V3) {
        let s = s.max(0.0);
        while self.segment + 2 < self.points.len() {
            let len = norm(sub(
                self.points[self.segment + 1],
                self.points[self.segment],
            ));
            if s - self.start_m <= len {
                break;
            }
            self.start_m += len;
            self.segment += 1;
        }
        let (a, b) = (self.points[self.segment], self.points[self.segment + 1]);
        let seg = sub(b, a);
        let len = norm(seg);
        let d = seg.map(|c| c / len);
        (d, add(a, d, s - self.start_m))
    }
}

/// Adds `section` to `out` where it has profiles, counting its points in
/// `held`: past [`MAX_SECTION_POINTS`] the sections are refused.
fn keep_section(
    out: &mut Vec<Section>,
    held: &mut usize,
    section: Section,
) -> Result<(), SectionError> {
    *held += section
        .profiles
        .iter()
        .map(|p| p.points.len())
        .sum::<usize>();
    if *held > MAX_SECTION_POINTS {
        return Err(SectionError::TooLarge {
            points: *held,
            station_m: section.station_m,
        });
    }
    if !section.profiles.is_empty() {
        out.push(section);
    }
    Ok(())
}

/// Sections every `step` metres along `axis`, at the multiples of `step`
/// within the stations the model spans (a station on the model's very end
/// cuts nothing and is left out). Bounded before the work: at most 100 000
/// stations, and a centreline's at most [`MAX_CENTRELINE_TESTS`] triangle
/// tests; and as it goes: at most [`MAX_SECTION_POINTS`] profile points.
pub fn sections(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    axis: &Axis,
    step: f64,
) -> Result<Vec<Section>, SectionError> {
    if !(step.is_finite() && step > 0.0) {
        return Err(SectionError::BadStep(step));
    }
    check_closed(vertices, triangles)?;
    let (lo, hi) = axis.extent(vertices);
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(SectionError::Axis("the mesh has no vertices".into()));
    }
    // Counted in f64 before any integer cast: a huge extent or a tiny step
    // would saturate `as i64` and wrap the count (the loop would then run
    // for ever). Below 2^53 the station numbers are exact integers.
    let (first, last) = ((lo / step).floor() + 1.0, (hi / step).ceil() - 1.0);
    let count = (last - first + 1.0).max(0.0);
    if !(count <= 100_000.0 && first.abs() < 9.0e15 && last.abs() < 9.0e15) {
        return Err(SectionError::TooManyStations(
            count.min(u64::MAX as f64) as u64
        ));
    }
    let (first, last) = (first as i64, last as i64);
    let mut out = Vec::new();
    if let Axis::Straight { direction, .. } = axis {
        // Every plane has the same normal: a sweep over the triangles
        // sorted by their lowest corner hands each station only the
        // triangles that can cross it, so the work follows the crossings
        // (one far-off vertex no longer makes 10⁵ stations each test every
        // triangle).
        let heights: Vec<f64> = vertices
            .iter()
            .map(|v| dot(*direction, widen(*v)))
            .collect();
        // A NaN corner is never above a plane (see `cut`): it counts as −∞.
        let height = |v: u32| {
            let h = heights[v as usize];
            if h.is_nan() {
                f64::NEG_INFINITY
            } else {
                h
            }
        };
        let span: Vec<(f64, f64)> = triangles
            .iter()
            .map(|t| {
                let h = t.map(height);
                (h[0].min(h[1]).min(h[2]), h[0].max(h[1]).max(h[2]))
            })
            .collect();
        let mut by_low: Vec<u32> = (0..triangles.len() as u32).collect();
        by_low.sort_by(|&a, &b| span[a as usize].0.total_cmp(&span[b as usize].0));
        let mut next = 0;
        let mut active: Vec<u32> = Vec::new();
        let mut crossing: Vec<u32> = Vec::new();
        let mut held = 0usize;
        for k in first..=last {
            let s = k as f64 * step;
            let (normal, point) = axis.plane_at(s);
            let offset = dot(normal, point);
            // The plane offsets rise with k up to rounding; the slack keeps
            // the sweep a superset, the exact test below decides.
            let slack = 1e-9 * (1.0 + offset.abs());
            while next < by_low.len() && span[by_low[next] as usize].0 < offset + slack {
                active.push(by_low[next]);
                next += 1;
            }
            active.retain(|&t| span[t as usize].1 >= offset - slack);
            crossing.clear();
            crossing.extend(active.iter().copied().filter(|&t| {
                let (low, high) = span[t as usize];
                low < offset && high >= offset
            }));
            crossing.sort_unstable();
            let subset = crossing.iter().map(|&t| (t, &triangles[t as usize]));
            let section = cut_some(vertices, subset, normal, point, s)?;
            keep_section(&mut out, &mut held, section)?;
        }
        return Ok(out);
    }
    let Axis::Centreline { points } = axis else {
        unreachable!("a straight axis returned above")
    };
    // The model's box: a plane that misses it cuts nothing, so a station
    // far along a long centreline costs eight corner tests, not a pass
    // over the triangles (a 50 km line tested every triangle at every
    // station). The work left is bounded before it starts.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(f64::from(v[k]));
            hi[k] = hi[k].max(f64::from(v[k]));
        }
    }
    let mut walk = CentrelineWalk {
        points,
        segment: 0,
        start_m: 0.0,
    };
    let planes: Vec<(f64, V3, V3)> = (first..=last)
        .filter_map(|k| {
            let s = k as f64 * step;
            let (normal, point) = walk.plane_at(s);
            plane_meets_box(normal, dot(normal, point), lo, hi).then_some((s, normal, point))
        })
        .collect();
    let tests = planes.len() as f64 * triangles.len() as f64;
    if tests > MAX_CENTRELINE_TESTS {
        return Err(SectionError::TooMuchWork {
            stations: planes.len() as u64,
            triangles: triangles.len() as u64,
        });
    }
    let mut held = 0usize;
    for (s, normal, point) in planes {
        let section = cut(vertices, triangles, normal, point, s)?;
        keep_section(&mut out, &mut held, section)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fitted_centreline_needs_a_gallery_and_follows_a_straight_one() {
        // A 1 m cube gives no five stations a metre apart.
        let (v, t) = crate::mesh::test_box([0.0; 3], [1.0; 3]);
        let err = Axis::fitted(&v, &t).unwrap_err();
        assert!(err.to_string().contains("at least 5 stations"), "{err}");
        // A straight 20 × 4 × 3 m box: the line runs along its middle.
        let (v, t) = crate::mesh::test_box([-10.0, -2.0, -1.0], [10.0, 2.0, 2.0]);
        let Axis::Centreline { points } = Axis::fitted(&v, &t).unwrap() else {
            panic!("a centreline")
        };
        for p in &points {
            assert!(p[1].abs() < 1e-6 && (p[2] - 0.5).abs() < 1e-6, "{p:?}");
        }
        assert!(points[0][0] < -10.0 && points[points.len() - 1][0] > 10.0);
        assert_eq!(
            area_centroid(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]),
            Some([1.0, 0.5])
        );
        assert_eq!(area_centroid(&[[0.0, 0.0], [1.0, 1.0]]), None);
    }

    #[test]
    fn jacobi_finds_the_long_axis() {
        // Points spread along (1, 1, 0)/√2 with a little spread across.
        let v: Vec<[f32; 3]> = (0..200)
            .map(|k| {
                let t = k as f32 * 0.1 - 10.0;
                let j = ((k * 7919) % 13) as f32 * 0.01;
                [t + j, t - j, j]
            })
            .collect();
        let Axis::Straight { direction, .. } = Axis::principal(&v).unwrap() else {
            panic!("a straight axis")
        };
        let s = 0.5f64.sqrt();
        assert!((direction[0] - s).abs() < 1e-3 && (direction[1] - s).abs() < 1e-3);
        assert!(direction[2].abs() < 1e-3);
        assert!(Axis::principal(&[]).is_err());
        assert!(Axis::principal(&[[1.0, 2.0, 3.0]; 4]).is_err());
    }

    #[test]
    fn a_tiny_step_or_a_huge_model_is_refused_not_looped_over() {
        let (v, t) = crate::mesh::test_box([0.0; 3], [1.0; 3]);
        let x = Axis::coordinate(0);
        for step in [1e-19, 1e-300, 5e-324, 1e-6] {
            assert!(
                matches!(
                    sections(&v, &t, &x, step),
                    Err(SectionError::TooManyStations(_))
                ),
                "{step}"
            );
        }
        assert_eq!(sections(&v, &t, &x, 0.25).unwrap().len(), 3);
        // A model spanning ±1e19 m (beyond i64) and one reaching 3.4e38 m.
        for (lo, hi) in [(-1e19, 1e19), (0.0, 3.4e38)] {
            let (v, t) = crate::mesh::test_box([lo; 3], [hi; 3]);
            assert!(
                matches!(
                    sections(&v, &t, &x, 0.25),
                    Err(SectionError::TooManyStations(_))
                ),
                "{lo}..{hi}"
            );
        }
        // Far from the origin but few stations: still cut.
        let (v, t) = crate::mesh::test_box([1e6, 0.0, 0.0], [1e6 + 1.0, 1.0, 1.0]);
        assert_eq!(sections(&v, &t, &x, 0.5).unwrap().len(), 1);
    }

    /// A closed latitude–longitude sphere of radius `r` about `c`, with
    /// its north pole pulled out to `pole`.
    fn spiked_sphere(c: V3, r: f64, pole: V3) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let (rings, around) = (12u32, 20u32);
        let mut v = vec![pole.map(|x| x as f32)];
        for i in 1..rings {
            let lat = core::f64::consts::PI * f64::from(i) / f64::from(rings);
            for j in 0..around {
                let lon = 2.0 * core::f64::consts::PI * f64::from(j) / f64::from(around);
                let d = [lat.sin() * lon.cos(), lat.sin() * lon.sin(), lat.cos()];
                v.push(add(c, d, r).map(|x| x as f32));
            }
        }
        v.push(add(c, [0.0, 0.0, -1.0], r).map(|x| x as f32));
        let south = v.len() as u32 - 1;
        let at = |i: u32, j: u32| 1 + (i - 1) * around + j % around;
        let mut t = Vec::new();
        for j in 0..around {
            t.push([0, at(1, j), at(1, j + 1)]);
            t.push([south, at(rings - 1, j + 1), at(rings - 1, j)]);
            for i in 1..rings - 1 {
                t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        (v, t)
    }

    #[test]
    fn the_sweep_gives_every_station_what_cutting_the_whole_mesh_gives() {
        // One far vertex (the fuzzed input that took 10 s had one at
        // 11.5 km): many stations, few crossings, and every station's
        // section the same, bit for bit, as `cut` over all triangles.
        let cases = [
            (Axis::coordinate(0), 0.25, [300.0, 0.3, 0.9]),
            (Axis::coordinate(2), 0.1, [0.2, 0.1, 40.0]),
            (
                Axis::Straight {
                    direction: unit([1.0, 0.4, 0.2]).unwrap(),
                    origin: [0.3, -0.7, 0.1],
                    name: "tilted".into(),
                },
                0.05,
                [80.0, 35.0, 14.0],
            ),
        ];
        for (axis, step, pole) in cases {
            let (v, t) = spiked_sphere([0.5, -0.25, 0.125], 1.5, pole);
            crate::survey::volume::check_closed(&v, &t).unwrap();
            let swept = sections(&v, &t, &axis, step).unwrap();
            let (lo, hi) = axis.extent(&v);
            let mut whole = Vec::new();
            for k in ((lo / step).floor() as i64 + 1)..=((hi / step).ceil() as i64 - 1) {
                let s = k as f64 * step;
                let (normal, point) = axis.plane_at(s);
                let section = cut(&v, &t, normal, point, s).unwrap();
                if !section.profiles.is_empty() {
                    whole.push(section);
                }
            }
            assert!(whole.len() > 30, "{}", whole.len());
            assert_eq!(swept, whole);
        }
    }

    /// A closed tube along x of `n` sides, circumradius `r`, from x = 0 to
    /// x = 4 with a ring of vertices every metre, capped by fans.
    fn tube(n: u32, r: f64) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        const RINGS: u32 = 5;
        let mut v = Vec::new();
        for x in 0..RINGS {
            for k in 0..n {
                let a = 2.0 * core::f64::consts::PI * f64::from(k) / f64::from(n);
                v.push([x as f32, (r * a.cos()) as f32, (r * a.sin()) as f32]);
            }
        }
        v.push([0.0, 0.0, 0.0]);
        v.push([(RINGS - 1) as f32, 0.0, 0.0]);
        let (c0, c1) = (RINGS * n, RINGS * n + 1);
        let last = (RINGS - 1) * n;
        let mut t = Vec::new();
        for k in 0..n {
            let (a, b) = (k, (k + 1) % n);
            for ring in 0..RINGS - 1 {
                let (lo, hi) = (ring * n, (ring + 1) * n);
                t.push([lo + a, lo + b, hi + b]);
                t.push([lo + a, hi + b, hi + a]);
            }
            t.push([c0, b, a]);
            t.push([c1, last + a, last + b]);
        }
        (v, t)
    }

    #[test]
    fn a_crease_across_the_gallery_counts_one_along_it_does_not() {
        // 2.5 m into the tube, the side triangles' corners see only the
        // sides: the polygon's own corners run along the axis (the
        // curvature term's business), so the crease term adds nothing.
        let (v, t) = tube(12, 2.0);
        let mid = cut(&v, &t, [1.0, 0.0, 0.0], [2.5, 0.0, 0.0], 2.5).unwrap();
        let along = mid.trust(&v, &t, None, None);
        // 0.5 m from the cap at x = 4, the corners on the last ring see the
        // cap too: a crease across the axis, the bound grows.
        let near = cut(&v, &t, [1.0, 0.0, 0.0], [3.5, 0.0, 0.0], 3.5).unwrap();
        let across = near.trust(&v, &t, None, None);
        assert!((mid.area_m2() - near.area_m2()).abs() < 1e-9);
        assert!(
            across.chord_error_bound > 2.0 * along.chord_error_bound,
            "{across:?} vs {along:?}"
        );
        // The term itself: a triangle whose corners' normals are 90° apart
        // across the axis, reach 1 m across the crease.
        let corners = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut normals = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
        let tri = [[0u32, 1, 2]];
        // The crease runs along z: across an x-normal section in full,
        // along a z-normal one not at all.
        let full = crease_depth_m(&corners, &tri, &normals, 0, [1.0, 0.0, 0.0]);
        let expected = 2f64.sqrt() * (core::f64::consts::FRAC_PI_4).sin() / 2.0;
        assert!((full - expected).abs() < 1e-9, "{full} vs {expected}");
        assert_eq!(
            crease_depth_m(&corners, &tri, &normals, 0, [0.0, 0.0, 1.0]),
            0.0
        );
        // Corners 10° apart: no crease.
        normals[1] = [1.0, 10f64.to_radians().tan(), 0.0];
        assert_eq!(
            crease_depth_m(&corners, &tri, &normals, 0, [1.0, 0.0, 0.0]),
            0.0
        );
    }

    #[test]
    fn a_station_s_trust_bounds_its_chords_and_counts_synthetic_outline() {
        // A 12-sided tube of circumradius 2 m: each chord cuts a segment
        // from the circle; the bound is the sum of those segments for the
        // polygon's equivalent circle, close to the true loss.
        let (v, t) = tube(12, 2.0);
        let s = cut(&v, &t, [1.0, 0.0, 0.0], [2.5, 0.0, 0.0], 2.5).unwrap();
        let trust = s.trust(&v, &t, None, None);
        let circle = core::f64::consts::PI * 4.0;
        let loss = (circle - s.area_m2()) / s.area_m2();
        assert!(
            trust.chord_error_bound >= 0.9 * loss && trust.chord_error_bound <= 1.3 * loss,
            "{trust:?} vs {loss}"
        );
        assert_eq!(trust.measured_fraction, 1.0);
        let chord = 2.0 * 2.0 * (core::f64::consts::PI / 12.0).sin();
        assert!(
            (trust.longest_measured_chord_m - chord).abs() < 1e-5,
            "{trust:?}"
        );
        // Finer sampling: the bound falls as the chord's cube over the
        // count (by about 27 / 3 = 9 from 12 to 36 sides).
        let (v36, t36) = tube(36, 2.0);
        let fine = cut(&v36, &t36, [1.0, 0.0, 0.0], [2.5, 0.0, 0.0], 2.5)
            .unwrap()
            .trust(&v36, &t36, None, None);
        let ratio = trust.chord_error_bound / fine.chord_error_bound;
        assert!((8.0..10.0).contains(&ratio), "{ratio}");
        // The side triangles of one half synthetic: half the outline.
        let synthetic: Vec<bool> = t
            .iter()
            .map(|tri| {
                tri.iter().all(|&k| (24..48).contains(&k) && (k % 12) <= 6)
                    && tri.iter().any(|&k| k % 12 < 6)
            })
            .collect();
        let half = s.trust(&v, &t, Some(&synthetic), None);
        assert!((half.measured_fraction - 0.5).abs() < 1e-9, "{half:?}");
        assert!((half.synthetic_m - 6.0 * chord).abs() < 1e-5, "{half:?}");
        assert!(
            (half.longest_synthetic_chord_m - chord).abs() < 1e-5,
            "{half:?}"
        );
        // The measured half keeps its chords' share; on the synthetic half
        // the outline can be off by as much as each chord is long.
        let area = s.area_m2();
        let expected = (trust.chord_error_bound * area / 2.0 + 6.0 * chord * chord) / area;
        assert!(
            (half.chord_error_bound - expected).abs() < 1e-6 * expected,
            "{half:?} vs {expected}"
        );
        assert!(
            half.chord_error_bound > 5.0 * trust.chord_error_bound,
            "{half:?}"
        );
        // Every segment has its triangle, one the plane crosses.
        for p in &s.profiles {
            assert_eq!(p.triangles.len(), p.points.len());
            for &tri in &p.triangles {
                let xs = t[tri as usize].map(|k| v[k as usize][0]);
                assert!(xs.iter().any(|&x| x < 2.5) && xs.iter().any(|&x| x > 2.5));
            }
        }
    }

    #[test]
    fn a_centreline_places_planes_by_arc_length() {
        let axis = Axis::centreline(&[[0.0; 3], [2.0, 0.0, 0.0], [2.0, 3.0, 0.0]]).unwrap();
        let (n, p) = axis.plane_at(1.0);
        assert_eq!((n, p), ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]));
        let (n, p) = axis.plane_at(4.0);
        assert_eq!((n, p), ([0.0, 1.0, 0.0], [2.0, 2.0, 0.0]));
        assert!(Axis::centreline(&[[1.0; 3], [1.0; 3]]).is_err());
    }
}
