//! Everything a training run depends on, serialisable: the run's `config.json` and every
//! checkpoint's sidecar hold one [`TrainConfig`], so a checkpoint can be rebuilt and a run resumed.
use crate::error::{Result, TrainError};
use grasp_dataset::{AugmentConfig, CropConfig, CropMode, InputMode};
use grasp_infer::DeviceKind;
use grasp_labels::{DecodeConfig, EncodeConfig, LabelMode};
use grasp_net::{AngleHead, LossConfig, ModelKind, NetConfig, Precision};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::str::FromStr;

macro_rules! name_enum {
    ($(#[$m:meta])* $name:ident { $($variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "lowercase")]
        pub enum $name { $($variant),+ }

        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            pub fn name(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $name {
            type Err = TrainError;
            fn from_str(s: &str) -> Result<Self> {
                let l = s.to_ascii_lowercase();
                $(if l == $text { return Ok($name::$variant); })+
                Err(TrainError::Config(format!(
                    "unknown {} {s:?}: expected one of {}",
                    stringify!($name),
                    [$($text),+].join(", ")
                )))
            }
        }
    };
}

name_enum!(
    /// Where the images come from.
    DatasetKind { Synthetic => "synthetic", Cornell => "cornell", Jacquard => "jacquard" }
);
name_enum!(
    /// How the held-apart test images are chosen (SPEC.md, "Splits").
    SplitKind { Image => "image", Object => "object" }
);
name_enum!(
    /// How the learning rate moves: `plateau` (ReduceLROnPlateau on the validation loss, the
    /// paper's) or `cosine` (linear warm-up, then a cosine decay to `min_lr`, set every step).
    LrSchedule { Plateau => "plateau", Cosine => "cosine" }
);
name_enum!(
    /// Which epoch the `best` checkpoint keeps: the lowest validation loss (the paper's), or the
    /// highest validation success (ties: the lower loss), which is what the test measures.
    Selection { Loss => "loss", Success => "success" }
);

fn plateau() -> LrSchedule {
    LrSchedule::Plateau
}

fn by_loss() -> Selection {
    Selection::Loss
}

fn default_objects() -> (usize, usize) {
    (1, 4)
}
name_enum!(
    /// Named groups of settings: `paper` (section V-B) and `quick` (a useful model in about ten
    /// minutes on a 2-core CPU).
    Preset { Paper => "paper", Quick => "quick" }
);

/// The synthetic scenes to generate (see `grasp_dataset::synth::SynthConfig`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthSpec {
    pub count: usize,
    pub seed: u64,
    /// Image width; the height is 3/4 of it (640 x 480 like Cornell).
    pub image_width_px: usize,
    /// Objects per scene, least and most (Cornell and Jacquard show one).
    #[serde(default = "default_objects")]
    pub objects: (usize, usize),
}

impl SynthSpec {
    pub fn synth_config(&self) -> grasp_dataset::synth::SynthConfig {
        grasp_dataset::synth::SynthConfig {
            count: self.count,
            seed: self.seed,
            size_px: self.image_width_px,
            min_objects: self.objects.0,
            max_objects: self.objects.1,
            ..Default::default()
        }
    }

    /// Folder name that identifies the generated set, so a cache can be reused safely.
    pub fn cache_key(&self) -> String {
        let base = format!("synth-n{}-s{}-w{}", self.count, self.seed, self.image_width_px);
        if self.objects == default_objects() {
            base
        } else {
            format!("{base}-o{}-{}", self.objects.0, self.objects.1)
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataConfig {
    pub dataset: DatasetKind,
    /// The data set folder. For `synthetic`: where the generated set is written (default
    /// `<out>/data`); an existing set with a matching `synth.json` is reused.
    pub path: Option<PathBuf>,
    /// The scenes of `--dataset synthetic`.
    pub synth: SynthSpec,
    /// Further synthetic scenes added to the *training* part of any data set (never to the
    /// validation or test part), e.g. to train on 32 real Cornell images plus synthetic ones.
    pub extra_synthetic: usize,
    pub split: SplitKind,
    /// Fraction of the images (object-wise: of the objects) used for training and validation; the
    /// rest is held apart for the final test.
    pub train_fraction: f64,
    /// Fraction of the training part used for validation (loss for the schedule, best
    /// checkpoint); at least one image.
    pub val_fraction: f64,
    /// Use only the first N images of the data set (sorted order).
    pub max_images: Option<usize>,
    /// Seed of the splits (defaults to the run's seed).
    pub split_seed: u64,
    /// Cross-validation: test on fold `index` of `count` (by object with `split: object`)
    /// instead of the `train_fraction` split.
    #[serde(default)]
    pub fold: Option<Fold>,
}

/// One fold of a k-fold cross-validation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fold {
    pub index: usize,
    pub count: usize,
}

/// The full configuration of a training run. Defaults: the paper's (section V-B).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    pub preset: Preset,
    pub out: PathBuf,
    pub data: DataConfig,
    pub net: NetConfig,
    pub labels: LabelMode,
    pub input: InputMode,
    /// Network input side S in pixels.
    pub size: usize,
    /// Side of the crop window in original pixels, resampled to `size` (`None`: `size`, 1:1).
    pub window_px: Option<f64>,
    /// Where the test-time crop sits (never on the labels unless `LabelCentred` is asked for).
    pub test_crop: CropMode,
    pub augment: AugmentConfig,
    /// sigma_a of the angle labels, in bins.
    pub sigma_a: f64,
    /// The most epochs to train (the cap when `stop_patience` is set).
    pub epochs: usize,
    /// Stop once `best` (by `select_by`) has not improved for this many epochs: a run's budget
    /// by convergence, `epochs` its cap. `None`: always train `epochs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_patience: Option<usize>,
    pub batch: usize,
    pub lr: f64,
    /// ReduceLROnPlateau on the validation loss: factor and patience (epochs).
    pub lr_factor: f64,
    pub lr_patience: usize,
    pub min_lr: f64,
    #[serde(default = "plateau")]
    pub lr_schedule: LrSchedule,
    /// Fraction of all steps spent warming the learning rate up linearly (`cosine` only).
    #[serde(default)]
    pub warmup_frac: f64,
    #[serde(default = "by_loss")]
    pub select_by: Selection,
    /// Start from the weights of this checkpoint (its sidecar or weights file) instead of a random
    /// initialisation, e.g. to fine-tune a net pre-trained on synthetic scenes on real images.
    #[serde(default)]
    pub init_from: Option<PathBuf>,
    pub adam: AdamConfig,
    pub loss: LossConfig,
    /// `bf16`: bf16 forward and backward with fp32 master weights and fp32 Adam.
    pub precision: Precision,
    pub device: DeviceKind,
    /// libtorch intra-op threads; `None` = libtorch's default.
    pub threads: Option<usize>,
    /// Data loader worker threads (0 = one per core).
    pub workers: usize,
    pub seed: u64,
    /// Predictions per image that may match in the validation and test evaluations.
    pub top_n: usize,
    /// Stop each epoch after this many batches (smoke tests and benchmarks).
    pub max_batches_per_epoch: Option<usize>,
    /// Evaluate the test split with the best checkpoint and write report.md and plots at the end.
    pub final_eval: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
}

impl Default for AdamConfig {
    /// PyTorch's `torch.optim.Adam` defaults.
    fn default() -> Self {
        Self { beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.0 }
    }
}

impl TrainConfig {
    /// The paper's schedule on `dataset`: S = 224, Adam 1e-3, batch 8, 60 epochs, lr x 0.1 after
    /// 10 epochs without a better validation loss, fp32.
    pub fn paper(dataset: DatasetKind) -> Self {
        Self {
            preset: Preset::Paper,
            out: PathBuf::from("runs/paper"),
            data: DataConfig {
                dataset,
                path: None,
                synth: SynthSpec { count: 400, seed: 0, image_width_px: 640, objects: default_objects() },
                extra_synthetic: 0,
                split: SplitKind::Image,
                train_fraction: 0.8,
                val_fraction: 0.1,
                max_images: None,
                split_seed: 0,
                fold: None,
            },
            net: NetConfig::paper(4),
            labels: LabelMode::Ggt,
            input: InputMode::Rgbd,
            size: 224,
            window_px: None,
            test_crop: CropMode::ImageCentre,
            augment: AugmentConfig::paper(),
            sigma_a: 1.0,
            epochs: 60,
            stop_patience: None,
            batch: 8,
            lr: 1e-3,
            lr_factor: 0.1,
            lr_patience: 10,
            min_lr: 0.0,
            lr_schedule: LrSchedule::Plateau,
            warmup_frac: 0.0,
            select_by: Selection::Loss,
            init_from: None,
            adam: AdamConfig::default(),
            loss: LossConfig::default(),
            precision: Precision::Fp32,
            device: DeviceKind::Cpu,
            threads: None,
            workers: 0,
            seed: 0,
            top_n: 1,
            max_batches_per_epoch: None,
            final_eval: true,
        }
        .with_default_window()
    }

    /// The anchors' window per data set (`CropConfig::for_format`): Cornell and the synthetic
    /// scenes 1:1, Jacquard the whole 1024 px image.
    fn with_default_window(mut self) -> Self {
        if self.data.dataset == DatasetKind::Jacquard {
            self.window_px = Some(1024.0);
        }
        self
    }

    /// The quick recipe, measured on a 2-core CPU (docs/training.md has the table of what each
    /// choice bought): the 224 px window (Jacquard: the whole image) resampled to 112 px, 480
    /// synthetic scenes of one object each (as Cornell and Jacquard show), 12 epochs, a cosine
    /// learning rate after a 5 % warm-up, mild augmentation (any angle, little zoom), grasp-region
    /// pixels weighted 10x in the loss, `best` chosen by validation success, the angle as cos/sin
    /// maps ([`AngleHead::CosSin`]). fp32 here; `grasp
    /// train` turns `--precision auto` into bf16 where the hardware computes it natively.
    pub fn quick(dataset: DatasetKind) -> Self {
        let mut c = Self::paper(dataset);
        c.preset = Preset::Quick;
        c.out = PathBuf::from("runs/quick");
        c.size = 112;
        c.window_px = Some(if dataset == DatasetKind::Jacquard { 1024.0 } else { 224.0 });
        c.data.synth.count = 480;
        c.data.synth.objects = (1, 1);
        c.epochs = 12;
        c.lr_patience = 3;
        c.lr_schedule = LrSchedule::Cosine;
        c.warmup_frac = 0.05;
        c.select_by = Selection::Success;
        c.loss.positive_weight = 10.0;
        c.augment = AugmentConfig::mild();
        // The angle as cos/sin maps, not the paper's K classes: at this budget the class head
        // learns where to grasp but hardly how to turn (36-43 % against 71-82 % with cos/sin, same
        // net otherwise; docs/training.md, "The angle head").
        c.net.angle_head_override = Some(AngleHead::CosSin);
        c.precision = Precision::Fp32;
        c
    }

    pub fn preset(preset: Preset, dataset: DatasetKind) -> Self {
        match preset {
            Preset::Paper => Self::paper(dataset),
            Preset::Quick => Self::quick(dataset),
        }
    }

    /// Sets the network family, keeping the input channels and, for the paper net, its switches
    /// (ablations, tail, angle head).
    pub fn set_model(&mut self, model: ModelKind) {
        let channels = self.input.channels() as i64;
        let old = self.net.clone();
        self.net = NetConfig::for_model(model, channels);
        if model == ModelKind::Paper {
            self.net.deformable = old.deformable;
            self.net.glff = old.glff;
            self.net.multi_scale = old.multi_scale;
            self.net.tail = old.tail;
            self.net.angle_head_override = old.angle_head_override;
        }
    }

    /// Sets the network family and the quality labels it learns from: GR-ConvNet's are binary
    /// (GG-CNN's, its published training targets); the paper net keeps the labels already set.
    /// The one home of that rule for `train --model`, `reproduce` and `import-grconvnet`.
    pub fn set_model_and_labels(&mut self, model: ModelKind) {
        self.set_model(model);
        if model == ModelKind::GrConvNet {
            self.labels = LabelMode::Binary;
        }
    }

    pub fn set_input(&mut self, input: InputMode) {
        self.input = input;
        self.net.input_channels = input.channels() as i64;
    }

    /// The crop of training (then augmented) and of testing: the same window, so that objects
    /// look the same size to the network in both.
    pub fn crop_config(&self) -> CropConfig {
        CropConfig { size_px: self.size, mode: self.test_crop, window_px: self.window_px }
    }

    pub fn encode_config(&self) -> EncodeConfig {
        let mut e = EncodeConfig::new(self.size, self.labels);
        e.angle_bins = self.net.angle_bins as usize;
        e.sigma_a = self.sigma_a;
        e.scales = self.net.num_scales().max(1);
        // Paper nets always get three scales of labels; the loss ignores the ones a net lacks.
        if self.net.model == ModelKind::Paper {
            e.scales = 3;
        }
        e
    }

    pub fn decode_config(&self) -> DecodeConfig {
        let mut d = DecodeConfig::for_encoding(&self.encode_config());
        d.top_n = self.top_n.max(1);
        // Peaks closer than about a tenth of the input (size / 11) are the same grasp region at
        // this scale.
        d.min_distance_px = (self.size / 11).max(2);
        d
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(TrainError::Config(m));
        self.net.validate()?;
        self.net.check_input_size(self.size as i64)?;
        self.crop_config().validate()?;
        if self.net.input_channels != self.input.channels() as i64 {
            return bad(format!(
                "the network takes {} input channels but --input {} gives {}",
                self.net.input_channels,
                self.input,
                self.input.channels()
            ));
        }
        if self.epochs == 0 || self.batch == 0 {
            return bad(format!(
                "epochs and batch must be at least 1 (got {} and {})",
                self.epochs, self.batch
            ));
        }
        if self.stop_patience == Some(0) {
            return bad("stop_patience must be at least 1 epoch".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("the learning rate must be a positive number, got {}", self.lr));
        }
        if !(0.0 < self.lr_factor && self.lr_factor < 1.0) {
            return bad(format!("lr_factor must be in (0, 1), got {}", self.lr_factor));
        }
        let f = self.data.train_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return bad(format!("train_fraction must be in (0, 1], got {f}"));
        }
        if !(0.0..1.0).contains(&self.data.val_fraction) {
            return bad(format!("val_fraction must be in [0, 1), got {}", self.data.val_fraction));
        }
        if self.data.dataset != DatasetKind::Synthetic && self.data.path.is_none() {
            return bad(format!("--dataset {} needs --path DIR", self.data.dataset));
        }
        if let Some(f) = self.data.fold {
            if f.count < 2 || f.index >= f.count {
                return bad(format!("fold {} of {} is not valid (need 2 or more folds)", f.index, f.count));
            }
        }
        if let Some(w) = self.window_px {
            if !(w.is_finite() && w >= 8.0) {
                return bad(format!("the crop window must be at least 8 px, got {w}"));
            }
        }
        Ok(())
    }
}
