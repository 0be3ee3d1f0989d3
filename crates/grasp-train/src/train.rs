//! The training loop: epochs of augmented batches, validation loss and success after each epoch,
//! ReduceLROnPlateau, `best` and `last` checkpoints, the JSONL log, resume, and at the end the
//! evaluation of `best` on the held-apart test images with report and plots.
use crate::checkpoint::{self, code_version, CheckpointMeta, FORMAT_VERSION};
use crate::config::{LrSchedule, Schedule, Selection, TrainConfig};
use crate::data::{input_tensor, loader, prepare, target_tensors, Item, ItemMaker, ItemUse};
use crate::engine::{Engine, StepLoss};
use crate::error::{Result, TrainError};
use crate::eval::EvalReport;
use crate::layout::RunLayout;
use crate::log::{self, EpochRecord};
use crate::resume;
use crate::run_eval::{final_evaluation, validate, write_split};
use crate::schedule::{cosine_lr, Plateau};
use grasp_infer::guard::panic_message;
use grasp_metrics::SweepConfig;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Instant;

/// Hooks for progress display; every method has a no-op default.
pub trait TrainObserver {
    fn on_start(&mut self, _info: &RunInfo) {}
    fn on_batch(&mut self, _p: &BatchProgress) {}
    fn on_epoch(&mut self, _rec: &EpochRecord) {}
    fn on_message(&mut self, _msg: &str) {}
}

/// An observer that shows nothing.
#[derive(Debug, Default)]
pub struct Silent;
impl TrainObserver for Silent {}

#[derive(Clone, Debug)]
pub struct RunInfo {
    pub run_dir: PathBuf,
    /// First epoch to run (0-based; > 0 when resuming).
    pub start_epoch: usize,
    pub epochs: usize,
    pub batches_per_epoch: usize,
    pub train_images: usize,
    pub val_images: usize,
    pub test_images: usize,
}

#[derive(Clone, Debug)]
pub struct BatchProgress {
    /// 1-based.
    pub epoch: usize,
    pub epochs: usize,
    /// 1-based within the epoch.
    pub batch: usize,
    pub batches: usize,
    pub loss: f64,
    /// Mean loss of the epoch so far.
    pub epoch_loss: f64,
    pub samples_per_s: f64,
}

#[derive(Clone, Debug, Default)]
pub struct TrainOptions {
    /// Continue from `DIR/checkpoints/last` (weights, Adam moments, schedule, log).
    pub resume: bool,
}

/// What a run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOutcome {
    pub run_dir: PathBuf,
    /// Sidecars of the two checkpoints (the weights are beside them, `.safetensors`).
    pub best_checkpoint: PathBuf,
    pub last_checkpoint: PathBuf,
    pub epochs_completed: usize,
    /// Ended by `stop_patience` before `epochs`.
    #[serde(default)]
    pub stopped_early: bool,
    pub resumed_from_epoch: Option<usize>,
    pub best_epoch: Option<usize>,
    pub best_val_loss: Option<f64>,
    /// The evaluation of `best` on the test part (validation part when there is none).
    pub test: Option<EvalReport>,
    pub report: Option<PathBuf>,
    pub plots: Vec<PathBuf>,
    pub wall_s: f64,
}

/// Trains with `cfg` into `cfg.out` (a fresh run) without progress output.
pub fn train(cfg: &TrainConfig) -> Result<TrainOutcome> {
    train_with(cfg, &TrainOptions::default(), &mut Silent)
}

/// What the loop carries from epoch to epoch (and a checkpoint from run to resumed run).
pub(crate) struct State {
    pub(crate) schedule: Plateau,
    pub(crate) best_val_loss: Option<f64>,
    /// Validation success of the best epoch (for `Selection::Success`).
    pub(crate) best_val_success: Option<f64>,
    pub(crate) best_epoch: Option<usize>,
    pub(crate) start_epoch: usize,
}

impl State {
    fn new(s: &Schedule) -> Self {
        Self {
            schedule: s.plateau(),
            best_val_loss: None,
            best_val_success: None,
            best_epoch: None,
            start_epoch: 0,
        }
    }

    /// Whether `best` has not improved for `patience` epochs after `epochs_done` epochs.
    fn converged(&self, patience: Option<usize>, epochs_done: usize) -> bool {
        match (patience, self.best_epoch) {
            (Some(p), Some(best)) => epochs_done >= best + p,
            _ => false,
        }
    }

    /// Whether epoch `rec` beats the best so far under `select_by`.
    fn improves(&self, select_by: Selection, metric: f64, success: Option<f64>) -> bool {
        let lower_loss = self.best_val_loss.is_none_or(|b| metric < b);
        match (select_by, success, self.best_val_success) {
            (Selection::Success, Some(s), Some(b)) => s > b || (s == b && lower_loss),
            (Selection::Success, Some(_), None) => true,
            _ => lower_loss,
        }
    }
}

fn meta(
    cfg: &TrainConfig,
    role: &str,
    epoch: usize,
    rec: Option<&EpochRecord>,
    st: &State,
    adam_step: i64,
) -> CheckpointMeta {
    CheckpointMeta {
        format_version: FORMAT_VERSION,
        code_version: code_version(),
        role: role.to_string(),
        epoch,
        config: cfg.clone(),
        net: cfg.experiment.net.clone(),
        encode: cfg.experiment.encode_config(),
        decode: cfg.experiment.decode_config(),
        crop: cfg.experiment.crop,
        val_loss: rec.and_then(|r| r.val_loss),
        val_success: rec.and_then(|r| r.val_success),
        best_val_loss: st.best_val_loss,
        best_epoch: st.best_epoch,
        schedule: st.schedule.clone(),
        adam_step,
        weights_file: String::new(),
        weights_hash: String::new(),
        optimizer_file: None,
        optimizer_hash: None,
        created_unix_s: 0,
    }
}

/// Trains (or resumes) the run of `cfg`; see [`crate::layout`] for what is written where.
pub fn train_with(
    cfg: &TrainConfig,
    opts: &TrainOptions,
    obs: &mut dyn TrainObserver,
) -> Result<TrainOutcome> {
    let wall = Instant::now();
    cfg.validate()?;
    let layout = RunLayout::new(&cfg.runtime.out);
    std::fs::create_dir_all(&layout.root).map_err(|e| TrainError::io(&layout.root, e))?;
    // One process per run folder; then what a killed earlier run left half-written goes.
    let _lock = crate::runlock::RunLock::acquire(&layout.root)?;
    crate::ckfiles::remove_stale(&layout.checkpoints())?;
    if let Some(t) = cfg.runtime.threads {
        tch::set_num_threads(t.max(1) as i32);
    }
    let device = cfg.runtime.device.device()?;
    let resume_from = resume::checkpoint_to_resume(cfg, opts, &layout, obs)?;
    let (e, s) = (&cfg.experiment, &cfg.experiment.schedule);
    let mut engine = Engine::new(&e.net, e.seed, device, cfg.runtime.precision, e.adam, s.lr, e.loss)?;
    let (mut st, mut history) = match &resume_from {
        Some(ck) => resume::restore(&mut engine, ck, &layout)?,
        None => {
            resume::start_fresh(cfg, &mut engine, &layout, obs)?;
            (State::new(&cfg.experiment.schedule), Vec::new())
        }
    };

    obs.on_message("preparing the data set");
    let data = prepare(cfg, &layout.root)?;
    write_split(&layout, &data)?;
    let workers = cfg.runtime.workers;
    let train_maker = ItemMaker::new(e, ItemUse::Train)?;
    let val_maker = ItemMaker::new(e, ItemUse::Validate)?;
    let train_loader = loader(&data.dataset, data.split.train.clone(), train_maker, s.batch, workers, e.seed);
    let val_indices =
        if data.split.val.is_empty() { data.split.test.clone() } else { data.split.val.clone() };
    let val_loader =
        (!val_indices.is_empty()).then(|| loader(&data.dataset, val_indices, val_maker, s.batch, workers, 0));
    let batches = s
        .max_batches_per_epoch
        .map_or(train_loader.batches_per_epoch(), |m| m.min(train_loader.batches_per_epoch()));
    obs.on_start(&RunInfo {
        run_dir: layout.root.clone(),
        start_epoch: st.start_epoch,
        epochs: s.epochs,
        batches_per_epoch: batches,
        train_images: data.split.train.len(),
        val_images: data.split.val.len(),
        test_images: data.split.test.len(),
    });

    let sweep = SweepConfig { top_n: e.top_n.max(1), ..SweepConfig::default() };
    let epochs = EpochRunner { cfg, layout: &layout, loader: &train_loader, batches };
    let (mut epochs_done, mut stopped_early) = (st.start_epoch, false);
    for epoch in st.start_epoch..s.epochs {
        if epoch >= s.stop_min_epochs.unwrap_or(0) && st.converged(s.stop_patience, epoch) {
            obs.on_message(&format!(
                "converged: no better `best` in the {} epochs since epoch {}",
                epoch - st.best_epoch.unwrap_or(0),
                st.best_epoch.unwrap_or(0)
            ));
            stopped_early = true;
            break;
        }
        let t0 = Instant::now();
        let mut rec = epochs.train(&mut engine, epoch, obs)?;
        if let Some(vl) = &val_loader {
            validate(&engine, cfg, vl, &sweep, &mut rec)?;
        }
        end_epoch(cfg, &layout, &mut engine, &mut st, &mut rec)?;
        rec.epoch_s = t0.elapsed().as_secs_f64();
        save_epoch(cfg, &layout, &engine, &st, &rec)?;
        obs.on_epoch(&rec);
        history.push(rec);
        epochs_done = epoch + 1;
    }

    let mut outcome = TrainOutcome {
        run_dir: layout.root.clone(),
        best_checkpoint: layout.best(),
        last_checkpoint: layout.last(),
        epochs_completed: epochs_done,
        stopped_early,
        resumed_from_epoch: resume_from.as_ref().map(|c| c.meta.epoch),
        best_epoch: st.best_epoch,
        best_val_loss: st.best_val_loss,
        test: None,
        report: None,
        plots: Vec::new(),
        wall_s: 0.0,
    };
    if cfg.runtime.final_eval && layout.best().is_file() {
        obs.on_message("evaluating the best checkpoint on the held-apart images");
        let (report, report_md, plots) = final_evaluation(cfg, &layout, &data, &history, device)?;
        outcome.test = Some(report);
        outcome.report = Some(report_md);
        outcome.plots = plots;
    }
    outcome.wall_s = wall.elapsed().as_secs_f64();
    crate::fsutil::write_json(&layout.root.join("outcome.json"), &outcome)?;
    Ok(outcome)
}

/// One epoch's training batches: what the loop needs of the run to take its steps.
struct EpochRunner<'a> {
    cfg: &'a TrainConfig,
    layout: &'a RunLayout,
    loader: &'a grasp_dataset::Loader<Item>,
    batches: usize,
}

impl EpochRunner<'_> {
    /// The learning rate of the cosine schedule at global step `step`.
    fn cosine_lr(&self, step: usize) -> f64 {
        let s = &self.cfg.experiment.schedule;
        let total = s.epochs * self.batches;
        let warmup = (s.warmup_frac.clamp(0.0, 1.0) * total as f64).round() as usize;
        cosine_lr(s.lr, s.min_lr, warmup, total, step)
    }

    /// Trains epoch `epoch` (0-based); gives its record with the training losses filled in.
    fn train(&self, engine: &mut Engine, epoch: usize, obs: &mut dyn TrainObserver) -> Result<EpochRecord> {
        let (cfg, batches) = (self.cfg, self.batches);
        let cosine = cfg.experiment.schedule.lr_schedule == LrSchedule::Cosine;
        if cosine {
            engine.adam.set_lr(self.cosine_lr(epoch * batches));
        }
        let t0 = Instant::now();
        let lr = engine.adam.lr();
        let device = engine.device;
        let mut sum = StepLoss::default();
        let (mut n_batches, mut samples) = (0usize, 0usize);
        for (b, batch) in self.loader.epoch(epoch as u64).enumerate().take(batches) {
            let items = batch?;
            if cosine {
                engine.adam.set_lr(self.cosine_lr(epoch * batches + b));
            }
            let loss = self.step(engine, &items, device, epoch, b)?;
            sum.total += loss.total;
            sum.quality += loss.quality;
            sum.angle += loss.angle;
            sum.width += loss.width;
            n_batches += 1;
            samples += items.len();
            obs.on_batch(&BatchProgress {
                epoch: epoch + 1,
                epochs: cfg.experiment.schedule.epochs,
                batch: b + 1,
                batches,
                loss: loss.total,
                epoch_loss: sum.total / n_batches as f64,
                samples_per_s: samples as f64 / t0.elapsed().as_secs_f64().max(1e-9),
            });
        }
        let nb = n_batches.max(1) as f64;
        Ok(EpochRecord {
            epoch: epoch + 1,
            lr,
            train_loss: sum.total / nb,
            train_quality: sum.quality / nb,
            train_angle: sum.angle / nb,
            train_width: sum.width / nb,
            val_loss: None,
            val_quality: None,
            val_angle: None,
            val_width: None,
            val_success: None,
            val_jaccard_sweep: Default::default(),
            val_angle_sweep: Default::default(),
            samples,
            samples_per_s: samples as f64 / t0.elapsed().as_secs_f64().max(1e-9),
            epoch_s: 0.0,
            best: false,
        })
    }

    /// One optimiser step; a panic inside libtorch or a non-finite loss becomes an error that
    /// names the epoch, the batch and the checkpoint kept.
    fn step(
        &self,
        engine: &mut Engine,
        items: &[Item],
        device: tch::Device,
        epoch: usize,
        b: usize,
    ) -> Result<StepLoss> {
        let x = input_tensor(items, device);
        let targets = target_tensors(items, device);
        let kept = || self.layout.last().is_file().then(|| self.layout.last());
        let loss = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| engine.step(&x, &targets)))
            .map_err(|payload| TrainError::StepFailed {
                epoch: epoch + 1,
                batch: b + 1,
                message: panic_message(&payload),
                kept: kept(),
            })?;
        if !loss.total.is_finite() {
            return Err(TrainError::NonFiniteLoss {
                epoch: epoch + 1,
                batch: b + 1,
                value: loss.total,
                kept: kept(),
            });
        }
        Ok(loss)
    }
}

/// After validation: the plateau schedule steps on the validation loss (training loss without a
/// validation part), and the epoch becomes `best` if it beats it under `select_by`.
fn end_epoch(
    cfg: &TrainConfig,
    layout: &RunLayout,
    engine: &mut Engine,
    st: &mut State,
    rec: &mut EpochRecord,
) -> Result<()> {
    let metric = rec.val_loss.unwrap_or(rec.train_loss);
    if !metric.is_finite() {
        let kept = layout.last().is_file().then(|| layout.last());
        return Err(TrainError::NonFiniteLoss { epoch: rec.epoch, batch: 0, value: metric, kept });
    }
    let next_lr = st.schedule.step(metric);
    if cfg.experiment.schedule.lr_schedule == LrSchedule::Plateau {
        engine.adam.set_lr(next_lr);
    }
    if st.improves(cfg.experiment.schedule.select_by, metric, rec.val_success) {
        st.best_val_loss = Some(metric);
        st.best_val_success = rec.val_success;
        st.best_epoch = Some(rec.epoch);
        rec.best = true;
    }
    Ok(())
}

/// The epoch's log line, then `best` (if it is) and `last`.
fn save_epoch(
    cfg: &TrainConfig,
    layout: &RunLayout,
    engine: &Engine,
    st: &State,
    rec: &EpochRecord,
) -> Result<()> {
    // The log first: a kill before `last` switches is cut back to `last`'s epoch on resume.
    log::append(&layout.log(), rec)?;
    let step = engine.adam.step_count();
    if rec.best {
        let m = meta(cfg, "best", rec.epoch, Some(rec), st, step);
        checkpoint::save(&layout.checkpoints(), "best", &engine.vs, None, m)?;
    }
    let m = meta(cfg, "last", rec.epoch, Some(rec), st, step);
    checkpoint::save(&layout.checkpoints(), "last", &engine.vs, Some(&engine.adam), m)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_has_converged_once_best_is_patience_epochs_old() {
        let mut st = State::new(&TrainConfig::quick(crate::DatasetKind::Synthetic).experiment.schedule);
        assert!(!st.converged(Some(1), 5), "no best yet");
        st.best_epoch = Some(3);
        assert!(!st.converged(None, 100));
        assert!(!st.converged(Some(3), 5));
        assert!(st.converged(Some(3), 6));
        assert!(st.converged(Some(1), 4));
    }
}
