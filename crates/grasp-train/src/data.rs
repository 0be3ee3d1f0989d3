//! From a [`DataConfig`] to loaders of network inputs and label tensors: opening (or generating)
//! the data set, the train / validation / test split, the per-sample work done in the loader's
//! worker threads (crop, augmentation, input tensor, label maps) and batching into tensors.
use crate::config::{DataConfig, DatasetKind, Experiment, SplitKind, SynthSpec, TrainConfig};
use crate::error::{Result, TrainError};
use crate::synth_cache::{default_synthetic_dir, ensure_synthetic};
use grasp_core::GraspRect;
use grasp_dataset::{
    augmented_crop_with_mask, test_crop_with_mask, write_input, CachedDataset, CachedSample, ConcatDataset,
    CropTransform, Dataset, DatasetFormat, InputMode, Loader, LoaderConfig, TruncatedDataset,
};
use grasp_labels::{encode, encode_regression, GraspMaps, RegressionMaps};
use grasp_net::{AngleHead, ScaleTargets};
use ndarray::{Array2, Array3};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tch::{Device, Tensor};

/// Where the primary data set of a run in `run_root` is: its `--path`, else for synthetic data
/// [`crate::synth_cache::default_synthetic_dir`]. The one home of that rule for training and evaluation.
pub fn primary_dir(data: &DataConfig, run_root: &Path) -> Option<PathBuf> {
    match (&data.path, data.dataset) {
        (Some(p), _) => Some(p.clone()),
        (None, DatasetKind::Synthetic) => Some(default_synthetic_dir(&run_root.join("data"), &data.synth)),
        (None, _) => None,
    }
}

/// Opens the configured data set of a run in `run_root` ([`primary_dir`]); synthetic sets are
/// generated first.
pub fn open_primary(data: &DataConfig, run_root: &Path) -> Result<Box<dyn Dataset>> {
    let dir = primary_dir(data, run_root)
        .ok_or_else(|| TrainError::Config(format!("--dataset {} needs --path DIR", data.dataset)))?;
    let ds: Box<dyn Dataset> = match data.dataset {
        DatasetKind::Synthetic => {
            ensure_synthetic(&dir, &data.synth)?;
            grasp_dataset::open(DatasetFormat::Cornell, &dir)?
        }
        DatasetKind::Cornell => grasp_dataset::open(DatasetFormat::Cornell, &dir)?,
        DatasetKind::Jacquard => grasp_dataset::open(DatasetFormat::Jacquard, &dir)?,
    };
    Ok(match data.max_images {
        Some(m) if m < ds.len() => Box::new(TruncatedDataset::new(ds, m)),
        _ => ds,
    })
}

/// Indices into the combined data set (primary first, then the extra synthetic scenes).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    pub train: Vec<usize>,
    pub val: Vec<usize>,
    pub test: Vec<usize>,
}

/// The held-apart test part of `ds` for `kind` (`train_fraction` of the images or objects train).
pub fn test_split(
    ds: &dyn Dataset,
    kind: SplitKind,
    train_fraction: f64,
    seed: u64,
) -> (Vec<usize>, Vec<usize>) {
    match kind {
        SplitKind::Image => grasp_dataset::split::image_wise(ds.len(), train_fraction, seed),
        SplitKind::Object => grasp_dataset::split::object_wise(ds, train_fraction, seed),
    }
}

/// (training and validation, test) of the primary set: the test fold of `data.fold`, else the
/// `train_fraction` split. The one home of that rule for training and `grasp eval --split`.
pub fn held_apart(primary: &dyn Dataset, data: &DataConfig) -> (Vec<usize>, Vec<usize>) {
    match data.fold {
        Some(f) => grasp_dataset::split::k_fold(
            primary,
            f.count,
            f.index,
            data.split == SplitKind::Object,
            data.split_seed,
        ),
        None => test_split(primary, data.split, data.train_fraction, data.split_seed),
    }
}

/// Train / validation / test of the primary set; validation is drawn image-wise from the
/// training part. With `train_fraction` 1 there is no test part, and validation doubles as it.
pub fn make_split(primary: &dyn Dataset, data: &DataConfig) -> Split {
    let (train_all, test) = held_apart(primary, data);
    let mut shuffled = train_all.clone();
    shuffled.shuffle(&mut ChaCha8Rng::seed_from_u64(data.split_seed ^ 0x5A11_DA7E));
    let n_val = if data.val_fraction > 0.0 && train_all.len() > 1 {
        ((train_all.len() as f64 * data.val_fraction).round() as usize).clamp(1, train_all.len() - 1)
    } else {
        0
    };
    let mut val: Vec<usize> = shuffled[..n_val].to_vec();
    let mut train: Vec<usize> = shuffled[n_val..].to_vec();
    val.sort_unstable();
    train.sort_unstable();
    Split { train, val, test }
}

/// The data of a run: one cached data set holding the primary images and the extra synthetic
/// ones, and the split.
pub struct RunData {
    pub dataset: Arc<CachedDataset>,
    pub split: Split,
    pub primary_len: usize,
    /// The crop window's side in metres on the table, where the primary set's camera is known:
    /// a generated synthetic set records it ([`grasp_dataset::synth::read_config`]).
    pub window_m: Option<f64>,
}

impl std::fmt::Debug for RunData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunData").field("split", &self.split).field("primary_len", &self.primary_len).finish()
    }
}

pub fn prepare(cfg: &TrainConfig, run_root: &Path) -> Result<RunData> {
    let primary = open_primary(&cfg.experiment.data, run_root)?;
    let window_m = training_window_m(cfg, run_root);
    let primary_len = primary.len();
    if primary_len == 0 {
        return Err(TrainError::Config("the data set has no images".into()));
    }
    let mut split = make_split(primary.as_ref(), &cfg.experiment.data);
    let combined: Box<dyn Dataset> = if cfg.experiment.data.extra_synthetic > 0 {
        let spec = SynthSpec {
            count: cfg.experiment.data.extra_synthetic,
            seed: cfg.experiment.data.synth.seed.wrapping_add(1_000_003),
            image_width_px: cfg.experiment.data.synth.image_width_px,
            objects: cfg.experiment.data.synth.objects,
            backdrop: cfg.experiment.data.synth.backdrop,
        };
        let dir = default_synthetic_dir(&run_root.join("data-extra").join(spec.cache_key()), &spec);
        ensure_synthetic(&dir, &spec)?;
        let extra = grasp_dataset::open(DatasetFormat::Cornell, &dir)?;
        split.train.extend(primary_len..primary_len + extra.len());
        Box::new(ConcatDataset::new(primary, extra, "synthetic/"))
    } else {
        primary
    };
    if split.train.is_empty() {
        return Err(TrainError::Config("the split leaves no training images".into()));
    }
    Ok(RunData { dataset: Arc::new(CachedDataset::new(combined)), split, primary_len, window_m })
}

/// The training window in metres: for a synthetic primary set, from the camera its settings
/// file names; `None` for real data (no intrinsics come with Cornell or Jacquard).
fn training_window_m(cfg: &TrainConfig, run_root: &Path) -> Option<f64> {
    let data = &cfg.experiment.data;
    if data.dataset != DatasetKind::Synthetic {
        return None;
    }
    let dir = primary_dir(data, run_root)?;
    let window_px = cfg.experiment.crop.window();
    // The record is an extra: a settings file this version cannot read (written by an older
    // generator) leaves the camera unknown rather than stopping the run.
    grasp_dataset::synth::read_config(&dir).ok().flatten().map(|c| c.window_m(window_px))
}

/// Label maps of one sample, in the representation the network's heads need.
#[derive(Clone, Debug)]
pub enum Targets {
    Classes(GraspMaps),
    Regression(Vec<RegressionMaps>),
    /// Not rendered (evaluation without a loss).
    None,
}

/// What a loader worker makes of one sample.
#[derive(Clone, Debug)]
pub struct Item {
    /// `C x S x S`.
    pub input: Array3<f32>,
    pub targets: Targets,
    pub id: String,
    pub transform: CropTransform,
    /// Ground truth in original pixels and the object mask, for evaluation items only.
    pub gts: Vec<GraspRect>,
    pub mask: Option<Array2<bool>>,
}

/// Per-sample work, shared by training, validation and benchmarks.
#[derive(Clone, Debug)]
pub struct ItemMaker {
    experiment: Experiment,
    input: InputMode,
    /// Random augmentation (training) or the test crop (evaluation).
    augment: bool,
    /// Carry ground truth and mask for evaluation.
    for_eval: bool,
    /// Render the label maps (for a loss).
    with_targets: bool,
}

/// What an [`ItemMaker`] makes: training items (augmented, with label maps), validation items
/// (test crop, label maps and ground truth), or evaluation items (test crop and ground truth).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ItemUse {
    Train,
    Validate,
    Evaluate,
}

impl ItemMaker {
    pub fn new(experiment: &Experiment, usage: ItemUse) -> Result<Self> {
        Ok(Self {
            experiment: experiment.clone(),
            input: experiment.input()?,
            augment: usage == ItemUse::Train,
            for_eval: usage != ItemUse::Train,
            with_targets: usage != ItemUse::Evaluate,
        })
    }

    pub fn make(&self, c: &CachedSample, rng: &mut ChaCha8Rng) -> Item {
        let crop = self.experiment.crop;
        let cropped = if self.augment {
            augmented_crop_with_mask(&c.sample, &c.mask, &crop, &self.experiment.augment, rng)
        } else {
            test_crop_with_mask(&c.sample, &c.mask, &crop)
        };
        let mut input = Array3::<f32>::zeros((self.input.channels(), crop.size_px, crop.size_px));
        write_input(&cropped, self.input, input.view_mut());
        let enc = self.experiment.encode_config();
        let targets = match (self.with_targets, self.experiment.net.angle_head()) {
            (false, _) => Targets::None,
            (true, AngleHead::Classes) => Targets::Classes(encode(&cropped.positives, &enc)),
            (true, AngleHead::CosSin) => Targets::Regression(encode_regression(&cropped.positives, &enc)),
        };
        let (gts, mask) = if self.for_eval {
            (c.sample.positives.clone(), Some(c.mask.clone()))
        } else {
            (Vec::new(), None)
        };
        Item { input, targets, id: c.sample.id.clone(), transform: cropped.transform, gts, mask }
    }
}

pub fn loader(
    dataset: &Arc<CachedDataset>,
    indices: Vec<usize>,
    maker: ItemMaker,
    batch: usize,
    workers: usize,
    seed: u64,
) -> Loader<Item> {
    let augment = maker.augment;
    let lc = LoaderConfig {
        batch_size: batch,
        workers,
        prefetch_batches: 4,
        shuffle: augment,
        drop_last: false,
        seed,
    };
    Loader::new(Arc::clone(dataset), indices, lc, move |c, rng| maker.make(c, rng))
}

fn stack2(maps: &[&Array2<f32>]) -> Tensor {
    let (h, w) = maps[0].dim();
    let mut flat = Vec::with_capacity(maps.len() * h * w);
    for m in maps {
        flat.extend(m.iter().copied());
    }
    Tensor::from_slice(&flat).view([maps.len() as i64, 1, h as i64, w as i64])
}

fn stack3(maps: &[&Array3<f32>]) -> Tensor {
    let (k, h, w) = maps[0].dim();
    let mut flat = Vec::with_capacity(maps.len() * k * h * w);
    for m in maps {
        flat.extend(m.iter().copied());
    }
    Tensor::from_slice(&flat).view([maps.len() as i64, k as i64, h as i64, w as i64])
}

/// `[B, C, S, S]` inputs on `device`.
pub fn input_tensor(items: &[Item], device: Device) -> Tensor {
    grasp_infer::input_tensor(items.iter().map(|it| &it.input), device)
}

/// Label tensors per scale (0 = S) on `device` (none for items made without targets).
pub fn target_tensors(items: &[Item], device: Device) -> Vec<ScaleTargets> {
    let scales = match &items[0].targets {
        Targets::Classes(m) => m.scales.len(),
        Targets::Regression(r) => r.len(),
        Targets::None => 0,
    };
    (0..scales)
        .map(|s| match &items[0].targets {
            Targets::Classes(_) => {
                let maps: Vec<&grasp_labels::ScaleMaps> = items
                    .iter()
                    .map(|it| match &it.targets {
                        Targets::Classes(m) => &m.scales[s],
                        _ => unreachable!("one kind of targets per loader"),
                    })
                    .collect();
                ScaleTargets {
                    quality: stack2(&maps.iter().map(|m| &m.quality).collect::<Vec<_>>()).to_device(device),
                    angle: Some(stack3(&maps.iter().map(|m| &m.angle).collect::<Vec<_>>()).to_device(device)),
                    cos2: None,
                    sin2: None,
                    width: stack2(&maps.iter().map(|m| &m.width).collect::<Vec<_>>()).to_device(device),
                }
            }
            _ => {
                let maps: Vec<&RegressionMaps> = items
                    .iter()
                    .map(|it| match &it.targets {
                        Targets::Regression(r) => &r[s],
                        _ => unreachable!("one kind of targets per loader"),
                    })
                    .collect();
                let st = |f: fn(&RegressionMaps) -> &Array2<f32>| {
                    stack2(&maps.iter().map(|m| f(m)).collect::<Vec<_>>()).to_device(device)
                };
                ScaleTargets {
                    quality: st(|m| &m.quality),
                    angle: None,
                    cos2: Some(st(|m| &m.cos2)),
                    sin2: Some(st(|m| &m.sin2)),
                    width: st(|m| &m.width),
                }
            }
        })
        .collect()
}
