//! The build script of grasp-train and grasp-cli (`build = "../grasp-net/build.rs"`); grasp-net's
//! own (`build/native.rs`) runs it too, then compiles the fused deformable-conv kernel.
//!
//! Gives every binary, test and bench of the package an rpath to libtorch so it runs without
//! `LD_LIBRARY_PATH`, and links `torch_cuda` even though no symbol of it is referenced: the
//! default `--as-needed` would drop it and `tch::Cuda::is_available()` would then be false.
use std::path::Path;

fn main() {
    libtorch_rpath();
}

/// Sets the rpath (and the `torch_cuda` link) and returns libtorch's lib folder, as torch-sys
/// reported it.
pub fn libtorch_rpath() -> Option<String> {
    // torch-sys declares `links = "tch"`, so cargo names its metadata DEP_TCH_*; the torch-sys
    // docs call it DEP_TORCH_SYS_LIBTORCH_LIB, so accept both.
    let lib_dir = ["DEP_TCH_LIBTORCH_LIB", "DEP_TORCH_SYS_LIBTORCH_LIB"].iter().find_map(|k| {
        println!("cargo:rerun-if-env-changed={k}");
        std::env::var(k).ok()
    });
    let Some(lib_dir) = lib_dir else {
        println!("cargo:warning=torch-sys did not report its libtorch lib folder; no rpath set");
        return None;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib_dir}");
    // `grasp import-grconvnet` runs the Python torch beside this libtorch (pip installs both).
    println!("cargo:rustc-env=GRASP_LIBTORCH_LIB={lib_dir}");
    if Path::new(&lib_dir).join("libtorch_cuda.so").exists() {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed,-ltorch_cuda,--as-needed");
    }
    Some(lib_dir)
}
