//! `oramg demo`: simulate the gallery → legacy packets → frame assembly →
//! plan → mesh, and compare the mesh with the ground truth.

use std::time::Instant;

use oramg_core::packet::{AssemblerBuffers, PacketFormat, Profile};
use oramg_core::packet::{AssemblerStats, DonutAssembler, Push};
use oramg_core::rig::{Rig, ValidRig};

use crate::mesh::MeshIndex;
use crate::pipeline::{run_rig_on, Backend, Engine, MeshRun, PipelineError};
use crate::sim::gallery::{self, GalleryConfig};

/// Bound of the depth-discontinuity check, as a fraction of a triangle's
/// smallest corner range: a triangle that passes the rig's range-ratio test
/// `ρ` and spans at most the seam edge limit `θ` has edges no longer than
/// `(ρ − 1) + 2 sin(θ/2)` times its smallest range (radial jump plus
/// angular span); one across a larger occlusion jump exceeds it.
pub fn edge_bound_per_range(rig: &Rig) -> f64 {
    let ratio = f64::from(rig.max_range_ratio_permille) / 1000.0;
    (ratio - 1.0).max(0.0) + 2.0 * (rig.max_seam_edge_deg.to_radians() / 2.0).sin()
}

/// How the mesh compares with the ground truth.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroundTruth {
    /// Median distance of the mesh vertices to the true surface, m.
    pub median_vertex_error_m: f64,
    /// 95th percentile of that distance, m.
    pub p95_vertex_error_m: f64,
    /// Triangles with an edge over [`edge_bound_per_range`] × their
    /// smallest corner range.
    pub triangles_over_edge_bound: usize,
    /// The bound used.
    pub edge_bound_per_range: f64,
    /// Longest edge relative to its triangle's smallest range.
    pub max_edge_per_range: f64,
    /// Fraction of true-surface samples (seen from the motor axis, outside
    /// the motor base's cone) within 5 cm of the mesh.
    pub completeness: f64,
    /// Samples used for completeness.
    pub completeness_samples: usize,
}

/// Milliseconds of each demo stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DemoTimes {
    /// Ray casting the gallery.
    pub simulate_ms: f64,
    /// Encoding legacy packets.
    pub encode_ms: f64,
    /// Assembling frames from the packets.
    pub assemble_ms: f64,
    /// Comparing with the ground truth.
    pub compare_ms: f64,
}

/// Everything the demo produced.
#[derive(Debug)]
pub struct DemoRun {
    /// The rig (thesis rig: OS1-16, 1024 columns, 6 donuts).
    pub rig: ValidRig,
    /// The mesh and its counts.
    pub mesh: MeshRun,
    /// Packets generated.
    pub packets: usize,
    /// Assembler counts over all donuts.
    pub assembler: AssemblerStats,
    /// Rays lost to wet patches.
    pub wet_rays: u32,
    /// Rays blocked by the motor base.
    pub base_rays: u32,
    /// Ground-truth comparison.
    pub truth: GroundTruth,
    /// Stage times.
    pub times: DemoTimes,
    /// Per-vertex reflectivity.
    pub reflectivity: Vec<u16>,
}

/// The demo rig: the thesis's OS1-16 at 1024 columns on 6 donuts 33.537°
/// apart, ranges valid from 0.3 m.
pub fn demo_rig() -> Rig {
    let mut rig = Rig::thesis_default(16, 1024).expect("the thesis rig is valid");
    rig.min_range_mm = 300;
    rig
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs the whole demo on [`demo_rig`].
pub fn run_demo(config: &GalleryConfig) -> Result<DemoRun, PipelineError> {
    run_demo_on(demo_rig(), config, Backend::Cpu)
}

/// Runs the whole demo on another rig (validated here, once) and meshes on
/// `engine` (a [`Backend`] or an [`Engine`]).
pub fn run_demo_on(
    rig: Rig,
    config: &GalleryConfig,
    engine: impl Into<Engine>,
) -> Result<DemoRun, PipelineError> {
    let rig = rig.into_valid().map_err(PipelineError::Rig)?;
    let mut times = DemoTimes::default();
    let t = Instant::now();
    let scan = gallery::scan(&rig, config);
    times.simulate_ms = ms(t);

    let (columns, beams) = (rig.columns(), rig.beams());
    let ppd = (columns * beams) as usize;
    let t = Instant::now();
    let mut stream = Vec::new();
    for d in 0..rig.donuts() as usize {
        let r = &scan.ranges[d * ppd..(d + 1) * ppd];
        let f = &scan.reflectivity[d * ppd..(d + 1) * ppd];
        stream.extend(gallery::encode_packets(
            r,
            f,
            columns,
            beams,
            100 + d as u16,
        ));
    }
    times.encode_ms = ms(t);

    // Packets → one range image per donut, as firmware would receive them.
    let t = Instant::now();
    let mut ranges = vec![0u32; ppd * rig.donuts() as usize];
    let mut reflectivity = vec![0u16; ranges.len()];
    let mut received = vec![0u32; (columns as usize).div_ceil(32)];
    let mut assembler = AssemblerStats::default();
    let mut packets = stream.iter().peekable();
    // The gallery encodes packed legacy packets, one pixel per beam.
    let format = PacketFormat::packed(Profile::Legacy, beams as usize)
        .map_err(|e| PipelineError::Packets(e.into()))?;
    for d in 0..rig.donuts() as usize {
        let buffers = AssemblerBuffers {
            ranges: &mut ranges[d * ppd..(d + 1) * ppd],
            reflectivity: &mut reflectivity[d * ppd..(d + 1) * ppd],
            received: &mut received,
        };
        let mut a =
            DonutAssembler::new(buffers, columns, &format).map_err(PipelineError::Packets)?;
        while let Some(p) = packets.peek() {
            if let Push::NewFrame { .. } = a.push(p) {
                break;
            }
            packets.next();
        }
        let s = a.stats();
        assembler.packets += s.packets;
        assembler.packets_rejected += s.packets_rejected;
        assembler.columns_placed += s.columns_placed;
        assembler.columns_bad_status += s.columns_bad_status;
        assembler.columns_duplicate += s.columns_duplicate;
        assembler.frame_id_jumps += s.frame_id_jumps;
    }
    times.assemble_ms = ms(t);

    let mesh = run_rig_on(&rig, &ranges, engine)?;
    let t = Instant::now();
    let truth = compare(&mesh, config, edge_bound_per_range(rig.rig()));
    times.compare_ms = ms(t);
    let vertices = mesh.executor.vertices().len();
    let mut vertex_reflectivity = vec![0u16; vertices];
    for (p, &v) in mesh.executor.vertex_of_point().iter().enumerate() {
        if v != oramg_core::plan::NO_VERTEX {
            vertex_reflectivity[v as usize] = reflectivity[p];
        }
    }
    Ok(DemoRun {
        rig,
        mesh,
        packets: stream.len(),
        assembler,
        wet_rays: scan.wet,
        base_rays: scan.base,
        truth,
        times,
        reflectivity: vertex_reflectivity,
    })
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn compare(run: &MeshRun, config: &GalleryConfig, bound: f64) -> GroundTruth {
    let vertices = run.executor.vertices();
    let triangles = run.executor.triangles_out();
    let widen = |v: [f32; 3]| v.map(f64::from);
    let mut errors: Vec<f64> = vertices
        .iter()
        .map(|&v| config.scene.distance_to_surface(widen(v)))
        .collect();
    errors.sort_unstable_by(f64::total_cmp);
    let mut truth = GroundTruth {
        median_vertex_error_m: percentile(&errors, 0.5),
        p95_vertex_error_m: percentile(&errors, 0.95),
        edge_bound_per_range: bound,
        ..GroundTruth::default()
    };
    for t in triangles {
        let p = t.map(|i| widen(vertices[i as usize]));
        let len = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        let range = p
            .iter()
            .map(|q| len(*q, [0.0; 3]))
            .fold(f64::INFINITY, f64::min);
        let edge = len(p[0], p[1]).max(len(p[1], p[2])).max(len(p[2], p[0]));
        let ratio = edge / range.max(1e-9);
        truth.max_edge_per_range = truth.max_edge_per_range.max(ratio);
        if ratio > bound {
            truth.triangles_over_edge_bound += 1;
        }
    }
    // Completeness: true surface seen from the motor axis along a Fibonacci
    // set of directions, outside the motor base's cone.
    let index = MeshIndex::new(vertices, triangles, 0.25);
    let base_cos = config.base_cone_deg.to_radians().cos();
    let n = 20_000;
    let (mut seen, mut near) = (0usize, 0usize);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for k in 0..n {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let d = [
            r * (golden * k as f64).cos(),
            r * (golden * k as f64).sin(),
            z,
        ];
        if -d[2] > base_cos {
            continue;
        }
        let Some(t) = config.scene.cast([0.0; 3], d) else {
            continue;
        };
        seen += 1;
        if index
            .distance([t * d[0], t * d[1], t * d[2]])
            .is_some_and(|dist| dist <= 0.05)
        {
            near += 1;
        }
    }
    truth.completeness = near as f64 / seen.max(1) as f64;
    truth.completeness_samples = seen;
    truth
}
