//! libtorch provisioning: PyTorch 2.11.0 from PyPI, installed with pip into a versioned cache
//! folder outside the repository, so clones and CI runs share one download.
use crate::run::Result;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The version `tch` 0.24 is built against; the GPU machines carry the same.
pub const TORCH_VERSION: &str = "2.11.0";

pub struct Libtorch {
    /// The folder `LIBTORCH` points at (holds `lib/` and `include/`).
    pub dir: PathBuf,
}

/// The cache folder ([`crate::cache`]: `$GRASP_CACHE`, else `$XDG_CACHE_HOME/grasp-rs`, else
/// `~/.cache/grasp-rs`).
pub fn cache_dir() -> Result<PathBuf> {
    crate::cache::cache_dir().ok_or_else(|| "neither GRASP_CACHE, XDG_CACHE_HOME nor HOME is set".into())
}

fn looks_like_libtorch(dir: &Path) -> bool {
    dir.join("lib/libtorch_cpu.so").exists() || dir.join("lib/libtorch.so").exists()
}

/// An existing `LIBTORCH` is respected; otherwise the cached install, made on first use.
pub fn ensure() -> Result<Libtorch> {
    if let Some(dir) = std::env::var_os("LIBTORCH") {
        let dir = PathBuf::from(dir);
        if !looks_like_libtorch(&dir) {
            // A LIBTORCH the user set is theirs: never installed into, but the way out is named.
            return Err(format!(
                "LIBTORCH={} holds no lib/libtorch_cpu.so: point it at a libtorch folder, or unset it and xtask installs PyTorch {TORCH_VERSION} into {}",
                dir.display(),
                cache_dir().map_or_else(|_| "its cache".to_string(), |c| c.display().to_string())
            ));
        }
        return Ok(Libtorch { dir });
    }
    let root = cache_dir()?;
    let target = root.join(format!("torch-{TORCH_VERSION}"));
    let dir = target.join("torch");
    if looks_like_libtorch(&dir) {
        return Ok(Libtorch { dir });
    }
    install(&root, &target)?;
    Ok(Libtorch { dir })
}

fn install(root: &Path, target: &Path) -> Result<()> {
    let python = ["python3", "python"]
        .into_iter()
        .find(|p| Command::new(p).arg("--version").output().is_ok_and(|o| o.status.success()))
        .ok_or("libtorch is needed and is installed with pip, but neither python3 nor python was found: install Python 3 (with pip), or set LIBTORCH to an existing libtorch")?;
    let pip_ok =
        Command::new(python).args(["-m", "pip", "--version"]).output().is_ok_and(|o| o.status.success());
    if !pip_ok {
        return Err(format!(
            "libtorch is installed with pip, but `{python} -m pip` is not available: install pip (e.g. `apt-get install python3-pip`), or set LIBTORCH to an existing libtorch"
        ));
    }
    std::fs::create_dir_all(root).map_err(|e| format!("cannot create {}: {e}", root.display()))?;
    // Install into a partial folder, then rename: an interrupted download never looks complete.
    let partial = root.join(format!("torch-{TORCH_VERSION}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(|e| format!("cannot remove {}: {e}", partial.display()))?;
    }
    eprintln!(
        "xtask: installing PyTorch {TORCH_VERSION} from PyPI into {} (about 5 GB with its CUDA libraries; once per machine)",
        target.display()
    );
    let st = Command::new(python)
        .args(["-m", "pip", "install", "--quiet", "--no-cache-dir", "--disable-pip-version-check"])
        .arg("--target")
        .arg(&partial)
        .arg(format!("torch=={TORCH_VERSION}"))
        .status()
        .map_err(|e| format!("cannot run {python} -m pip: {e}"))?;
    if !st.success() {
        return Err(format!("pip install torch=={TORCH_VERSION} failed ({st})"));
    }
    if !looks_like_libtorch(&partial.join("torch")) {
        return Err(format!(
            "pip installed torch into {}, but it has no torch/lib/libtorch_cpu.so",
            partial.display()
        ));
    }
    std::fs::rename(&partial, target)
        .map_err(|e| format!("cannot move {} to {}: {e}", partial.display(), target.display()))
}
