//! Timing inference at batch 1 (`grasp bench-infer`).
use std::time::Instant;

use tch::{nn, Device, Kind, Tensor};

use crate::config::NetConfig;
use crate::error::NetError;
use crate::inference::{InferenceModel, InferenceOptions};
use crate::model::NetOutput;
use crate::net::try_mult_adds;

/// At least this many timed forward passes (the floor).
pub const MIN_ITERS: usize = 50;

#[derive(Clone, Debug)]
pub struct BenchConfig {
    pub net: NetConfig,
    pub size: i64,
    pub options: InferenceOptions,
    pub warmup: usize,
    /// Timed passes; raised to [`MIN_ITERS`].
    pub iters: usize,
}

/// Timings in milliseconds per image (batch 1).
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchReport {
    pub model: String,
    pub size: i64,
    pub input_channels: i64,
    pub device: String,
    pub threads: i32,
    pub precision: String,
    pub layout: String,
    pub fold_bn: bool,
    /// Whether the stride-1 3x3 and 9x9 convolutions ran as Winograd.
    pub winograd: bool,
    /// Whether the large-kernel (9x9) convolutions ran as FFT.
    pub fft: bool,
    pub warmup: usize,
    pub iters: usize,
    pub median_ms: f64,
    pub p90_ms: f64,
    pub min_ms: f64,
    pub mean_ms: f64,
    /// Median time of the decode callback (maps to grasps), when one was given.
    pub decode_ms: Option<f64>,
    /// Grasps the last decode returned.
    pub grasps: Option<usize>,
    pub mult_adds: i64,
    /// `2 * mult_adds / median`, in 1e9 floating-point operations per second: the direct
    /// convolutions' count, so with Winograd (fewer multiply-adds) an effective rate.
    pub gflops_per_s: f64,
}

/// Linear-interpolated percentile `q` in [0, 1] of sorted samples.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

fn sync(device: Device) {
    if let Device::Cuda(i) = device {
        tch::Cuda::synchronize(i as i64);
    }
}

fn sorted_ms(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

/// Builds a randomly initialised net (the speed does not depend on the weights), converts it as
/// `cfg.options` says, and times `cfg.iters` forward passes of one `[1, C, S, S]` image after
/// `cfg.warmup` untimed ones. Each timed pass includes the input transfer and conversion and the
/// fp32 NCHW outputs; on CUDA it waits for the device. `decode`, when given, turns an output into
/// grasps (returning how many) and is timed the same way.
pub fn bench_infer(
    cfg: &BenchConfig,
    decode: Option<&dyn Fn(&NetOutput) -> usize>,
) -> Result<BenchReport, NetError> {
    cfg.net.check_input_size(cfg.size)?;
    let mult_adds = try_mult_adds(&cfg.net, cfg.size)?;
    let vs = nn::VarStore::new(Device::Cpu);
    tch::no_grad(|| crate::net::try_build(&vs.root(), &cfg.net))?;
    let model = InferenceModel::with_options(&vs, &cfg.net, cfg.options)?;
    let device = cfg.options.device;
    let x = Tensor::rand([1, cfg.net.input_channels, cfg.size, cfg.size], (Kind::Float, Device::Cpu));
    let iters = cfg.iters.max(MIN_ITERS);
    for _ in 0..cfg.warmup {
        let _ = model.forward(&x);
        sync(device);
    }
    let mut times = Vec::with_capacity(iters);
    let mut last = None;
    for _ in 0..iters {
        let t0 = Instant::now();
        let out = model.forward(&x);
        sync(device);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        last = Some(out);
    }
    let (decode_ms, grasps) = match (decode, &last) {
        (Some(f), Some(out)) => {
            let mut d = Vec::with_capacity(iters);
            let mut n = 0;
            for _ in 0..iters {
                let t0 = Instant::now();
                n = f(out);
                d.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            (Some(percentile(&sorted_ms(d), 0.5)), Some(n))
        }
        _ => (None, None),
    };
    let times = sorted_ms(times);
    let median_ms = percentile(&times, 0.5);
    Ok(BenchReport {
        model: cfg.net.model.to_string(),
        size: cfg.size,
        input_channels: cfg.net.input_channels,
        device: format!("{device:?}").to_lowercase(),
        threads: tch::get_num_threads(),
        precision: cfg.options.precision.name().into(),
        layout: cfg.options.layout.name().into(),
        fold_bn: cfg.options.fold_bn,
        winograd: cfg.options.uses_winograd(),
        fft: cfg.options.uses_fft(),
        warmup: cfg.warmup,
        iters,
        median_ms,
        p90_ms: percentile(&times, 0.9),
        min_ms: times[0],
        mean_ms: times.iter().sum::<f64>() / times.len() as f64,
        decode_ms,
        grasps,
        mult_adds,
        gflops_per_s: 2.0 * mult_adds as f64 / (median_ms * 1e-3) / 1e9,
    })
}
