//! `grasp eval`: a checkpoint on a data set with the rectangle metric, both sweeps, the
//! false-positive checks and ms per image (library: `grasp_train::evaluate_checkpoint`); writes
//! report.md and the plots.
use anyhow::{Context, Result};
use grasp_net::Precision;
use grasp_train::{DatasetKind, DeviceKind, EvalOptions, EvalRequest, RunLayout, SplitKind};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint: its .safetensors or .json sidecar, or a run folder (its best checkpoint).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: PathBuf,
    #[arg(long)]
    pub dataset: DatasetKind,
    /// Data set folder (synthetic: a `grasp synth` folder; default the run's own synthetic set).
    #[arg(long, value_name = "DIR")]
    pub path: Option<PathBuf>,
    /// Evaluate only the held-apart part of this split (same fraction and seed as training);
    /// default every image.
    #[arg(long)]
    pub split: Option<SplitKind>,
    #[arg(long, default_value_t = 1, value_parser = super::at_least_one)]
    pub top_n: usize,
    /// Decoder peak threshold (blurred quality must exceed it; default the checkpoint's, 0.2 as
    /// GR-ConvNet's evaluation). `best-guess`: the best peak of every image, however weak.
    #[arg(long, value_name = "Q|best-guess", allow_hyphen_values = true)]
    pub peak_threshold: Option<PeakThreshold>,
    #[command(flatten)]
    pub window: super::WindowArgs,
    #[arg(long, default_value = "fp32")]
    pub precision: Precision,
    #[arg(long, default_value = "cpu")]
    pub device: DeviceKind,
    /// Images per forward pass for the timing (1 = the latency per image).
    #[arg(long, default_value_t = 1, value_parser = super::at_least_one)]
    pub batch: usize,
    #[arg(long)]
    pub threads: Option<usize>,
    /// Where report.md, eval.json and the plots go (default <run>/eval-<dataset>[-<split>]).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object (images, success_rate, jaccard_sweep, angle_sweep,
    /// center_on_object_rate, ms_per_image, ...).
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, Debug)]
pub struct PeakThreshold(f32);

impl std::str::FromStr for PeakThreshold {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s == "best-guess" {
            return Ok(Self(grasp_train::BEST_GUESS_THRESHOLD));
        }
        match s.parse::<f32>() {
            // Qualities lie in [0, 1]: a threshold below 0 keeps every pixel, one at 1 none.
            Ok(q) if (0.0..1.0).contains(&q) => Ok(Self(q)),
            _ => Err(format!("expected a quality in [0, 1) or best-guess, got {s:?}")),
        }
    }
}

pub fn run(a: Args) -> Result<()> {
    if let Some(t) = a.threads {
        tch::set_num_threads(t.max(1) as i32);
    }
    let req = EvalRequest {
        checkpoint: a.checkpoint.clone(),
        dataset: a.dataset,
        path: a.path.clone(),
        split: a.split,
        top_n: a.top_n.max(1),
        precision: a.precision,
        device: a.device.device()?,
        options: EvalOptions {
            batch: a.batch.max(1),
            peak_threshold: a.peak_threshold.map(|t| t.0),
            window: a.window.choice(grasp_infer::WindowChoice::Checkpoint)?,
            ..EvalOptions::default()
        },
    };
    let (out, ckpt) = grasp_train::evaluate_checkpoint(&req)
        .with_context(|| format!("evaluating {}", a.checkpoint.display()))?;
    let layout = RunLayout::of_checkpoint(&ckpt.sidecar);
    let dir = a.out.clone().unwrap_or_else(|| {
        let name = match a.split {
            Some(s) => format!("eval-{}-{s}", a.dataset),
            None => format!("eval-{}", a.dataset),
        };
        layout.as_ref().map_or_else(|| ckpt.sidecar.with_file_name(&name), |l| l.root.join(&name))
    });
    let history = match &layout {
        Some(l) => grasp_train::log::read(&l.log())?,
        None => Vec::new(),
    };
    let (md, plots) = grasp_train::report::write_eval_dir(&dir, &out, Some(&ckpt.meta), &history)?;
    let s = &out.report.summary;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out.report)?);
        return Ok(());
    }
    println!(
        "{} images ({}), top-{}: success {:.1} %",
        s.images,
        out.report.split,
        s.top_n,
        100.0 * s.success_rate
    );
    let line = |m: &std::collections::BTreeMap<String, f64>| {
        grasp_train::plots::sweep_points(m)
            .iter()
            .map(|(k, v)| format!("{k}: {:.1} %", 100.0 * v))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!("Jaccard sweep (30 deg): {}", line(&s.jaccard_sweep));
    println!("angle sweep (Jaccard 0.25): {}", line(&s.angle_sweep));
    if let Some(c) = s.center_on_object_rate {
        println!("top-1 centre on the object: {:.1} %", 100.0 * c);
    }
    println!(
        "{:.1} ms per image ({}, batch {})",
        out.report.ms_per_image, out.report.precision, out.report.batch
    );
    if let Some(w) = out.report.window_px {
        println!("crop window: {w} px (resampled to the net's input)");
    }
    if let (Some(m), Some(f)) = (out.report.window_m, out.report.focal_px) {
        println!("crop window: {m} m of table at a focal length of {f} px (each image's from its depth)");
    }
    println!("report:  {}", md.display());
    for p in plots {
        println!("plot:    {}", p.display());
    }
    Ok(())
}
