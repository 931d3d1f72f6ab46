//! `oramg verify` and `oramg bench` on the CUDA backend (feature `cuda`):
//! GPU outputs compared byte for byte with the CPU reference, and per-stage
//! device times in the shape of thesis Table 7.

use std::time::Instant;

use oramg_core::rig::Rig;
use oramg_core::rig::THESIS_CONFIGS;
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};
use oramg_cuda::{CudaExecutor, DeviceTimes};

/// One verification case's outcome.
#[derive(Clone, Debug)]
pub struct Verdict {
    /// What was run.
    pub case: String,
    /// Byte-identical vertices, triangles and counts.
    pub pass: bool,
    /// What differed, if anything.
    pub detail: String,
}

/// Runs one frame on both backends and compares: the GPU meshes it twice
/// on one executor, as a whole frame and streamed donut by donut, and both
/// must equal the CPU reference byte for byte (vertices, triangles, the
/// point → vertex map and the counts).
pub fn verify_frame(case: &str, rig: &Rig, ranges: &[u32]) -> Verdict {
    let fail = |detail: String| Verdict {
        case: case.to_owned(),
        pass: false,
        detail,
    };
    let plan = match OwnedPlan::build(rig) {
        Ok(p) => p,
        Err(e) => return fail(format!("plan: {e}")),
    };
    let view = plan.view();
    let mut cpu = Executor::new(plan.header());
    let c = match cpu.execute(&view, ranges) {
        Ok(c) => c,
        Err(e) => return fail(format!("CPU: {e}")),
    };
    let mut gpu = match CudaExecutor::new(&view) {
        Ok(g) => g,
        Err(e) => return fail(e.to_string()),
    };
    let mut problems = Vec::new();
    for streamed in [false, true] {
        let how = if streamed { "streamed" } else { "whole frame" };
        let run = if streamed {
            stream_frame(&mut gpu, ranges).map(|f| f.to_owned_frame())
        } else {
            gpu.execute(ranges)
        };
        let g = match run {
            Ok(g) => g,
            Err(e) => return fail(format!("{how}: {e}")),
        };
        // Exact bit patterns: f32 through to_bits (−0.0 ≠ +0.0), u32 as is.
        let first = cpu
            .vertices()
            .iter()
            .zip(&g.vertices)
            .position(|(a, b)| a.map(f32::to_bits) != b.map(f32::to_bits));
        if first.is_some() || cpu.vertices().len() != g.vertices.len() {
            problems.push(format!(
                "{how}: vertices differ ({} CPU, {} GPU, first at {first:?})",
                cpu.vertices().len(),
                g.vertices.len()
            ));
        }
        if cpu.triangles_out() != &g.triangles[..] {
            problems.push(format!(
                "{how}: triangles differ ({} CPU, {} GPU)",
                cpu.triangles_out().len(),
                g.triangles.len()
            ));
        }
        match gpu.vertex_of_point() {
            Ok(v) if v == cpu.vertex_of_point() => {}
            Ok(_) => problems.push(format!("{how}: vertex maps differ")),
            Err(e) => problems.push(format!("{how}: {e}")),
        }
        if g.frame_counts(plan.header()) != c {
            problems.push(format!("{how}: counts differ"));
        }
    }
    Verdict {
        case: case.to_owned(),
        pass: problems.is_empty(),
        detail: if problems.is_empty() {
            format!(
                "{} vertices, {} triangles byte-identical (whole and streamed)",
                cpu.vertices().len(),
                cpu.triangles_out().len()
            )
        } else {
            problems.join("; ")
        },
    }
}

/// Meshes a frame donut by donut, as packets would complete them.
pub fn stream_frame<'a>(
    gpu: &'a mut CudaExecutor,
    ranges: &[u32],
) -> Result<oramg_cuda::GpuFrameRef<'a>, oramg_cuda::CudaError> {
    let ppd = gpu.points_per_donut() as usize;
    if ranges.len() != ppd * gpu.donuts() as usize {
        return Err(oramg_cuda::CudaError::FrameLength {
            needed: ppd * gpu.donuts() as usize,
            got: ranges.len(),
        });
    }
    gpu.begin_frame()?;
    for (d, donut) in ranges.chunks_exact(ppd).enumerate() {
        gpu.submit_donut(d as u32, donut)?;
    }
    gpu.finish_frame()
}

use crate::bench::median;

/// Every verification case: the nine configurations, seeded random rigs
/// (with noisy, partly missing frames), gallery frames and, if `data` is
/// given, the real recordings.
pub fn verify_all(data: Option<&std::path::Path>, random: usize) -> Vec<Verdict> {
    let mut out = Progress(Vec::new());
    for (b, c) in THESIS_CONFIGS {
        let rig = Rig::thesis_default(b, c).expect("thesis rig");
        let mut ranges = vec![0; (b * c * 6) as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).expect("sphere");
        out.push(verify_frame(&format!("sphere {b}x{c}x6"), &rig, &ranges));
    }
    let mut rng = crate::rigs::Rng(0x005E_ED0F_0EA1);
    for k in 0..random {
        let (rig, label) = crate::rigs::random_rig(&mut rng);
        let mut ranges = vec![0; rig.shape().expect("valid").points() as usize];
        synthetic_sphere_ranges(&rig, 3000.0, &mut ranges).expect("sphere");
        // Noise, dropouts and a few far outliers exercise every test.
        for r in ranges.iter_mut() {
            let x = rng.next_u64();
            *r = match x % 50 {
                0 => 0,
                1 => *r * 2,
                _ => (i64::from(*r) + (x >> 32) as i64 % 21 - 10).max(1) as u32,
            };
        }
        out.push(verify_frame(
            &format!("random #{k} ({label})"),
            &rig,
            &ranges,
        ));
    }
    for seed in [1u64, 2] {
        let rig = crate::sim::demo::demo_rig();
        let config = crate::sim::gallery::GalleryConfig {
            seed,
            ..Default::default()
        };
        let scan = crate::sim::gallery::scan(&rig, &config).expect("gallery");
        out.push(verify_frame(
            &format!("gallery seed {seed}"),
            &rig,
            &scan.ranges,
        ));
    }
    if let Some(dir) = data {
        for (pcap, meta) in crate::io::metadata::SHARED_RECORDINGS {
            let case = format!("recording {pcap}");
            let loaded = (|| -> Result<(Rig, Vec<u32>), String> {
                let text = std::fs::read_to_string(dir.join(meta)).map_err(|e| e.to_string())?;
                let info =
                    crate::io::metadata::SensorInfo::from_json(&text).map_err(|e| e.to_string())?;
                let file = std::fs::File::open(dir.join(pcap)).map_err(|e| e.to_string())?;
                let (d, _) = crate::io::pcap::read_udp(std::io::BufReader::new(file))
                    .map_err(|e| e.to_string())?;
                let (frames, _) = crate::scan::frames_from_datagrams(&info, &d, |_, _| {})
                    .map_err(|e| e.to_string())?;
                let rig = info.rig(&[0.0]).map_err(|e| e.to_string())?;
                Ok((rig, frames.first().ok_or("no frame")?.ranges.clone()))
            })();
            match loaded {
                Ok((rig, ranges)) => out.push(verify_frame(&case, &rig, &ranges)),
                Err(e) => out.push(Verdict {
                    case,
                    pass: false,
                    detail: e,
                }),
            }
        }
    }
    out.0
}

/// Collects verdicts and reports each on stderr as it comes.
struct Progress(Vec<Verdict>);

impl Progress {
    fn push(&mut self, v: Verdict) {
        eprintln!("{} {}", if v.pass { "pass" } else { "FAIL" }, v.case);
        self.0.push(v);
    }
}

/// One bench row: medians over `runs` frames.
#[derive(Clone, Copy, Debug, Default)]
pub struct BenchRow {
    /// Beams.
    pub beams: u32,
    /// Columns.
    pub columns: u32,
    /// Median device times of whole frames.
    pub device: DeviceTimes,
    /// Median latency of streamed frames from the start of the last
    /// donut's upload to the mesh complete on the device, ms.
    pub last_donut_ms: f64,
    /// Median wall time of a whole frame (upload to download), ms.
    pub end_to_end_ms: f64,
    /// Median CPU-reference frame time, ms.
    pub cpu_ms: f64,
    /// Device memory held, bytes.
    pub device_bytes: usize,
    /// Upload bandwidth achieved, as a fraction of the measured
    /// host → device copy bandwidth.
    pub upload_fraction: f64,
    /// Bytes the kernels must move per resident frame over its time, as a
    /// fraction of the measured device → device copy bandwidth.
    pub resident_fraction: f64,
}

/// Measured copy bandwidths of the device, GB/s.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bandwidth {
    /// Pinned host → device.
    pub host_to_device: f64,
    /// Device → device (bytes read plus written).
    pub device_to_device: f64,
}

/// Benchmarks the nine configurations on the GPU (and the CPU reference):
/// whole frames (per-stage times), streamed frames (the last donut's
/// latency) and the device's copy bandwidth.
pub fn bench(runs: usize) -> Result<(String, Bandwidth, Vec<BenchRow>), String> {
    let mut rows = Vec::new();
    let mut name = String::new();
    let mut bw = Bandwidth::default();
    let e = |e: oramg_cuda::CudaError| e.to_string();
    for (b, c) in THESIS_CONFIGS {
        let rig = Rig::thesis_default(b, c).map_err(|e| e.to_string())?;
        let plan = OwnedPlan::build(&rig).map_err(|e| e.to_string())?;
        let view = plan.view();
        let mut ranges = vec![0; (b * c * 6) as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).map_err(|e| e.to_string())?;
        let mut gpu = CudaExecutor::new(&view).map_err(e)?;
        if name.is_empty() {
            name = gpu.device_name().to_owned();
            let (h2d, d2d) = gpu.copy_bandwidth_gbps(64 << 20).map_err(e)?;
            bw = Bandwidth {
                host_to_device: h2d,
                device_to_device: d2d,
            };
        }
        let (nv, nt) = {
            let f = gpu.execute_ref(&ranges).map_err(e)?; // warm-up
            (f.vertices.len(), f.triangles.len())
        };
        let mut samples: Vec<DeviceTimes> = Vec::new();
        let mut wall = Vec::new();
        for _ in 0..runs {
            let t = Instant::now();
            let f = gpu.execute_ref(&ranges).map_err(e)?;
            wall.push(t.elapsed().as_secs_f64() * 1e3);
            samples.push(f.times);
        }
        let ppd = gpu.points_per_donut() as usize;
        let donuts = gpu.donuts() as usize;
        let mut last = Vec::new();
        for _ in 0..runs {
            gpu.begin_frame().map_err(e)?;
            for (d, donut) in ranges.chunks_exact(ppd).enumerate() {
                if d + 1 == donuts {
                    // The last donut arrives after the others are done.
                    gpu.wait_idle().map_err(e)?;
                }
                gpu.submit_donut(d as u32, donut).map_err(e)?;
            }
            let f = gpu.finish_frame().map_err(e)?;
            last.push(f64::from(f.times.last_donut_ms));
        }
        let m = |f: fn(&DeviceTimes) -> f32| {
            median(samples.iter().map(|s| f64::from(f(s))).collect()) as f32
        };
        let mut cpu = Executor::new(plan.header());
        let mut cpu_ms = Vec::new();
        for _ in 0..runs.min(20) {
            let t = Instant::now();
            cpu.execute(&view, &ranges).map_err(|e| e.to_string())?;
            cpu_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let device = DeviceTimes {
            upload_ms: m(|s| s.upload_ms),
            xyz_ms: m(|s| s.xyz_ms),
            triangles_ms: m(|s| s.triangles_ms),
            download_ms: m(|s| s.download_ms),
            resident_ms: m(|s| s.resident_ms),
            last_donut_ms: 0.0,
        };
        let gbps = |bytes: usize, ms: f32| bytes as f64 / 1e9 / (f64::from(ms).max(1e-6) / 1e3);
        rows.push(BenchRow {
            beams: b,
            columns: c,
            device,
            last_donut_ms: median(last),
            end_to_end_ms: median(wall),
            cpu_ms: median(cpu_ms),
            device_bytes: gpu.device_bytes(),
            upload_fraction: gbps(4 * ranges.len(), device.upload_ms) / bw.host_to_device,
            resident_fraction: gbps(gpu.frame_bytes(nv, nt), device.resident_ms)
                / bw.device_to_device,
        });
    }
    Ok((name, bw, rows))
}
