//! The Python side: a virtual environment in the cache folder with maturin, pytest, numpy and
//! shapely from PyPI, the `grasp-py` wheel (`cargo xtask wheel`), and its pytest suite (a step of
//! `cargo xtask test`). Every missing piece is an error: nothing is skipped.
use crate::libtorch::{cache_dir, Libtorch};
use crate::run::{self, workspace_root, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// What the tests and the wheel build need; pip leaves them alone once installed.
const REQUIREMENTS: [&str; 4] = ["maturin>=1.9,<2", "pytest>=8", "numpy>=1.24", "shapely>=2"];

const MANIFEST: &str = "crates/grasp-py/Cargo.toml";

/// The cargo target folder (`CARGO_TARGET_DIR`, else `target/`), where wheels go.
fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| workspace_root().join("target"))
}

/// `<cache>/py-venv`, made with `python3 -m venv` on first use; the requirements installed.
fn venv() -> Result<PathBuf> {
    let dir = cache_dir()?.join("py-venv");
    let python = dir.join("bin/python");
    if !python.exists() {
        let mut make = Command::new("python3");
        make.args(["-m", "venv"]).arg(&dir);
        run::status(make, &format!("python3 -m venv {} (Python 3 with venv is needed)", dir.display()))?;
    }
    let mut pip = Command::new(&python);
    pip.args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"]).args(REQUIREMENTS);
    run::status(pip, &format!("pip install {}", REQUIREMENTS.join(" ")))?;
    Ok(dir)
}

/// Builds the wheel into `out` (emptied first) and returns its path.
fn build_wheel(venv: &Path, release: bool, out: &Path) -> Result<PathBuf> {
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| format!("cannot empty {}: {e}", out.display()))?;
    }
    let mut cmd = Command::new(venv.join("bin/maturin"));
    // --strip: the debug info would make the wheel (and every install of it) four times larger.
    cmd.current_dir(workspace_root()).args(["build", "--quiet", "--strip", "-m", MANIFEST, "--out"]).arg(out);
    if release {
        cmd.arg("--release");
    }
    run::status(cmd, &format!("maturin build{} -m {MANIFEST}", if release { " --release" } else { "" }))?;
    let wheels: Vec<PathBuf> = std::fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "whl"))
        .collect();
    match wheels.as_slice() {
        [one] => Ok(one.clone()),
        other => Err(format!("expected one wheel in {}, found {}", out.display(), other.len())),
    }
}

/// `cargo xtask wheel`: the release wheel in `target/wheels/`.
pub fn wheel() -> Result<()> {
    let venv = venv()?;
    let whl = build_wheel(&venv, true, &target_dir().join("wheels"))?;
    println!("{}", whl.display());
    Ok(())
}

/// Builds a debug wheel, installs it in the venv, writes the Rust reference values and runs
/// pytest on `crates/grasp-py/pytests`.
pub fn test(lt: &Libtorch) -> Result<()> {
    let venv = venv()?;
    let work = target_dir().join("grasp-py-test");
    let whl = build_wheel(&venv, false, &work.join("wheel"))?;
    let mut install = Command::new(venv.join("bin/python"));
    install.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
        "--force-reinstall",
        "--no-deps",
    ]);
    install.arg(&whl);
    run::status(install, &format!("pip install {}", whl.display()))?;
    let reference = work.join("reference");
    let mut example = run::cargo(lt);
    example.args(["run", "--quiet", "-p", "grasp-py", "--example", "rust_reference", "--"]).arg(&reference);
    run::status(example, "cargo run -p grasp-py --example rust_reference")?;
    let mut pytest = Command::new(venv.join("bin/python"));
    pytest
        .current_dir(workspace_root())
        .env("GRASP_PY_REFERENCE", &reference)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "crates/grasp-py/pytests"]);
    run::status(pytest, "pytest crates/grasp-py/pytests")
}
