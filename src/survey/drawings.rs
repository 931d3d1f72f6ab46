//! Sections written for people and planning software: a CSV table, SVG
//! plots (one per station and an overview) and a DXF of closed 3D
//! polylines.
//!
//! The DXF is the minimal R12 form every DXF reader takes: only an
//! `ENTITIES` section, each profile one `POLYLINE` (flag 9: closed, 3D)
//! with its `VERTEX` entities (flag 32) and a `SEQEND`, in world
//! coordinates (metres), on a layer per station (`S0000`, `S0001`, …).
//! It is written here rather than through a DXF crate: the form is a few
//! dozen group codes, and the crates that write it pull in image and
//! encoding libraries the tool does not otherwise need.

use std::fmt::Write as _;

use crate::survey::section::{Section, StationTrust};

/// The CSV table: one row per station and profile, with the station's
/// trust ([`Section::trust`], one per section; `flagged` 1 where its area
/// chord error bound exceeds `max_error`).
pub fn csv(sections: &[Section], trust: &[StationTrust], max_error: f64) -> String {
    let mut s = String::from(
        "station,station_m,profile,points,area_m2,perimeter_m,width_m,height_m,\
         station_area_m2,station_perimeter_m,station_width_m,station_height_m,\
         measured_fraction,synthetic_m,longest_measured_chord_m,longest_synthetic_chord_m,\
         chord_error_bound,flagged\n",
    );
    for (k, sec) in sections.iter().enumerate() {
        let (w, h) = sec.extent_m();
        let t = trust.get(k);
        let trust_columns = t.map_or(",,,,,".to_string(), |t| {
            format!(
                "{:.4},{:.4},{:.4},{:.4},{:.6},{}",
                t.measured_fraction,
                t.synthetic_m,
                t.longest_measured_chord_m,
                t.longest_synthetic_chord_m,
                t.chord_error_bound,
                u8::from(t.is_flagged(max_error))
            )
        });
        for (j, p) in sec.profiles.iter().enumerate() {
            let _ = writeln!(
                s,
                "{k},{:.4},{j},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{trust_columns}",
                sec.station_m,
                p.points.len(),
                p.area_m2,
                p.perimeter_m,
                p.width_m,
                p.height_m,
                sec.area_m2(),
                sec.perimeter_m(),
                w,
                h
            );
        }
    }
    s
}

/// The SVG file name of station `k`.
pub fn station_file(k: usize, s: &Section) -> String {
    format!("{}.svg", station_stem(k, s))
}

/// Station `k`'s file name without its extension (its SVG and PNG plots).
pub(crate) fn station_stem(k: usize, s: &Section) -> String {
    format!("station_{k:04}_{:+.3}m", s.station_m)
}

/// Bounds of the profiles in the plane frame: `[min w, min h, max w, max h]`.
pub(crate) fn bounds<'a>(profiles: impl Iterator<Item = &'a [[f64; 2]]>) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in profiles {
        for q in p {
            b[0] = b[0].min(q[0]);
            b[1] = b[1].min(q[1]);
            b[2] = b[2].max(q[0]);
            b[3] = b[3].max(q[1]);
        }
    }
    if !b[0].is_finite() {
        return [-1.0, -1.0, 1.0, 1.0];
    }
    b
}

/// An SVG path of a closed profile, y up, in millimetres.
fn path(points: &[[f64; 2]]) -> String {
    let mut d = String::new();
    for (k, q) in points.iter().enumerate() {
        let _ = write!(
            d,
            "{}{:.1},{:.1}",
            if k == 0 { "M" } else { " L" },
            q[0] * 1000.0,
            -q[1] * 1000.0
        );
    }
    d.push_str(" Z");
    d
}

fn svg_open(b: [f64; 4], margin_m: f64, extra_h_mm: f64) -> String {
    let (x, y) = ((b[0] - margin_m) * 1000.0, (-b[3] - margin_m) * 1000.0);
    let (w, h) = (
        (b[2] - b[0] + 2.0 * margin_m) * 1000.0,
        (b[3] - b[1] + 2.0 * margin_m) * 1000.0 + extra_h_mm,
    );
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"{x:.1} {y:.1} {w:.1} {h:.1}\" \
         width=\"{:.0}mm\" height=\"{:.0}mm\">\n",
        w / 20.0,
        h / 20.0
    )
}

/// One station's plot (scale 1:20 on paper; width right, height up).
pub fn station_svg(s: &Section) -> String {
    let b = bounds(s.profiles.iter().map(|p| &p.points_2d[..]));
    let margin = 0.3;
    let mut out = svg_open(b, margin, 400.0);
    let _ = writeln!(
        out,
        "<g fill-rule=\"evenodd\"><path d=\"{}\" fill=\"#d8e4f0\" stroke=\"#1f4e79\" stroke-width=\"15\"/></g>",
        s.profiles
            .iter()
            .map(|p| path(&p.points_2d))
            .collect::<Vec<_>>()
            .join(" ")
    );
    // The plane's origin (on the axis) as a cross.
    let _ = writeln!(
        out,
        "<path d=\"M-100,0 L100,0 M0,-100 L0,100\" stroke=\"#a00\" stroke-width=\"10\"/>"
    );
    let (w, h) = s.extent_m();
    let text_y = (-b[1] + margin) * 1000.0 + 250.0;
    let _ = writeln!(
        out,
        "<text x=\"{:.1}\" y=\"{text_y:.1}\" font-family=\"sans-serif\" font-size=\"160\">\
         station {:.3} m: area {:.3} m², perimeter {:.3} m, width {:.3} m, height {:.3} m</text>",
        (b[0] - margin) * 1000.0 + 50.0,
        s.station_m,
        s.area_m2(),
        s.perimeter_m(),
        w,
        h
    );
    out.push_str("</svg>\n");
    out
}

/// All stations' profiles overlaid, with the area along the axis below.
pub fn overview_svg(sections: &[Section]) -> String {
    let b = bounds(
        sections
            .iter()
            .flat_map(|s| s.profiles.iter().map(|p| &p.points_2d[..])),
    );
    let margin = 0.3;
    let chart_h = 2500.0;
    let mut out = svg_open(b, margin, chart_h + 600.0);
    let n = sections.len().max(1) as f64;
    for (k, s) in sections.iter().enumerate() {
        // Blue to red along the axis.
        let f = k as f64 / (n - 1.0).max(1.0);
        let colour = format!(
            "rgb({},{},{})",
            (40.0 + 200.0 * f) as u8,
            60,
            (240.0 - 200.0 * f) as u8
        );
        for p in &s.profiles {
            let _ = writeln!(
                out,
                "<path d=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"8\"/>",
                path(&p.points_2d)
            );
        }
    }
    // Area along the axis, scaled into the chart below the profiles.
    let x0 = (b[0] - margin) * 1000.0;
    let width = (b[2] - b[0] + 2.0 * margin) * 1000.0;
    let top = (-b[1] + margin) * 1000.0 + 300.0;
    let (s_lo, s_hi, a_max) = area_chart_span(sections);
    let mut line = String::new();
    for (k, s) in sections.iter().enumerate() {
        let x = x0 + width * (s.station_m - s_lo) / (s_hi - s_lo).max(1e-9);
        let y = top + chart_h * (1.0 - s.area_m2() / a_max);
        let _ = write!(line, "{}{x:.1},{y:.1}", if k == 0 { "M" } else { " L" });
    }
    let _ = writeln!(
        out,
        "<rect x=\"{x0:.1}\" y=\"{top:.1}\" width=\"{width:.1}\" height=\"{chart_h:.1}\" fill=\"none\" stroke=\"#888\" stroke-width=\"5\"/>\n\
         <path d=\"{line}\" fill=\"none\" stroke=\"#1f4e79\" stroke-width=\"15\"/>\n\
         <text x=\"{:.1}\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"140\">\
         {} stations, {:.3} m to {:.3} m; section area up to {:.3} m²</text>",
        x0 + 50.0,
        top + chart_h + 200.0,
        sections.len(),
        s_lo,
        s_hi,
        a_max
    );
    out.push_str("</svg>\n");
    out
}

/// The overview chart's extent: first and last station, largest area.
pub(crate) fn area_chart_span(sections: &[Section]) -> (f64, f64, f64) {
    let (s_lo, s_hi) = (
        sections.first().map_or(0.0, |s| s.station_m),
        sections.last().map_or(1.0, |s| s.station_m),
    );
    let a_max = sections
        .iter()
        .map(Section::area_m2)
        .fold(0.0f64, f64::max)
        .max(1e-9);
    (s_lo, s_hi, a_max)
}

/// The profiles as closed 3D polylines in a minimal R12 DXF.
pub fn dxf(sections: &[Section]) -> String {
    let mut s = String::from("0\nSECTION\n2\nENTITIES\n");
    for (k, sec) in sections.iter().enumerate() {
        let layer = format!("S{k:04}");
        for p in &sec.profiles {
            let _ = write!(
                s,
                "0\nPOLYLINE\n8\n{layer}\n66\n1\n10\n0.0\n20\n0.0\n30\n0.0\n70\n9\n"
            );
            for q in &p.points {
                let _ = write!(
                    s,
                    "0\nVERTEX\n8\n{layer}\n10\n{:.6}\n20\n{:.6}\n30\n{:.6}\n70\n32\n",
                    q[0], q[1], q[2]
                );
            }
            let _ = write!(s, "0\nSEQEND\n8\n{layer}\n");
        }
    }
    s.push_str("0\nENDSEC\n0\nEOF\n");
    s
}
