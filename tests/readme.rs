//! The README's commands run as written, and every relative link of the
//! README and the docs pages resolves.
//!
//! The commands are the lines of the README's ```sh blocks (each
//! `cargo run --release -- ARGS` runs the `oramg` binary with ARGS;
//! `cargo test` is this suite itself) and then the example column of its
//! command table, top to bottom, all in one scratch folder where `tests/`
//! and `examples/` are the repository's, so that a later command reads what
//! an earlier one wrote.

use std::path::{Path, PathBuf};

use crate::common::{oramg_in, scratch};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Splits a command line as a shell splits plain words: blanks separate,
/// single and double quotes group.
fn words(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quote, mut any) = (Vec::new(), String::new(), None, false);
    for ch in line.chars() {
        match (quote, ch) {
            (None, '\'' | '"') => (quote, any) = (Some(ch), true),
            (Some(q), c) if c == q => quote = None,
            (None, c) if c.is_whitespace() => {
                if any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            (_, c) => {
                cur.push(c);
                any = true;
            }
        }
    }
    assert!(quote.is_none(), "unbalanced quote in {line:?}");
    if any {
        out.push(cur);
    }
    out
}

/// The README's commands: the lines of its ```sh blocks, then the command
/// table's examples, as `oramg` argument lists; and whether `cargo test`
/// is among them.
fn readme_commands(text: &str) -> (Vec<Vec<String>>, bool) {
    let (mut commands, mut cargo_test, mut in_sh, mut in_other) = (Vec::new(), false, false, false);
    let mut table = Vec::new();
    for line in text.lines() {
        let t = line.trim();
        if let Some(tag) = t.strip_prefix("```") {
            match (in_sh, in_other) {
                (false, false) if tag == "sh" => in_sh = true,
                (false, false) => in_other = true,
                _ => (in_sh, in_other) = (false, false),
            }
            continue;
        }
        if in_sh {
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let w = words(t);
            if w == ["cargo", "test"] {
                cargo_test = true;
            } else if w.len() >= 4 && w[..4] == ["cargo", "run", "--release", "--"] {
                commands.push(w[4..].to_vec());
            } else {
                panic!(
                    "README ```sh line is neither `cargo run --release -- …` nor `cargo test`: {t}"
                );
            }
        } else if !in_other && t.starts_with("| `") {
            // | `name` | what it does | `oramg example …` |
            let cells: Vec<&str> = t.trim_matches('|').split(" | ").map(str::trim).collect();
            if let Some(example) = cells
                .get(2)
                .and_then(|c| c.strip_prefix("`oramg "))
                .and_then(|c| c.strip_suffix('`'))
            {
                table.push(words(example));
            }
        }
    }
    commands.extend(table);
    (commands, cargo_test)
}

#[test]
fn the_readme_commands_run_as_written() {
    let text = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let (commands, cargo_test) = readme_commands(&text);
    assert!(cargo_test, "the quick start names `cargo test`");
    assert!(
        commands.len() >= 15,
        "the quick start and one example per command ({} found)",
        commands.len()
    );
    let dir = scratch("readme");
    for link in ["tests", "examples"] {
        std::os::unix::fs::symlink(repo().join(link), dir.join(link)).unwrap();
    }
    for args in &commands {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, out, err) = oramg_in(&dir, &args);
        assert_eq!(code, 0, "oramg {}\n{out}{err}", args.join(" "));
    }
}

/// Relative link targets of a markdown text: `](target)` with no scheme,
/// the anchor cut off.
fn relative_links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].split_whitespace().next().unwrap_or("");
        let path = target.split('#').next().unwrap_or("");
        if !path.is_empty() && !path.contains("://") && !path.starts_with("mailto:") {
            out.push(path.to_string());
        }
    }
    out
}

fn markdown_files() -> Vec<PathBuf> {
    let mut files = vec![repo().join("README.md"), repo().join("ffi/README.md")];
    for extra in ["CHANGELOG.md"] {
        if repo().join(extra).is_file() {
            files.push(repo().join(extra));
        }
    }
    for entry in std::fs::read_dir(repo().join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            files.push(path);
        }
    }
    files
}

#[test]
fn every_relative_link_of_the_readme_and_the_docs_resolves() {
    let mut broken = Vec::new();
    let files = markdown_files();
    assert!(files.len() > 3, "README, ffi/README and the docs pages");
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let base = file.parent().unwrap_or(Path::new("."));
        for link in relative_links(&text) {
            if !base.join(&link).exists() {
                broken.push(format!("{}: {link}", file.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_readme_is_a_front_door() {
    let text = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let lines = text.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines (at most 250)");
}

#[test]
fn the_command_parser_reads_blocks_and_the_table() {
    let text = "```sh\ncargo run --release -- demo\n# a comment\ncargo test\n```\n\
                ```text\n| `x` | not a row | `oramg no` |\n```\n\
                | `stats` | counts | `oramg stats 'a b.ply' --json` |\n\
                | `live` | no example | — |\n";
    let (commands, cargo_test) = readme_commands(text);
    assert!(cargo_test);
    assert_eq!(
        commands,
        vec![
            vec!["demo".to_string()],
            vec!["stats".into(), "a b.ply".into(), "--json".into()]
        ]
    );
    assert_eq!(
        relative_links("[a](docs/x.md#y) [b](https://e.org) [c](#z)"),
        ["docs/x.md"]
    );
}
