//! The file format of a training configuration, and its conversion to and from the in-memory
//! [`TrainConfig`] (experiment and runtime apart, derived values derived).
use super::{
    AdamConfig, DataConfig, Experiment, LrSchedule, Preset, Runtime, Schedule, Selection, TrainConfig,
};
use crate::error::TrainError;
use grasp_dataset::{AugmentConfig, CropConfig, CropMode, InputMode};
use grasp_infer::DeviceKind;
use grasp_labels::LabelMode;
use grasp_net::{LossConfig, NetConfig, Precision};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A [`TrainConfig`] as `config.json` and every checkpoint sidecar store it: one flat object, the
/// layout of every file written so far (and of the reproduction's fingerprints), kept as it is so
/// that old runs still resume and finished reproduction runs are still found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct ConfigFile {
    preset: Preset,
    out: PathBuf,
    data: DataConfig,
    net: NetConfig,
    labels: LabelMode,
    input: InputMode,
    /// Network input side S in pixels.
    size: usize,
    /// Side of the crop window in original pixels, resampled to `size` (`None`: `size`, 1:1).
    window_px: Option<f64>,
    /// Where the test-time crop sits (never on the labels unless `LabelCentred` is asked for).
    test_crop: CropMode,
    augment: AugmentConfig,
    /// sigma_a of the angle labels, in bins.
    sigma_a: f64,
    /// The most epochs to train (the cap when `stop_patience` is set).
    epochs: usize,
    /// Stop once `best` (by `select_by`) has not improved for this many epochs: a run's budget
    /// by convergence, `epochs` its cap. `None`: always train `epochs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stop_patience: Option<usize>,
    /// `stop_patience` ends a run only once this many epochs are done (`None`: from the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stop_min_epochs: Option<usize>,
    batch: usize,
    lr: f64,
    /// ReduceLROnPlateau on the validation loss: factor and patience (epochs).
    lr_factor: f64,
    lr_patience: usize,
    min_lr: f64,
    #[serde(default = "super::plateau")]
    lr_schedule: LrSchedule,
    /// Fraction of all steps spent warming the learning rate up linearly (`cosine` only).
    #[serde(default)]
    warmup_frac: f64,
    #[serde(default = "super::by_loss")]
    select_by: Selection,
    /// Start from the weights of this checkpoint (its sidecar or weights file) instead of a random
    /// initialisation, e.g. to fine-tune a net pre-trained on synthetic scenes on real images.
    #[serde(default)]
    init_from: Option<PathBuf>,
    adam: AdamConfig,
    loss: LossConfig,
    /// `bf16`: bf16 forward and backward with fp32 master weights and fp32 Adam.
    precision: Precision,
    device: DeviceKind,
    /// libtorch intra-op threads; `None` = libtorch's default.
    threads: Option<usize>,
    /// Data loader worker threads (0 = one per core).
    workers: usize,
    seed: u64,
    /// Predictions per image that may match in the validation and test evaluations.
    top_n: usize,
    /// Stop each epoch after this many batches (smoke tests and benchmarks).
    max_batches_per_epoch: Option<usize>,
    /// Evaluate the test split with the best checkpoint and write report.md and plots at the end.
    final_eval: bool,
}

impl TryFrom<TrainConfig> for ConfigFile {
    type Error = TrainError;

    /// Fails only for a network whose input channels no input mode gives.
    fn try_from(c: TrainConfig) -> Result<Self, TrainError> {
        let input = c.experiment.input()?;
        let TrainConfig { experiment: e, runtime: r } = c;
        let s = e.schedule;
        Ok(Self {
            preset: e.preset,
            out: r.out,
            input,
            data: e.data,
            net: e.net,
            labels: e.labels,
            size: e.crop.size_px,
            window_px: e.crop.window_px,
            test_crop: e.crop.mode,
            augment: e.augment,
            sigma_a: e.sigma_a,
            epochs: s.epochs,
            stop_patience: s.stop_patience,
            stop_min_epochs: s.stop_min_epochs,
            batch: s.batch,
            lr: s.lr,
            lr_factor: s.lr_factor,
            lr_patience: s.lr_patience,
            min_lr: s.min_lr,
            lr_schedule: s.lr_schedule,
            warmup_frac: s.warmup_frac,
            select_by: s.select_by,
            init_from: e.init_from,
            adam: e.adam,
            loss: e.loss,
            precision: r.precision,
            device: r.device,
            threads: r.threads,
            workers: r.workers,
            seed: e.seed,
            top_n: e.top_n,
            max_batches_per_epoch: s.max_batches_per_epoch,
            final_eval: r.final_eval,
        })
    }
}

impl TryFrom<ConfigFile> for TrainConfig {
    type Error = TrainError;

    /// The file's `input` and `net.input_channels` say the same thing twice: they must agree.
    fn try_from(f: ConfigFile) -> Result<Self, TrainError> {
        if f.net.input_channels != f.input.channels() as i64 {
            return Err(TrainError::Config(format!(
                "`input` is {} ({} channels) but `net.input_channels` is {}",
                f.input,
                f.input.channels(),
                f.net.input_channels
            )));
        }
        let schedule = Schedule {
            epochs: f.epochs,
            stop_patience: f.stop_patience,
            stop_min_epochs: f.stop_min_epochs,
            max_batches_per_epoch: f.max_batches_per_epoch,
            batch: f.batch,
            lr: f.lr,
            lr_factor: f.lr_factor,
            lr_patience: f.lr_patience,
            min_lr: f.min_lr,
            lr_schedule: f.lr_schedule,
            warmup_frac: f.warmup_frac,
            select_by: f.select_by,
        };
        let experiment = Experiment {
            preset: f.preset,
            data: f.data,
            net: f.net,
            labels: f.labels,
            crop: CropConfig {
                size_px: f.size,
                mode: f.test_crop,
                window_px: f.window_px,
                ..CropConfig::default()
            },
            augment: f.augment,
            sigma_a: f.sigma_a,
            schedule,
            init_from: f.init_from,
            adam: f.adam,
            loss: f.loss,
            seed: f.seed,
            top_n: f.top_n,
        };
        let runtime = Runtime {
            out: f.out,
            precision: f.precision,
            device: f.device,
            threads: f.threads,
            workers: f.workers,
            final_eval: f.final_eval,
        };
        Ok(TrainConfig { experiment, runtime })
    }
}

#[cfg(test)]
mod tests {
    use crate::{DatasetKind, Preset, TrainConfig};

    #[test]
    fn every_preset_survives_its_file_format() {
        for &preset in Preset::ALL {
            for &dataset in DatasetKind::ALL {
                let c = TrainConfig::preset(preset, dataset);
                let text = serde_json::to_string(&c).unwrap();
                assert_eq!(serde_json::from_str::<TrainConfig>(&text).unwrap(), c, "{preset} {dataset}");
                // The file stays one flat object: the crop and schedule keys at the top level.
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                for key in ["size", "window_px", "test_crop", "epochs", "lr", "out", "threads", "input"] {
                    assert!(v.get(key).is_some(), "{key} missing in {text}");
                }
            }
        }
    }

    #[test]
    fn a_file_whose_input_and_network_disagree_is_refused_with_both_named() {
        let c = TrainConfig::quick(DatasetKind::Synthetic);
        let mut v = serde_json::to_value(&c).unwrap();
        v["input"] = serde_json::json!("Rgb");
        let err = serde_json::from_value::<TrainConfig>(v).unwrap_err().to_string();
        assert!(err.contains("rgb (3 channels)") && err.contains("input_channels` is 4"), "{err}");
    }

    #[test]
    fn a_network_no_input_fits_cannot_be_written() {
        let mut c = TrainConfig::quick(DatasetKind::Synthetic);
        c.experiment.net.input_channels = 2;
        assert!(c.validate().is_err());
        let err = serde_json::to_string(&c).unwrap_err().to_string();
        assert!(err.contains("2 input channels"), "{err}");
    }
}
