//! What `reproduce` trains: every variant on every data set with every seed, and the budgets.
use crate::ReproduceError;
use grasp_labels::LabelMode;
use grasp_net::ModelKind;
use grasp_train::{DataConfig, DatasetKind, EvalReport, Fold, SplitKind, TrainConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How long each run trains: `quick` for a 2-core CPU, `full` the paper's schedule for a GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Budget {
    Quick,
    Full,
}

impl Budget {
    pub const ALL: [Budget; 2] = [Budget::Quick, Budget::Full];

    pub fn name(self) -> &'static str {
        match self {
            Budget::Quick => "quick",
            Budget::Full => "full",
        }
    }

    /// The budget in words, for the report (from the constants that set it).
    pub fn describe(self) -> String {
        let val = (QUICK_SYNTH_TRAIN as f64 * SYNTH_VAL_FRACTION).round();
        match self {
            Budget::Quick => format!("quick: a reduced schedule for a 2-core CPU ({QUICK_SIZE} px inputs; synthetic runs train at most {QUICK_SYNTH_EPOCHS} epochs and end once the success on their {val} validation scenes has not improved for {QUICK_STOP_PATIENCE}, from epoch {QUICK_STOP_MIN_EPOCHS} on; the real samples' runs {QUICK_REAL_EPOCHS} epochs, their 2-3 validation images being too few to judge; bf16 mixed precision where the CPU computes it natively; the angle as cos/sin maps): far from the paper's 60 epochs at 224 px; the `full` budget is the paper's schedule, for a GPU"),
            Budget::Full => format!("full: the paper's schedule (224 px, at most 60 epochs, ending after {FULL_STOP_PATIENCE} without a better validation loss, Adam 1e-3, batch 8, the paper's K angle classes)"),
        }
    }
}

impl std::str::FromStr for Budget {
    type Err = ReproduceError;
    fn from_str(s: &str) -> Result<Self, ReproduceError> {
        Budget::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| ReproduceError::UnknownBudget(s.to_string()))
    }
}

/// The paper net, the ablations of its fig. 11 and its label comparison, and the baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    Paper,
    BinaryLabels,
    Gauss2dLabels,
    NoDcn,
    NoGlff,
    SingleScale,
    GrConvNet,
}

impl Variant {
    pub const ALL: [Variant; 7] = [
        Variant::Paper,
        Variant::BinaryLabels,
        Variant::Gauss2dLabels,
        Variant::NoDcn,
        Variant::NoGlff,
        Variant::SingleScale,
        Variant::GrConvNet,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::BinaryLabels => "binary-labels",
            Variant::Gauss2dLabels => "gauss2d-labels",
            Variant::NoDcn => "no-dcn",
            Variant::NoGlff => "no-glff",
            Variant::SingleScale => "single-scale",
            Variant::GrConvNet => "grconvnet",
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Variant::Paper => "paper net: ggt labels, DCN, GLFF, multi-scale loss",
            Variant::BinaryLabels => "paper net with GG-CNN binary quality labels",
            Variant::Gauss2dLabels => "paper net with 2-D Gaussian quality labels (Cao et al.)",
            Variant::NoDcn => "paper net, plain 3x3 conv instead of the deformable one",
            Variant::NoGlff => "paper net without global-local feature fusion",
            Variant::SingleScale => "paper net, loss on the full-size output only",
            Variant::GrConvNet => "GR-ConvNet3 (cos/sin angle, binary labels)",
        }
    }

    /// Changes the base configuration of a data set into this variant's.
    pub fn apply(self, c: &mut TrainConfig) {
        match self {
            Variant::Paper => {}
            Variant::BinaryLabels => c.experiment.labels = LabelMode::Binary,
            Variant::Gauss2dLabels => c.experiment.labels = LabelMode::Gauss2d,
            Variant::NoDcn => c.experiment.net.deformable = false,
            Variant::NoGlff => c.experiment.net.glff = false,
            Variant::SingleScale => c.experiment.net.multi_scale = false,
            Variant::GrConvNet => {
                // Same width as the paper net of this budget, so the comparison is of designs.
                let width = c.experiment.net.base_channels;
                c.experiment.set_model_and_labels(ModelKind::GrConvNet);
                c.experiment.net.base_channels = width;
            }
        }
    }
}

/// The quick budget's input size on every data set: 112 px, the size issue 18 asks for where
/// 224 px does not fit the CPU (96 px until stop 19 on the real samples). The quick preset's size
/// too, but set here on its own, as the scene count is: a preset change must not retrain the
/// matrix.
pub const QUICK_SIZE: usize = 112;
/// The quick budget's cap on the synthetic scenes; runs end sooner once converged
/// ([`QUICK_STOP_PATIENCE`]). 12 until stop 27: at 12 the weak variants were still learning (no
/// GLFF 58.0 %, 2-D Gaussian labels 70.5 % on the 200 test scenes, their curves rising at the
/// cap), and twice the epochs had bought them 10-25 points at 480 scenes (docs/training.md, "More
/// steps"; issue 18 asks for runs that converged).
pub const QUICK_SYNTH_EPOCHS: usize = 24;
/// Patience 3 on 24 validation scenes stopped runs at epoch 6-9 on noise (one scene is 4
/// points): 4 epochs on 48.
pub const QUICK_STOP_PATIENCE: usize = 4;
/// The real samples' runs train a fixed number of epochs: their 2-3 validation images cannot
/// tell a converged run from a lucky epoch.
const QUICK_REAL_EPOCHS: usize = 10;
/// The full budget's (the paper's 60 epochs, as a cap).
const FULL_STOP_PATIENCE: usize = 10;
/// Synthetic scenes that train (and validate) in the quick matrix: the quick preset's 960 (since
/// stop 20; 480 in stops 18-19). With 480 the weak variants were still learning at the cap: seed 0
/// on 400 independent scenes, gauss2d labels 55.0 -> 75.8 %, no GLFF 35.0 -> 57.5 %, the paper
/// net 78.8 -> 81.5 % with 960 (docs/training.md, "More steps").
pub const QUICK_SYNTH_TRAIN: usize = 960;
/// Patience ends a quick synthetic run no sooner than this: the cosine schedule decays over
/// [`QUICK_SYNTH_EPOCHS`], so runs stopped at epoch 8-9 of 12 stopped with the rate still high
/// (gauss2d seed 2 at 24.5 %, no DCN seed 2 at 56 % in stop 18's matrix). At three quarters of the
/// cap (9 of 12 until stop 27, 18 of 24 since) it is down to 15 %.
pub const QUICK_STOP_MIN_EPOCHS: usize = 18;
/// The synthetic scene count the real samples' quick runs record (the matrix's until stop 18; the
/// label study's until stop 29): part of their fingerprint, so kept.
const REAL_RUNS_SYNTH_TRAIN: usize = 240;
/// Scenes held apart for the test: at least 200, so that one scene is half a point (issue 18).
pub const SYNTH_TEST_SCENES: usize = 200;
/// The share of the synthetic training scenes that validates (epoch choice and patience).
const SYNTH_VAL_FRACTION: f64 = 0.2;
const QUICK_EXTRA_SYNTH: usize = 144;

pub const DATASETS: [DatasetKind; 3] = [DatasetKind::Synthetic, DatasetKind::Cornell, DatasetKind::Jacquard];

#[derive(Clone, Debug)]
pub struct RunSpec {
    pub dataset: DatasetKind,
    pub variant: Variant,
    pub seed: u64,
    pub config: TrainConfig,
    /// `Some(px)` for a run of the label study at another input size ([`crate::label_study`]),
    /// `None` for the main matrix.
    pub size_px: Option<usize>,
}

/// What one run leaves in `result.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    pub dataset: DatasetKind,
    pub variant: Variant,
    pub seed: u64,
    /// The configuration it was trained with, so a changed budget is trained again.
    pub fingerprint: String,
    /// The test evaluation with the decoder of training (peak threshold 0.2, as GR-ConvNet's).
    pub eval: EvalReport,
    /// The same checkpoint and images with the best peak of every image taken however weak, so
    /// that a net whose quality map is still faint is judged on where it points.
    #[serde(default)]
    pub best_guess: Option<EvalReport>,
    /// The label study's input size ([`RunSpec::size_px`]); absent for the main matrix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_px: Option<usize>,
    /// The CPU of the machine that trained it (its device is in the fingerprint); absent for
    /// runs made before stop 28, which did not record it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<String>,
    pub train_wall_s: f64,
    /// Epochs trained (fewer than the cap when the run converged first).
    pub epochs: usize,
    #[serde(default)]
    pub stopped_early: bool,
    /// Validation success and training loss after each epoch: the run's learning curve.
    #[serde(default)]
    pub curve: Vec<CurvePoint>,
}

impl RunResult {
    /// The configuration the run was trained with: its fingerprint read back (`None` if the
    /// fingerprint no longer parses as a configuration).
    pub fn config(&self) -> Option<TrainConfig> {
        serde_json::from_str(&self.fingerprint).ok()
    }
}

/// One epoch of a run's learning curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    pub epoch: usize,
    pub val_success: Option<f64>,
    pub train_loss: f64,
}

/// The settings of a budget on one data set, before the variant is applied. Every variant and
/// seed of a data set shares data, split (split seed 0), crop, epochs and schedule.
pub fn base_config(
    budget: Budget,
    dataset: DatasetKind,
    cornell: &Path,
    jacquard: &Path,
    work: &Path,
) -> TrainConfig {
    let mut c = match budget {
        Budget::Full => {
            let mut c = TrainConfig::paper(dataset);
            c.experiment.schedule.stop_patience = Some(FULL_STOP_PATIENCE);
            c.experiment.data.synth.count = 800 + SYNTH_TEST_SCENES;
            c
        }
        Budget::Quick => {
            let mut c = TrainConfig::quick(dataset);
            // 112 px inputs (the 224 px window resampled), the paper's width, a cap of
            // QUICK_SYNTH_EPOCHS on the synthetic scenes. The angle as cos/sin maps (the quick
            // preset's): with the paper's K classes no variant learned how to turn at this budget
            // (32-44 % on synthetic scenes; docs/training.md, "The angle head").
            c.runtime.precision = grasp_net::PrecisionChoice::Auto.resolve(tch::Device::Cpu).precision;
            let e = &mut c.experiment;
            e.crop.size_px = QUICK_SIZE;
            e.schedule.epochs = QUICK_SYNTH_EPOCHS;
            e.schedule.stop_patience = Some(QUICK_STOP_PATIENCE);
            e.schedule.lr_patience = 2;
            // The real samples' runs keep the count they were trained with (it is part of their
            // fingerprint; their extra scenes are `extra_synthetic`).
            e.data.synth.count = REAL_RUNS_SYNTH_TRAIN + SYNTH_TEST_SCENES;
            c
        }
    };
    let e = &mut c.experiment;
    let d = &mut e.data;
    d.split_seed = 0;
    d.synth.seed = 0;
    let extra_synthetic = if budget == Budget::Quick { QUICK_EXTRA_SYNTH } else { 800 };
    match dataset {
        DatasetKind::Synthetic => {
            let train = match budget {
                Budget::Quick => QUICK_SYNTH_TRAIN,
                Budget::Full => d.synth.count - SYNTH_TEST_SCENES,
            };
            synthetic_data(d, train, work);
            if budget == Budget::Quick {
                e.schedule.stop_min_epochs = Some(QUICK_STOP_MIN_EPOCHS);
            }
        }
        DatasetKind::Cornell => {
            d.path = Some(cornell.to_path_buf());
            d.split = SplitKind::Image;
            d.train_fraction = 0.75;
            d.extra_synthetic = extra_synthetic;
        }
        DatasetKind::Jacquard => {
            d.path = Some(jacquard.to_path_buf());
            // Object-wise: the test objects are never seen in training.
            d.split = SplitKind::Object;
            d.train_fraction = 0.6;
            d.extra_synthetic = extra_synthetic;
            // Jacquard's 1024 px views show the object over about 600 px.
            e.crop.window_px = Some(if budget == Budget::Quick { 640.0 } else { 1024.0 });
        }
    }
    if budget == Budget::Quick && dataset != DatasetKind::Synthetic {
        e.schedule.stop_patience = None;
        e.schedule.epochs = QUICK_REAL_EPOCHS;
    }
    c
}

/// Makes `d` the synthetic data set of `train_scenes` training and validation scenes (a fifth
/// validates) and the [`SYNTH_TEST_SCENES`] held apart, generated once into `work/data`.
fn synthetic_data(d: &mut DataConfig, train_scenes: usize, work: &Path) {
    d.synth.count = train_scenes + SYNTH_TEST_SCENES;
    d.split = SplitKind::Image;
    d.train_fraction = train_scenes as f64 / d.synth.count as f64;
    d.val_fraction = SYNTH_VAL_FRACTION;
    d.path = Some(work.join("data").join(d.synth.cache_key()));
}

/// Every run, `seeds` of each configuration on each data set. On the real samples run `s` is
/// also fold `s` of a `seeds`-fold cross-validation (object-wise on Jacquard), so that with two
/// or more seeds every real image is tested once, by a model that never saw it; the folds are the
/// same for every configuration.
pub fn runs(budget: Budget, seeds: u64, cornell: &Path, jacquard: &Path, work: &Path) -> Vec<RunSpec> {
    let mut out = Vec::new();
    for dataset in DATASETS {
        for variant in Variant::ALL {
            for seed in 0..seeds {
                let mut config = base_config(budget, dataset, cornell, jacquard, work);
                variant.apply(&mut config);
                config.experiment.seed = seed;
                if dataset != DatasetKind::Synthetic && seeds >= 2 {
                    config.experiment.data.fold = Some(Fold { index: seed as usize, count: seeds as usize });
                }
                out.push(RunSpec { dataset, variant, seed, config, size_px: None });
            }
        }
    }
    out
}

/// The configuration without the fields that do not change what is learned.
pub fn fingerprint(c: &TrainConfig) -> String {
    let mut c = c.clone();
    c.runtime.out = Default::default();
    c.runtime.threads = None;
    c.runtime.workers = 0;
    serde_json::to_string(&c).unwrap_or_default()
}

#[cfg(test)]
mod tests;
