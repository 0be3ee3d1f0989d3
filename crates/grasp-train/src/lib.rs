//! Training and evaluation loops: data pipeline to tensors, optimiser and schedule, atomic
//! checkpoints with resume, evaluation with the sweeps of `grasp-metrics`, reports and plots.
//! Running a trained network (prediction, robot poses, export) is `grasp-infer`'s; evaluation
//! uses its [`grasp_infer::Predictor`].
//!
//! # Library use
//! ```no_run
//! use grasp_train::{evaluate_checkpoint, train, DatasetKind, EvalOptions, EvalRequest, TrainConfig};
//!
//! let mut cfg = TrainConfig::quick(DatasetKind::Synthetic);
//! cfg.runtime.out = "runs/example".into(); // the experiment is `cfg.experiment`
//! let outcome = train(&cfg).unwrap(); // trains, then evaluates `best` on the test part
//! println!("{:?} {:?}", outcome.best_checkpoint, outcome.test.map(|t| t.summary.success_rate));
//! let req = EvalRequest {
//!     checkpoint: outcome.best_checkpoint,
//!     dataset: DatasetKind::Cornell,
//!     path: Some("../shared/datasets/cornell".into()),
//!     split: None,
//!     top_n: 1,
//!     precision: grasp_net::Precision::Fp32,
//!     device: tch::Device::Cpu,
//!     options: EvalOptions::default(),
//! };
//! let (out, _ckpt) = evaluate_checkpoint(&req).unwrap();
//! println!("{}", out.report.summary.success_rate);
//! ```
//!
//! The run folder layout is documented in [`layout`]; checkpoints in [`checkpoint`]; the bf16
//! mixed-precision step in [`engine`].
//!
//! # Determinism
//! Weights are initialised from libtorch's generator seeded with `seed`; each sample's
//! augmentation comes from a stream derived from (seed, epoch, position in the epoch) by the
//! loader, so an epoch is the same whatever the number of workers, and a resumed run (weights,
//! Adam moments and step, schedule restored) continues exactly as an uninterrupted one.

pub mod adam;
pub mod against_pytorch;
pub mod bench;
pub mod bench_against;
pub mod bench_profile;
pub mod calibrate;
pub mod checkpoint;
pub mod ckfiles;
mod config;
pub mod cv;
pub mod data;
pub mod engine;
mod epoch;
mod error;
pub mod eval;
mod fsutil;
pub mod grconvnet_import;
pub mod layout;
pub mod log;
pub mod plots;
pub mod report;
mod resume;
mod run_eval;
mod runlock;
pub mod schedule;
pub mod synth_cache;
mod train;

pub use bench::{bench_train, BenchTrainConfig, BenchTrainReport};
pub use calibrate::{calibrate_window, WindowCalibration};
pub use checkpoint::{Checkpoint, CheckpointMeta};
pub use config::{
    AdamConfig, DataConfig, DatasetKind, Experiment, Fold, LrSchedule, Preset, Runtime, Schedule, Selection,
    SplitKind, SynthSpec, TrainConfig,
};
pub use cv::{cross_validate, CvOutcome, FoldResult};
pub use error::{Result, TrainError};
pub use eval::{
    evaluate, evaluate_checkpoint, open_eval, predict_items, training_predictor, EvalOptions, EvalOutcome,
    EvalReport, EvalRequest, BEST_GUESS_THRESHOLD,
};
#[doc(hidden)]
pub use fsutil::set_fault_hook;
pub use grasp_infer::DeviceKind;
pub use layout::RunLayout;
pub use log::EpochRecord;
pub use train::{
    train, train_with, BatchProgress, RunInfo, Silent, TrainObserver, TrainOptions, TrainOutcome,
};
