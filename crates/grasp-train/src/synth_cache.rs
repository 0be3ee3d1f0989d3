//! Synthetic sets generated on demand: the shared cache folder of sets made without `--path`
//! (one generation for every run with the same scenes) and the generation itself, reused when a
//! set's `synth.json` matches and serialised between processes by a lock in the set's folder.
use crate::config::SynthSpec;
use crate::error::{Result, TrainError};
use grasp_dataset::synth::SUMMARY_FILE;
use std::path::{Path, PathBuf};

/// Generates the synthetic set `spec` under `dir`, or reuses what is there when its `synth.json`
/// was written with the same configuration (generation is deterministic in the seed). Runs that
/// share a cached set wait for each other here (`dir/synth.lock`), so it is generated once.
pub fn ensure_synthetic(dir: &Path, spec: &SynthSpec) -> Result<PathBuf> {
    let cfg = spec.synth_config();
    let marker = dir.join(SUMMARY_FILE);
    std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    let _lock = generation_lock(dir)?;
    if let Ok(text) = std::fs::read_to_string(&marker) {
        let same = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| v.get("config").cloned())
            .and_then(|c| serde_json::from_value::<grasp_dataset::synth::SynthConfig>(c).ok())
            .is_some_and(|c| c == cfg);
        if same {
            return Ok(dir.to_path_buf());
        }
        return Err(TrainError::Config(format!(
            "{} holds a synthetic set made with another configuration; remove it or give another --path / --out",
            dir.display()
        )));
    }
    grasp_dataset::synth::generate(dir, &cfg)?;
    Ok(dir.to_path_buf())
}

/// Blocks while another process holds `dir/synth.lock` (it is generating the same set); `None`
/// where the folder is read-only, since a finished set there needs no lock to be read.
fn generation_lock(dir: &Path) -> Result<Option<std::fs::File>> {
    let path = dir.join("synth.lock");
    let file = match std::fs::OpenOptions::new().write(true).create(true).truncate(false).open(&path) {
        Ok(f) => f,
        Err(_) if dir.join(SUMMARY_FILE).is_file() => return Ok(None),
        Err(e) => return Err(TrainError::io(&path, e)),
    };
    // Fully qualified: std's own `File::lock` is newer than the crate's minimum Rust.
    fs4::FileExt::lock(&file).map_err(|e| TrainError::io(&path, e))?;
    Ok(Some(file))
}

/// The folder of the synthetic set `spec` when no `--path` is given. A set that an earlier
/// version generated in the run's own folder (`legacy`) is kept, so old runs resume and evaluate
/// on their own scenes; otherwise `<cache>/synth/<key>` ([`grasp_core::cache`]), shared by every
/// run with the same scenes: the quick preset's 960 take minutes and 1.6 GB, once, not once per
/// `--out`. Without a cache folder (no `HOME`), `legacy`.
pub fn default_synthetic_dir(legacy: &Path, spec: &SynthSpec) -> PathBuf {
    default_synthetic_dir_in(grasp_core::cache::cache_dir().as_deref(), legacy, spec)
}

fn default_synthetic_dir_in(cache: Option<&Path>, legacy: &Path, spec: &SynthSpec) -> PathBuf {
    match cache {
        Some(c) if !legacy.join(SUMMARY_FILE).is_file() => c.join("synth").join(spec.cache_key()),
        _ => legacy.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::default_objects;

    fn spec(count: usize, seed: u64) -> SynthSpec {
        SynthSpec { count, seed, image_width_px: 160, objects: default_objects(), backdrop: false }
    }

    #[test]
    fn default_dir_is_the_cache_unless_the_run_has_its_own_set() {
        let tmp = tempfile::tempdir().unwrap();
        let (cache, legacy) = (tmp.path().join("cache"), tmp.path().join("run/data"));
        let s = spec(3, 7);
        let shared = default_synthetic_dir_in(Some(&cache), &legacy, &s);
        assert_eq!(shared, cache.join("synth").join(s.cache_key()));
        assert_ne!(
            shared,
            default_synthetic_dir_in(Some(&cache), &legacy, &spec(3, 8)),
            "keyed by the scenes"
        );
        let walled = SynthSpec { backdrop: true, ..spec(3, 7) };
        assert_eq!(walled.cache_key(), format!("{}-b", s.cache_key()), "a backdrop is other scenes");
        assert!(walled.synth_config().backdrop && !s.synth_config().backdrop);
        // Settings written before the backdrop existed read back as an endless table.
        let old: SynthSpec =
            serde_json::from_str(r#"{"count": 3, "seed": 7, "image_width_px": 160}"#).unwrap();
        assert_eq!(old, s);
        assert!(!serde_json::to_string(&s).unwrap().contains("backdrop"), "fingerprints stay as they were");
        assert_eq!(default_synthetic_dir_in(None, &legacy, &s), legacy, "no cache folder: the run's own");
        std::fs::create_dir_all(&legacy).unwrap();
        std::fs::write(legacy.join("synth.json"), "{}").unwrap();
        assert_eq!(
            default_synthetic_dir_in(Some(&cache), &legacy, &s),
            legacy,
            "an earlier run's set is kept"
        );
    }

    #[test]
    fn generation_waits_for_the_lock_and_is_then_reused() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("set");
        std::fs::create_dir_all(&dir).unwrap();
        let held = generation_lock(&dir).unwrap().expect("a writable folder is locked");
        let worker = {
            let dir = dir.clone();
            std::thread::spawn(move || ensure_synthetic(&dir, &spec(2, 1)))
        };
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(!dir.join("synth.json").exists(), "generated while another process held the lock");
        drop(held);
        worker.join().unwrap().unwrap();
        let marker = std::fs::read_to_string(dir.join("synth.json")).unwrap();
        ensure_synthetic(&dir, &spec(2, 1)).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("synth.json")).unwrap(),
            marker,
            "reused, not regenerated"
        );
        let err = ensure_synthetic(&dir, &spec(2, 2)).unwrap_err().to_string();
        assert!(err.contains("another configuration") && err.contains("set"), "{err}");
    }
}
