//! What the CLI tests share: where the real Cornell samples are.
use std::path::PathBuf;

/// The shared Cornell samples (`GRASP_SHARED`, else `../shared` beside the checkout).
pub fn cornell() -> PathBuf {
    let dir = std::env::var("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")))
        .join("datasets/cornell");
    assert!(dir.is_dir(), "Cornell samples {} are missing: set GRASP_SHARED", dir.display());
    dir
}
