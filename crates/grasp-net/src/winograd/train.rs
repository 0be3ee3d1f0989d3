//! The training graph's stride-1 "same" 3x3s with their weight gradients in the F(4,3) Winograd
//! domain, through the autograd function of `csrc/winograd_train.cpp` (docs/speed.md, stops 24
//! and 26).
use std::cell::Cell;
use std::sync::OnceLock;
use tch::{Device, Kind, Tensor};

use super::{native, Winograd, F4};
use crate::deform::ConvGeometry;

/// Set to `direct` to take oneDNN's weight gradients in the training graph's 3x3s instead of the
/// Winograd-domain ones ([`conv3x3_train`]): for timing the two in one binary, and as a way
/// around the kernel should it ever misbehave. Read once per process.
pub const CONV_GRAD_ENV: &str = "GRASP_CONV_GRAD";

fn winograd_grads_enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| crate::deform::env_switch(CONV_GRAD_ENV, "winograd", "direct"))
}

/// A training-graph convolution `x * weight + bias` with stride 1, padding 1 and a 3x3 kernel,
/// its weight gradient computed in the F(4,3) Winograd domain (`dW = kron(G, G)^T sum_tiles
/// V^T (A dY A^T)`: 36 products per 16 outputs against 144 direct). The forward and the input
/// gradient take the shape's [`Path`]: Winograd convolutions over the whole tensor where
/// [`Winograd::fits`] takes it (the forward's V kept for the weight gradient), a block of tiles
/// at a time from [`Path::BLOCKED_MIN_CIN_COUT`], else oneDNN's (the forward then `conv2d`'s to
/// the bit). Under `no_grad` it is `conv2d`. `None` where it does not apply (no gradient wanted,
/// as for an inference copy's detached weights; another shape; not f32 on the CPU; under the JIT
/// tracer; built without the kernels; or [`CONV_GRAD_ENV`] = `direct`): the caller takes `conv2d`.
pub(crate) fn conv3x3_train(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    g: &ConvGeometry,
) -> Option<Tensor> {
    let geometry = g.stride == [1, 1] && g.padding == [1, 1] && g.dilation == [1, 1];
    if !(trainable(x, weight) && geometry && weight.size()[2..] == [3, 3]) {
        return None;
    }
    let mats = matrices()?;
    let mut empty = None;
    let bias = bias_or_empty(bias, &mut empty);
    let path = Path::of(&weight.size());
    native::conv3x3(x, weight, bias, path as i64, mats).ok()
}

/// Whether a training-graph conv of `x` with `weight` takes our autograd functions: a gradient
/// wanted (inference copies' detached weights and evaluation under `no_grad`, checked by the
/// kernels, keep libtorch's convs, so they compute what they did), 4-D f32 on the CPU, not under
/// the JIT tracer, the kernels built and [`CONV_GRAD_ENV`] not `direct`. The caller checks the
/// geometry.
pub(super) fn trainable(x: &Tensor, weight: &Tensor) -> bool {
    native::BUILT
        && weight.requires_grad()
        && weight.dim() == 4
        && x.dim() == 4
        && [x.kind(), weight.kind()] == [Kind::Float; 2]
        && x.device() == Device::Cpu
        && weight.device() == Device::Cpu
        && !crate::deform::tracing()
        && winograd_grads_enabled()
}

/// The kernels' copy of the F(4,3) matrices, made once per process; `None` if they rejected it.
pub(super) fn matrices() -> Option<usize> {
    static MATRICES: OnceLock<usize> = OnceLock::new();
    let mats = *MATRICES.get_or_init(|| {
        let (at, g) = F4.at_g();
        let floats = |t: &Tensor| Vec::<f32>::try_from(t.to_kind(Kind::Float).contiguous().flatten(0, -1));
        let (Ok(bt), Ok(at)) = (floats(&Tensor::from_slice(F4.bt)), floats(&at)) else { return 0 };
        native::conv3x3_matrices(F4.m, &bt, &at, &g.kron(&g).to_kind(Kind::Float).contiguous())
    });
    (mats != 0).then_some(mats)
}

/// `bias`, or an empty tensor (the kernels' "no bias") kept in `slot`.
pub(super) fn bias_or_empty<'a>(bias: Option<&'a Tensor>, slot: &'a mut Option<Tensor>) -> &'a Tensor {
    match bias {
        Some(b) => b,
        None => slot.insert(Tensor::empty([0], (Kind::Float, Device::Cpu))),
    }
}

/// How a training 3x3 runs its forward and input gradient (`csrc/winograd_train.cpp`'s `Path`, the
/// same numbers); the weight gradient is the Winograd-domain one on every path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Path {
    /// oneDNN's direct convolution: the narrowest convs, whose GEMMs in the Winograd domain are
    /// too thin to pay for the transforms.
    Direct = 0,
    /// Winograd, a cache-sized block of tiles at a time (transforms and GEMM per block), V not
    /// kept.
    Blocked = 1,
    /// Winograd over the whole tensor, V kept from the forward for the weight gradient
    /// ([`Winograd::fits`]).
    Wide = 2,
}

impl Path {
    /// `Cin * Cout` from which a narrow conv takes the blocked path: at batch 8 on the paper net's
    /// shapes, with F(4,3)'s transforms written out, it beat oneDNN at 32 -> 32 (0.90) and 64 -> 16
    /// (0.99) at 224 px, tied at 48 -> 16 and lost below (32 -> 16: 1.06, 16 -> 32: 1.17; 2048
    /// with stop 26's sparse transforms; docs/speed.md, stop 27).
    pub const BLOCKED_MIN_CIN_COUT: i64 = 1024;

    pub(crate) fn of(weight_kcij: &[i64]) -> Self {
        if Winograd::fits(weight_kcij, [1, 1], [1, 1], [1, 1]) {
            Path::Wide
        } else if weight_kcij[0] * weight_kcij[1] >= Self::BLOCKED_MIN_CIN_COUT && !UNBLOCKED.with(Cell::get)
        {
            Path::Blocked
        } else {
            Path::Direct
        }
    }
}

thread_local! {
    static UNBLOCKED: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with this thread's training 3x3s on [`Path::Direct`] where they would take
/// [`Path::Blocked`]: for racing the two pass by pass in one process (`examples/paper_cost.rs`).
/// A backward pass runs what its forward recorded.
pub fn without_blocked<R>(f: impl FnOnce() -> R) -> R {
    crate::scoped::with_set(&UNBLOCKED, true, f)
}

/// How the training graph's 3x3s take their weight gradients on the CPU in fp32, in words
/// (`grasp doctor`).
pub fn training_weight_grads() -> &'static str {
    match (native::BUILT, winograd_grads_enabled()) {
        (true, true) => "Winograd F(4,3) domain (csrc/winograd.cpp)",
        (true, false) => "oneDNN's (GRASP_CONV_GRAD=direct)",
        (false, _) => "oneDNN's (built without the native kernels)",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deform::fixtures::rel_error;

    /// The training 3x3: forward as conv2d's, input gradient as conv2d's, weight and bias
    /// gradients within F(4,3)'s rounding of conv2d's; every tile remainder, batches, no bias, a
    /// channels-last input.
    #[test]
    fn training_3x3_has_conv2d_gradients() {
        tch::manual_seed(5);
        let opts = (Kind::Float, Device::Cpu);
        let g = ConvGeometry::square(1, 1, 1);
        // Every path: direct (oneDNN forward and input gradient), blocked (several blocks, the
        // last one short; channels by 16, 8 and 1) and wide.
        for (cout, cin, n, h, w, bias, cl, path) in [
            (16, 8, 2, 13, 10, true, false, Path::Direct),
            (8, 24, 3, 8, 8, false, true, Path::Direct),
            (5, 3, 1, 1, 7, true, false, Path::Direct),
            (32, 64, 2, 50, 50, true, true, Path::Blocked),
            (60, 40, 1, 7, 9, false, false, Path::Blocked),
            (32, 96, 1, 9, 14, true, true, Path::Blocked),
            (128, 96, 2, 9, 14, true, true, Path::Wide),
            (96, 128, 1, 6, 5, false, false, Path::Wide),
        ] {
            assert_eq!(Path::of(&[cout, cin, 3, 3]), path, "{cout}x{cin}");
            let unblocked = if path == Path::Blocked { Path::Direct } else { path };
            assert_eq!(without_blocked(|| Path::of(&[cout, cin, 3, 3])), unblocked, "{cout}x{cin} unblocked");
            let weight = (Tensor::randn([cout, cin, 3, 3], opts) / 10.0).set_requires_grad(true);
            let b = bias.then(|| Tensor::randn([cout], opts).set_requires_grad(true));
            let x = Tensor::randn([n, cin, h, w], opts);
            let x = if cl { crate::layers::to_channels_last(&x) } else { x }.set_requires_grad(true);
            let dy = Tensor::randn([n, cout, h, w], opts);
            let grads = |y: Tensor| {
                let mut params = vec![&x, &weight];
                params.extend(b.as_ref());
                Tensor::run_backward(&[(y * &dy).sum(Kind::Float)], &params, false, false)
            };
            let direct = x.conv2d(&weight, b.as_ref(), [1, 1], [1, 1], [1, 1], 1);
            let ours = conv3x3_train(&x, &weight, b.as_ref(), &g);
            assert_eq!(ours.is_some(), native::BUILT, "taken wherever the kernels were built");
            let Some(ours) = ours else { continue };
            let winograd = path != Path::Direct;
            let forward_err = rel_error(&ours, &direct);
            assert!(
                if winograd { forward_err < 5e-5 } else { forward_err == 0.0 },
                "forward differs by {forward_err}"
            );
            for (i, (a, d)) in grads(ours).iter().zip(grads(direct).iter()).enumerate() {
                // F(4,3)'s rounding in a Winograd path's input gradient (a Winograd convolution,
                // as its forward); a direct one's input gradient is oneDNN's.
                let err = rel_error(a, d);
                let bound = if winograd { 5e-5 } else { 1e-5 };
                assert!(err < bound, "{cout}x{cin} on {n}x{h}x{w}: gradient {i} differs by {err}");
            }
        }
        let x = Tensor::randn([1, 4, 8, 8], opts);
        let w = Tensor::randn([128, 4, 3, 3], opts);
        assert!(conv3x3_train(&x, &w, None, &g).is_none(), "no gradient wanted: an inference weight");
        let w = w.set_requires_grad(true);
        if let Some(y) = tch::no_grad(|| conv3x3_train(&x, &w, None, &g)) {
            let direct = x.conv2d(&w, None::<Tensor>, [1, 1], [1, 1], [1, 1], 1);
            assert_eq!(f64::try_from((y - direct).abs().max()).unwrap(), 0.0, "under no_grad, conv2d");
        }
        assert!(conv3x3_train(&x, &w, None, &ConvGeometry::square(2, 1, 1)).is_none(), "stride 2");
        assert!(conv3x3_train(&x.to_kind(Kind::Double), &w, None, &g).is_none(), "f64");
        assert!(
            conv3x3_train(&x, &Tensor::randn([4, 4, 1, 1], opts).set_requires_grad(true), None, &g).is_none(),
            "1x1"
        );
    }

    /// F(4,3)'s transforms written out (the kernels' default) against the general sparse form
    /// (`native::set_generic`): the same forward and gradients but for rounding, on the blocked
    /// and the wide path, channels by 16, 8 and 1.
    #[test]
    fn written_out_transforms_match_the_sparse_form() {
        tch::manual_seed(9);
        let opts = (Kind::Float, Device::Cpu);
        let g = ConvGeometry::square(1, 1, 1);
        for (cout, cin, n, h, w) in [(40, 57, 2, 11, 13), (128, 128, 1, 9, 6)] {
            let weight = (Tensor::randn([cout, cin, 3, 3], opts) / 10.0).set_requires_grad(true);
            let x = Tensor::randn([n, cin, h, w], opts).set_requires_grad(true);
            let dy = Tensor::randn([n, cout, h, w], opts);
            let run = |generic: bool| {
                native::set_generic(generic);
                let y = conv3x3_train(&x, &weight, None, &g);
                let grads = y.as_ref().map(|y| {
                    Tensor::run_backward(&[(y * &dy).sum(Kind::Float)], &[&x, &weight], false, false)
                });
                native::set_generic(false);
                y.into_iter().chain(grads.into_iter().flatten()).collect::<Vec<_>>()
            };
            let (written, sparse) = (run(false), run(true));
            assert_eq!(
                written.len(),
                if native::BUILT { 3 } else { 0 },
                "taken wherever the kernels were built"
            );
            for (i, (a, b)) in written.iter().zip(&sparse).enumerate() {
                // Both round F(4,3)'s cancelling sums (coefficients up to 5, 8 in the output
                // transform), in other orders: a few 1e-6 apart, as each is from conv2d; a wrong
                // coefficient is off by the output's whole scale.
                let err = rel_error(a, b);
                assert!(err < 2e-5, "{cout}x{cin}: output {i} differs by {err}");
            }
        }
    }
}
