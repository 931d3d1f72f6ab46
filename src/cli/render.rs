//! `oramg render`: a PLY mesh drawn headlessly to a PNG.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use oramg::color;
use oramg::io::import::read_mesh_file;
use oramg::io::ply::PlyMesh;
use oramg::render::{render, RenderOptions, View};
use serde::Serialize;

use super::output::Stdout;
use super::report::ms_since;

/// Renders a mesh to a PNG, without a GPU or a display.
///
/// An orthographic view with a z-buffer and two-sided Lambert shading,
/// each triangle in one colour: the file's own vertex colours (auto), or
/// by donut, seam, synthetic (the `synthetic` face property of closed
/// meshes), reflectivity, or distance to the simulated gallery's true
/// surface (error; for `oramg demo` meshes).
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The mesh (.ply, .stl, .obj, .dxf or .glb, by extension; colours by
    /// donut and reflectivity need PLY's vertex properties)
    #[arg(value_name = "MESH")]
    mesh: PathBuf,
    /// The PNG to write
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE.png",
        default_value = "view.png"
    )]
    output: PathBuf,
    /// Where the camera looks from (side = front)
    #[arg(long, value_enum, default_value_t = ViewChoice::Iso)]
    view: ViewChoice,
    /// What colours the triangles: auto takes the file's red/green/blue
    /// vertex colours where it has them, else plain grey
    #[arg(long, value_enum, default_value_t = RenderColor::Auto)]
    color: RenderColor,
    /// Image size, pixels, WIDTHxHEIGHT (each 1..=8192)
    #[arg(long, value_name = "WxH", default_value = "800x600", value_parser = parse_size)]
    size: (u32, u32),
    /// Magnification about the image centre
    #[arg(long, value_name = "F", default_value_t = 1.0, value_parser = parse_zoom, allow_negative_numbers = true)]
    zoom: f64,
    /// The point at the image centre, metres [default: the centre of the
    /// mesh's bounds]
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point, allow_hyphen_values = true)]
    center: Option<[f64; 3]>,
    /// Leave out triangles with a corner above this height (Z, metres), to
    /// look into a gallery
    #[arg(long, value_name = "Z", allow_negative_numbers = true, value_parser = parse_finite)]
    cut_above: Option<f64>,
    /// Draw the triangles' edges
    #[arg(long)]
    edges: bool,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

/// `--view`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ViewChoice {
    /// From the (+X, −Y, +Z) corner.
    Iso,
    /// From above.
    Top,
    /// From below.
    Bottom,
    /// From −Y (alias side).
    #[value(alias = "side")]
    Front,
    /// From +Y.
    Back,
    /// From −X.
    Left,
    /// From +X.
    Right,
}

impl From<ViewChoice> for View {
    fn from(v: ViewChoice) -> Self {
        match v {
            ViewChoice::Iso => View::Iso,
            ViewChoice::Top => View::Top,
            ViewChoice::Bottom => View::Bottom,
            ViewChoice::Front => View::Front,
            ViewChoice::Back => View::Back,
            ViewChoice::Left => View::Left,
            ViewChoice::Right => View::Right,
        }
    }
}

/// `--color` of `render`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RenderColor {
    /// The file's vertex colours, else plain.
    Auto,
    /// Plain grey.
    Plain,
    /// The `donut` vertex property (`oramg mesh --vertex-ids`).
    Donut,
    /// The `seam` face property.
    Seam,
    /// The `synthetic` face property (none synthetic where absent).
    Synthetic,
    /// The `reflectivity` vertex property.
    Reflectivity,
    /// Distance to the simulated gallery's true surface (0 to 2 cm).
    Error,
}

fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{text}' is not WIDTHxHEIGHT"))?;
    let side = |s: &str| -> Result<u32, String> {
        let n: u32 = s
            .parse()
            .map_err(|_| format!("'{s}' is not a whole number"))?;
        if !(1..=oramg::render::MAX_SIDE).contains(&n) {
            return Err(format!("{n} is outside 1..={}", oramg::render::MAX_SIDE));
        }
        Ok(n)
    };
    Ok((side(w)?, side(h)?))
}

fn parse_finite(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{text}' is not a finite number")),
    }
}

fn parse_zoom(text: &str) -> Result<f64, String> {
    let v = parse_finite(text)?;
    if v <= 0.0 {
        return Err("must be above 0".into());
    }
    Ok(v)
}

fn parse_point(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [x, y, z] = parts[..] else {
        return Err(format!("'{text}' is not X,Y,Z"));
    };
    Ok([parse_finite(x)?, parse_finite(y)?, parse_finite(z)?])
}

#[derive(Serialize)]
struct RenderReport<'a> {
    mesh: &'a str,
    output: &'a str,
    width: u32,
    height: u32,
    triangles: usize,
    covered_pixels: usize,
    covered_fraction: f64,
    render_ms: f64,
}

/// Per-triangle colours of `choice` for `mesh`.
fn face_colors(mesh: &PlyMesh, choice: RenderColor, name: &str) -> anyhow::Result<Vec<[u8; 3]>> {
    let t = &mesh.triangles;
    let flag = |property: &str| -> Vec<[u8; 3]> {
        let values = mesh.face_scalar(property);
        (0..t.len())
            .map(|k| match values {
                Some(v) if v[k] != 0.0 => color::FLAGGED,
                _ => color::PLAIN,
            })
            .collect()
    };
    // A scalar per vertex, ramped: each triangle takes its corners' mean.
    let ramped = |values: &[f64], top: f64| -> Vec<[u8; 3]> {
        t.iter()
            .map(|tri| {
                let mean = tri.iter().map(|&i| values[i as usize]).sum::<f64>() / 3.0;
                color::ramp(mean / top)
            })
            .collect()
    };
    Ok(match choice {
        RenderColor::Plain => vec![color::PLAIN; t.len()],
        RenderColor::Auto => {
            let rgb = ["red", "green", "blue"].map(|c| mesh.vertex_scalar(c));
            match rgb {
                [Some(r), Some(g), Some(b)] => t
                    .iter()
                    .map(|tri| {
                        let mean = |c: &[f64]| {
                            let s: f64 = tri.iter().map(|&i| c[i as usize]).sum();
                            (s / 3.0).round().clamp(0.0, 255.0) as u8
                        };
                        [mean(r), mean(g), mean(b)]
                    })
                    .collect(),
                _ => vec![color::PLAIN; t.len()],
            }
        }
        RenderColor::Donut => {
            let Some(d) = mesh.vertex_scalar("donut") else {
                bail!(
                    "--color donut: {name} has no 'donut' vertex property (write it with \
                     `oramg mesh --vertex-ids`, or colour the export with --color donut and render with --color auto)"
                );
            };
            // The lowest donut among the corners: seams between two donuts
            // take one of them, the same one every time.
            t.iter()
                .map(|tri| {
                    let lowest = tri
                        .iter()
                        .map(|&i| d[i as usize])
                        .fold(f64::INFINITY, f64::min);
                    color::categorical(lowest.max(0.0) as usize)
                })
                .collect()
        }
        RenderColor::Seam => {
            if mesh.face_scalar("seam").is_none() {
                bail!("--color seam: {name} has no 'seam' face property");
            }
            flag("seam")
        }
        RenderColor::Synthetic => {
            if mesh.face_scalar("synthetic").is_none() {
                let _ = writeln!(
                    std::io::stderr(),
                    "oramg: {name} has no 'synthetic' face property: no triangle is drawn as synthetic"
                );
            }
            flag("synthetic")
        }
        RenderColor::Reflectivity => {
            let Some(r) = mesh.vertex_scalar("reflectivity") else {
                bail!("--color reflectivity: {name} has no 'reflectivity' vertex property");
            };
            ramped(r, color::ramp_top(r))
        }
        RenderColor::Error => {
            let e = color::gallery_error(&mesh.vertices);
            ramped(&e, color::ERROR_RAMP_TOP_M)
        }
    })
}

/// Runs `oramg render`.
pub fn run(a: &RenderArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let path = &a.mesh;
    let name = path.display().to_string();
    let mesh = read_mesh_file(path).with_context(|| format!("reading {name}"))?;
    let colors = face_colors(&mesh, a.color, &name).with_context(|| format!("colouring {name}"))?;
    let options = RenderOptions {
        width: a.size.0,
        height: a.size.1,
        view: a.view.into(),
        zoom: a.zoom,
        center: a.center,
        cut_above: a.cut_above,
        edges: a.edges,
        ..RenderOptions::default()
    };
    let t = Instant::now();
    let image = render(&mesh.vertices, &mesh.triangles, &colors, &options)
        .with_context(|| format!("rendering {name}"))?;
    let render_ms = ms_since(t);
    let png =
        File::create(&a.output).with_context(|| format!("cannot create {}", a.output.display()))?;
    image
        .write_png(BufWriter::new(png))
        .with_context(|| format!("writing {}", a.output.display()))?;
    let fraction = image.covered as f64 / (f64::from(image.width) * f64::from(image.height));
    if a.json {
        let output = a.output.display().to_string();
        return out.json(&RenderReport {
            mesh: &name,
            output: &output,
            width: image.width,
            height: image.height,
            triangles: mesh.triangles.len(),
            covered_pixels: image.covered,
            covered_fraction: fraction,
            render_ms,
        });
    }
    writeln!(
        out,
        "rendered {} triangles of {name}: {}x{} pixels, {:.1}% covered, {render_ms:.1} ms",
        mesh.triangles.len(),
        image.width,
        image.height,
        fraction * 100.0
    )?;
    writeln!(out, "wrote {}", a.output.display())?;
    Ok(())
}
