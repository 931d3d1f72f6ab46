//! The traverse's inputs (issue 35): a positions text, the spacing, the
//! model's step and the positions' σ, and a station file, all arbitrary.
//! The first 24 bytes are three f64 (spacing, step, σ), any bit pattern;
//! byte 24 and 25 give the positions text's length; then the text, then a
//! PLY (any bytes) used for both stations. Positions are parsed and
//! checked; stations of up to 2 000 vertices are placed (with the fuzzed
//! spacing, held to the positions where they pass), and the model is
//! built with the fuzzed step. Every call must return (an error or a
//! result) without panicking, within bounded time and memory; the poses
//! and the model that come out are finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::ply::read_ply_bytes;
use oramg::traverse::model::{build, ModelConfig};
use oramg::traverse::{
    check_positions, constrain, parse_positions, solve_spaced, ChainConfig, Station,
    TraverseConfig,
};

/// Larger station meshes take the registration's full time per input.
const MAX_VERTICES: usize = 2_000;

fuzz_target!(|data: &[u8]| {
    if data.len() < 26 {
        return;
    }
    let f = |k: usize| f64::from_le_bytes(data[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
    let (spacing, step, sigma) = (f(0), f(1), f(2));
    let text_len = usize::from(u16::from_le_bytes([data[24], data[25]])).min(data.len() - 26);
    let text = String::from_utf8_lossy(&data[26..26 + text_len]);
    let positions = parse_positions(&text)
        .ok()
        .filter(|p| check_positions(p, 2).is_ok());
    if let Some(p) = &positions {
        assert!(p.iter().flatten().all(|c| c.is_finite()));
    }
    let Ok(mesh) = read_ply_bytes(&data[26 + text_len..]) else {
        return;
    };
    if mesh.vertices.len() > MAX_VERTICES {
        return;
    }
    let station = Station {
        vertices: &mesh.vertices,
        triangles: &mesh.triangles,
    };
    let stations = [station, station];
    let config = TraverseConfig {
        chain: ChainConfig {
            spacing_m: spacing,
            ..ChainConfig::default()
        },
        ..TraverseConfig::default()
    };
    let spacings: Option<Vec<f64>> = positions.as_ref().map(|p| {
        p.windows(2)
            .map(|w| (0..3).map(|k| (w[1][k] - w[0][k]).powi(2)).sum::<f64>().sqrt())
            .collect()
    });
    let Ok(solution) = solve_spaced(&stations, &config, spacings.as_deref()) else {
        return;
    };
    let poses = match &positions {
        Some(p) => match constrain(&solution, &config, p, sigma) {
            Ok(c) => c.poses,
            Err(_) => solution.graph.poses.clone(),
        },
        None => solution.graph.poses.clone(),
    };
    for p in &poses {
        assert!(p.translation.vector.iter().all(|c| c.is_finite()));
    }
    let model = ModelConfig {
        step_m: step,
        ..ModelConfig::default()
    };
    if let Ok(m) = build(&stations, &poses, &model) {
        assert!(m.vertices.iter().flatten().all(|c| c.is_finite()));
    }
});
