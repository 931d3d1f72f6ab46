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
