//! The deformable convolution itself (DCNv1, and DCNv2 with a mask): im2col columns sampled at
//! the offsets, times the flattened weight.
//!
//! The columns come from the fused CPU kernel (`native.rs`, `csrc/deform_columns.cpp`) where it
//! runs, else from tensor ops (`sample.rs`: gathers whose gradients autograd derives, on any
//! device); the matmul is always tch's. Matches `torchvision.ops.deform_conv2d`: the offset tensor holds,
//! per offset group and per kernel point `k` (row-major over the kernel), a `(dy, dx)` pair at
//! channels `2k, 2k + 1`; a sample's value is the bilinear interpolation of its four neighbours,
//! each neighbour outside the image counting as zero.
use tch::{Device, Kind, Tensor};

use super::native;
use super::sample::{columns, Dims};
use crate::error::NetError;

/// How [`deform_conv2d_sampled`] computes its im2col columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Sampler {
    /// The fused C++ kernel (`csrc/deform_columns.cpp`) where it runs: on the CPU, in f32 or f64
    /// sampling, when the build found libtorch's headers; tensor ops elsewhere.
    #[default]
    Auto,
    /// Tensor ops on every device (corner rows and weights, then `embedding_bag`): the form the
    /// kernel is checked against.
    TensorOps,
}

/// Stride, zero padding and dilation of a 2-D convolution, as `[rows, columns]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ConvGeometry {
    pub stride: [i64; 2],
    pub padding: [i64; 2],
    pub dilation: [i64; 2],
}

impl Default for ConvGeometry {
    fn default() -> Self {
        Self { stride: [1, 1], padding: [0, 0], dilation: [1, 1] }
    }
}

impl ConvGeometry {
    /// The same stride, padding and dilation along both axes.
    pub fn square(stride: i64, padding: i64, dilation: i64) -> Self {
        Self { stride: [stride; 2], padding: [padding; 2], dilation: [dilation; 2] }
    }

    /// Output size of a `kernel`-sized convolution over an input of `size` (`[rows, columns]`).
    pub fn output_size(&self, size: [i64; 2], kernel: [i64; 2]) -> [i64; 2] {
        // Euclidean division: a kernel larger than the padded input gives 0 (or less), not 1.
        let axis = |a: usize| {
            (size[a] + 2 * self.padding[a] - (self.dilation[a] * (kernel[a] - 1) + 1))
                .div_euclid(self.stride[a])
                + 1
        };
        [axis(0), axis(1)]
    }
}

fn dims4(t: &Tensor, what: &str) -> Result<[i64; 4], NetError> {
    let size = t.size();
    <[i64; 4]>::try_from(size.as_slice())
        .map_err(|_| NetError::Shape(format!("{what} must have 4 dimensions, got shape {size:?}")))
}

/// Whether a 4-D tensor is stored channels-last (NHWC strides), so the output can keep that layout.
pub(crate) fn is_channels_last(t: &Tensor) -> bool {
    let size = t.size();
    let stride = t.stride();
    size.len() == 4 && size[1] > 1 && stride[1] == 1 && stride[3] == size[1]
}

/// Deformable 2-D convolution, `torchvision.ops.deform_conv2d` semantics.
///
/// Shapes: `input` `[N, C, H, W]`, `offset` `[N, 2 * G * kh * kw, Ho, Wo]` (G offset groups, each
/// covering `C / G` consecutive input channels), `weight` `[Cout, C, kh, kw]`, `bias` `[Cout]`,
/// `mask` (DCNv2 modulation, applied as given: no sigmoid here) `[N, G * kh * kw, Ho, Wo]`.
/// Output `[N, Cout, Ho, Wo]`. The output sample `(i, j)` for kernel point `(a, b)` reads the input
/// at `y = i * stride - padding + a * dilation + dy`, `x = j * stride - padding + b * dilation + dx`
/// (the paper's eq. 12, `p0 + pn + delta_pn`).
///
/// Sampling positions, bilinear weights and the sampling itself run in at least f32 even for bf16
/// inputs (only the matmul runs in the input's kind): a bf16 position has 8 significant bits, too
/// few to address a sub-pixel position on a 56-pixel map.
///
/// Gradients follow torchvision's conventions, including at integer sampling positions (where
/// bilinear interpolation has a kink, the derivative of the cell `[floor(p), floor(p) + 1]` is
/// taken): `grid_sample` would be faster but its coordinate normalisation moves integer positions
/// by rounding error into the neighbouring cell, which changes the offset gradient of a freshly
/// initialised (zero-offset) layer.
pub fn deform_conv2d(
    input: &Tensor,
    offset: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    mask: Option<&Tensor>,
    geometry: &ConvGeometry,
) -> Result<Tensor, NetError> {
    deform_conv2d_chunked(input, offset, weight, bias, mask, geometry, Sampler::Auto, None)
}

/// [`deform_conv2d`] with the columns computed by `sampler` (the benches race the two).
pub fn deform_conv2d_sampled(
    input: &Tensor,
    offset: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    mask: Option<&Tensor>,
    geometry: &ConvGeometry,
    sampler: Sampler,
) -> Result<Tensor, NetError> {
    deform_conv2d_chunked(input, offset, weight, bias, mask, geometry, sampler, None)
}

/// Columns over this size are computed in batch chunks of at most [`CHUNK_BYTES`]. glibc serves a
/// block over 32 MiB (where its dynamic mmap threshold stops) with a fresh `mmap` on every call,
/// so the 58 MB columns and their gradient at `[4, 128, 56, 56]` page-faulted on first touch every
/// step (15-28k minor faults per forward+backward; 0-2.3k with chunks of one sample): chunks made
/// it 10-17 % faster there. Below the threshold they gained nothing (`[8, 128, 28, 28]`, 29 MB of
/// columns, was 3-6 % slower in 16 MB chunks). See docs/speed.md.
const MMAP_MAX_BYTES: i64 = 32 << 20;
const CHUNK_BYTES: i64 = 16 << 20;

/// [`deform_conv2d`] over batch chunks whose columns stay under `chunk_bytes` (at least one
/// sample per chunk); `None`: the sizes above.
#[allow(clippy::too_many_arguments)]
pub(crate) fn deform_conv2d_chunked(
    input: &Tensor,
    offset: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    mask: Option<&Tensor>,
    geometry: &ConvGeometry,
    sampler: Sampler,
    chunk_bytes: Option<i64>,
) -> Result<Tensor, NetError> {
    let d = check_shapes(input, offset, weight, bias, mask, geometry)?;
    let n = input.size()[0];
    let cout = weight.size()[0];
    let pos_kind = if input.kind() == Kind::Double { Kind::Double } else { Kind::Float };
    // [Cout, C, kh, kw] -> [K * C, Cout] (a transposed view): row k * C + c, as the columns.
    let weight_2d = weight.permute([0, 2, 3, 1]).reshape([cout, d.k() * d.c]).tr();
    let sample_bytes = d.ho * d.wo * d.k() * d.c * pos_kind.elt_size_in_bytes() as i64;
    let chunk_bytes =
        chunk_bytes.unwrap_or(if n * sample_bytes <= MMAP_MAX_BYTES { i64::MAX } else { CHUNK_BYTES });
    let per = (chunk_bytes / sample_bytes.max(1)).max(1);
    let s = Sampling { d, geometry: *geometry, pos_kind, sampler };
    let out = if per >= n {
        chunk_output(input, offset, mask, &weight_2d, bias, &s)?
    } else {
        // `split` is one autograd node: its backward concatenates the chunks' gradients once.
        let inputs = input.split(per, 0);
        let offsets = offset.split(per, 0);
        let masks = mask.map(|m| m.split(per, 0));
        let mut outs = Vec::with_capacity(inputs.len());
        for (i, (x, o)) in inputs.iter().zip(&offsets).enumerate() {
            let m = masks.as_ref().map(|m| &m[i]);
            outs.push(chunk_output(x, o, m, &weight_2d, bias, &s)?);
        }
        Tensor::cat(&outs, 0)
    };
    // [N * L, Cout] is NHWC memory: a channels-last result for free; plain NCHW callers get NCHW.
    let out = out.view([n, d.ho, d.wo, cout]).permute([0, 3, 1, 2]);
    Ok(if is_channels_last(input) { out } else { out.contiguous() })
}

/// What every batch chunk of one call samples with.
struct Sampling {
    d: Dims,
    geometry: ConvGeometry,
    /// Positions and sampling in at least f32.
    pos_kind: Kind,
    sampler: Sampler,
}

/// `[n * Ho * Wo, Cout]` of one batch chunk: its columns times the flattened weight, plus bias.
fn chunk_output(
    input: &Tensor,
    offset: &Tensor,
    mask: Option<&Tensor>,
    weight_2d: &Tensor,
    bias: Option<&Tensor>,
    s: &Sampling,
) -> Result<Tensor, NetError> {
    let (d, pos_kind) = (&s.d, s.pos_kind);
    let cols = if native::use_kernel(s.sampler, input.device(), pos_kind) {
        let mask = mask.map(|m| m.to_kind(pos_kind));
        // bf16 columns straight from the kernel: no f32 copy of them (nor of their gradient).
        let bf16 = input.kind() == Kind::BFloat16 && pos_kind == Kind::Float;
        let (x, o) = (input.to_kind(pos_kind), offset.to_kind(pos_kind));
        native::columns(&x, &o, mask.as_ref(), d, &s.geometry, bf16)?
    } else {
        columns(input, offset, mask, d, &s.geometry, pos_kind)?
    };
    let cols = cols.to_kind(input.kind());
    // Results of ops track gradients only in grad mode (tch cannot ask for the mode directly).
    let tracked = cols.requires_grad()
        || weight_2d.requires_grad()
        || bias.is_some_and(|b| b.view([-1]).requires_grad());
    if !tracked && input.device() == Device::Cpu {
        return Ok(matmul_as_conv(&cols, weight_2d, bias, input.size()[0], d));
    }
    Ok(match bias {
        Some(b) => b.addmm(&cols, weight_2d),
        None => cols.mm(weight_2d),
    })
}

/// The columns' matmul as a 1x1 `conv2d` over the channels-last view `[n, K * C, Ho, Wo]`:
/// oneDNN's kernel took 25 % less time than MKL's `mm` at these shapes (2 threads), forward only (its
/// backward was slower than `mm`'s, so training keeps `mm`).
fn matmul_as_conv(cols: &Tensor, weight_2d: &Tensor, bias: Option<&Tensor>, n: i64, d: &Dims) -> Tensor {
    let kc = d.k() * d.c;
    let cols = cols.view([n, d.ho, d.wo, kc]).permute([0, 3, 1, 2]);
    let weight = weight_2d.tr().view([-1, kc, 1, 1]);
    let out = cols.conv2d(&weight, bias, [1, 1], [0, 0], [1, 1], 1);
    out.permute([0, 2, 3, 1]).reshape([n * d.ho * d.wo, -1])
}

/// Checks every shape against the input and weight; the sizes the op needs.
fn check_shapes(
    input: &Tensor,
    offset: &Tensor,
    weight: &Tensor,
    bias: Option<&Tensor>,
    mask: Option<&Tensor>,
    geometry: &ConvGeometry,
) -> Result<Dims, NetError> {
    let [n, c, h, w] = dims4(input, "input")?;
    let [cout, cin_w, kh, kw] = dims4(weight, "weight")?;
    if cin_w != c {
        return Err(NetError::Shape(format!(
            "weight has {cin_w} input channels but the input has {c} (grouped weights are not supported)"
        )));
    }
    if geometry.stride.iter().chain(&geometry.dilation).any(|&v| v < 1)
        || geometry.padding.iter().any(|&v| v < 0)
    {
        return Err(NetError::Shape(format!("invalid convolution geometry {geometry:?}")));
    }
    let [ho, wo] = geometry.output_size([h, w], [kh, kw]);
    if ho < 1 || wo < 1 {
        return Err(NetError::Shape(format!("kernel {kh}x{kw} does not fit the {h}x{w} input")));
    }
    let k = kh * kw;
    let [on, oc, oh, ow] = dims4(offset, "offset")?;
    if on != n || oh != ho || ow != wo || oc == 0 || oc % (2 * k) != 0 {
        return Err(NetError::Shape(format!(
            "offset shape {:?} does not fit: expected [{n}, 2 * groups * {k}, {ho}, {wo}]",
            offset.size()
        )));
    }
    let groups = oc / (2 * k);
    if c % groups != 0 {
        return Err(NetError::Shape(format!(
            "{c} input channels cannot be split into {groups} offset groups"
        )));
    }
    if let Some(m) = mask {
        if m.size() != [n, groups * k, ho, wo] {
            return Err(NetError::Shape(format!(
                "mask shape {:?} does not fit: expected [{n}, {}, {ho}, {wo}]",
                m.size(),
                groups * k
            )));
        }
    }
    if let Some(b) = bias {
        if b.size() != [cout] {
            return Err(NetError::Shape(format!("bias shape {:?}, expected [{cout}]", b.size())));
        }
    }
    Ok(Dims { c, h, w, kh, kw, ho, wo, groups })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
        (a - b).abs().max().double_value(&[])
    }

    /// Fixed pseudo-random values (the global RNG is shared with tests running in parallel).
    fn wavy(shape: &[i64], freq: f64, scale: f64) -> Tensor {
        let numel: i64 = shape.iter().product();
        (Tensor::arange(numel, (Kind::Double, tch::Device::Cpu)) * freq).sin().view(shape) * scale
    }

    /// Three samples, two offset groups, a mask: the output and every gradient of one run.
    fn run(chunk_bytes: i64) -> Vec<Tensor> {
        let leaf = |t: Tensor| t.set_requires_grad(true);
        let x = leaf(wavy(&[3, 4, 6, 5], 0.37, 1.0));
        let offset = leaf(wavy(&[3, 2 * 2 * 9, 6, 5], 1.31, 2.5));
        let mask = leaf(wavy(&[3, 2 * 9, 6, 5], 0.73, 0.5) + 0.5);
        let w = leaf(wavy(&[5, 4, 3, 3], 0.91, 1.0));
        let b = leaf(wavy(&[5], 2.1, 1.0));
        let g = ConvGeometry::square(1, 1, 1);
        let y = deform_conv2d_chunked(
            &x,
            &offset,
            &w,
            Some(&b),
            Some(&mask),
            &g,
            Sampler::Auto,
            Some(chunk_bytes),
        )
        .unwrap();
        (&y * y.sin()).sum(Kind::Double).backward();
        vec![y.detach(), x.grad(), offset.grad(), mask.grad(), w.grad(), b.grad()]
    }

    #[test]
    fn batch_chunks_give_the_same_output_and_gradients() {
        let whole = run(i64::MAX);
        for chunk_bytes in [1, 2 * 30 * 9 * 4 * 8] {
            for (a, b) in whole.iter().zip(run(chunk_bytes)) {
                assert!(max_diff(a, &b) < 1e-12, "chunk_bytes {chunk_bytes}");
            }
        }
    }

    /// Outside grad mode the matmul runs as a 1x1 conv: the same values as the tracked `mm`.
    #[test]
    fn untracked_forward_matches_the_tracked_one() {
        let opts = (Kind::Float, tch::Device::Cpu);
        let x = Tensor::randn([2, 6, 7, 7], opts);
        let offset = Tensor::randn([2, 18, 7, 7], opts);
        let w = Tensor::randn([4, 6, 3, 3], opts).set_requires_grad(true);
        let b = Tensor::randn([4], opts).set_requires_grad(true);
        let g = ConvGeometry::square(1, 1, 1);
        let tracked = deform_conv2d(&x, &offset, &w, Some(&b), None, &g).unwrap();
        let plain = tch::no_grad(|| deform_conv2d(&x, &offset, &w, Some(&b), None, &g).unwrap());
        assert!(tracked.requires_grad() && !plain.requires_grad());
        assert!(max_diff(&tracked.detach(), &plain) < 1e-4);
        assert_eq!(plain.size(), [2, 4, 7, 7]);
    }

    /// Issue 14, case 4: NaN and infinite offsets gave "Index 0 of input takes value
    /// -9223372036854775808" from inside libtorch.
    #[test]
    fn non_finite_offsets_give_a_nan_output_not_a_panic() {
        let input = Tensor::rand([1, 2, 5, 5], (Kind::Float, tch::Device::Cpu));
        let weight = Tensor::ones([3, 2, 3, 3], (Kind::Float, tch::Device::Cpu));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e30] {
            let offset = Tensor::zeros([1, 18, 5, 5], (Kind::Float, tch::Device::Cpu));
            let _ = offset.narrow(1, 3, 1).fill_(bad);
            let out =
                deform_conv2d(&input, &offset, &weight, None, None, &ConvGeometry::square(1, 1, 1)).unwrap();
            assert_eq!(out.size(), [1, 3, 5, 5]);
            let finite = out.isfinite().all().int64_value(&[]) == 1;
            assert_eq!(finite, bad == 1e30, "offset {bad}");
        }
    }
}
