//! File names of checkpoint generations and the clean-up of what an interrupted save leaves.
//!
//! A save writes its tensors under names no earlier save used (`NAME.gNNNNNN.safetensors`,
//! `NAME.gNNNNNN.optim.safetensors`), then replaces the sidecar `NAME.json` that names them (one
//! atomic rename: the switch), then deletes the files of older generations. A kill at any moment
//! therefore leaves a sidecar that names complete files: the old checkpoint before the switch,
//! the new one after it. What it can leave behind (temporary files, tensors no sidecar names) is
//! removed by [`remove_stale`] when the next run starts.
use crate::error::{Result, TrainError};
pub use grasp_infer::checkpoint::{checkpoint_name, parse_generation_file};
use std::path::{Path, PathBuf};

/// The weights (or optimizer) file of generation `generation` of checkpoint `name`.
pub fn generation_file(name: &str, generation: u64, optimizer: bool) -> String {
    let kind = if optimizer { "optim.safetensors" } else { "safetensors" };
    format!("{name}.g{generation:06}.{kind}")
}

fn file_names(dir: &Path) -> Result<Vec<String>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(TrainError::io(dir, e)),
    };
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| TrainError::io(dir, e))?;
        if let Some(n) = entry.file_name().to_str() {
            names.push(n.to_string());
        }
    }
    names.sort();
    Ok(names)
}

/// A generation number of `name` that no file in `dir` uses yet.
pub fn next_generation(dir: &Path, name: &str) -> Result<u64> {
    let used = file_names(dir)?
        .iter()
        .filter_map(|f| parse_generation_file(f).filter(|(n, _)| *n == name).map(|(_, g)| g))
        .max();
    Ok(used.map_or(1, |g| g + 1))
}

fn remove(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(TrainError::io(path, e)),
    }
}

/// The tensor files the sidecar `dir/NAME.json` names (none when it is missing or unreadable).
fn named_by_sidecar(dir: &Path, name: &str) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join(format!("{name}.json"))) else {
        return Vec::new();
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    ["weights_file", "optimizer_file"]
        .iter()
        .filter_map(|k| v.get(*k).and_then(|f| f.as_str()).map(str::to_string))
        .collect()
}

/// Deletes the tensor files of checkpoint `name` in `dir` that its sidecar does not name (older
/// generations, and those of a save killed before its switch). Returns the removed paths.
pub fn remove_unnamed(dir: &Path, name: &str) -> Result<Vec<PathBuf>> {
    let keep = named_by_sidecar(dir, name);
    let mut removed = Vec::new();
    for f in file_names(dir)? {
        if checkpoint_name(&f) == Some(name) && !keep.contains(&f) {
            let p = dir.join(&f);
            remove(&p)?;
            removed.push(p);
        }
    }
    Ok(removed)
}

/// What a killed run can leave in a checkpoint folder: temporary files of atomic writes
/// (`.X.tmpPID-N`, `grasp_core::atomic::temp_beside`) and tensor generations that no sidecar
/// names. Only called by the process that holds the run's lock, so no live writer owns them.
/// Returns the removed paths.
pub fn remove_stale(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    let names = file_names(dir)?;
    for f in &names {
        if f.starts_with('.') && f.contains(".tmp") {
            let p = dir.join(f);
            remove(&p)?;
            removed.push(p);
        }
    }
    let mut checkpoints: Vec<&str> =
        names.iter().filter_map(|f| parse_generation_file(f).map(|x| x.0)).collect();
    checkpoints.dedup();
    for name in checkpoints {
        removed.extend(remove_unnamed(dir, name)?);
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generation_names_round_trip_and_others_are_not_generations() {
        assert_eq!(generation_file("last", 3, true), "last.g000003.optim.safetensors");
        assert_eq!(parse_generation_file("last.g000003.optim.safetensors"), Some(("last", 3)));
        assert_eq!(parse_generation_file("best.g1234567.safetensors"), Some(("best", 1_234_567)));
        for f in
            ["best.safetensors", "x.gabc.safetensors", ".g1.safetensors", "best.g.safetensors", "a.g1.json"]
        {
            assert_eq!(parse_generation_file(f), None, "{f}");
        }
        assert_eq!(checkpoint_name("best.safetensors"), Some("best"));
        assert_eq!(checkpoint_name("last.g000002.optim.safetensors"), Some("last"));
    }

    #[test]
    fn stale_files_go_and_the_named_generation_stays() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for f in [
            ".last.g000002.safetensors.tmp77",
            "last.g000001.safetensors",
            "last.g000001.optim.safetensors",
            "last.g000002.safetensors",
            "best.g000004.safetensors",
            "notes.txt",
        ] {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        let sidecar = r#"{"weights_file": "last.g000001.safetensors", "optimizer_file": "last.g000001.optim.safetensors"}"#;
        std::fs::write(d.join("last.json"), sidecar).unwrap();
        assert_eq!(next_generation(d, "last").unwrap(), 3);
        assert_eq!(next_generation(d, "other").unwrap(), 1);
        let removed = remove_stale(d).unwrap();
        assert_eq!(removed.len(), 3, "{removed:?}");
        assert_eq!(
            file_names(d).unwrap(),
            ["last.g000001.optim.safetensors", "last.g000001.safetensors", "last.json", "notes.txt"]
        );
    }
}
