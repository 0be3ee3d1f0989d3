//! Every configuration builds, runs forward at S = 224 and forward + backward at a small S.
mod common;

use grasp_net::{build, AngleHead, ModelKind, NetConfig, NetOutput};
use tch::{nn, Device, Kind, Tensor};

fn check_shapes(name: &str, cfg: &NetConfig, out: &NetOutput, n: i64, size: i64) {
    let scales = if cfg.model == ModelKind::Paper && cfg.multi_scale { 3 } else { 1 };
    assert_eq!(out.scales.len(), scales, "{name}: number of scales");
    for (i, s) in out.scales.iter().enumerate() {
        let hw = size >> i;
        assert_eq!(s.quality.size(), [n, 1, hw, hw], "{name}: quality at scale {i}");
        assert_eq!(s.width.size(), [n, 1, hw, hw], "{name}: width at scale {i}");
        match cfg.angle_head() {
            AngleHead::Classes => {
                let a = s.angle.as_ref().unwrap_or_else(|| panic!("{name}: no angle maps"));
                assert_eq!(a.size(), [n, cfg.angle_bins, hw, hw], "{name}: angle at scale {i}");
                assert!(s.cos2.is_none() && s.sin2.is_none(), "{name}");
            }
            AngleHead::CosSin => {
                assert!(s.angle.is_none(), "{name}");
                assert_eq!(s.cos2.as_ref().unwrap().size(), [n, 1, hw, hw], "{name}: cos2");
                assert_eq!(s.sin2.as_ref().unwrap().size(), [n, 1, hw, hw], "{name}: sin2");
            }
        }
        for t in [&s.quality, &s.width] {
            assert!(t.isfinite().all().int64_value(&[]) == 1, "{name}: non-finite output");
        }
    }
}

#[test]
fn every_config_runs_forward_at_224() {
    for (name, cfg) in common::all_configs() {
        tch::manual_seed(0);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = build(&vs.root(), &cfg);
        let x = Tensor::rand([1, cfg.input_channels, 224, 224], (Kind::Float, Device::Cpu));
        let out = tch::no_grad(|| net.forward_t(&x, false));
        check_shapes(name, &cfg, &out, 1, 224);
        assert_eq!(net.config(), &cfg);
    }
}

#[test]
fn every_config_runs_forward_and_backward_at_small_size() {
    for (name, cfg) in common::all_configs() {
        tch::manual_seed(1);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = build(&vs.root(), &cfg);
        let x = Tensor::rand([2, cfg.input_channels, 32, 32], (Kind::Float, Device::Cpu));
        let out = net.forward_t(&x, true);
        check_shapes(name, &cfg, &out, 2, 32);
        let mut loss = Tensor::zeros([], (Kind::Float, Device::Cpu));
        for s in &out.scales {
            for t in [Some(&s.quality), s.angle.as_ref(), s.cos2.as_ref(), s.sin2.as_ref(), Some(&s.width)]
                .into_iter()
                .flatten()
            {
                loss += t.square().mean(Kind::Float);
            }
        }
        loss.backward();
        for (var, t) in vs.variables() {
            if !t.requires_grad() {
                continue; // batch-norm running statistics
            }
            let g = t.grad();
            assert!(g.defined(), "{name}: {var} got no gradient");
            assert!(g.isfinite().all().int64_value(&[]) == 1, "{name}: {var} gradient not finite");
        }
        if cfg.model == ModelKind::Paper && cfg.deformable {
            let w = vs.variables()["res5.conv2.offset.weight"].grad();
            assert!(
                w.abs().max().double_value(&[]) > 0.0,
                "{name}: zero-initialised offsets must still learn"
            );
        }
    }
}

#[test]
fn invalid_configs_are_errors() {
    let vs = nn::VarStore::new(Device::Cpu);
    let bad = [
        NetConfig { input_channels: 0, ..NetConfig::paper(4) },
        NetConfig { base_channels: 6, ..NetConfig::paper(4) },
        NetConfig { angle_bins: 0, ..NetConfig::paper(4) },
        NetConfig { deformable: false, modulated: true, ..NetConfig::paper(4) },
    ];
    for cfg in bad {
        assert!(grasp_net::try_build(&vs.root(), &cfg).is_err(), "{cfg:?}");
    }
    assert!(grasp_net::try_mult_adds(&NetConfig::paper(4), 30).is_err(), "30 is not a multiple of 4");
    assert!("resnet".parse::<ModelKind>().is_err());
    assert_eq!("GRConvNet".parse::<ModelKind>().unwrap(), ModelKind::GrConvNet);
    assert_eq!("paper".parse::<ModelKind>().unwrap(), ModelKind::Paper);
    assert_eq!("CosSin".parse::<AngleHead>().unwrap(), AngleHead::CosSin);
    assert!("bins".parse::<AngleHead>().is_err());
}
