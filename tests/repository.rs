//! The repository is self-contained: the Ouster recordings the tests read
//! are inside it, byte for byte as their SOURCES.md lists them, and no
//! test, build script, bench or CI script reads outside the checkout.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::common::ouster_data_dir;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The rows of SOURCES.md: (file, bytes, sha256).
fn sources_rows() -> Vec<(String, u64, String)> {
    let text = std::fs::read_to_string(ouster_data_dir().join("SOURCES.md")).unwrap();
    text.lines()
        .filter_map(|line| {
            let cells: Vec<&str> = line.split(" | ").map(str::trim).collect();
            let bytes = cells.get(1)?.parse::<u64>().ok()?;
            let sha = cells.get(2)?;
            (sha.len() == 64 && sha.bytes().all(|b| b.is_ascii_hexdigit()))
                .then(|| (cells[0].to_string(), bytes, sha.to_string()))
        })
        .collect()
}

#[test]
fn every_test_recording_is_the_listed_public_file_byte_for_byte() {
    let dir = ouster_data_dir();
    let rows = sources_rows();
    assert_eq!(rows.len(), 24, "SOURCES.md lists 24 files");
    for (name, bytes, sha) in &rows {
        let data = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(data.len() as u64, *bytes, "{name}: size");
        let digest: String = Sha256::digest(&data)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(&digest, sha, "{name}: sha256");
    }
    // Nothing in the folder is unlisted, except the notices themselves.
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        let notice = name == "SOURCES.md" || name.starts_with("LICENSE-");
        assert!(
            notice || rows.iter().any(|(n, _, _)| *n == name),
            "{name} is in tests/data/ouster but not in its SOURCES.md"
        );
    }
    for licence in ["LICENSE-ouster-sdk.txt", "LICENSE-ouster_clib.txt"] {
        assert!(dir.join(licence).is_file(), "{licence} is missing");
    }
}

/// Files whose contents decide what a build, a test, a bench or CI reads.
fn build_and_test_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            // Build outputs, recorded data, fuzz corpora and local hidden
            // folders (an editor's, a device run's) are not the repository's
            // build; `.ci` and `.cargo` are.
            let hidden = name.starts_with('.') && name != ".ci" && name != ".cargo";
            let skipped =
                hidden || matches!(name.as_str(), "target" | "data" | "corpus" | "artifacts");
            if !skipped {
                build_and_test_files(&path, out);
            }
        } else if ["rs", "sh", "toml", "py", "c", "h", "cu"]
            .iter()
            .any(|ext| name.ends_with(&format!(".{ext}")))
            || name == "run"
        {
            out.push(path);
        }
    }
}

#[test]
fn no_build_script_test_or_ci_step_reads_outside_the_repository() {
    let mut files = Vec::new();
    build_and_test_files(&repo(), &mut files);
    assert!(
        files.len() > 50,
        "the walk found the sources ({})",
        files.len()
    );
    // This file names the patterns it looks for; it is the one exception.
    let this = repo().join("tests/repository.rs");
    let outside = ["../shared", "shared/data", "ORAMG_DATA_DIR", "/work/"];
    let mut found = Vec::new();
    for file in files.iter().filter(|f| **f != this) {
        let text = std::fs::read_to_string(file).unwrap_or_default();
        for (n, line) in text.lines().enumerate() {
            for pattern in outside {
                if line.contains(pattern) {
                    found.push(format!("{}:{}: {}", file.display(), n + 1, line.trim()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "paths outside the repository:\n{}",
        found.join("\n")
    );
}

/// The `.rs` files under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The layers import downwards only (README, "Layers"): core → executors
/// (cpu-ref, cuda) → the library (src/) → the command line (src/cli/);
/// ffi/ beside the library, on core and the executors. A code line (not a
/// comment) that names a layer above its own fails.
#[test]
fn every_layer_imports_only_the_layers_below_it() {
    // (folder, files left out, names it must not use)
    let rules: [(&str, &[&str], &[&str]); 5] = [
        (
            "core/src",
            &[],
            &[
                "oramg_cpu_ref",
                "oramg_cuda",
                "oramg_ffi",
                "oramg::",
                "std::",
                "alloc::",
            ],
        ),
        ("cpu-ref/src", &[], &["oramg_cuda", "oramg_ffi", "oramg::"]),
        ("cuda/src", &[], &["oramg_cpu_ref", "oramg_ffi", "oramg::"]),
        (
            "src",
            &["src/cli", "src/main.rs"],
            &["crate::cli", "oramg_ffi"],
        ),
        ("ffi/src", &[], &["oramg::"]),
    ];
    let mut found = Vec::new();
    for (dir, left_out, forbidden) in rules {
        let mut files = Vec::new();
        rust_files(&repo().join(dir), &mut files);
        assert!(!files.is_empty(), "{dir} has Rust files");
        for file in files {
            let rel = file
                .strip_prefix(repo())
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if left_out.iter().any(|l| rel.starts_with(l)) {
                continue;
            }
            let text = std::fs::read_to_string(&file).unwrap();
            for (n, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for name in forbidden {
                    // `core::`/`std::` as a path root, not a suffix of
                    // another name (`oramg_core::`, `no_std::`).
                    let hit = code.match_indices(name).any(|(i, _)| {
                        !code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_')
                    });
                    if hit {
                        found.push(format!("{rel}:{}: `{name}` in {}", n + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "imports against the layer order:\n{}",
        found.join("\n")
    );
}
