//! `oramg bench`: the nine thesis configurations timed on the CPU
//! reference (plan build and frame) or on the GPU (per stage, feature
//! `cuda`), beside the thesis's RTX 2070 times.

use std::time::Instant;

use anyhow::{anyhow, Context};
use clap::Args;
use oramg_core::rig::{Rig, THESIS_CONFIGS};
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};
use serde::Serialize;

use super::args::BackendChoice;
use super::output::Stdout;
use super::progress::{note, Progress};
use super::report::ms_since;

/// Times the nine thesis configurations.
///
/// On the GPU per stage (whole and streamed frames, device memory,
/// bandwidth; needs a build with --features cuda), on the CPU the plan
/// build and a frame; both beside the thesis RTX 2070.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Where to time: the GPU, the CPU reference, or the GPU if there is
    /// one
    #[arg(long, value_enum, default_value_t = BackendChoice::Cuda)]
    backend: BackendChoice,
    /// Runs per configuration [default: 100 on the GPU, 20 on the CPU]
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    runs: Option<u32>,
    /// Print one JSON object instead of a table
    #[arg(long)]
    json: bool,
}

/// Thesis Table 7 total times on the RTX 2070, ms, beams-major (64×4096
/// from the text: 21.7 ms).
const THESIS_RTX2070_MS: [f64; 9] = [
    1.630545, 3.478869, 6.255273, 3.013435, 6.385485, 12.101261, 5.649737, 11.546504, 21.7,
];

/// Peak DRAM bandwidth of the thesis's Jetson Nano 2GB, GB/s (thesis §4.1).
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
const JETSON_NANO_GBPS: f64 = 25.6;
/// Peak DRAM bandwidth of the thesis's RTX 2070, GB/s (thesis §4.1).
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
const RTX2070_GBPS: f64 = 448.0;
/// The thesis's Jetson Nano frame (Table 8, field test, 16×1024 only), ms.
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
const THESIS_NANO_16X1024_MS: f64 = 8.850133;

/// The frame time, ms, implied by moving `bytes` at `gbps` GB/s: an
/// estimate for a device not at hand, and a lower bound (no launch,
/// latency or compute costs).
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn bandwidth_estimate_ms(bytes: usize, gbps: f64) -> f64 {
    bytes as f64 / (gbps * 1e9) * 1e3
}

/// A GPU as the frame-time estimate sees it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
struct GpuModel {
    /// CUDA cores (multiprocessors × cores per multiprocessor).
    cores: u32,
    /// SM clock, MHz.
    clock_mhz: f64,
    /// DRAM bandwidth, GB/s (peak, or measured device → device).
    dram_gbps: f64,
}

/// The thesis's Jetson Nano: one Maxwell SM of 128 cores at 921.6 MHz,
/// 25.6 GB/s (thesis §4.1; NVIDIA's module data sheet).
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
const JETSON_NANO: GpuModel = GpuModel {
    cores: 128,
    clock_mhz: 921.6,
    dram_gbps: JETSON_NANO_GBPS,
};

/// CUDA cores per multiprocessor of compute capability `cc` (NVIDIA's
/// programming guide, "arithmetic instructions" throughput table).
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn cores_per_multiprocessor(cc: (u32, u32)) -> u32 {
    match cc {
        (3, _) => 192,
        (6, 0) | (7, _) | (8, 0) => 64,
        _ => 128,
    }
}

/// Frame times measured on one GPU, fitted as `latency + bytes × slope`
/// (least squares over the configurations): the latency is what a frame
/// costs however small (launch, look-back chain), the slope's inverse the
/// bandwidth the kernels reach. `None` with fewer than two distinct sizes.
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn fit_latency_and_slope(samples: &[(usize, f64)]) -> Option<(f64, f64)> {
    let n = samples.len() as f64;
    let mx = samples.iter().map(|s| s.0 as f64).sum::<f64>() / n;
    let my = samples.iter().map(|s| s.1).sum::<f64>() / n;
    let sxx: f64 = samples.iter().map(|s| (s.0 as f64 - mx).powi(2)).sum();
    let sxy: f64 = samples.iter().map(|s| (s.0 as f64 - mx) * (s.1 - my)).sum();
    if samples.len() < 2 || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    Some(((my - slope * mx).max(0.0), slope.max(0.0)))
}

/// The estimated frame time, ms, on `target` of a frame that took
/// `measured_ms` and moves `bytes` on `here`, given the fit
/// `(latency_ms, slope_ms_per_byte)` over `here`'s frames:
///
/// `latency × f_here / f_target + max(bytes / (η × B_target),
/// (measured − latency) × (N_here × f_here) / (N_target × f_target))`
///
/// with η = (1 / slope) / B_here the share of its DRAM bandwidth the
/// kernels reach here, N the CUDA cores and f the clocks: the latency
/// scales with the clock; the rest is bound either by memory (the same
/// share of the target's bandwidth) or by arithmetic throughput (the
/// measured size-dependent time scaled by cores × clock), whichever is
/// slower. An estimate, not a measurement.
// Used by the GPU table (feature `cuda`) and the tests.
#[cfg_attr(not(feature = "cuda"), allow(dead_code))]
fn estimate_frame_ms(
    here: &GpuModel,
    target: &GpuModel,
    (latency_ms, slope_ms_per_byte): (f64, f64),
    measured_ms: f64,
    bytes: usize,
) -> f64 {
    let clock = here.clock_mhz / target.clock_mhz;
    let throughput =
        (f64::from(here.cores) * here.clock_mhz) / (f64::from(target.cores) * target.clock_mhz);
    let reached_gbps = if slope_ms_per_byte > 0.0 {
        1.0 / slope_ms_per_byte / 1e6
    } else {
        here.dram_gbps
    };
    let share = (reached_gbps / here.dram_gbps).clamp(1e-6, 1.0);
    let memory = bandwidth_estimate_ms(bytes, share * target.dram_gbps);
    let arithmetic = (measured_ms - latency_ms).max(0.0) * throughput;
    latency_ms * clock + memory.max(arithmetic)
}

/// The median of `v` (the upper one for even lengths); 0 when empty.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `oramg bench`.
pub fn run(a: &BenchArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let runs = |default: u32| a.runs.unwrap_or(default) as usize;
    match a.backend {
        BackendChoice::Cpu => cpu_bench(runs(20), a.json, out),
        BackendChoice::Cuda => gpu_bench(runs(100), a.json, out),
        BackendChoice::Auto if oramg_cuda::built_with_cuda() => gpu_bench(runs(100), a.json, out)
            .or_else(|why| {
                if super::output::is_stdout_closed(&why) {
                    return Err(why);
                }
                note(&format!(
                    "bench: no usable GPU ({why:#}); running on the CPU"
                ));
                cpu_bench(runs(20), a.json, out)
            }),
        BackendChoice::Auto => {
            note("bench: this oramg has no CUDA backend; running on the CPU");
            cpu_bench(runs(20), a.json, out)
        }
    }
}

/// One CPU bench row: medians over the runs, ms.
#[derive(Clone, Copy, Debug, Serialize)]
struct CpuBenchRow {
    beams: u32,
    columns: u32,
    /// Plan build, fine mesh and allocation included.
    plan_ms: f64,
    /// One frame of the synthetic sphere: ranges → compacted mesh.
    frame_ms: f64,
    vertices: u32,
    triangles: u32,
    thesis_rtx2070_ms: f64,
}

#[derive(Serialize)]
struct CpuBenchReport {
    backend: &'static str,
    runs: usize,
    rows: Vec<CpuBenchRow>,
}

/// Times the CPU reference on the nine configurations, `runs` plan builds
/// and `runs` frames each (on the calling thread), noting each
/// configuration on stderr as it finishes.
fn bench_cpu(runs: usize) -> anyhow::Result<Vec<CpuBenchRow>> {
    let runs = runs.max(1);
    let progress = Progress::bar(THESIS_CONFIGS.len() as u64, "bench (CPU)");
    let mut rows = Vec::new();
    for ((beams, columns), thesis) in THESIS_CONFIGS.into_iter().zip(THESIS_RTX2070_MS) {
        let config = || format!("{beams}×{columns}×6");
        let rig = Rig::thesis_default(beams, columns)
            .and_then(Rig::into_valid)
            .with_context(config)?;
        let mut plan_ms = Vec::new();
        let mut plan = None;
        for _ in 0..runs {
            let t = Instant::now();
            let p = OwnedPlan::build(&rig).with_context(config)?;
            plan_ms.push(ms_since(t));
            plan = Some(p);
        }
        let plan = plan.ok_or_else(|| anyhow!("no plan"))?;
        let view = plan.view();
        let mut ranges = vec![0; plan.header().shape().points() as usize];
        synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).with_context(config)?;
        let mut ex = Executor::new(plan.header());
        let mut frame_ms = Vec::new();
        let mut counts = None;
        for _ in 0..runs {
            let t = Instant::now();
            let c = ex.execute(&view, &ranges).with_context(config)?;
            frame_ms.push(ms_since(t));
            counts = Some(c);
        }
        let c = counts.ok_or_else(|| anyhow!("no frame"))?;
        let row = CpuBenchRow {
            beams,
            columns,
            plan_ms: median(plan_ms),
            frame_ms: median(frame_ms),
            vertices: c.vertices,
            triangles: c.triangles(),
            thesis_rtx2070_ms: thesis,
        };
        progress.note(&format!(
            "bench {beams}×{columns}×6: plan {:.3} ms, frame {:.3} ms",
            row.plan_ms, row.frame_ms
        ));
        progress.step();
        rows.push(row);
    }
    Ok(rows)
}

/// The CPU reference table: plan build and frame per configuration.
fn cpu_bench(runs: usize, json: bool, out: &mut Stdout) -> anyhow::Result<()> {
    let rows = bench_cpu(runs)?;
    if json {
        return out.json(&CpuBenchReport {
            backend: "cpu",
            runs,
            rows,
        });
    }
    writeln!(
        out,
        "CPU reference, one thread; medians of {runs} runs; times in ms"
    )?;
    writeln!(
        out,
        "| config | plan build (with fine mesh) | frame | vertices | triangles | thesis RTX 2070 | thesis ÷ frame |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|---|")?;
    for r in &rows {
        writeln!(
            out,
            "| {}×{}×6 | {:.3} | {:.3} | {} | {} | {:.3} | {:.2}× |",
            r.beams,
            r.columns,
            r.plan_ms,
            r.frame_ms,
            r.vertices,
            r.triangles,
            r.thesis_rtx2070_ms,
            r.thesis_rtx2070_ms / r.frame_ms.max(1e-9)
        )?;
    }
    Ok(())
}

#[cfg(not(feature = "cuda"))]
fn gpu_bench(_runs: usize, _json: bool, _out: &mut Stdout) -> anyhow::Result<()> {
    anyhow::bail!(
        "this oramg was built without the CUDA backend (rebuild with --features cuda); \
         for the CPU reference use --backend cpu"
    )
}

#[cfg(feature = "cuda")]
use gpu::gpu_bench;

/// The GPU table (feature `cuda`).
#[cfg(feature = "cuda")]
mod gpu {
    use std::time::Instant;

    use anyhow::Context;
    use oramg::sim::gallery::encode_packets;
    use oramg_core::packet::{AssemblerBuffers, ChannelMap, DonutAssembler, PacketFormat, Profile};
    use oramg_core::rig::{Rig, THESIS_CONFIGS};
    use oramg_core::sphere::synthetic_sphere_ranges;
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaExecutor, DeviceTimes, GpuMemory};
    use serde::Serialize;

    use super::{
        bandwidth_estimate_ms, cores_per_multiprocessor, estimate_frame_ms, fit_latency_and_slope,
        median, ms_since, GpuModel, Progress, Stdout, JETSON_NANO, JETSON_NANO_GBPS, RTX2070_GBPS,
        THESIS_NANO_16X1024_MS, THESIS_RTX2070_MS,
    };

    /// One GPU bench row: medians over `runs` frames, ms.
    #[derive(Clone, Copy, Debug, Serialize)]
    struct GpuBenchRow {
        beams: u32,
        columns: u32,
        /// Median device times of whole frames.
        upload_ms: f64,
        /// The point kernel of a two-launch frame.
        xyz_ms: f64,
        /// The triangle kernel of a two-launch frame.
        triangles_ms: f64,
        download_ms: f64,
        /// Ranges resident → mesh resident, as frames run by default (one
        /// launch of the fused frame kernel where the GPU holds its grid).
        resident_ms: f64,
        /// The same as a point launch and a triangle launch.
        resident_two_launches_ms: f64,
        /// Whether `resident_ms` is the one-launch kernel.
        one_launch: bool,
        /// Blocks of the fused kernel's persistent grid.
        frame_blocks: u32,
        /// Median latency of streamed frames from the start of the last
        /// donut's upload to the mesh complete on the device.
        last_donut_ms: f64,
        /// Median wall time of a whole frame, ranges in the executor's
        /// pinned staging buffer (where the acquisition path writes them)
        /// → mesh in pinned host memory: upload, kernels, download.
        end_to_end_ms: f64,
        /// The same from ranges in an ordinary slice (`execute_ref`: a host
        /// copy into the staging buffer first).
        end_to_end_copy_in_ms: f64,
        /// `end_to_end_ms` with the mesh copied only after the counts are
        /// read (two round trips), in two launches: the executor as it was.
        end_to_end_counts_first_ms: f64,
        /// Ranges up and the mesh down at the measured copy bandwidths.
        copy_floor_ms: f64,
        /// Share of frames whose counts and mesh came down in one round
        /// trip.
        one_round_trip_share: f64,
        /// Median CPU-reference frame time.
        cpu_ms: f64,
        thesis_rtx2070_ms: f64,
        /// Device memory held, bytes.
        device_bytes: usize,
        /// Bytes the kernels must move per resident frame (the estimates'
        /// basis).
        frame_bytes: usize,
        /// Estimate, not a measurement: `frame_bytes` at the Jetson Nano's
        /// 25.6 GB/s (a lower bound).
        estimate_jetson_nano_ms: f64,
        /// Estimate, not a measurement: this GPU's resident time carried to
        /// the Jetson Nano by `estimate_frame_ms` (latency × clock ratio +
        /// the slower of memory and arithmetic).
        estimate_jetson_nano_scaled_ms: f64,
        /// The thesis's Jetson Nano frame (Table 8; 16×1024 only).
        thesis_jetson_nano_ms: Option<f64>,
        /// Estimate, not a measurement: `frame_bytes` at the RTX 2070's
        /// 448 GB/s.
        estimate_rtx2070_ms: f64,
        /// Upload bandwidth achieved, as a fraction of the measured
        /// host → device copy bandwidth.
        upload_bandwidth_fraction: f64,
        /// Bytes the kernels must move per resident frame over its time,
        /// as a fraction of the measured device → device copy bandwidth.
        resident_bandwidth_fraction: f64,
        /// Median wall time from a frame's packets in host memory to its
        /// mesh in host memory (assembly, upload, kernels, download), with
        /// device buffers and copies.
        packets_to_mesh_device_ms: f64,
        /// The same with mapped (zero-copy) host memory: the assembler
        /// writes ranges where the kernels read them, the kernels write the
        /// mesh where the host reads it.
        packets_to_mesh_mapped_ms: f64,
        /// Whether both modes gave the same mesh, byte for byte.
        packets_to_mesh_identical: bool,
    }

    /// The mesh of one end-to-end frame and the median wall time, ms.
    struct EndToEnd {
        ms: f64,
        vertices: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    }

    /// Times `runs` frames from legacy packets in host memory (`packets`,
    /// per donut) to the mesh in host memory, on a new executor with
    /// frame memory `memory`.
    fn packets_to_mesh(
        view: &oramg_core::PlanRef<'_>,
        memory: GpuMemory,
        packets: &[Vec<Vec<u8>>],
        format: &PacketFormat,
        columns: u32,
        runs: usize,
    ) -> anyhow::Result<EndToEnd> {
        let mut gpu = CudaExecutor::with_memory(view, memory)?;
        let ppd = gpu.points_per_donut() as usize;
        let (n, words) = AssemblerBuffers::sizes(columns, format);
        anyhow::ensure!(
            n == ppd,
            "a donut of packets is {n} ranges, the plan's {ppd}"
        );
        let mut reflectivity = vec![0u16; n];
        let mut received = vec![0u32; words];
        let mut wall = Vec::with_capacity(runs);
        let mut last = None;
        for run in 0..=runs {
            let t = Instant::now();
            let staged = gpu.staged_ranges_mut()?;
            for (donut, ranges) in packets.iter().zip(staged.chunks_exact_mut(ppd)) {
                let buffers = AssemblerBuffers {
                    ranges,
                    reflectivity: &mut reflectivity,
                    received: &mut received,
                };
                let mut assembler = DonutAssembler::new(buffers, columns, format)?;
                for p in donut {
                    assembler.push(p);
                }
            }
            let f = gpu.execute_staged()?;
            let ms = ms_since(t);
            // Run 0 warms up (first touch of the buffers, JIT caches).
            if run > 0 {
                wall.push(ms);
            }
            if run == runs {
                last = Some((f.vertices.to_vec(), f.triangles.to_vec()));
            }
        }
        let (vertices, triangles) = last.unwrap_or_default();
        Ok(EndToEnd {
            ms: median(wall),
            vertices,
            triangles,
        })
    }

    #[derive(Serialize)]
    struct GpuBenchReport {
        device: String,
        /// Pinned host → device copy bandwidth, GB/s.
        host_to_device_gbps: f64,
        /// Device → pinned host copy bandwidth, GB/s.
        device_to_host_gbps: f64,
        /// Device → device (bytes read plus written), GB/s.
        device_to_device_gbps: f64,
        /// This GPU as the Jetson estimate models it.
        model: Option<GpuModel>,
        /// The fit of resident time over bytes moved: latency, ms.
        fit_latency_ms: f64,
        /// The fit's slope, ms per byte (its inverse: the bandwidth the
        /// kernels reach).
        fit_ms_per_byte: f64,
        rows: Vec<GpuBenchRow>,
    }

    /// Benchmarks the nine configurations on the GPU (and the CPU
    /// reference): whole frames (per-stage times), streamed frames (the
    /// last donut's latency) and the device's copy bandwidth.
    fn bench(runs: usize) -> anyhow::Result<GpuBenchReport> {
        let progress = Progress::bar(THESIS_CONFIGS.len() as u64, "bench (GPU)");
        let mut report = GpuBenchReport {
            device: String::new(),
            host_to_device_gbps: 0.0,
            device_to_host_gbps: 0.0,
            device_to_device_gbps: 0.0,
            model: None,
            fit_latency_ms: 0.0,
            fit_ms_per_byte: 0.0,
            rows: Vec::new(),
        };
        let mut bandwidth = oramg_cuda::CopyBandwidth::default();
        for ((b, c), thesis) in THESIS_CONFIGS.into_iter().zip(THESIS_RTX2070_MS) {
            let config = || format!("{b}×{c}×6");
            let rig = Rig::thesis_default(b, c)
                .and_then(Rig::into_valid)
                .with_context(config)?;
            let plan = OwnedPlan::build(&rig).with_context(config)?;
            let view = plan.view();
            let mut ranges = vec![0; (b * c * 6) as usize];
            synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).with_context(config)?;
            let mut gpu = CudaExecutor::new(&view).with_context(config)?;
            if report.device.is_empty() {
                report.device = gpu.device_name().to_owned();
                bandwidth = gpu
                    .copy_bandwidth(64 << 20)
                    .context("measuring the copy bandwidth")?;
                report.host_to_device_gbps = bandwidth.host_to_device_gbps;
                report.device_to_host_gbps = bandwidth.device_to_host_gbps;
                report.device_to_device_gbps = bandwidth.device_to_device_gbps;
                let f = gpu.device_figures();
                report.model = Some(GpuModel {
                    cores: f.multiprocessors * cores_per_multiprocessor(f.compute_capability),
                    clock_mhz: f64::from(f.clock_khz) / 1e3,
                    dram_gbps: bandwidth.device_to_device_gbps,
                });
            }
            // Whole frames, two launches then one (the default), in one
            // run on one card.
            let mut whole = |one: bool| -> anyhow::Result<(Vec<DeviceTimes>, Vec<f64>)> {
                gpu.set_one_launch(one);
                gpu.execute_ref(&ranges).with_context(config)?; // warm-up
                let (mut times, mut wall) = (Vec::new(), Vec::new());
                for _ in 0..runs {
                    let t = Instant::now();
                    let f = gpu.execute_ref(&ranges).with_context(config)?;
                    wall.push(ms_since(t));
                    times.push(f.times);
                }
                Ok((times, wall))
            };
            let (two, _) = whole(false)?;
            let (samples, wall_copy_in) = whole(true)?;
            let (nv, nt) = {
                let (v, t) = gpu.last_mesh();
                (v.len(), t.len())
            };
            // From the staging buffer, as the acquisition path fills it.
            gpu.staged_ranges_mut()
                .with_context(config)?
                .copy_from_slice(&ranges);
            let mut staged = |one: bool| -> anyhow::Result<(Vec<f64>, usize)> {
                gpu.set_one_launch(one);
                gpu.set_one_round_trip(one);
                let (mut wall, mut round_trips) = (Vec::new(), 0usize);
                for _ in 0..runs {
                    let t = Instant::now();
                    let f = gpu.execute_staged().with_context(config)?;
                    wall.push(ms_since(t));
                    round_trips += usize::from(f.times.one_round_trip);
                }
                Ok((wall, round_trips))
            };
            let (wall_counts_first, _) = staged(false)?;
            let (wall, round_trips) = staged(true)?;
            let ppd = gpu.points_per_donut() as usize;
            let donuts = gpu.donuts() as usize;
            let mut last = Vec::new();
            for _ in 0..runs {
                gpu.begin_frame().with_context(config)?;
                for (d, donut) in ranges.chunks_exact(ppd).enumerate() {
                    if d + 1 == donuts {
                        // The last donut arrives after the others are done.
                        gpu.wait_idle().with_context(config)?;
                    }
                    gpu.submit_donut(d as u32, donut).with_context(config)?;
                }
                let f = gpu.finish_frame().with_context(config)?;
                last.push(f64::from(f.times.last_donut_ms));
            }
            let m = |samples: &[DeviceTimes], f: fn(&DeviceTimes) -> f32| {
                median(samples.iter().map(|s| f64::from(f(s))).collect()) as f32
            };
            let mut cpu = Executor::new(plan.header());
            let mut cpu_ms = Vec::new();
            for _ in 0..runs.min(20) {
                let t = Instant::now();
                cpu.execute(&view, &ranges).with_context(config)?;
                cpu_ms.push(ms_since(t));
            }
            let frame_bytes = gpu.frame_bytes(nv, nt);
            let device_bytes = gpu.device_bytes();
            let frame_blocks = gpu.frame_blocks();
            let one_launch = samples.iter().all(|s| s.one_launch);
            // One executor (and context) at a time.
            drop(gpu);
            let columns = c;
            let format = PacketFormat::new(Profile::Legacy, b as usize, 16, ChannelMap::packed(b))
                .with_context(config)?;
            let reflectivity = vec![0u16; (b * c) as usize];
            let packets: Vec<Vec<Vec<u8>>> = ranges
                .chunks_exact(ppd)
                .map(|donut| encode_packets(donut, &reflectivity, c, b, 1))
                .collect();
            let e2e = |memory| {
                packets_to_mesh(&view, memory, &packets, &format, columns, runs)
                    .with_context(|| format!("{} packets → mesh ({})", config(), memory.name()))
            };
            let copied = e2e(GpuMemory::Device)?;
            let mapped = e2e(GpuMemory::Mapped)?;
            let (upload, resident) = (m(&samples, |s| s.upload_ms), m(&samples, |s| s.resident_ms));
            let gbps = |bytes: usize, ms: f32| bytes as f64 / 1e9 / (f64::from(ms).max(1e-6) / 1e3);
            report.rows.push(GpuBenchRow {
                beams: b,
                columns: c,
                upload_ms: f64::from(upload),
                xyz_ms: f64::from(m(&two, |s| s.xyz_ms)),
                triangles_ms: f64::from(m(&two, |s| s.triangles_ms)),
                download_ms: f64::from(m(&samples, |s| s.download_ms)),
                resident_ms: f64::from(resident),
                resident_two_launches_ms: f64::from(m(&two, |s| s.resident_ms)),
                one_launch,
                frame_blocks,
                last_donut_ms: median(last),
                end_to_end_ms: median(wall),
                end_to_end_copy_in_ms: median(wall_copy_in),
                end_to_end_counts_first_ms: median(wall_counts_first),
                copy_floor_ms: bandwidth.floor_ms(4 * ranges.len(), 12 * (nv + nt)),
                one_round_trip_share: round_trips as f64 / runs.max(1) as f64,
                cpu_ms: median(cpu_ms),
                thesis_rtx2070_ms: thesis,
                device_bytes,
                frame_bytes,
                estimate_jetson_nano_ms: bandwidth_estimate_ms(frame_bytes, JETSON_NANO_GBPS),
                estimate_jetson_nano_scaled_ms: 0.0,
                thesis_jetson_nano_ms: ((b, c) == (16, 1024)).then_some(THESIS_NANO_16X1024_MS),
                estimate_rtx2070_ms: bandwidth_estimate_ms(frame_bytes, RTX2070_GBPS),
                upload_bandwidth_fraction: gbps(4 * ranges.len(), upload)
                    / report.host_to_device_gbps,
                resident_bandwidth_fraction: gbps(frame_bytes, resident)
                    / report.device_to_device_gbps,
                packets_to_mesh_device_ms: copied.ms,
                packets_to_mesh_mapped_ms: mapped.ms,
                packets_to_mesh_identical: copied.vertices == mapped.vertices
                    && copied.triangles == mapped.triangles
                    && !copied.triangles.is_empty(),
            });
            progress.step();
        }
        let fit_samples: Vec<(usize, f64)> = report
            .rows
            .iter()
            .map(|r| (r.frame_bytes, r.resident_ms))
            .collect();
        if let (Some(fit), Some(model)) = (fit_latency_and_slope(&fit_samples), report.model) {
            (report.fit_latency_ms, report.fit_ms_per_byte) = fit;
            for r in &mut report.rows {
                r.estimate_jetson_nano_scaled_ms =
                    estimate_frame_ms(&model, &JETSON_NANO, fit, r.resident_ms, r.frame_bytes);
            }
        }
        Ok(report)
    }

    /// The GPU table in the shape of thesis Table 7.
    pub(super) fn gpu_bench(runs: usize, json: bool, out: &mut Stdout) -> anyhow::Result<()> {
        let report = bench(runs.max(3))?;
        if json {
            return out.json(&report);
        }
        writeln!(
            out,
            "device: {}; medians of {runs} frames; times in ms; measured copy bandwidth \
             {:.1} GB/s host→device, {:.1} GB/s device→host (pinned), {:.0} GB/s \
             device→device (read + write)",
            report.device,
            report.host_to_device_gbps,
            report.device_to_host_gbps,
            report.device_to_device_gbps
        )?;
        writeln!(
            out,
            "resident frame = ranges on the GPU → mesh on the GPU: one launch of the fused frame \
             kernel (blocks = its persistent grid), beside the two launches (XYZ, triangles); end \
             to end = ranges in the pinned staging buffer → mesh in pinned host memory (wall), \
             beside the same with the mesh copied after the counts in two launches (as before \
             the fused kernel) and from an ordinary slice (copy in); floor = ranges up and mesh down at \
             the measured copy bandwidths."
        )?;
        writeln!(
            out,
            "| config | upload | resident frame (one launch) | blocks | two launches | XYZ | triangles | download | last donut → mesh | end to end | end to end (counts first, two launches) | end to end (copy in) | copy floor | end to end ÷ floor | CPU ref | thesis RTX 2070 | thesis ÷ resident | thesis ÷ end to end | upload % BW | resident % BW | device MiB |"
        )?;
        writeln!(
            out,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        )?;
        for r in &report.rows {
            writeln!(
                out,
                "| {}×{}×6 | {:.4} | {:.4}{} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2} | {:.3} | {:.3} | {:.0}× | {:.1}× | {:.0} % | {:.0} % | {:.1} |",
                r.beams,
                r.columns,
                r.upload_ms,
                r.resident_ms,
                if r.one_launch { "" } else { " (two launches)" },
                r.frame_blocks,
                r.resident_two_launches_ms,
                r.xyz_ms,
                r.triangles_ms,
                r.download_ms,
                r.last_donut_ms,
                r.end_to_end_ms,
                r.end_to_end_counts_first_ms,
                r.end_to_end_copy_in_ms,
                r.copy_floor_ms,
                r.end_to_end_ms / r.copy_floor_ms.max(1e-9),
                r.cpu_ms,
                r.thesis_rtx2070_ms,
                r.thesis_rtx2070_ms / r.resident_ms.max(1e-6),
                r.thesis_rtx2070_ms / r.end_to_end_ms.max(1e-6),
                100.0 * r.upload_bandwidth_fraction,
                100.0 * r.resident_bandwidth_fraction,
                r.device_bytes as f64 / (1 << 20) as f64
            )?;
        }
        let one_trip = report
            .rows
            .iter()
            .map(|r| r.one_round_trip_share)
            .fold(1.0, f64::min);
        writeln!(
            out,
            "counts and mesh in one round trip: {:.0} % of staged frames or more in every \
             configuration",
            100.0 * one_trip
        )?;
        writeln!(out)?;
        writeln!(
            out,
            "End to end, legacy packets in host memory → mesh in host memory (wall time: \
             assembly, copies if any, kernels), medians of {runs} frames, ms; device = device \
             buffers with pinned copies, mapped = zero-copy host memory mapped into the GPU."
        )?;
        writeln!(
            out,
            "| config | device (copies) | mapped (zero-copy) | mapped ÷ device | same mesh |"
        )?;
        writeln!(out, "|---|---|---|---|---|")?;
        for r in &report.rows {
            writeln!(
                out,
                "| {}×{}×6 | {:.4} | {:.4} | {:.2} | {} |",
                r.beams,
                r.columns,
                r.packets_to_mesh_device_ms,
                r.packets_to_mesh_mapped_ms,
                r.packets_to_mesh_mapped_ms / r.packets_to_mesh_device_ms.max(1e-9),
                if r.packets_to_mesh_identical {
                    "yes"
                } else {
                    "NO"
                }
            )?;
        }
        writeln!(out)?;
        writeln!(
            out,
            "ESTIMATES, not measurements (no Jetson Nano or RTX 2070 here). Bandwidth bound: the \
             bytes the kernels move per resident frame at each device's peak DRAM bandwidth \
             ({JETSON_NANO_GBPS} GB/s, {RTX2070_GBPS} GB/s), without launch, latency or \
             compute costs. Scaled: this GPU's resident times fitted as latency + bytes × slope \
             (latency {:.4} ms, {:.0} GB/s reached), carried to the Nano (128 cores, 921.6 MHz) \
             as latency × clock ratio + the slower of memory (the same share of its bandwidth) \
             and arithmetic (the size-dependent time × cores·clock ratio); docs/cuda.md gives \
             the formula. Beside the thesis's measured times (Jetson Nano: Table 8, field test, \
             16×1024 only).",
            report.fit_latency_ms,
            if report.fit_ms_per_byte > 0.0 {
                1.0 / report.fit_ms_per_byte / 1e6
            } else {
                0.0
            }
        )?;
        writeln!(
            out,
            "| config | MB moved per frame | bandwidth bound Jetson Nano | scaled estimate Jetson Nano | thesis Jetson Nano | bandwidth bound RTX 2070 | thesis RTX 2070 (Table 7) |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|---|")?;
        for r in &report.rows {
            let thesis_nano = r
                .thesis_jetson_nano_ms
                .map_or_else(|| "–".to_owned(), |ms| format!("{ms:.3}"));
            writeln!(
                out,
                "| {}×{}×6 | {:.1} | {:.3} (est.) | {:.3} (est.) | {thesis_nano} | {:.4} (est.) | {:.3} |",
                r.beams,
                r.columns,
                r.frame_bytes as f64 / 1e6,
                r.estimate_jetson_nano_ms,
                r.estimate_jetson_nano_scaled_ms,
                r.estimate_rtx2070_ms,
                r.thesis_rtx2070_ms
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_takes_the_middle() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert_eq!(median(Vec::new()), 0.0);
    }

    #[test]
    fn the_latency_and_slope_fit_recovers_a_line() {
        let line = |bytes: usize| 0.01 + bytes as f64 * 2e-9;
        let samples: Vec<(usize, f64)> = [1_000_000, 3_000_000, 8_000_000, 20_000_000]
            .iter()
            .map(|&b| (b, line(b)))
            .collect();
        let (latency, slope) = fit_latency_and_slope(&samples).unwrap();
        assert!((latency - 0.01).abs() < 1e-12, "{latency}");
        assert!((slope - 2e-9).abs() < 1e-18, "{slope}");
        assert_eq!(fit_latency_and_slope(&samples[..1]), None);
        assert_eq!(fit_latency_and_slope(&[(5, 1.0), (5, 2.0)]), None);
    }

    #[test]
    fn the_scaled_estimate_follows_its_formula() {
        let here = GpuModel {
            cores: 16_896,
            clock_mhz: 1980.0,
            dram_gbps: 3000.0,
        };
        // Kernels reach 1000 GB/s here (a third of the bandwidth); 10 µs
        // of latency.
        let fit = (0.01, 1.0 / 1000.0 / 1e6);
        let bytes = 4_000_000;
        let measured = 0.01 + bytes as f64 / 1000.0 / 1e6;
        let est = estimate_frame_ms(&here, &JETSON_NANO, fit, measured, bytes);
        let latency = 0.01 * 1980.0 / 921.6;
        let memory = bytes as f64 / (25.6e9 / 3.0) * 1e3;
        let arithmetic = (measured - 0.01) * (16_896.0 * 1980.0) / (128.0 * 921.6);
        assert!(arithmetic > memory, "this example is bound by arithmetic");
        assert!((est - (latency + arithmetic)).abs() < 1e-12, "{est}");
        // The same GPU as target: the measurement back.
        let same = estimate_frame_ms(&here, &here, fit, measured, bytes);
        assert!((same - measured).abs() < 1e-12, "{same} vs {measured}");
        assert_eq!(cores_per_multiprocessor((5, 3)), 128);
        assert_eq!(cores_per_multiprocessor((7, 5)), 64);
        assert_eq!(cores_per_multiprocessor((9, 0)), 128);
    }

    #[test]
    fn bandwidth_estimate_is_bytes_over_bandwidth() {
        // 25.6 MB at 25.6 GB/s: 1 ms; at 448 GB/s: 1/17.5 ms.
        assert!((bandwidth_estimate_ms(25_600_000, JETSON_NANO_GBPS) - 1.0).abs() < 1e-12);
        let rtx = bandwidth_estimate_ms(25_600_000, RTX2070_GBPS);
        assert!((rtx - 25.6 / 448.0).abs() < 1e-12, "{rtx}");
        assert_eq!(bandwidth_estimate_ms(0, RTX2070_GBPS), 0.0);
    }
}
