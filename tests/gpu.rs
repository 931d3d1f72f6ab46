//! GPU tests (feature `cuda`, run on a machine with an NVIDIA GPU): the CUDA
//! backend's vertex and triangle buffers are byte-identical to the CPU
//! reference on every verification case. Without the feature this file
//! checks that the tool says plainly that CUDA is not built in.

mod common;

#[cfg(feature = "cuda")]
#[test]
fn gpu_output_is_byte_identical_to_the_cpu_reference() {
    let data = common::ouster_data_dir();
    let (code, out, err) = common::oramg(&[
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
    use oramg_cpu_ref::{Executor, OwnedPlan};
    use oramg_cuda::{CudaError, CudaExecutor};
    let rig = oramg_core::rig::Rig::thesis_default(16, 1024)
        .and_then(oramg_core::rig::Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let view = plan.view();
    let mut gpu = CudaExecutor::new(&view).unwrap();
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

#[cfg(not(feature = "cuda"))]
#[test]
fn without_cuda_the_backends_say_so() {
    let dir = common::scratch("backend");
    let ply = dir.join("s.ply");
    let ply = ply.to_str().unwrap();
    let (code, _, err) = common::oramg(&["sphere", "--backend", "cuda", "-o", ply]);
    assert_eq!(code, 1);
    assert!(err.contains("built without the CUDA backend"), "{err}");
    let (code, out, err) = common::oramg(&["sphere", "--backend", "auto", "--json", "-o", ply]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("running on the CPU"), "{err}");
    assert!(out.contains("\"backend\":\"cpu\""), "{out}");
    let (code, _, err) = common::oramg(&["sphere", "--backend", "tpu"]);
    assert_eq!(code, 2);
    assert!(err.contains("[possible values: cpu, cuda, auto]"), "{err}");
}

#[cfg(not(feature = "cuda"))]
#[test]
fn without_cuda_verify_and_bench_say_so() {
    for cmd in ["verify", "bench"] {
        let (code, _, err) = common::oramg(&[cmd, "--backend", "cuda"]);
        assert_eq!(code, 1, "{cmd}");
        assert!(
            err.contains("built without the CUDA backend"),
            "{cmd}: {err}"
        );
    }
    assert!(!oramg_cuda::built_with_cuda());
}
