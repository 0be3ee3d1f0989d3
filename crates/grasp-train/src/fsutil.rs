//! Atomic file writes (a temporary file in the same folder, then a rename) and file hashes.
use crate::error::{Result, TrainError};
use std::cell::RefCell;
use std::io::Write;
use std::path::Path;

/// A test's callback at each fault point (see [`set_fault_hook`]).
pub type FaultHook = Box<dyn Fn(&str)>;

thread_local! {
    static FAULT_HOOK: RefCell<Option<FaultHook>> = const { RefCell::new(None) };
}

/// Test support: calls `hook` with the name of each step of a checkpoint save (and each atomic
/// write) made on this thread, so that a test can stop the process there (panic, or wait to be
/// killed) and check what the files on disk then allow. `None` removes it.
#[doc(hidden)]
pub fn set_fault_hook(hook: Option<FaultHook>) {
    FAULT_HOOK.with(|h| *h.borrow_mut() = hook);
}

/// A point where a kill leaves a distinct state on disk; see [`set_fault_hook`].
pub(crate) fn fault_point(step: &str) {
    FAULT_HOOK.with(|h| {
        if let Some(f) = h.borrow().as_ref() {
            f(step);
        }
    });
}

/// Lets `write` produce the file at a temporary path (it may be any writer, e.g. libtorch), then
/// renames it over `path` ([`grasp_core::atomic::write_via_temp`]), creating the folder first.
/// Its fault point, `temp written: TMP`, is between the complete temporary and the rename.
pub fn write_via_temp(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    }
    grasp_core::atomic::write_via_temp(path, write, |tmp| {
        fault_point(&format!("temp written: {}", tmp.display()))
    })
}

pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_via_temp(path, |tmp| {
        grasp_core::atomic::write_synced(tmp, |w| w.write_all(bytes).map_err(|e| TrainError::io(tmp, e)))
    })
}

pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| TrainError::Json { path: path.to_path_buf(), message: e.to_string() })?;
    text.push('\n');
    write_bytes(path, text.as_bytes())
}

pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| TrainError::Json {
        path: path.to_path_buf(),
        message: format!("line {}, column {}: not a valid {what}: {e}", e.line(), e.column()),
    })
}

/// FNV-1a 64 of a file's bytes, as 16 hex digits: ties a checkpoint's sidecar to its weights.
pub fn file_hash(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
}
