//! The deformable convolution itself (DCNv1, and DCNv2 with a mask), as tensor operations.
//!
//! Written as gathers and a matmul (im2col style) so that autograd gives every gradient and the
//! same code runs on CPU and CUDA. Matches `torchvision.ops.deform_conv2d`: the offset tensor holds,
//! per offset group and per kernel point `k` (row-major over the kernel), a `(dy, dx)` pair at
//! channels `2k, 2k + 1`; a sample's value is the bilinear interpolation of its four neighbours,
//! each neighbour outside the image counting as zero.
use tch::{Kind, Tensor};

use crate::error::NetError;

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

/// `1 - t` (tch has no scalar-minus-tensor operator).
fn one_minus(t: &Tensor) -> Tensor {
    t.neg() + 1.0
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

    let value_kind = input.kind();
    let pos_kind = if value_kind == Kind::Double { Kind::Double } else { Kind::Float };
    let device = input.device();
    let opts = (pos_kind, device);
    let [sh, sw] = geometry.stride;
    let [ph, pw] = geometry.padding;
    let [dh, dw] = geometry.dilation;

    // Everything below is laid out [N, G, Ho, Wo, K] (kernel point last), so that the sampled
    // values come out as [N, L, K * C] rows, ready for a single [N * L, K * C] x [K * C, Cout]
    // matmul (im2col). An element-wise gather per corner and channel was 5x slower on the CPU.
    let kernel_rows =
        (Tensor::arange(kh, opts) * dh as f64).view([kh, 1]).expand([kh, kw], false).reshape([1, 1, k]);
    let kernel_cols =
        (Tensor::arange(kw, opts) * dw as f64).view([1, kw]).expand([kh, kw], false).reshape([1, 1, k]);
    let out_rows = (Tensor::arange(ho, opts) * sh as f64 - ph as f64).view([ho, 1, 1]);
    let out_cols = (Tensor::arange(wo, opts) * sw as f64 - pw as f64).view([1, wo, 1]);
    let base_y = kernel_rows + out_rows; // [Ho, 1, K]: p0 + pn, rows
    let base_x = kernel_cols + out_cols; // [1, Wo, K]: columns

    let off = offset.to_kind(pos_kind).contiguous().view([n, groups, k, 2, ho, wo]);
    let y = off.select(3, 0).permute([0, 1, 3, 4, 2]) + base_y; // [N, G, Ho, Wo, K]
    let x = off.select(3, 1).permute([0, 1, 3, 4, 2]) + base_x;
    let y0 = y.floor();
    let x0 = x.floor();
    let ly = &y - &y0;
    let lx = &x - &x0;
    let hy = one_minus(&ly);
    let hx = one_minus(&lx);
    let y1 = &y0 + 1.0;
    let x1 = &x0 + 1.0;

    let mask =
        mask.map(|m| m.to_kind(pos_kind).contiguous().view([n, groups, k, ho, wo]).permute([0, 1, 3, 4, 2]));
    let cg = c / groups;
    let l = ho * wo;
    // Four corners per sample, last dimension: (y0, x0), (y0, x1), (y1, x0), (y1, x1).
    let ys = Tensor::stack(&[&y0, &y0, &y1, &y1], -1);
    let xs = Tensor::stack(&[&x0, &x1, &x0, &x1], -1);
    let bilinear = Tensor::stack(&[&hy * &hx, &hy * &lx, &ly * &hx, &ly * &lx], -1);
    let inside = ys
        .ge(0.0)
        .logical_and(&ys.le((h - 1) as f64))
        .logical_and(&xs.ge(0.0))
        .logical_and(&xs.le((w - 1) as f64));
    let mut corner_weights = bilinear * inside.to_kind(pos_kind);
    if let Some(m) = &mask {
        corner_weights *= m.unsqueeze(-1);
    }
    // The input as a table of [N * G * H * W] rows of C / G values (a free view of channels-last
    // input); a sample is the weighted sum of its four corner rows: exactly an embedding bag of
    // size 4 with per-sample weights, one fused pass (and its backward gives the input, weight
    // and hence offset and mask gradients).
    let table = input
        .to_kind(pos_kind)
        .permute([0, 2, 3, 1])
        .reshape([n, h * w, groups, cg])
        .permute([0, 2, 1, 3])
        .reshape([-1, cg]);
    let first_row =
        (Tensor::arange(n * groups, (Kind::Int64, device)) * (h * w)).view([n, groups, 1, 1, 1, 1]);
    // A NaN offset (a diverged network) would cast to index i64::MIN and abort the gather: it
    // reads row 0 instead, with its NaN weight, so the output (and the loss) is NaN and training
    // stops with its non-finite-loss error.
    let clamp_index = |v: &Tensor, hi: i64| v.nan_to_num(0.0, None, None).clamp(0.0, (hi - 1) as f64);
    let rows = ((clamp_index(&ys, h) * w as f64 + clamp_index(&xs, w)).to_kind(Kind::Int64) + first_row)
        .reshape([-1]);
    let bags = n * groups * l * k;
    let bag_starts = Tensor::arange(bags, (Kind::Int64, device)) * 4;
    let (cols, _, _, _) = Tensor::f_embedding_bag(
        &table,
        &rows,
        &bag_starts,
        false,
        0, // sum
        false,
        Some(&corner_weights.reshape([-1])),
        false,
    )?;
    let cols = cols.to_kind(value_kind).view([n, groups, l, k, cg]);
    // [N, G, L, K, Cg] -> [N, L, K, G, Cg] -> [N, L, K * C]: column k * C + c, as the weight below.
    let cols = cols.permute([0, 2, 3, 1, 4]).reshape([n, l, k * c]);
    let weight_2d = weight.permute([0, 2, 3, 1]).reshape([cout, k * c]);
    let out = cols.matmul(&weight_2d.tr());
    let out = match bias {
        Some(b) => out + b.view([1, 1, cout]),
        None => out,
    };
    // [N, L, Cout] is NHWC memory: a channels-last result for free; plain NCHW callers get NCHW.
    let out = out.view([n, ho, wo, cout]).permute([0, 3, 1, 2]);
    let out = if is_channels_last(input) { out } else { out.contiguous() };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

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
