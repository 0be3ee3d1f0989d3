//! grasp-net's build script: the rpath of the shared `../build.rs`, then the fused CPU kernels
//! (the deformable conv's sampling, `csrc/deform_columns.cpp`, and Winograd's transforms,
//! `csrc/winograd.cpp`, and the training 3x3s on them, `csrc/winograd_train.cpp`), compiled against the libtorch that
//! torch-sys links (its headers sit beside its lib folder, in the PyPI wheel as in the C++
//! archive). Where that cannot be done the crate still builds, without the `grasp_native_deform`
//! cfg, and both run as tensor ops everywhere (`src/deform/sample.rs`, `src/winograd.rs`).
use std::path::Path;

// Its `main` is the build script of the other packages.
#[allow(dead_code)]
#[path = "../build.rs"]
mod rpath;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(grasp_native_deform)");
    println!("cargo:rerun-if-changed=csrc/deform_columns.cpp");
    println!("cargo:rerun-if-changed=csrc/winograd.cpp");
    println!("cargo:rerun-if-changed=csrc/winograd.h");
    println!("cargo:rerun-if-changed=csrc/winograd_f43.h");
    println!("cargo:rerun-if-changed=csrc/winograd_train.cpp");
    println!("cargo:rerun-if-changed=csrc/profile.cpp");
    println!("cargo:rerun-if-changed=csrc/native.h");
    println!("cargo:rerun-if-changed=build/native.rs");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LIBTORCH_CXX11_ABI");
    let Some(lib_dir) = rpath::libtorch_rpath() else { return };
    let root = Path::new(&lib_dir).parent().expect("libtorch's lib folder has a parent");
    let include = root.join("include");
    if !include.join("ATen").join("ATen.h").exists() {
        println!(
            "cargo:warning=no libtorch headers in {}: the deformable conv runs as tensor ops",
            include.display()
        );
        return;
    }
    // As torch-sys decides it without Python: PyTorch's wheels and archives are built with the
    // C++11 ABI since 2.6.
    let abi = std::env::var("LIBTORCH_CXX11_ABI").unwrap_or_else(|_| "1".to_owned());
    let mut build = cc::Build::new();
    build
        .cpp(true)
        .pic(true)
        .std("c++17")
        // Always optimised: debug builds (the test suite) train through this kernel too.
        .opt_level(3)
        .debug(false)
        // at::parallel_for's OpenMP form (libtorch's own thread pool; torch-sys links libgomp).
        .flag("-fopenmp")
        .define("_GLIBCXX_USE_CXX11_ABI", abi.as_str())
        .define("GLOG_USE_GLOG_EXPORT", None)
        // a * b + c as one FMA where the clone has it (csrc/native.h), as any compiler in its GNU
        // mode would; ISO C++17 mode turns contraction off.
        .flag("-ffp-contract=fast")
        .flag("-Wall")
        .flag("-Wextra");
    // System includes: warnings of libtorch's own headers are not ours to fix.
    for dir in [include.clone(), include.join("torch/csrc/api/include")] {
        build.flag(format!("-isystem{}", dir.display()));
    }
    build
        .file("csrc/deform_columns.cpp")
        .file("csrc/winograd.cpp")
        .file("csrc/winograd_train.cpp")
        .file("csrc/profile.cpp")
        .compile("grasp_deform_columns");
    println!("cargo:rustc-cfg=grasp_native_deform");
}
