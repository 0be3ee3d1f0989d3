//! The training graph's stride-2 convs with padding 1 (the paper net's 3x3 downsamplers and 4x4
//! transposed upsamplers, GR-ConvNet's 4x4 downsamplers) through the autograd function of
//! `csrc/winograd_train.cpp`: forward and input gradient oneDNN's, the weight gradient split by
//! the phase (row and column parity) of the full-resolution side's pixels into four stride-1 3x3
//! weight gradients between half-resolution tensors, each taken in the F(4,3) Winograd domain.
//! oneDNN's weight gradient ran at a third of its forward's speed on these shapes (docs/speed.md,
//! stop 27).
use std::cell::Cell;
use tch::Tensor;

use super::native;
use super::train::{bias_or_empty, matrices, trainable};
use crate::deform::ConvGeometry;

/// Which stride-2 conv (`csrc/winograd_train.cpp`'s `Strided`, the same numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Strided {
    /// `conv2d`, stride 2, padding 1, a 3x3 kernel (any size) or a 4x4 one (even sizes).
    Down = 0,
    /// `conv_transpose2d`, stride 2, padding 1, no output padding, a 4x4 kernel.
    Up = 1,
}

/// `x.conv2d(weight, bias, 2, 1)` for the training graph ([`Strided::Down`]); `None` where it does
/// not apply (another geometry or kernel, odd sizes under a 4x4 kernel, or anything
/// [`super::train::trainable`] rules out): the caller takes `conv2d`.
pub(crate) fn conv_down_train(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    g: &ConvGeometry,
) -> Option<Tensor> {
    let geometry = g.stride == [2, 2] && g.padding == [1, 1] && g.dilation == [1, 1];
    if !(geometry && trainable(x, weight)) {
        return None;
    }
    let (k, s) = (weight.size(), x.size());
    let taken = k[2..] == [3, 3] || (k[2..] == [4, 4] && s[2] % 2 == 0 && s[3] % 2 == 0);
    taken.then(|| strided(x, weight, bias, Strided::Down)).flatten()
}

/// `x.conv_transpose2d(weight, bias, 2, 1, 0)` for the training graph ([`Strided::Up`]), as
/// [`conv_down_train`].
pub(crate) fn conv_up_train(
    x: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    stride: i64,
    padding: i64,
    output_padding: i64,
) -> Option<Tensor> {
    let geometry = (stride, padding, output_padding) == (2, 1, 0);
    let taken = geometry && trainable(x, weight) && weight.size()[2..] == [4, 4];
    taken.then(|| strided(x, weight, bias, Strided::Up)).flatten()
}

fn strided(x: &Tensor, weight: &Tensor, bias: Option<&Tensor>, kind: Strided) -> Option<Tensor> {
    if UNSTRIDED.with(Cell::get) {
        return None;
    }
    let mats = matrices()?;
    let mut empty = None;
    native::conv_strided(x, weight, bias_or_empty(bias, &mut empty), kind as i64, mats).ok()
}

thread_local! {
    static UNSTRIDED: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` with this thread's stride-2 training convs on libtorch's autograd (oneDNN's weight
/// gradients): for racing the two pass by pass in one process (`examples/paper_cost.rs`).
pub fn without_strided<R>(f: impl FnOnce() -> R) -> R {
    crate::scoped::with_set(&UNSTRIDED, true, f)
}

#[cfg(test)]
mod tests {
    use tch::{Device, Kind};

    use super::*;
    use crate::deform::fixtures::rel_error;

    /// Every stride-2 conv taken: forward and input gradient libtorch's to the bit, the weight
    /// and bias gradients within F(4,3)'s rounding of libtorch's; odd and even sizes, with and
    /// without bias, NCHW and channels-last; and the shapes it leaves to libtorch.
    #[test]
    fn strided_convs_have_libtorch_gradients() {
        tch::manual_seed(11);
        let opts = (Kind::Float, Device::Cpu);
        let g = ConvGeometry::square(2, 1, 1);
        // (kind, cin, cout, kernel, n, h, w, bias, channels-last)
        for (kind, cin, cout, kernel, n, h, w, bias, cl) in [
            (Strided::Down, 8, 16, 3, 2, 12, 10, true, false),
            (Strided::Down, 16, 8, 3, 1, 13, 9, false, true),
            (Strided::Down, 3, 5, 3, 2, 1, 2, true, false),
            (Strided::Down, 8, 12, 4, 2, 10, 14, true, true),
            (Strided::Up, 16, 8, 4, 2, 7, 9, true, true),
            (Strided::Up, 6, 10, 4, 1, 1, 5, false, false),
        ] {
            let shape =
                if kind == Strided::Up { [cin, cout, kernel, kernel] } else { [cout, cin, kernel, kernel] };
            let weight = (Tensor::randn(shape, opts) / 10.0).set_requires_grad(true);
            let b = bias.then(|| Tensor::randn([cout], opts).set_requires_grad(true));
            let x = Tensor::randn([n, cin, h, w], opts);
            let x = if cl { crate::layers::to_channels_last(&x) } else { x }.set_requires_grad(true);
            let libtorch = match kind {
                Strided::Down => x.conv2d(&weight, b.as_ref(), [2, 2], [1, 1], [1, 1], 1),
                Strided::Up => x.conv_transpose2d(&weight, b.as_ref(), [2, 2], [1, 1], [0, 0], 1, [1, 1]),
            };
            let ours = match kind {
                Strided::Down => conv_down_train(&x, &weight, b.as_ref(), &g),
                Strided::Up => conv_up_train(&x, &weight, b.as_ref(), 2, 1, 0),
            };
            assert_eq!(ours.is_some(), native::BUILT, "taken wherever the kernels were built");
            let Some(ours) = ours else { continue };
            assert_eq!(rel_error(&ours, &libtorch), 0.0, "{kind:?} {shape:?}: forward");
            let dy = Tensor::randn(libtorch.size(), opts);
            let grads = |y: &Tensor| {
                let mut params = vec![&x, &weight];
                params.extend(b.as_ref());
                Tensor::run_backward(&[(y * &dy).sum(Kind::Float)], &params, false, false)
            };
            for (i, (a, d)) in grads(&ours).iter().zip(grads(&libtorch).iter()).enumerate() {
                let err = rel_error(a, d);
                let bound = if i == 0 { 1e-6 } else { 5e-5 };
                assert!(err < bound, "{kind:?} {shape:?} on {n}x{h}x{w}: gradient {i} differs by {err}");
            }
            let other = without_strided(|| conv_down_train(&x, &weight, b.as_ref(), &g));
            assert!(other.is_none(), "without_strided leaves it to libtorch");
        }
        let w4 = Tensor::randn([4, 3, 4, 4], opts).set_requires_grad(true);
        let odd = Tensor::randn([1, 3, 9, 8], opts);
        assert!(conv_down_train(&odd, &w4, None, &g).is_none(), "4x4 on an odd size");
        assert!(conv_down_train(&odd, &w4.detach(), None, &g).is_none(), "no gradient wanted");
        let wt = Tensor::randn([3, 4, 4, 4], opts).set_requires_grad(true);
        assert!(conv_up_train(&odd, &wt, None, 2, 1, 1).is_none(), "output padding");
        assert!(conv_up_train(&odd, &wt, None, 2, 2, 0).is_none(), "padding 2");
        let w3 = Tensor::randn([4, 3, 3, 3], opts).set_requires_grad(true);
        assert!(conv_down_train(&odd, &w3, None, &ConvGeometry::square(2, 0, 1)).is_none(), "padding 0");
        if let Some(y) = tch::no_grad(|| conv_down_train(&odd, &w3, None, &g)) {
            let direct = odd.conv2d(&w3, None::<Tensor>, [2, 2], [1, 1], [1, 1], 1);
            assert_eq!(rel_error(&y, &direct), 0.0, "under no_grad, conv2d");
        }
    }
}
