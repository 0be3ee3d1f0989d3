//! `grasp model-info`: parameters and multiply-adds of a configured network.
use super::net_args::NetSwitches;
use grasp_net::{ModelKind, NetConfig};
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
    #[command(flatten)]
    pub switches: NetSwitches,
}

impl ModelArgs {
    pub fn config(&self) -> anyhow::Result<NetConfig> {
        let kind: ModelKind = self.model.parse()?;
        let mut cfg = NetConfig::for_model(kind, self.input_channels);
        self.switches.apply(&mut cfg)?;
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
