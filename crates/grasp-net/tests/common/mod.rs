//! Configurations every network test runs through.
#![allow(dead_code)]
use grasp_net::{AngleHead, NetConfig};

/// (name, config): the paper net, each ablation, other inputs, and GR-ConvNet.
pub fn all_configs() -> Vec<(&'static str, NetConfig)> {
    let paper = NetConfig::paper(4);
    vec![
        ("paper", paper.clone()),
        ("paper-modulated", NetConfig { modulated: true, ..paper.clone() }),
        ("paper-no-deformable", NetConfig { deformable: false, ..paper.clone() }),
        ("paper-no-glff", NetConfig { glff: false, ..paper.clone() }),
        ("paper-single-scale", NetConfig { multi_scale: false, ..paper.clone() }),
        ("paper-cossin", NetConfig { angle_head_override: Some(AngleHead::CosSin), ..paper.clone() }),
        ("paper-tail", NetConfig { tail: true, ..paper.clone() }),
        ("paper-depth", NetConfig::paper(1)),
        ("paper-rgb", NetConfig::paper(3)),
        ("grconvnet", NetConfig::grconvnet(4)),
        ("grconvnet-depth", NetConfig::grconvnet(1)),
        (
            "grconvnet-classes",
            NetConfig { angle_head_override: Some(AngleHead::Classes), ..NetConfig::grconvnet(4) },
        ),
    ]
}

/// A cheap version of `cfg` for training-loop tests.
pub fn tiny(cfg: &NetConfig) -> NetConfig {
    NetConfig { base_channels: 8, angle_bins: 6, ..cfg.clone() }
}
