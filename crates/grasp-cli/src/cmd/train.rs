//! `grasp train`: trains a model (library: `grasp_train::train_with`), with a progress bar, and
//! ends by printing where the model, the report and the plots are.
use super::net_args::NetSwitches;
use anyhow::{Context, Result};
use grasp_dataset::InputMode;
use grasp_labels::LabelMode;
use grasp_net::{ModelKind, PrecisionChoice};
use grasp_train::{
    BatchProgress, DatasetKind, DeviceKind, EpochRecord, LrSchedule, Preset, RunInfo, Selection, SplitKind,
    TrainObserver, TrainOptions,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

mod flags;
pub use flags::{config_from_args, parse_range};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Settings group: `paper` (section V-B: S = 224, 60 epochs, fp32) or `quick` (a useful
    /// model in about ten minutes on a 2-core CPU); the flags below override it.
    #[arg(long, default_value = "paper")]
    pub preset: Preset,
    #[arg(long, default_value = "synthetic")]
    pub dataset: DatasetKind,
    /// Data set folder (Cornell or Jacquard layout); for synthetic, where to write the generated set
    /// (default: generated once into $GRASP_CACHE/synth/, ~/.cache/grasp-rs/synth/, and shared).
    #[arg(long, value_name = "DIR")]
    pub path: Option<PathBuf>,
    #[arg(long)]
    pub model: Option<ModelKind>,
    /// Quality labels (paper net): ggt (this paper), binary (GG-CNN), gauss2d (Cao et al.).
    #[arg(long)]
    pub labels: Option<LabelMode>,
    #[command(flatten)]
    pub net: NetSwitches,
    #[arg(long)]
    pub input: Option<InputMode>,
    /// Network input side in pixels (a multiple of 4).
    #[arg(long)]
    pub size: Option<usize>,
    /// Side of the crop window in original pixels, resampled to --size (default: --size, 1:1).
    #[arg(long, value_name = "PX")]
    pub window: Option<f64>,
    /// The most epochs (the cap with --stop-patience).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Stop when `best` has not improved for N epochs (a budget by convergence).
    #[arg(long, value_name = "N")]
    pub stop_patience: Option<usize>,
    /// --stop-patience ends a run only once N epochs are done (with the cosine schedule: not
    /// while the learning rate is still high).
    #[arg(long, value_name = "N")]
    pub stop_min_epochs: Option<usize>,
    #[arg(long)]
    pub batch: Option<usize>,
    #[arg(long)]
    pub lr: Option<f64>,
    #[arg(long)]
    pub split: Option<SplitKind>,
    /// Fraction of the images (or objects) for training; the rest is the held-apart test part.
    #[arg(long)]
    pub train_fraction: Option<f64>,
    /// Fraction of the training part held out for validation (schedule and best checkpoint).
    #[arg(long)]
    pub val_fraction: Option<f64>,
    /// auto (bf16 where the CPU computes it natively or on CUDA, else fp32), fp32, or bf16 mixed
    /// precision (fp32 master weights).
    #[arg(long, default_value = "auto")]
    pub precision: PrecisionChoice,
    /// Learning-rate schedule: plateau (ReduceLROnPlateau, the paper's) or cosine (warm-up, then
    /// cosine decay every step).
    #[arg(long)]
    pub lr_schedule: Option<LrSchedule>,
    /// Fraction of the steps spent warming the learning rate up (cosine).
    #[arg(long, value_name = "F")]
    pub warmup_frac: Option<f64>,
    /// Lowest learning rate of the schedule.
    #[arg(long, value_name = "LR")]
    pub min_lr: Option<f64>,
    /// Epochs without a lower validation loss before plateau cuts the learning rate.
    #[arg(long, value_name = "N")]
    pub lr_patience: Option<usize>,
    /// Which epoch `best` keeps: loss (lowest validation loss) or success (highest validation success).
    #[arg(long)]
    pub select_by: Option<Selection>,
    /// Start from this checkpoint's weights (same network), e.g. a net pre-trained on synthetic scenes.
    #[arg(long, value_name = "CHECKPOINT")]
    pub init_from: Option<PathBuf>,
    /// Loss weight of the pixels inside grasp regions relative to the rest (1 = the paper's mean).
    #[arg(long, value_name = "W")]
    pub positive_weight: Option<f64>,
    /// Factor on the angle term of the loss (1 = the paper's equal weights).
    #[arg(long, value_name = "W")]
    pub angle_weight: Option<f64>,
    /// Angle classes as a classification: soft-target cross entropy inside grasp regions instead
    /// of smooth L1 on every pixel (`--angle-loss ce`), or the paper's smooth L1 (`l1`).
    #[arg(long, value_name = "l1|ce")]
    pub angle_loss: Option<String>,
    /// How the multi-scale loss weighs its scales: `equal` (1:1:1, the mean of per-scale means)
    /// or `pixels` (16:4:1 for S, S/2, S/4: the paper's eq. 15 sums over pixels).
    #[arg(long, value_name = "equal|pixels")]
    pub scale_loss: Option<grasp_net::ScaleWeights>,
    /// Augmentation: paper (shift, flip), anchors (quarter turns, zoom), strong (any angle, zoom
    /// 0.5-1, shift, flip), mild (any angle, zoom 0.85-1, shift, flip) or none.
    #[arg(long, value_name = "NAME")]
    pub augment: Option<String>,
    /// Objects per synthetic scene, `N` or `MIN-MAX` (default: the preset's, quick 1, paper 1-4).
    #[arg(long, value_name = "N|MIN-MAX")]
    pub synthetic_objects: Option<String>,
    #[arg(long, default_value = "cpu")]
    pub device: DeviceKind,
    /// libtorch threads (default: libtorch's choice).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Data loader threads (0 = one per core).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Seed of the weights' initialisation and the augmentation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of synthetic scenes (--dataset synthetic).
    #[arg(long, value_name = "N")]
    pub synthetic_count: Option<usize>,
    /// Seed of the synthetic scenes (default 0: the same data whatever --seed).
    #[arg(long, value_name = "S")]
    pub synthetic_seed: Option<u64>,
    /// Synthetic scenes with a finite table, the floor beyond it and sometimes a wall (`grasp
    /// synth --backdrop`), for the data set and for --extra-synthetic.
    #[arg(long)]
    pub synthetic_backdrop: bool,
    /// Add N synthetic scenes to the training part (e.g. to train on real Cornell plus synthetic).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub extra_synthetic: usize,
    /// Use only the first N images of the data set.
    #[arg(long, value_name = "N")]
    pub max_images: Option<usize>,
    /// Predictions per image that may match in the validation and test evaluations.
    #[arg(long, default_value_t = 1)]
    pub top_n: usize,
    /// Run folder (default runs/<preset>, or runs/<preset>-2, -3, ... when that one holds a run).
    #[arg(long, value_name = "runs/NAME")]
    pub out: Option<PathBuf>,
    /// k-fold cross-validation: train K models (OUT/fold-N), each tested on the images of one
    /// fold (whole objects with --split object), and print the pooled result over every image.
    /// Finished folds are reused, a killed one is resumed.
    #[arg(long, value_name = "K")]
    pub folds: Option<usize>,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Skip the final evaluation, report and plots.
    #[arg(long)]
    pub no_eval: bool,
    /// Print the outcome as one JSON object at the end.
    #[arg(long)]
    pub json: bool,
}

struct Bar {
    pb: Option<ProgressBar>,
    start_epoch: usize,
    batches: usize,
}

impl Bar {
    fn say(&self, line: &str) {
        match &self.pb {
            Some(pb) if !pb.is_hidden() => pb.println(line),
            _ => eprintln!("{line}"),
        }
    }
}

impl TrainObserver for Bar {
    fn on_start(&mut self, info: &RunInfo) {
        self.start_epoch = info.start_epoch;
        self.batches = info.batches_per_epoch;
        let total = (info.epochs.saturating_sub(info.start_epoch) * info.batches_per_epoch) as u64;
        let pb = ProgressBar::new(total);
        pb.set_style(
            ProgressStyle::with_template(
                "{msg} [{bar:30}] {pos}/{len} batches, {elapsed} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        self.say(&format!(
            "run {}: {} train / {} validation / {} test images, epochs {}..{}, {} batches per epoch",
            info.run_dir.display(),
            info.train_images,
            info.val_images,
            info.test_images,
            info.start_epoch + 1,
            info.epochs,
            info.batches_per_epoch
        ));
        self.pb = Some(pb);
    }

    fn on_batch(&mut self, p: &BatchProgress) {
        if let Some(pb) = &self.pb {
            pb.set_message(format!(
                "epoch {}/{} loss {:.4} (mean {:.4}) {:.1} samples/s",
                p.epoch, p.epochs, p.loss, p.epoch_loss, p.samples_per_s
            ));
            pb.set_position(((p.epoch - 1 - self.start_epoch) * self.batches + p.batch) as u64);
        }
    }

    fn on_epoch(&mut self, r: &EpochRecord) {
        self.say(&format!(
            "epoch {:>3}: lr {:.0e}  train loss {:.4}  val loss {}  val success {}  {:.1} samples/s  {:.0} s{}",
            r.epoch,
            r.lr,
            r.train_loss,
            r.val_loss.map_or("-".into(), |v| format!("{v:.4}")),
            r.val_success.map_or("-".into(), |v| format!("{:.1} %", 100.0 * v)),
            r.samples_per_s,
            r.epoch_s,
            if r.best { "  (best)" } else { "" }
        ));
    }

    fn on_message(&mut self, msg: &str) {
        self.say(msg);
    }
}

pub fn run(args: Args) -> Result<()> {
    let cfg = config_from_args(&args)?;
    let mut bar = Bar { pb: None, start_epoch: 0, batches: 0 };
    let decision = args.precision.resolve(cfg.runtime.device.device()?);
    bar.say(&format!("precision {} ({})", decision.precision.name(), decision.reason));
    if let Some(k) = args.folds {
        let result = grasp_train::cross_validate(&cfg, k, &mut bar);
        if let Some(pb) = &bar.pb {
            pb.finish_and_clear();
        }
        let cv = result.with_context(|| format!("cross-validating into {}", cfg.runtime.out.display()))?;
        return print_cv(&cv, args.json);
    }
    let result = grasp_train::train_with(&cfg, &TrainOptions { resume: args.resume }, &mut bar);
    if let Some(pb) = &bar.pb {
        pb.finish_and_clear();
    }
    let outcome = result.with_context(|| format!("training into {}", cfg.runtime.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&outcome)?);
        return Ok(());
    }
    // The sidecar names the weights file of the current generation.
    let weights = grasp_train::Checkpoint::open(&outcome.best_checkpoint)
        .map_or_else(|_| outcome.best_checkpoint.clone(), |c| c.weights);
    println!(
        "trained {} epochs{} in {:.0} s into {}",
        outcome.epochs_completed,
        if outcome.stopped_early { " (converged: stopped by --stop-patience)" } else { "" },
        outcome.wall_s,
        outcome.run_dir.display()
    );
    if let (Some(e), Some(l)) = (outcome.best_epoch, outcome.best_val_loss) {
        println!("best epoch {e} (validation loss {l:.4})");
    }
    println!("model:   {} (sidecar {})", weights.display(), outcome.best_checkpoint.display());
    println!("resume:  {}", outcome.last_checkpoint.display());
    if let Some(t) = &outcome.test {
        println!(
            "test:    {} images ({}): success {:.1} % (Jaccard 0.25 / 30 deg), at Jaccard 0.40: {}",
            t.summary.images,
            t.split,
            100.0 * t.summary.success_rate,
            t.summary.jaccard_sweep.get("0.40").map_or("-".into(), |v| format!("{:.1} %", 100.0 * v))
        );
    }
    if let Some(r) = &outcome.report {
        println!("report:  {}", r.display());
    }
    for p in &outcome.plots {
        println!("plot:    {}", p.display());
    }
    Ok(())
}

fn print_cv(cv: &grasp_train::CvOutcome, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(cv)?);
        return Ok(());
    }
    for f in &cv.per_fold {
        println!(
            "fold {}: {} test images, success {:.1} % ({})",
            f.fold + 1,
            f.test_images,
            100.0 * f.success_rate,
            f.run_dir.display()
        );
    }
    let at = |k: &str| cv.jaccard_sweep.get(k).map_or("-".into(), |v| format!("{:.1} %", 100.0 * v));
    println!(
        "cross-validated ({} folds, {}-wise, every image tested once): {} images, success {:.1} % \
         (J > 0.25 / 30 deg), J > 0.40: {}; folds {:.1} +- {:.1} %; {:.0} s",
        cv.folds,
        cv.split,
        cv.images,
        100.0 * cv.success_rate,
        at("0.40"),
        100.0 * cv.fold_mean,
        100.0 * cv.fold_std,
        cv.wall_s
    );
    Ok(())
}
