#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The shared read-only folder (`GRASP_SHARED`, else `../shared` next to the repository). Tests that
/// need it fail, never skip, when it is missing.
pub fn shared() -> PathBuf {
    let p = std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    assert!(
        p.join("datasets").is_dir(),
        "shared data not found at {} (set GRASP_SHARED to the folder holding datasets/)",
        p.display()
    );
    p
}

pub fn cornell_root() -> PathBuf {
    shared().join("datasets/cornell")
}

pub fn jacquard_root() -> PathBuf {
    shared().join("datasets/jacquard")
}

/// A fresh, empty temporary folder, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let p = std::env::temp_dir().join(format!(
            "grasp-dataset-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
