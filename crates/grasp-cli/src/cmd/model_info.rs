//! `grasp model-info`: parameters and multiply-adds of a configured network.
use grasp_net::{AngleHead, ModelKind, NetConfig};
use tch::{nn, Device};

/// Which network, shared by `model-info` and `bench-infer`.
#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// paper or grconvnet.
    #[arg(long, default_value = "paper")]
    pub model: String,
    /// 4 = RGB-D, 1 = depth, 3 = RGB.
    #[arg(long, default_value_t = 4)]
    pub input_channels: i64,
    /// Channels at full size (32 gives 128 at S/4).
    #[arg(long)]
    pub base_channels: Option<i64>,
    /// Angle classes K (paper net).
    #[arg(long)]
    pub angle_bins: Option<i64>,
    /// Ablation: plain 3x3 conv instead of the deformable one (paper net).
    #[arg(long)]
    pub no_deformable: bool,
    /// DCNv2 modulation mask (paper net).
    #[arg(long)]
    pub modulated: bool,
    /// Ablation: no GFAB/LFEB fusion (paper net).
    #[arg(long)]
    pub no_glff: bool,
    /// Ablation: only the full-size head (paper net).
    #[arg(long)]
    pub single_scale: bool,
    /// Angle output: classes or cossin (default: the model's own).
    #[arg(long, value_name = "classes|cossin")]
    pub angle_head: Option<AngleHead>,
    /// GR-ConvNet's full-size 9x9 conv before the full-size head (paper net).
    #[arg(long)]
    pub tail: bool,
}

impl ModelArgs {
    pub fn config(&self) -> anyhow::Result<NetConfig> {
        let kind: ModelKind = self.model.parse()?;
        let mut cfg = NetConfig::for_model(kind, self.input_channels);
        if let Some(c) = self.base_channels {
            cfg.base_channels = c;
        }
        if let Some(k) = self.angle_bins {
            cfg.angle_bins = k;
        }
        if kind == ModelKind::Paper {
            cfg.deformable &= !self.no_deformable;
            cfg.modulated |= self.modulated;
            cfg.glff &= !self.no_glff;
            cfg.multi_scale &= !self.single_scale;
            cfg.tail |= self.tail;
        } else if self.no_deformable || self.modulated || self.no_glff || self.single_scale || self.tail {
            anyhow::bail!(
                "--no-deformable, --modulated, --no-glff, --single-scale and --tail apply to --model paper only"
            );
        }
        if self.angle_head.is_some() {
            cfg.angle_head_override = self.angle_head;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub net: ModelArgs,
    /// Input size S (pixels, a multiple of 4).
    #[arg(long, default_value_t = 224)]
    pub size: i64,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = args.net.config()?;
    let vs = nn::VarStore::new(Device::Cpu);
    tch::no_grad(|| grasp_net::try_build(&vs.root(), &cfg))?;
    let parameters = grasp_net::param_count(&vs);
    let mult_adds = grasp_net::try_mult_adds(&cfg, args.size)?;
    if args.json {
        let doc = serde_json::json!({
            "model": cfg.model.name(),
            "size": args.size,
            "input_channels": cfg.input_channels,
            "parameters": parameters,
            "mult_adds": mult_adds,
            "gmacs": mult_adds as f64 / 1e9,
            "config": cfg,
        });
        println!("{doc}");
    } else {
        println!("model        {}", cfg.model);
        println!("config       {}", serde_json::to_string(&cfg)?);
        println!("parameters   {parameters} ({:.2} M)", parameters as f64 / 1e6);
        println!(
            "mult-adds    {mult_adds} ({:.2} G per {}x{} image)",
            mult_adds as f64 / 1e9,
            args.size,
            args.size
        );
    }
    Ok(())
}
