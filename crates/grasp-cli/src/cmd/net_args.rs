//! The network switches of every command that builds a network (`train`, `model-info`,
//! `bench-infer`): one definition, so the flags, their names and the refusal of the paper net's
//! parts on GR-ConvNet are the same everywhere (`model-info` spelled `--no-dcn` `--no-deformable`
//! and `train` had no `--modulated` while both kept their own copy of the rest).
use grasp_net::{AngleHead, ModelKind, NetConfig};

#[derive(clap::Args, Debug, Clone, Default)]
pub struct NetSwitches {
    /// Channels at full size (the paper: 32); S/2 has twice, S/4 four times as many.
    #[arg(long, value_name = "C")]
    pub base_channels: Option<i64>,
    /// Angle classes K (paper net; the paper: 18).
    #[arg(long, value_name = "K")]
    pub angle_bins: Option<i64>,
    /// Ablation: a plain 3x3 conv instead of the deformable one (paper net).
    #[arg(long, alias = "no-deformable")]
    pub no_dcn: bool,
    /// DCNv2 modulation mask on the deformable conv (paper net).
    #[arg(long)]
    pub modulated: bool,
    /// Ablation: no global-local feature fusion (paper net).
    #[arg(long)]
    pub no_glff: bool,
    /// Ablation: only the full-size output head (paper net).
    #[arg(long)]
    pub single_scale: bool,
    /// Angle output: classes (K maps, the paper net's) or cossin (cos 2 theta and sin 2 theta,
    /// GR-ConvNet's); default: the model's own.
    #[arg(long, value_name = "classes|cossin")]
    pub angle_head: Option<AngleHead>,
    /// GR-ConvNet's full-size 9x9 conv before the full-size head (paper net).
    #[arg(long)]
    pub tail: bool,
}

impl NetSwitches {
    /// Applies the switches given to `net`, whose model is already chosen. The paper net's parts
    /// are refused on GR-ConvNet, which has none of them (they were once silently ignored).
    pub fn apply(&self, net: &mut NetConfig) -> anyhow::Result<()> {
        let paper_only = self.no_dcn || self.modulated || self.no_glff || self.single_scale || self.tail;
        anyhow::ensure!(
            net.model == ModelKind::Paper || !paper_only,
            "--no-dcn, --modulated, --no-glff, --single-scale and --tail apply to --model paper only"
        );
        net.deformable &= !self.no_dcn;
        net.modulated |= self.modulated;
        net.glff &= !self.no_glff;
        net.multi_scale &= !self.single_scale;
        net.tail |= self.tail;
        if let Some(c) = self.base_channels {
            net.base_channels = c;
        }
        if let Some(k) = self.angle_bins {
            net.angle_bins = k;
        }
        if self.angle_head.is_some() {
            net.angle_head_override = self.angle_head;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        net: NetSwitches,
    }

    fn parse(args: &[&str]) -> NetSwitches {
        Cli::try_parse_from(std::iter::once("x").chain(args.iter().copied())).unwrap().net
    }

    #[test]
    fn the_switches_change_the_paper_net_and_nothing_else() {
        let mut net = NetConfig::for_model(ModelKind::Paper, 4);
        let before = net.clone();
        parse(&[]).apply(&mut net).unwrap();
        assert_eq!(net, before, "no flag changes nothing");
        parse(&["--no-deformable", "--no-glff", "--base-channels", "16", "--angle-bins", "12"])
            .apply(&mut net)
            .unwrap();
        assert!(!net.deformable && !net.glff && net.multi_scale && !net.tail);
        assert_eq!((net.base_channels, net.angle_bins), (16, 12));
        assert!(parse(&["--no-dcn"]).no_dcn, "the name and its alias are one flag");
    }

    #[test]
    fn the_paper_nets_parts_are_refused_on_grconvnet_but_the_shared_ones_are_not() {
        for flag in ["--no-dcn", "--modulated", "--no-glff", "--single-scale", "--tail"] {
            let mut net = NetConfig::for_model(ModelKind::GrConvNet, 4);
            let err = parse(&[flag]).apply(&mut net).unwrap_err().to_string();
            assert!(err.contains("apply to --model paper only"), "{flag}: {err}");
        }
        let mut net = NetConfig::for_model(ModelKind::GrConvNet, 4);
        parse(&["--base-channels", "16", "--angle-head", "cossin"]).apply(&mut net).unwrap();
        assert_eq!(net.base_channels, 16);
    }
}
