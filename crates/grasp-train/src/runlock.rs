//! The lock of a run folder: `DIR/train.lock`, exclusively locked (`flock`) by the training
//! process for the whole run. The operating system releases the lock when the process ends in any
//! way (kill -9 included), so a lock file left by a dead run is no obstacle: only a live holder
//! makes a second `grasp train` on the same `--out` fail.
use crate::error::{Result, TrainError};
use std::io::Write;
use std::path::Path;

/// Holds the lock until dropped.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
}

impl RunLock {
    /// Locks `root/train.lock` (created if needed), or fails with [`TrainError::RunBusy`] while
    /// another process (or another handle in this one) holds it.
    pub fn acquire(root: &Path) -> Result<Self> {
        let path = root.join("train.lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| TrainError::io(&path, e))?;
        // Fully qualified: std's own `File::try_lock` is newer than the crate's minimum Rust.
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let text = std::fs::read_to_string(&path).unwrap_or_default();
                let holder =
                    if text.trim().is_empty() { "pid unknown".to_string() } else { text.trim().to_string() };
                return Err(TrainError::RunBusy { path, holder });
            }
            Err(fs4::TryLockError::Error(e)) => return Err(TrainError::io(&path, e)),
        }
        // Who holds it, for the message of a refused second run (informative only).
        let _ = file.set_len(0).and_then(|()| writeln!(file, "pid {}", std::process::id()));
        Ok(Self { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lock_refuses_a_second_holder_and_a_released_one_does_not() {
        let dir = tempfile::tempdir().unwrap();
        let first = RunLock::acquire(dir.path()).unwrap();
        let e = RunLock::acquire(dir.path()).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, TrainError::RunBusy { .. }), "{msg}");
        assert!(msg.contains("train.lock") && msg.contains(&format!("pid {}", std::process::id())), "{msg}");
        drop(first);
        // The file is still there (as after a kill -9) but nobody holds it.
        assert!(dir.path().join("train.lock").is_file());
        RunLock::acquire(dir.path()).unwrap();
    }
}
