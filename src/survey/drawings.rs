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

use crate::survey::section::{Profile, Section, StationTrust};
use crate::survey::vec3::V3;

/// The CSV table: one row per station and profile, with the station's
/// trust ([`Section::trust`], one per section; `flagged` 1 where its area
/// chord error bound exceeds `max_error`).
pub fn csv(sections: &[Section], trust: &[StationTrust], max_error: f64) -> String {
    let mut s = String::from(
        "station,station_m,profile,points,area_m2,perimeter_m,width_m,height_m,\
         station_area_m2,station_perimeter_m,station_width_m,station_height_m,\
         measured_fraction,synthetic_m,longest_measured_chord_m,longest_synthetic_chord_m,\
         chord_error_bound,flagged,gallery_end_m,fully_seen,corners_m2\n",
    );
    for (k, sec) in sections.iter().enumerate() {
        let (w, h) = sec.extent_m();
        let t = trust.get(k);
        let trust_columns = t.map_or(",,,,,,,,".to_string(), |t| {
            format!(
                "{:.4},{:.4},{:.4},{:.4},{:.6},{},{:.4},{},{:.6}",
                t.measured_fraction,
                t.synthetic_m,
                t.longest_measured_chord_m,
                t.longest_synthetic_chord_m,
                t.chord_error_bound,
                u8::from(t.is_flagged(max_error)),
                t.gallery_end_m,
                u8::from(t.is_fully_seen()),
                t.corners_m2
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

/// The stretches of `p`'s outline on synthetic triangles
/// (`synthetic[t]`: triangle `t` was added when closing): runs of
/// consecutive segments, each as the indices of its points in order (a
/// profile wholly synthetic: every point and the first again).
pub fn synthetic_run_indices(p: &Profile, synthetic: &[bool]) -> Vec<Vec<usize>> {
    let n = p.points.len();
    let on = |i: usize| {
        p.triangles
            .get(i)
            .is_some_and(|&t| synthetic.get(t as usize).copied().unwrap_or(false))
    };
    // Start after a measured segment so a run across the wrap is one run.
    let Some(start) = (0..n).find(|&i| !on(i)) else {
        return if n == 0 {
            Vec::new()
        } else {
            vec![(0..=n).map(|i| i % n).collect()]
        };
    };
    let mut runs = Vec::new();
    let mut run: Vec<usize> = Vec::new();
    for k in 1..=n {
        let i = (start + k) % n;
        if on(i) {
            if run.is_empty() {
                run.push(i);
            }
            run.push((i + 1) % n);
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// One station's plot (scale 1:20 on paper; width right, height up): the
/// section filled, its outline on synthetic surface (closed holes, caps)
/// dashed in orange, and a line of its trust (`trust`, flagged above
/// `max_error`).
pub fn station_svg(
    s: &Section,
    synthetic: Option<&[bool]>,
    trust: &StationTrust,
    max_error: f64,
) -> String {
    let b = bounds(s.profiles.iter().map(|p| &p.points_2d[..]));
    let margin = 0.3;
    let mut out = svg_open(b, margin, 600.0);
    let _ = writeln!(
        out,
        "<g fill-rule=\"evenodd\"><path d=\"{}\" fill=\"#d8e4f0\" stroke=\"#1f4e79\" stroke-width=\"15\"/></g>",
        s.profiles
            .iter()
            .map(|p| path(&p.points_2d))
            .collect::<Vec<_>>()
            .join(" ")
    );
    if let Some(flags) = synthetic {
        for p in &s.profiles {
            for run in synthetic_run_indices(p, flags) {
                let d: String = run
                    .iter()
                    .map(|&i| p.points_2d[i])
                    .enumerate()
                    .map(|(k, q)| {
                        format!(
                            "{}{:.1},{:.1}",
                            if k == 0 { "M" } else { " L" },
                            q[0] * 1000.0,
                            -q[1] * 1000.0
                        )
                    })
                    .collect();
                let _ = writeln!(
                    out,
                    "<path class=\"synthetic\" d=\"{d}\" fill=\"none\" stroke=\"#e07000\" \
                     stroke-width=\"30\" stroke-dasharray=\"80,50\"/>"
                );
            }
        }
    }
    // The plane's origin (on the axis) as a cross.
    let _ = writeln!(
        out,
        "<path d=\"M-100,0 L100,0 M0,-100 L0,100\" stroke=\"#a00\" stroke-width=\"10\"/>"
    );
    let (w, h) = s.extent_m();
    let text_y = (-b[1] + margin) * 1000.0 + 250.0;
    let x = (b[0] - margin) * 1000.0 + 50.0;
    let _ = writeln!(
        out,
        "<text x=\"{x:.1}\" y=\"{text_y:.1}\" font-family=\"sans-serif\" font-size=\"160\">\
         station {:.3} m: area {:.3} m², perimeter {:.3} m, width {:.3} m, height {:.3} m</text>",
        s.station_m,
        s.area_m2(),
        s.perimeter_m(),
        w,
        h
    );
    let _ = writeln!(
        out,
        "<text x=\"{x:.1}\" y=\"{:.1}\" font-family=\"sans-serif\" font-size=\"160\">\
         {:.0}% of the outline measured (synthetic dashed), chord error bound ±{:.2}%{}</text>",
        text_y + 220.0,
        trust.measured_fraction * 100.0,
        trust.chord_error_bound * 100.0,
        if trust.is_flagged(max_error) {
            ", FLAGGED"
        } else {
            ""
        }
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

/// The profiles as closed 3D polylines in a minimal R12 DXF, a layer per
/// station (`S0000`, …); where the outline runs on synthetic surface
/// (`synthetic[t]`: triangle `t` added when closing) those stretches are
/// drawn again as open polylines on the station's `S0000_SYNTHETIC` layer.
pub fn dxf(sections: &[Section], synthetic: Option<&[bool]>) -> String {
    let mut s = String::from("0\nSECTION\n2\nENTITIES\n");
    let polyline =
        |s: &mut String, layer: &str, points: &mut dyn Iterator<Item = V3>, closed: bool| {
            let flags = if closed { 9 } else { 8 };
            let _ = write!(
                s,
                "0\nPOLYLINE\n8\n{layer}\n66\n1\n10\n0.0\n20\n0.0\n30\n0.0\n70\n{flags}\n"
            );
            for q in points {
                let _ = write!(
                    s,
                    "0\nVERTEX\n8\n{layer}\n10\n{:.6}\n20\n{:.6}\n30\n{:.6}\n70\n32\n",
                    q[0], q[1], q[2]
                );
            }
            let _ = write!(s, "0\nSEQEND\n8\n{layer}\n");
        };
    for (k, sec) in sections.iter().enumerate() {
        let layer = format!("S{k:04}");
        for p in &sec.profiles {
            polyline(&mut s, &layer, &mut p.points.iter().copied(), true);
            let Some(flags) = synthetic else { continue };
            let synthetic_layer = format!("{layer}_SYNTHETIC");
            // The 3D points of each run: the runs are of the 2D points, the
            // same indices.
            for run in synthetic_run_indices(p, flags) {
                polyline(
                    &mut s,
                    &synthetic_layer,
                    &mut run.iter().map(|&i| p.points[i]),
                    false,
                );
            }
        }
    }
    s.push_str("0\nENDSEC\n0\nEOF\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hexagon() -> Profile {
        let points_2d: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::PI / 3.0;
                [a.cos(), a.sin()]
            })
            .collect();
        Profile {
            points: points_2d.iter().map(|p| [p[0], p[1], 0.0]).collect(),
            points_2d,
            area_m2: 2.598,
            perimeter_m: 6.0,
            width_m: 2.0,
            height_m: 1.732,
            triangles: vec![10, 11, 12, 13, 14, 15],
        }
    }

    #[test]
    fn synthetic_stretches_are_runs_of_segments_across_the_wrap() {
        let p = hexagon();
        let mut flags = vec![false; 16];
        assert!(synthetic_run_indices(&p, &flags).is_empty());
        // Segments 4, 5 and 0 (on triangles 14, 15, 10): one run through
        // points 4, 5, 0, 1; segment 2 alone: points 2, 3.
        for t in [14, 15, 10, 12] {
            flags[t] = true;
        }
        assert_eq!(
            synthetic_run_indices(&p, &flags),
            vec![vec![2, 3], vec![4, 5, 0, 1]]
        );
        // Wholly synthetic: every point and back to the first.
        let all = vec![true; 16];
        assert_eq!(
            synthetic_run_indices(&p, &all),
            vec![vec![0, 1, 2, 3, 4, 5, 0]]
        );
        // A flag list too short for the mesh counts as measured.
        assert!(synthetic_run_indices(&p, &[true; 3]).is_empty());
    }
}
