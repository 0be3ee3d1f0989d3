//! The fused CPU kernel of the deformable conv (`csrc/deform_columns.cpp`, `Sampler::Auto` on the
//! CPU) against the tensor-op form (`Sampler::TensorOps`): the same output and the same gradient
//! of every input, over shapes, strides, padding, dilation, offset groups, masks, layouts and
//! offsets that leave the image or sit on integer positions (where bilinear sampling has a kink).
use grasp_net::deform::{deform_conv2d_sampled, fixtures::rel_error, ConvGeometry, Sampler};
use proptest::prelude::*;
use tch::{Device, Kind, Tensor};

struct Case {
    x: Tensor,
    offset: Tensor,
    mask: Option<Tensor>,
    weight: Tensor,
    bias: Tensor,
    geometry: ConvGeometry,
}

/// The output and the gradients of input, offset, mask, weight and bias (undefined where a leaf
/// does not require grad) of one forward+backward with `sampler`.
fn run(case: &Case, sampler: Sampler, grads: [bool; 3]) -> Vec<Tensor> {
    // `copy` keeps the layout (channels-last stays channels-last).
    let leaf = |t: &Tensor, g: bool| t.detach().copy().set_requires_grad(g);
    let x = leaf(&case.x, grads[0]);
    let offset = leaf(&case.offset, grads[1]);
    let mask = case.mask.as_ref().map(|m| leaf(m, grads[2]));
    let weight = leaf(&case.weight, true);
    let bias = leaf(&case.bias, true);
    let y = deform_conv2d_sampled(&x, &offset, &weight, Some(&bias), mask.as_ref(), &case.geometry, sampler)
        .unwrap();
    // A loss whose gradient differs per output element.
    (&y * y.sin()).sum(Kind::Double).backward();
    let grad = |t: &Tensor| if t.requires_grad() { t.grad() } else { Tensor::new() };
    let mut out = vec![y.detach(), grad(&x), grad(&offset), weight.grad(), bias.grad()];
    out.extend(mask.map(|m| grad(&m)));
    out
}

fn assert_same(case: &Case, grads: [bool; 3], tolerance: f64) -> Result<(), TestCaseError> {
    let fused = run(case, Sampler::Auto, grads);
    let reference = run(case, Sampler::TensorOps, grads);
    let names = ["output", "input grad", "offset grad", "weight grad", "bias grad", "mask grad"];
    for ((a, b), name) in fused.iter().zip(&reference).zip(names) {
        prop_assert_eq!(a.defined(), b.defined(), "{}", name);
        if a.defined() {
            prop_assert_eq!(a.size(), b.size(), "{}", name);
            let e = rel_error(a, b);
            prop_assert!(e < tolerance, "{}: relative error {}", name, e);
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn case(
    kind: Kind,
    [n, c, cout, h, w, k]: [i64; 6],
    geometry: ConvGeometry,
    groups: i64,
    modulated: bool,
    channels_last: bool,
    offset_scale: f64,
    integer_offsets: bool,
) -> Option<Case> {
    let [ho, wo] = geometry.output_size([h, w], [k, k]);
    if ho < 1 || wo < 1 {
        return None;
    }
    let opts = (kind, Device::Cpu);
    let x = Tensor::randn([n, c, h, w], opts);
    let x = if channels_last { grasp_net::layers::to_channels_last(&x) } else { x };
    let offset = Tensor::randn([n, 2 * groups * k * k, ho, wo], opts) * offset_scale;
    let offset = if integer_offsets { offset.round() } else { offset };
    let mask = modulated.then(|| Tensor::rand([n, groups * k * k, ho, wo], opts));
    let weight = Tensor::randn([cout, c, k, k], opts);
    let bias = Tensor::randn([cout], opts);
    Some(Case { x, offset, mask, weight, bias, geometry })
}

#[test]
fn the_fused_kernel_is_built() {
    // build/native.rs compiles it wherever libtorch's headers are found, as they are in the
    // PyTorch that xtask provisions; without it every test below would compare tensor ops to
    // themselves.
    assert!(grasp_net::deform::fused_kernel_built(), "built without csrc/deform_columns.cpp");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    #[test]
    fn fused_kernel_matches_tensor_ops_in_f64(
        n in 1i64..3, c in 1i64..7, cout in 1i64..4, h in 2i64..9, w in 2i64..9,
        k in prop_oneof![Just(1i64), Just(3), Just(2)], stride in 1i64..3, pad in 0i64..3,
        dil in 1i64..3, groups_pow in 0u32..2, modulated: bool, channels_last: bool,
        offset_scale in prop_oneof![Just(0.0), Just(0.7), Just(4.0)], integer_offsets: bool,
        grads in prop_oneof![Just([true, true, true]), Just([false, true, true]), Just([true, false, false])],
        seed in 0i64..10_000,
    ) {
        let groups = if c % 2 == 0 { 1i64 << groups_pow } else { 1 };
        let g = ConvGeometry { stride: [stride, 1], padding: [pad, pad.min(1)], dilation: [dil, 1] };
        tch::manual_seed(seed);
        let shape = [n, c, cout, h, w, k];
        let integer = integer_offsets;
        let Some(case) = case(Kind::Double, shape, g, groups, modulated, channels_last, offset_scale, integer)
        else {
            return Ok(());
        };
        assert_same(&case, grads, 1e-11)?;
    }
}

/// f32 at one of the paper net's shapes (128 channels; the sums run in another order).
#[test]
fn fused_kernel_matches_tensor_ops_in_f32_at_the_paper_shape() {
    tch::manual_seed(7);
    let g = ConvGeometry::square(1, 1, 1);
    for modulated in [false, true] {
        let case = case(Kind::Float, [2, 128, 16, 14, 14, 3], g, 1, modulated, true, 0.5, false).unwrap();
        assert_same(&case, [true, true, true], 1e-5).unwrap();
    }
}

/// Without grad mode (inference) the fused columns give the tensor ops' output, untracked.
#[test]
fn fused_kernel_without_grad() {
    tch::manual_seed(3);
    let case =
        case(Kind::Float, [1, 8, 4, 9, 9, 3], ConvGeometry::square(2, 1, 1), 2, true, true, 1.5, false)
            .unwrap();
    let [fused, reference] = [Sampler::Auto, Sampler::TensorOps].map(|s| {
        tch::no_grad(|| {
            let (m, b) = (case.mask.as_ref(), Some(&case.bias));
            deform_conv2d_sampled(&case.x, &case.offset, &case.weight, b, m, &case.geometry, s).unwrap()
        })
    });
    assert!(!fused.requires_grad());
    assert!(rel_error(&fused, &reference) < 1e-5);
}

/// bf16 input (mixed-precision training): the kernel samples in f32 and hands the matmul bf16
/// columns; the tensor-op form samples in f32 and casts. The same to bf16's precision.
#[test]
fn fused_kernel_matches_tensor_ops_in_bf16() {
    tch::manual_seed(11);
    let g = ConvGeometry::square(1, 1, 1);
    let case = case(Kind::BFloat16, [2, 64, 16, 12, 12, 3], g, 1, true, true, 0.8, false).unwrap();
    assert_same(&case, [true, true, true], 2e-2).unwrap();
}

/// `with_sampler` makes `Sampler::Auto` mean tensor ops on this thread only while it runs: the
/// result equals the tensor-op form's to the last bit, and the fused kernel's afterwards.
#[test]
fn with_sampler_switches_auto_for_the_closure_only() {
    use grasp_net::deform::with_sampler;
    tch::manual_seed(5);
    let case =
        case(Kind::Float, [1, 8, 4, 7, 7, 3], ConvGeometry::square(1, 1, 1), 1, false, true, 1.0, false)
            .unwrap();
    let run = |s: Sampler| {
        let b = Some(&case.bias);
        deform_conv2d_sampled(&case.x, &case.offset, &case.weight, b, None, &case.geometry, s).unwrap()
    };
    let reference = run(Sampler::TensorOps);
    let fused = run(Sampler::Auto);
    // The two forms round differently here (fixed seed), so equality tells them apart.
    assert!(!fused.equal(&reference));
    let forced = with_sampler(Sampler::TensorOps, || run(Sampler::Auto));
    assert!(forced.equal(&reference));
    assert!(run(Sampler::Auto).equal(&fused));
}

/// Under the JIT tracer the op samples with tensor ops: the traced module computes from its
/// inputs (a second input and offset give the eager result), not from the example's columns,
/// which is what the fused kernel's opaque loops would have left it.
#[test]
fn a_traced_deform_conv_recomputes_its_columns() {
    tch::manual_seed(9);
    let make = || {
        case(Kind::Float, [1, 8, 4, 7, 7, 3], ConvGeometry::square(1, 1, 1), 1, false, true, 1.0, false)
            .unwrap()
    };
    let (example, other) = (make(), make());
    let (weight, bias, g) = (example.weight.shallow_clone(), example.bias.shallow_clone(), example.geometry);
    let eager = |x: &Tensor, o: &Tensor| {
        deform_conv2d_sampled(x, o, &weight, Some(&bias), None, &g, Sampler::Auto).unwrap()
    };
    let mut closure = |inputs: &[Tensor]| vec![eager(&inputs[0], &inputs[1])];
    let module = tch::no_grad(|| {
        tch::CModule::create_by_tracing(
            "Deform",
            "forward",
            &[example.x.shallow_clone(), example.offset.shallow_clone()],
            &mut closure,
        )
    })
    .unwrap();
    let traced = tch::no_grad(|| module.forward_ts(&[&other.x, &other.offset])).unwrap();
    let reference = tch::no_grad(|| eager(&other.x, &other.offset));
    assert!(rel_error(&traced, &reference) < 1e-5, "{}", rel_error(&traced, &reference));
}
