//! GPU tests (feature `cuda`, run on a machine with an NVIDIA GPU): the CUDA
//! backend's vertex and triangle buffers are byte-identical to the CPU
//! reference on every verification case. Without the feature this file
//! checks that the tool says plainly that CUDA is not built in.

mod common;

#[cfg(feature = "cuda")]
#[test]
fn gpu_output_is_byte_identical_to_the_cpu_reference() {
    let data = common::ouster_data_dir();
    let verdicts = oramg::gpu::verify_all(Some(&data), 8);
    assert!(verdicts.len() >= 9 + 8 + 2 + 3);
    let failed: Vec<_> = verdicts.iter().filter(|v| !v.pass).collect();
    assert!(failed.is_empty(), "{failed:#?}");
}

#[cfg(feature = "cuda")]
#[test]
fn cuda_backend_meshes_like_the_cpu_with_the_same_counts() {
    use oramg::pipeline::{run_sphere_on, Backend};
    for (b, c) in [(16, 1024), (64, 2048)] {
        let rig = oramg_core::rig::Rig::thesis_default(b, c).unwrap();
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
    assert!(err.contains("cpu, cuda or auto"), "{err}");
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
