//! How `grasp train`'s flags become a [`TrainConfig`]: the preset's values, each flag given
//! replacing one, part by part (network and labels, schedule, data, loss, runtime).
use super::Args;
use anyhow::{Context, Result};
use grasp_train::{Preset, TrainConfig};
use std::path::PathBuf;

fn default_out(preset: Preset) -> PathBuf {
    let base = PathBuf::from("runs").join(preset.name());
    let taken =
        |p: &PathBuf| p.join("checkpoints").join("last.json").exists() || p.join("config.json").exists();
    if !taken(&base) {
        return base;
    }
    (2..)
        .map(|i| PathBuf::from("runs").join(format!("{}-{i}", preset.name())))
        .find(|p| !taken(p))
        .unwrap_or(base)
}

/// `N` or `MIN-MAX` with 1 <= MIN <= MAX <= 8.
pub fn parse_range(text: &str) -> Result<(usize, usize)> {
    let (lo, hi) = text.split_once('-').unwrap_or((text, text));
    let (lo, hi): (usize, usize) = (lo.trim().parse()?, hi.trim().parse()?);
    anyhow::ensure!(1 <= lo && lo <= hi && hi <= 8, "expected N or MIN-MAX with 1 <= MIN <= MAX <= 8");
    Ok((lo, hi))
}

/// `Some(v)` replaces the preset's value.
fn set<T>(slot: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *slot = v;
    }
}

pub fn config_from_args(a: &Args) -> Result<TrainConfig> {
    let mut c = TrainConfig::preset(a.preset, a.dataset);
    set_net_and_labels(a, &mut c.experiment)?;
    set_schedule(a, &mut c.experiment.schedule)?;
    set_data(a, &mut c.experiment.data)?;
    let e = &mut c.experiment;
    set(&mut e.crop.size_px, a.size);
    if a.window.is_some() {
        e.crop.window_px = a.window;
    }
    if a.init_from.is_some() {
        e.init_from = a.init_from.clone();
    }
    set_loss(a, &mut e.loss)?;
    if let Some(name) = &a.augment {
        e.augment = grasp_dataset::AugmentConfig::named(name).with_context(|| {
            format!("--augment {name:?}: expected one of {}", grasp_dataset::AugmentConfig::NAMES.join(", "))
        })?;
    }
    e.seed = a.seed;
    e.top_n = a.top_n.max(1);
    let r = &mut c.runtime;
    r.device = a.device;
    r.precision = a.precision.resolve(r.device.device()?).precision;
    r.threads = a.threads;
    set(&mut r.workers, a.workers);
    r.final_eval = !a.no_eval;
    r.out = match &a.out {
        Some(o) => o.clone(),
        None if a.resume => PathBuf::from("runs").join(a.preset.name()),
        None => default_out(a.preset),
    };
    c.validate()?;
    Ok(c)
}

/// The input first (a model keeps its channels), the model, then `--labels` over the model's own.
fn set_net_and_labels(a: &Args, e: &mut grasp_train::Experiment) -> Result<()> {
    if let Some(i) = a.input {
        e.set_input(i);
    }
    if let Some(m) = a.model {
        e.set_model_and_labels(m);
    }
    set(&mut e.labels, a.labels);
    a.net.apply(&mut e.net)
}

fn set_schedule(a: &Args, s: &mut grasp_train::Schedule) -> Result<()> {
    set(&mut s.epochs, a.epochs);
    if a.stop_patience.is_some() {
        s.stop_patience = a.stop_patience;
    }
    if a.stop_min_epochs.is_some() {
        s.stop_min_epochs = a.stop_min_epochs;
    }
    set(&mut s.batch, a.batch);
    set(&mut s.lr, a.lr);
    set(&mut s.lr_schedule, a.lr_schedule);
    if let Some(v) = a.warmup_frac {
        anyhow::ensure!((0.0..1.0).contains(&v), "--warmup-frac must be in [0, 1), got {v}");
        s.warmup_frac = v;
    }
    set(&mut s.min_lr, a.min_lr);
    set(&mut s.lr_patience, a.lr_patience);
    set(&mut s.select_by, a.select_by);
    Ok(())
}

fn set_data(a: &Args, d: &mut grasp_train::DataConfig) -> Result<()> {
    set(&mut d.split, a.split);
    set(&mut d.train_fraction, a.train_fraction);
    set(&mut d.val_fraction, a.val_fraction);
    if let Some(text) = &a.synthetic_objects {
        d.synth.objects = parse_range(text).with_context(|| format!("--synthetic-objects {text:?}"))?;
    }
    d.path = a.path.clone();
    set(&mut d.synth.count, a.synthetic_count);
    set(&mut d.synth.seed, a.synthetic_seed);
    d.synth.backdrop |= a.synthetic_backdrop;
    d.extra_synthetic = a.extra_synthetic;
    d.max_images = a.max_images;
    Ok(())
}

fn set_loss(a: &Args, l: &mut grasp_net::LossConfig) -> Result<()> {
    if let Some(v) = a.positive_weight {
        anyhow::ensure!(v.is_finite() && v > 0.0, "--positive-weight must be a positive number, got {v}");
        l.positive_weight = v;
    }
    if let Some(v) = a.angle_weight {
        anyhow::ensure!(v.is_finite() && v > 0.0, "--angle-weight must be a positive number, got {v}");
        l.angle_weight = v;
    }
    match a.angle_loss.as_deref() {
        None => {}
        Some("ce") => l.angle_ce = true,
        Some("l1") => l.angle_ce = false,
        Some(other) => anyhow::bail!("--angle-loss {other:?}: expected l1 or ce"),
    }
    set(&mut l.scale_weights, a.scale_loss);
    Ok(())
}
