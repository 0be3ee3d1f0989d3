//! `grasp reproduce`: trains the paper net, each ablation and GR-ConvNet with the same seeds, data
//! and epochs on the synthetic benchmark and the real Cornell and Jacquard samples, evaluates every
//! model on the same held-apart images, and writes `docs/results/README.md` with tables and plots.
//!
//! Runs are kept under `--work`; a run whose `result.json` matches its configuration is not trained
//! again, so an interrupted reproduction continues where it stopped.
mod matrix;
mod report;
mod stats;

use anyhow::Context;
use grasp_net::Precision;
use grasp_train::{DeviceKind, EvalOptions, EvalReport, EvalRequest, TrainConfig};
use matrix::{Budget, RunResult, RunSpec};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// `quick`: small inputs and few epochs for a 2-core CPU (about an hour); `full`: the paper's
    /// schedule (224 px, 60 epochs) for a GPU.
    #[arg(long, default_value = "quick")]
    budget: Budget,
    #[arg(long, default_value = "cpu")]
    device: DeviceKind,
    /// Where the report and plots go.
    #[arg(long, default_value = "docs/results")]
    out: PathBuf,
    /// Where the training runs go (kept, so a rerun continues).
    #[arg(long, default_value = "runs/reproduce")]
    work: PathBuf,
    /// Seeds per configuration (at least three for a spread).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// The real Cornell samples (default: `$GRASP_SHARED/datasets/cornell`, else
    /// `../shared/datasets/cornell`).
    #[arg(long)]
    cornell: Option<PathBuf>,
    /// The real Jacquard samples (default like `--cornell`).
    #[arg(long)]
    jacquard: Option<PathBuf>,
    /// Only these data sets (comma separated: synthetic,cornell,jacquard).
    #[arg(long, value_delimiter = ',')]
    datasets: Vec<String>,
    /// Only these configurations (comma separated, e.g. paper,grconvnet).
    #[arg(long, value_delimiter = ',')]
    variants: Vec<String>,
    /// libtorch threads (default: libtorch's choice).
    #[arg(long)]
    threads: Option<usize>,
}

fn shared_dataset(name: &str) -> PathBuf {
    let root =
        std::env::var_os("GRASP_SHARED").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared"));
    root.join("datasets").join(name)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let started = Instant::now();
    anyhow::ensure!(args.seeds >= 1, "--seeds must be at least 1");
    let cornell = args.cornell.clone().unwrap_or_else(|| shared_dataset("cornell"));
    let jacquard = args.jacquard.clone().unwrap_or_else(|| shared_dataset("jacquard"));
    let mut specs = matrix::runs(args.budget, args.seeds, &cornell, &jacquard, &args.work);
    if !args.datasets.is_empty() {
        specs.retain(|s| args.datasets.iter().any(|d| d == s.dataset.name()));
        anyhow::ensure!(!specs.is_empty(), "--datasets {:?} selects no data set", args.datasets);
    }
    if !args.variants.is_empty() {
        specs.retain(|s| args.variants.iter().any(|v| v == s.variant.name()));
        anyhow::ensure!(!specs.is_empty(), "--variants {:?} selects no configuration", args.variants);
    }
    for d in [&cornell, &jacquard] {
        anyhow::ensure!(
            d.is_dir(),
            "data folder {} is missing (set --cornell / --jacquard or GRASP_SHARED)",
            d.display()
        );
    }
    let mut results = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let mut cfg = spec.config.clone();
        cfg.device = args.device;
        cfg.threads = args.threads;
        cfg.out =
            args.work.join(spec.dataset.name()).join(spec.variant.name()).join(format!("seed{}", spec.seed));
        eprintln!(
            "[{}/{}] {} / {} / seed {} ({:.0} s so far)",
            i + 1,
            specs.len(),
            spec.dataset,
            spec.variant.name(),
            spec.seed,
            started.elapsed().as_secs_f64()
        );
        results.push(run_one(spec, &cfg)?);
    }
    let ctx = report::Context {
        command: std::env::var("GRASP_INVOKED_AS")
            .unwrap_or_else(|_| std::env::args().collect::<Vec<_>>().join(" ")),
        budget: args.budget,
        device: args.device,
        wall_s: started.elapsed().as_secs_f64(),
        seeds: args.seeds,
    };
    let readme = report::write(&args.out, &results, &ctx)?;
    println!("report: {}", readme.display());
    Ok(())
}

/// Trains and evaluates one run, or reads the result of an earlier identical run.
fn run_one(spec: &RunSpec, cfg: &TrainConfig) -> anyhow::Result<RunResult> {
    let result_path = cfg.out.join("result.json");
    let fingerprint = matrix::fingerprint(cfg);
    if let Some(mut done) = read_result(&result_path) {
        if done.fingerprint == fingerprint {
            eprintln!("  reusing {}", result_path.display());
            if done.best_guess.is_none() {
                done.best_guess = Some(best_guess(cfg, &done.eval)?);
                write_atomic(&result_path, &serde_json::to_vec_pretty(&done)?)?;
            }
            return Ok(done);
        }
    }
    if cfg.out.exists() {
        // A stale or interrupted run of another configuration: start it afresh.
        std::fs::remove_dir_all(&cfg.out).with_context(|| format!("cannot clear {}", cfg.out.display()))?;
    }
    let outcome = grasp_train::train(cfg).with_context(|| format!("training {}", cfg.out.display()))?;
    let eval = outcome
        .test
        .clone()
        .with_context(|| format!("run {} produced no test evaluation", cfg.out.display()))?;
    let result = RunResult {
        dataset: spec.dataset,
        variant: spec.variant,
        seed: spec.seed,
        fingerprint,
        best_guess: Some(best_guess(cfg, &eval)?),
        eval,
        train_wall_s: outcome.wall_s,
        epochs: outcome.epochs_completed,
    };
    write_atomic(&result_path, &serde_json::to_vec_pretty(&result)?)?;
    Ok(result)
}

/// The run's best checkpoint on its test images, every image's best peak kept.
fn best_guess(cfg: &TrainConfig, eval: &EvalReport) -> anyhow::Result<EvalReport> {
    let checkpoint = grasp_train::RunLayout::new(&cfg.out).best();
    let req = EvalRequest {
        checkpoint: checkpoint.clone(),
        dataset: cfg.data.dataset,
        path: cfg.data.path.clone(),
        split: Some(cfg.data.split),
        top_n: cfg.top_n.max(1),
        precision: Precision::Fp32,
        device: cfg.device.device()?,
        options: EvalOptions {
            peak_threshold: Some(grasp_train::BEST_GUESS_THRESHOLD),
            ..EvalOptions::default()
        },
    };
    let (out, _) = grasp_train::evaluate_checkpoint(&req)
        .with_context(|| format!("evaluating {} (best guess)", checkpoint.display()))?;
    // Same checkpoint, same held-apart images: only the decoder's threshold differs.
    anyhow::ensure!(
        out.report.summary.images == eval.summary.images,
        "{}: the best-guess evaluation saw {} images, the test evaluation {}",
        checkpoint.display(),
        out.report.summary.images,
        eval.summary.images
    );
    Ok(out.report)
}

fn read_result(path: &Path) -> Option<RunResult> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// Writes `path` atomically ([`grasp_core::atomic`]), creating its folder first.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    grasp_core::atomic::write_bytes(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}
