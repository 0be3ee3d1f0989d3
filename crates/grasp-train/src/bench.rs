//! `grasp bench-train`: training throughput (samples/s) of the paper net and GR-ConvNet at a given
//! size and batch, network only and with the data pipeline (crop, augmentation, labels, batching
//! in the loader's threads), fp32 and bf16 mixed precision, and the data pipeline alone.
use crate::config::{DatasetKind, SynthSpec, TrainConfig};
use crate::data::{input_tensor, loader, target_tensors, Item, ItemMaker, ItemUse};
use crate::engine::Engine;
use crate::error::{Result, TrainError};
use crate::synth_cache::ensure_synthetic;
use grasp_dataset::{CachedDataset, DatasetFormat};
use grasp_net::{ModelKind, Precision};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// GR-ConvNet's PyTorch training step at batch 8, 224 px, 2 threads, fp32 on this machine
/// (network only): 3.1 s, i.e. 2.6 samples/s (issue 7).
pub const ANCHOR_GRCONVNET_PYTORCH_SAMPLES_PER_S: f64 = 2.6;

#[derive(Clone, Debug)]
pub struct BenchTrainConfig {
    pub models: Vec<ModelKind>,
    pub precisions: Vec<Precision>,
    pub size: usize,
    pub batch: usize,
    /// Untimed steps first (allocator and oneDNN warm-up).
    pub warmup: usize,
    /// Timed steps per measurement.
    pub iters: usize,
    pub threads: Option<usize>,
    /// Loader worker threads (0 = one per core).
    pub workers: usize,
    /// A Cornell-layout folder for the data pipeline; default a small synthetic set in the
    /// system's temporary folder.
    pub data: Option<PathBuf>,
    pub synth_images: usize,
    pub seed: u64,
}

impl Default for BenchTrainConfig {
    fn default() -> Self {
        Self {
            models: vec![ModelKind::Paper, ModelKind::GrConvNet],
            precisions: vec![Precision::Fp32, Precision::Bf16],
            size: 224,
            batch: 8,
            warmup: 2,
            iters: 5,
            threads: None,
            workers: 0,
            data: None,
            synth_images: 24,
            seed: 0,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchTrainEntry {
    pub model: String,
    pub precision: String,
    /// Fixed batch already in memory: forward, loss, backward, Adam.
    pub network_samples_per_s: f64,
    pub network_step_ms_median: f64,
    /// CPU time of the process per network-only step (all threads), seconds: on a shared machine
    /// this is less disturbed by other load than the wall time.
    pub network_cpu_s_per_step: Option<f64>,
    /// The same steps fed by the loader (augmented crops, inputs and labels made in its threads).
    pub with_data_samples_per_s: f64,
    /// `with_data_samples_per_s` over the PyTorch GR-ConvNet anchor.
    pub vs_anchor: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchTrainReport {
    pub size: usize,
    pub batch: usize,
    pub threads: i32,
    pub workers: usize,
    pub iters: usize,
    pub data: String,
    pub entries: Vec<BenchTrainEntry>,
    /// The loader alone, per model (the label maps differ): samples/s.
    pub data_pipeline_samples_per_s: std::collections::BTreeMap<String, f64>,
    pub anchor_grconvnet_pytorch_fp32_samples_per_s: f64,
    /// bf16 with data over fp32 with data, per model.
    pub bf16_speedup: std::collections::BTreeMap<String, f64>,
}

/// User + system CPU seconds of this process so far (Linux `/proc/self/stat`).
pub fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit(')').next()?.split_whitespace().collect();
    let ticks = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // The kernel reports USER_HZ ticks, 100 per second on Linux.
    Some(ticks / 100.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The images the benchmarks train on: `cfg.data`, or a small synthetic set made once in the
/// system's temporary folder; preloaded so that reading files is not timed.
pub(crate) fn bench_dataset(cfg: &BenchTrainConfig) -> Result<(PathBuf, Arc<CachedDataset>)> {
    let dir = match &cfg.data {
        Some(p) => p.clone(),
        None => {
            let spec = SynthSpec {
                count: cfg.synth_images.max(cfg.batch),
                seed: cfg.seed,
                image_width_px: 640,
                objects: (1, 4),
                backdrop: false,
            };
            let dir = std::env::temp_dir().join("grasp-bench-train").join(spec.cache_key());
            ensure_synthetic(&dir, &spec)?;
            dir
        }
    };
    let dataset = Arc::new(CachedDataset::new(grasp_dataset::open(DatasetFormat::Cornell, &dir)?));
    dataset.preload()?;
    Ok((dir, dataset))
}

/// The training recipe of `model` (GR-ConvNet with its binary labels) at the benchmark's size and
/// batch.
pub(crate) fn model_config(cfg: &BenchTrainConfig, model: ModelKind) -> TrainConfig {
    let mut tc = TrainConfig::paper(DatasetKind::Cornell);
    tc.experiment.set_model_and_labels(model);
    tc.experiment.crop.size_px = cfg.size;
    tc.experiment.schedule.batch = cfg.batch;
    tc.runtime.workers = cfg.workers;
    tc.experiment.augment = grasp_dataset::AugmentConfig::strong();
    tc
}

/// A fresh CPU training engine for `tc`'s recipe at `precision` (learning rate 1e-4: the step's
/// cost does not depend on it).
pub(crate) fn bench_engine(tc: &TrainConfig, cfg: &BenchTrainConfig, precision: Precision) -> Result<Engine> {
    Engine::new(
        &tc.experiment.net,
        cfg.seed,
        tch::Device::Cpu,
        precision,
        tc.experiment.adam,
        1e-4,
        tc.experiment.loss,
    )
}

/// `model`'s recipe and the one fixed batch its network-only steps train on (the first of epoch
/// 0 of `dataset`, loaded from `dir`).
pub(crate) fn model_batch(
    cfg: &BenchTrainConfig,
    dataset: &Arc<CachedDataset>,
    dir: &std::path::Path,
    model: ModelKind,
) -> Result<(TrainConfig, tch::Tensor, Vec<grasp_net::ScaleTargets>)> {
    let tc = model_config(cfg, model);
    let maker = ItemMaker::new(&tc.experiment, ItemUse::Train)?;
    let n = grasp_dataset::Dataset::len(dataset.as_ref());
    let ld = loader(dataset, (0..n).collect(), maker, cfg.batch, tc.runtime.workers, cfg.seed);
    let (x, y) = first_batch(&ld, dir, cfg.batch)?;
    Ok((tc, x, y))
}

/// The first batch of `ld`'s epoch 0 as input and targets (an error when it is short).
pub(crate) fn first_batch(
    ld: &grasp_dataset::Loader<Item>,
    dir: &std::path::Path,
    batch: usize,
) -> Result<(tch::Tensor, Vec<grasp_net::ScaleTargets>)> {
    let items = ld.epoch(0).next().transpose()?.unwrap_or_default();
    if items.len() < batch {
        return Err(TrainError::Config(format!(
            "{}: {} images, fewer than a batch of {batch}",
            dir.display(),
            items.len(),
        )));
    }
    Ok((input_tensor(&items, tch::Device::Cpu), target_tensors(&items, tch::Device::Cpu)))
}

pub fn bench_train(cfg: &BenchTrainConfig) -> Result<BenchTrainReport> {
    if cfg.iters == 0 || cfg.batch == 0 {
        return Err(TrainError::Config("bench-train needs iters and batch of at least 1".into()));
    }
    if let Some(t) = cfg.threads {
        tch::set_num_threads(t.max(1) as i32);
    }
    let (dir, dataset) = bench_dataset(cfg)?;
    let n = grasp_dataset::Dataset::len(dataset.as_ref());
    let mut entries = Vec::new();
    let mut pipeline = std::collections::BTreeMap::new();
    let mut speedup = std::collections::BTreeMap::new();
    for &model in &cfg.models {
        let tc = model_config(cfg, model);
        let maker = ItemMaker::new(&tc.experiment, ItemUse::Train)?;
        let ld = loader(&dataset, (0..n).collect(), maker, cfg.batch, tc.runtime.workers, cfg.seed);
        // The data pipeline alone: as many batches as the timed steps use.
        let want = cfg.warmup + cfg.iters;
        let t = Instant::now();
        let mut samples = 0usize;
        let mut epoch = 0u64;
        let mut batches = 0usize;
        while batches < want {
            for b in ld.epoch(epoch) {
                samples += b?.len();
                batches += 1;
                if batches >= want {
                    break;
                }
            }
            epoch += 1;
        }
        pipeline.insert(model.to_string(), samples as f64 / t.elapsed().as_secs_f64());
        let mut with_data = std::collections::BTreeMap::new();
        for &precision in &cfg.precisions {
            let mut engine = bench_engine(&tc, cfg, precision)?;
            // Network only, on one fixed batch.
            let (x, y) = first_batch(&ld, &dir, cfg.batch)?;
            let mut times = Vec::new();
            let mut cpu_start = None;
            for i in 0..want {
                if i == cfg.warmup {
                    cpu_start = process_cpu_s();
                }
                let t = Instant::now();
                engine.step(&x, &y);
                if i >= cfg.warmup {
                    times.push(t.elapsed().as_secs_f64());
                }
            }
            let cpu_per_step = match (cpu_start, process_cpu_s()) {
                (Some(a), Some(b)) => Some((b - a) / cfg.iters as f64),
                _ => None,
            };
            let step_s = median(times);
            // With the loader feeding the steps.
            let mut done = 0usize;
            let mut timed_samples = 0usize;
            let mut epoch = 1u64;
            let mut started: Option<Instant> = None;
            while done < want {
                for b in ld.epoch(epoch) {
                    let items = b?;
                    if done == cfg.warmup {
                        started = Some(Instant::now());
                    }
                    let x = input_tensor(&items, tch::Device::Cpu);
                    let y = target_tensors(&items, tch::Device::Cpu);
                    engine.step(&x, &y);
                    if done >= cfg.warmup {
                        timed_samples += items.len();
                    }
                    done += 1;
                    if done >= want {
                        break;
                    }
                }
                epoch += 1;
            }
            let with = timed_samples as f64 / started.map_or(f64::NAN, |s| s.elapsed().as_secs_f64());
            with_data.insert(precision.name(), with);
            entries.push(BenchTrainEntry {
                model: model.to_string(),
                precision: precision.name().to_string(),
                network_samples_per_s: cfg.batch as f64 / step_s,
                network_step_ms_median: 1e3 * step_s,
                network_cpu_s_per_step: cpu_per_step,
                with_data_samples_per_s: with,
                vs_anchor: with / ANCHOR_GRCONVNET_PYTORCH_SAMPLES_PER_S,
            });
        }
        if let (Some(a), Some(b)) = (with_data.get("fp32"), with_data.get("bf16")) {
            speedup.insert(model.to_string(), b / a);
        }
    }
    Ok(BenchTrainReport {
        size: cfg.size,
        batch: cfg.batch,
        threads: tch::get_num_threads(),
        workers: cfg.workers,
        iters: cfg.iters,
        data: dir.display().to_string(),
        entries,
        data_pipeline_samples_per_s: pipeline,
        anchor_grconvnet_pytorch_fp32_samples_per_s: ANCHOR_GRCONVNET_PYTORCH_SAMPLES_PER_S,
        bf16_speedup: speedup,
    })
}
