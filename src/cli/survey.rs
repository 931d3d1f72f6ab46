//! The survey commands: `oramg close` (watertight model), `oramg volume`
//! (enclosed volume, or between two stations) and `oramg section`
//! (cross-sections as CSV, SVG and DXF); and the `--watertight` stage that
//! `oramg mesh` and `oramg demo` share.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use oramg::io::import::read_mesh_file;
use oramg::io::ply::{PlyFormat, PlyMesh};
use oramg::survey::section::{Axis, FullySeen, StationTrust};
use oramg::survey::volume::{enclosed_volume, volume_between};
use serde::Serialize;

use super::args::{finite, positive};
use super::closing::{close_timed, write_closed, CloseOpts, ClosedExtras, WatertightReport};
use super::output::Stdout;
use oramg::survey::{drawings, plots};

/// The per-vertex properties of a mesh file that [`write_closed`] writes.
struct InputExtras {
    reflectivity: Option<Vec<u16>>,
    ids: Option<Vec<(u8, u16, u8)>>,
    colors: Option<Vec<[u8; 3]>>,
}

impl InputExtras {
    fn of(mesh: &PlyMesh) -> Self {
        let scalar = |name: &str| {
            mesh.vertex_scalars
                .iter()
                .find(|s| s.name == name)
                .map(|s| &s.values[..])
        };
        // The values were read as numbers of the file's type; the casts
        // saturate a foreign file's out-of-range ones.
        let reflectivity = scalar("reflectivity").map(|r| r.iter().map(|&v| v as u16).collect());
        let ids = match (scalar("donut"), scalar("column"), scalar("beam")) {
            (Some(d), Some(c), Some(b)) => Some(
                d.iter()
                    .zip(c)
                    .zip(b)
                    .map(|((&d, &c), &b)| (d as u8, c as u16, b as u8))
                    .collect(),
            ),
            _ => None,
        };
        let colors = match (scalar("red"), scalar("green"), scalar("blue")) {
            (Some(r), Some(g), Some(b)) => Some(
                r.iter()
                    .zip(g)
                    .zip(b)
                    .map(|((&r, &g), &b)| [r as u8, g as u8, b as u8])
                    .collect(),
            ),
            _ => None,
        };
        InputExtras {
            reflectivity,
            ids,
            colors,
        }
    }

    fn borrowed(&self) -> ClosedExtras<'_> {
        ClosedExtras {
            reflectivity: self.reflectivity.as_deref(),
            ids: self.ids.as_deref(),
            colors: self.colors.as_deref(),
        }
    }
}

fn read_mesh(path: &Path) -> anyhow::Result<PlyMesh> {
    read_mesh_file(path).with_context(|| format!("reading {}", path.display()))
}

/// Closes the holes of a mesh: a watertight model.
///
/// Boundary loops up to the size limits are triangulated as the sensor
/// (at the origin) saw them; gallery ends (too wide for a hole, narrow as
/// seen from the sensor) are spanned across at their rim; larger openings
/// (the motor base's blind cone, unscanned space) are capped by a fan from
/// the sensor origin. Every added triangle is flagged (see `-o`).
#[derive(Debug, Args)]
pub struct CloseArgs {
    /// The mesh to close (.ply, .stl, .obj, .dxf or .glb, by extension)
    #[arg(value_name = "MESH")]
    input: PathBuf,
    /// The file to write; its extension picks the format: .ply (the
    /// `synthetic` face property), .stl, .obj (group `synthetic`), .dxf
    /// (layer `SYNTHETIC`) or .glb (a second primitive, material
    /// `synthetic`)
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: PathBuf,
    /// Write ASCII PLY instead of binary little-endian
    #[arg(long)]
    ascii: bool,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    limits: CloseOpts,
}

#[derive(Serialize)]
struct CloseFileReport<'a> {
    input: &'a str,
    output: &'a str,
    #[serde(flatten)]
    watertight: WatertightReport,
}

/// Runs `oramg close`.
pub fn run_close(a: &CloseArgs, out: &mut Stdout) -> anyhow::Result<()> {
    super::export::output_format(&a.output, None, &[("--ascii", a.ascii)])?;
    let mesh = read_mesh(&a.input)?;
    if mesh.triangles.is_empty() {
        anyhow::bail!(
            "{} holds no triangle: there is no surface to close",
            a.input.display()
        );
    }
    let (closed, close_ms) = close_timed(&mesh.vertices, &mesh.triangles, &a.limits)
        .with_context(|| format!("the mesh of {}", a.input.display()))?;
    let format = if a.ascii {
        PlyFormat::Ascii
    } else {
        PlyFormat::BinaryLittleEndian
    };
    let seam = |k: usize| mesh.seam.as_ref().is_some_and(|s| s[k]);
    // Triangles that were synthetic already (a model closed again) stay
    // flagged, gallery ends as such.
    let was_added = |k: usize| {
        if mesh.gallery_end.as_ref().is_some_and(|s| s[k]) {
            oramg::io::ply::SYNTHETIC_GALLERY_END
        } else {
            u8::from(mesh.synthetic.as_ref().is_some_and(|s| s[k]))
        }
    };
    // What the input's vertices carry goes through, as `mesh --watertight`
    // writes it: reflectivity, the (donut, column, beam) ids and colours.
    let extras = InputExtras::of(&mesh);
    write_closed(
        &a.output,
        format,
        &closed,
        &seam,
        &was_added,
        extras.borrowed(),
    )?;
    let report = WatertightReport::of(&closed, close_ms);
    if a.json {
        return out.json(&CloseFileReport {
            input: &a.input.display().to_string(),
            output: &a.output.display().to_string(),
            watertight: report,
        });
    }
    out.text(&report.line())?;
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}

/// The enclosed volume of a closed mesh, or between two stations.
///
/// Stations are distances along the section axis (`--axis`, as `oramg
/// section` takes it); the volume between them is the closed model
/// clipped by the two planes perpendicular to the axis. A model whose
/// gallery ends were spanned (`oramg close`: a drift running on beyond the
/// scan) is measured between its fully seen stations (those `oramg
/// section` reports, every --every metres) unless --whole.
#[derive(Debug, Args)]
pub struct VolumeArgs {
    /// The closed mesh (see `oramg close`; .ply, .stl, .obj, .dxf or .glb)
    #[arg(value_name = "MESH")]
    input: PathBuf,
    /// First station, metres along the axis
    #[arg(long, value_name = "S", value_parser = finite, allow_negative_numbers = true, requires = "to")]
    from: Option<f64>,
    /// Last station, metres along the axis
    #[arg(long, value_name = "S", value_parser = finite, allow_negative_numbers = true, requires = "from")]
    to: Option<f64>,
    /// The station axis: auto (principal axis of the vertices), x, y, z
    /// (or, for the fully seen stretch, fit or a centreline CSV)
    #[arg(long, value_name = "AXIS", default_value = "auto")]
    axis: String,
    /// The whole model's volume even where gallery ends were spanned
    /// (the spans are a drift's rim, not rock: the default measures
    /// between the fully seen stations there)
    #[arg(long, conflicts_with_all = ["from", "to"])]
    whole: bool,
    /// Station spacing for finding the fully seen stations, metres
    #[arg(long, value_name = "M", default_value_t = 0.5, value_parser = positive)]
    every: f64,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Leave out the corner reconstruction's volume (the chords across
    /// the corners where walls meet, as `section --no-corners`)
    #[arg(long)]
    no_corners: bool,
}

#[derive(Serialize)]
struct VolumeReport<'a> {
    file: &'a str,
    volume_m3: f64,
    /// What the corner reconstruction adds (as `section` moves the
    /// outlines onto the walls), m³; absent with --no-corners.
    #[serde(skip_serializing_if = "Option::is_none")]
    corners_m3: Option<f64>,
    /// `volume_m3 + corners_m3`: what the sections integrate to.
    #[serde(skip_serializing_if = "Option::is_none")]
    volume_with_corners_m3: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    from_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    to_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    axis: Option<String>,
    /// Where the volume is between the fully seen stations: they.
    #[serde(skip_serializing_if = "Option::is_none")]
    fully_seen: Option<FullySeen>,
    /// Then also the whole model's.
    #[serde(skip_serializing_if = "Option::is_none")]
    whole_m3: Option<f64>,
}

/// Runs `oramg volume`.
pub fn run_volume(a: &VolumeArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let mesh = read_mesh(&a.input)?;
    let name = a.input.display().to_string();
    // Resolved once, where a figure needs it (`fit` fits a centreline).
    let mut resolved: Option<Axis> = None;
    let mut axis_of = |mesh: &PlyMesh| -> anyhow::Result<Axis> {
        if resolved.is_none() {
            resolved = Some(resolve_axis(&a.axis, mesh)?);
        }
        Ok(resolved.clone().expect("resolved above"))
    };
    let (volume, range) = match (a.from, a.to) {
        (Some(from), Some(to)) => {
            let axis = axis_of(&mesh)?;
            let Axis::Straight {
                direction, origin, ..
            } = &axis
            else {
                anyhow::bail!(
                    "--from/--to take a straight axis (auto, x, y or z); a centreline's \
                     planes are not parallel, so the solid between two of them is not a slab"
                );
            };
            let base =
                direction[0] * origin[0] + direction[1] * origin[1] + direction[2] * origin[2];
            let v = volume_between(
                &mesh.vertices,
                &mesh.triangles,
                *direction,
                base + from,
                base + to,
            )
            .with_context(|| format!("the volume of {name} between stations {from} and {to}"))?;
            (v, Some((from, to, axis.describe())))
        }
        _ => (
            enclosed_volume(&mesh.vertices, &mesh.triangles)
                .with_context(|| format!("the volume of {name}"))?,
            None,
        ),
    };
    let spans_ends = mesh.gallery_end.as_ref().is_some_and(|e| e.contains(&true));
    let stretch = if range.is_none() && spans_ends && !a.whole {
        let axis = axis_of(&mesh)?;
        let flags = (mesh.synthetic.as_deref(), mesh.gallery_end.as_deref());
        let found = oramg::survey::section::fully_seen_volume(
            &mesh.vertices,
            &mesh.triangles,
            flags,
            &axis,
            a.every,
            [0.0; 3],
        )
        .with_context(|| format!("the volume of {name} between its fully seen stations"))?;
        found.map(|(seen, within)| (seen, within, axis.describe()))
    } else {
        None
    };
    // The corners' volume over the figure's stations: what `section`'s
    // reconstructed outlines add, so that both measure the same solid.
    let corners = if a.no_corners {
        None
    } else {
        let axis = axis_of(&mesh)?;
        let within = match (&range, &stretch) {
            (Some((from, to, _)), _) => Some((*from, *to)),
            (None, Some((seen, _, _))) => Some((seen.from_m, seen.to_m)),
            (None, None) => None,
        };
        Some(
            oramg::survey::corners::corner_volume(&mesh.vertices, &mesh.triangles, &axis, within)
                .with_context(|| format!("the corners' volume of {name}"))?,
        )
    };
    let figure = stretch.as_ref().map_or(volume, |s| s.1);
    if a.json {
        return out.json(&VolumeReport {
            file: &name,
            volume_m3: figure,
            corners_m3: corners,
            volume_with_corners_m3: corners.map(|c| figure + c),
            from_m: range.as_ref().map(|r| r.0),
            to_m: range.as_ref().map(|r| r.1),
            axis: range
                .as_ref()
                .map(|r| r.2.clone())
                .or(stretch.as_ref().map(|s| s.2.clone())),
            fully_seen: stretch.as_ref().map(|s| s.0),
            whole_m3: stretch.as_ref().map(|_| volume),
        });
    }
    match (range, stretch) {
        (Some((from, to, axis)), _) => writeln!(
            out,
            "{name}: {volume:.6} m³ between stations {from} m and {to} m along {axis}"
        ),
        (None, Some((seen, within, axis))) => writeln!(
            out,
            "{name}: {within:.6} m³ between the fully seen stations {} m and {} m along {axis} \
             ({} of the model's {volume:.6} m³ lie beyond, up to the gallery ends spanned at \
             their rim; --whole for the whole model)",
            seen.from_m,
            seen.to_m,
            format_args!("{:.6} m³", volume - within)
        ),
        (None, None) if spans_ends && !a.whole => writeln!(
            out,
            "{name}: enclosed volume {volume:.6} m³ (it spans gallery ends, but no stretch of \
             fully seen stations every {} m stops at one: the whole model)",
            a.every
        ),
        (None, None) => writeln!(out, "{name}: enclosed volume {volume:.6} m³"),
    }?;
    if let Some(c) = corners {
        writeln!(
            out,
            "{name}: {:.6} m³ with the corners reconstructed onto the walls ({c:+.6} m³, as \
             `section` measures the outlines; --no-corners leaves them out)",
            figure + c
        )?;
    }
    Ok(())
}

/// `--axis`: auto, fit (a centreline fitted to the model's sections), x,
/// y, z, or a centreline CSV (`x,y,z` per line; a header line and `#`
/// comments are skipped).
pub fn resolve_axis(text: &str, mesh: &PlyMesh) -> anyhow::Result<Axis> {
    let vertices = &mesh.vertices[..];
    Ok(match text {
        "auto" => Axis::principal(vertices).context("the principal axis")?,
        "fit" => Axis::fitted(vertices, &mesh.triangles).context("fitting a centreline")?,
        "x" => Axis::coordinate(0),
        "y" => Axis::coordinate(1),
        "z" => Axis::coordinate(2),
        path => {
            let body = oramg::io::read_text(path).with_context(|| {
                format!(
                    "--axis is neither auto, fit, x, y, z nor a readable centreline CSV: {path}"
                )
            })?;
            let mut points = Vec::new();
            for (n, line) in body.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let fields: Vec<&str> = line
                    .split([',', ';', ' ', '\t'])
                    .filter(|f| !f.is_empty())
                    .collect();
                let parsed: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
                match parsed {
                    Ok(v) if v.len() == 3 && v.iter().all(|c| c.is_finite()) => {
                        points.push([v[0], v[1], v[2]])
                    }
                    _ if n == 0 => {} // a header line
                    _ => anyhow::bail!(
                        "{path} line {}: expected three numbers x,y,z, got '{line}'",
                        n + 1
                    ),
                }
            }
            Axis::centreline(&points).with_context(|| format!("the centreline {path}"))?
        }
    })
}

/// Cross-sections of a closed mesh along the gallery.
///
/// Slices perpendicular to the axis every --every metres; each station's
/// closed profiles with area, perimeter, width and height, written as
/// sections.csv (one row per station and profile), one SVG per station and
/// overview.svg, and sections.dxf (closed 3D polylines in world
/// coordinates, one layer per station); with --png the plots as PNG too.
#[derive(Debug, Args)]
pub struct SectionArgs {
    /// The closed mesh (see `oramg close`; .ply, .stl, .obj, .dxf or .glb)
    #[arg(value_name = "MESH")]
    input: PathBuf,
    /// Distance between stations, metres
    #[arg(long, value_name = "M", value_parser = positive)]
    every: f64,
    /// The station axis: auto (principal axis of the vertices), fit (a
    /// centreline fitted to the model's sections: a curved gallery), x, y,
    /// z, or a centreline CSV of x,y,z points
    #[arg(long, value_name = "AXIS", default_value = "auto")]
    axis: String,
    /// The folder to write the CSV, SVG and DXF files into
    #[arg(
        short = 'o',
        long = "output",
        value_name = "DIR",
        default_value = "sections"
    )]
    output: PathBuf,
    /// Also write each station's plot and the overview as PNG pictures
    /// (station_NNNN_±S.png, overview.png; 100 pixels a metre, a grid
    /// every metre, no text)
    #[arg(long)]
    png: bool,
    /// Flag a station whose chord error bound (the area the outline's
    /// chords can cut from a wall curved like the gallery, over its area)
    /// exceeds this share
    #[arg(long, value_name = "F", default_value_t = oramg::survey::section::DEFAULT_MAX_STATION_ERROR, value_parser = positive)]
    max_station_error: f64,
    /// Leave the corners where walls meet as the chords between their
    /// samples cut them (by default the outline is moved out onto the two
    /// walls there: a side wall meeting an end wall, a floor meeting a
    /// wall; each station's corners_m2 says how much area that added)
    #[arg(long)]
    no_corners: bool,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct StationReport {
    station_m: f64,
    profiles: usize,
    area_m2: f64,
    perimeter_m: f64,
    width_m: f64,
    height_m: f64,
    #[serde(flatten)]
    trust: StationTrust,
    flagged: bool,
    fully_seen: bool,
}

#[derive(Serialize)]
struct SectionReport<'a> {
    file: &'a str,
    axis: String,
    every_m: f64,
    max_station_error: f64,
    stations_flagged: usize,
    /// The stations seen all round about the scanner.
    fully_seen: Option<FullySeen>,
    output: &'a str,
    stations: Vec<StationReport>,
}

/// The text line saying which stations are fully seen.
fn fully_seen_line(f: Option<&FullySeen>, stations: usize) -> String {
    let Some(f) = f else {
        return format!("fully seen: none of the {stations} station(s) (every outline crosses a gallery end, or none has one)");
    };
    let side = |end: bool| {
        if end {
            "a gallery end spanned beyond it"
        } else {
            "the model's end beyond it"
        }
    };
    format!(
        "fully seen: {} of {stations} station(s), {} m to {} m ({} before, {} after){}",
        f.last - f.first + 1,
        f.from_m,
        f.to_m,
        side(f.end_before),
        side(f.end_after),
        if f.is_bounded() {
            "; `oramg volume` measures between them unless --whole"
        } else {
            ""
        }
    )
}

/// Runs `oramg section`.
pub fn run_section(a: &SectionArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let mesh = read_mesh(&a.input)?;
    let name = a.input.display().to_string();
    let axis = resolve_axis(&a.axis, &mesh)?;
    let cut = oramg::survey::section::sections(&mesh.vertices, &mesh.triangles, &axis, a.every)
        .with_context(|| format!("the sections of {name}"))?;
    let normals = oramg::survey::section::vertex_normals(&mesh.vertices, &mesh.triangles);
    // Where walls meet, the outline is moved from the chords out onto them
    // (unless --no-corners); each station says how much area that added.
    let sections: Vec<oramg::survey::section::Section> = if a.no_corners {
        cut.clone()
    } else {
        let walls = oramg::survey::corners::wall_normals(&mesh.vertices, &mesh.triangles, &normals);
        cut.iter()
            .map(|s| {
                oramg::survey::corners::reconstruct(
                    s,
                    &mesh.vertices,
                    &mesh.triangles,
                    &normals,
                    &walls,
                )
            })
            .collect()
    };
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("cannot create {}", a.output.display()))?;
    let write = |file: &str, body: String| -> anyhow::Result<()> {
        let path = a.output.join(file);
        std::fs::write(&path, body).with_context(|| format!("writing {}", path.display()))
    };
    let synthetic = mesh.synthetic.as_deref();
    let gallery_end = mesh.gallery_end.as_deref();
    let trust: Vec<StationTrust> = sections
        .iter()
        .zip(&cut)
        .map(|(s, chords)| {
            let mut t = s.trust_with(
                &mesh.vertices,
                &mesh.triangles,
                synthetic,
                gallery_end,
                &normals,
            );
            t.corners_m2 = s.area_m2() - chords.area_m2();
            t
        })
        .collect();
    // The scanner stands at the model's origin (as `close` takes it).
    let fully_seen = oramg::survey::section::fully_seen(&sections, &trust, [0.0; 3]);
    write(
        "sections.csv",
        drawings::csv(&sections, &trust, a.max_station_error),
    )?;
    for (k, s) in sections.iter().enumerate() {
        write(
            &drawings::station_file(k, s),
            drawings::station_svg(s, synthetic, &trust[k], a.max_station_error),
        )?;
    }
    write("overview.svg", drawings::overview_svg(&sections))?;
    write("sections.dxf", drawings::dxf(&sections, synthetic))?;
    if a.png {
        let picture = |file: &str, image: oramg::render::Image| -> anyhow::Result<()> {
            let path = a.output.join(file);
            let f =
                File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
            image
                .write_png(BufWriter::new(f))
                .with_context(|| format!("writing {}", path.display()))
        };
        for (k, s) in sections.iter().enumerate() {
            picture(&plots::station_file(k, s), plots::station_png(s, synthetic))?;
        }
        picture("overview.png", plots::overview_png(&sections))?;
    }
    let stations: Vec<StationReport> = sections
        .iter()
        .zip(&trust)
        .map(|(s, t)| {
            let (w, h) = s.extent_m();
            StationReport {
                station_m: s.station_m,
                profiles: s.profiles.len(),
                area_m2: s.area_m2(),
                perimeter_m: s.perimeter_m(),
                width_m: w,
                height_m: h,
                trust: *t,
                flagged: t.is_flagged(a.max_station_error),
                fully_seen: t.is_fully_seen(),
            }
        })
        .collect();
    let flagged: Vec<String> = stations
        .iter()
        .filter(|s| s.flagged)
        .map(|s| format!("{:.3}", s.station_m))
        .collect();
    if a.json {
        return out.json(&SectionReport {
            file: &name,
            axis: axis.describe(),
            every_m: a.every,
            max_station_error: a.max_station_error,
            stations_flagged: flagged.len(),
            fully_seen,
            output: &a.output.display().to_string(),
            stations,
        });
    }
    writeln!(
        out,
        "{name}: {} stations every {} m along {}",
        stations.len(),
        a.every,
        axis.describe()
    )?;
    for s in &stations {
        writeln!(
            out,
            "  station {:9.3} m: {} profile(s), area {:.4} m² ({}{}), perimeter {:.3} m ({:.0}% measured, longest chord {:.3} m), width {:.3} m, height {:.3} m",
            s.station_m,
            s.profiles,
            s.area_m2,
            // A station with no area (a flat cut, a face in the plane) has
            // no relative bound: said, not printed as ±inf%.
            if s.trust.chord_error_bound.is_finite() {
                format!("±{:.2}%", s.trust.chord_error_bound * 100.0)
            } else {
                "no area: bound undefined".to_string()
            },
            if s.flagged { ", FLAGGED" } else { "" },
            s.perimeter_m,
            s.trust.measured_fraction * 100.0,
            s.trust.longest_measured_chord_m.max(s.trust.longest_synthetic_chord_m),
            s.width_m,
            s.height_m
        )?;
    }
    if !flagged.is_empty() {
        writeln!(
            out,
            "{} of {} station(s) flagged: their chord error bound exceeds {}% (samples too far apart, or synthetic outline, for the area to be trusted; see --max-station-error): {} m",
            flagged.len(),
            stations.len(),
            a.max_station_error * 100.0,
            flagged.join(", ")
        )?;
    }
    writeln!(
        out,
        "{}",
        fully_seen_line(fully_seen.as_ref(), stations.len())
    )?;
    writeln!(
        out,
        "wrote {}/sections.csv, {} station SVGs, overview.svg, sections.dxf{}",
        a.output.display(),
        stations.len(),
        if a.png {
            format!(", {} station PNGs, overview.png", stations.len())
        } else {
            String::new()
        }
    )?;
    Ok(())
}
