//! Properties of the deformable conv beyond the fixtures.
use grasp_net::deform::{deform_conv2d, ConvGeometry, DeformConfig, DeformConv2d};
use grasp_net::layers::WeightInit;
use proptest::prelude::*;
use tch::{nn, Device, Kind, Tensor};

fn rel(a: &Tensor, b: &Tensor) -> f64 {
    grasp_net::deform::fixtures::rel_error(a, b)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// With zero offsets (and a mask of ones) a deformable conv is the plain convolution.
    #[test]
    fn zero_offsets_give_the_plain_convolution(
        n in 1i64..3, c in 1i64..5, cout in 1i64..4, h in 3i64..9, w in 3i64..9,
        k in prop_oneof![Just(1i64), Just(3)], stride in 1i64..3, pad in 0i64..3, dil in 1i64..3,
        groups_pow in 0u32..2, modulated: bool, seed in 0i64..1000,
    ) {
        let groups = if c % 2 == 0 { 1i64 << groups_pow } else { 1 };
        let g = ConvGeometry::square(stride, pad, dil);
        let [ho, wo] = g.output_size([h, w], [k, k]);
        prop_assume!(ho >= 1 && wo >= 1);
        tch::manual_seed(seed);
        let opts = (Kind::Double, Device::Cpu);
        let x = Tensor::randn([n, c, h, w], opts);
        let weight = Tensor::randn([cout, c, k, k], opts);
        let bias = Tensor::randn([cout], opts);
        let offset = Tensor::zeros([n, 2 * groups * k * k, ho, wo], opts);
        let mask = modulated.then(|| Tensor::ones([n, groups * k * k, ho, wo], opts));
        let ours = deform_conv2d(&x, &offset, &weight, Some(&bias), mask.as_ref(), &g).unwrap();
        let reference = x.conv2d(&weight, Some(&bias), g.stride, g.padding, g.dilation, 1);
        prop_assert!(rel(&ours, &reference) < 1e-12, "rel error {}", rel(&ours, &reference));
    }

    /// An integer offset of (0, 1) everywhere reads the neighbour to the right: a 1x1 deformable
    /// conv then equals the plain one on the input shifted left, with zeros entering.
    #[test]
    fn integer_offsets_shift_the_input(h in 2i64..7, w in 2i64..7, seed in 0i64..1000) {
        tch::manual_seed(seed);
        let opts = (Kind::Double, Device::Cpu);
        let x = Tensor::randn([1, 2, h, w], opts);
        let weight = Tensor::randn([3, 2, 1, 1], opts);
        let offset = Tensor::cat(&[Tensor::zeros([1, 1, h, w], opts), Tensor::ones([1, 1, h, w], opts)], 1);
        let ours = deform_conv2d(&x, &offset, &weight, None, None, &ConvGeometry::default()).unwrap();
        let shifted = Tensor::cat(&[x.narrow(3, 1, w - 1), Tensor::zeros([1, 2, h, 1], opts)], 3);
        let reference = shifted.conv2d(&weight, None::<&Tensor>, [1, 1], [0, 0], [1, 1], 1);
        prop_assert!(rel(&ours, &reference) < 1e-12);
    }
}

#[test]
fn half_pixel_offset_interpolates_bilinearly() {
    let opts = (Kind::Double, Device::Cpu);
    let x = Tensor::from_slice(&[1.0f64, 3.0, 5.0, 7.0]).view([1, 1, 2, 2]);
    let weight = Tensor::ones([1, 1, 1, 1], opts);
    // At output (0, 0) sample at (0.5, 0.5): mean of the four pixels. At (1, 1) sample at
    // (1.5, 1.5): only pixel (1, 1) is inside, weighted 0.25.
    let offset = Tensor::full([1, 2, 2, 2], 0.5, opts);
    let out = deform_conv2d(&x, &offset, &weight, None, None, &ConvGeometry::default()).unwrap();
    assert!((out.double_value(&[0, 0, 0, 0]) - 4.0).abs() < 1e-12);
    assert!((out.double_value(&[0, 0, 1, 1]) - 7.0 * 0.25).abs() < 1e-12);
    // (0, 1) samples (0.5, 1.5): pixels (0, 1) and (1, 1) each weighted 0.25.
    assert!((out.double_value(&[0, 0, 0, 1]) - (3.0 + 7.0) * 0.25).abs() < 1e-12);
}

#[test]
fn bad_shapes_are_errors_not_panics() {
    let opts = (Kind::Float, Device::Cpu);
    let x = Tensor::zeros([1, 4, 6, 6], opts);
    let w = Tensor::zeros([2, 4, 3, 3], opts);
    let g = ConvGeometry::square(1, 1, 1);
    let bad_offset = Tensor::zeros([1, 17, 6, 6], opts);
    assert!(deform_conv2d(&x, &bad_offset, &w, None, None, &g).is_err());
    let offset = Tensor::zeros([1, 18, 6, 6], opts);
    let bad_w = Tensor::zeros([2, 3, 3, 3], opts);
    assert!(deform_conv2d(&x, &offset, &bad_w, None, None, &g).is_err());
    let bad_mask = Tensor::zeros([1, 8, 6, 6], opts);
    assert!(deform_conv2d(&x, &offset, &w, None, Some(&bad_mask), &g).is_err());
    let three_groups = Tensor::zeros([1, 54, 6, 6], opts);
    assert!(deform_conv2d(&x, &three_groups, &w, None, None, &g).is_err());
    assert!(deform_conv2d(&x, &offset, &w, None, None, &g).is_ok());
}

#[test]
fn fresh_layer_is_a_plain_conv_and_learns_offsets() {
    tch::manual_seed(3);
    let vs = nn::VarStore::new(Device::Cpu);
    let cfg = DeformConfig { modulated: true, ..Default::default() };
    let layer = DeformConv2d::new(&vs.root(), 3, 4, 3, cfg, WeightInit::Kaiming);
    let x = Tensor::randn([2, 3, 7, 7], (Kind::Float, Device::Cpu));
    let y = layer.forward(&x);
    let plain = x.conv2d(&layer.weight, layer.bias.as_ref(), [1, 1], [1, 1], [1, 1], 1);
    // Mask starts at sigmoid(0) = 0.5 on every sample.
    let expected = (plain - layer.bias.as_ref().unwrap().view([1, 4, 1, 1])) * 0.5
        + layer.bias.as_ref().unwrap().view([1, 4, 1, 1]);
    assert!(rel(&y, &expected) < 1e-5, "{}", rel(&y, &expected));
    assert_eq!(layer.offsets(&x).abs().max().double_value(&[]), 0.0);
    // Offsets get a gradient, so they can move away from the grid.
    y.square().sum(Kind::Float).backward();
    assert!(layer.offset.weight.grad().abs().max().double_value(&[]) > 0.0);
    assert!(layer.mask.as_ref().unwrap().weight.grad().abs().max().double_value(&[]) > 0.0);
}

#[test]
fn channels_last_input_gives_the_same_values() {
    tch::manual_seed(5);
    let opts = (Kind::Float, Device::Cpu);
    for groups in [1, 2] {
        let x = Tensor::randn([2, 8, 9, 9], opts);
        let offset = Tensor::randn([2, 18 * groups, 9, 9], opts) * 2.0;
        let mask = Tensor::rand([2, 9 * groups, 9, 9], opts);
        let w = Tensor::randn([5, 8, 3, 3], opts);
        let b = Tensor::randn([5], opts);
        let g = ConvGeometry::square(1, 1, 1);
        let a = deform_conv2d(&x, &offset, &w, Some(&b), Some(&mask), &g).unwrap();
        assert!(a.is_contiguous(), "NCHW input gives NCHW output");
        let xl = grasp_net::layers::to_channels_last(&x);
        let c = deform_conv2d(&xl, &offset, &w, Some(&b), Some(&mask), &g).unwrap();
        assert_eq!(c.stride()[1], 1, "the output keeps the channels-last layout");
        assert!(rel(&a, &c) < 1e-5, "groups {groups}: {}", rel(&a, &c));
    }
}

#[test]
fn a_kernel_larger_than_the_padded_input_is_an_error() {
    let opts = (Kind::Float, Device::Cpu);
    let x = Tensor::zeros([1, 1, 4, 4], opts);
    let w = Tensor::zeros([1, 1, 3, 3], opts);
    // Dilation 2 spans 5 pixels: no output position fits in 4.
    let g = ConvGeometry::square(2, 0, 2);
    assert_eq!(g.output_size([4, 4], [3, 3]), [0, 0]);
    let offset = Tensor::zeros([1, 18, 1, 1], opts);
    assert!(deform_conv2d(&x, &offset, &w, None, None, &g).is_err());
}
