// The deformable conv's bilinear sampling (its im2col columns) as one fused CPU kernel with a
// hand-written backward, registered as a libtorch autograd function.
//
// Why C++: tch has no custom autograd function, and the same sampling written as tensor ops
// (`src/deform/sample.rs`: corner rows and weights, then `embedding_bag`) spent 40 % of the op in
// `embedding_bag` and its sorting backward, besides its temporaries (docs/speed.md). Here every
// sample is the weighted sum of four contiguous channel rows of the channels-last input, and the
// backward is one pass over the column gradient: four dot products per sample (the offset and
// mask gradients) and four scaled adds into the input gradient. The semantics are exactly those of
// `sample.rs` (torchvision's), NaN offsets included; the Rust tests (`tests/deform_fused.rs`) hold
// the two against each other, and the torchvision fixture holds both.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <ATen/record_function.h>
#include <torch/csrc/autograd/custom_function.h>
#include <torch/csrc/jit/frontend/tracer.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include "native.h"

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// The sizes of one call; strides, padding and dilation as (rows, columns).
struct Dims {
  int64_t n, c, h, w, kh, kw, ho, wo, groups;
  int64_t sh, sw, ph, pw, dh, dw;
  int64_t k() const { return kh * kw; }
  int64_t cg() const { return c / groups; }
  int64_t l() const { return ho * wo; }
};

// One sampling point: its four corners (y0, x0), (y0, x1), (y1, x0), (y1, x1) as pointers to
// their channel rows (a row of zeros when outside the input), and the weights that make it.
template <typename T>
struct Point {
  const T* row[4];
  int64_t pixel[4];  // the corner's pixel in [N * H * W], -1 outside
  T bilinear[4];
  T hy, hx, ly, lx, m;
  bool nan;  // a non-finite position or mask weight on an outside corner: the sample is NaN
};

// `off` points at the sample's (dy, dx) pair and `mask` at its mask value (or is null); `in` is
// the group's first channel of the channels-last input, `zeros` a row of `cg` zeros.
template <typename T>
inline GRASP_INLINE Point<T> point(const Dims& d, const T* off, const T* mask, const T* in, const T* zeros,
                                   int64_t n, int64_t k, int64_t i, int64_t j) {
  Point<T> p;
  const int64_t a = k / d.kw, b = k % d.kw;
  const T y = off[0] + T(i * d.sh - d.ph + a * d.dh);
  const T x = off[1] + T(j * d.sw - d.pw + b * d.dw);
  const T y0 = std::floor(y), x0 = std::floor(x);
  p.ly = y - y0;
  p.lx = x - x0;
  p.hy = T(1) - p.ly;
  p.hx = T(1) - p.lx;
  p.m = mask ? *mask : T(1);
  p.bilinear[0] = p.hy * p.hx;
  p.bilinear[1] = p.hy * p.lx;
  p.bilinear[2] = p.ly * p.hx;
  p.bilinear[3] = p.ly * p.lx;
  const T ys[4] = {y0, y0, y0 + T(1), y0 + T(1)};
  const T xs[4] = {x0, x0 + T(1), x0, x0 + T(1)};
  p.nan = false;
  for (int q = 0; q < 4; ++q) {
    const bool inside = ys[q] >= T(0) && ys[q] <= T(d.h - 1) && xs[q] >= T(0) && xs[q] <= T(d.w - 1);
    if (inside) {
      p.pixel[q] = (n * d.h + int64_t(ys[q])) * d.w + int64_t(xs[q]);
      p.row[q] = in + p.pixel[q] * d.c;
    } else {
      // sample.rs weighs an outside corner by bilinear * 0 * mask: NaN when either is not finite.
      p.nan = p.nan || std::isnan(p.bilinear[q] * T(0) * p.m);
      p.pixel[q] = -1;
      p.row[q] = zeros;
    }
  }
  return p;
}

// Columns are stored as the sampling kind, or as bf16 bits (`uint16_t`) when the matmul runs in
// bf16: rounded to nearest even, NaN kept a quiet NaN, as c10::BFloat16 converts.
template <typename T>
inline GRASP_INLINE T load(const T* p, int64_t c) {
  return p[c];
}
inline GRASP_INLINE float load(const uint16_t* p, int64_t c) {
  const uint32_t u = uint32_t(p[c]) << 16;
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}
template <typename T>
inline GRASP_INLINE void store(T* p, int64_t c, T v) {
  p[c] = v;
}
inline GRASP_INLINE void store(uint16_t* p, int64_t c, float v) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  const bool nan = (u & 0x7fffffffu) > 0x7f800000u;
  u = nan ? 0x7fc00000u : u + 0x7fffu + ((u >> 16) & 1u);
  p[c] = uint16_t(u >> 16);
}

// Calls `f(p, col, at, g)` for every sampling point of output rows [begin, end) of n * Ho + i, in
// memory order: `col` is the offset of its `cg` values in the columns [N * L, K * C] (column
// k * C + c), `at` its index in the channels-last mask (twice that in the offset), `g` its offset
// group.
template <typename T, typename F>
inline GRASP_INLINE void for_each_point(const Dims& d, const T* in, const T* offset,
                                        const T* mask, const T* zeros, int64_t begin,
                                        int64_t end, F&& f) {
  const int64_t cg = d.cg();
  for (int64_t r = begin; r < end; ++r) {
    const int64_t n = r / d.ho, i = r % d.ho;
    for (int64_t j = 0; j < d.wo; ++j) {
      for (int64_t g = 0; g < d.groups; ++g) {
        for (int64_t k = 0; k < d.k(); ++k) {
          // The offset [N, Ho, Wo, G * K * 2] and mask [N, Ho, Wo, G * K] are channels-last.
          const int64_t pixel = (n * d.ho + i) * d.wo + j, at = pixel * d.groups * d.k() + g * d.k() + k;
          const T* m = mask ? mask + at : nullptr;
          const Point<T> p = point(d, offset + 2 * at, m, in + g * cg, zeros, n, k, i, j);
          f(p, (pixel * d.k() + k) * d.c + g * cg, at, g);
        }
      }
    }
  }
}

// Columns of output rows [begin, end).
template <typename T, typename C>
inline GRASP_INLINE void forward_rows(const Dims& d, const T* in, const T* offset,
                                      const T* mask, C* cols, int64_t begin, int64_t end) {
  const int64_t cg = d.cg();
  std::vector<T> zeros(cg, T(0));
  for_each_point(d, in, offset, mask, zeros.data(), begin, end,
                 [&](const Point<T>& p, int64_t col, int64_t, int64_t) GRASP_INLINE {
    C* dst = cols + col;
    if (p.nan) {
      for (int64_t c = 0; c < cg; ++c) store(dst, c, std::numeric_limits<T>::quiet_NaN());
      return;
    }
    T w[4];
    for (int q = 0; q < 4; ++q) w[q] = p.bilinear[q] * p.m;
    const T *r0 = p.row[0], *r1 = p.row[1], *r2 = p.row[2], *r3 = p.row[3];
#pragma omp simd
    for (int64_t c = 0; c < cg; ++c) store(dst, c, w[0] * r0[c] + w[1] * r1[c] + w[2] * r2[c] + w[3] * r3[c]);
  });
}

// Pointers the backward writes through; null where that gradient is not wanted.
template <typename T>
struct Grads {
  T* input;   // channels-last [N, H, W, C], zeroed; this task's own copy where tasks share a sample
  T* offset;  // channels-last, as the offset
  T* mask;    // channels-last, as the mask
};

// The backward of output rows [begin, end) of n * Ho + i, in one pass over the column gradient:
// per sample, four dot products with its corner rows (the offset and mask gradients) and four
// scaled adds into the corner rows' input gradient.
template <typename T, typename C>
inline GRASP_INLINE void backward_rows(const Dims& d, const T* in, const T* offset,
                                       const T* mask, const C* gcols, Grads<T> out,
                                       int64_t begin, int64_t end) {
  const int64_t cg = d.cg();
  std::vector<T> zeros(cg, T(0)), trash(cg, T(0));
  for_each_point(d, in, offset, mask, zeros.data(), begin, end,
                 [&](const Point<T>& p, int64_t col, int64_t at, int64_t g) GRASP_INLINE {
    const C* gc = gcols + col;
    const T *r0 = p.row[0], *r1 = p.row[1], *r2 = p.row[2], *r3 = p.row[3];
    T s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    // Outside corners (weight 0 in the forward), and every corner when no input gradient is
    // wanted, add into a scratch row: one loop for every case.
    T* gi[4];
    T w[4];
    for (int q = 0; q < 4; ++q) {
      const bool inside = out.input && p.pixel[q] >= 0;
      gi[q] = inside ? out.input + p.pixel[q] * d.c + g * cg : trash.data();
      w[q] = inside ? p.bilinear[q] * p.m : T(0);
    }
    T *g0 = gi[0], *g1 = gi[1], *g2 = gi[2], *g3 = gi[3];
#pragma omp simd reduction(+ : s0, s1, s2, s3)
    for (int64_t c = 0; c < cg; ++c) {
      const T v = load(gc, c);
      s0 += v * r0[c];
      s1 += v * r1[c];
      s2 += v * r2[c];
      s3 += v * r3[c];
      g0[c] += w[0] * v;
      g1[c] += w[1] * v;
      g2[c] += w[2] * v;
      g3[c] += w[3] * v;
    }
    if (out.offset) {
      out.offset[2 * at] = p.m * (-p.hx * s0 - p.lx * s1 + p.hx * s2 + p.lx * s3);
      out.offset[2 * at + 1] = p.m * (-p.hy * s0 + p.hy * s1 - p.ly * s2 + p.ly * s3);
    }
    if (out.mask) {
      out.mask[at] = p.bilinear[0] * s0 + p.bilinear[1] * s1 + p.bilinear[2] * s2 + p.bilinear[3] * s3;
    }
  });
}

GRASP_CLONES void forward_f32(const Dims& d, const float* in, const float* off, const float* m, float* cols,
                              int64_t b, int64_t e) {
  forward_rows(d, in, off, m, cols, b, e);
}
GRASP_CLONES void forward_f32_bf16(const Dims& d, const float* in, const float* off, const float* m,
                                   uint16_t* cols, int64_t b, int64_t e) {
  forward_rows(d, in, off, m, cols, b, e);
}
GRASP_CLONES void backward_f32(const Dims& d, const float* in, const float* off, const float* m,
                               const float* gc, Grads<float> out, int64_t b, int64_t e) {
  backward_rows(d, in, off, m, gc, out, b, e);
}
GRASP_CLONES void backward_f32_bf16(const Dims& d, const float* in, const float* off, const float* m,
                                    const uint16_t* gc, Grads<float> out, int64_t b, int64_t e) {
  backward_rows(d, in, off, m, gc, out, b, e);
}
// f64 (the gradient checks) needs no vector clones.
void forward_f64(const Dims& d, const double* in, const double* off, const double* m, double* cols, int64_t b,
                 int64_t e) {
  forward_rows(d, in, off, m, cols, b, e);
}
void backward_f64(const Dims& d, const double* in, const double* off, const double* m, const double* gc,
                  Grads<double> out, int64_t b, int64_t e) {
  backward_rows(d, in, off, m, gc, out, b, e);
}

template <typename T>
T* ptr(const at::Tensor& t) {
  return t.defined() ? t.data_ptr<T>() : nullptr;
}
uint16_t* bf16_bits(const at::Tensor& t) { return reinterpret_cast<uint16_t*>(t.data_ptr<at::BFloat16>()); }

void forward_any(const Dims& d, const at::Tensor& in, const at::Tensor& off, const at::Tensor& m,
                 at::Tensor& cols, int64_t b, int64_t e) {
  if (cols.scalar_type() == at::kBFloat16) {
    forward_f32_bf16(d, ptr<float>(in), ptr<float>(off), ptr<float>(m), bf16_bits(cols), b, e);
  } else if (in.scalar_type() == at::kFloat) {
    forward_f32(d, ptr<float>(in), ptr<float>(off), ptr<float>(m), ptr<float>(cols), b, e);
  } else {
    forward_f64(d, ptr<double>(in), ptr<double>(off), ptr<double>(m), ptr<double>(cols), b, e);
  }
}

void backward_any(const Dims& d, const at::Tensor& in, const at::Tensor& off, const at::Tensor& m,
                  const at::Tensor& gcols, const at::Tensor& gin, const at::Tensor& goff, const at::Tensor& gm,
                  int64_t b, int64_t e) {
  if (gcols.scalar_type() == at::kBFloat16) {
    backward_f32_bf16(d, ptr<float>(in), ptr<float>(off), ptr<float>(m), bf16_bits(gcols),
                      {ptr<float>(gin), ptr<float>(goff), ptr<float>(gm)}, b, e);
  } else if (in.scalar_type() == at::kFloat) {
    backward_f32(d, ptr<float>(in), ptr<float>(off), ptr<float>(m), ptr<float>(gcols),
                 {ptr<float>(gin), ptr<float>(goff), ptr<float>(gm)}, b, e);
  } else {
    backward_f64(d, ptr<double>(in), ptr<double>(off), ptr<double>(m), ptr<double>(gcols),
                 {ptr<double>(gin), ptr<double>(goff), ptr<double>(gm)}, b, e);
  }
}

// `NHWC` views: a free permute for channels-last tensors, one copy otherwise.
at::Tensor nhwc(const at::Tensor& t) { return t.permute({0, 2, 3, 1}).contiguous(); }
at::Tensor nchw_view(const at::Tensor& t) { return t.permute({0, 3, 1, 2}); }

Dims dims_of(const at::Tensor& in, const at::Tensor& off, const std::vector<int64_t>& geom) {
  Dims d;
  d.n = in.size(0);
  d.c = in.size(1);
  d.h = in.size(2);
  d.w = in.size(3);
  d.kh = geom[0];
  d.kw = geom[1];
  d.sh = geom[2];
  d.sw = geom[3];
  d.ph = geom[4];
  d.pw = geom[5];
  d.dh = geom[6];
  d.dw = geom[7];
  d.ho = off.size(2);
  d.wo = off.size(3);
  d.groups = off.size(1) / (2 * d.k());
  return d;
}

struct DeformColumns : public torch::autograd::Function<DeformColumns> {
  // `input` [N, C, H, W], `offset` [N, 2 G K, Ho, Wo], `mask` [N, G K, Ho, Wo] or empty, all
  // of one floating kind (f32 or f64); `geom` = kh, kw, stride, padding, dilation (rows, columns).
  // The columns have the input's kind, or bf16 with `bf16_cols` (f32 input only).
  static at::Tensor forward(AutogradContext* ctx, const at::Tensor& input, const at::Tensor& offset,
                            const at::Tensor& mask, std::vector<int64_t> geom, bool bf16_cols) {
    // Named in `grasp bench-train --profile` (src/profile.rs).
    RECORD_FUNCTION("grasp::deform_columns", std::vector<c10::IValue>({input, offset}));
    const Dims d = dims_of(input, offset, geom);
    const at::Tensor in = nhwc(input), off = nhwc(offset), m = mask.numel() > 0 ? nhwc(mask) : at::Tensor();
    const auto kind = bf16_cols ? at::kBFloat16 : input.scalar_type();
    at::Tensor cols = at::empty({d.n * d.l(), d.k() * d.c}, input.options().dtype(kind));
    at::parallel_for(0, d.n * d.ho, 1, [&](int64_t b, int64_t e) { forward_any(d, in, off, m, cols, b, e); });
    // Undefined tensors cannot be saved: the mask only when there is one.
    ctx->save_for_backward(m.defined() ? variable_list{in, off, m} : variable_list{in, off});
    ctx->saved_data["geom"] = geom;
    return cols;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor &in = saved[0], &off = saved[1];
    const at::Tensor m = saved.size() > 2 ? saved[2] : at::Tensor();
    const std::vector<int64_t> geom = ctx->saved_data["geom"].toIntVector();
    if (!grads[0].defined()) return {at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor()};
    const at::Tensor gcols = grads[0].contiguous();
    // The saved tensors are channels-last: their NCHW views have the sizes of the call.
    const Dims d = dims_of(nchw_view(in), nchw_view(off), geom);
    const bool want_input = ctx->needs_input_grad(0), want_offset = ctx->needs_input_grad(1);
    const bool want_mask = m.defined() && ctx->needs_input_grad(2);
    const at::Tensor goff = want_offset ? at::empty_like(off) : at::Tensor();
    const at::Tensor gm = want_mask ? at::empty_like(m) : at::Tensor();
    // One task per thread over contiguous output rows. Where tasks split a sample they would add
    // into the same input-gradient rows: each then adds into its own zeroed copy, summed after in
    // task order (so the result does not depend on scheduling).
    const int64_t rows = d.n * d.ho;
    const int64_t tasks = std::max<int64_t>(1, std::min<int64_t>(at::get_num_threads(), rows));
    const bool shared = tasks > 1 && d.n % tasks != 0;
    at::Tensor gin = want_input ? at::zeros_like(in) : at::Tensor();
    const at::Tensor copies =
        want_input && shared ? at::zeros({tasks - 1, d.n, d.h, d.w, d.c}, in.options()) : at::Tensor();
    std::vector<at::Tensor> own(tasks, gin);
    for (int64_t t = 1; copies.defined() && t < tasks; ++t) own[t] = copies[t - 1];
    at::parallel_for(0, tasks, 1, [&](int64_t b, int64_t e) {
      for (int64_t t = b; t < e; ++t) {
        const int64_t begin = rows * t / tasks, end = rows * (t + 1) / tasks;
        backward_any(d, in, off, m, gcols, own[t], goff, gm, begin, end);
      }
    });
    for (int64_t t = 1; copies.defined() && t < tasks; ++t) gin.add_(copies[t - 1]);
    return {want_input ? nchw_view(gin) : at::Tensor(), want_offset ? nchw_view(goff) : at::Tensor(),
            want_mask ? nchw_view(gm) : at::Tensor(), at::Tensor(), at::Tensor()};
  }
};

}  // namespace

extern "C" {

// The columns [N * Ho * Wo, K * C] of `input` sampled at `offset` (and weighted by `mask`, which
// may be null), tracked by autograd. `geom` holds 8 values: kh, kw, stride, padding and dilation
// as (rows, columns); `bf16_cols` (f32 input only) stores the columns as bf16, for a bf16 matmul.
// The shapes are checked by the caller (src/deform/op.rs); the kinds here.
// Returns null and sets `*out` (a new tensor the caller owns), or an error message to free with
// `grasp_native_free_error`.
char* grasp_deform_columns(const at::Tensor* input, const at::Tensor* offset, const at::Tensor* mask,
                           const int64_t* geom, bool bf16_cols, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("deform columns", {
    const auto kind = input->scalar_type();
    TORCH_CHECK(kind == at::kFloat || kind == at::kDouble, "deform columns: input must be f32 or f64, got ",
                kind);
    TORCH_CHECK(input->device().is_cpu() && offset->device().is_cpu() && (!mask || mask->device().is_cpu()),
                "deform columns: the fused kernel runs on the CPU only");
    TORCH_CHECK(offset->scalar_type() == kind && (!mask || mask->scalar_type() == kind),
                "deform columns: offset and mask must have the input's kind");
    TORCH_CHECK(!bf16_cols || kind == at::kFloat, "deform columns: bf16 columns need f32 input");
    // No mask: an empty tensor (autograd cannot take an undefined input).
    const at::Tensor m = mask ? *mask : at::empty({0}, input->options());
    at::Tensor cols = DeformColumns::apply(*input, *offset, m, std::vector<int64_t>(geom, geom + 8), bf16_cols);
    *out = new at::Tensor(std::move(cols));
  })
}

// Frees an error message of any of the native kernels (this one's and csrc/winograd.cpp's).
void grasp_native_free_error(char* message) { std::free(message); }

// Whether the JIT tracer is recording on this thread: the kernel's loops are opaque to it (a
// traced module would replay the example's columns as constants), so the caller samples with
// tensor ops, which the tracer records op by op.
bool grasp_deform_tracing() { return torch::jit::tracer::isTracing(); }

}  // extern "C"
