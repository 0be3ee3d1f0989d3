//! Training's atomic file writes (`grasp_infer::files`' with the fault points of [`set_fault_hook`]).
use crate::error::Result;
use std::cell::RefCell;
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
/// renames it over `path` ([`grasp_infer::files::write_via_temp`]), creating the folder first.
/// Its fault point, `temp written: TMP`, is between the complete temporary and the rename.
pub fn write_via_temp(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    grasp_infer::files::write_via_temp(path, write, |tmp| {
        fault_point(&format!("temp written: {}", tmp.display()))
    })
}

pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(grasp_infer::files::write_bytes(path, bytes, |tmp| {
        fault_point(&format!("temp written: {}", tmp.display()))
    })?)
}

pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    write_bytes(path, grasp_infer::files::json_text(path, value)?.as_bytes())
}
