//! `grasp bench-train --profile`: where one training step's time goes, per op, for each model and
//! precision of a [`BenchTrainConfig`] (network only, on one fixed batch, after the warm-up).
use crate::bench::{bench_dataset, bench_engine, model_batch, BenchTrainConfig};
use crate::error::{Result, TrainError};
use grasp_net::profile::{by_name, profile, OpTime};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct StepProfile {
    pub model: String,
    pub precision: String,
    /// Profiled steps (calls and op times are per step: summed, then divided by this).
    pub steps: usize,
    /// Wall time per profiled step (the profiler's own cost included).
    pub step_ms: f64,
    /// Ops by name, largest self time per step first.
    pub by_name: Vec<OpTime>,
    /// Ops by name and input shapes, largest self time per step first.
    pub by_shape: Vec<OpTime>,
    /// The Chrome trace written, if one was asked for.
    pub trace: Option<String>,
}

/// Profiles `cfg.iters` steps of every model and precision in `cfg`; Chrome traces to
/// `trace_dir/<model>-<precision>.json` when given.
pub fn profile_train(cfg: &BenchTrainConfig, trace_dir: Option<&Path>) -> Result<Vec<StepProfile>> {
    if cfg.iters == 0 || cfg.batch == 0 {
        return Err(TrainError::Config("bench-train --profile needs iters and batch of at least 1".into()));
    }
    if let Some(t) = cfg.threads {
        tch::set_num_threads(t.max(1) as i32);
    }
    if let Some(d) = trace_dir {
        std::fs::create_dir_all(d).map_err(|e| TrainError::io(d, e))?;
    }
    let (dir, dataset) = bench_dataset(cfg)?;
    let mut out = Vec::new();
    for &model in &cfg.models {
        let (tc, x, y) = model_batch(cfg, &dataset, &dir, model)?;
        for &precision in &cfg.precisions {
            let mut engine = bench_engine(&tc, cfg, precision)?;
            for _ in 0..cfg.warmup {
                engine.step(&x, &y);
            }
            let trace = trace_dir.map(|d| d.join(format!("{model}-{}.json", precision.name())));
            let t = Instant::now();
            let ((), ops) = profile(trace.as_deref(), || {
                for _ in 0..cfg.iters {
                    engine.step(&x, &y);
                }
            })?;
            let step_ms = 1e3 * t.elapsed().as_secs_f64() / cfg.iters as f64;
            let per_step = |ops: Vec<OpTime>| -> Vec<OpTime> {
                let k = cfg.iters as f64;
                ops.into_iter()
                    .map(|o| OpTime {
                        calls: o.calls.div_ceil(cfg.iters as u64),
                        self_ms: o.self_ms / k,
                        total_ms: o.total_ms / k,
                        ..o
                    })
                    .collect()
            };
            out.push(StepProfile {
                model: model.to_string(),
                precision: precision.name().to_string(),
                steps: cfg.iters,
                step_ms,
                by_name: per_step(by_name(&ops)),
                by_shape: per_step(ops),
                trace: trace.map(|p| p.display().to_string()),
            });
        }
    }
    Ok(out)
}
