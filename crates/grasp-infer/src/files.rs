//! File helpers of reading a checkpoint and writing inference outputs: JSON with the line of a
//! parse error, the FNV-1a hash that ties a sidecar to its tensors, atomic writes into a folder
//! made on demand, and PNG encoding.
use crate::error::{InferError, Result};
use std::io::Write;
use std::path::Path;

pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| InferError::io(path, e))?;
    parse_json(path, &text, what)
}

/// `text`, read from `path`, as a `what`; the error names the file, line and column.
pub fn parse_json<T: serde::de::DeserializeOwned>(path: &Path, text: &str, what: &str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| InferError::Json {
        path: path.to_path_buf(),
        message: format!("line {}, column {}: not a valid {what}: {e}", e.line(), e.column()),
    })
}

/// FNV-1a 64 of a file's bytes, as 16 hex digits: ties a checkpoint's sidecar to its weights.
pub fn file_hash(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| InferError::io(path, e))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
}

/// Lets `write` produce the file at a temporary path (it may be any writer, e.g. libtorch), then
/// renames it over `path` ([`grasp_core::atomic::write_via_temp`]), creating the folder first.
/// `before_rename` gets the complete temporary (training's fault point; `|_| {}` otherwise).
pub fn write_via_temp<E: From<InferError> + From<grasp_core::atomic::AtomicWriteError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> std::result::Result<(), E>,
    before_rename: impl FnOnce(&Path),
) -> std::result::Result<(), E> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| InferError::io(dir, e))?;
    }
    grasp_core::atomic::write_via_temp(path, write, before_rename)
}

/// `bytes` written to `path` atomically (see [`write_via_temp`]).
pub fn write_bytes(path: &Path, bytes: &[u8], before_rename: impl FnOnce(&Path)) -> Result<()> {
    write_via_temp(
        path,
        |tmp| {
            grasp_core::atomic::write_synced(tmp, |w| w.write_all(bytes).map_err(|e| InferError::io(tmp, e)))
        },
        before_rename,
    )
}

/// `value` as pretty JSON with a final newline, the text every sidecar and report is written as.
pub fn json_text<T: serde::Serialize>(path: &Path, value: &T) -> Result<String> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| InferError::Json { path: path.to_path_buf(), message: e.to_string() })?;
    text.push('\n');
    Ok(text)
}

/// An RGB buffer (`size` = columns x rows) encoded as PNG for `path`, whose name must end in
/// `.png` (see `grasp_dataset::io::check_png_name`).
pub fn png_bytes(path: &Path, size: (u32, u32), rgb: Vec<u8>) -> Result<Vec<u8>> {
    grasp_dataset::io::check_png_name(path)?;
    let image_err = |m: String| InferError::Image { path: path.to_path_buf(), message: m };
    let img =
        image::RgbImage::from_raw(size.0, size.1, rgb).ok_or_else(|| image_err("buffer size".into()))?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| image_err(e.to_string()))?;
    Ok(bytes)
}
