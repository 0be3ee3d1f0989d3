//! Atomic file writes: the file is written under a temporary name in the same folder, synced and
//! renamed over the target, so a reader (or the next run after a kill) sees the old file or the
//! complete new one, never half of it. The one implementation of every crate (std only).
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("grasp-core-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("out.json");
//! grasp_core::atomic::write_bytes(&path, b"{}\n").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"{}\n");
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// An I/O failure of an atomic write, with the path it concerns (the temporary or the target).
#[derive(Debug)]
pub struct AtomicWriteError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

impl AtomicWriteError {
    fn new(path: &Path, source: std::io::Error) -> Self {
        Self { path: path.to_path_buf(), source }
    }
}

impl std::fmt::Display for AtomicWriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.source)
    }
}

impl std::error::Error for AtomicWriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// The temporary path beside `path` that an atomic write goes through: `.NAME.tmpPID-N`, unique
/// per process and call, so threads writing the same file never share a temporary. Clean-up of a
/// killed run's leftovers recognises them by the leading `.` and the `.tmp`.
pub fn temp_beside(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    folder_of(path).join(format!(".{name}.tmp{}-{n}", std::process::id()))
}

/// The folder `path` is in; `.` for a bare file name.
fn folder_of(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// Lets `write` produce the file at a temporary path beside `path` (it may be any writer, e.g.
/// libtorch, that only takes a path), syncs it, calls `before_rename` with the temporary path
/// (a test's fault point; `|_| {}` otherwise), renames it over `path` and syncs the folder. The
/// temporary is removed on any failure. The folder must exist.
pub fn write_via_temp<E: From<AtomicWriteError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
    before_rename: impl FnOnce(&Path),
) -> Result<(), E> {
    let tmp = temp_beside(path);
    let result = write(&tmp).and_then(|()| {
        // The writer may not sync (libtorch does not); a file that cannot be reopened to sync is
        // still complete for every reader, so this is best effort.
        if let Ok(f) = File::open(&tmp) {
            let _ = f.sync_all();
        }
        before_rename(&tmp);
        std::fs::rename(&tmp, path).map_err(|e| AtomicWriteError::new(path, e))?;
        // The rename is atomic for a killed process; syncing the folder also keeps it on power loss.
        if let Ok(d) = File::open(folder_of(path)) {
            let _ = d.sync_all();
        }
        Ok(())
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Creates `tmp`, lets `fill` write it through a buffer, flushes and syncs it: the `write` step
/// of [`write_via_temp`] for writers that take a [`Write`].
pub fn write_synced<E: From<AtomicWriteError>>(
    tmp: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), E> {
    let mut w = BufWriter::new(File::create(tmp).map_err(|e| AtomicWriteError::new(tmp, e))?);
    fill(&mut w)?;
    let file = w.into_inner().map_err(|e| AtomicWriteError::new(tmp, e.into_error()))?;
    file.sync_all().map_err(|e| AtomicWriteError::new(tmp, e))?;
    Ok(())
}

/// Writes `path` atomically through a buffered writer that `fill` writes to.
pub fn write_buffered<E: From<AtomicWriteError>>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), E> {
    write_via_temp(path, |tmp| write_synced(tmp, fill), |_| {})
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), AtomicWriteError> {
    write_buffered(path, |w| w.write_all(bytes).map_err(|e| AtomicWriteError::new(path, e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("grasp-core-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = scratch("replace");
        let path = dir.join("a.txt");
        write_bytes(&path, b"old").unwrap();
        write_bytes(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(entries(&dir), ["a.txt"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_fill_keeps_the_old_file_and_removes_the_temporary() {
        let dir = scratch("fail");
        let path = dir.join("a.txt");
        write_bytes(&path, b"old").unwrap();
        let e = write_buffered(&path, |w| {
            w.write_all(b"half").unwrap();
            Err(AtomicWriteError::new(&path, std::io::Error::other("disk full")))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), ["a.txt"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_hook_sees_the_complete_temporary_before_the_rename() {
        let dir = scratch("hook");
        let path = dir.join("a.bin");
        let mut seen = None;
        write_via_temp::<AtomicWriteError>(
            &path,
            |tmp| std::fs::write(tmp, b"xyz").map_err(|e| AtomicWriteError::new(tmp, e)),
            |tmp| seen = Some((tmp.to_path_buf(), std::fs::read(tmp).unwrap(), path.exists())),
        )
        .unwrap();
        let (tmp, bytes, target_existed) = seen.unwrap();
        let name = tmp.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".a.bin.tmp"), "{name}");
        assert_eq!(bytes, b"xyz");
        assert!(!target_existed);
        assert!(!tmp.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temporaries_are_unique_per_call() {
        let p = Path::new("x.json");
        assert_ne!(temp_beside(p), temp_beside(p));
        assert_eq!(temp_beside(p).parent(), Some(Path::new(".")));
    }
}
