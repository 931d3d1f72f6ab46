//! With the `cuda` feature: compiles `kernels/oramg.cu` to PTX with nvcc
//! (`--fmad=false`, no fast math) and leaves it in OUT_DIR for embedding.
//! The virtual architecture comes from `ORAMG_CUDA_ARCH` (e.g. `compute_53`
//! for the Jetson Nano with its CUDA 10.2, `compute_75` for an RTX 2070);
//! by default `compute_53` where the toolkit still supports it (CUDA ≤ 12)
//! and `compute_75` otherwise. It is never probed from `nvidia-smi`.
//!
//! The PTX then declares the oldest ISA its instructions need,
//! [`PTX_ISA`] (`shfl.sync` needs 6.0), instead of the toolkit's own (7.8
//! for nvcc 11.8): a driver JIT-compiles PTX only up to the ISA of its CUDA
//! version, and JetPack 4.6's CUDA 10.2 stops at 6.5. Where `ptxas` sits
//! next to nvcc (or `PTXAS` names it), the build checks that it accepts the
//! PTX as declared (it rejects instructions newer than the declared ISA);
//! the build also fails on any fused multiply-add in the PTX.
use std::path::PathBuf;
use std::process::Command;

/// The PTX ISA the embedded kernels declare: the oldest their instructions
/// need (`shfl.sync`, `bar.red.popc`: 6.0), at most the 6.5 a CUDA 10.2
/// driver loads. `ORAMG_PTX_ISA` overrides it.
const PTX_ISA: &str = "6.0";

/// Replaces the `.version` directive of `ptx` by `isa` (never raising it).
fn declare_isa(ptx: &str, isa: &str) -> String {
    let parse = |v: &str| -> (u32, u32) {
        let (major, minor) = v.trim().split_once('.').unwrap_or((v, "0"));
        (major.parse().unwrap_or(0), minor.parse().unwrap_or(0))
    };
    let mut seen = false;
    let lines: Vec<String> = ptx
        .lines()
        .map(|line| match line.trim().strip_prefix(".version ") {
            Some(declared) if !seen => {
                seen = true;
                if parse(isa) < parse(declared) {
                    format!(".version {isa}")
                } else {
                    line.to_owned()
                }
            }
            _ => line.to_owned(),
        })
        .collect();
    assert!(seen, "the PTX from nvcc has no .version directive");
    lines.join("\n") + "\n"
}

fn main() {
    println!("cargo:rerun-if-changed=kernels/oramg.cu");
    println!("cargo:rerun-if-changed=kernels/oramg_kernels.h");
    println!("cargo:rerun-if-env-changed=ORAMG_CUDA_ARCH");
    println!("cargo:rerun-if-env-changed=NVCC");
    println!("cargo:rerun-if-env-changed=PTXAS");
    println!("cargo:rerun-if-env-changed=ORAMG_PTX_ISA");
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
    let isa = std::env::var("ORAMG_PTX_ISA").unwrap_or_else(|_| PTX_ISA.into());
    let ptx = std::fs::read_to_string(&out).expect("nvcc wrote the PTX");
    assert!(
        !ptx.contains("fma."),
        "the kernels contain fused multiply-adds (the CPU reference has none)"
    );
    let ptx = declare_isa(&ptx, &isa);
    std::fs::write(&out, &ptx).expect("OUT_DIR is writable");
    // ptxas next to nvcc, unless PTXAS names one.
    let ptxas = std::env::var_os("PTXAS").map(PathBuf::from).or_else(|| {
        let dir = if nvcc.contains('/') {
            PathBuf::from(&nvcc).parent().map(PathBuf::from)
        } else {
            std::env::var_os("PATH")
                .and_then(|paths| std::env::split_paths(&paths).find(|d| d.join(&nvcc).is_file()))
        }?;
        Some(dir.join("ptxas")).filter(|p| p.is_file())
    });
    if let Some(ptxas) = ptxas {
        let sm = arch.replace("compute_", "sm_");
        let cubin = out.with_extension(format!("{sm}.cubin"));
        let status = Command::new(&ptxas)
            .arg(format!("-arch={sm}"))
            .arg(&out)
            .arg("-o")
            .arg(&cubin)
            .status()
            .expect("ptxas runs");
        assert!(
            status.success(),
            "ptxas rejects the PTX declared as ISA {isa} for {sm}: an instruction needs a newer ISA (raise ORAMG_PTX_ISA)"
        );
    }
    println!("cargo:rustc-env=ORAMG_CUDA_PTX_ARCH={arch}");
    println!("cargo:rustc-env=ORAMG_CUDA_PTX_ISA={isa}");
}
