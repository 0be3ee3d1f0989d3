//! Project rules checked as tests (run by `cargo xtask test`, like rust-analyzer's tidy checks).
use crate::run::workspace_root;
use std::process::Command;

/// Crates that must build and test without libtorch.
const TCH_FREE: [&str; 6] =
    ["grasp-core", "grasp-dataset", "grasp-labels", "grasp-metrics", "robot-pose", "grasp-py"];

fn crate_dirs() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(workspace_root().join("crates"))
        .expect("crates/ exists")
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("Cargo.toml").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn tch_free_crates_never_pull_in_torch() {
    for krate in TCH_FREE {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        // Not `--offline`: on a fresh machine `cargo test -p xtask` runs before anything has
        // downloaded the dev-dependencies, and `cargo tree` needs their manifests.
        let out = Command::new(cargo)
            .current_dir(workspace_root())
            .args(["tree", "-e", "normal,build,dev", "--prefix", "none", "-p", krate])
            .output()
            .expect("cargo tree runs");
        assert!(
            out.status.success(),
            "cargo tree -p {krate} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let tree = String::from_utf8_lossy(&out.stdout);
        let bad: Vec<&str> =
            tree.lines().filter(|l| l.starts_with("tch ") || l.starts_with("torch-sys ")).collect();
        assert!(bad.is_empty(), "{krate} depends on libtorch through: {bad:?}");
    }
}

#[test]
fn architecture_doc_has_a_row_per_crate() {
    let doc =
        std::fs::read_to_string(workspace_root().join("docs/ARCHITECTURE.md")).expect("docs/ARCHITECTURE.md");
    for name in crate_dirs() {
        let row = format!("| `{name}` |");
        assert!(doc.contains(&row), "docs/ARCHITECTURE.md has no row for crate {name}");
    }
}

#[test]
fn every_crate_has_a_crate_doc_comment() {
    for name in crate_dirs() {
        let dir = workspace_root().join("crates").join(&name).join("src");
        let root = ["lib.rs", "main.rs"].iter().map(|f| dir.join(f)).find(|p| p.exists());
        let root = root.unwrap_or_else(|| panic!("crate {name} has neither src/lib.rs nor src/main.rs"));
        let text = std::fs::read_to_string(&root).unwrap();
        assert!(
            text.trim_start().starts_with("//!"),
            "{} does not start with a crate doc comment",
            root.display()
        );
    }
}

#[test]
fn ci_runs_exactly_the_readme_test_command() {
    let readme = std::fs::read_to_string(workspace_root().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(workspace_root().join(".ci/run")).unwrap();
    assert!(readme.contains("cargo xtask test"), "README.md does not show `cargo xtask test`");
    assert!(readme.contains("cargo xtask train"), "README.md does not show `cargo xtask train`");
    let commands: Vec<&str> = ci
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with("set ") && !l.starts_with("cd "))
        .collect();
    assert_eq!(commands, ["cargo xtask test"], ".ci/run must run exactly the README's test command");
}

#[test]
fn top_level_holds_only_the_agreed_entries() {
    let allowed = [
        "Cargo.toml",
        "Cargo.lock",
        "crates",
        "xtask",
        "datasets",
        "docs",
        ".github",
        "README.md",
        ".ci",
        ".cargo",
        "LICENSE-MIT",
        "LICENSE-APACHE",
        ".gitignore",
        ".rustfmt.toml",
        ".git",
        "target",
        "runs",
    ];
    let out =
        Command::new("git").current_dir(workspace_root()).args(["ls-files"]).output().expect("git runs");
    let files = String::from_utf8_lossy(&out.stdout);
    for top in files.lines().filter_map(|l| l.split('/').next()) {
        assert!(allowed.contains(&top), "unexpected top-level entry tracked: {top}");
    }
}

/// Issue 15: no source file over 450 lines (the brief's "files under about 400 lines", with room
/// for a file mid-split). Walks the tracked Rust and Python sources.
#[test]
fn no_source_file_is_over_450_lines() {
    let out = Command::new("git")
        .current_dir(workspace_root())
        .args(["ls-files", "--", "*.rs", "*.py"])
        .output()
        .expect("git ls-files runs");
    assert!(out.status.success(), "git ls-files failed: {}", String::from_utf8_lossy(&out.stderr));
    let files = String::from_utf8_lossy(&out.stdout);
    assert!(files.lines().count() > 100, "git ls-files listed too few sources:\n{files}");
    let long: Vec<String> = files
        .lines()
        .filter_map(|f| {
            let text = std::fs::read_to_string(workspace_root().join(f)).ok()?;
            let n = text.lines().count();
            (n > 450).then(|| format!("{f}: {n} lines"))
        })
        .collect();
    assert!(long.is_empty(), "split these files (450 lines at most): {long:?}");
}
