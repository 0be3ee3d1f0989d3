//! `grasp bench-train`: training throughput (library: `grasp_train::bench_train`).
use anyhow::Result;
use grasp_net::{ModelKind, Precision};
use grasp_train::{bench_train, BenchTrainConfig};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Models to time (repeatable); default both.
    #[arg(long)]
    pub model: Vec<ModelKind>,
    /// Precisions to time (repeatable); default fp32 and bf16 (mixed, fp32 master weights).
    #[arg(long)]
    pub precision: Vec<Precision>,
    #[arg(long, default_value_t = 224)]
    pub size: usize,
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Timed steps per measurement.
    #[arg(long, default_value_t = 5)]
    pub iters: usize,
    #[arg(long, default_value_t = 2)]
    pub warmup: usize,
    /// libtorch threads (the anchor used 2).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Data loader threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub workers: usize,
    /// Cornell-layout folder for the data pipeline (default: a small synthetic set in the temp folder).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let mut cfg = BenchTrainConfig {
        size: a.size,
        batch: a.batch,
        iters: a.iters,
        warmup: a.warmup,
        threads: a.threads,
        workers: a.workers,
        data: a.data,
        ..Default::default()
    };
    if !a.model.is_empty() {
        cfg.models = a.model;
    }
    if !a.precision.is_empty() {
        cfg.precisions = a.precision;
    }
    let r = bench_train(&cfg)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "training throughput at S = {}, batch {}, {} threads, {} timed steps ({})",
        r.size, r.batch, r.threads, r.iters, r.data
    );
    println!(
        "{:<10} {:<6} {:>16} {:>10} {:>12} {:>18} {:>10}",
        "model", "prec", "network samp/s", "step ms", "cpu s/step", "with data samp/s", "vs anchor"
    );
    for e in &r.entries {
        println!(
            "{:<10} {:<6} {:>16.2} {:>10.0} {:>12} {:>18.2} {:>9.2}x",
            e.model,
            e.precision,
            e.network_samples_per_s,
            e.network_step_ms_median,
            e.network_cpu_s_per_step.map_or("-".into(), |c| format!("{c:.2}")),
            e.with_data_samples_per_s,
            e.vs_anchor
        );
    }
    for (m, v) in &r.data_pipeline_samples_per_s {
        println!("data pipeline alone ({m} labels): {v:.1} samples/s");
    }
    for (m, v) in &r.bf16_speedup {
        println!("bf16 / fp32 with data ({m}): {v:.2}x");
    }
    println!(
        "anchor: GR-ConvNet PyTorch fp32, network only: {} samples/s",
        r.anchor_grconvnet_pytorch_fp32_samples_per_s
    );
    Ok(())
}
