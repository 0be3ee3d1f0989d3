//! FFT convolutions for the large kernels of CPU fp32 inference: GR-ConvNet's 9x9 `conv6` (32 ->
//! 32 channels at the full input size, 38 % of its multiply-adds) and the paper net's optional 9x9
//! `tail`.
//!
//! Overlap-save: the padded input is cut into `side x side` windows that overlap by `k - 1`
//! pixels, each window's real FFT is multiplied by the kernel's, and the first `side - k + 1` rows
//! and columns of each inverse FFT are that tile of the output. Per frequency the product over
//! channels is one matrix product, `[tiles, Cin] x [Cin, Cout]` in complex numbers, done as one
//! real batched GEMM (`[tiles, 2 Cin] x [2 Cin, 2 Cout]`: libtorch's complex `bmm` on the CPU ran
//! 20x slower here). A 64-point FFT and a 9x9 kernel make 56-pixel tiles: 2112 frequencies per
//! tile of 3136 outputs, so the GEMM does about 1/20 of the direct convolution's multiply-adds, and
//! the FFTs (libtorch's) cost about as much as that GEMM.
//!
//! The side is chosen per input size from sizes with small prime factors, by the number of (tile,
//! frequency) pairs, which tracked the measured time within about 10 % for sides 64 to 96 on 224
//! and 225 px (GR-ConvNet's `conv6` runs at 225 px: 84, 3 x 3 tiles of 76, where 56-pixel tiles
//! would take 5 x 5). The kernel's spectrum for a side is computed on first use and kept.
//! (Computing the one row and column past 4 x 4 tiles of 56 directly instead was slower, 44 ms
//! against 36.)
//!
//! Winograd (`crate::winograd`) stays the form of the 3x3s, where an FFT's transforms outweigh
//! its savings.
//!
//! Numerics: fp32 FFTs differ from the direct convolution by about 1e-6 relative (the tests
//! below), less than Winograd's F(4,3).
use std::cell::OnceCell;
use tch::{Device, Kind, Tensor};

/// FFT sides to choose from: products of 2, 3, 5 and 7 (fast in libtorch's FFT; a side of 76 or
/// 68, with a factor 19 or 17, took 1.3-1.8x the time its pairs predict).
const SIDES: [i64; 15] = [32, 36, 40, 42, 48, 54, 56, 60, 64, 70, 72, 80, 84, 90, 96];

/// The largest kernel taken: its tiles in the smallest side are still more than half the side.
const MAX_KERNEL: i64 = 15;

/// A stride-1, zero-padded "same" cross-correlation with a large odd square kernel, by FFT.
pub struct FftConv {
    /// `[Cout, Cin, k, k]`, f64 on the CPU (the spectra's source).
    weight: Tensor,
    /// Per side of [`SIDES`], once used: the weight's [`spectrum`].
    spectra: [OnceCell<Tensor>; SIDES.len()],
    /// `[Cout]`
    bias: Tensor,
}

/// `conj(rfft2(weight zero-padded to side x side))`, real-expanded: `[side (side/2 + 1), 2 Cin,
/// 2 Cout]` fp32, rows `(c, re | im)` of the input, columns `(o, re | im)` of the output, so that
/// a real GEMM computes the complex product.
fn spectrum(weight: &Tensor, side: i64) -> Tensor {
    let size = weight.size();
    let (cout, cin, kernel) = (size[0], size[1], size[2]);
    let w = weight.constant_pad_nd([0, side - kernel, 0, side - kernel]);
    // [f, Cin, Cout] of rfft2(w); the correlation takes its conjugate, re - i im.
    let wf = w.fft_rfft2(None::<&[i64]>, [-2, -1], "backward").reshape([cout, cin, -1]).permute([2, 1, 0]);
    let (re, im) = (wf.real(), wf.imag());
    // y_re = x_re re + x_im im, y_im = x_im re - x_re im.
    let from_re = Tensor::stack(&[&re, &(-&im)], -1);
    let from_im = Tensor::stack(&[&im, &re], -1);
    let w = Tensor::stack(&[from_re, from_im], 2).reshape([-1, 2 * cin, 2 * cout]);
    w.to_kind(Kind::Float).contiguous()
}

/// The index in [`SIDES`] of the side with the fewest (tile, frequency) pairs for `h x w`.
fn side_for(kernel: i64, h: i64, w: i64) -> usize {
    let cost = |side: i64| {
        let tile = side - kernel + 1;
        ((h + tile - 1) / tile) * ((w + tile - 1) / tile) * side * (side / 2 + 1)
    };
    (0..SIDES.len()).min_by_key(|&i| cost(SIDES[i])).unwrap_or(0)
}

impl FftConv {
    /// Whether a convolution of this shape has an FFT form here that pays: an odd square kernel
    /// of 7 to 15, stride 1, dilation 1, "same" padding, at least 16 channels in and out.
    /// Measured on the 2-core AVX2 EPYC (`examples/winograd_vs_conv.rs`, time over oneDNN's direct
    /// conv, channels-last, batch 1; docs/speed.md, stop 24): 9x9 32 -> 32 at 225 px 0.49 (Winograd
    /// 0.66); GR-ConvNet's conv1, 4 -> 32, 1.42 (left direct).
    pub fn fits(weight_kcij: &[i64], stride: [i64; 2], padding: [i64; 2], dilation: [i64; 2]) -> bool {
        let &[k, c, kh, kw] = weight_kcij else { return false };
        let large = (7..=MAX_KERNEL).contains(&kh) && kh % 2 == 1;
        large
            && kh == kw
            && c >= 16
            && k >= 16
            && stride == [1, 1]
            && dilation == [1, 1]
            && padding == [(kh - 1) / 2; 2]
    }

    /// For a `[Cout, Cin, k, k]` cross-correlation weight (any kind; transformed in f64, its
    /// spectra stored in fp32 on the CPU) and an optional bias.
    pub fn new(weight: &Tensor, bias: Option<&Tensor>) -> Self {
        let cout = weight.size()[0];
        let weight = weight.detach().to_device(Device::Cpu).to_kind(Kind::Double).contiguous();
        let bias = match bias {
            Some(b) => b.detach().to_device(Device::Cpu).to_kind(Kind::Float).contiguous(),
            None => Tensor::zeros([cout], (Kind::Float, Device::Cpu)),
        };
        Self { weight, spectra: Default::default(), bias }
    }

    /// `x` `[N, Cin, H, W]` fp32 on the CPU, any memory layout; the output `[N, Cout, H, W]` is
    /// channels-last.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let [n, c, h, w] = x.size()[..] else { panic!("FftConv::forward takes a 4-D input") };
        let (o, k) = (self.bias.size()[0], self.weight.size()[2]);
        let which = side_for(k, h, w);
        let side = SIDES[which];
        let rhs = self.spectra[which].get_or_init(|| spectrum(&self.weight, side));
        let (pad, tile, half) = ((k - 1) / 2, side - k + 1, side / 2 + 1);
        let (rows, cols) = ((h + tile - 1) / tile, (w + tile - 1) / tile);
        let xp = x
            .permute([0, 2, 3, 1])
            .constant_pad_nd([0, 0, pad, cols * tile + k - 1 - w - pad, pad, rows * tile + k - 1 - h - pad])
            .contiguous();
        let s = xp.stride();
        // [n, rows, cols, side, side, C] overlapping windows, channels innermost.
        let windows = xp.as_strided(
            [n, rows, cols, side, side, c],
            [s[0], tile * s[1], tile * s[2], s[1], s[2], s[3]],
            None,
        );
        let spectra = windows.fft_rfft2(None::<&[i64]>, [3, 4], "backward");
        // [frequencies, tiles, 2 Cin] for the GEMM.
        let lhs = spectra.view_as_real().permute([3, 4, 0, 1, 2, 5, 6]);
        let lhs = lhs.reshape([side * half, n * rows * cols, 2 * c]);
        let prod = lhs.bmm(rhs).view([side, half, n, rows, cols, o, 2].as_slice()).view_as_complex();
        let y =
            prod.permute([2, 3, 4, 0, 1, 5]).fft_irfft2(Some([side, side].as_slice()), [3, 4], "backward");
        let y = y.narrow(3, 0, tile).narrow(4, 0, tile).permute([0, 1, 3, 2, 4, 5]);
        let y = y.reshape([n, rows * tile, cols * tile, o]).narrow(1, 0, h).narrow(2, 0, w);
        (y + &self.bias).permute([0, 3, 1, 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::winograd::tests::{rel_error, ConvCase};

    fn check(cout: i64, cin: i64, kernel: i64, batch: i64, h: i64, w: i64, bias: bool) {
        let ConvCase { weight, bias: b, x, direct } = ConvCase::random(cout, cin, kernel, batch, h, w, bias);
        let y = FftConv::new(&weight, b.as_ref()).forward(&x);
        assert_eq!(y.size(), direct.size());
        let err = rel_error(&y, &direct);
        assert!(err < 1e-5, "{cout}x{cin}x{kernel}x{kernel} on {batch}x{h}x{w}: {err}");
    }

    #[test]
    fn matches_a_direct_9x9_convolution() {
        tch::manual_seed(2);
        // One tile exactly, several with a remainder, a single pixel; batches, no bias, more
        // output than input channels, a 7x7.
        check(16, 16, 9, 1, 56, 56, true);
        check(17, 20, 9, 2, 130, 61, false);
        check(24, 16, 9, 3, 1, 1, true);
        check(16, 16, 7, 1, 40, 9, true);
        // Large enough for other sides, and the same layer at two sizes (two spectra kept).
        check(16, 16, 9, 1, 225, 300, true);
        check(16, 16, 9, 2, 225, 60, true);
        let weight = Tensor::randn([16, 16, 9, 9], (Kind::Float, Device::Cpu)) / 100.0;
        let conv = FftConv::new(&weight, None);
        for s in [224, 100, 224] {
            let x = Tensor::randn([1, 16, s, s], (Kind::Float, Device::Cpu));
            let direct = x.conv2d(&weight, None::<Tensor>, [1, 1], [4, 4], [1, 1], 1);
            assert!(rel_error(&conv.forward(&x), &direct) < 1e-5, "{s} px");
        }
    }

    #[test]
    fn takes_any_input_layout() {
        tch::manual_seed(3);
        let weight = Tensor::randn([16, 16, 9, 9], (Kind::Float, Device::Cpu)) / 100.0;
        let x = Tensor::randn([2, 16, 30, 70], (Kind::Float, Device::Cpu));
        let conv = FftConv::new(&weight, None);
        let nchw = conv.forward(&x);
        let nhwc = conv.forward(&crate::layers::to_channels_last(&x));
        let strided = conv.forward(&x.transpose(2, 3).contiguous().transpose(2, 3));
        assert!(rel_error(&nhwc, &nchw) < 1e-6 && rel_error(&strided, &nchw) < 1e-6);
        let direct = x.conv2d(&weight, None::<Tensor>, [1, 1], [4, 4], [1, 1], 1);
        assert!(rel_error(&nchw, &direct) < 1e-5);
    }

    /// The side of fewest (tile, frequency) pairs: 84 at 224 and 225 px (3 x 3 tiles of 76; 56-pixel
    /// tiles of a 64-point FFT would take 5 x 5 at 225), the smallest side for a small input.
    #[test]
    fn picks_the_cheapest_side() {
        assert_eq!(SIDES[side_for(9, 224, 224)], 84);
        assert_eq!(SIDES[side_for(9, 225, 225)], 84);
        assert_eq!(SIDES[side_for(9, 112, 112)], 64);
        assert_eq!(SIDES[side_for(9, 20, 20)], 32);
    }

    #[test]
    fn fits_only_what_it_computes() {
        let one = [1, 1];
        assert!(FftConv::fits(&[32, 32, 9, 9], one, [4, 4], one));
        assert!(FftConv::fits(&[16, 16, 7, 7], one, [3, 3], one));
        assert!(!FftConv::fits(&[32, 4, 9, 9], one, [4, 4], one), "4 input channels");
        assert!(!FftConv::fits(&[32, 32, 3, 3], one, one, one), "a 3x3 is Winograd's");
        assert!(!FftConv::fits(&[32, 32, 8, 8], one, [4, 4], one), "even kernel");
        assert!(!FftConv::fits(&[32, 32, 9, 9], [2, 2], [4, 4], one), "stride 2");
        assert!(!FftConv::fits(&[32, 32, 9, 9], one, [0, 0], one), "valid padding");
        assert!(!FftConv::fits(&[32, 32, 9, 9], one, [8, 8], [2, 2]), "dilation");
        assert!(FftConv::fits(&[16, 16, 15, 15], one, [7, 7], one));
        assert!(!FftConv::fits(&[32, 32, 17, 17], one, [8, 8], one), "larger than 15");
        assert!(!FftConv::fits(&[32, 32, 9], one, [4, 4], one), "not a conv weight");
    }
}
