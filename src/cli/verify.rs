//! `oramg verify`: the CUDA backend's outputs compared byte for byte with
//! the CPU reference (feature `cuda`).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::output::Stdout;

/// Compares GPU and CPU outputs byte for byte.
///
/// Nine thesis configurations, random rigs, gallery frames, and the
/// recordings in --data; prints a PASS/FAIL line per case (needs a build
/// with --features cuda). Fails (exit 1) if any case differs.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// The GPU backend to check against the CPU
    #[arg(long, value_enum, default_value_t = GpuBackend::Cuda)]
    backend: GpuBackend,
    /// A folder with the shared Ouster recordings, to verify their first
    /// frames too
    #[arg(long, value_name = "DIR")]
    data: Option<PathBuf>,
    /// How many seeded random rigs to verify
    #[arg(long, value_name = "N", default_value_t = 20)]
    random: usize,
    /// The GPU frame memory to verify: device buffers, mapped (zero-copy)
    /// host memory, both (every case in each), or auto (what the GPU
    /// would get by default)
    #[arg(long, value_enum, default_value_t = VerifyMemory::Both)]
    gpu_memory: VerifyMemory,
}

/// The frame memories `verify` runs each case in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum VerifyMemory {
    /// The GPU's default (mapped when integrated, else device).
    Auto,
    /// Device buffers with copies.
    Device,
    /// Mapped host memory, no copies.
    Mapped,
    /// Each case in device memory and in mapped memory.
    Both,
}

impl VerifyMemory {
    /// The executor memories to run.
    #[cfg_attr(not(feature = "cuda"), allow(dead_code))]
    fn modes(self) -> &'static [oramg_cuda::GpuMemory] {
        use oramg_cuda::GpuMemory;
        match self {
            VerifyMemory::Auto => &[GpuMemory::Auto],
            VerifyMemory::Device => &[GpuMemory::Device],
            VerifyMemory::Mapped => &[GpuMemory::Mapped],
            VerifyMemory::Both => &[GpuMemory::Device, GpuMemory::Mapped],
        }
    }
}

/// The backends `verify` compares with the CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GpuBackend {
    /// The CUDA backend.
    Cuda,
    /// The same as `cuda` here: verify needs the GPU.
    Auto,
}

/// Runs `oramg verify`.
#[cfg(not(feature = "cuda"))]
pub fn run(a: &VerifyArgs, _out: &mut Stdout) -> anyhow::Result<()> {
    let _ = (a.backend, &a.data, a.random, a.gpu_memory);
    anyhow::bail!("this oramg was built without the CUDA backend (rebuild with --features cuda)")
}

/// Runs `oramg verify`.
#[cfg(feature = "cuda")]
pub fn run(a: &VerifyArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let _ = a.backend;
    let verdicts = gpu::verify_all(a.data.as_deref(), a.random, a.gpu_memory.modes());
    let failed = verdicts.iter().filter(|v| !v.pass).count();
    for v in &verdicts {
        writeln!(
            out,
            "{} {}: {}",
            if v.pass { "PASS" } else { "FAIL" },
            v.case,
            v.detail
        )?;
    }
    writeln!(out, "{} passed, {} failed", verdicts.len() - failed, failed)?;
    if failed > 0 {
        anyhow::bail!("{failed} case(s) differ");
    }
    Ok(())
}

#[cfg(feature = "cuda")]
mod gpu {
    use std::path::Path;

    use oramg::gpu::stream_frame;
    use oramg_core::rig::{Rig, ValidRig, THESIS_CONFIGS};
    use oramg_core::sphere::synthetic_sphere_ranges;
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaExecutor, GpuMemory};

    use crate::cli::progress::Progress;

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

    /// Runs one frame on both backends and compares: the GPU meshes it
    /// three times on one executor, as a whole frame in one launch (the
    /// fused frame kernel), as a whole frame in two launches and streamed
    /// donut by donut, and each must equal the CPU reference byte for byte (vertices,
    /// triangles, the point → vertex map and the counts).
    fn verify_frame(case: &str, rig: &ValidRig, ranges: &[u32], modes: &[GpuMemory]) -> Verdict {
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
        let mut problems = Vec::new();
        for &memory in modes {
            let mut gpu = match CudaExecutor::with_memory(&view, memory) {
                Ok(g) => g,
                Err(e) => return fail(format!("{} memory: {e}", memory.name())),
            };
            let memory = gpu.memory().name();
            for way in [
                "whole frame, one launch",
                "whole frame, two launches",
                "streamed",
            ] {
                let how = format!("{memory} memory, {way}");
                let run = match way {
                    "streamed" => stream_frame(&mut gpu, ranges).map(|f| f.to_owned_frame()),
                    _ => {
                        let one = way.ends_with("one launch");
                        if gpu.set_one_launch(one) != one {
                            problems.push(format!("{how}: the GPU cannot hold the frame grid"));
                        }
                        gpu.execute(ranges)
                    }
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
        }
        let memories: Vec<&str> = modes.iter().map(|m| m.name()).collect();
        Verdict {
            case: case.to_owned(),
            pass: problems.is_empty(),
            detail: if problems.is_empty() {
                format!(
                    "{} vertices, {} triangles byte-identical (whole in one and two launches, \
                     streamed; {} memory)",
                    cpu.vertices().len(),
                    cpu.triangles_out().len(),
                    memories.join(" and ")
                )
            } else {
                problems.join("; ")
            },
        }
    }

    /// Collects verdicts and notes each on stderr as it comes.
    struct Verdicts {
        list: Vec<Verdict>,
        progress: Progress,
    }

    impl Verdicts {
        fn push(&mut self, v: Verdict) {
            self.progress.note(&format!(
                "{} {}",
                if v.pass { "pass" } else { "FAIL" },
                v.case
            ));
            self.progress.step();
            self.list.push(v);
        }
        fn fail(&mut self, case: String, detail: String) {
            self.push(Verdict {
                case,
                pass: false,
                detail,
            });
        }
    }

    /// Every verification case: the nine configurations, seeded random rigs
    /// (with noisy, partly missing frames), gallery frames and, if `data` is
    /// given, the real recordings. A case that cannot even be set up is a
    /// failed verdict, not a panic.
    pub fn verify_all(data: Option<&Path>, random: usize, modes: &[GpuMemory]) -> Vec<Verdict> {
        let recordings = if data.is_some() {
            oramg::io::metadata::SHARED_RECORDINGS.len()
        } else {
            0
        };
        let cases = THESIS_CONFIGS.len() + random + 2 + recordings;
        let mut out = Verdicts {
            list: Vec::new(),
            progress: Progress::bar(cases as u64, "verify"),
        };
        for (b, c) in THESIS_CONFIGS {
            let case = format!("sphere {b}x{c}x6");
            let ranges = Rig::thesis_default(b, c)
                .and_then(Rig::into_valid)
                .map_err(|e| e.to_string())
                .and_then(|rig| {
                    let mut ranges = vec![0; (b * c * 6) as usize];
                    synthetic_sphere_ranges(&rig, 1000.0, &mut ranges)
                        .map_err(|e| e.to_string())?;
                    Ok((rig, ranges))
                });
            match ranges {
                Ok((rig, ranges)) => out.push(verify_frame(&case, &rig, &ranges, modes)),
                Err(e) => out.fail(case, e),
            }
        }
        let mut rng = oramg::rigs::Rng(0x005E_ED0F_0EA1);
        for k in 0..random {
            let (rig, label) = oramg::rigs::random_rig(&mut rng);
            let case = format!("random #{k} ({label})");
            let points = rig.shape().points() as usize;
            let mut ranges = vec![0; points];
            if let Err(e) = synthetic_sphere_ranges(&rig, 3000.0, &mut ranges) {
                out.fail(case, e.to_string());
                continue;
            }
            // Noise, dropouts and a few far outliers exercise every test.
            for r in ranges.iter_mut() {
                let x = rng.next_u64();
                *r = match x % 50 {
                    0 => 0,
                    1 => *r * 2,
                    _ => (i64::from(*r) + (x >> 32) as i64 % 21 - 10).max(1) as u32,
                };
            }
            out.push(verify_frame(&case, &rig, &ranges, modes));
        }
        for seed in [1u64, 2] {
            let case = format!("gallery seed {seed}");
            let rig = match oramg::sim::demo::demo_rig().into_valid() {
                Ok(rig) => rig,
                Err(e) => {
                    out.fail(case, e.to_string());
                    continue;
                }
            };
            let config = oramg::sim::gallery::GalleryConfig {
                seed,
                ..Default::default()
            };
            let scan = oramg::sim::gallery::scan(&rig, &config);
            out.push(verify_frame(&case, &rig, &scan.ranges, modes));
        }
        if let Some(dir) = data {
            for (pcap, meta) in oramg::io::metadata::SHARED_RECORDINGS {
                let case = format!("recording {pcap}");
                let loaded = (|| -> Result<(ValidRig, Vec<u32>), String> {
                    let text =
                        std::fs::read_to_string(dir.join(meta)).map_err(|e| e.to_string())?;
                    let info = oramg::io::metadata::SensorInfo::from_json(&text)
                        .map_err(|e| e.to_string())?;
                    let bytes = std::fs::read(dir.join(pcap)).map_err(|e| e.to_string())?;
                    let (d, _) = oramg::io::pcap::parse_udp(&bytes).map_err(|e| e.to_string())?;
                    let (frames, _) = oramg::scan::frames_from_datagrams(&info, &d, |_, _| {})
                        .map_err(|e| e.to_string())?;
                    let rig = info
                        .rig(&[0.0])
                        .and_then(Rig::into_valid)
                        .map_err(|e| e.to_string())?;
                    Ok((rig, frames.first().ok_or("no frame")?.ranges.clone()))
                })();
                match loaded {
                    Ok((rig, ranges)) => out.push(verify_frame(&case, &rig, &ranges, modes)),
                    Err(e) => out.fail(case, e),
                }
            }
        }
        out.list
    }
}
