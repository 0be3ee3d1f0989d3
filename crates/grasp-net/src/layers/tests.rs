//! Batch-norm folding and output sizes of the layers (`super`).
use super::*;
use crate::deform::DeformConfig;

fn randomise_bn(bn: &BatchNorm2d) {
    tch::no_grad(|| {
        let c = bn.weight.size()[0];
        let opts = (Kind::Float, Device::Cpu);
        bn.weight.shallow_clone().copy_(&(Tensor::rand([c], opts) + 0.5));
        bn.bias.shallow_clone().copy_(&Tensor::randn([c], opts));
        bn.running_mean.shallow_clone().copy_(&Tensor::randn([c], opts));
        bn.running_var.shallow_clone().copy_(&(Tensor::rand([c], opts) * 2.0 + 0.1));
    });
}

fn check_fold(layer: ConvBn, x: &Tensor) {
    randomise_bn(layer.bn.as_ref().unwrap());
    let reference = tch::no_grad(|| layer.forward_t(x, false));
    let cv = Converter {
        device: Device::Cpu,
        kind: Kind::Float,
        channels_last: false,
        fold_bn: true,
        winograd: false,
        fft: false,
    };
    let folded = layer.convert(&cv);
    assert!(folded.bn.is_none(), "folding removes the batch norm");
    let y = tch::no_grad(|| folded.forward_t(x, false));
    let err = crate::deform::fixtures::rel_error(&y, &reference);
    assert!(err < 1e-5, "folded output differs by {err}");
    // Not folding keeps the BN and gives the same values.
    let kept = layer.convert(&Converter { fold_bn: false, ..cv });
    assert!(kept.bn.is_some());
    assert!(crate::deform::fixtures::rel_error(&kept.forward_t(x, false), &reference) < 1e-6);
}

#[test]
fn batch_norm_folds_into_every_conv_kind() {
    tch::manual_seed(2);
    let vs = nn::VarStore::new(Device::Cpu);
    let p = vs.root();
    let x = Tensor::randn([2, 6, 9, 9], (Kind::Float, Device::Cpu));
    let g = ConvGeometry::square(2, 1, 1);
    for bias in [false, true] {
        let q = &p / format!("plain{bias}");
        check_fold(ConvBn::plain(&(&q / "conv"), &(&q / "bn"), 6, 5, 3, g, bias, WeightInit::Xavier), &x);
        let q = &p / format!("transposed{bias}");
        let op = ConvTranspose2d::new(&(&q / "conv"), 6, 4, 4, 2, 1, 1, bias, WeightInit::Xavier);
        check_fold(ConvBn { op: ConvOp::Transposed(op), bn: Some(BatchNorm2d::new(&(&q / "bn"), 4)) }, &x);
        let q = &p / format!("deform{bias}");
        let cfg = DeformConfig { modulated: bias, bias, ..Default::default() };
        let op = DeformConv2d::new(&(&q / "conv"), 6, 3, 3, cfg, WeightInit::Kaiming);
        // Non-zero offsets, so the folded weights meet real deformed samples.
        tch::no_grad(|| op.offset.weight.shallow_clone().copy_(&(op.offset.weight.randn_like() * 0.1)));
        check_fold(ConvBn { op: ConvOp::Deform(op), bn: Some(BatchNorm2d::new(&(&q / "bn"), 3)) }, &x);
    }
}

#[test]
fn output_sizes_follow_pytorch() {
    let vs = nn::VarStore::new(Device::Cpu);
    let p = vs.root();
    let t = ConvTranspose2d::new(&(&p / "t"), 2, 2, 4, 2, 2, 1, true, WeightInit::Xavier);
    let x = Tensor::zeros([1, 2, 113, 113], (Kind::Float, Device::Cpu));
    let (hw, _) = t.macs([113, 113]);
    assert_eq!(t.forward(&x).size()[2..], hw);
    assert_eq!(hw, [225, 225]);
    let c = Conv2d::new(&(&p / "c"), 2, 3, 4, ConvGeometry::square(2, 1, 1), true, WeightInit::Kaiming);
    let (hw, macs) = c.macs([113, 113]);
    assert_eq!(c.forward(&x).size()[2..], hw);
    assert_eq!(macs, 3 * 2 * 16 * hw[0] * hw[1]);
}
