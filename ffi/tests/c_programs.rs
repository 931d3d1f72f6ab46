//! Builds the C firmware example and a C++ file against `liboramg.a` with
//! the C compiler the `cc` crate finds, runs them and checks their output.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Builds `liboramg.a` (Cargo does not build a staticlib-only library for
/// integration tests) into this test's target directory and returns it.
fn static_lib() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            let exe = std::env::current_exe().unwrap();
            // target/<profile>/deps/<test> → target
            let target = exe.parent().unwrap().parent().unwrap().parent().unwrap();
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let status = Command::new(cargo)
                .args([
                    "build",
                    "--quiet",
                    "-p",
                    "oramg-ffi",
                    "--lib",
                    "--target-dir",
                ])
                .arg(target)
                .status()
                .expect("cargo runs");
            assert!(status.success(), "building liboramg.a failed");
            let lib = target.join("debug/liboramg.a");
            assert!(lib.exists(), "{} missing", lib.display());
            lib
        })
        .clone()
}

fn compile(source: &str, cpp: bool) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!(
        "oramg-ffi-{}-{}",
        std::process::id(),
        Path::new(source).file_stem().unwrap().to_string_lossy()
    ));
    let compiler = cc::Build::new()
        .cpp(cpp)
        .cargo_metadata(false)
        .target(env!("ORAMG_FFI_TARGET"))
        .host(env!("ORAMG_FFI_HOST"))
        .opt_level(1)
        .get_compiler();
    let mut cmd = compiler.to_command();
    cmd.arg(if cpp { "-std=c++11" } else { "-std=c11" })
        .args(["-Wall", "-Wextra", "-Werror"])
        .arg("-I")
        .arg(dir.join("include"))
        .arg(dir.join(source))
        .arg(static_lib())
        .args([
            "-lgcc_s",
            "-lutil",
            "-lrt",
            "-lpthread",
            "-lm",
            "-ldl",
            "-lc",
        ])
        .arg("-o")
        .arg(&out);
    let status = cmd.status().expect("the C compiler runs");
    assert!(status.success(), "compiling {source} failed: {cmd:?}");
    out
}

#[test]
fn c_firmware_meshes_a_closed_sphere_and_exercises_every_error() {
    let exe = compile("examples/firmware.c", false);
    let out = Command::new(&exe).arg("3").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "firmware failed:\n{text}");
    assert!(text.contains("firmware: all checks passed"), "{text}");
    assert!(!text.contains("FAILED"), "{text}");
    // Three frames meshed; the full synthetic sphere closes every time
    // (the program checks triangles == 2 * vertices - 4 itself).
    assert_eq!(
        text.lines().filter(|l| l.starts_with("frame ")).count(),
        3,
        "{text}"
    );
    assert!(
        text.contains("59123 vertices, 108214 coarse + 10028 seam = 118242 triangles"),
        "{text}"
    );
    // This build has no CUDA backend: the GPU calls say so.
    for code in [1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010] {
        assert!(
            text.contains(&format!("ok {code} ")),
            "error {code} not exercised:\n{text}"
        );
    }
    let _ = std::fs::remove_file(exe);
}

#[test]
fn cpp_includes_the_header_twice_and_calls_it() {
    let exe = compile("examples/include_twice.cpp", true);
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.starts_with("c++: liboramg 256, plan "), "{text}");
    assert!(text.trim_end().ends_with("status ok"), "{text}");
    let _ = std::fs::remove_file(exe);
}
