//! The inference fast path (folded BN, channels-last, bf16) against the training graph.
mod common;

use grasp_net::deform::fixtures::rel_error;
use grasp_net::{
    build, GraspModel, InferenceModel, InferenceOptions, Layout, NetConfig, NetOutput, Precision,
};
use tch::{nn, Device, Kind, Tensor};

/// A net whose batch norms have non-trivial statistics and affine terms, and whose deformable
/// conv has non-zero offsets, so folding and sampling are really exercised.
fn trained(cfg: &NetConfig, size: i64) -> (nn::VarStore, Box<dyn GraspModel>) {
    tch::manual_seed(11);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = build(&vs.root(), cfg);
    for _ in 0..3 {
        let x = Tensor::rand([2, cfg.input_channels, size, size], (Kind::Float, Device::Cpu)) * 2.0;
        let _ = tch::no_grad(|| net.forward_t(&x, true));
    }
    tch::no_grad(|| {
        for (name, mut t) in vs.variables() {
            if name.contains(".bn") && (name.ends_with(".weight") || name.ends_with(".bias")) {
                let noise = t.rand_like() * 0.5 + if name.ends_with(".weight") { 0.75 } else { -0.25 };
                t.copy_(&noise);
            }
            if name.contains(".offset.") {
                t.copy_(&(t.randn_like() * 0.05));
            }
        }
    });
    (vs, net)
}

fn max_rel(a: &NetOutput, b: &NetOutput) -> f64 {
    assert_eq!(a.scales.len(), b.scales.len());
    let mut worst: f64 = 0.0;
    for (x, y) in a.scales.iter().zip(&b.scales) {
        for (p, q) in x.maps().into_iter().zip(y.maps()) {
            match (p, q) {
                (Some(p), Some(q)) => worst = worst.max(rel_error(p, q)),
                (None, None) => {}
                _ => panic!("the two outputs carry different maps"),
            }
        }
    }
    worst
}

#[test]
fn fast_fp32_path_equals_the_plain_path() {
    let size = 32;
    for (i, (name, cfg)) in common::all_configs().into_iter().enumerate() {
        let (vs, net) = trained(&cfg, size);
        let x = Tensor::rand([2, cfg.input_channels, size, size], (Kind::Float, Device::Cpu));
        let plain = tch::no_grad(|| net.forward_t(&x, false));
        let fast = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Fp32).unwrap();
        assert_eq!(fast.options().layout, Layout::ChannelsLast);
        assert!(fast.options().fold_bn);
        assert!(fast.options().winograd, "fp32 on the CPU takes the Winograd convolutions");
        assert!(fast.options().fft, "and the FFT ones");
        let out = fast.forward(&x);
        let e = max_rel(&out, &plain);
        assert!(e <= 1e-4, "{name}: fast path differs from the plain path by {e}");
        for s in &out.scales {
            assert!(s.quality.is_contiguous(), "{name}: outputs are NCHW-contiguous");
            assert_eq!(s.quality.kind(), Kind::Float);
        }
        if i > 1 && !name.starts_with("grconvnet") {
            continue;
        }
        // Folding alone, channels-last alone, and direct convolutions are exact too.
        let fastest = InferenceOptions::fastest(Device::Cpu, Precision::Fp32);
        let direct = InferenceOptions { winograd: false, fft: false, ..fastest };
        let direct_out = InferenceModel::with_options(&vs, &cfg, direct).unwrap().forward(&x);
        let no_fft = InferenceOptions { fft: false, ..fastest };
        let no_fft_out = InferenceModel::with_options(&vs, &cfg, no_fft).unwrap().forward(&x);
        if name.starts_with("grconvnet") {
            // Its 128-channel 3x3s have Winograd forms and its 9x9 an FFT one (Winograd without
            // FFT): the fast paths really took them.
            assert!(max_rel(&out, &direct_out) > 0.0, "{name}: fast output is bit-identical to direct");
            assert!(max_rel(&out, &no_fft_out) > 0.0, "{name}: FFT output is bit-identical to Winograd");
        }
        for opts in [
            direct,
            no_fft,
            InferenceOptions { winograd: false, ..fastest },
            InferenceOptions { fold_bn: true, ..InferenceOptions::eager(Device::Cpu, Precision::Fp32) },
            InferenceOptions { fold_bn: false, ..InferenceOptions::fastest(Device::Cpu, Precision::Fp32) },
            InferenceOptions::eager(Device::Cpu, Precision::Fp32),
        ] {
            let m = InferenceModel::with_options(&vs, &cfg, opts).unwrap();
            let e = max_rel(&m.forward(&x), &plain);
            assert!(e <= 1e-4, "{name} {opts:?}: {e}");
        }
    }
}

/// A traced fast path (what `grasp export` does) holds direct convolutions, not the Winograd
/// kernels' results for the example it was traced with: on another input it gives the model's
/// outputs.
#[test]
fn traced_fast_path_takes_other_inputs() {
    let cfg = NetConfig::grconvnet(4);
    let (vs, _net) = trained(&cfg, 32);
    let fast = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Fp32).unwrap();
    assert!(fast.options().winograd);
    let example = Tensor::zeros([1, 4, 32, 32], (Kind::Float, Device::Cpu));
    let mut closure = |inputs: &[Tensor]| vec![fast.forward(&inputs[0]).scales[0].quality.shallow_clone()];
    let traced = tch::no_grad(|| tch::CModule::create_by_tracing("T", "forward", &[example], &mut closure))
        .expect("tracing the fast path");
    let x = Tensor::rand([1, 4, 32, 32], (Kind::Float, Device::Cpu));
    let got = tch::no_grad(|| traced.forward_ts(&[x.shallow_clone()])).unwrap();
    let e = rel_error(&got, &fast.forward(&x).scales[0].quality);
    assert!(e <= 1e-4, "the traced module differs from the model by {e}");
}

#[test]
fn bf16_path_stays_close() {
    let size = 32;
    for cfg in [NetConfig::paper(4), NetConfig::grconvnet(4)] {
        let (vs, net) = trained(&cfg, size);
        let x = Tensor::rand([1, cfg.input_channels, size, size], (Kind::Float, Device::Cpu));
        let plain = tch::no_grad(|| net.forward_t(&x, false));
        let m = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Bf16).unwrap();
        let out = m.forward(&x);
        assert_eq!(out.scales[0].quality.kind(), Kind::Float, "bf16 outputs come back as fp32");
        let e = max_rel(&out, &plain);
        // bf16 keeps 8 significant bits; 30-odd layers deep that is a few percent.
        assert!(e < 0.1, "{}: bf16 differs by {e}", cfg.model);
        assert!(e > 0.0, "bf16 should not be bit-identical to fp32");
    }
}

#[test]
fn inference_model_owns_its_weights() {
    let cfg = common::tiny(&NetConfig::paper(4));
    let (vs, _net) = trained(&cfg, 32);
    let m = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Fp32).unwrap();
    let x = Tensor::rand([1, 4, 32, 32], (Kind::Float, Device::Cpu));
    let before = m.forward(&x);
    tch::no_grad(|| {
        for (_, mut t) in vs.variables() {
            t.copy_(&t.zeros_like());
        }
    });
    let after = m.forward(&x);
    assert_eq!(max_rel(&before, &after), 0.0);
}

#[test]
fn mismatched_configuration_is_an_error() {
    let cfg = common::tiny(&NetConfig::paper(4));
    let (vs, _net) = trained(&cfg, 32);
    let other = NetConfig { deformable: false, ..cfg.clone() };
    assert!(InferenceModel::from_trained(&vs, &other, Device::Cpu, Precision::Fp32).is_err());
    let wider = NetConfig { angle_bins: cfg.angle_bins + 1, ..cfg };
    assert!(InferenceModel::from_trained(&vs, &wider, Device::Cpu, Precision::Fp32).is_err());
    assert!(
        InferenceModel::from_trained(&vs, &NetConfig::grconvnet(4), Device::Cpu, Precision::Fp32).is_err()
    );
}
