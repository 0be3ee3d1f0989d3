//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod doctor;
pub mod dataset_stats;
pub mod synth;
pub mod show_sample;
pub mod encode_labels;
pub mod bench_metric;
pub mod check_deform;
pub mod model_info;
pub mod bench_infer;
pub mod pose;
pub mod train;
pub mod eval;
pub mod predict;
pub mod export;
pub mod bench_train;
pub mod reproduce;
