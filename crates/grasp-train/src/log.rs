//! The JSONL epoch log: one [`EpochRecord`] per line, appended after each epoch (and cut back to
//! the checkpoint's epoch on resume, so the log and the weights always agree).
use crate::error::{Result, TrainError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// 1-based.
    pub epoch: usize,
    pub lr: f64,
    pub train_loss: f64,
    /// Mean over the epoch's batches of each part, summed over the scales present.
    pub train_quality: f64,
    pub train_angle: f64,
    pub train_width: f64,
    pub val_loss: Option<f64>,
    pub val_quality: Option<f64>,
    pub val_angle: Option<f64>,
    pub val_width: Option<f64>,
    /// Validation success at the default thresholds (Jaccard 0.25, 30 degrees).
    pub val_success: Option<f64>,
    /// Validation success at each Jaccard threshold (30 degrees).
    pub val_jaccard_sweep: BTreeMap<String, f64>,
    /// Validation success at each angle threshold (Jaccard 0.25).
    pub val_angle_sweep: BTreeMap<String, f64>,
    pub samples: usize,
    pub samples_per_s: f64,
    pub epoch_s: f64,
    pub best: bool,
}

pub fn append(path: &Path, rec: &EpochRecord) -> Result<()> {
    let line = serde_json::to_string(rec)
        .map_err(|e| TrainError::Json { path: path.to_path_buf(), message: e.to_string() })?;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| TrainError::io(path, e))?;
    writeln!(f, "{line}").map_err(|e| TrainError::io(path, e))?;
    f.sync_data().map_err(|e| TrainError::io(path, e))
}

/// Every record of a log; a missing file is an empty log. A line that is not a record is an
/// error naming the line, except a torn last line (a run killed while appending), which is dropped.
pub fn read(path: &Path) -> Result<Vec<EpochRecord>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(TrainError::io(path, e)),
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<EpochRecord>(line) {
            Ok(r) => out.push(r),
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => break,
            Err(e) => {
                return Err(TrainError::Json {
                    path: path.to_path_buf(),
                    message: format!("line {}: expected an epoch record: {e}", i + 1),
                })
            }
        }
    }
    Ok(out)
}

/// Keeps the records of epochs `1..=epochs` (atomically rewritten).
pub fn truncate(path: &Path, epochs: usize) -> Result<Vec<EpochRecord>> {
    let mut recs = read(path)?;
    recs.retain(|r| r.epoch <= epochs);
    let mut text = String::new();
    for r in &recs {
        text.push_str(
            &serde_json::to_string(r)
                .map_err(|e| TrainError::Json { path: path.to_path_buf(), message: e.to_string() })?,
        );
        text.push('\n');
    }
    crate::fsutil::write_bytes(path, text.as_bytes())?;
    Ok(recs)
}
