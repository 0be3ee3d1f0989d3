//! `cargo xtask test`: the CI command. Formatting, clippy with warnings as errors, every test,
//! then the Python bindings' pytest suite.
use crate::{libtorch, python, run};

/// The tch-free library crates (published on their own) and the Python bindings.
const STANDALONE: [&str; 6] =
    ["grasp-core", "grasp-dataset", "grasp-labels", "grasp-metrics", "robot-pose", "grasp-py"];

pub fn run(extra: &[String]) -> run::Result<()> {
    let lt = libtorch::ensure()?;
    let mut fmt = run::cargo(&lt);
    fmt.args(["fmt", "--all", "--", "--check"]);
    run::status(fmt, "cargo fmt --all -- --check")?;

    let mut clippy = run::cargo(&lt);
    clippy.args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]);
    run::status(clippy, "cargo clippy --workspace --all-targets -- -D warnings")?;

    // Docs of the crates meant to be used alone: no broken links, no warnings (seconds after clippy).
    let mut doc = run::cargo(&lt);
    doc.env("RUSTDOCFLAGS", "-D warnings").args(["doc", "--no-deps", "--quiet"]);
    for krate in STANDALONE {
        doc.args(["-p", krate]);
    }
    run::status(doc, "cargo doc --no-deps (tch-free crates) with RUSTDOCFLAGS=-D warnings")?;

    let mut test = run::cargo(&lt);
    test.args(["test", "--workspace"]).args(extra);
    run::status(test, "cargo test --workspace")?;

    python::test(&lt)
}
