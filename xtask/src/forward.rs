//! Builds the `grasp` binary in release and runs one of its subcommands.
use crate::{libtorch, run};

pub fn run(subcommand: &str, args: &[String]) -> run::Result<()> {
    let lt = libtorch::ensure()?;
    let mut build = run::cargo(&lt);
    build.args(["build", "--release", "--quiet", "-p", "grasp-cli", "--bin", "grasp"]);
    // Checkpoints and evaluation reports record the code that made them. Only `grasp-cli` reads
    // the variable (`option_env!`), so a new commit recompiles that crate alone.
    if let Some(version) = git_describe() {
        build.env("GRASP_GIT_DESCRIBE", version);
    }
    run::status(build, "cargo build --release -p grasp-cli")?;
    let bin = run::workspace_root().join("target/release/grasp");
    let mut cmd = std::process::Command::new(&bin);
    cmd.arg(subcommand).args(args).current_dir(run::workspace_root());
    // Reports quote the command a user typed, not the binary it forwarded to.
    let typed: Vec<&str> =
        ["cargo", "xtask", subcommand].into_iter().chain(args.iter().map(String::as_str)).collect();
    cmd.env("GRASP_INVOKED_AS", typed.join(" "));
    // The binary finds libtorch through its rpath; no LD_LIBRARY_PATH is set on purpose.
    let st = cmd.status().map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    if st.success() {
        Ok(())
    } else {
        Err(format!("grasp {subcommand} failed ({st})"))
    }
}

fn git_describe() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--tags"])
        .current_dir(run::workspace_root())
        .output()
        .ok()?;
    let v = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (out.status.success() && !v.is_empty()).then_some(v)
}
