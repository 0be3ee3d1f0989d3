//! The bank: every run `reproduce` has finished, in one JSON file kept beside the report
//! (`docs/results/runs.json`, committed), so that a matrix too large for one session or one machine
//! is trained over several. A run whose experiment is in the bank is not trained again, whichever
//! machine, device or precision made it (the report names where each run was made); the run
//! folders under `--work` stay the place an interrupted run resumes from.
use crate::matrix::{RunResult, RunSpec};
use crate::{to_json, write_atomic, ReproduceError};
use grasp_train::TrainConfig;
use std::path::{Path, PathBuf};

pub struct Bank {
    path: PathBuf,
    runs: Vec<RunResult>,
}

impl Bank {
    /// The bank at `path`; a missing file is an empty bank, an unreadable one an error that names
    /// the file and, for bad JSON, the line and column.
    pub fn open(path: &Path) -> Result<Self, ReproduceError> {
        let runs = match std::fs::read(path) {
            Ok(bytes) => serde_json::from_slice(&bytes)
                .map_err(|source| ReproduceError::Bank { path: path.to_path_buf(), source })?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(ReproduceError::io("read", path, e)),
        };
        Ok(Self { path: path.to_path_buf(), runs })
    }

    pub fn runs(&self) -> &[RunResult] {
        &self.runs
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A finished run of `spec` with the experiment of `cfg` (what is learned: data, net, labels,
    /// schedule, seed, input size), its best guess made; one of `cfg`'s own device and precision
    /// first. Whichever part of the report made it: the label study's run at the matrix's size is
    /// the matrix's run.
    pub fn find(&self, spec: &RunSpec, cfg: &TrainConfig) -> Option<&RunResult> {
        let candidates = self.runs.iter().filter(|r| {
            r.dataset == spec.dataset
                && r.variant == spec.variant
                && r.seed == spec.seed
                && r.best_guess.is_some()
        });
        let mut same_experiment =
            candidates.filter_map(|r| r.config().filter(|c| same_experiment(c, cfg)).map(|c| (r, c)));
        let first = same_experiment.next()?;
        let same_runtime = |c: &TrainConfig| {
            c.runtime.device == cfg.runtime.device && c.runtime.precision == cfg.runtime.precision
        };
        if same_runtime(&first.1) {
            return Some(first.0);
        }
        Some(same_experiment.find(|(_, c)| same_runtime(c)).map_or(first.0, |(r, _)| r))
    }

    /// Adds `run` (replacing one of the same fingerprint) and writes the bank atomically when it
    /// changed; the runs stay sorted, so that the file's diffs show what a session added. The file
    /// is read again first, so that two reproductions at once (other configurations on the other
    /// cores) lose each other's runs only if they write in the same instant, and a lost run is
    /// added again by the next reproduction that finds it in its run folder.
    pub fn add(&mut self, run: &RunResult) -> Result<(), ReproduceError> {
        // One entry per configuration and study size (a main-matrix run reused by the study is
        // the study's too).
        let same = |a: &RunResult, b: &RunResult| a.fingerprint == b.fingerprint && a.size_px == b.size_px;
        if let Ok(now) = Self::open(&self.path) {
            for r in now.runs {
                if !self.runs.iter().any(|mine| same(mine, &r)) {
                    self.runs.push(r);
                }
            }
        }
        let key = |r: &RunResult| (r.dataset.name(), r.size_px, r.variant, r.seed, r.fingerprint.clone());
        let existing = self.runs.iter().position(|r| same(r, run));
        let new = serde_json::to_value(run).ok();
        if let Some(i) = existing {
            if serde_json::to_value(&self.runs[i]).ok() == new {
                return Ok(());
            }
            self.runs[i] = run.clone();
        } else {
            self.runs.push(run.clone());
        }
        self.runs.sort_by_key(key);
        write_atomic(&self.path, &to_json(&self.path, &self.runs)?)
    }
}

/// Whether `a` and `b` learn the same thing. The data folders are compared by their last
/// component only: the shared samples' folder (`cornell`, `jacquard`) lives elsewhere on each
/// machine (`GRASP_SHARED`), and a synthetic set's folder is named by its generation settings
/// (`synth-n1160-s0-...`) under whichever `--work` made it.
pub(crate) fn same_experiment(a: &TrainConfig, b: &TrainConfig) -> bool {
    let data_named = |c: &TrainConfig| {
        let mut e = c.experiment.clone();
        e.data.path = e.data.path.as_deref().and_then(Path::file_name).map(PathBuf::from);
        e
    };
    data_named(a) == data_named(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::{self, Budget, Variant};
    use grasp_train::{DatasetKind, DeviceKind};

    fn spec(variant: Variant, seed: u64) -> RunSpec {
        let p = Path::new("/data");
        matrix::runs(Budget::Quick, 3, p, p, p)
            .into_iter()
            .find(|s| s.dataset == DatasetKind::Synthetic && s.variant == variant && s.seed == seed)
            .unwrap()
    }

    /// A finished run of `cfg` as `result.json` holds it, its success rate set to `success`.
    fn result(spec: &RunSpec, cfg: &TrainConfig, success: f64) -> RunResult {
        let mut run = crate::test_support::run_result(spec.dataset, spec.variant, spec.seed, success);
        run.fingerprint = matrix::fingerprint(cfg);
        run.size_px = spec.size_px;
        run.machine = Some("test CPU".into());
        run
    }

    #[test]
    fn a_run_of_the_same_experiment_is_found_whatever_made_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.json");
        let mut bank = Bank::open(&path).unwrap();
        assert!(bank.runs().is_empty(), "a missing bank is empty");
        let s = spec(Variant::NoGlff, 1);
        let mut elsewhere = s.config.clone();
        elsewhere.runtime.device = DeviceKind::Cuda(0);
        elsewhere.runtime.precision = grasp_net::Precision::Bf16;
        elsewhere.runtime.threads = Some(16);
        bank.add(&result(&s, &elsewhere, 0.5)).unwrap();

        let mut here = s.config.clone();
        here.runtime.precision = grasp_net::Precision::Fp32;
        let bank = Bank::open(&path).unwrap();
        assert_eq!(bank.find(&s, &here).map(|r| r.eval.summary.success_rate), Some(0.5));
        // Another seed, another configuration, another schedule: not the same experiment.
        assert!(bank.find(&spec(Variant::NoGlff, 2), &spec(Variant::NoGlff, 2).config).is_none());
        assert!(bank.find(&spec(Variant::Paper, 1), &spec(Variant::Paper, 1).config).is_none());
        let mut longer = here.clone();
        longer.experiment.schedule.epochs += 1;
        assert!(bank.find(&s, &longer).is_none());
        // Another `--work` (and so another folder of the same generated scenes) is the same
        // experiment; other scenes are not.
        let mut moved = here.clone();
        let data = moved.experiment.data.path.clone().unwrap();
        moved.experiment.data.path = Some(Path::new("/elsewhere/data").join(data.file_name().unwrap()));
        assert!(bank.find(&s, &moved).is_some());
        moved.experiment.data.path = Some("/elsewhere/data/synth-n99".into());
        assert!(bank.find(&s, &moved).is_none());
    }

    #[test]
    fn the_run_of_this_device_and_precision_comes_first_and_a_rerun_replaces_its_entry() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.json");
        let mut bank = Bank::open(&path).unwrap();
        let s = spec(Variant::Paper, 0);
        let mut cuda = s.config.clone();
        cuda.runtime.device = DeviceKind::Cuda(0);
        let mut cpu = s.config.clone();
        cpu.runtime.precision = grasp_net::Precision::Fp32;
        bank.add(&result(&s, &cuda, 0.9)).unwrap();
        bank.add(&result(&s, &cpu, 0.8)).unwrap();
        assert_eq!(bank.find(&s, &cpu).map(|r| r.eval.summary.success_rate), Some(0.8));
        assert_eq!(bank.find(&s, &cuda).map(|r| r.eval.summary.success_rate), Some(0.9));
        bank.add(&result(&s, &cpu, 0.7)).unwrap();
        let reopened = Bank::open(&path).unwrap();
        assert_eq!(reopened.runs().len(), 2);
        assert_eq!(reopened.find(&s, &cpu).map(|r| r.eval.summary.success_rate), Some(0.7));
    }

    #[test]
    fn the_label_study_reuses_the_matrix_run_of_its_size_and_trains_the_others() {
        let dir = tempfile::tempdir().unwrap();
        let mut bank = Bank::open(&dir.path().join("runs.json")).unwrap();
        let matrix_run = spec(Variant::Gauss2dLabels, 1);
        bank.add(&result(&matrix_run, &matrix_run.config, 0.8)).unwrap();
        let p = Path::new("/data");
        let study = crate::label_study::label_runs(Budget::Quick, 3, &[matrix::QUICK_SIZE, 224], p);
        let of_size = |px: usize| {
            study
                .iter()
                .find(|r| r.variant == Variant::Gauss2dLabels && r.seed == 1 && r.size_px == Some(px))
                .unwrap()
        };
        let same = of_size(matrix::QUICK_SIZE);
        assert_eq!(bank.find(same, &same.config).map(|r| r.eval.summary.success_rate), Some(0.8));
        let larger = of_size(224);
        assert!(bank.find(larger, &larger.config).is_none(), "224 px is another experiment");
    }

    #[test]
    fn every_figure_comes_back_from_the_bank_to_the_last_bit() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.json");
        let (first, second) = (spec(Variant::Paper, 0), spec(Variant::Paper, 1));
        let mut run = result(&first, &first.config, 0.87);
        // A time the default float parser read back one ulp off (as 27.79924581000001).
        run.eval.ms_per_image = 27.799245810000006;
        Bank::open(&path).unwrap().add(&run).unwrap();
        let written = std::fs::read_to_string(&path).unwrap();
        // Adding another run reads the first back and writes it again: it must not move.
        Bank::open(&path).unwrap().add(&result(&second, &second.config, 0.8)).unwrap();
        let bank = Bank::open(&path).unwrap();
        let back = bank.runs().iter().find(|r| r.seed == 0).unwrap();
        assert_eq!(back.eval.ms_per_image.to_bits(), run.eval.ms_per_image.to_bits());
        let again = std::fs::read_to_string(&path).unwrap();
        assert!(again.contains("27.799245810000006") && written.contains("27.799245810000006"), "{again}");
    }

    #[test]
    fn a_damaged_bank_is_an_error_naming_the_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.json");
        std::fs::write(&path, "[\n  {\"dataset\": \"synthetic\",\n  oops\n]").unwrap();
        let err = Bank::open(&path).err().expect("a damaged bank must not open").to_string();
        assert!(err.contains("runs.json") && err.contains("line 3"), "{err}");
    }
}
