//! The named groups of settings: the paper's schedule and the quick recipe.
use super::{
    default_objects, AdamConfig, DataConfig, DatasetKind, Experiment, LrSchedule, Preset, Runtime, Schedule,
    Selection, SplitKind, SynthSpec, TrainConfig,
};
use grasp_dataset::{AugmentConfig, CropConfig, CropMode};
use grasp_infer::DeviceKind;
use grasp_labels::LabelMode;
use grasp_net::{AngleHead, LossConfig, NetConfig, Precision};
use std::path::PathBuf;

impl TrainConfig {
    /// The paper's schedule on `dataset`: S = 224, Adam 1e-3, batch 8, 60 epochs, lr x 0.1 after
    /// 10 epochs without a better validation loss, fp32.
    pub fn paper(dataset: DatasetKind) -> Self {
        let data = DataConfig {
            dataset,
            path: None,
            synth: SynthSpec {
                count: 400,
                seed: 0,
                image_width_px: 640,
                objects: default_objects(),
                backdrop: false,
            },
            extra_synthetic: 0,
            split: SplitKind::Image,
            train_fraction: 0.8,
            val_fraction: 0.1,
            max_images: None,
            split_seed: 0,
            fold: None,
        };
        let schedule = Schedule {
            epochs: 60,
            stop_patience: None,
            stop_min_epochs: None,
            max_batches_per_epoch: None,
            batch: 8,
            lr: 1e-3,
            lr_factor: 0.1,
            lr_patience: 10,
            min_lr: 0.0,
            lr_schedule: LrSchedule::Plateau,
            warmup_frac: 0.0,
            select_by: Selection::Loss,
        };
        // The anchors' window per data set (`CropConfig::for_format`): Cornell and the synthetic
        // scenes 1:1, Jacquard the whole 1024 px image.
        let window_px = (dataset == DatasetKind::Jacquard).then_some(1024.0);
        let experiment = Experiment {
            preset: Preset::Paper,
            data,
            net: NetConfig::paper(4),
            labels: LabelMode::Ggt,
            crop: CropConfig {
                size_px: 224,
                mode: CropMode::ImageCentre,
                window_px,
                ..CropConfig::default()
            },
            augment: AugmentConfig::paper(),
            sigma_a: 1.0,
            schedule,
            init_from: None,
            adam: AdamConfig::default(),
            loss: LossConfig::default(),
            seed: 0,
            top_n: 1,
        };
        let runtime = Runtime {
            out: PathBuf::from("runs/paper"),
            precision: Precision::Fp32,
            device: DeviceKind::Cpu,
            threads: None,
            workers: 0,
            final_eval: true,
        };
        Self { experiment, runtime }
    }

    /// The quick recipe, measured on a 2-core CPU (docs/training.md has the table of what each
    /// choice bought): the 224 px window (Jacquard: the whole image) resampled to 112 px, 960
    /// synthetic scenes of one object each (as Cornell and Jacquard show; 480 until stop 19: twice
    /// the scenes in twice the time lifted 400 independent scenes from 72.8 to 82.4 %, row P960),
    /// 12 epochs, a cosine learning rate after a 5 % warm-up, mild augmentation (any angle, little
    /// zoom), grasp-region pixels weighted 10x in the loss, `best` chosen by validation success,
    /// the angle as cos/sin maps ([`AngleHead::CosSin`]). fp32 here; `grasp train` turns
    /// `--precision auto` into bf16 where the hardware computes it natively.
    pub fn quick(dataset: DatasetKind) -> Self {
        let mut c = Self::paper(dataset);
        c.runtime.out = PathBuf::from("runs/quick");
        c.runtime.precision = Precision::Fp32;
        let e = &mut c.experiment;
        e.preset = Preset::Quick;
        e.crop.size_px = 112;
        e.crop.window_px = Some(if dataset == DatasetKind::Jacquard { 1024.0 } else { 224.0 });
        e.data.synth.count = 960;
        e.data.synth.objects = (1, 1);
        e.schedule.epochs = 12;
        e.schedule.lr_patience = 3;
        e.schedule.lr_schedule = LrSchedule::Cosine;
        e.schedule.warmup_frac = 0.05;
        e.schedule.select_by = Selection::Success;
        e.loss.positive_weight = 10.0;
        e.augment = AugmentConfig::mild();
        // The angle as cos/sin maps, not the paper's K classes: at this budget the class head
        // learns where to grasp but hardly how to turn (36-43 % against 71-82 % with cos/sin, same
        // net otherwise; docs/training.md, "The angle head").
        e.net.angle_head_override = Some(AngleHead::CosSin);
        c
    }
}
