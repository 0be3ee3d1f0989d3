//! Bilinear sampling of the deformable conv: sampling positions -> corner rows and weights ->
//! one `embedding_bag` per batch chunk giving the im2col columns.
use tch::{Kind, Tensor};

use super::op::ConvGeometry;
use crate::error::NetError;

/// The sizes of one deformable conv call, checked by `op::deform_conv2d`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Dims {
    pub c: i64,
    pub h: i64,
    pub w: i64,
    pub kh: i64,
    pub kw: i64,
    pub ho: i64,
    pub wo: i64,
    /// Offset groups.
    pub groups: i64,
}

impl Dims {
    pub fn k(&self) -> i64 {
        self.kh * self.kw
    }
}

/// `p0 + pn` of every output pixel and kernel point, as `([Ho, 1, K], [1, Wo, K])` (rows, columns).
fn base_positions(d: &Dims, g: &ConvGeometry, opts: (Kind, tch::Device)) -> (Tensor, Tensor) {
    let (kh, kw, k) = (d.kh, d.kw, d.k());
    let kernel_rows = (Tensor::arange(kh, opts) * g.dilation[0] as f64)
        .view([kh, 1])
        .expand([kh, kw], false)
        .reshape([1, 1, k]);
    let kernel_cols = (Tensor::arange(kw, opts) * g.dilation[1] as f64)
        .view([1, kw])
        .expand([kh, kw], false)
        .reshape([1, 1, k]);
    let out_rows = (Tensor::arange(d.ho, opts) * g.stride[0] as f64 - g.padding[0] as f64).view([d.ho, 1, 1]);
    let out_cols = (Tensor::arange(d.wo, opts) * g.stride[1] as f64 - g.padding[1] as f64).view([1, d.wo, 1]);
    (kernel_rows + out_rows, kernel_cols + out_cols)
}

/// The im2col columns `[n * Ho * Wo, K * C]` of one batch chunk (column `k * C + c`), in the
/// sampling kind `pos_kind` (at least f32).
///
/// Everything is laid out `[n, G, Ho, Wo, K]` (kernel point last), so that the sampled values
/// come out as `[n, L, K * C]` rows, ready for a single `[n * L, K * C] x [K * C, Cout]` matmul
/// (im2col). An element-wise gather per corner and channel was 5x slower on the CPU.
///
/// The four corners are built with `stack` from per-corner products, not as an outer product of
/// per-axis weight pairs with broadcasting: that does half the forward arithmetic, but its
/// backward (sums over the broadcast axes, zero-filled `select` gradients) made forward+backward
/// 1.1-1.3x slower at the paper net's shapes.
pub(crate) fn columns(
    input: &Tensor,
    offset: &Tensor,
    mask: Option<&Tensor>,
    d: &Dims,
    g: &ConvGeometry,
    pos_kind: Kind,
) -> Result<Tensor, NetError> {
    let n = input.size()[0];
    let device = input.device();
    let (k, groups, cg, l) = (d.k(), d.groups, d.c / d.groups, d.ho * d.wo);
    let (base_y, base_x) = base_positions(d, g, (pos_kind, device));
    let off = offset.to_kind(pos_kind).contiguous().view([n, groups, k, 2, d.ho, d.wo]);
    let y = off.select(3, 0).permute([0, 1, 3, 4, 2]) + base_y; // [n, G, Ho, Wo, K]
    let x = off.select(3, 1).permute([0, 1, 3, 4, 2]) + base_x;
    let y0 = y.floor();
    let x0 = x.floor();
    let ly = &y - &y0;
    let lx = &x - &x0;
    let hy = ly.neg() + 1.0;
    let hx = lx.neg() + 1.0;
    let y1 = &y0 + 1.0;
    let x1 = &x0 + 1.0;
    // Four corners per sample, last dimension: (y0, x0), (y0, x1), (y1, x0), (y1, x1).
    let ys = Tensor::stack(&[&y0, &y0, &y1, &y1], -1);
    let xs = Tensor::stack(&[&x0, &x1, &x0, &x1], -1);
    let bilinear = Tensor::stack(&[&hy * &hx, &hy * &lx, &ly * &hx, &ly * &lx], -1);
    let inside = ys
        .ge(0.0)
        .logical_and(&ys.le((d.h - 1) as f64))
        .logical_and(&xs.ge(0.0))
        .logical_and(&xs.le((d.w - 1) as f64));
    let mut corner_weights = bilinear * inside.to_kind(pos_kind);
    if let Some(m) = mask {
        let m = m.to_kind(pos_kind).contiguous().view([n, groups, k, d.ho, d.wo]);
        corner_weights *= m.permute([0, 1, 3, 4, 2]).unsqueeze(-1);
    }
    // A NaN offset (a diverged network) would cast to index i64::MIN and abort the gather: it
    // reads row 0 instead, with its NaN weight, so the output (and the loss) is NaN and training
    // stops with its non-finite-loss error.
    let clamp_index = |v: &Tensor, hi: i64| v.nan_to_num(0.0, None, None).clamp(0.0, (hi - 1) as f64);
    // Int32 indices when they fit: `embedding_bag`'s backward sorts them, and forward+backward
    // ran 4-9 % faster than with int64 at the paper net's shapes.
    let entries = n * groups * l * k * 4;
    let index_kind =
        if entries.max(n * groups * d.h * d.w) <= i64::from(i32::MAX) { Kind::Int } else { Kind::Int64 };
    let first_row =
        (Tensor::arange(n * groups, (index_kind, device)) * (d.h * d.w)).view([n, groups, 1, 1, 1, 1]);
    let rows = ((clamp_index(&ys, d.h) * d.w as f64 + clamp_index(&xs, d.w)).to_kind(index_kind) + first_row)
        .reshape([-1]);
    let corner_weights = corner_weights.reshape([-1]);
    // The input as a table of [n * G * H * W] rows of C / G values (a free view of channels-last
    // input); a sample is the weighted sum of its four corner rows: exactly an embedding bag of
    // size 4 with per-sample weights, one fused pass whose backward gives the input gradient and
    // the corner weights' (hence the offsets' and the mask's).
    let table = input
        .to_kind(pos_kind)
        .permute([0, 2, 3, 1])
        .reshape([n, d.h * d.w, groups, cg])
        .permute([0, 2, 1, 3])
        .reshape([-1, cg]);
    let bags = n * groups * l * k;
    let bag_starts = Tensor::arange(bags, (index_kind, device)) * 4;
    let (cols, _, _, _) =
        Tensor::f_embedding_bag(&table, &rows, &bag_starts, false, 0, false, Some(&corner_weights), false)?;
    // [n, G, L, K, Cg] -> [n, L, K, G, Cg] -> [n * L, K * C] (a free view when G = 1).
    Ok(cols.view([n, groups, l, k, cg]).permute([0, 2, 3, 1, 4]).reshape([n * l, k * d.c]))
}
