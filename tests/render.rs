//! `oramg render`: the PNG has the asked size, is not blank (a good share
//! of the pixels covered, several distinct colours), and the same mesh and
//! options give the same bytes twice.

use std::collections::HashSet;

fn decode(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// (share of non-background pixels, distinct colours).
fn coverage(rgb: &[u8]) -> (f64, usize) {
    let pixels: Vec<[u8; 3]> = rgb.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    let covered = pixels.iter().filter(|p| **p != [255, 255, 255]).count();
    let distinct: HashSet<[u8; 3]> = pixels.iter().copied().collect();
    (covered as f64 / pixels.len() as f64, distinct.len())
}

#[test]
fn renders_are_sized_not_blank_and_deterministic() {
    let dir = crate::common::scratch("render");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name);
    let s = |name: &str| p(name).display().to_string();
    let sphere = s("sphere.ply");
    let bad = s("bad.png");
    assert_eq!(
        crate::common::oramg(&["sphere", "--color", "donut", "-o", &sphere]).0,
        0
    );
    for (args, size, min_cover, min_colors) in [
        (
            vec!["--color", "seam", "--size", "320x200"],
            (320, 200),
            0.4,
            20,
        ),
        (
            vec!["--view", "top", "--size", "200x240"],
            (200, 240),
            0.4,
            20,
        ),
        (
            vec!["--color", "plain", "--view", "side", "--zoom", "3"],
            (800, 600),
            0.95,
            20,
        ),
        (
            vec![
                "--color",
                "seam",
                "--edges",
                "--zoom",
                "4",
                "--center",
                "0.577,-0.577,0.577",
            ],
            (800, 600),
            0.95,
            20,
        ),
        (
            vec!["--color", "error", "--cut-above", "0", "--size", "300x300"],
            (300, 300),
            0.15,
            2,
        ),
    ] {
        let mut first = None;
        for run in 0..2 {
            let out = s(&format!("view{run}.png"));
            let mut all = vec!["render", &sphere, "-o", &out];
            all.extend(args.iter().copied());
            let (code, stdout, err) = crate::common::oramg(&all);
            assert_eq!(code, 0, "{args:?}: {err}");
            assert!(stdout.contains("wrote"), "{stdout}");
            let bytes = std::fs::read(&out).unwrap();
            let (w, h, rgb) = decode(&p(&format!("view{run}.png")));
            assert_eq!((w, h), size, "{args:?}");
            let (cover, colors) = coverage(&rgb);
            assert!(cover >= min_cover, "{args:?}: {cover} covered");
            assert!(colors >= min_colors, "{args:?}: {colors} colours");
            match &first {
                None => first = Some(bytes),
                Some(b) => assert!(*b == bytes, "{args:?}: two renders differ"),
            }
        }
    }
    // Donut colours (auto: the file's own) show the six donuts.
    let (code, _, err) =
        crate::common::oramg(&["render", &s("sphere.ply"), "-o", &s("d.png"), "--json"]);
    assert_eq!(code, 0, "{err}");
    let (_, _, rgb) = decode(&p("d.png"));
    let hues: HashSet<[u8; 3]> = rgb
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .filter(|c| *c != [255, 255, 255])
        .map(|c| {
            // Shading scales a colour: its direction (normalised to the
            // brightest channel) names the donut.
            let m = u32::from(*c.iter().max().unwrap()).max(1);
            c.map(|x| (u32::from(x) * 8 / m) as u8)
        })
        .collect();
    assert!(hues.len() >= 6, "{hues:?}");
    // Missing properties and bad options are errors.
    for (args, words) in [
        (
            vec!["--color", "reflectivity"],
            "no 'reflectivity' vertex property",
        ),
        (vec!["--color", "donut"], "no 'donut' vertex property"),
        (vec!["--size", "0x10"], "outside 1..=8192"),
        (vec!["--zoom", "-1"], "above 0"),
    ] {
        let mut all = vec!["render", &sphere, "-o", &bad];
        all.extend(args.iter().copied());
        let (code, _, err) = crate::common::oramg(&all);
        assert_ne!(code, 0, "{args:?}");
        assert!(err.contains(words), "{args:?}: {err}");
    }
    // A mesh without a synthetic property renders with none flagged.
    let (code, _, err) = crate::common::oramg(&[
        "render",
        &s("sphere.ply"),
        "--color",
        "synthetic",
        "-o",
        &s("syn.png"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("no 'synthetic' face property"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
