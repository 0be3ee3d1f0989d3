//! Training and evaluating the matrix: each run once, a finished run of the same configuration
//! (the same fingerprint) reused and an interrupted one resumed, so an interrupted reproduction
//! continues where it stopped.
use crate::bank::Bank;
use crate::matrix::{self, Budget, CurvePoint, RunResult, RunSpec};
use crate::{report, to_json, write_atomic, ReproduceError};
use grasp_net::{Precision, ScaleWeights};
use grasp_train::{
    Checkpoint, DeviceKind, EvalOptions, EvalReport, EvalRequest, Silent, TrainConfig, TrainOptions,
    TrainOutcome,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One reproduction: which runs, on what, and where they and the report go.
#[derive(Clone, Debug)]
pub struct Request {
    pub budget: Budget,
    pub device: DeviceKind,
    /// Where the report and plots go.
    pub out: PathBuf,
    /// Where the training runs go (kept, so a rerun continues).
    pub work: PathBuf,
    /// Every finished run, read for runs to reuse and added to after each ([`Bank`]).
    pub bank: PathBuf,
    /// Seeds per configuration (at least one; three for a spread).
    pub seeds: u64,
    pub cornell: PathBuf,
    pub jacquard: PathBuf,
    /// Only these data sets (their names); empty: all.
    pub datasets: Vec<String>,
    /// Only these configurations (their names); empty: all.
    pub variants: Vec<String>,
    /// Only these seeds (each below `seeds`, which still sets the real samples' folds); empty:
    /// all. Lets the seeds of one configuration train in parallel, one process each.
    pub only_seeds: Vec<u64>,
    /// libtorch threads (none: libtorch's choice).
    pub threads: Option<usize>,
    /// Input sizes of the label study ([`crate::label_study`]); empty: not run.
    pub label_sizes: Vec<usize>,
    /// How the multi-scale loss weighs its scales ([`ScaleWeights`]); applies to the nets with
    /// three outputs only, so the single-output runs (single scale, GR-ConvNet) are the same
    /// experiments under either weighting and are trained once for both.
    pub scale_loss: ScaleWeights,
    /// The command line the report names.
    pub command: String,
}

impl Request {
    /// The defaults of `grasp reproduce` on the given real samples.
    pub fn new(budget: Budget, cornell: impl Into<PathBuf>, jacquard: impl Into<PathBuf>) -> Self {
        Self {
            budget,
            device: DeviceKind::Cpu,
            out: PathBuf::from("docs/results"),
            work: PathBuf::from("runs/reproduce"),
            bank: PathBuf::from("docs/results/runs.json"),
            seeds: 3,
            cornell: cornell.into(),
            jacquard: jacquard.into(),
            datasets: Vec::new(),
            variants: Vec::new(),
            only_seeds: Vec::new(),
            threads: None,
            label_sizes: Vec::new(),
            scale_loss: ScaleWeights::Pixels,
            command: "grasp reproduce".into(),
        }
    }

    /// The runs of the matrix this request selects, in training order.
    pub fn specs(&self) -> Result<Vec<RunSpec>, ReproduceError> {
        if self.seeds < 1 {
            return Err(ReproduceError::NoSeeds);
        }
        let mut specs = matrix::runs(self.budget, self.seeds, &self.cornell, &self.jacquard, &self.work);
        if !self.datasets.is_empty() {
            specs.retain(|s| self.datasets.iter().any(|d| d == s.dataset.name()));
            if specs.is_empty() {
                return Err(ReproduceError::NoDataset(self.datasets.clone()));
            }
        }
        specs.extend(crate::label_study::label_runs(self.budget, self.seeds, &self.label_sizes, &self.work));
        if !self.variants.is_empty() {
            specs.retain(|s| self.variants.iter().any(|v| v == s.variant.name()));
            if specs.is_empty() {
                return Err(ReproduceError::NoVariant(self.variants.clone()));
            }
        }
        if let Some(&seed) = self.only_seeds.iter().find(|&&s| s >= self.seeds) {
            return Err(ReproduceError::SeedOutOfRange { seed, seeds: self.seeds });
        }
        if !self.only_seeds.is_empty() {
            specs.retain(|s| self.only_seeds.contains(&s.seed));
        }
        // A size the network cannot take fails here, not after an hour of other runs.
        for spec in specs.iter().filter(|s| s.size_px.is_some()) {
            spec.config
                .validate()
                .map_err(|e| ReproduceError::train("checking", &self.config(spec).runtime.out, e))?;
        }
        Ok(specs)
    }

    /// A run's configuration as trained: the matrix's, on this request's machine and folder.
    pub fn config(&self, spec: &RunSpec) -> TrainConfig {
        let mut cfg = spec.config.clone();
        if cfg.experiment.net.num_scales() > 1 {
            cfg.experiment.loss.scale_weights = self.scale_loss;
        }
        cfg.runtime.device = self.device;
        cfg.runtime.threads = self.threads;
        cfg.runtime.out = self.runs_root().join(run_dir(spec));
        cfg
    }

    /// The `result.json` files where runs of this budget on other devices would be, for `spec`:
    /// a finished run of the same experiment is merged into the report instead of being trained
    /// again (the report marks its device).
    pub(crate) fn elsewhere(&self, spec: &RunSpec) -> Vec<PathBuf> {
        let own = self.runs_root();
        let mut roots = Vec::new();
        if self.budget == Budget::Quick {
            roots.push(self.work.clone());
        }
        let prefix = format!("{}-", self.budget.name());
        if let Ok(dir) = std::fs::read_dir(&self.work) {
            let mut names: Vec<String> =
                dir.flatten().filter_map(|e| e.file_name().into_string().ok()).collect();
            names.sort();
            roots.extend(names.iter().filter(|n| n.starts_with(&prefix)).map(|n| self.work.join(n)));
        }
        roots.into_iter().filter(|r| *r != own).map(|r| r.join(run_dir(spec)).join("result.json")).collect()
    }

    /// Where this request's runs live under `work`: the quick budget on the CPU at the top (the
    /// layout of every run so far), any other budget or device in a folder of its own (e.g.
    /// `full-cuda`), so that a `--budget full --device cuda` reproduction never clears the CPU's
    /// runs of the same configuration names.
    ///
    /// A scale weighting other than the default adds its name (`quick-cpu-pixels`): its runs of
    /// the multi-scale nets are other experiments under the same folder names.
    fn runs_root(&self) -> PathBuf {
        let weights = match self.scale_loss {
            ScaleWeights::Equal => String::new(),
            w => format!("-{w}"),
        };
        if self.budget == Budget::Quick && self.device == DeviceKind::Cpu && weights.is_empty() {
            return self.work.clone();
        }
        let device: String = self.device.to_string().chars().filter(char::is_ascii_alphanumeric).collect();
        self.work.join(format!("{}-{device}{weights}", self.budget.name()))
    }
}

/// A run's folder under its request's runs root: data set (and input size), configuration, seed.
fn run_dir(spec: &RunSpec) -> PathBuf {
    let dataset = match spec.size_px {
        Some(px) => format!("{}-{px}px", spec.dataset.name()),
        None => spec.dataset.name().to_string(),
    };
    PathBuf::from(dataset).join(spec.variant.name()).join(format!("seed{}", spec.seed))
}

/// What a reproduction is doing, for the caller to show.
#[derive(Debug)]
pub enum Progress<'a> {
    /// Run `index` (from 1) of `total` starts, `elapsed_s` into the reproduction.
    Run { index: usize, total: usize, spec: &'a RunSpec, elapsed_s: f64 },
    /// The run's earlier `result.json` has its configuration: it is not trained again.
    Reusing { result: &'a Path },
    /// A finished run of the same experiment on another device is merged instead of training.
    Merging { result: &'a Path, device: DeviceKind },
    /// The bank has a finished run of the same experiment, made on `machine` (`None`: not
    /// recorded) and `device`: reused instead of training.
    Banked { bank: &'a Path, machine: Option<&'a str>, device: DeviceKind },
    /// An interrupted run of this configuration continues from its `last` checkpoint, after
    /// `epochs` finished epochs.
    Resuming { checkpoint: &'a Path, epochs: usize },
}

/// Trains and evaluates every selected run (or reuses it), then writes the report; gives the
/// path of `README.md`.
pub fn reproduce(req: &Request, progress: &mut dyn FnMut(Progress)) -> Result<PathBuf, ReproduceError> {
    let started = Instant::now();
    let specs = req.specs()?;
    for d in [&req.cornell, &req.jacquard] {
        if !d.is_dir() {
            return Err(ReproduceError::MissingData(d.clone()));
        }
    }
    let mut bank = Bank::open(&req.bank)?;
    let mut results = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let cfg = req.config(spec);
        let elapsed_s = started.elapsed().as_secs_f64();
        progress(Progress::Run { index: i + 1, total: specs.len(), spec, elapsed_s });
        // This request's own finished run first, then the bank's, then one in another device's
        // folder, else train it.
        let done = match reused(&cfg, progress)? {
            Some(done) => Some(done),
            None => banked(&bank, spec, &cfg, progress)
                .or_else(|| merge_from(&req.elsewhere(spec), &cfg, progress)),
        };
        let mut result = match done {
            Some(done) => done,
            None => run_one(spec, &cfg, progress)?,
        };
        // The spec says which part of the report a run belongs to: a main-matrix run of the same
        // configuration, moved into a study folder, counts as the study's.
        result.size_px = spec.size_px;
        bank.add(&result)?;
        results.push(result);
    }
    let ctx = report::Context {
        command: req.command.clone(),
        budget: req.budget,
        device: req.device,
        wall_s: started.elapsed().as_secs_f64(),
        seeds: req.seeds,
        scale_loss: req.scale_loss,
    };
    let (study, main): (Vec<RunResult>, Vec<RunResult>) =
        results.into_iter().partition(|r| r.size_px.is_some());
    report::write(&req.out, &main, &study, &ctx)
}

/// The bank's run of `spec` with the experiment of `cfg`, if it has one.
fn banked(
    bank: &Bank,
    spec: &RunSpec,
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Option<RunResult> {
    let done = bank.find(spec, cfg)?;
    let device = done.config().map_or(cfg.runtime.device, |c| c.runtime.device);
    progress(Progress::Banked { bank: bank.path(), machine: done.machine.as_deref(), device });
    Some(done.clone())
}

/// The first of `candidates` that finished the experiment of `cfg` on another device (its best
/// guess already made): reused as it is, its own configuration (device, precision) kept.
pub(crate) fn merge_from(
    candidates: &[PathBuf],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Option<RunResult> {
    candidates.iter().find_map(|path| {
        let done = read_result(path)?;
        let theirs = done.config()?;
        let same = crate::bank::same_experiment(&theirs, cfg) && theirs.runtime.device != cfg.runtime.device;
        (same && done.best_guess.is_some()).then(|| {
            progress(Progress::Merging { result: path, device: theirs.runtime.device });
            done
        })
    })
}

/// The result of an earlier identical run in the run's own folder (its best guess made if an
/// older version did not).
fn reused(
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<Option<RunResult>, ReproduceError> {
    let result_path = cfg.runtime.out.join("result.json");
    let Some(mut done) = read_result(&result_path) else { return Ok(None) };
    if done.fingerprint != matrix::fingerprint(cfg) {
        return Ok(None);
    }
    progress(Progress::Reusing { result: &result_path });
    if done.best_guess.is_none() {
        done.best_guess = Some(best_guess(cfg, &done.eval)?);
        write_atomic(&result_path, &to_json(&result_path, &done)?)?;
    }
    Ok(Some(done))
}

/// Trains and evaluates one run (resuming an interrupted one).
fn run_one(
    spec: &RunSpec,
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<RunResult, ReproduceError> {
    let result_path = cfg.runtime.out.join("result.json");
    let fingerprint = matrix::fingerprint(cfg);
    let (outcome, earlier_s) = train_or_resume(cfg, &fingerprint, progress)?;
    let eval =
        outcome.test.clone().ok_or_else(|| ReproduceError::NoTestEvaluation(cfg.runtime.out.clone()))?;
    let result = RunResult {
        dataset: spec.dataset,
        variant: spec.variant,
        seed: spec.seed,
        size_px: spec.size_px,
        machine: Some(report::machine()),
        fingerprint,
        best_guess: Some(best_guess(cfg, &eval)?),
        eval,
        train_wall_s: earlier_s + outcome.wall_s,
        epochs: outcome.epochs_completed,
        stopped_early: outcome.stopped_early,
        curve: learning_curve(cfg)?,
    };
    write_atomic(&result_path, &to_json(&result_path, &result)?)?;
    Ok(result)
}

/// Trains the run, or continues it from its `last` checkpoint when an interrupted reproduction
/// left one of this configuration (a killed session loses at most the epoch in progress). Gives
/// the outcome and the training seconds of the epochs before the resume (from the log).
fn train_or_resume(
    cfg: &TrainConfig,
    fingerprint: &str,
    progress: &mut dyn FnMut(Progress),
) -> Result<(TrainOutcome, f64), ReproduceError> {
    let out = &cfg.runtime.out;
    let layout = grasp_train::RunLayout::new(out);
    let last = layout.last();
    let resume_at = resumable(cfg, fingerprint);
    let earlier_s = match resume_at {
        Some(epoch) => {
            let log = layout.log();
            let records = grasp_train::log::read(&log)
                .map_err(|e| ReproduceError::train("reading the log", &log, e))?;
            progress(Progress::Resuming { checkpoint: &last, epochs: epoch });
            records.iter().filter(|r| r.epoch <= epoch).map(|r| r.epoch_s).sum()
        }
        None => {
            if out.exists() {
                // A stale run of another configuration: start it afresh.
                std::fs::remove_dir_all(out).map_err(|e| ReproduceError::io("clear", out, e))?;
            }
            0.0
        }
    };
    let opts = TrainOptions { resume: resume_at.is_some() };
    let outcome = grasp_train::train_with(cfg, &opts, &mut Silent)
        .map_err(|e| ReproduceError::train("training", out, e))?;
    Ok((outcome, earlier_s))
}

/// The epochs an interrupted run of `cfg` (of this `fingerprint`) finished, if its `last`
/// checkpoint is there to continue from.
pub(crate) fn resumable(cfg: &TrainConfig, fingerprint: &str) -> Option<usize> {
    let last = grasp_train::RunLayout::new(&cfg.runtime.out).last();
    Checkpoint::open(&last)
        .ok()
        .filter(|ck| matrix::fingerprint(&ck.meta.config) == fingerprint)
        .map(|ck| ck.meta.epoch)
}

/// The run's best checkpoint on its test images, every image's best peak kept.
fn best_guess(cfg: &TrainConfig, eval: &EvalReport) -> Result<EvalReport, ReproduceError> {
    let checkpoint = grasp_train::RunLayout::new(&cfg.runtime.out).best();
    let failed = |e| ReproduceError::train("evaluating (best guess)", &checkpoint, e);
    let req = EvalRequest {
        checkpoint: checkpoint.clone(),
        dataset: cfg.experiment.data.dataset,
        path: cfg.experiment.data.path.clone(),
        split: Some(cfg.experiment.data.split),
        top_n: cfg.experiment.top_n.max(1),
        precision: Precision::Fp32,
        device: cfg.runtime.device.device().map_err(|e| failed(e.into()))?,
        options: EvalOptions {
            peak_threshold: Some(grasp_train::BEST_GUESS_THRESHOLD),
            ..EvalOptions::default()
        },
    };
    let (out, _) = grasp_train::evaluate_checkpoint(&req).map_err(failed)?;
    // Same checkpoint, same held-apart images: only the decoder's threshold differs.
    if out.report.summary.images != eval.summary.images {
        return Err(ReproduceError::ImageCountMismatch {
            checkpoint,
            best: out.report.summary.images,
            test: eval.summary.images,
        });
    }
    Ok(out.report)
}

/// The run's epochs from its log.
fn learning_curve(cfg: &TrainConfig) -> Result<Vec<CurvePoint>, ReproduceError> {
    let log = grasp_train::RunLayout::new(&cfg.runtime.out).log();
    let records =
        grasp_train::log::read(&log).map_err(|e| ReproduceError::train("reading the log", &log, e))?;
    Ok(records
        .iter()
        .map(|r| CurvePoint { epoch: r.epoch, val_success: r.val_success, train_loss: r.train_loss })
        .collect())
}

pub(crate) fn read_result(path: &Path) -> Option<RunResult> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

#[cfg(test)]
mod tests;
