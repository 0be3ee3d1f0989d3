//! Evaluation of a trained network on a data set with the rectangle metric of `grasp-metrics`
//! (every threshold of both sweeps in one pass), and the timing per image.
use crate::checkpoint::{code_version, Checkpoint};
use crate::config::{DataConfig, DatasetKind, SplitKind, SynthSpec};
use crate::data::Item;
use crate::data::{held_apart, loader, ItemMaker, ItemUse};
use crate::error::{Result, TrainError};
use grasp_core::Grasp;
use grasp_dataset::CropTransform;
use grasp_dataset::{CachedDataset, Dataset, DatasetFormat};
use grasp_infer::{Predictor, WindowChoice};
use grasp_metrics::{EvalSummary, Evaluator, ImageRecord, SweepConfig};
use grasp_net::Precision;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use tch::Device;

/// What `grasp eval --json` prints: the metric summary's keys at the top level (`images`,
/// `success_rate`, `jaccard_sweep`, `angle_sweep`, `center_on_object_rate`, ...) and the context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    #[serde(flatten)]
    pub summary: EvalSummary,
    /// Network forward pass and decoding, per image (data loading excluded), at `batch`.
    pub ms_per_image: f64,
    pub batch: usize,
    pub model: String,
    pub precision: String,
    pub device: String,
    pub threads: i32,
    pub dataset: String,
    pub data_path: Option<String>,
    /// `all`, or the held-apart part of an `image` / `object` split.
    pub split: String,
    pub checkpoint: Option<String>,
    pub code_version: String,
    /// The decoder's peak threshold used (blurred quality must exceed it); absent in reports
    /// written before it was recorded.
    #[serde(default)]
    pub peak_threshold: Option<f32>,
    /// Side of the test-time crop window in original pixels (resampled to the net's input);
    /// absent in reports written before it was recorded (and left out of them when rewritten).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_px: Option<f64>,
    /// `--window auto`: the window's side on the table (metres) and the focal length (pixels)
    /// each image's window was computed from (then `window_px` is absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_px: Option<f64>,
}

#[derive(Clone, Debug)]
pub struct EvalOptions {
    pub sweep: SweepConfig,
    /// Images per forward pass (1 gives the latency a robot sees).
    pub batch: usize,
    pub workers: usize,
    /// Overrides the checkpoint's decoder threshold in [`evaluate_checkpoint`]: a peak of the
    /// blurred quality map must exceed it. [`BEST_GUESS_THRESHOLD`] keeps the best peak of every
    /// image however weak, so every image gets a grasp.
    pub peak_threshold: Option<f32>,
    /// Overrides the checkpoint's test-time crop window in [`evaluate_checkpoint`]
    /// ([`Predictor::choose_window`]; a metric window on a generated synthetic set takes the
    /// generator's focal length unless it names one).
    pub window: WindowChoice,
}

/// A peak threshold below any quality a (linear-headed) network outputs.
pub const BEST_GUESS_THRESHOLD: f32 = f32::MIN;

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            sweep: SweepConfig::default(),
            batch: 1,
            workers: 0,
            peak_threshold: None,
            window: WindowChoice::Checkpoint,
        }
    }
}

/// The report and every image's record.
#[derive(Clone, Debug)]
pub struct EvalOutcome {
    pub report: EvalReport,
    pub records: Vec<ImageRecord>,
}

/// Evaluates `predictor` on the images `indices` of `dataset`. `maker_cfg` supplies the crop
/// and input settings (a checkpoint's training configuration).
pub fn evaluate(
    predictor: &Predictor,
    maker_cfg: &crate::TrainConfig,
    dataset: &Arc<CachedDataset>,
    indices: Vec<usize>,
    opts: &EvalOptions,
) -> Result<EvalOutcome> {
    // The predictor's crop: the test crop it was built for, which may differ from training's.
    let mut experiment = maker_cfg.experiment.clone();
    experiment.crop = predictor.crop;
    let maker = ItemMaker::new(&experiment, ItemUse::Evaluate)?;
    let ld = loader(dataset, indices, maker, opts.batch.max(1), opts.workers, 0);
    let mut evaluator = Evaluator::try_new(opts.sweep.clone())?;
    let mut busy_s = 0.0;
    let mut images = 0usize;
    for batch in ld.epoch(0) {
        let items = batch?;
        let t = Instant::now();
        let preds = predict_items(predictor, &items)?;
        busy_s += t.elapsed().as_secs_f64();
        images += items.len();
        for (item, p) in items.iter().zip(&preds) {
            evaluator.add_image(&item.id, p, &item.gts, item.mask.as_ref().map(|m| m.view()));
        }
    }
    let report = EvalReport {
        summary: evaluator.summary(),
        ms_per_image: if images == 0 { 0.0 } else { 1e3 * busy_s / images as f64 },
        batch: opts.batch.max(1),
        model: predictor.net.model.to_string(),
        precision: predictor.precision.name().to_string(),
        device: format!("{:?}", predictor.device),
        threads: tch::get_num_threads(),
        dataset: String::new(),
        data_path: None,
        split: "all".into(),
        checkpoint: None,
        code_version: code_version(),
        peak_threshold: Some(predictor.decode.threshold),
        window_px: predictor.crop.focal_px.is_none().then(|| predictor.crop.window()),
        window_m: predictor.crop.focal_px.and(predictor.crop.window_m),
        focal_px: predictor.crop.focal_px,
    };
    Ok(EvalOutcome { report, records: evaluator.records().to_vec() })
}

/// `grasp eval` as a function.
#[derive(Clone, Debug)]
pub struct EvalRequest {
    pub checkpoint: PathBuf,
    pub dataset: DatasetKind,
    /// Data set folder; for `synthetic` without a path, the set the checkpoint was trained on.
    pub path: Option<PathBuf>,
    /// `None`: every image. `Some(kind)`: the held-apart part of that split, with the fraction
    /// and seed the checkpoint was trained with.
    pub split: Option<SplitKind>,
    pub top_n: usize,
    pub precision: Precision,
    pub device: Device,
    pub options: EvalOptions,
}

/// A checkpoint's predictor (with the request's overrides) and the images it is evaluated on.
pub struct EvalSetup {
    pub ckpt: Checkpoint,
    pub predictor: Predictor,
    pub dataset: Arc<CachedDataset>,
    /// Dataset indices to evaluate: every image, or the held-apart part of `req.split`.
    pub indices: Vec<usize>,
    pub path: PathBuf,
}

/// Opens the checkpoint and the data set of `req` (one home for [`evaluate_checkpoint`] and
/// [`crate::calibrate`]).
pub fn open_eval(req: &EvalRequest) -> Result<EvalSetup> {
    let ckpt = Checkpoint::open(&req.checkpoint)?;
    let mut predictor = Predictor::from_checkpoint(&ckpt.model, req.device, req.precision)?;
    predictor.set_top_n(req.top_n);
    if let Some(t) = req.options.peak_threshold {
        predictor.decode.threshold = t;
    }
    let path = match (&req.path, req.dataset) {
        (Some(p), _) => p.clone(),
        (None, DatasetKind::Synthetic) => synthetic_dir_of(&ckpt)?,
        (None, d) => return Err(TrainError::Config(format!("--dataset {d} needs --path DIR"))),
    };
    // A generated set names its camera (read only when asked for); real data sets come without
    // intrinsics.
    let camera_focal_px = match (req.options.window, req.dataset) {
        (WindowChoice::Metric { focal_px: None, .. }, DatasetKind::Synthetic) => {
            grasp_dataset::synth::read_config(&path)?.map(|c| c.camera().f_px)
        }
        _ => None,
    };
    predictor.choose_window(req.options.window, camera_focal_px)?;
    let format = match req.dataset {
        DatasetKind::Jacquard => DatasetFormat::Jacquard,
        _ => DatasetFormat::Cornell,
    };
    let ds = grasp_dataset::open(format, &path)?;
    let cfg = &ckpt.meta.config;
    let indices = match req.split {
        None => (0..ds.len()).collect(),
        // The run's own held-apart images: its test fold under cross-validation.
        Some(kind) => held_apart(ds.as_ref(), &DataConfig { split: kind, ..cfg.experiment.data.clone() }).1,
    };
    if indices.is_empty() {
        return Err(TrainError::Config(format!("{}: no images to evaluate", path.display())));
    }
    Ok(EvalSetup { ckpt, predictor, dataset: Arc::new(CachedDataset::new(ds)), indices, path })
}

impl EvalSetup {
    /// Evaluates the predictor on the images and fills in the report's context fields.
    pub fn evaluate(&self, req: &EvalRequest) -> Result<EvalOutcome> {
        let mut opts = req.options.clone();
        opts.sweep.top_n = req.top_n.max(1);
        let cfg = &self.ckpt.meta.config;
        let mut out = evaluate(&self.predictor, cfg, &self.dataset, self.indices.clone(), &opts)?;
        out.report.dataset = req.dataset.to_string();
        out.report.data_path = Some(self.path.display().to_string());
        out.report.split = req.split.map_or("all".into(), |s| format!("{s}-wise held-apart part"));
        out.report.checkpoint = Some(self.ckpt.sidecar.display().to_string());
        Ok(out)
    }
}

/// Opens the checkpoint and the data set and evaluates; fills in the context fields.
pub fn evaluate_checkpoint(req: &EvalRequest) -> Result<(EvalOutcome, Checkpoint)> {
    let setup = open_eval(req)?;
    let out = setup.evaluate(req)?;
    Ok((out, setup.ckpt))
}

/// Where the synthetic set of a checkpoint's run is ([`crate::data::primary_dir`]). A default
/// set that has gone (the cache cleared, the checkpoint copied to another machine) is generated
/// again: it is deterministic in its seed. A `--path` the run gave must still be there.
fn synthetic_dir_of(ckpt: &Checkpoint) -> Result<PathBuf> {
    let cfg = &ckpt.meta.config;
    let data = &cfg.experiment.data;
    let gone = |what: String| {
        TrainError::Config(format!("--dataset synthetic: {what}; give --path DIR (e.g. from `grasp synth`)"))
    };
    if data.dataset != DatasetKind::Synthetic {
        return Err(gone(format!("the checkpoint was trained on {} data", data.dataset)));
    }
    let run = crate::layout::RunLayout::of_checkpoint(&ckpt.sidecar)
        .map_or_else(|| cfg.runtime.out.clone(), |l| l.root);
    let dir = crate::data::primary_dir(data, &run).ok_or_else(|| gone("no data folder".into()))?;
    match data.path {
        Some(_) if !dir.is_dir() => {
            Err(gone(format!("the checkpoint's synthetic set {} is gone", dir.display())))
        }
        Some(_) => Ok(dir),
        None => crate::synth_cache::ensure_synthetic(&dir, &data.synth),
    }
}

/// A fresh synthetic set for evaluation (never seen in training when the seed differs).
pub fn synthetic_eval_set(dir: &Path, spec: &SynthSpec) -> Result<Box<dyn Dataset>> {
    crate::synth_cache::ensure_synthetic(dir, spec)?;
    Ok(grasp_dataset::open(DatasetFormat::Cornell, dir)?)
}

/// Grasps (original pixels) of prepared items, batched as given.
pub fn predict_items(predictor: &Predictor, items: &[Item]) -> Result<Vec<Vec<Grasp>>> {
    let x = crate::data::input_tensor(items, predictor.device);
    let transforms: Vec<&CropTransform> = items.iter().map(|it| &it.transform).collect();
    Ok(predictor.predict_batch(&x, &transforms)?)
}

/// The weights of a training var store with the run's crop, input and decoding settings.
pub fn training_predictor(
    vs: &tch::nn::VarStore,
    cfg: &crate::TrainConfig,
    device: Device,
    precision: Precision,
) -> Result<Predictor> {
    Ok(Predictor::new(
        vs,
        &cfg.experiment.net,
        cfg.experiment.crop,
        cfg.experiment.input()?,
        cfg.experiment.decode_config(),
        device,
        precision,
    )?)
}
