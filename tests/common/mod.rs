//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Folder of the shared Ouster recordings: `$ORAMG_DATA_DIR/ouster` or
/// `../shared/data/ouster` beside the repository. Panics with a plain
/// message when absent: these tests never skip silently.
pub fn ouster_data_dir() -> PathBuf {
    let base = std::env::var_os("ORAMG_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let dir = base.join("ouster");
    assert!(
        dir.is_dir(),
        "the shared Ouster data is absent: expected {} (set ORAMG_DATA_DIR to the folder holding 'ouster/')",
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

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("oramg-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
