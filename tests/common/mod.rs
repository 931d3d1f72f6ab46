//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Folder of the public Ouster recordings kept with the tests
/// (`tests/data/ouster`, see its `SOURCES.md`). Panics with a plain
/// message when absent: these tests never skip silently.
pub fn ouster_data_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/ouster");
    assert!(
        dir.is_dir(),
        "the Ouster test recordings are absent: expected {}",
        dir.display()
    );
    dir
}

/// Runs the `oramg` binary, returning (exit code, stdout, stderr).
pub fn oramg(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args(args)
        .output()
        .expect("the oramg binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the `oramg` binary with its stdout already closed by the reader
/// (as `oramg … | head -c0` would leave it), returning (exit code, stderr).
/// The read end is dropped right after the start, long before a command
/// that does real work writes its first byte.
pub fn oramg_stdout_closed(args: &[&str]) -> (i32, String) {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the oramg binary runs");
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .expect("stderr is piped")
        .read_to_string(&mut err)
        .expect("stderr reads");
    let status = child.wait().expect("oramg ends");
    (status.code().unwrap_or(-1), err)
}

/// A fresh scratch directory for one test: named by the process, the
/// caller's name and a number of its own, so that tests running in parallel
/// in this one binary never share one.
pub fn scratch(name: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("oramg-test-{}-{n}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the `oramg` binary in `dir`, returning (exit code, stdout, stderr).
pub fn oramg_in(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_oramg"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the oramg binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A quick simulated motor (120°/s, 0.3 s settle, 0.25 s dwell): the flags
/// `simulate`, `mesh`, `points`, `live` and `replay` take alike in tests.
pub const QUICK_MOTOR: [&str; 6] = [
    "--speed-deg-s",
    "120",
    "--settle-s",
    "0.3",
    "--dwell-s",
    "0.25",
];
