//! A headless software renderer for meshes: orthographic views, a z-buffer,
//! two-sided Lambert shading of flat-coloured triangles, PNG out. No GPU or
//! display; all arithmetic in `f64` in a fixed order, so the same mesh and
//! options give the same bytes on every machine.

use std::io::Write;

/// Where the camera looks from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// From above, +X right, +Y up the image.
    Top,
    /// From below.
    Bottom,
    /// From −Y looking along +Y (the gallery's side), Z up.
    Front,
    /// From +Y.
    Back,
    /// From −X looking along +X (down the gallery), Z up.
    Left,
    /// From +X.
    Right,
    /// From (+X, −Y, +Z), the classic isometric corner, Z up.
    Iso,
}

impl View {
    /// Unit vector from the scene towards the camera, and the world
    /// direction that points up in the image.
    fn eye_and_up(self) -> ([f64; 3], [f64; 3]) {
        let s = 1.0 / 3f64.sqrt();
        match self {
            View::Top => ([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            View::Bottom => ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
            View::Front => ([0.0, -1.0, 0.0], [0.0, 0.0, 1.0]),
            View::Back => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            View::Left => ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            View::Right => ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            View::Iso => ([s, -s, s], [0.0, 0.0, 1.0]),
        }
    }
}

/// How to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The view.
    pub view: View,
    /// Magnification about the image centre (1: the mesh fills the image).
    pub zoom: f64,
    /// World point at the image centre (default: the centre of the mesh's
    /// projected bounds).
    pub center: Option<[f64; 3]>,
    /// Triangles with a corner above this height (Z, metres) are left out:
    /// a cut-away that opens a gallery's roof.
    pub cut_above: Option<f64>,
    /// Background colour.
    pub background: [u8; 3],
    /// Draw every triangle's edges darker (about a pixel wide), to show
    /// the mesh's structure in close-ups.
    pub edges: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 800,
            height: 600,
            view: View::Iso,
            zoom: 1.0,
            center: None,
            cut_above: None,
            background: [255, 255, 255],
            edges: false,
        }
    }
}

/// Largest image side, pixels.
pub const MAX_SIDE: u32 = 8192;

/// The most pixel tests a render may take: the sum over the triangles in
/// view of their bounding boxes on the image, counted before drawing. A
/// scan's mesh at the default size takes a few ten million; a file of
/// millions of triangles each spanning the image (a hostile OBJ rendered
/// for over a minute) is refused at once. About ten seconds of drawing on
/// one core of a small machine.
pub const MAX_PIXEL_TESTS: f64 = 2.0e9;

/// Why a render failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// Width or height outside 1..=[`MAX_SIDE`], or a zoom that is not a
    /// positive finite number.
    #[error("{0}")]
    Options(String),
    /// The view would take more than [`MAX_PIXEL_TESTS`] to draw.
    #[error(
        "drawing the {triangles} triangles in view would take {tests:.2e} pixel tests, more \
         than the {limit:.1e} a render may take (MAX_PIXEL_TESTS): a smaller image, or a mesh \
         of fewer large triangles"
    )]
    TooMuchWork {
        /// Triangles in view.
        triangles: usize,
        /// The pixel tests they need (their bounding boxes' area).
        tests: f64,
        /// The limit.
        limit: f64,
    },
    /// A triangle refers to a missing vertex, or the colours do not match
    /// the triangles.
    #[error("{0}")]
    Mesh(String),
    /// Encoding or writing the PNG failed.
    #[error("writing PNG: {0}")]
    Png(#[from] png::EncodingError),
}

/// An RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height` RGB triples.
    pub rgb: Vec<u8>,
    /// Pixels a triangle covers.
    pub covered: usize,
}

impl Image {
    /// Writes the image as an 8-bit RGB PNG (no timestamp or other
    /// varying chunk: the same image gives the same bytes).
    pub fn write_png<W: Write>(&self, out: W) -> Result<(), RenderError> {
        let mut encoder = png::Encoder::new(out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::High);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&self.rgb)?;
        writer.finish()?;
        Ok(())
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        a.map(|x| x / l)
    } else {
        a
    }
}

/// Renders `triangles` of `vertices` with one colour per triangle.
pub fn render(
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    face_colors: &[[u8; 3]],
    options: &RenderOptions,
) -> Result<Image, RenderError> {
    let (w, h) = (options.width, options.height);
    if !(1..=MAX_SIDE).contains(&w) || !(1..=MAX_SIDE).contains(&h) {
        return Err(RenderError::Options(format!(
            "the image size must be within 1..={MAX_SIDE} on each side, not {w}x{h}"
        )));
    }
    if !(options.zoom.is_finite() && options.zoom > 0.0) {
        return Err(RenderError::Options(format!(
            "the zoom must be a positive number, not {}",
            options.zoom
        )));
    }
    if face_colors.len() != triangles.len() {
        return Err(RenderError::Mesh(format!(
            "{} colours for {} triangles",
            face_colors.len(),
            triangles.len()
        )));
    }
    let n = vertices.len();
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= n))
    {
        return Err(RenderError::Mesh(format!(
            "a triangle {t:?} refers to a vertex past the {n} vertices"
        )));
    }
    let (eye, up) = options.view.eye_and_up();
    let right = normalize(cross(up, eye));
    let screen_up = cross(eye, right);
    // Light from over the viewer's left shoulder.
    let light = normalize([0, 1, 2].map(|a| eye[a] - 0.4 * right[a] + 0.6 * screen_up[a]));
    let cut = options.cut_above.unwrap_or(f64::INFINITY);
    let drawn: Vec<usize> = (0..triangles.len())
        .filter(|&k| {
            triangles[k]
                .iter()
                .all(|&i| f64::from(vertices[i as usize][2]) <= cut)
        })
        .collect();
    // Screen coordinates (before scaling) of the drawn triangles' corners.
    let project = |p: [f32; 3]| {
        let p = p.map(f64::from);
        (dot(p, right), dot(p, screen_up), dot(p, eye))
    };
    let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &k in &drawn {
        for &i in &triangles[k] {
            let (x, y, _) = project(vertices[i as usize]);
            lo_x = lo_x.min(x);
            hi_x = hi_x.max(x);
            lo_y = lo_y.min(y);
            hi_y = hi_y.max(y);
        }
    }
    let background = options.background;
    let mut rgb: Vec<u8> = background
        .iter()
        .copied()
        .cycle()
        .take(w as usize * h as usize * 3)
        .collect();
    let mut depth = vec![f64::NEG_INFINITY; w as usize * h as usize];
    if drawn.is_empty() {
        return Ok(Image {
            width: w,
            height: h,
            rgb,
            covered: 0,
        });
    }
    let (cx, cy) = match options.center {
        Some(c) => (dot(c, right), dot(c, screen_up)),
        None => ((lo_x + hi_x) / 2.0, (lo_y + hi_y) / 2.0),
    };
    // The projected bounds fill 94 % of the image's tighter side.
    let span = ((hi_x - lo_x) / f64::from(w)).max((hi_y - lo_y) / f64::from(h));
    let scale = if span > 0.0 {
        0.94 / span * options.zoom
    } else {
        1.0
    };
    let to_pixel = |x: f64, y: f64| {
        (
            f64::from(w) / 2.0 + (x - cx) * scale,
            f64::from(h) / 2.0 - (y - cy) * scale,
        )
    };
    // Every vertex on the image once: (pixel x, pixel y, depth).
    let screen: Vec<(f64, f64, f64)> = vertices
        .iter()
        .map(|&v| {
            let (x, y, z) = project(v);
            let (px, py) = to_pixel(x, y);
            (px, py, z)
        })
        .collect();
    // The drawing's cost, bounded before any pixel is drawn.
    let pixel_box = |k: usize| {
        let s = triangles[k].map(|i| screen[i as usize]);
        // The box's extent on one axis, clipped to the image's `side`.
        let span = |v: [f64; 3], side: u32| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
            let hi = v
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
                .min(f64::from(side));
            (hi - lo + 1.0).max(0.0)
        };
        span(s.map(|p| p.0), w) * span(s.map(|p| p.1), h)
    };
    let tests: f64 = drawn.iter().map(|&k| pixel_box(k)).sum();
    if tests.is_nan() || tests > MAX_PIXEL_TESTS {
        return Err(RenderError::TooMuchWork {
            triangles: drawn.len(),
            tests,
            limit: MAX_PIXEL_TESTS,
        });
    }
    for &k in &drawn {
        let t = triangles[k];
        let p = t.map(|i| vertices[i as usize].map(f64::from));
        let normal = normalize(cross(
            [0, 1, 2].map(|a| p[1][a] - p[0][a]),
            [0, 1, 2].map(|a| p[2][a] - p[0][a]),
        ));
        // Two-sided: a scan is an open surface, seen from either side.
        let shade = 0.3 + 0.7 * dot(normal, light).abs();
        let base = face_colors[k];
        let color = base.map(|c| (f64::from(c) * shade).round().min(255.0) as u8);
        let s = t.map(|i| screen[i as usize]);
        let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[2].0 - s[0].0) * (s[1].1 - s[0].1);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        let min_x = s.iter().map(|v| v.0).fold(f64::INFINITY, f64::min);
        let max_x = s.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
        let min_y = s.iter().map(|v| v.1).fold(f64::INFINITY, f64::min);
        let max_y = s.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
        // Pixel distance to the edge opposite corner i is w_i times the
        // triangle's height over that edge, |area| / |edge|.
        let edge_len = |a: (f64, f64, f64), b: (f64, f64, f64)| {
            ((b.0 - a.0) * (b.0 - a.0) + (b.1 - a.1) * (b.1 - a.1)).sqrt()
        };
        let heights = [
            area.abs() / edge_len(s[1], s[2]),
            area.abs() / edge_len(s[2], s[0]),
            area.abs() / edge_len(s[0], s[1]),
        ];
        let edge_color = color.map(|c| (f64::from(c) * 0.55).round() as u8);
        let x0 = (min_x - 0.5).ceil().max(0.0);
        let x1 = (max_x - 0.5).floor().min(f64::from(w) - 1.0);
        let y0 = (min_y - 0.5).ceil().max(0.0);
        let y1 = (max_y - 0.5).floor().min(f64::from(h) - 1.0);
        if x0 > x1 || y0 > y1 {
            continue;
        }
        for py in y0 as usize..=y1 as usize {
            let y = py as f64 + 0.5;
            for px in x0 as usize..=x1 as usize {
                let x = px as f64 + 0.5;
                // Barycentric weights by edge functions, sign-normalised.
                let e = |a: (f64, f64, f64), b: (f64, f64, f64)| {
                    ((b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0)) / area
                };
                let w0 = e(s[1], s[2]);
                let w1 = e(s[2], s[0]);
                let w2 = e(s[0], s[1]);
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * s[0].2 + w1 * s[1].2 + w2 * s[2].2;
                let at = py * w as usize + px;
                if z > depth[at] {
                    depth[at] = z;
                    let on_edge = options.edges
                        && (w0 * heights[0] < 0.6
                            || w1 * heights[1] < 0.6
                            || w2 * heights[2] < 0.6);
                    let c = if on_edge { edge_color } else { color };
                    rgb[at * 3..at * 3 + 3].copy_from_slice(&c);
                }
            }
        }
    }
    let covered = depth.iter().filter(|d| d.is_finite()).count();
    Ok(Image {
        width: w,
        height: h,
        rgb,
        covered,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_seen_from_above_fills_the_image_and_the_nearer_wins() {
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.25, 0.25, 1.0],
            [0.75, 0.25, 1.0],
            [0.5, 0.75, 1.0],
        ];
        let t = [[0, 1, 2], [0, 2, 3], [4, 5, 6]];
        let colors = [[200, 0, 0], [200, 0, 0], [0, 0, 200]];
        let options = RenderOptions {
            width: 50,
            height: 50,
            view: View::Top,
            ..RenderOptions::default()
        };
        let image = render(&v, &t, &colors, &options).unwrap();
        assert_eq!(image.rgb.len(), 50 * 50 * 3);
        // 94 % of 50 pixels square, give or take the edges.
        assert!(
            (44 * 44..=48 * 48).contains(&image.covered),
            "{}",
            image.covered
        );
        let centre = (25 * 50 + 25) * 3;
        let px = &image.rgb[centre..centre + 3];
        assert!(
            px[2] > 0 && px[0] == 0,
            "the raised blue triangle is in front: {px:?}"
        );
        let corner = (4 * 50 + 4) * 3;
        assert!(image.rgb[corner] > 0 && image.rgb[corner + 2] == 0);
        assert_eq!(
            &image.rgb[..3],
            &[255, 255, 255],
            "background at the very corner"
        );
        // From below the red square hides the blue triangle.
        let below = render(
            &v,
            &t,
            &colors,
            &RenderOptions {
                view: View::Bottom,
                ..options
            },
        )
        .unwrap();
        assert!(below.rgb[centre] > 0 && below.rgb[centre + 2] == 0);
        // The cut-away leaves the raised triangle out.
        let cut = render(
            &v,
            &t,
            &colors,
            &RenderOptions {
                cut_above: Some(0.5),
                ..options
            },
        )
        .unwrap();
        assert!(cut.rgb[centre] > 0 && cut.rgb[centre + 2] == 0);
    }

    #[test]
    fn bad_options_and_meshes_are_errors() {
        let v = [[0.0f32; 3]; 3];
        let t = [[0, 1, 2]];
        let c = [[1u8; 3]];
        for (w, h) in [(0, 10), (10, 0), (MAX_SIDE + 1, 10)] {
            let o = RenderOptions {
                width: w,
                height: h,
                ..RenderOptions::default()
            };
            assert!(matches!(
                render(&v, &t, &c, &o),
                Err(RenderError::Options(_))
            ));
        }
        let o = RenderOptions {
            zoom: 0.0,
            ..RenderOptions::default()
        };
        assert!(matches!(
            render(&v, &t, &c, &o),
            Err(RenderError::Options(_))
        ));
        let o = RenderOptions::default();
        assert!(matches!(
            render(&v, &[[0, 1, 3]], &c, &o),
            Err(RenderError::Mesh(_))
        ));
        assert!(matches!(render(&v, &t, &[], &o), Err(RenderError::Mesh(_))));
        // Nothing to draw is a blank image, not an error.
        let blank = render(&[], &[], &[], &o).unwrap();
        assert_eq!(blank.covered, 0);
        // Triangles each spanning the image: a few are drawn, thousands
        // are refused before any pixel is.
        // (Seen edge-on from no axis; each fills the image's tighter side,
        // so its box covers well over 1000 pixels.)
        let big = [[0.0f32, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 1.0]];
        let n = (MAX_PIXEL_TESTS / 1000.0) as usize;
        let many = vec![[0u32, 1, 2]; n];
        let colours = vec![[9u8; 3]; n];
        match render(&big, &many, &colours, &o) {
            Err(RenderError::TooMuchWork {
                triangles, tests, ..
            }) => {
                assert_eq!(triangles, n);
                assert!(tests > MAX_PIXEL_TESTS);
            }
            other => panic!("{other:?}"),
        }
        assert!(
            render(&big, &many[..10], &colours[..10], &o)
                .unwrap()
                .covered
                > 0
        );
    }
}
