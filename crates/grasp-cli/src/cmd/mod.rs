//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod bench_infer;
pub mod bench_metric;
pub mod bench_train;
pub mod check_deform;
mod dataset_args;
pub mod dataset_stats;
pub mod doctor;
pub mod encode_labels;
pub mod eval;
pub mod export;
pub mod model_info;
pub mod pose;
pub mod predict;
pub mod reproduce;
pub mod scene_stats;
pub mod show_sample;
pub mod synth;
pub mod train;
