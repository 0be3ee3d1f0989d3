//! `grasp bench-serve`: requests per second and latency percentiles of `grasp serve`, against a
//! server started in this process on 127.0.0.1 (library: `grasp_serve::bench`).
use super::serve::ServiceArgs;
use anyhow::Result;
use grasp_serve::bench::{bench_serve, BenchServeConfig, MAX_CONCURRENCY, MAX_REQUESTS};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// The colour PNG every request sends.
    #[arg(long, value_name = "IMG.png")]
    pub rgb: PathBuf,
    /// The depth every request sends (16-bit PNG or TIFF).
    #[arg(long, value_name = "FILE")]
    pub depth: PathBuf,
    /// Timed requests.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=MAX_REQUESTS as u64))]
    pub requests: u64,
    /// Client threads sending at once.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=MAX_CONCURRENCY as u64))]
    pub concurrency: u64,
    /// Untimed requests first.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let service = a.service.load()?;
    let cfg = BenchServeConfig {
        rgb: a.rgb.clone(),
        depth: a.depth.clone(),
        requests: a.requests as usize,
        concurrency: a.concurrency as usize,
        warmup: a.warmup,
    };
    let r = bench_serve(service, &cfg)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    let l = &r.latency_ms;
    println!(
        "{} requests, {} at once, {} libtorch threads: {:.1} requests/s; latency ms mean {:.1}, p50 {:.1}, p90 {:.1}, \
         p99 {:.1}, max {:.1}; network {:.1} ms (median)",
        r.requests, r.concurrency, r.threads, r.requests_per_s, l.mean, l.p50, l.p90, l.p99, l.max, r.predict_ms_median
    );
    Ok(())
}
