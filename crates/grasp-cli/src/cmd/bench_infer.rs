//! `grasp bench-infer`: inference time per image at batch 1, and the decode time.
use grasp_infer::OutputMaps;
use grasp_labels::DecodeConfig;
use grasp_net::bench::{bench_infer, BenchConfig};
use grasp_net::{InferenceOptions, Layout, NetOutput, Precision};

use super::model_info::ModelArgs;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub net: ModelArgs,
    /// Input size S (pixels, a multiple of 4).
    #[arg(long, default_value_t = 224)]
    pub size: i64,
    /// libtorch intra-op threads [default: libtorch's choice, one per core].
    #[arg(long)]
    pub threads: Option<i32>,
    /// cpu, cuda or cuda:N.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// fp32 or bf16.
    #[arg(long, default_value = "fp32")]
    pub precision: String,
    /// channels-last (fast) or nchw (eager PyTorch's default).
    #[arg(long, default_value = "channels-last")]
    pub layout: String,
    /// Keep batch norm as a separate op instead of folding it into the conv.
    #[arg(long)]
    pub no_fold_bn: bool,
    /// Direct convolutions everywhere (by default the stride-1 3x3 and 9x9 convolutions run as
    /// Winograd on the CPU in fp32).
    #[arg(long)]
    pub no_winograd: bool,
    /// Direct (or, without --no-winograd, Winograd) 9x9 convolutions instead of FFT ones (by
    /// default the large kernels run as FFT on the CPU in fp32).
    #[arg(long)]
    pub no_fft: bool,
    /// Timed forward passes (at least 50).
    #[arg(long, default_value_t = 50)]
    pub iters: usize,
    /// Untimed passes first.
    #[arg(long, default_value_t = 5)]
    pub warmup: usize,
    #[arg(long)]
    pub json: bool,
    /// Also time GR-ConvNet3 in the provisioned PyTorch (eager NCHW and channels-last) beside our
    /// GR-ConvNet and paper net, alternating pass by pass, and print the ratios (JSON).
    #[arg(long)]
    pub against_pytorch: bool,
    /// --against-pytorch: timed rounds (one pass of every side each).
    #[arg(long, default_value_t = 20)]
    pub rounds: usize,
    /// --against-pytorch: images per pass.
    #[arg(long, default_value_t = 1)]
    pub batch: usize,
}

/// Full-size maps to grasps, including the copy out of libtorch: the decoding of `predict` and
/// `eval` ([`OutputMaps`]), so the time is theirs.
fn decode_full(out: &NetOutput, cfg: &DecodeConfig) -> anyhow::Result<usize> {
    Ok(OutputMaps::new(out).decode(0, cfg)?.len())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let net = args.net.config()?;
    if let Some(n) = args.threads {
        anyhow::ensure!(n >= 1, "--threads must be >= 1");
        tch::set_num_threads(n);
    }
    let device = grasp_net::parse_device(&args.device)?;
    let precision: Precision = args.precision.parse()?;
    let layout: Layout = args.layout.parse()?;
    let options = InferenceOptions {
        device,
        precision,
        layout,
        fold_bn: !args.no_fold_bn,
        winograd: !args.no_winograd,
        fft: !args.no_fft,
    };
    if args.against_pytorch {
        return against_pytorch(&args, options);
    }
    let mut decode_cfg = DecodeConfig::new(args.size as usize);
    decode_cfg.angle_bins = net.angle_bins as usize;
    let decode_fn =
        |out: &NetOutput| decode_full(out, &decode_cfg).expect("decoding the network's own output maps");
    let cfg = BenchConfig { net, size: args.size, options, warmup: args.warmup, iters: args.iters };
    let report = bench_infer(&cfg, Some(&decode_fn))?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{} {}x{} {} {} {}{}{}{} threads {}: median {:.2} ms, p90 {:.2} ms, {:.1} GFLOP/s; decode {:.2} ms",
            report.model,
            report.size,
            report.size,
            report.device,
            report.precision,
            report.layout,
            if report.fold_bn { " folded-BN" } else { "" },
            if report.winograd { " winograd" } else { "" },
            if report.fft { " fft" } else { "" },
            report.threads,
            report.median_ms,
            report.p90_ms,
            report.gflops_per_s,
            report.decode_ms.unwrap_or(f64::NAN),
        );
    }
    Ok(())
}

fn against_pytorch(args: &Args, options: InferenceOptions) -> anyhow::Result<()> {
    anyhow::ensure!(options.device == tch::Device::Cpu, "--against-pytorch runs on the CPU only");
    anyhow::ensure!(args.rounds >= 1 && args.batch >= 1, "--rounds and --batch must be >= 1");
    let cfg = grasp_train::bench_against::AgainstConfig {
        size: usize::try_from(args.size)?,
        batch: args.batch,
        threads: tch::get_num_threads().max(1) as usize,
        warmup: args.warmup.min(3),
        rounds: args.rounds,
        options,
        train_precision: Precision::Fp32,
        data: None,
    };
    let report = grasp_train::bench_against::infer_against_pytorch(&cfg)?;
    super::bench_train::print_against(&report, args.json)
}
