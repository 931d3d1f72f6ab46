//! The survey commands' numeric paths on arbitrary meshes and flags:
//! a PLY (any bytes) closed by `close_mesh` with fuzzed limits, then
//! sectioned along a fuzzed axis and step and its volume taken between
//! fuzzed stations. The first 24 bytes are three f64 (step, from, to),
//! any bit pattern (NaN, infinities, 5e-324, 1e300); the next byte picks
//! the axis. Every call must return (an error or a result) without
//! panicking, within bounded work; what comes out is finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use oramg::io::ply::read_ply_bytes;
use oramg::survey::close::{close_mesh, CloseConfig};
use oramg::survey::section::{sections, Axis};
use oramg::survey::volume::volume_between;

fuzz_target!(|data: &[u8]| {
    if data.len() < 25 {
        return;
    }
    let f = |k: usize| f64::from_le_bytes(data[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
    let (step, from, to) = (f(0), f(1), f(2));
    let axis = Axis::coordinate(usize::from(data[24]) % 3);
    let Ok(mesh) = read_ply_bytes(&data[25..]) else {
        return;
    };
    let config = CloseConfig {
        max_hole_m: step.abs().min(1e6),
        ..CloseConfig::default()
    };
    let (vertices, triangles) = match close_mesh(&mesh.vertices, &mesh.triangles, &config) {
        Ok(c) => (c.vertices, c.triangles),
        Err(_) => (mesh.vertices, mesh.triangles),
    };
    if let Ok(list) = sections(&vertices, &triangles, &axis, step) {
        for s in &list {
            assert!(s.station_m.is_finite());
        }
    }
    let normal = [1.0, 0.0, 0.0];
    if let Ok(v) = volume_between(&vertices, &triangles, normal, from.min(to), to.max(from)) {
        assert!(v.is_finite(), "{v}");
    }
});
