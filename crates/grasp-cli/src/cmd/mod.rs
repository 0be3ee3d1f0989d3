//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod bench_infer;
pub mod bench_metric;
pub mod bench_serve;
pub mod bench_train;
pub mod calibrate_window;
pub mod check_deform;
mod dataset_args;
pub mod dataset_stats;
pub mod doctor;
pub mod encode_labels;
pub mod eval;
pub mod export;
pub mod import_grconvnet;
pub mod model_info;
mod net_args;
pub mod pose;
pub mod predict;
pub mod reproduce;
pub mod scene_stats;
pub mod serve;
pub mod show_sample;
pub mod synth;
pub mod train;

/// A crop window side in original pixels: a positive number (`--window`).
pub(crate) fn window_px(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(w) if w.is_finite() && w > 0.0 => Ok(w),
        _ => Err(format!("expected a window side in pixels above 0, got {s:?}")),
    }
}

/// A count flag that must be at least 1 (`--top-n 0`, `--batch 0` were taken silently as 1).
pub(crate) fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("expected a whole number of at least 1, got {s:?}")),
    }
}
