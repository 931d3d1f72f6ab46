//! GPU tests (feature `cuda`, run on a machine with an NVIDIA GPU): the CUDA
//! backend's vertex and triangle buffers are byte-identical to the CPU
//! reference on every verification case. Without the feature this file
//! checks that the tool says plainly that CUDA is not built in.

#[cfg(feature = "cuda")]
#[test]
fn gpu_output_is_byte_identical_to_the_cpu_reference() {
    let data = crate::common::ouster_data_dir();
    let (code, out, err) = crate::common::oramg(&[
        "verify",
        "--backend",
        "cuda",
        "--data",
        data.to_str().unwrap(),
        "--random",
        "8",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    // Nine configurations, 8 random rigs, 2 gallery frames, 3 recordings.
    let cases = 9 + 8 + 2 + 3;
    let passed = out.lines().filter(|l| l.starts_with("PASS ")).count();
    assert_eq!(passed, cases, "{out}");
    assert!(!out.contains("FAIL"), "{out}");
    // By default every case runs in device memory and in mapped memory.
    let both = out
        .lines()
        .filter(|l| l.ends_with("device and mapped memory)"))
        .count();
    assert_eq!(both, cases, "{out}");
    assert!(
        out.ends_with(&format!("{cases} passed, 0 failed\n")),
        "{out}"
    );
    // One note per case on stderr as it finishes.
    assert_eq!(
        err.lines().filter(|l| l.starts_with("pass ")).count(),
        cases
    );
}

#[cfg(feature = "cuda")]
#[test]
fn cuda_backend_meshes_like_the_cpu_with_the_same_counts() {
    use oramg::pipeline::{run_sphere_on, Backend};
    for (b, c) in [(16, 1024), (64, 2048)] {
        let rig = oramg_core::rig::Rig::thesis_default(b, c)
            .and_then(oramg_core::rig::Rig::into_valid)
            .unwrap();
        let cpu = run_sphere_on(&rig, 1000.0, Backend::Cpu).unwrap();
        let gpu = run_sphere_on(&rig, 1000.0, Backend::Cuda).unwrap();
        assert_eq!(gpu.backend, "cuda");
        assert_eq!(cpu.counts, gpu.counts, "{b}x{c}");
        assert_eq!(cpu.executor.vertices(), gpu.executor.vertices());
        assert_eq!(cpu.executor.triangles_out(), gpu.executor.triangles_out());
        assert_eq!(
            cpu.executor.vertex_of_point(),
            gpu.executor.vertex_of_point()
        );
        assert!(gpu.stats.closed);
    }
}

#[cfg(feature = "cuda")]
#[test]
fn gpu_errors_are_typed_and_frames_stay_independent() {
    for memory in [oramg_cuda::GpuMemory::Device, oramg_cuda::GpuMemory::Mapped] {
        errors_are_typed_in(memory);
    }
}

#[cfg(feature = "cuda")]
fn errors_are_typed_in(memory: oramg_cuda::GpuMemory) {
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaError, CudaExecutor};
    let rig = oramg_core::rig::Rig::thesis_default(16, 1024)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let mut gpu = CudaExecutor::with_memory(&view, memory).unwrap();
    assert_eq!(gpu.memory(), memory);
    let mut ranges = vec![0; (16 * 1024 * 6) as usize];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
    let ppd = gpu.points_per_donut() as usize;
    assert!(matches!(
        gpu.execute(&ranges[1..]),
        Err(CudaError::FrameLength { .. })
    ));
    // Donuts out of order, a short donut, an unfinished frame.
    gpu.begin_frame().unwrap();
    assert!(matches!(
        gpu.submit_donut(1, &ranges[..ppd]),
        Err(CudaError::DonutOrder {
            expected: 0,
            got: 1
        })
    ));
    assert!(matches!(
        gpu.submit_donut(0, &ranges[..ppd - 1]),
        Err(CudaError::FrameLength { .. })
    ));
    gpu.submit_donut(0, &ranges[..ppd]).unwrap();
    assert!(matches!(
        gpu.finish_frame(),
        Err(CudaError::FrameIncomplete {
            submitted: 1,
            donuts: 6
        })
    ));
    // A range over 20 bits: the same point and value as the CPU reports.
    let mut wide = ranges.clone();
    wide[12345] = 1 << 21;
    let mut cpu = Executor::new(plan.header());
    let cpu_err = cpu.execute(&view, &wide).unwrap_err().to_string();
    match gpu.execute(&wide) {
        Err(CudaError::RangeTooLarge { point, value }) => {
            assert_eq!((point, value), (12345, 1 << 21));
            assert!(cpu_err.contains("12345"), "{cpu_err}");
        }
        other => panic!("{other:?}"),
    }
    // After the abandoned and failed frames, a frame with dropouts counts
    // only its own events, whole or streamed.
    let mut holes = ranges.clone();
    for r in holes.iter_mut().step_by(7) {
        *r = 0;
    }
    let c = cpu.execute(&view, &holes).unwrap();
    for streamed in [false, true] {
        let g = if streamed {
            oramg::gpu::stream_frame(&mut gpu, &holes)
                .unwrap()
                .to_owned_frame()
        } else {
            gpu.execute(&holes).unwrap()
        };
        assert_eq!(g.points_missing, c.points_missing, "streamed {streamed}");
        assert_eq!(g.vertices, cpu.vertices());
        assert_eq!(g.triangles, cpu.triangles_out());
        assert_eq!(g.triangles_coarse, c.triangles_coarse);
    }
    assert!(gpu.device_bytes() > 0);
}

#[cfg(feature = "cuda")]
#[test]
fn mapped_memory_meshes_like_device_memory_and_the_cpu() {
    use oramg::pipeline::{run_sphere_on, Backend, Engine};
    use oramg_cpu_ref::OwnedPlan;
    use oramg_cuda::{CudaExecutor, GpuMemory};
    let rig = oramg_core::rig::Rig::thesis_default(32, 2048)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let cpu = run_sphere_on(&rig, 1000.0, Backend::Cpu).unwrap();
    for gpu_memory in [GpuMemory::Device, GpuMemory::Mapped, GpuMemory::Auto] {
        let engine = Engine {
            backend: Backend::Cuda,
            gpu_memory,
        };
        let gpu = run_sphere_on(&rig, 1000.0, engine).unwrap();
        assert_eq!(cpu.counts, gpu.counts, "{gpu_memory:?}");
        assert_eq!(cpu.executor.vertices(), gpu.executor.vertices());
        assert_eq!(cpu.executor.triangles_out(), gpu.executor.triangles_out());
    }
    // Ranges written straight into the executor's host buffer (where a
    // packet assembler writes them) mesh like a copied-in frame, and the
    // buffer is the whole frame.
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let mut ranges = vec![0; plan.header().shape().points() as usize];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
    for memory in [GpuMemory::Device, GpuMemory::Mapped] {
        let mut gpu = CudaExecutor::with_memory(&view, memory).unwrap();
        let copied = gpu.execute(&ranges).unwrap();
        let staged = gpu.staged_ranges_mut().unwrap();
        assert_eq!(staged.len(), ranges.len());
        staged.copy_from_slice(&ranges);
        let f = gpu.execute_staged().unwrap().to_owned_frame();
        assert_eq!(f.vertices, copied.vertices, "{memory:?}");
        assert_eq!(f.triangles, copied.triangles, "{memory:?}");
        assert_eq!(copied.vertices, cpu.executor.vertices());
        // Auto on this GPU: mapped exactly when it is integrated.
        let auto = CudaExecutor::new(&view).unwrap();
        let want = if auto.integrated() {
            GpuMemory::Mapped
        } else {
            GpuMemory::Device
        };
        assert_eq!(auto.memory(), want);
    }
}

#[cfg(feature = "cuda")]
#[test]
fn one_launch_and_two_launches_mesh_alike_as_frames_grow_and_shrink() {
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaExecutor, GpuMemory};
    let rig = oramg_core::rig::Rig::thesis_default(16, 1024)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let mut full = vec![0; plan.header().shape().points() as usize];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 1000.0, &mut full).unwrap();
    // A frame with most ranges missing, then the full one, then a small one
    // again: the mesh a frame downloads with its counts (the last frame's
    // size) is too small, then too large.
    let sparse: Vec<u32> = full
        .iter()
        .enumerate()
        .map(|(i, &r)| if i % 7 < 5 { 0 } else { r })
        .collect();
    let frames = [&sparse, &full, &full, &sparse, &full];
    let mut cpu = Executor::new(plan.header());
    for memory in [GpuMemory::Device, GpuMemory::Mapped] {
        let mut gpu = CudaExecutor::with_memory(&view, memory).unwrap();
        assert!(gpu.frame_blocks() > 0, "this GPU holds the frame grid");
        for one in [true, false] {
            assert_eq!(gpu.set_one_launch(one), one);
            for (i, ranges) in frames.iter().enumerate() {
                let c = cpu.execute(&view, ranges).unwrap();
                let g = gpu.execute(ranges).unwrap();
                let how = format!("{memory:?}, one launch {one}, frame {i}");
                assert_eq!(g.vertices, cpu.vertices(), "{how}");
                assert_eq!(g.triangles, cpu.triangles_out(), "{how}");
                assert_eq!(g.frame_counts(plan.header()), c, "{how}");
                assert_eq!(
                    gpu.vertex_of_point().unwrap(),
                    cpu.vertex_of_point(),
                    "{how}"
                );
                assert_eq!(g.times.one_launch, one, "{how}");
                // The full frame after the sparse one needs a second trip;
                // a repeated or smaller frame does not.
                let grew =
                    i > 0 && std::ptr::eq(frames[i - 1], &sparse) && std::ptr::eq(*ranges, &full);
                if memory == GpuMemory::Device && i > 0 {
                    assert_eq!(g.times.one_round_trip, !grew, "{how}");
                }
            }
        }
    }
}

#[cfg(feature = "cuda")]
#[test]
fn a_stalled_look_back_is_a_typed_error_and_the_executor_recovers() {
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaError, CudaExecutor, GpuMemory};
    let rig = oramg_core::rig::Rig::thesis_default(16, 1024)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let mut ranges = vec![0; plan.header().shape().points() as usize];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
    let mut cpu = Executor::new(plan.header());
    cpu.execute(&view, &ranges).unwrap();
    for memory in [GpuMemory::Device, GpuMemory::Mapped] {
        let mut gpu = CudaExecutor::with_memory(&view, memory).unwrap();
        let t = std::time::Instant::now();
        match gpu.fault_test_frame_without_donut_zero(&ranges) {
            Err(CudaError::Stalled { tiles }) => assert!(tiles > 0),
            other => panic!("{memory:?}: {:?}", other.map(|f| f.vertices.len())),
        }
        // The look-back gives up after its poll limit: seconds, not a hang.
        assert!(t.elapsed().as_secs() < 60, "{:?}", t.elapsed());
        // The next frames, whole and streamed, are right again.
        let g = gpu.execute(&ranges).unwrap();
        assert_eq!(g.vertices, cpu.vertices(), "{memory:?}");
        assert_eq!(g.triangles, cpu.triangles_out(), "{memory:?}");
        let s = oramg::gpu::stream_frame(&mut gpu, &ranges).unwrap();
        assert_eq!(s.triangles, cpu.triangles_out(), "{memory:?}");
    }
}

#[cfg(feature = "cuda")]
#[test]
fn device_memory_exhaustion_is_a_typed_error_without_leaks() {
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaError, CudaExecutor, DeviceMemoryHog};
    // A large rig: 128 beams × 4096 columns × 16 donuts (8.4 M points).
    let rig = oramg_core::rig::Rig::thesis(128, 4096, 16, 22.5)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    // What an executor of this plan takes from the device: its buffers and
    // its context (module, stacks).
    let probe = DeviceMemoryHog::leaving(usize::MAX).unwrap();
    let free_idle = probe.free_bytes().unwrap();
    let executor = CudaExecutor::new(&view).unwrap();
    let buffers = executor.device_bytes();
    let taken = free_idle - probe.free_bytes().unwrap();
    drop(executor);
    drop(probe);
    assert!(taken >= buffers, "{taken} < {buffers}");
    // Leave less free memory than that, by several margins: each attempt
    // fails with a typed error, at some step of the build, and gives back
    // everything it had allocated.
    let mut mid_build = 0;
    for leave in [
        taken - buffers / 2,
        taken - buffers / 4,
        taken - buffers / 8,
    ] {
        let hog = DeviceMemoryHog::leaving(leave).unwrap();
        let free_hogged = hog.free_bytes().unwrap();
        match CudaExecutor::new(&view) {
            Err(CudaError::Driver { step, error }) => {
                let text = format!("{step}: {error:?}");
                assert!(text.contains("OutOfMemory"), "{text}");
                if step.starts_with("allocating") || step.starts_with("uploading") {
                    mid_build += 1;
                }
            }
            Err(other) => panic!("not a driver error: {other}"),
            Ok(g) => panic!("built with {} bytes free", g.device_bytes()),
        }
        let free_after = hog.free_bytes().unwrap();
        assert!(
            free_after + (2 << 20) >= free_hogged,
            "leaked {} bytes",
            free_hogged - free_after
        );
        drop(hog);
    }
    assert!(
        mid_build > 0,
        "no attempt failed after its first allocation"
    );
    // With the memory back, the same plan builds and meshes correctly.
    let mut ranges = vec![0; plan.header().shape().points() as usize];
    oramg_core::sphere::synthetic_sphere_ranges(&rig, 5000.0, &mut ranges).unwrap();
    let mut cpu = Executor::new(plan.header());
    cpu.execute(&view, &ranges).unwrap();
    let mut gpu = CudaExecutor::new(&view).unwrap();
    let g = gpu.execute(&ranges).unwrap();
    assert_eq!(g.triangles, cpu.triangles_out());
}

#[cfg(not(feature = "cuda"))]
#[test]
fn without_cuda_the_backends_say_so() {
    let dir = crate::common::scratch("backend");
    let ply = dir.join("s.ply");
    let ply = ply.to_str().unwrap();
    let (code, _, err) = crate::common::oramg(&["sphere", "--backend", "cuda", "-o", ply]);
    assert_eq!(code, 1);
    assert!(err.contains("built without the CUDA backend"), "{err}");
    let (code, out, err) =
        crate::common::oramg(&["sphere", "--backend", "auto", "--json", "-o", ply]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("running on the CPU"), "{err}");
    assert!(out.contains("\"backend\":\"cpu\""), "{out}");
    let (code, _, err) = crate::common::oramg(&["sphere", "--backend", "tpu"]);
    assert_eq!(code, 2);
    assert!(err.contains("[possible values: cpu, cuda, auto]"), "{err}");
}

#[cfg(not(feature = "cuda"))]
#[test]
fn without_cuda_verify_and_bench_say_so() {
    for cmd in ["verify", "bench"] {
        let (code, _, err) = crate::common::oramg(&[cmd, "--backend", "cuda"]);
        assert_eq!(code, 1, "{cmd}");
        assert!(
            err.contains("built without the CUDA backend"),
            "{cmd}: {err}"
        );
    }
    assert!(!oramg_cuda::built_with_cuda());
}
