//! Training and evaluating the matrix: each run once, a finished run of the same configuration
//! (the same fingerprint) reused and an interrupted one resumed, so an interrupted reproduction
//! continues where it stopped.
use crate::bank::Bank;
use crate::matrix::{self, CurvePoint, RunResult, RunSpec};
use crate::request::Request;
use crate::{report, to_json, write_atomic, ReproduceError};
use grasp_net::Precision;
use grasp_train::{
    Checkpoint, DeviceKind, EvalOptions, EvalReport, EvalRequest, Silent, TrainConfig, TrainOptions,
    TrainOutcome,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    /// Not finished anywhere, and `--report-only` trains nothing: left out of the report.
    Unfinished,
}

/// Trains and evaluates every selected run (or reuses it), then writes the report; gives the
/// path of `README.md`. With [`Request::report_only`] nothing is trained: the report rests on the
/// finished runs and names the others.
pub fn reproduce(req: &Request, progress: &mut dyn FnMut(Progress)) -> Result<PathBuf, ReproduceError> {
    let started = Instant::now();
    let specs = req.specs()?;
    for d in [&req.cornell, &req.jacquard] {
        if !d.is_dir() {
            return Err(ReproduceError::MissingData(d.clone()));
        }
    }
    // Planned before the loop banks anything, so that each run's state is the one it was found in.
    let unfinished: Vec<_> = match req.report_only {
        true => crate::plan(req)?.into_iter().filter(|p| !p.source.is_finished()).collect(),
        false => Vec::new(),
    };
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
            None if req.report_only => {
                progress(Progress::Unfinished);
                continue;
            }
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
        unfinished,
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
