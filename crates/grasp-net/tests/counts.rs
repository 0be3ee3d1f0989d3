//! Parameter and multiply-add counts.
use grasp_net::{build, mult_adds, param_count, NetConfig};
use tch::{nn, Device};

fn params(cfg: &NetConfig) -> i64 {
    let vs = nn::VarStore::new(Device::Cpu);
    let _net = build(&vs.root(), cfg);
    param_count(&vs)
}

#[test]
fn grconvnet_matches_the_official_model() {
    // Summed by hand over grconvnet3.py's layers (channel_size 32, 4 input channels).
    assert_eq!(params(&NetConfig::grconvnet(4)), 1_900_900);
    // The anchor: 11.0 G multiply-adds at 224.
    let macs = mult_adds(&NetConfig::grconvnet(4), 224) as f64;
    assert!((macs / 11.0e9 - 1.0).abs() < 0.01, "{macs}");
}

#[test]
fn paper_counts_are_consistent_with_the_ablations() {
    let full = NetConfig::paper(4);
    let no_deform = NetConfig { deformable: false, ..full.clone() };
    // The offset conv: 3x3 from 128 channels to 18, with bias.
    assert_eq!(params(&full) - params(&no_deform), 18 * 128 * 9 + 18);
    // ... and its cost at S/4 = 56 plus 4 multiply-adds per bilinear sample.
    let l = 56 * 56;
    assert_eq!(mult_adds(&full, 224) - mult_adds(&no_deform, 224), 18 * 128 * 9 * l + 4 * 128 * 9 * l);
    let modulated = NetConfig { modulated: true, ..full.clone() };
    assert_eq!(params(&modulated) - params(&full), 9 * 128 * 9 + 9);
    let single = NetConfig { multi_scale: false, ..full.clone() };
    // Two heads of 1 + 18 + 1 outputs from 128 and 64 channels.
    assert_eq!(params(&full) - params(&single), (128 + 1) * 20 + (64 + 1) * 20);
    let no_glff = NetConfig { glff: false, ..full.clone() };
    assert!(mult_adds(&no_glff, 224) < mult_adds(&full, 224));
    // Costs scale with the image area.
    let (a, b) = (mult_adds(&full, 224) as f64, mult_adds(&full, 112) as f64);
    assert!((a / b - 4.0).abs() < 0.01, "{}", a / b);
}
