//! One epoch of the training loop: its batches and optimiser steps ([`EpochRunner`]), then what
//! follows validation: the schedule's step, the choice of `best` ([`end_epoch`]), the log line
//! and the checkpoints ([`save_epoch`]).
use crate::checkpoint::{self, code_version, CheckpointMeta, FORMAT_VERSION};
use crate::config::{LrSchedule, TrainConfig};
use crate::data::{input_tensor, target_tensors, Item};
use crate::engine::{Engine, StepLoss};
use crate::error::{Result, TrainError};
use crate::layout::RunLayout;
use crate::log::{self, EpochRecord};
use crate::schedule::cosine_lr;
use crate::train::{BatchProgress, State, TrainObserver};
use grasp_infer::guard::panic_message;
use std::time::Instant;

/// One epoch's training batches: what the loop needs of the run to take its steps.
pub(crate) struct EpochRunner<'a> {
    pub(crate) cfg: &'a TrainConfig,
    pub(crate) layout: &'a RunLayout,
    pub(crate) loader: &'a grasp_dataset::Loader<Item>,
    pub(crate) batches: usize,
    /// The training window's side in metres, recorded in the checkpoints' crop where the data
    /// set's camera is known ([`crate::data::RunData::window_m`]).
    pub(crate) window_m: Option<f64>,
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
    pub(crate) fn train(
        &self,
        engine: &mut Engine,
        epoch: usize,
        obs: &mut dyn TrainObserver,
    ) -> Result<EpochRecord> {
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
pub(crate) fn end_epoch(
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
pub(crate) fn save_epoch(epochs: &EpochRunner, engine: &Engine, st: &State, rec: &EpochRecord) -> Result<()> {
    let (cfg, layout) = (epochs.cfg, epochs.layout);
    // The log first: a kill before `last` switches is cut back to `last`'s epoch on resume.
    log::append(&layout.log(), rec)?;
    let step = engine.adam.step_count();
    if rec.best {
        let m = meta(cfg, epochs.window_m, "best", rec.epoch, Some(rec), st, step);
        checkpoint::save(&layout.checkpoints(), "best", &engine.vs, None, m)?;
    }
    let m = meta(cfg, epochs.window_m, "last", rec.epoch, Some(rec), st, step);
    checkpoint::save(&layout.checkpoints(), "last", &engine.vs, Some(&engine.adam), m)?;
    Ok(())
}

fn meta(
    cfg: &TrainConfig,
    window_m: Option<f64>,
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
        crop: grasp_dataset::CropConfig { window_m, ..cfg.experiment.crop },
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
