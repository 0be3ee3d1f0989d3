//! Builds the `grasp` binary in release and runs one of its subcommands.
use crate::{libtorch, run};

pub fn run(subcommand: &str, args: &[String]) -> run::Result<()> {
    let lt = libtorch::ensure()?;
    let mut build = run::cargo(&lt);
    build.args(["build", "--release", "--quiet", "-p", "grasp-cli", "--bin", "grasp"]);
    run::status(build, "cargo build --release -p grasp-cli")?;
    let bin = run::workspace_root().join("target/release/grasp");
    let mut cmd = std::process::Command::new(&bin);
    cmd.arg(subcommand).args(args).current_dir(run::workspace_root());
    // The binary finds libtorch through its rpath; no LD_LIBRARY_PATH is set on purpose.
    let st = cmd.status().map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    if st.success() {
        Ok(())
    } else {
        Err(format!("grasp {subcommand} failed ({st})"))
    }
}
