//! Everything a training run depends on, serialisable: the run's `config.json` and every
//! checkpoint's sidecar hold one [`TrainConfig`], so a checkpoint can be rebuilt and a run resumed.
//! In memory it is two parts: the [`Experiment`] (what is learned) and the [`Runtime`] (where and
//! how it runs, free to change on `--resume`); on disk one flat object (`config/file.rs`).
mod file;
mod presets;
mod validate;

use crate::error::{Result, TrainError};
use grasp_dataset::{AugmentConfig, CropConfig, InputMode};
use grasp_infer::DeviceKind;
use grasp_labels::{DecodeConfig, EncodeConfig, LabelMode};
use grasp_net::{LossConfig, ModelKind, NetConfig, Precision};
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

pub(crate) fn default_objects() -> (usize, usize) {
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
    /// A finite table with floor and wall around it (`SynthConfig::backdrop`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub backdrop: bool,
}

impl SynthSpec {
    pub fn synth_config(&self) -> grasp_dataset::synth::SynthConfig {
        grasp_dataset::synth::SynthConfig {
            count: self.count,
            seed: self.seed,
            size_px: self.image_width_px,
            min_objects: self.objects.0,
            max_objects: self.objects.1,
            backdrop: self.backdrop,
            ..Default::default()
        }
    }

    /// Folder name that identifies the generated set, so a cache can be reused safely.
    pub fn cache_key(&self) -> String {
        let mut key = format!("synth-n{}-s{}-w{}", self.count, self.seed, self.image_width_px);
        if self.objects != default_objects() {
            key += &format!("-o{}-{}", self.objects.0, self.objects.1);
        }
        if self.backdrop {
            key += "-b";
        }
        key
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataConfig {
    pub dataset: DatasetKind,
    /// The data set folder. For `synthetic`: where the generated set is written (default the
    /// shared cache, [`crate::synth_cache::default_synthetic_dir`]); an existing set with a matching
    /// `synth.json` is reused.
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
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// What is learned: two runs with the same experiment (and precision) train the same net.
    pub experiment: Experiment,
    /// Where and how the run executes; `--resume` may change it.
    pub runtime: Runtime,
}

/// What a run learns from and how: data, network, labels, crop, augmentation, schedule, seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    pub preset: Preset,
    pub data: DataConfig,
    /// The network; its `input_channels` are the one record of the input ([`Experiment::input`]).
    pub net: NetConfig,
    pub labels: LabelMode,
    /// The crop of training (then augmented) and of testing: the same window, so that objects
    /// look the same size to the network in both. Its `mode` is where the test-time crop sits
    /// (never on the labels unless `LabelCentred` is asked for).
    pub crop: CropConfig,
    pub augment: AugmentConfig,
    /// sigma_a of the angle labels, in bins.
    pub sigma_a: f64,
    pub schedule: Schedule,
    /// Start from the weights of this checkpoint (its sidecar or weights file) instead of a random
    /// initialisation, e.g. to fine-tune a net pre-trained on synthetic scenes on real images.
    pub init_from: Option<PathBuf>,
    pub adam: AdamConfig,
    pub loss: LossConfig,
    pub seed: u64,
    /// Predictions per image that may match in the validation and test evaluations.
    pub top_n: usize,
}

/// How long and how fast a run learns, and which epoch it keeps.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// The most epochs to train (the cap when `stop_patience` is set).
    pub epochs: usize,
    /// Stop once `best` (by `select_by`) has not improved for this many epochs: a run's budget
    /// by convergence, `epochs` its cap. `None`: always train `epochs`.
    pub stop_patience: Option<usize>,
    /// `stop_patience` may end a run only once this many epochs are done: with the cosine
    /// schedule (which decays over `epochs`) a run stopped early stops with its learning rate
    /// still high. `None`: from the first epoch.
    pub stop_min_epochs: Option<usize>,
    /// Stop each epoch after this many batches (smoke tests and benchmarks).
    pub max_batches_per_epoch: Option<usize>,
    pub batch: usize,
    pub lr: f64,
    /// ReduceLROnPlateau on the validation loss: factor and patience (epochs).
    pub lr_factor: f64,
    pub lr_patience: usize,
    pub min_lr: f64,
    pub lr_schedule: LrSchedule,
    /// Fraction of all steps spent warming the learning rate up linearly (`cosine` only).
    pub warmup_frac: f64,
    pub select_by: Selection,
}

/// Where and how a run executes: none of it changes what is learned, except the precision's
/// rounding (which is why the reproduction's fingerprints keep the precision and the device).
#[derive(Clone, Debug, PartialEq)]
pub struct Runtime {
    /// The run folder.
    pub out: PathBuf,
    /// `bf16`: bf16 forward and backward with fp32 master weights and fp32 Adam.
    pub precision: Precision,
    pub device: DeviceKind,
    /// libtorch intra-op threads; `None` = libtorch's default.
    pub threads: Option<usize>,
    /// Data loader worker threads (0 = one per core).
    pub workers: usize,
    /// Evaluate the test split with the best checkpoint and write report.md and plots at the end.
    pub final_eval: bool,
}

impl Serialize for TrainConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        file::ConfigFile::try_from(self.clone()).map_err(serde::ser::Error::custom)?.serialize(s)
    }
}

impl<'de> Deserialize<'de> for TrainConfig {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        TrainConfig::try_from(file::ConfigFile::deserialize(d)?).map_err(serde::de::Error::custom)
    }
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
    pub fn preset(preset: Preset, dataset: DatasetKind) -> Self {
        match preset {
            Preset::Paper => Self::paper(dataset),
            Preset::Quick => Self::quick(dataset),
        }
    }
}

impl Schedule {
    /// The plateau schedule's starting state (the learning rate before any epoch).
    pub fn plateau(&self) -> crate::schedule::Plateau {
        crate::schedule::Plateau::new(self.lr, self.lr_factor, self.lr_patience, self.min_lr)
    }
}

impl Experiment {
    /// The input the network takes, read from its input channels (each count names one mode).
    pub fn input(&self) -> Result<InputMode> {
        let channels = self.net.input_channels;
        usize::try_from(channels).ok().and_then(InputMode::from_channels).ok_or_else(|| {
            TrainError::Config(format!(
                "a network of {channels} input channels takes no input: depth has 1, rgb 3, rgbd 4"
            ))
        })
    }

    pub fn set_input(&mut self, input: InputMode) {
        self.net.input_channels = input.channels() as i64;
    }

    /// Sets the network family, keeping the input channels and, for the paper net, its switches
    /// (ablations, tail, angle head).
    pub fn set_model(&mut self, model: ModelKind) {
        let old = self.net.clone();
        self.net = NetConfig::for_model(model, old.input_channels);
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

    pub fn encode_config(&self) -> EncodeConfig {
        let mut e = EncodeConfig::new(self.crop.size_px, self.labels);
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
        d.min_distance_px = (self.crop.size_px / 11).max(2);
        d
    }
}
