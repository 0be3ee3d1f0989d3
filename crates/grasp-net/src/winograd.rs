//! Winograd convolutions for fp32 inference on the CPU (Lavin and Gray 2016, "Fast Algorithms for
//! Convolutional Neural Networks"): fewer multiply-adds than oneDNN's direct convolutions, which
//! on a 2-core CPU already run at about three quarters of the FMA peak (docs/speed.md), so only
//! less arithmetic makes them faster.
//!
//! A stride-1 "same" convolution with a `3g x 3g` kernel is cut into `g x g` sub-kernels of 3x3,
//! each an F(m x m, 3 x 3) Winograd convolution of the same input shifted by whole tiles. The
//! sub-kernel shift is 3 pixels, so for `g > 1` the tile is 3 (F(3,3): 25 products per 9 outputs
//! against 81 direct multiply-adds, 3.2x fewer); for a plain 3x3 it is 4 (F(4,3): 36 per 16
//! against 144, 4x fewer). The input transform is done once and shared by all sub-kernels; their
//! products are summed in the transform domain, so the output transform is done once too. The
//! products are batched GEMMs (libtorch's); the transforms are the fused kernels of
//! `csrc/winograd.cpp` where they were built (one pass over the tiles each way: as libtorch ops,
//! small dense matmuls with `kron(B^T, B^T)` and `kron(A^T, A^T)` and their gathers and copies,
//! the memory traffic ate most of the saving), and those libtorch ops otherwise.
//!
//! Numerics: F(4,3) in fp32 differs from the direct convolution by about 1e-5 relative (checked in
//! the tests below), far inside what bf16 inference already accepts.
//!
//! Training takes F(4,3) too: [`conv3x3_train`], the training graph's stride-1 "same" 3x3s with
//! their weight gradient in the Winograd domain (`csrc/winograd.cpp`), where oneDNN's
//! channels-last weight gradient ran at a third of its forward's speed (docs/speed.md, stop 24);
//! the wide ones take their forward and input gradient as Winograd too.
use tch::{Device, Kind, Tensor};

mod strided;
mod train;
pub use strided::without_strided;
pub(crate) use strided::{conv_down_train, conv_up_train};
pub(crate) use train::conv3x3_train;
pub use train::without_blocked;
pub use train::{training_weight_grads, CONV_GRAD_ENV};

/// Runs `f` with every Winograd transform through the kernels' general sparse form instead of
/// F(4,3)'s written out (`csrc/winograd.cpp`): for racing the two pass by pass in one process
/// (`examples/paper_cost.rs`). The switch is the process's, not the thread's: the kernels run on
/// libtorch's worker threads.
pub fn with_generic_transforms<R>(f: impl FnOnce() -> R) -> R {
    native::set_generic(true);
    let out = f();
    native::set_generic(false);
    out
}

/// How the Winograd transforms run in this build, in words (`grasp doctor`).
pub fn cpu_transforms() -> &'static str {
    if native::BUILT {
        "fused kernels (csrc/winograd.cpp)"
    } else {
        "libtorch ops (built without the native kernels)"
    }
}

/// One Winograd transform F(m, 3) built on `points` (and the point at infinity).
struct Transform {
    m: i64,
    points: &'static [f64],
    /// `B^T`, `(m + 2) x (m + 2)`, row-major. Solved from `A^T` and `G` (the identity
    /// `A^T (G g . B^T d) = g * d` for every `g`, `d`), checked by the tests.
    bt: &'static [f64],
}

#[rustfmt::skip]
const F4: Transform = Transform {
    m: 4,
    points: &[0.0, 1.0, -1.0, 2.0, -2.0],
    bt: &[
        4.0, 0.0, -5.0, 0.0, 1.0, 0.0,
        0.0, -4.0, -4.0, 1.0, 1.0, 0.0,
        0.0, 4.0, -4.0, -1.0, 1.0, 0.0,
        0.0, -2.0, -1.0, 2.0, 1.0, 0.0,
        0.0, 2.0, -1.0, -2.0, 1.0, 0.0,
        0.0, 4.0, 0.0, -5.0, 0.0, 1.0,
    ],
};

#[rustfmt::skip]
const F3: Transform = Transform {
    m: 3,
    points: &[0.0, 1.0, -1.0, 2.0],
    bt: &[
        2.0, -1.0, -2.0, 1.0, 0.0,
        0.0, -2.0, -1.0, 1.0, 0.0,
        0.0, 2.0, -3.0, 1.0, 0.0,
        0.0, -1.0, 0.0, 1.0, 0.0,
        0.0, 2.0, -1.0, -2.0, 1.0,
    ],
};

impl Transform {
    fn n(&self) -> i64 {
        self.m + 2
    }

    /// `A^T` (`m x n`: powers of the points, 1 at infinity in the last row) and `G` (`n x 3`:
    /// powers over the Lagrange denominators, `[0, 0, 1]` at infinity), Toom-Cook's construction.
    fn at_g(&self) -> (Tensor, Tensor) {
        let (m, n) = (self.m as usize, self.n() as usize);
        let mut at = vec![0.0; m * n];
        let mut g = vec![0.0; n * 3];
        for (j, &f) in self.points.iter().enumerate() {
            let denom: f64 =
                self.points.iter().enumerate().filter(|&(l, _)| l != j).map(|(_, &p)| f - p).product();
            for i in 0..m {
                at[i * n + j] = f.powi(i as i32);
            }
            for k in 0..3 {
                g[j * 3 + k] = f.powi(k as i32) / denom;
            }
        }
        at[m * n - 1] = 1.0;
        g[n * 3 - 1] = 1.0;
        let t = |v: &[f64], r: usize, c: usize| Tensor::from_slice(v).view([r as i64, c as i64]);
        (t(&at, m, n), t(&g, n, 3))
    }
}

/// A stride-1, zero-padded "same" cross-correlation with a `3g x 3g` kernel, as Winograd.
pub struct Winograd {
    /// Output tile side.
    m: i64,
    /// Sub-kernels per side (`kernel = 3 * grid`).
    grid: i64,
    /// `kron(B^T, B^T)`, `[n², n²]`.
    bb: Tensor,
    /// `kron(A^T, A^T)`, `[m², n²]`.
    aa: Tensor,
    /// `B^T` and `A^T`, row-major, for the fused kernels.
    bt: Vec<f32>,
    at: Vec<f32>,
    /// Transformed weights `[n², grid², Cin, Cout]`.
    u: Tensor,
    /// `[Cout]`
    bias: Tensor,
}

impl Winograd {
    /// Whether a convolution of this shape has a Winograd form here that pays: a square kernel of 3
    /// or 9, stride 1, dilation 1, "same" padding, and enough channels. The transforms move
    /// `(Cin + Cout)` values per pixel through memory, the GEMMs save work in `Cin * Cout`, so a
    /// 3x3 needs `Cin * Cout >= 40 (Cin + Cout)`. Measured with the fused transforms on the 2-core
    /// AVX2 EPYC (`examples/winograd_vs_conv.rs`: Winograd time over oneDNN's direct conv,
    /// channels-last, batch 1): 128 -> 128 at 56 px 0.48, 128 -> 64 0.53, 256 -> 64 0.56 (kept);
    /// 64 -> 64 at 112 px 0.84-1.31 between runs, 96 -> 32 0.99, 32 -> 32 at 224 px 1.7, 32 -> 16
    /// 2.1 (left direct). The 9x9 pays from 16 channels: 32 -> 32 at 225 px 0.86.
    pub fn fits(weight_kcij: &[i64], stride: [i64; 2], padding: [i64; 2], dilation: [i64; 2]) -> bool {
        let &[k, c, kh, kw] = weight_kcij else { return false };
        let wide = match kh {
            3 => c * k >= 40 * (c + k),
            9 => c >= 16 && k >= 16,
            _ => false,
        };
        wide && kh == kw && stride == [1, 1] && dilation == [1, 1] && padding == [(kh - 1) / 2; 2]
    }

    /// For a `[Cout, Cin, 3g, 3g]` cross-correlation weight (any kind; transformed in f64 and
    /// stored in fp32 on the CPU) and an optional bias.
    pub fn new(weight: &Tensor, bias: Option<&Tensor>) -> Self {
        let size = weight.size();
        let (k, c, grid) = (size[0], size[1], size[2] / 3);
        let tr = if grid == 1 { &F4 } else { &F3 };
        let n = tr.n();
        let (at, g) = tr.at_g();
        let bt = Tensor::from_slice(tr.bt).view([n, n]);
        let gg = g.kron(&g);
        let w = weight.detach().to_device(Device::Cpu).to_kind(Kind::Double);
        let subs: Vec<Tensor> = (0..grid * grid)
            .map(|s| {
                let sub = w.narrow(2, 3 * (s / grid), 3).narrow(3, 3 * (s % grid), 3);
                gg.matmul(&sub.permute([2, 3, 1, 0]).reshape([9, c * k])).view([n * n, c, k])
            })
            .collect();
        let f32 = |t: Tensor| t.to_kind(Kind::Float).contiguous();
        let floats =
            |t: &Tensor| Vec::<f32>::try_from(t.to_kind(Kind::Float).flatten(0, -1)).unwrap_or_default();
        Self {
            m: tr.m,
            grid,
            bt: floats(&bt),
            at: floats(&at),
            bb: f32(bt.kron(&bt)),
            aa: f32(at.kron(&at)),
            u: f32(Tensor::stack(&subs, 1)),
            bias: match bias {
                Some(b) => f32(b.detach().to_device(Device::Cpu)),
                None => Tensor::zeros([k], (Kind::Float, Device::Cpu)),
            },
        }
    }

    /// `x` `[N, Cin, H, W]` fp32 on the CPU, any memory layout; the output `[N, Cout, H, W]` is
    /// channels-last. The transforms run as the fused kernels of `csrc/winograd.cpp` where they
    /// were built, as libtorch ops otherwise (or should a kernel report an error).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        self.forward_with(x, native::BUILT)
    }

    /// The tiling of an `[n, C, h, w]` input, as the kernels take it: `[m, pad, rows, cols, n, h,
    /// w]`, `rows x cols` tiles per image.
    fn geometry(&self, [n, h, w]: [i64; 3]) -> [i64; 7] {
        let (m, g) = (self.m, self.grid);
        // Room for the sub-kernel shifts: g - 1 more tiles each way, so that a valid tile's index
        // shifted in the flattened grid stays inside its own image and row.
        let (rows, cols) = ((h + m - 1) / m + g - 1, (w + m - 1) / m + g - 1);
        [m, (3 * g - 1) / 2, rows, cols, n, h, w]
    }

    fn forward_with(&self, x: &Tensor, fused: bool) -> Tensor {
        let [n, c, h, w] = x.size()[..] else { panic!("Winograd::forward takes a 4-D input") };
        let geom = self.geometry([n, h, w]);
        let [m, pad, rows, cols, ..] = geom;
        let (a, g) = (m + 2, self.grid);
        let fused_v = fused.then(|| native::input(x, &geom, &self.bt)).and_then(Result::ok);
        let v = fused_v.unwrap_or_else(|| {
            let xp = x.permute([0, 2, 3, 1]).constant_pad_nd([
                0,
                0,
                pad,
                m * cols + 2 - w - pad,
                pad,
                m * rows + 2 - h - pad,
            ]);
            // [N, rows, cols, C, a, a] windows, then the a² window taps first.
            let d = xp.unfold(1, a, m).unfold(2, a, m).permute([4, 5, 0, 1, 2, 3]);
            self.bb.mm(&d.reshape([a * a, n * rows * cols * c])).view([a * a, n * rows * cols, c])
        });
        let prod = if g == 1 { v.bmm(&self.u.select(1, 0)) } else { self.shifted_products(&v, cols) };
        let fused_y = fused.then(|| native::output(&prod, &self.bias, &geom, &self.at)).and_then(Result::ok);
        fused_y.unwrap_or_else(|| {
            let k = self.bias.size()[0];
            let y = self.aa.mm(&prod.view([a * a, -1])).view([m, m, n, rows, cols, k]);
            let y = y.permute([2, 3, 0, 4, 1, 5]).reshape([n, rows * m, cols * m, k]);
            (y.narrow(1, 0, h).narrow(2, 0, w) + &self.bias).permute([0, 3, 1, 2])
        })
    }

    /// The sum over sub-kernels of `V` shifted by their tile offsets times their weights, one
    /// transform tap at a time so that its accumulator stays in cache. Rows past the last
    /// complete shift (tiles that are cropped away) are left unwritten.
    fn shifted_products(&self, v: &Tensor, cols: i64) -> Tensor {
        let [taps, tiles, _] = v.size()[..] else { unreachable!("V is 3-D") };
        let g = self.grid;
        let k = self.bias.size()[0];
        let rows_used = tiles - ((g - 1) * cols + g - 1);
        let out = Tensor::empty([taps, tiles, k], (Kind::Float, Device::Cpu));
        for tap in 0..taps {
            let mut acc = out.get(tap).narrow(0, 0, rows_used);
            let (vt, ut) = (v.get(tap), self.u.get(tap));
            for s in 0..g * g {
                let shifted = vt.narrow(0, (s / g) * cols + s % g, rows_used);
                if s == 0 {
                    let _ = shifted.mm_out(&acc, &ut.get(0));
                } else {
                    let _ = acc.addmm_(&shifted, &ut.get(s));
                }
            }
        }
        out
    }
}

/// The fused transforms of `csrc/winograd.cpp`, built with the deformable conv's kernel (cfg
/// `grasp_native_deform`, `build/native.rs`).
#[cfg(grasp_native_deform)]
#[allow(unsafe_code)] // the FFI calls into the kernels and the ownership of their results
mod native {
    use std::os::raw::c_char;
    use tch::Tensor;
    use torch_sys::C_tensor;

    use crate::deform::kernel_result as result;

    pub const BUILT: bool = true;

    extern "C" {
        fn grasp_conv3x3_matrices(m: i64, bt: *const f32, at: *const f32, gg: *const C_tensor) -> usize;
        fn grasp_conv3x3(
            x: *const C_tensor,
            w: *const C_tensor,
            bias: *const C_tensor,
            mode: i64,
            mats: usize,
            out: *mut *mut C_tensor,
        ) -> *mut c_char;
        fn grasp_conv_strided(
            x: *const C_tensor,
            w: *const C_tensor,
            bias: *const C_tensor,
            kind: i64,
            mats: usize,
            out: *mut *mut C_tensor,
        ) -> *mut c_char;
        fn grasp_winograd_generic(generic: bool);
        fn grasp_winograd_input(
            x: *const C_tensor,
            geom: *const i64,
            bt: *const f32,
            out: *mut *mut C_tensor,
        ) -> *mut c_char;
        fn grasp_winograd_output(
            prod: *const C_tensor,
            bias: *const C_tensor,
            geom: *const i64,
            at: *const f32,
            out: *mut *mut C_tensor,
        ) -> *mut c_char;
    }

    /// The kernel's copy of the F(m, 3) matrices (`bt` (m + 2)², `at` m (m + 2) floats, `gg`
    /// `[(m + 2)², 9]`), kept for the process; 0 when it rejects them.
    pub fn conv3x3_matrices(m: i64, bt: &[f32], at: &[f32], gg: &Tensor) -> usize {
        let n = (m + 2) as usize;
        assert!(bt.len() == n * n && at.len() == n * m as usize, "F(m, 3) matrix sizes");
        // SAFETY: the slices hold the (m + 2)² and m (m + 2) floats read; `gg` is live.
        unsafe { grasp_conv3x3_matrices(m, bt.as_ptr(), at.as_ptr(), gg.as_ptr()) }
    }

    /// The autograd-tracked 3x3 convolution; `mats` from [`conv3x3_matrices`] (never freed).
    pub fn conv3x3(x: &Tensor, w: &Tensor, bias: &Tensor, mode: i64, mats: usize) -> Result<Tensor, String> {
        let mut out = std::ptr::null_mut();
        // SAFETY: live tensors; `mats` is a non-null handle the kernel made and never frees.
        let error = unsafe { grasp_conv3x3(x.as_ptr(), w.as_ptr(), bias.as_ptr(), mode, mats, &mut out) };
        result(error, out)
    }

    /// The autograd-tracked stride-2 convolution (`kind`: a `Strided`); `mats` as for [`conv3x3`].
    pub fn conv_strided(
        x: &Tensor,
        w: &Tensor,
        bias: &Tensor,
        kind: i64,
        mats: usize,
    ) -> Result<Tensor, String> {
        let mut out = std::ptr::null_mut();
        // SAFETY: live tensors; `mats` is a non-null handle the kernel made and never frees.
        let error =
            unsafe { grasp_conv_strided(x.as_ptr(), w.as_ptr(), bias.as_ptr(), kind, mats, &mut out) };
        result(error, out)
    }

    /// Every transform through the kernels' general sparse form (`true`), or F(4,3)'s written out.
    pub fn set_generic(generic: bool) {
        // SAFETY: sets an atomic flag.
        unsafe { grasp_winograd_generic(generic) }
    }

    /// V `[a², tiles, C]`; `geom` is `[m, pad, rows, cols, ..]`, `bt` holds `(m + 2)²` floats.
    pub fn input(x: &Tensor, geom: &[i64; 7], bt: &[f32]) -> Result<Tensor, String> {
        let a = (geom[0] + 2) as usize;
        assert_eq!(bt.len(), a * a, "B^T has (m + 2)² entries");
        let mut out = std::ptr::null_mut();
        // SAFETY: `x` is a live tensor, `geom` holds the 4 values read and `bt` the a² floats.
        let error = unsafe { grasp_winograd_input(x.as_ptr(), geom.as_ptr(), bt.as_ptr(), &mut out) };
        result(error, out)
    }

    /// The channels-last output `[n, K, h, w]`; `geom` is `[m, pad, rows, cols, n, h, w]`, `at`
    /// holds `m (m + 2)` floats. The kernel checks `prod`'s shape against them.
    pub fn output(prod: &Tensor, bias: &Tensor, geom: &[i64; 7], at: &[f32]) -> Result<Tensor, String> {
        assert_eq!(at.len() as i64, geom[0] * (geom[0] + 2), "A^T has m (m + 2) entries");
        let mut out = std::ptr::null_mut();
        // SAFETY: live tensors, the 7 values of `geom` and the m (m + 2) floats of `at`.
        let error = unsafe {
            grasp_winograd_output(prod.as_ptr(), bias.as_ptr(), geom.as_ptr(), at.as_ptr(), &mut out)
        };
        result(error, out)
    }
}

/// Without the native kernels the transforms are libtorch ops.
#[cfg(not(grasp_native_deform))]
mod native {
    use tch::Tensor;

    pub const BUILT: bool = false;

    pub fn conv3x3_matrices(_: i64, _: &[f32], _: &[f32], _: &Tensor) -> usize {
        0
    }

    pub fn conv3x3(_: &Tensor, _: &Tensor, _: &Tensor, _: i64, _: usize) -> Result<Tensor, String> {
        Err("built without the native kernels".into())
    }

    pub fn conv_strided(_: &Tensor, _: &Tensor, _: &Tensor, _: i64, _: usize) -> Result<Tensor, String> {
        Err("built without the native kernels".into())
    }

    pub fn set_generic(_: bool) {}

    pub fn input(_: &Tensor, _: &[i64; 7], _: &[f32]) -> Result<Tensor, String> {
        Err("built without the native kernels".into())
    }

    pub fn output(_: &Tensor, _: &Tensor, _: &[i64; 7], _: &[f32]) -> Result<Tensor, String> {
        Err("built without the native kernels".into())
    }
}

#[cfg(test)]
pub(crate) mod tests;
