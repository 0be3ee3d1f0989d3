//! A tiny net overfits one synthetic sample: the loss, its gradients and the optimiser connect.
mod common;

use grasp_net::{build, multi_scale_loss, LossConfig, ModelKind, NetConfig, ScaleTargets, ScaleWeights};
use tch::{nn, nn::OptimizerConfig, Device, Kind, Tensor};

const SIZE: i64 = 32;

/// A grasp blob in the middle of the image: Gaussian quality, angle class 2 of K, width 0.4;
/// coarser scales by 2x2 average pooling.
fn targets(cfg: &NetConfig) -> Vec<ScaleTargets> {
    let opts = (Kind::Float, Device::Cpu);
    let r = Tensor::arange(SIZE, opts) - (SIZE / 2) as f64;
    let d2 = r.square().view([SIZE, 1]) + r.square().view([1, SIZE]);
    let quality = (d2 / (-2.0 * 16.0)).exp().view([1, 1, SIZE, SIZE]);
    let region = quality.gt(0.3).to_kind(Kind::Float);
    let bins = Tensor::arange(cfg.angle_bins, opts);
    let angle_profile = ((bins - 2.0).square() / -2.0).exp().view([1, cfg.angle_bins, 1, 1]);
    let angle = angle_profile * &region;
    let theta = 0.6f64;
    let full = ScaleTargets {
        quality: quality.shallow_clone(),
        angle: Some(angle),
        cos2: Some(&region * (2.0 * theta).cos()),
        sin2: Some(&region * (2.0 * theta).sin()),
        width: &region * 0.4,
    };
    let pool = |t: &Tensor| t.avg_pool2d([2, 2], [2, 2], [0, 0], false, true, None::<i64>);
    let mut all = vec![full];
    for _ in 1..3 {
        let prev = all.last().unwrap();
        let next = ScaleTargets {
            quality: pool(&prev.quality),
            angle: prev.angle.as_ref().map(pool),
            cos2: prev.cos2.as_ref().map(pool),
            sin2: prev.sin2.as_ref().map(pool),
            width: pool(&prev.width),
        };
        all.push(next);
    }
    all
}

fn overfit(cfg: &NetConfig) -> (f64, f64) {
    tch::manual_seed(7);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = build(&vs.root(), cfg);
    let mut opt = nn::Adam::default().build(&vs, 3e-3).unwrap();
    let x = Tensor::rand([1, cfg.input_channels, SIZE, SIZE], (Kind::Float, Device::Cpu));
    let t = targets(cfg);
    let loss_cfg = LossConfig::default();
    let mut first = None;
    let mut last = 0.0;
    for _ in 0..40 {
        let out = net.forward_t(&x, true);
        let parts = multi_scale_loss(&out, &t, &loss_cfg);
        assert_eq!(parts.quality.len(), out.scales.len());
        let v = parts.total.double_value(&[]);
        // The total is the mean over scales of the per-scale sums.
        let n = parts.quality.len() as f64;
        let sum: f64 =
            (0..parts.quality.len()).map(|s| parts.quality[s] + parts.angle[s] + parts.width[s]).sum();
        assert!((v - sum / n).abs() < 1e-5 * (1.0 + v), "{v} vs {}", sum / n);
        first.get_or_insert(v);
        last = v;
        opt.backward_step(&parts.total);
    }
    (first.unwrap(), last)
}

#[test]
fn paper_net_overfits_one_sample() {
    let cfg = common::tiny(&NetConfig::paper(4));
    let (first, last) = overfit(&cfg);
    assert!(last < 0.5 * first, "loss {first} -> {last}");
}

#[test]
fn grconvnet_overfits_one_sample() {
    let cfg = common::tiny(&NetConfig::grconvnet(4));
    assert_eq!(cfg.model, ModelKind::GrConvNet);
    let (first, last) = overfit(&cfg);
    assert!(last < 0.5 * first, "loss {first} -> {last}");
}

#[test]
fn loss_is_zero_at_the_targets_and_uses_beta() {
    let cfg = common::tiny(&NetConfig::paper(4));
    let t = targets(&cfg);
    let as_output = |t: &[ScaleTargets]| grasp_net::NetOutput {
        scales: t
            .iter()
            .map(|s| grasp_net::ScaleOutput {
                quality: s.quality.shallow_clone(),
                angle: s.angle.as_ref().map(Tensor::shallow_clone),
                cos2: None,
                sin2: None,
                width: s.width.shallow_clone(),
            })
            .collect(),
    };
    let out = as_output(&t);
    let parts = multi_scale_loss(&out, &t, &LossConfig::default());
    assert_eq!(parts.total.double_value(&[]), 0.0);
    // Output 2 everywhere against quality labels: per pixel |2 - q| > 1 uses the linear branch
    // |x| - beta / 2; with beta = 4 everything is quadratic x^2 / (2 beta).
    let mut shifted = as_output(&t);
    shifted.scales[0].quality = shifted.scales[0].quality.ones_like() * 2.0;
    let diff = t[0].quality.ones_like() * 2.0 - &t[0].quality;
    let l1 = multi_scale_loss(&shifted, &t, &LossConfig { beta: 1.0, ..LossConfig::default() });
    let l4 = multi_scale_loss(&shifted, &t, &LossConfig { beta: 4.0, ..LossConfig::default() });
    let expect1 = (&diff - 0.5).mean(Kind::Float).double_value(&[]);
    let expect4 = (diff.square() / 8.0).mean(Kind::Float).double_value(&[]);
    assert!((l1.quality[0] - expect1).abs() < 1e-6, "{} vs {expect1}", l1.quality[0]);
    assert!((l4.quality[0] - expect4).abs() < 1e-6, "{} vs {expect4}", l4.quality[0]);
    assert!((l1.total.double_value(&[]) - expect1 / 3.0).abs() < 1e-6);
    // positive_weight 5: pixels with quality > 0 count five times, a weighted mean per term.
    let l5 = multi_scale_loss(&shifted, &t, &LossConfig { positive_weight: 5.0, ..LossConfig::default() });
    let w = t[0].quality.gt(0.0).to_kind(Kind::Float) * 4.0 + 1.0;
    let expect5 =
        ((&diff - 0.5) * &w).sum(Kind::Float).double_value(&[]) / w.sum(Kind::Float).double_value(&[]);
    assert!(t[0].quality.gt(0.0).any().int64_value(&[]) == 1, "the labels have grasp regions");
    assert!((l5.quality[0] - expect5).abs() < 1e-5, "{} vs {expect5}", l5.quality[0]);
}

#[test]
fn pixel_scale_weights_weigh_each_scale_by_its_pixel_count() {
    let cfg = common::tiny(&NetConfig::paper(4));
    let t = targets(&cfg);
    tch::manual_seed(3);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = build(&vs.root(), &cfg);
    let out =
        net.forward_t(&Tensor::rand([1, cfg.input_channels, SIZE, SIZE], (Kind::Float, Device::Cpu)), false);
    assert_eq!(out.scales.len(), 3);
    let equal = multi_scale_loss(&out, &t, &LossConfig::default());
    let pixels_cfg = LossConfig { scale_weights: ScaleWeights::Pixels, ..LossConfig::default() };
    let pixels = multi_scale_loss(&out, &t, &pixels_cfg);
    // The per-scale parts do not depend on the weighting; the totals weigh them 1:1:1 and 16:4:1.
    assert_eq!(equal.quality, pixels.quality);
    let l: Vec<f64> = (0..3).map(|s| pixels.quality[s] + pixels.angle[s] + pixels.width[s]).collect();
    let want_equal = l.iter().sum::<f64>() / 3.0;
    let want_pixels = (16.0 * l[0] + 4.0 * l[1] + l[2]) / 21.0;
    let (got_equal, got_pixels) = (equal.total.double_value(&[]), pixels.total.double_value(&[]));
    assert!((got_equal - want_equal).abs() < 1e-5, "{got_equal} vs {want_equal}");
    assert!((got_pixels - want_pixels).abs() < 1e-5, "{got_pixels} vs {want_pixels}");
    assert!((got_pixels - got_equal).abs() > 1e-4, "the scales' losses differ, so the totals must");
}

#[test]
fn equal_scale_weights_stay_out_of_a_configuration_file() {
    let json = serde_json::to_string(&LossConfig::default()).unwrap();
    assert!(!json.contains("scale_weights"), "{json}");
    let pixels = LossConfig { scale_weights: ScaleWeights::Pixels, ..LossConfig::default() };
    let json = serde_json::to_string(&pixels).unwrap();
    assert!(json.contains(r#""scale_weights":"pixels""#), "{json}");
    assert_eq!(serde_json::from_str::<LossConfig>(&json).unwrap(), pixels);
}
