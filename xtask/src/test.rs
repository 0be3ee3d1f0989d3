//! `cargo xtask test`: the CI command. Formatting, clippy with warnings as errors, every test,
//! then the Python bindings' pytest suite.
use crate::{libtorch, python, run};

pub fn run(extra: &[String]) -> run::Result<()> {
    let lt = libtorch::ensure()?;
    let mut fmt = run::cargo(&lt);
    fmt.args(["fmt", "--all", "--", "--check"]);
    run::status(fmt, "cargo fmt --all -- --check")?;

    let mut clippy = run::cargo(&lt);
    clippy.args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]);
    run::status(clippy, "cargo clippy --workspace --all-targets -- -D warnings")?;

    let mut test = run::cargo(&lt);
    test.args(["test", "--workspace"]).args(extra);
    run::status(test, "cargo test --workspace")?;

    python::test(&lt)
}
