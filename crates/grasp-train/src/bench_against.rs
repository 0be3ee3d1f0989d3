//! The runs of `bench-infer --against-pytorch` and `bench-train --against-pytorch`: our GR-ConvNet
//! and paper net beside GR-ConvNet3 in PyTorch, interleaved pass by pass (see
//! [`crate::against_pytorch`]), with the ratios the speed issue sets goals for.
use crate::against_pytorch::{
    cpu_name, interleave, Pass, PassKind, PytorchSide, Ratio, Spread, PYTORCH_LAYOUTS,
};
use crate::bench::{bench_dataset, bench_engine, model_batch, BenchTrainConfig};
use crate::error::Result;
use grasp_net::{InferenceModel, InferenceOptions, ModelKind, NetConfig, Precision};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};

#[derive(Clone, Debug)]
pub struct AgainstConfig {
    pub size: usize,
    pub batch: usize,
    /// Threads of both sides (libtorch's intra-op threads here, `torch.set_num_threads` there).
    pub threads: usize,
    pub warmup: usize,
    pub rounds: usize,
    /// Our side's inference options (device must be the CPU: the PyTorch side runs there).
    pub options: InferenceOptions,
    /// Our side's training precision.
    pub train_precision: Precision,
    /// Images for the training batch (see [`BenchTrainConfig::data`]).
    pub data: Option<std::path::PathBuf>,
}

/// One interleaved run: every side's times, and the ratios against the goals.
#[derive(Clone, Debug, Serialize)]
pub struct AgainstReport {
    pub pass: PassKind,
    pub cpu: String,
    pub size: usize,
    pub batch: usize,
    pub threads: usize,
    pub warmup: usize,
    pub rounds: usize,
    /// Our side's precision and layout (PyTorch runs fp32).
    pub ours: String,
    pub torch: String,
    /// Trainable parameters of each network (ours and PyTorch's GR-ConvNet must agree).
    pub parameters: BTreeMap<String, i64>,
    /// Multiply-adds of one sample's forward pass.
    pub mult_adds: BTreeMap<String, i64>,
    /// Wall ms of each side's pass, over the rounds.
    pub ms: BTreeMap<String, Spread>,
    pub samples_per_s: BTreeMap<String, f64>,
    /// Forward passes only: `2 * mult_adds * batch` over the median pass.
    pub gflops_per_s: BTreeMap<String, f64>,
    /// The machine's fp32 FMA peak on `threads` threads (grasp-net's probe), when measurable.
    pub peak_gflops_per_s: Option<f64>,
    pub ratios: Vec<Ratio>,
}

const OURS_GRCONVNET: &str = "ours_grconvnet";
const OURS_PAPER: &str = "ours_paper";
const TORCH_EAGER: &str = "pytorch_eager_nchw";
const TORCH_CL: &str = "pytorch_channels_last";

fn torch_name(layout: &str) -> &'static str {
    if layout == "nchw" {
        TORCH_EAGER
    } else {
        TORCH_CL
    }
}

fn ours_name(model: ModelKind) -> &'static str {
    match model {
        ModelKind::GrConvNet => OURS_GRCONVNET,
        _ => OURS_PAPER,
    }
}

fn timed(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

const MODELS: [ModelKind; 2] = [ModelKind::GrConvNet, ModelKind::Paper];

/// Our two nets (random weights: the speed does not depend on them) against PyTorch's
/// GR-ConvNet3, forward passes at batch `cfg.batch`.
pub fn infer_against_pytorch(cfg: &AgainstConfig) -> Result<AgainstReport> {
    tch::set_num_threads(cfg.threads as i32);
    let inputs = 4;
    let x = Tensor::rand(
        [cfg.batch as i64, inputs, cfg.size as i64, cfg.size as i64],
        (Kind::Float, Device::Cpu),
    );
    let mut models = Vec::new();
    let mut report = empty_report(cfg, PassKind::Infer);
    let o = &cfg.options;
    let algos = [(o.uses_winograd(), " winograd"), (o.uses_fft(), " fft")];
    let algos: String = algos.iter().filter(|a| a.0).map(|a| a.1).collect();
    report.ours = format!("{} {}{algos}", o.precision.name(), o.layout.name());
    for model in MODELS {
        let net = NetConfig::for_model(model, inputs);
        let vs = nn::VarStore::new(Device::Cpu);
        tch::no_grad(|| grasp_net::try_build(&vs.root(), &net))?;
        report.parameters.insert(ours_name(model).into(), grasp_net::param_count(&vs));
        report.mult_adds.insert(ours_name(model).into(), grasp_net::try_mult_adds(&net, cfg.size as i64)?);
        models.push((model, InferenceModel::with_options(&vs, &net, cfg.options)?));
    }
    let torch = std::cell::RefCell::new(start_pytorch(&mut report, cfg, inputs)?);
    let sides: Vec<Pass<'_>> = models
        .iter()
        .map(|(m, model)| -> Pass<'_> {
            (ours_name(*m).into(), Box::new(|| Ok(timed(|| drop(model.forward(&x))))))
        })
        .collect();
    let ms = interleave_with_pytorch(sides, &torch, cfg)?;
    // PyTorch runs the same GR-ConvNet3: the same multiply-adds as ours.
    let macs = report.mult_adds.clone();
    finish(&mut report, &ms, |name| {
        macs.get(if name == OURS_PAPER { OURS_PAPER } else { OURS_GRCONVNET }).copied()
    });
    report.peak_gflops_per_s = grasp_net::peak::fma_peak_gflops(cfg.threads);
    report.ratios = [
        Ratio::new(&ms, OURS_GRCONVNET, TORCH_EAGER, 0.6, 1.0),
        Ratio::new(&ms, OURS_GRCONVNET, TORCH_CL, 0.8, 1.0),
        Ratio::new(&ms, OURS_PAPER, TORCH_EAGER, 0.8, 1.0),
    ]
    .into_iter()
    .flatten()
    .collect();
    Ok(report)
}

/// Training steps (forward, loss, backward, Adam) of our two nets on one fixed batch against
/// GR-ConvNet3's official step in PyTorch.
pub fn train_against_pytorch(cfg: &AgainstConfig) -> Result<AgainstReport> {
    tch::set_num_threads(cfg.threads as i32);
    let bench =
        BenchTrainConfig { size: cfg.size, batch: cfg.batch, data: cfg.data.clone(), ..Default::default() };
    let (dir, dataset) = bench_dataset(&bench)?;
    let mut report = empty_report(cfg, PassKind::Train);
    report.ours = cfg.train_precision.name().to_string();
    let mut engines = Vec::new();
    for model in MODELS {
        let (tc, x, y) = model_batch(&bench, &dataset, &dir, model)?;
        let engine = bench_engine(&tc, &bench, cfg.train_precision)?;
        report.parameters.insert(ours_name(model).into(), grasp_net::param_count(&engine.vs));
        report
            .mult_adds
            .insert(ours_name(model).into(), grasp_net::try_mult_adds(&tc.experiment.net, cfg.size as i64)?);
        engines.push((model, std::cell::RefCell::new(engine), x, y));
    }
    let torch = std::cell::RefCell::new(start_pytorch(&mut report, cfg, 4)?);
    let sides: Vec<Pass<'_>> = engines
        .iter()
        .map(|(m, engine, x, y)| -> Pass<'_> {
            (
                ours_name(*m).into(),
                Box::new(move || {
                    Ok(timed(|| {
                        std::hint::black_box(engine.borrow_mut().step(x, y));
                    }))
                }),
            )
        })
        .collect();
    let ms = interleave_with_pytorch(sides, &torch, cfg)?;
    finish(&mut report, &ms, |_| None);
    let (paper, grc) = (report.mult_adds[OURS_PAPER] as f64, report.mult_adds[OURS_GRCONVNET] as f64);
    report.ratios = [
        Ratio::new(&ms, OURS_PAPER, TORCH_EAGER, 0.5, 1.0),
        Ratio::new(&ms, OURS_GRCONVNET, TORCH_EAGER, 0.5, 1.0),
        // Per multiply-add: the paper net's step over GR-ConvNet's, each divided by its count.
        Ratio::new(&ms, OURS_PAPER, OURS_GRCONVNET, 1.3, grc / paper),
    ]
    .into_iter()
    .flatten()
    .collect();
    Ok(report)
}

/// Starts PyTorch's GR-ConvNet3 (channel size 32, as ours) for `report`'s kind of pass and
/// records its version and parameter count in the report.
fn start_pytorch(report: &mut AgainstReport, cfg: &AgainstConfig, inputs: i64) -> Result<PytorchSide> {
    let torch = PytorchSide::start(report.pass, cfg.size, cfg.batch, cfg.threads, 32, inputs)?;
    report.torch.clone_from(&torch.info.torch);
    report.parameters.insert("pytorch_grconvnet".into(), torch.info.parameters);
    Ok(torch)
}

/// Our `sides`, then PyTorch in each layout, interleaved round by round.
fn interleave_with_pytorch<'a>(
    mut sides: Vec<Pass<'a>>,
    torch: &'a std::cell::RefCell<PytorchSide>,
    cfg: &AgainstConfig,
) -> Result<BTreeMap<String, Vec<f64>>> {
    for layout in PYTORCH_LAYOUTS {
        sides.push((torch_name(layout).into(), Box::new(move || torch.borrow_mut().pass(layout))));
    }
    interleave(&mut sides, cfg.warmup, cfg.rounds)
}

fn empty_report(cfg: &AgainstConfig, pass: PassKind) -> AgainstReport {
    AgainstReport {
        pass,
        cpu: cpu_name(),
        size: cfg.size,
        batch: cfg.batch,
        threads: cfg.threads,
        warmup: cfg.warmup,
        rounds: cfg.rounds,
        ours: String::new(),
        torch: String::new(),
        parameters: BTreeMap::new(),
        mult_adds: BTreeMap::new(),
        ms: BTreeMap::new(),
        samples_per_s: BTreeMap::new(),
        gflops_per_s: BTreeMap::new(),
        peak_gflops_per_s: None,
        ratios: Vec::new(),
    }
}

/// Fills the per-side spreads and rates; `macs` gives a side's multiply-adds for GFLOP/s.
fn finish(report: &mut AgainstReport, ms: &BTreeMap<String, Vec<f64>>, macs: impl Fn(&str) -> Option<i64>) {
    for (name, times) in ms {
        let spread = Spread::of(times);
        report.samples_per_s.insert(name.clone(), report.batch as f64 / (spread.median * 1e-3));
        if let Some(m) = macs(name) {
            let flops = 2.0 * m as f64 * report.batch as f64;
            report.gflops_per_s.insert(name.clone(), flops / (spread.median * 1e-3) / 1e9);
        }
        report.ms.insert(name.clone(), spread);
    }
}
