//! The training loop: epochs of augmented batches, validation loss and success after each epoch,
//! ReduceLROnPlateau, `best` and `last` checkpoints, the JSONL log, resume, and at the end the
//! evaluation of `best` on the held-apart test images with report and plots.
use crate::config::{Schedule, Selection, TrainConfig};
use crate::data::{loader, prepare, Item, ItemMaker, ItemUse, RunData};
use crate::engine::Engine;
use crate::epoch::{end_epoch, save_epoch, EpochRunner};
use crate::error::{Result, TrainError};
use crate::eval::EvalReport;
use crate::layout::RunLayout;
use crate::log::EpochRecord;
use crate::resume;
use crate::run_eval::{final_evaluation, validate, write_split};
use crate::schedule::Plateau;
use grasp_dataset::Loader;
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
    pub(crate) fn new(s: &Schedule) -> Self {
        Self {
            schedule: s.plateau(),
            best_val_loss: None,
            best_val_success: None,
            best_epoch: None,
            start_epoch: 0,
        }
    }

    /// Whether `best` has not improved for `patience` epochs after `epochs_done` epochs.
    pub(crate) fn converged(&self, patience: Option<usize>, epochs_done: usize) -> bool {
        match (patience, self.best_epoch) {
            (Some(p), Some(best)) => epochs_done >= best + p,
            _ => false,
        }
    }

    /// Whether epoch `rec` beats the best so far under `select_by`.
    pub(crate) fn improves(&self, select_by: Selection, metric: f64, success: Option<f64>) -> bool {
        let lower_loss = self.best_val_loss.is_none_or(|b| metric < b);
        match (select_by, success, self.best_val_success) {
            (Selection::Success, Some(s), Some(b)) => s > b || (s == b && lower_loss),
            (Selection::Success, Some(_), None) => true,
            _ => lower_loss,
        }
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
    let (train_loader, val_loader) = loaders(cfg, &data)?;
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

    let epochs =
        EpochRunner { cfg, layout: &layout, loader: &train_loader, batches, window_m: data.window_m };
    let (epochs_done, stopped_early) =
        run_epochs(&epochs, &mut engine, val_loader.as_ref(), &mut st, &mut history, obs)?;

    let resumed_from = resume_from.as_ref().map(|c| c.meta.epoch);
    let mut outcome = TrainOutcome::before_test(&layout, &st, resumed_from, epochs_done, stopped_early);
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

/// The training loader (augmented, shuffled by the seed) and the validation one (the test part
/// when there is no validation part; none when neither has images).
fn loaders(cfg: &TrainConfig, data: &RunData) -> Result<(Loader<Item>, Option<Loader<Item>>)> {
    let (e, s, workers) = (&cfg.experiment, &cfg.experiment.schedule, cfg.runtime.workers);
    let train_maker = ItemMaker::new(e, ItemUse::Train)?;
    let val_maker = ItemMaker::new(e, ItemUse::Validate)?;
    let train = loader(&data.dataset, data.split.train.clone(), train_maker, s.batch, workers, e.seed);
    let val_indices =
        if data.split.val.is_empty() { data.split.test.clone() } else { data.split.val.clone() };
    let val =
        (!val_indices.is_empty()).then(|| loader(&data.dataset, val_indices, val_maker, s.batch, workers, 0));
    Ok((train, val))
}

impl TrainOutcome {
    /// The outcome of the epochs, before the final evaluation fills in `test`, `report` and
    /// `plots` and the wall time is taken.
    fn before_test(
        layout: &RunLayout,
        st: &State,
        resumed_from_epoch: Option<usize>,
        epochs_completed: usize,
        stopped_early: bool,
    ) -> Self {
        Self {
            run_dir: layout.root.clone(),
            best_checkpoint: layout.best(),
            last_checkpoint: layout.last(),
            epochs_completed,
            stopped_early,
            resumed_from_epoch,
            best_epoch: st.best_epoch,
            best_val_loss: st.best_val_loss,
            test: None,
            report: None,
            plots: Vec::new(),
            wall_s: 0.0,
        }
    }
}

/// The epochs from `st.start_epoch` on, each trained, validated, logged and saved, until the cap
/// or until `best` has not improved for the patience; gives the epochs done and whether
/// patience ended them.
fn run_epochs(
    epochs: &EpochRunner,
    engine: &mut Engine,
    val_loader: Option<&Loader<Item>>,
    st: &mut State,
    history: &mut Vec<EpochRecord>,
    obs: &mut dyn TrainObserver,
) -> Result<(usize, bool)> {
    let (cfg, layout) = (epochs.cfg, epochs.layout);
    let s = &cfg.experiment.schedule;
    let sweep = SweepConfig { top_n: cfg.experiment.top_n.max(1), ..SweepConfig::default() };
    let mut epochs_done = st.start_epoch;
    for epoch in st.start_epoch..s.epochs {
        if epoch >= s.stop_min_epochs.unwrap_or(0) && st.converged(s.stop_patience, epoch) {
            obs.on_message(&format!(
                "converged: no better `best` in the {} epochs since epoch {}",
                epoch - st.best_epoch.unwrap_or(0),
                st.best_epoch.unwrap_or(0)
            ));
            return Ok((epochs_done, true));
        }
        let t0 = Instant::now();
        let mut rec = epochs.train(engine, epoch, obs)?;
        if let Some(vl) = val_loader {
            validate(engine, cfg, vl, &sweep, &mut rec)?;
        }
        end_epoch(cfg, layout, engine, st, &mut rec)?;
        rec.epoch_s = t0.elapsed().as_secs_f64();
        save_epoch(epochs, engine, st, &rec)?;
        obs.on_epoch(&rec);
        history.push(rec);
        epochs_done = epoch + 1;
    }
    Ok((epochs_done, false))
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
