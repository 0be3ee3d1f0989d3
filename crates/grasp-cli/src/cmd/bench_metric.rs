//! `grasp bench-metric`: the exact rectangle metric against a fixture file (or seeded random
//! pairs), timed beside the anchors' rasterised IoU on the same pairs.

use anyhow::Context;
use grasp_metrics::bench;
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Pairs in the format of `fixtures/rect_iou.json`; errors are then against its values.
    /// Without it, `--pairs` random pairs are generated and our exact IoU is the reference
    /// (our own errors are reported as null).
    #[arg(long)]
    fixtures: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Seed of the random pairs.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of random pairs (only without `--fixtures`).
    #[arg(long)]
    pairs: Option<usize>,
    /// Each timing repeats whole passes over the pairs until this many seconds elapsed.
    #[arg(long, default_value_t = 1.0)]
    min_seconds: f64,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.min_seconds.is_finite() && args.min_seconds > 0.0,
        "--min-seconds must be a positive number of seconds, got {}",
        args.min_seconds
    );
    let cases = match &args.fixtures {
        Some(path) => {
            anyhow::ensure!(
                args.pairs.is_none(),
                "--pairs applies to random pairs only; drop it or --fixtures"
            );
            bench::load_fixture(path).with_context(|| "reading the fixture pairs for bench-metric")?
        }
        None => {
            let n = args.pairs.unwrap_or(10_000);
            anyhow::ensure!(n > 0, "--pairs must be at least 1");
            bench::random_pairs(args.seed, n)
        }
    };
    anyhow::ensure!(!cases.is_empty(), "no pairs to measure");
    let report = bench::run(&cases, Duration::from_secs_f64(args.min_seconds));
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    let opt = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3e}"));
    println!("pairs: {} (reference: {})", report.pairs, report.reference);
    println!(
        "exact:  {:>12.0} pairs/s  max |IoU error| {}  max |angle error| {} deg  flips at 0.25: {}",
        report.pairs_per_second,
        opt(report.max_abs_iou_error),
        opt(report.max_abs_angle_error_deg),
        report.decision_flips_at_0_25
    );
    println!(
        "corner input: {:>6.0} pairs/s  max |IoU error| {}",
        report.polygon_pairs_per_second,
        opt(report.polygon_max_abs_iou_error)
    );
    println!(
        "raster: {:>12.0} pairs/s  max |IoU error| {:.4} (float corners {:.4})  flips at 0.25: {} (float corners {})",
        report.raster_pairs_per_second,
        report.raster_max_abs_iou_error,
        report.raster_float_corners_max_abs_iou_error,
        report.raster_decision_flips_at_0_25,
        report.raster_float_corners_decision_flips_at_0_25
    );
    println!("exact / raster: {:.0}x (single thread, same run)", report.speedup_vs_raster);
    Ok(())
}
