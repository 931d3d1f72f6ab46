//! With the `cuda` feature: compiles `kernels/oramg.cu` to PTX with nvcc
//! (`--fmad=false`, no fast math) and leaves it in OUT_DIR for embedding.
//! The virtual architecture comes from `ORAMG_CUDA_ARCH` (e.g. `compute_53`
//! for the Jetson Nano with its CUDA 10.2, `compute_75` for an RTX 2070);
//! by default `compute_53` where the toolkit still supports it (CUDA ≤ 12)
//! and `compute_75` otherwise. It is never probed from `nvidia-smi`.
use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=kernels/oramg.cu");
    println!("cargo:rerun-if-changed=kernels/oramg_kernels.h");
    println!("cargo:rerun-if-env-changed=ORAMG_CUDA_ARCH");
    println!("cargo:rerun-if-env-changed=NVCC");
    if std::env::var_os("CARGO_FEATURE_CUDA").is_none() {
        return;
    }
    let nvcc = std::env::var("NVCC").unwrap_or_else(|_| "nvcc".into());
    let version = Command::new(&nvcc)
        .arg("--version")
        .output()
        .unwrap_or_else(|e| panic!("the cuda feature needs nvcc ({nvcc}): {e}"));
    let text = String::from_utf8_lossy(&version.stdout);
    let major: u32 = text
        .split("release ")
        .nth(1)
        .and_then(|s| s.split('.').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(12);
    let arch = std::env::var("ORAMG_CUDA_ARCH").unwrap_or_else(|_| {
        if major <= 12 {
            "compute_53"
        } else {
            "compute_75"
        }
        .into()
    });
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("oramg.ptx");
    let status = Command::new(&nvcc)
        .args(["--ptx", "-O3", "--fmad=false", "-Ikernels"])
        .arg(format!("-arch={arch}"))
        .arg("kernels/oramg.cu")
        .arg("-o")
        .arg(&out)
        .status()
        .expect("nvcc runs");
    assert!(
        status.success(),
        "nvcc failed to compile kernels/oramg.cu for {arch}"
    );
    println!("cargo:rustc-env=ORAMG_CUDA_PTX_ARCH={arch}");
}
