//! Section plots as PNG pictures (the SVGs' raster twins, for viewers and
//! reports that take no SVG): one per station and an overview, drawn here
//! on [`crate::render::Image`] (no text: the figures are in the CSV and the
//! SVGs; a grid every metre gives the scale).
//!
//! A station's picture: the section filled (even-odd over its profiles, so
//! a pillar's hole stays open), its outline, the plane's origin as a red
//! cross; width to the right, height up, [`PIXELS_PER_M`] pixels a metre,
//! 0.3 m of margin. The overview: every station's outline, blue to red
//! along the axis, over the grid, and below it the section area along the
//! axis (its frame spans the stations and zero to the largest area).

use crate::render::{Image, MAX_SIDE};
use crate::survey::drawings::{area_chart_span, bounds, synthetic_run_indices};
use crate::survey::section::Section;

/// Scale of the plots.
pub const PIXELS_PER_M: f64 = 100.0;

const MARGIN_M: f64 = 0.3;
const BACKGROUND: [u8; 3] = [255, 255, 255];
const GRID: [u8; 3] = [225, 225, 225];
const FILL: [u8; 3] = [216, 228, 240];
const OUTLINE: [u8; 3] = [31, 78, 121];
const ORIGIN: [u8; 3] = [170, 0, 0];
/// The outline where it runs on synthetic surface (closed holes, caps).
const SYNTHETIC: [u8; 3] = [224, 112, 0];

/// A canvas over plane coordinates `[min w, min h, max w, max h]` (metres)
/// with `extra` rows below for a chart.
struct Canvas {
    image: Image,
    w0: f64,
    h1: f64,
}

impl Canvas {
    fn new(b: [f64; 4], extra: u32) -> Canvas {
        let side = |lo: f64, hi: f64| {
            (((hi - lo + 2.0 * MARGIN_M) * PIXELS_PER_M).ceil() as u32).clamp(1, MAX_SIDE)
        };
        let (width, height) = (side(b[0], b[2]), (side(b[1], b[3]) + extra).min(MAX_SIDE));
        let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
        for _ in 0..width as usize * height as usize {
            rgb.extend_from_slice(&BACKGROUND);
        }
        Canvas {
            image: Image {
                width,
                height,
                rgb,
                covered: 0,
            },
            w0: b[0] - MARGIN_M,
            h1: b[3] + MARGIN_M,
        }
    }

    /// Pixel coordinates (x right, y down) of a plane point.
    fn at(&self, q: [f64; 2]) -> [f64; 2] {
        [
            (q[0] - self.w0) * PIXELS_PER_M,
            (self.h1 - q[1]) * PIXELS_PER_M,
        ]
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.image.width && (y as u32) < self.image.height {
            let i = (y as usize * self.image.width as usize + x as usize) * 3;
            self.image.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A line of about `thick` pixels between two pixel positions.
    fn line(&mut self, a: [f64; 2], b: [f64; 2], thick: i64, c: [u8; 3]) {
        let steps = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil().max(1.0) as usize;
        if steps > 4 * MAX_SIDE as usize {
            return;
        }
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            for dy in 0..thick {
                for dx in 0..thick {
                    self.put(
                        x.floor() as i64 + dx - thick / 2,
                        y.floor() as i64 + dy - thick / 2,
                        c,
                    );
                }
            }
        }
    }

    /// A grid line every metre over the plot area (rows above `rows`).
    fn grid(&mut self, rows: u32) {
        let (w, h) = (self.image.width as f64, f64::from(rows));
        let first_w = (self.w0).ceil();
        let mut m = first_w;
        while (m - self.w0) * PIXELS_PER_M < w {
            let x = (m - self.w0) * PIXELS_PER_M;
            self.line([x, 0.0], [x, h - 1.0], 1, GRID);
            m += 1.0;
        }
        let mut m = self.h1.floor();
        while (self.h1 - m) * PIXELS_PER_M < h {
            let y = (self.h1 - m) * PIXELS_PER_M;
            self.line([0.0, y], [w - 1.0, y], 1, GRID);
            m -= 1.0;
        }
    }

    /// Fills the profiles with the even-odd rule, pixel centres inside.
    fn fill(&mut self, profiles: &[&[[f64; 2]]], c: [u8; 3]) -> usize {
        let polygons: Vec<Vec<[f64; 2]>> = profiles
            .iter()
            .map(|p| p.iter().map(|&q| self.at(q)).collect())
            .collect();
        let mut filled = 0;
        let mut crossings: Vec<f64> = Vec::new();
        for y in 0..self.image.height {
            let yc = f64::from(y) + 0.5;
            crossings.clear();
            for poly in &polygons {
                for k in 0..poly.len() {
                    let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                    if (a[1] > yc) != (b[1] > yc) {
                        crossings.push(a[0] + (yc - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                    }
                }
            }
            crossings.sort_by(f64::total_cmp);
            for pair in crossings.chunks_exact(2) {
                let from = (pair[0] - 0.5).ceil().max(0.0) as i64;
                let to = ((pair[1] - 0.5).floor() as i64).min(i64::from(self.image.width) - 1);
                for x in from..=to {
                    self.put(x, i64::from(y), c);
                    filled += 1;
                }
            }
        }
        filled
    }

    fn outline(&mut self, points: &[[f64; 2]], thick: i64, c: [u8; 3]) {
        for k in 0..points.len() {
            let (a, b) = (points[k], points[(k + 1) % points.len()]);
            self.line(self.at(a), self.at(b), thick, c);
        }
    }
}

/// One station's plot; `covered` counts the filled pixels (the section's
/// area in pixels, [`PIXELS_PER_M`]² a square metre). The outline on
/// synthetic surface (`synthetic[t]`: triangle `t` added when closing) is
/// drawn in orange, thicker.
pub fn station_png(s: &Section, synthetic: Option<&[bool]>) -> Image {
    let profiles: Vec<&[[f64; 2]]> = s.profiles.iter().map(|p| &p.points_2d[..]).collect();
    let mut canvas = Canvas::new(bounds(profiles.iter().copied()), 0);
    let rows = canvas.image.height;
    canvas.grid(rows);
    canvas.image.covered = canvas.fill(&profiles, FILL);
    for p in &profiles {
        canvas.outline(p, 2, OUTLINE);
    }
    if let Some(flags) = synthetic {
        for p in &s.profiles {
            for run in synthetic_run_indices(p, flags) {
                for w in run.windows(2) {
                    let (a, b) = (canvas.at(p.points_2d[w[0]]), canvas.at(p.points_2d[w[1]]));
                    canvas.line(a, b, 4, SYNTHETIC);
                }
            }
        }
    }
    let o = canvas.at([0.0, 0.0]);
    canvas.line([o[0] - 10.0, o[1]], [o[0] + 10.0, o[1]], 2, ORIGIN);
    canvas.line([o[0], o[1] - 10.0], [o[0], o[1] + 10.0], 2, ORIGIN);
    canvas.image
}

/// All stations' outlines overlaid, with the area along the axis below.
pub fn overview_png(sections: &[Section]) -> Image {
    let b = bounds(
        sections
            .iter()
            .flat_map(|s| s.profiles.iter().map(|p| &p.points_2d[..])),
    );
    let chart = 250u32;
    let mut canvas = Canvas::new(b, chart + 40);
    let plot_rows = canvas.image.height - chart - 40;
    canvas.grid(plot_rows);
    let n = sections.len().max(1) as f64;
    for (k, s) in sections.iter().enumerate() {
        let f = k as f64 / (n - 1.0).max(1.0);
        let colour = [(40.0 + 200.0 * f) as u8, 60, (240.0 - 200.0 * f) as u8];
        for p in &s.profiles {
            canvas.outline(&p.points_2d, 1, colour);
        }
    }
    // The chart: a frame, and the area along the axis inside it.
    let (w, top) = (f64::from(canvas.image.width), f64::from(plot_rows + 20));
    let bottom = top + f64::from(chart);
    let frame = [
        [10.0, top],
        [w - 10.0, top],
        [w - 10.0, bottom],
        [10.0, bottom],
    ];
    for k in 0..4 {
        canvas.line(frame[k], frame[(k + 1) % 4], 1, [136, 136, 136]);
    }
    let (s_lo, s_hi, a_max) = area_chart_span(sections);
    let point = |s: &Section| {
        [
            10.0 + (w - 20.0) * (s.station_m - s_lo) / (s_hi - s_lo).max(1e-9),
            bottom - f64::from(chart) * s.area_m2() / a_max,
        ]
    };
    for pair in sections.windows(2) {
        canvas.line(point(&pair[0]), point(&pair[1]), 2, OUTLINE);
    }
    canvas.image
}

/// The PNG file name of station `k` (the SVG's, `.png`).
pub fn station_file(k: usize, s: &Section) -> String {
    format!("{}.png", crate::survey::drawings::station_stem(k, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::section::cut;

    /// A box 4 m wide (y) and 3 m high (z), 2 m long (x), closed.
    fn box_mesh() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        crate::mesh::test_box([-1.0, -2.0, -1.5], [1.0, 2.0, 1.5])
    }

    #[test]
    fn a_station_plot_fills_its_area_and_is_deterministic() {
        let (v, t) = box_mesh();
        let s = cut(&v, &t, [1.0, 0.0, 0.0], [0.0; 3], 0.0).unwrap();
        assert!((s.area_m2() - 12.0).abs() < 1e-9, "{}", s.area_m2());
        let img = station_png(&s, None);
        // 4 m × 3 m plus 0.3 m of margin each side, 100 px a metre.
        assert_eq!((img.width, img.height), (460, 360));
        // The filled pixels are the area (to the outline's pixels).
        let expected = 12.0 * PIXELS_PER_M * PIXELS_PER_M;
        assert!(
            (img.covered as f64 - expected).abs() / expected < 0.01,
            "{} pixels",
            img.covered
        );
        let count = |c: [u8; 3]| img.rgb.chunks(3).filter(|p| *p == c).count();
        assert!(count(OUTLINE) > 2 * 700, "outline");
        assert!(count(ORIGIN) > 0, "origin");
        assert!(count(BACKGROUND) > 0 && count(GRID) > 0);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        img.write_png(&mut a).unwrap();
        station_png(&s, None).write_png(&mut b).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn the_overview_draws_every_station_and_the_area_chart() {
        let (v, t) = box_mesh();
        let sections: Vec<Section> = [-0.5, 0.0, 0.5]
            .iter()
            .map(|&x| cut(&v, &t, [1.0, 0.0, 0.0], [x, 0.0, 0.0], x).unwrap())
            .collect();
        let img = overview_png(&sections);
        assert_eq!((img.width, img.height), (460, 360 + 290));
        let blue_to_red = |c: &[u8]| c[1] == 60 && c[0] >= 40 && c[2] >= 40;
        assert!(img.rgb.chunks(3).filter(|c| blue_to_red(c)).count() > 1000);
        // The chart's area line (all three stations 12 m²: along the top).
        let chart_top = 360 + 20;
        let row = &img.rgb[chart_top as usize * img.width as usize * 3..][..img.width as usize * 3];
        assert!(row.chunks(3).filter(|p| *p == OUTLINE).count() > 300);
    }
}
