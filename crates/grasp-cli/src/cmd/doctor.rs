//! `grasp doctor`: what libtorch this binary runs on, and whether it works.
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Report {
    libtorch_lib: Option<PathBuf>,
    torch_version: Option<String>,
    cuda_available: bool,
    cuda_devices: i64,
    cudnn_available: bool,
    threads: i32,
    tensor_check: bool,
    /// What `--precision auto` picks on this machine's CPU, and why.
    precision_auto_cpu: grasp_net::PrecisionDecision,
    /// The same on CUDA, when a device is present.
    precision_auto_cuda: Option<grasp_net::PrecisionDecision>,
    /// How the deformable conv samples on the CPU (the fused kernel, or tensor ops).
    deform_sampler_cpu: &'static str,
    /// How CPU fp32 inference's Winograd convolutions transform (fused kernels, or tensor ops).
    winograd_cpu: &'static str,
    /// How the training graph's 3x3s take their weight gradients on the CPU in fp32.
    conv_grads_cpu: &'static str,
}

/// The folder of the libtorch this process actually loaded, read from its memory map (the rpath
/// decides it, so this is the truth rather than what the build was told).
fn loaded_libtorch() -> Option<PathBuf> {
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    maps.lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .find(|p| p.ends_with("/libtorch_cpu.so"))
        .and_then(|p| PathBuf::from(p).parent().map(PathBuf::from))
}

/// pip's torch carries `version.py` beside `lib/`.
fn torch_version(lib: &std::path::Path) -> Option<String> {
    let text = std::fs::read_to_string(lib.parent()?.join("version.py")).ok()?;
    let line = text.lines().find(|l| l.starts_with("__version__"))?;
    Some(line.split(['\'', '"']).nth(1)?.to_string())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let t = tch::Tensor::from_slice(&[1.0f32, 2.0, 3.0]);
    let tensor_check = (t.sum(tch::Kind::Float).double_value(&[]) - 6.0).abs() < 1e-6;
    let lib = loaded_libtorch();
    let report = Report {
        torch_version: lib.as_deref().and_then(torch_version),
        libtorch_lib: lib,
        cuda_available: tch::Cuda::is_available(),
        cuda_devices: tch::Cuda::device_count(),
        cudnn_available: tch::Cuda::cudnn_is_available(),
        threads: tch::get_num_threads(),
        tensor_check,
        precision_auto_cpu: grasp_net::PrecisionChoice::Auto.resolve(tch::Device::Cpu),
        precision_auto_cuda: tch::Cuda::is_available()
            .then(|| grasp_net::PrecisionChoice::Auto.resolve(tch::Device::Cuda(0))),
        deform_sampler_cpu: grasp_net::deform::cpu_sampler(),
        winograd_cpu: grasp_net::winograd::cpu_transforms(),
        conv_grads_cpu: grasp_net::winograd::training_weight_grads(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let show = |p: &Option<PathBuf>| p.as_ref().map_or("not found".into(), |p| p.display().to_string());
        println!("libtorch:       {}", show(&report.libtorch_lib));
        println!("torch version:  {}", report.torch_version.as_deref().unwrap_or("unknown"));
        println!(
            "CUDA:           {} ({} devices, cuDNN {})",
            report.cuda_available, report.cuda_devices, report.cudnn_available
        );
        println!("threads:        {}", report.threads);
        let p = &report.precision_auto_cpu;
        println!("precision auto: {} on the CPU ({})", p.precision.name(), p.reason);
        if let Some(p) = &report.precision_auto_cuda {
            println!("                {} on CUDA ({})", p.precision.name(), p.reason);
        }
        println!("deform conv:    {} on the CPU, tensor ops on CUDA", report.deform_sampler_cpu);
        println!(
            "winograd:       wide 3x3 and 9x9 convs of CPU fp32 inference (9x9s as FFT), transforms: {}",
            report.winograd_cpu
        );
        println!("conv grads:     3x3 weight gradients of CPU fp32 training: {}", report.conv_grads_cpu);
        println!("tensor check:   {}", if report.tensor_check { "ok" } else { "FAILED" });
    }
    let mut problems = Vec::new();
    if report.libtorch_lib.is_none() {
        problems.push("libtorch_cpu.so is not loaded from a known folder".to_string());
    }
    match &report.torch_version {
        Some(v) if v.starts_with(EXPECTED_TORCH) => {}
        Some(v) => problems.push(format!("expected PyTorch {EXPECTED_TORCH}, found {v}")),
        None => problems.push("cannot read the torch version (version.py beside lib/)".into()),
    }
    if !report.tensor_check {
        problems.push("a tensor sum gave a wrong result".into());
    }
    anyhow::ensure!(problems.is_empty(), "doctor found problems:\n  {}", problems.join("\n  "));
    Ok(())
}

/// The PyTorch version tch 0.24 is built for.
const EXPECTED_TORCH: &str = "2.11.0";
