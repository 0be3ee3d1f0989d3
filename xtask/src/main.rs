//! `cargo xtask`: the project's runner.
//!
//! Thin by design (no dependencies): it provisions libtorch, sets the build environment, runs the
//! checks, and forwards every model command to the `grasp` binary built in release.
use std::process::ExitCode;

#[cfg(test)]
mod arch_doc;
// grasp-core's cache folder rule, included by path: one home for it without a dependency.
#[path = "../../crates/grasp-core/src/cache.rs"]
mod cache;
#[cfg(test)]
mod checks;
mod forward;
mod libtorch;
mod python;
mod run;
mod test;

const USAGE: &str = "\
usage: cargo xtask <command> [args...]

  test            fmt check, clippy -D warnings, all tests, the Python tests (the CI command)
  test-python     only the Python step of `test`: debug wheel, pytest in the xtask venv
  wheel           build the grasp-py Python wheel (release) into target/wheels
  doctor          build grasp and check libtorch: path, version, CUDA, threads
  libtorch        provision libtorch (PyTorch 2.11.0 from PyPI) and print its path
  train           train; with no arguments, the quick preset on fresh synthetic data
  <other>         any grasp subcommand (eval, calibrate-window, predict, export, bench-metric,
                  bench-infer, bench-train, check-deform, dataset-stats, scene-stats,
                  encode-labels, synth, show-sample, model-info, pose, reproduce,
                  import-grconvnet, serve, bench-serve), arguments forwarded; bench-infer
                  and bench-train take --against-pytorch (beside GR-ConvNet3 in PyTorch,
                  interleaved)

environment: LIBTORCH (use this libtorch), GRASP_CACHE (cache folder, default ~/.cache/grasp-rs)";

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(cmd) = args.next() else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    let rest: Vec<String> = args.collect();
    let result = match cmd.as_str() {
        "-h" | "--help" | "help" => {
            println!("{USAGE}");
            Ok(())
        }
        "test" => test::run(&rest),
        "test-python" => libtorch::ensure().and_then(|lt| python::test(&lt)),
        "wheel" => python::wheel(),
        "libtorch" => libtorch::ensure().map(|lt| println!("{}", lt.dir.display())),
        "train" if rest.is_empty() => forward::run("train", &["--preset".into(), "quick".into()]),
        other => forward::run(other, &rest),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
