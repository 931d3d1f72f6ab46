//! Builds the C firmware example, the C contract test (`tests/c/contract.c`)
//! and a C++ file against `liboramg.a` with the C compiler the `cc` crate
//! finds, runs them and checks their output; the contract test's RNG19 mesh
//! is compared with the Rust path's (core's assembler, the CPU reference).

use std::path::{Path, PathBuf};
use std::process::Command;

use oramg_core::packet::{AssemblerBuffers, DonutAssembler, PacketFormat, Profile, Push};
use oramg_core::rig::Rig;
use oramg_cpu_ref::{Executor, OwnedPlan};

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
    // The hashes CI compares with the aarch64 build under qemu: one plan
    // hash, and the same mesh hash for the three identical frames.
    let hashes = |prefix: &str| -> Vec<String> {
        text.lines()
            .filter_map(|l| l.split_once(prefix).map(|(_, h)| h[..16].to_owned()))
            .collect()
    };
    assert_eq!(hashes("plan fnv1a64 ").len(), 1, "{text}");
    let mesh = hashes("mesh fnv1a64 ");
    assert_eq!(mesh.len(), 3, "{text}");
    assert!(mesh.iter().all(|h| *h == mesh[0]), "{text}");
    // This build has no CUDA backend: the GPU calls say so.
    for code in [
        1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010, 1012,
    ] {
        assert!(
            text.contains(&format!("ok {code} ")),
            "error {code} not exercised:\n{text}"
        );
    }
    // The same sensor sending RNG19_RFL8_SIG16_NIR16 packets (the rig's
    // packet_profile) gives the same mesh and exercises the same errors.
    let out = Command::new(&exe).args(["1", "rng19"]).output().unwrap();
    let rng19 = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "firmware rng19 failed:\n{rng19}");
    assert!(rng19.contains("firmware: all checks passed"), "{rng19}");
    assert!(
        rng19.contains("59123 vertices, 108214 coarse + 10028 seam = 118242 triangles"),
        "{rng19}"
    );
    assert!(
        rng19.contains("RNG19_RFL8_SIG16_NIR16 packets of 16 pixels per column have 3328"),
        "{rng19}"
    );
    let _ = std::fs::remove_file(exe);
}

/// A program written for another ABI (it defines `ORAMG_ABI_VERSION 1u`
/// before the header, as the header invites) does not compile (issue 35:
/// it got a redefinition warning only); one that names this header's ABI
/// does.
#[test]
fn a_program_of_another_abi_does_not_compile() {
    let dir = std::env::temp_dir().join(format!("oramg-ffi-abi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = Path::new(env!("CARGO_MANIFEST_DIR")).join("include");
    let version = std::fs::read_to_string(header.join("oramg.h"))
        .unwrap()
        .lines()
        .find_map(|l| {
            l.strip_prefix("#define ORAMG_ABI_VERSION ")
                .map(str::to_string)
        })
        .unwrap();
    for (abi, compiles) in [("1u", false), (version.as_str(), true)] {
        let source = dir.join("abi.c");
        std::fs::write(
            &source,
            format!(
                "#define ORAMG_ABI_VERSION {abi}\n#include \"oramg.h\"\nint main(void) {{ return oramg_abi_version() == ORAMG_ABI_VERSION ? 0 : 1; }}\n"
            ),
        )
        .unwrap();
        let compiler = cc::Build::new()
            .cargo_metadata(false)
            .target(env!("ORAMG_FFI_TARGET"))
            .host(env!("ORAMG_FFI_HOST"))
            .opt_level(0)
            .get_compiler();
        let out = compiler
            .to_command()
            .args(["-std=c11", "-Wall", "-Werror", "-fsyntax-only", "-I"])
            .arg(&header)
            .arg(&source)
            .output()
            .expect("the C compiler runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.success(), compiles, "ABI {abi}: {err}");
        if !compiles {
            assert!(err.contains("another ORAMG_ABI_VERSION"), "{err}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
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

/// The scene of `tests/c/contract.c`: the range of beam `b` in column `c`
/// of donut `d` (the C program computes the same).
fn scene_range(d: u32, c: u32, b: u32) -> u32 {
    let k = d * 131 + c * 17 + b * 29;
    if k % 97 == 0 {
        0
    } else {
        2000 + k % 700
    }
}

/// Column `c` of donut `d` is sent invalid (as in the C program).
fn scene_invalid(d: u32, c: u32) -> bool {
    c % 64 == 5 + d
}

/// An RNG19_RFL8_SIG16_NIR16 packet of 16 pixels per column, laid out from
/// the format description in core's `packet` module.
fn rng19_packet(d: u32, frame: u16, first: u16) -> Vec<u8> {
    let profile = Profile::Rng19Rfl8Sig16Nir16;
    let mut p = vec![0u8; profile.layout().packet_bytes(16, 16)];
    p[2..4].copy_from_slice(&frame.to_le_bytes());
    for i in 0..16u16 {
        let at = 32 + usize::from(i) * profile.layout().column_bytes(16);
        let m = first + i;
        p[at + 8..at + 10].copy_from_slice(&m.to_le_bytes());
        let status = u16::from(!scene_invalid(d, u32::from(m)));
        p[at + 10..at + 12].copy_from_slice(&status.to_le_bytes());
        for b in 0..16 {
            let px = at + 12 + 12 * b;
            let r = scene_range(d, u32::from(m), b as u32) | 0xFFF8_0000;
            p[px..px + 4].copy_from_slice(&r.to_le_bytes());
        }
    }
    p
}

fn words(bytes: &[u8]) -> impl Iterator<Item = u32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
}

/// The vertices and triangles of a mesh file `contract.c` wrote (after its
/// 14 count words) are the Rust executor's, byte for byte.
fn assert_same_mesh(c: &[u8], vertices: u32, executor: &Executor, what: &str) {
    let (vertex_bytes, triangle_bytes) = c[14 * 4..].split_at(12 * vertices as usize);
    let rust_vertices: Vec<u8> = executor
        .vertices()
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    assert!(vertex_bytes == rust_vertices, "{what}: vertices differ");
    let rust_triangles: Vec<u32> = executor.triangles_out().iter().flatten().copied().collect();
    assert_eq!(
        words(triangle_bytes).collect::<Vec<_>>(),
        rust_triangles,
        "{what}: triangles differ"
    );
}

#[test]
fn c_contract_holds_and_rng19_packets_from_c_mesh_as_the_rust_path() {
    let exe = compile("tests/c/contract.c", false);
    let mesh_file = exe.with_extension("mesh");
    let out = Command::new(&exe).arg(&mesh_file).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "contract failed:\n{text}");
    assert!(text.contains("contract: all checks passed"), "{text}");
    assert!(!text.contains("FAILED"), "{text}");
    assert!(
        text.contains("ok RNG19 packets give the legacy packets' mesh, byte for byte"),
        "{text}"
    );

    // The Rust path over the same packets: core's assembler with the RNG19
    // profile, then the CPU reference executor.
    let (beams, columns, donuts) = (16u32, 256u32, 6u32);
    let rig = Rig::thesis(beams, columns, donuts, 33.537)
        .and_then(Rig::into_valid)
        .unwrap();
    let format = PacketFormat::packed(Profile::Rng19Rfl8Sig16Nir16, 16).unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let ppd = (beams * columns) as usize;
    let mut ranges = vec![0u32; ppd * donuts as usize];
    let (mut placed, mut packets) = (0u32, 0u32);
    for d in 0..donuts {
        let mut reflectivity = vec![0u16; ppd];
        let mut received = vec![0u32; columns as usize / 32];
        let buffers = AssemblerBuffers {
            ranges: &mut ranges[d as usize * ppd..(d as usize + 1) * ppd],
            reflectivity: &mut reflectivity,
            received: &mut received,
        };
        let mut a = DonutAssembler::new(buffers, columns, &format).unwrap();
        for first in (0..columns as u16).step_by(16) {
            assert_eq!(a.push(&rng19_packet(d, 7, first)), Push::Taken);
        }
        placed += a.stats().columns_placed;
        packets += a.stats().packets;
    }
    let mut executor = Executor::new(plan.header());
    let counts = executor.execute(&plan.view(), &ranges).unwrap();

    let c = std::fs::read(&mesh_file).unwrap();
    let c_counts: Vec<u32> = words(&c[..14 * 4]).collect();
    let [points_total, points_removed, points_missing, points_out_of_range, vertices, triangles_coarse, triangles_seam, dropped_missing, dropped_discontinuity, packets_rejected, columns_placed, columns_dropped, packets_taken, packets_other_frame] =
        c_counts[..]
    else {
        panic!("oramg_counts has 14 fields")
    };
    assert_eq!(
        [
            points_total,
            points_removed,
            points_missing,
            points_out_of_range,
            vertices,
            triangles_coarse,
            triangles_seam,
            dropped_missing,
            dropped_discontinuity,
        ],
        [
            counts.points_total,
            counts.points_removed,
            counts.points_missing,
            counts.points_out_of_range,
            counts.vertices,
            counts.triangles_coarse,
            counts.triangles_seam,
            counts.triangles_dropped_missing_vertex,
            counts.triangles_dropped_discontinuity,
        ]
    );
    assert!(counts.vertices > 1000 && counts.points_missing > 0);
    assert_eq!(
        (packets_taken, packets_rejected, packets_other_frame),
        (packets, 0, 0)
    );
    assert_eq!(columns_placed, placed);
    assert_eq!(columns_dropped, 16 * packets - placed);
    assert_eq!(columns_dropped, donuts * (columns / 64));
    assert_same_mesh(&c, vertices, &executor, "plain");

    // oramg_plan_begin_mounted with a lever arm: the core's plan of the
    // same rig with that lever arm meshes the same ranges to the same bytes.
    let mut mounted_rig = Rig::thesis(beams, columns, donuts, 33.537).unwrap();
    mounted_rig.lever_arm_mm = [50.0, -20.0, 10.0];
    let mounted_plan = OwnedPlan::build(&mounted_rig.into_valid().unwrap()).unwrap();
    let mut mounted = Executor::new(mounted_plan.header());
    let counts = mounted.execute(&mounted_plan.view(), &ranges).unwrap();
    let mounted_file = format!("{}.mounted", mesh_file.display());
    let c = std::fs::read(&mounted_file).unwrap();
    let c_counts: Vec<u32> = words(&c[..14 * 4]).collect();
    assert_eq!(c_counts[4], counts.vertices);
    assert_same_mesh(&c, counts.vertices, &mounted, "mounted");
    let _ = std::fs::remove_file(mounted_file);
    let _ = std::fs::remove_file(mesh_file);
    let _ = std::fs::remove_file(exe);
}

/// Issue 16's C-boundary defects: a frame of a plan whose memory was begun
/// again (for a bigger rig) is refused, the size queries stay truthful
/// after every failing call, next-frame packets are counted. CI also runs
/// this program under AddressSanitizer and UBSan.
#[test]
fn c_misuse_is_refused_and_counted() {
    let exe = compile("tests/c/misuse.c", false);
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "misuse failed:\n{text}");
    assert!(text.contains("misuse: all checks passed"), "{text}");
    assert!(!text.contains("FAILED"), "{text}");
    assert!(
        text.contains("ok 1008 mesh on a stale frame"),
        "the stale frame must be refused: {text}"
    );
    let _ = std::fs::remove_file(exe);
}

/// One plan, two threads with a frame each, the same mesh every time (CI
/// also runs it under ThreadSanitizer).
#[test]
fn c_two_threads_share_one_plan() {
    let exe = compile("tests/c/threads.c", false);
    let out = Command::new(&exe).arg("5").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "threads failed:\n{text}");
    assert!(text.contains("threads: all checks passed"), "{text}");
    // A third thread begins the plan's memory again while the two mesh (a
    // caller's mistake): the begins are refused while a frame is meshed
    // (ORAMG_E_STATE), frames of a plan begun again are refused, no
    // ORAMG_OK mesh differs from the reference, nothing is printed from
    // inside the boundary.
    let out = Command::new(&exe).args(["40", "rebegin"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "threads rebegin failed:\n{text}");
    assert!(text.contains("threads: all checks passed"), "{text}");
    assert!(text.contains("re-begins: "), "{text}");
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_file(exe);
}

/// A program that has not declared its ABI (as every program of an
/// earlier ABI) is refused at its first call with `ORAMG_E_ABI` and
/// nothing is written past its struct; one that declared another ABI
/// refuses every later call (issue 35).
#[test]
fn c_an_undeclared_or_other_abi_is_refused_by_the_library() {
    let exe = compile("tests/c/abi.c", false);
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "abi failed:\n{text}");
    assert!(text.contains("abi: all checks passed"), "{text}");
    assert!(!text.contains("FAILED"), "{text}");
    let _ = std::fs::remove_file(exe);
}

/// 64 plans in use on 64 threads take no allocation inside any call
/// (counted by a replaced malloc), every mesh equal; a begin 16 bytes into
/// a plan a mesh call is using is refused (issue 35).
#[test]
fn c_64_plans_on_64_threads_allocate_nothing_and_overlaps_are_refused() {
    let exe = compile("tests/c/plans64.c", false);
    let out = Command::new(&exe).arg("20").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "plans64 failed:\n{text}");
    assert!(text.contains("plans64: all checks passed"), "{text}");
    assert!(
        text.contains("64 threads x 20 frames: 1280 meshes equal the reference, 0 failures, 0 allocations inside oramg calls"),
        "{text}"
    );
    assert!(
        text.contains("overlapping begin: refused while the plan was in use"),
        "{text}"
    );
    let _ = std::fs::remove_file(exe);
}
