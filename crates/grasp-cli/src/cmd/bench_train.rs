//! `grasp bench-train`: training throughput (library: `grasp_train::bench_train`).
use anyhow::Result;
use grasp_net::{ModelKind, Precision};
use grasp_train::bench_against::{AgainstConfig, AgainstReport};
use grasp_train::bench_profile::StepProfile;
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
    /// Time GR-ConvNet3's official training step in the provisioned PyTorch (eager NCHW and
    /// channels-last) beside ours (GR-ConvNet and paper net, network only, fp32 unless one
    /// --precision is given), alternating step by step, and print the ratios.
    #[arg(long)]
    pub against_pytorch: bool,
    /// --against-pytorch: timed rounds (one step of every side each).
    #[arg(long, default_value_t = 8)]
    pub rounds: usize,
    /// Profile --iters network-only steps of each model (fp32 unless --precision is given) and
    /// print the ops that take the time, by self time per step.
    #[arg(long, conflicts_with = "against_pytorch")]
    pub profile: bool,
    /// --profile: also write each profile's Chrome trace (Perfetto, chrome://tracing) to
    /// DIR/<model>-<precision>.json.
    #[arg(long, value_name = "DIR", requires = "profile")]
    pub trace: Option<PathBuf>,
    /// --profile: rows printed per table.
    #[arg(long, default_value_t = 25)]
    pub top: usize,
}

pub fn run(a: Args) -> Result<()> {
    if a.against_pytorch {
        return against_pytorch(&a);
    }
    let profiling = a.profile;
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
    } else if profiling {
        cfg.precisions = vec![Precision::Fp32];
    }
    if profiling {
        let profiles = grasp_train::bench_profile::profile_train(&cfg, a.trace.as_deref())?;
        return print_profiles(&profiles, a.top, a.json);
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

fn print_profiles(profiles: &[StepProfile], top: usize, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(profiles)?);
        return Ok(());
    }
    for p in profiles {
        println!(
            "{} {}: {:.0} ms per step over {} profiled steps (self time per step, ms){}",
            p.model,
            p.precision,
            p.step_ms,
            p.steps,
            p.trace.as_ref().map_or(String::new(), |t| format!("; trace {t}"))
        );
        for (title, rows, shapes) in
            [("by op", &p.by_name, false), ("by op and input shapes", &p.by_shape, true)]
        {
            println!("  {title}:");
            for o in rows.iter().take(top) {
                let share = 100.0 * o.self_ms / p.step_ms;
                let shape = if shapes { format!("  {}", o.shapes) } else { String::new() };
                println!("  {:>9.1} {share:>5.1}% {:>6}x  {}{shape}", o.self_ms, o.calls, o.name);
            }
        }
    }
    Ok(())
}

fn against_pytorch(a: &Args) -> Result<()> {
    anyhow::ensure!(a.rounds >= 1 && a.batch >= 1, "--rounds and --batch must be >= 1");
    anyhow::ensure!(a.precision.len() <= 1, "--against-pytorch times one precision of ours");
    if let Some(t) = a.threads {
        anyhow::ensure!(t >= 1, "--threads must be >= 1");
        tch::set_num_threads(t as i32);
    }
    let cfg = AgainstConfig {
        size: a.size,
        batch: a.batch,
        threads: tch::get_num_threads().max(1) as usize,
        warmup: a.warmup,
        rounds: a.rounds,
        options: grasp_net::InferenceOptions::fastest(tch::Device::Cpu, Precision::Fp32),
        train_precision: a.precision.first().copied().unwrap_or(Precision::Fp32),
        data: a.data.clone(),
    };
    print_against(&grasp_train::bench_against::train_against_pytorch(&cfg)?, a.json)
}

/// Prints an interleaved run: JSON, or a table of each side and each ratio against its goal.
pub fn print_against(r: &AgainstReport, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    println!(
        "{:?} passes at S = {}, batch {}, {} threads, {} rounds interleaved; {}; ours {}, PyTorch {}",
        r.pass, r.size, r.batch, r.threads, r.rounds, r.cpu, r.ours, r.torch
    );
    for (name, s) in &r.ms {
        let gflops = r.gflops_per_s.get(name).map_or(String::new(), |g| format!(", {g:.1} GFLOP/s"));
        println!(
            "  {name:<24} median {:>8.1} ms (p10 {:.1}, p90 {:.1}), {:.2} samples/s{gflops}",
            s.median, s.p10, s.p90, r.samples_per_s[name]
        );
    }
    if let Some(p) = r.peak_gflops_per_s {
        println!("  fp32 FMA peak of {} threads: {p:.1} GFLOP/s", r.threads);
    }
    for q in &r.ratios {
        println!(
            "  {} / {}{}: {:.2} (p10 {:.2}, p90 {:.2}); goal <= {}: {}",
            q.of,
            q.over,
            if q.scale == 1.0 { String::new() } else { " per multiply-add".into() },
            q.spread.median,
            q.spread.p10,
            q.spread.p90,
            q.goal_at_most,
            if q.met { "met" } else { "NOT met" }
        );
    }
    Ok(())
}
