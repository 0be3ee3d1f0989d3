//! Starting a run: a fresh one (config and empty log written, optional initial weights) or the
//! continuation of `checkpoints/last` (same configuration, weights, Adam moments, schedule, log).
use crate::checkpoint::{self, Checkpoint};
use crate::config::{Runtime, TrainConfig};
use crate::engine::Engine;
use crate::error::{Result, TrainError};
use crate::layout::RunLayout;
use crate::log::{self, EpochRecord};
use crate::train::{State, TrainObserver, TrainOptions};

/// The checkpoint to continue from: `last` when `--resume` finds one, `None` for a fresh run.
/// Refuses a resume with another configuration and a fresh run over an existing one.
pub(crate) fn checkpoint_to_resume(
    cfg: &TrainConfig,
    opts: &TrainOptions,
    layout: &RunLayout,
    obs: &mut dyn TrainObserver,
) -> Result<Option<Checkpoint>> {
    let last = layout.last();
    if opts.resume && last.is_file() {
        let ck = Checkpoint::open(&last)?;
        let diff = config_differences(&ck.meta.config, cfg);
        if !diff.is_empty() {
            return Err(TrainError::Config(format!(
                "--resume: {} was trained with another configuration (differs in: {}); use the same flags \
                 (only --epochs, --stop-patience, --threads, --workers, --precision may change) or another --out",
                last.display(),
                diff.join(", ")
            )));
        }
        return Ok(Some(ck));
    }
    if opts.resume {
        obs.on_message(&format!("--resume: no checkpoint at {}, starting a new run", last.display()));
    } else if last.is_file() {
        return Err(TrainError::Config(format!(
            "{} already holds a run (checkpoints/last.json); pass --resume to continue it or choose another --out",
            layout.root.display()
        )));
    }
    Ok(None)
}

/// Loads `ck` into `engine`; gives the training state and the log up to `ck`'s epoch (a log
/// written past it by a killed run is cut back).
pub(crate) fn restore(
    engine: &mut Engine,
    ck: &Checkpoint,
    layout: &RunLayout,
) -> Result<(State, Vec<EpochRecord>)> {
    checkpoint::load_weights(&mut engine.vs, &ck.weights)?;
    let opt = ck.optimizer.as_ref().ok_or_else(|| {
        TrainError::checkpoint(&ck.sidecar, "a `last` checkpoint without optimizer state cannot be resumed")
    })?;
    checkpoint::load_optimizer(&mut engine.adam, opt)?;
    let history = log::truncate(&layout.log(), ck.meta.epoch)?;
    let st = State {
        schedule: ck.meta.schedule.clone(),
        best_val_loss: ck.meta.best_val_loss,
        best_val_success: history
            .iter()
            .find(|r| Some(r.epoch) == ck.meta.best_epoch)
            .and_then(|r| r.val_success),
        best_epoch: ck.meta.best_epoch,
        start_epoch: ck.meta.epoch,
    };
    engine.adam.set_lr(st.schedule.lr);
    Ok((st, history))
}

/// A fresh run: the initial weights of `--init-from` (same network only), `config.json`, an
/// empty log.
pub(crate) fn start_fresh(
    cfg: &TrainConfig,
    engine: &mut Engine,
    layout: &RunLayout,
    obs: &mut dyn TrainObserver,
) -> Result<()> {
    if let Some(init) = &cfg.experiment.init_from {
        let ck = Checkpoint::open(init)?;
        if ck.meta.net != cfg.experiment.net {
            return Err(TrainError::Config(format!(
                "--init-from {}: its network ({:?}) is not the one to train ({:?})",
                ck.sidecar.display(),
                ck.meta.net,
                cfg.experiment.net
            )));
        }
        checkpoint::load_weights(&mut engine.vs, &ck.weights)?;
        obs.on_message(&format!("starting from the weights of {}", ck.sidecar.display()));
    }
    crate::fsutil::write_json(&layout.config(), cfg)?;
    crate::fsutil::write_bytes(&layout.log(), b"")
}

/// Fields of two configurations whose JSON differs (dotted paths of the file format), ignoring
/// those a resumed run may change: the budget and the runtime settings but the device (a run
/// resumes with the device it was trained on; precision, threads, workers and folder may change).
pub(crate) fn config_differences(a: &TrainConfig, b: &TrainConfig) -> Vec<String> {
    let norm = |c: &TrainConfig| {
        let mut experiment = c.experiment.clone();
        // The budget may grow or shrink: a resumed run trains on, or stops sooner.
        experiment.schedule.epochs = 0;
        experiment.schedule.stop_patience = None;
        experiment.schedule.stop_min_epochs = None;
        let runtime = Runtime { device: c.runtime.device, ..a.runtime.clone() };
        serde_json::to_value(TrainConfig { experiment, runtime }).unwrap_or_default()
    };
    let mut out = Vec::new();
    diff_values("", &norm(a), &norm(b), &mut out);
    out
}

fn diff_values(prefix: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    match (a, b) {
        (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => diff_values(&p, u, v, out),
                    _ => out.push(p),
                }
            }
        }
        _ if a != b => out.push(prefix.to_string()),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::config_differences;
    use crate::{DatasetKind, TrainConfig};

    #[test]
    fn a_resume_may_change_the_budget_and_the_runtime_but_not_the_experiment_or_device() {
        let a = TrainConfig::quick(DatasetKind::Synthetic);
        let mut b = a.clone();
        b.experiment.schedule.epochs += 5;
        b.experiment.schedule.stop_patience = Some(3);
        b.runtime.out = "elsewhere".into();
        b.runtime.threads = Some(7);
        b.runtime.workers = 3;
        b.runtime.precision = grasp_net::Precision::Bf16;
        b.runtime.final_eval = !a.runtime.final_eval;
        assert!(config_differences(&a, &b).is_empty(), "{:?}", config_differences(&a, &b));

        b.experiment.crop.size_px = 96;
        b.experiment.schedule.lr *= 2.0;
        b.runtime.device = grasp_infer::DeviceKind::Cuda(0);
        // Named as in the file (and the flags), not as in memory.
        assert_eq!(config_differences(&a, &b), ["device", "lr", "size"]);
    }
}
