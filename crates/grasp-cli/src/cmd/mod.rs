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

/// `--window PX|auto|checkpoint`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WindowArg {
    Px(f64),
    Auto,
    Checkpoint,
}

fn window_arg(s: &str) -> Result<WindowArg, String> {
    match s.to_ascii_lowercase().as_str() {
        "auto" => Ok(WindowArg::Auto),
        "checkpoint" => Ok(WindowArg::Checkpoint),
        _ => window_px(s).map(WindowArg::Px).map_err(|e| format!("{e}, `auto` or `checkpoint`")),
    }
}

/// A number above 0 (`--window-m`, `--focal-px`).
fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("expected a number above 0, got {s:?}")),
    }
}

/// The test-time crop window flags of `eval`, `predict` and `serve` (one home).
#[derive(clap::Args, Debug, Clone)]
pub struct WindowArgs {
    /// Test-time crop window: its side in original pixels, resampled to the net's input
    /// (`grasp calibrate-window` picks one from labelled images); `auto`: each image's window from
    /// its depth and the camera's focal length, so that objects look as large to the net as in
    /// training (`--window-m` metres of table at the image centre); or `checkpoint`: the
    /// checkpoint's pixel window. Default: `auto` in `predict` and `serve` when the checkpoint
    /// records its metres and --camera-info gives the focal length, else `checkpoint`.
    #[arg(long, value_name = "PX|auto|checkpoint", value_parser = window_arg, allow_hyphen_values = true)]
    pub window: Option<WindowArg>,
    /// With --window auto: the window's side on the table in metres (default the checkpoint's,
    /// recorded when it was trained on synthetic scenes: 0.45 for the main job).
    #[arg(long, value_name = "M", value_parser = positive, allow_hyphen_values = true)]
    pub window_m: Option<f64>,
    /// With --window auto: the camera's focal length in pixels (default the --camera-info file's,
    /// or a generated synthetic set's own).
    #[arg(long, value_name = "PX", value_parser = positive, allow_hyphen_values = true)]
    pub focal_px: Option<f64>,
}

impl WindowArgs {
    /// The choice the flags make; `default` without `--window` (`ForCamera` for the commands
    /// that act for a camera, `Checkpoint` for `eval`, whose figures must match training's).
    pub fn choice(&self, default: grasp_infer::WindowChoice) -> anyhow::Result<grasp_infer::WindowChoice> {
        use grasp_infer::WindowChoice;
        match self.window {
            Some(WindowArg::Auto) => {
                Ok(WindowChoice::Metric { window_m: self.window_m, focal_px: self.focal_px })
            }
            _ if self.window_m.is_some() || self.focal_px.is_some() => {
                anyhow::bail!("--window-m and --focal-px size the window with --window auto; add it")
            }
            Some(WindowArg::Px(w)) => Ok(WindowChoice::Px(w)),
            Some(WindowArg::Checkpoint) => Ok(WindowChoice::Checkpoint),
            None => Ok(default),
        }
    }
}

/// A count flag that must be at least 1 (`--top-n 0`, `--batch 0` were taken silently as 1).
pub(crate) fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("expected a whole number of at least 1, got {s:?}")),
    }
}
