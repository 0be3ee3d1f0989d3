// The training graph's stride-1 "same" 3x3s (src/winograd/train.rs) as a libtorch autograd
// function, on the transforms of csrc/winograd.cpp.
//
// Why: oneDNN's weight gradient of a channels-last 3x3 ran at a third of its forward's speed here
// (docs/speed.md, stop 24), so the weight gradient is taken in the Winograd domain; the forward
// and input gradient are Winograd convolutions too where that pays (`Path`). A narrow conv's
// transforms move more bytes than its GEMM does arithmetic, so its kernels work a cache-sized
// block of tiles at a time (docs/speed.md, stop 26).
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <ATen/record_function.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <exception>
#include <map>
#include <mutex>
#include <vector>

#include "native.h"
#include "winograd.h"

namespace {

using namespace grasp::winograd;

// The F(m, 3) matrices of src/winograd.rs for the training graph's 3x3s: B^T (a x a), A^T (m x a)
// and A (a x m), kron(G, G) ([a*a, 9] f32) and its transpose.
struct Matrices {
  int64_t m;
  std::vector<float> bt, at, a;
  at::Tensor gg, gg_t;
};

// U [a*a, c, k] = kron(G, G) w of the weight `w` [k, c, 3, 3]: what the tiles are multiplied by
// (weight_from below goes the other way).
at::Tensor weight_tiles(const at::Tensor& w, const Matrices& mat) {
  const int64_t k = w.size(0), c = w.size(1), a = mat.m + 2;
  return mat.gg.mm(w.permute({2, 3, 1, 0}).reshape({9, c * k})).view({a * a, c, k});
}

// The Winograd convolution (pad 1) of the channels-last `xc` [n, c, h, w] with `w` [k, c, 3, 3]
// plus `bias` [k], and the input transform V it made.
std::pair<at::Tensor, at::Tensor> winograd_conv(const at::Tensor& xc, const at::Tensor& w, const at::Tensor& bias,
                                                const Matrices& mat) {
  const int64_t n = xc.size(0), c = xc.size(1), h = xc.size(2), wd = xc.size(3), k = w.size(0);
  const int64_t m = mat.m, a = m + 2, rows = (h + m - 1) / m, cols = (wd + m - 1) / m;
  at::Tensor v = transform_tiles(Tiles{n, c, h, wd, m, a, 1, rows, cols}, a, xc, mat.bt.data());
  const at::Tensor u = weight_tiles(w, mat);
  const int64_t geom[7] = {m, 1, rows, cols, n, h, wd};
  // Products tile-major too (bmm writes into the strided view), so each output tile reads one
  // contiguous block.
  at::Tensor prod = at::empty({n * rows * cols, a * a, k}, xc.options().memory_format(at::MemoryFormat::Contiguous));
  at::Tensor taps = prod.transpose(0, 1);
  at::bmm_out(taps, v, u);
  at::Tensor y = output_transform(taps, bias, geom, mat.at.data());
  return {y, v};
}

// dL/dW [k, c, 3, 3] from dU [a*a, c, k]: kron(G, G)^T dU.
at::Tensor weight_from(const at::Tensor& du, int64_t c, int64_t k, const Matrices& mat) {
  const int64_t a = mat.m + 2;
  return mat.gg_t.mm(du.view({a * a, c * k})).view({3, 3, c, k}).permute({3, 2, 0, 1}).contiguous();
}

// dM = A dY A^T of the channels-last output gradient `gc` [n, k, h, w]'s tiles.
at::Tensor grad_tiles(const at::Tensor& gc, const Matrices& mat) {
  const int64_t n = gc.size(0), k = gc.size(1), h = gc.size(2), w = gc.size(3), m = mat.m;
  const Tiles t{n, k, h, w, m, m + 2, 0, (h + m - 1) / m, (w + m - 1) / m};
  return transform_tiles(t, m, gc, mat.a.data());
}

// Tiles per block of the blocked kernels: their transformed input and products (a*a rows of c
// and of k floats per tile) about 2 MB, near the core's share of the cache.
int64_t block_tiles(int64_t a, int64_t c, int64_t k) {
  return std::clamp<int64_t>((2 << 20) / (a * a * (c + k) * 4), 8, 4096);
}

// winograd_conv a block of tiles at a time: each thread transforms `block` tiles into a buffer,
// multiplies it by U and writes those tiles' outputs while the buffer is still in its cache, so
// neither V nor the products make a round trip through memory (a narrow conv's transforms move
// more bytes than its GEMM does arithmetic). V is not kept.
at::Tensor winograd_conv_blocked(const at::Tensor& xc, const at::Tensor& w, const at::Tensor& bias,
                                 const Matrices& mat) {
  RECORD_FUNCTION("grasp::winograd_blocked", std::vector<c10::IValue>({xc, w}));
  const int64_t n = xc.size(0), c = xc.size(1), h = xc.size(2), wd = xc.size(3), k = w.size(0);
  const int64_t m = mat.m, a = m + 2, rows = (h + m - 1) / m, cols = (wd + m - 1) / m;
  const Tiles t{n, c, h, wd, m, a, 1, rows, cols};
  const Tiles to{n, k, h, wd, m, a, 1, rows, cols};
  const at::Tensor u = weight_tiles(w, mat);
  at::Tensor y = at::empty({n, k, h, wd}, xc.options().memory_format(at::MemoryFormat::ChannelsLast));
  const at::Tensor b = bias.contiguous();
  const int64_t count = t.count(), block = block_tiles(a, c, k), blocks = (count + block - 1) / block;
  const std::vector<float> zeros(c, 0.0f);
  const float* xp = xc.data_ptr<float>();
  const float* bp = b.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  const auto opts = xc.options().memory_format(at::MemoryFormat::Contiguous);
  at::parallel_for(0, blocks, 1, [&](int64_t b0, int64_t b1) {
    at::Tensor vb = at::empty({a * a, block, c}, opts), pb = at::empty({a * a, block, k}, opts);
    std::vector<float> buf(std::max(a * a * 16, m * a * k));
    for (int64_t i = b0; i < b1; ++i) {
      const int64_t p0 = i * block, p1 = std::min(count, p0 + block), nb = p1 - p0;
      input_tiles(t, a, xp, mat.bt.data(), zeros.data(), vb.data_ptr<float>(), buf.data(), p0, p1, p0, c,
                  block * c, false);
      at::Tensor prod = pb.narrow(1, 0, nb);
      at::bmm_out(prod, vb.narrow(1, 0, nb), u);
      output_tiles(to, k, rows, cols, pb.data_ptr<float>(), block * k, k, mat.at.data(), bp, yp, buf.data(), p0, p1,
                   p0);
    }
  });
  return y;
}

// dL/dW [k, c, 3, 3] of a stride-1 "same" 3x3 cross-correlation from its input `x` [n, c, h, w]
// and output gradient `gy` [n, k, h, w], in the Winograd domain: dU[tap] = V[tap]^T dM[tap] with
// V = B^T d B of the input tiles and dM = A dY A^T of the output gradient's, then
// dW = kron(G, G)^T dU. A block of tiles at a time, as winograd_conv_blocked: each thread sums its
// blocks' products into its own dU, and those are added at the end.
at::Tensor weight_grad(const at::Tensor& x, const at::Tensor& gy, const Matrices& mat) {
  RECORD_FUNCTION("grasp::winograd_weight_grad", std::vector<c10::IValue>({x, gy}));
  const at::Tensor xc = x.contiguous(at::MemoryFormat::ChannelsLast);
  const at::Tensor gc = gy.contiguous(at::MemoryFormat::ChannelsLast);
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3), k = gy.size(1), m = mat.m, a = m + 2;
  const int64_t rows = (h + m - 1) / m, cols = (w + m - 1) / m;
  const Tiles t{n, c, h, w, m, a, 1, rows, cols};
  const Tiles tg{n, k, h, w, m, a, 0, rows, cols};
  const int64_t count = t.count(), block = block_tiles(a, c, k), blocks = (count + block - 1) / block;
  const std::vector<float> zeros(std::max(c, k), 0.0f);
  const float* xp = xc.data_ptr<float>();
  const float* gp = gc.data_ptr<float>();
  const auto opts = xc.options().memory_format(at::MemoryFormat::Contiguous);
  std::map<int64_t, at::Tensor> parts;
  std::mutex lock_parts;
  at::parallel_for(0, blocks, 1, [&](int64_t b0, int64_t b1) {
    at::Tensor vb = at::empty({a * a, block, c}, opts), db = at::empty({a * a, block, k}, opts);
    at::Tensor part = at::zeros({a * a, c, k}, opts);
    std::vector<float> buf(a * a * 16);
    for (int64_t i = b0; i < b1; ++i) {
      const int64_t p0 = i * block, p1 = std::min(count, p0 + block), nb = p1 - p0;
      input_tiles(t, a, xp, mat.bt.data(), zeros.data(), vb.data_ptr<float>(), buf.data(), p0, p1, p0, c,
                  block * c, false);
      input_tiles(tg, m, gp, mat.a.data(), zeros.data(), db.data_ptr<float>(), buf.data(), p0, p1, p0, k,
                  block * k, false);
      part.baddbmm_(vb.narrow(1, 0, nb).transpose(1, 2), db.narrow(1, 0, nb));
    }
    // Keyed by the range, not the thread number: parallel_for may run this inline (one call)
    // inside another parallel region, where thread numbers are the outer region's.
    const std::lock_guard<std::mutex> lock(lock_parts);
    parts.emplace(b0, std::move(part));
  });
  // Summed in the ranges' order, not the threads' finishing order: the same sum on every run
  // (training resumes to the bit, docs/reliability.md).
  at::Tensor du = at::zeros({a * a, c, k}, opts);
  for (const auto& [begin, part] : parts) du.add_(part);
  return weight_from(du, c, k, mat);
}

// How a training 3x3 runs its forward and input gradient (src/winograd/train.rs `Path`, the same
// numbers): oneDNN's direct convolution, the blocked Winograd one, or the whole-tensor Winograd
// one that keeps V for the weight gradient. The weight gradient is always Winograd's.
enum class Path : int64_t { Direct = 0, Blocked = 1, Wide = 2 };

// A stride-1 "same" 3x3 convolution for the training graph (`Path`). The input gradient is the
// convolution of the output gradient with the kernel flipped and transposed.
struct Conv3x3 : public torch::autograd::Function<Conv3x3> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x, const at::Tensor& w,
                            const at::Tensor& bias, int64_t path, const Matrices* mat) {
    RECORD_FUNCTION("grasp::conv3x3", std::vector<c10::IValue>({x, w}));
    ctx->save_for_backward({x, w});
    ctx->saved_data["has_bias"] = bias.numel() > 0;
    ctx->saved_data["mat"] = reinterpret_cast<int64_t>(mat);
    ctx->saved_data["path"] = path;
    if (static_cast<Path>(path) == Path::Direct) {
      const c10::optional<at::Tensor> b = bias.numel() > 0 ? c10::optional<at::Tensor>(bias) : c10::nullopt;
      return at::convolution(x, w, b, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1);
    }
    const at::Tensor xc = x.contiguous(at::MemoryFormat::ChannelsLast);
    const at::Tensor b = bias.numel() > 0 ? bias : at::zeros({w.size(0)}, w.options());
    if (static_cast<Path>(path) == Path::Blocked) return winograd_conv_blocked(xc, w.contiguous(), b, *mat);
    auto [y, v] = winograd_conv(xc, w.contiguous(), b, *mat);
    ctx->saved_data["v"] = v;
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor &x = saved[0], &w = saved[1], &gy = grads[0];
    const auto* mat = reinterpret_cast<const Matrices*>(ctx->saved_data["mat"].toInt());
    const Path path = static_cast<Path>(ctx->saved_data["path"].toInt());
    at::Tensor gx, gw, gb;
    if (gy.defined() && ctx->needs_input_grad(0)) {
      if (path == Path::Direct) {
        gx = std::get<0>(at::convolution_backward(gy, x, w, c10::nullopt, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1,
                                                  {true, false, false}));
      } else {
        const at::Tensor gc = gy.contiguous(at::MemoryFormat::ChannelsLast);
        const at::Tensor flipped = w.transpose(0, 1).flip({2, 3}).contiguous();
        const at::Tensor zeros = at::zeros({w.size(1)}, w.options());
        gx = path == Path::Blocked ? winograd_conv_blocked(gc, flipped, zeros, *mat)
                                   : winograd_conv(gc, flipped, zeros, *mat).first;
      }
    }
    if (gy.defined() && ctx->needs_input_grad(1)) {
      if (path == Path::Wide) {
        const at::Tensor v = ctx->saved_data["v"].toTensor();
        const at::Tensor dm = grad_tiles(gy.contiguous(at::MemoryFormat::ChannelsLast), *mat);
        gw = weight_from(at::bmm(v.transpose(1, 2), dm), x.size(1), w.size(0), *mat);
      } else {
        gw = weight_grad(x, gy, *mat);
      }
    }
    if (gy.defined() && ctx->saved_data["has_bias"].toBool() && ctx->needs_input_grad(2)) gb = gy.sum({0, 2, 3});
    return {gx, gw, gb, at::Tensor(), at::Tensor()};
  }
};

// The training graph's stride-2 convs with padding 1 (src/winograd/strided.rs): a 3x3 or 4x4
// conv (`Down`) and a 4x4 transposed conv (`Up`, output twice the input). Forward and input
// gradient are oneDNN's; the weight gradient, which oneDNN ran at a third of its forward's speed
// on these shapes (docs/speed.md, stop 27), splits by the phase (row and column parity) of the
// full-resolution side's pixels: each phase's share is the weight gradient of a stride-1 "same"
// 3x3 between the half-resolution tensors (weight_grad), whose taps are the kernel's taps of
// that phase.
enum class Strided : int64_t { Down = 0, Up = 1 };

// Phase (p, q) of `t`: its pixels (2i + p, 2j + q), zero-padded to h x w, channels-last.
at::Tensor phase(const at::Tensor& t, int64_t p, int64_t q, int64_t h, int64_t w) {
  at::Tensor s = t.slice(2, p, INT64_MAX, 2).slice(3, q, INT64_MAX, 2);
  if (s.size(2) != h || s.size(3) != w) s = at::constant_pad_nd(s, {0, w - s.size(3), 0, h - s.size(2)});
  return s.contiguous(at::MemoryFormat::ChannelsLast);
}

// Per kernel tap along an axis: the phase that meets it and its place in that phase's 3x3
// (Down: y[i] = sum_t x[2i - 1 + t] w[t]; Up: y[2i - 1 + t] += x[i] w[t]).
struct PhaseTaps {
  int64_t phase[4], tap[4];
};
constexpr PhaseTaps DOWN3{{1, 0, 1}, {0, 1, 1}}, DOWN4{{1, 0, 1, 0}, {0, 1, 1, 2}}, UP4{{1, 0, 1, 0}, {2, 1, 1, 0}};

// dL/dW of a `Strided` conv: `w` [k, c, kh, kw] (Down) or [c, k, 4, 4] (Up), `x` its input and
// `gy` its output gradient.
at::Tensor strided_weight_grad(Strided kind, const at::Tensor& x, const at::Tensor& gy, const at::Tensor& w,
                               const Matrices& mat) {
  RECORD_FUNCTION("grasp::strided_weight_grad", std::vector<c10::IValue>({x, gy}));
  const bool up = kind == Strided::Up;
  const int64_t taps = w.size(2);
  const PhaseTaps& pt = up ? UP4 : taps == 3 ? DOWN3 : DOWN4;
  const at::Tensor xc = x.contiguous(at::MemoryFormat::ChannelsLast);
  const at::Tensor gc = gy.contiguous(at::MemoryFormat::ChannelsLast);
  // The half-resolution side's size: each phase of the other side is padded (or is) that size.
  const int64_t h = (up ? x : gy).size(2), wd = (up ? x : gy).size(3);
  at::Tensor grads[2][2];
  for (int64_t p = 0; p < 2; ++p) {
    for (int64_t q = 0; q < 2; ++q) {
      if (!up && taps == 3 && p == 0 && q == 0) {
        // Phase (0, 0) of a 3x3 meets only the centre tap: one GEMM over the pixels.
        const at::Tensor xs = phase(xc, 0, 0, h, wd).permute({0, 2, 3, 1}).reshape({-1, x.size(1)});
        grads[0][0] = gc.permute({0, 2, 3, 1}).reshape({-1, gy.size(1)}).t().mm(xs);  // [k, c]
      } else {
        grads[p][q] = up ? weight_grad(xc, phase(gc, p, q, h, wd), mat) : weight_grad(phase(xc, p, q, h, wd), gc, mat);
      }
    }
  }
  at::Tensor gw = at::empty(w.sizes(), w.options());
  for (int64_t i = 0; i < taps; ++i) {
    for (int64_t j = 0; j < taps; ++j) {
      const at::Tensor& g = grads[pt.phase[i]][pt.phase[j]];
      const at::Tensor tap = g.dim() == 2 ? g : g.select(3, pt.tap[j]).select(2, pt.tap[i]);  // [k, c]
      gw.select(3, j).select(2, i).copy_(up ? tap.t() : tap);
    }
  }
  return gw;
}

// The conv of a `Strided` kind, as conv2d / conv_transpose2d compute it.
at::Tensor strided_conv(Strided kind, const at::Tensor& x, const at::Tensor& w, const c10::optional<at::Tensor>& b) {
  return at::convolution(x, w, b, {2, 2}, {1, 1}, {1, 1}, kind == Strided::Up, {0, 0}, 1);
}

struct StridedConv : public torch::autograd::Function<StridedConv> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x, const at::Tensor& w,
                            const at::Tensor& bias, int64_t kind, const Matrices* mat) {
    ctx->save_for_backward({x, w});
    ctx->saved_data["has_bias"] = bias.numel() > 0;
    ctx->saved_data["mat"] = reinterpret_cast<int64_t>(mat);
    ctx->saved_data["kind"] = kind;
    const c10::optional<at::Tensor> b = bias.numel() > 0 ? c10::optional<at::Tensor>(bias) : c10::nullopt;
    return strided_conv(static_cast<Strided>(kind), x, w, b);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor &x = saved[0], &w = saved[1], &gy = grads[0];
    const auto* mat = reinterpret_cast<const Matrices*>(ctx->saved_data["mat"].toInt());
    const Strided kind = static_cast<Strided>(ctx->saved_data["kind"].toInt());
    at::Tensor gx, gw, gb;
    if (gy.defined() && ctx->needs_input_grad(0)) {
      gx = std::get<0>(at::convolution_backward(gy, x, w, c10::nullopt, {2, 2}, {1, 1}, {1, 1}, kind == Strided::Up,
                                                {0, 0}, 1, {true, false, false}));
    }
    if (gy.defined() && ctx->needs_input_grad(1)) gw = strided_weight_grad(kind, x, gy, w, *mat);
    if (gy.defined() && ctx->saved_data["has_bias"].toBool() && ctx->needs_input_grad(2)) gb = gy.sum({0, 2, 3});
    return {gx, gw, gb, at::Tensor(), at::Tensor()};
  }
};

}  // namespace

extern "C" {

// The F(m, 3) matrices for grasp_conv3x3 (`bt`: B^T, (m + 2)^2 floats; `at`: A^T, m (m + 2)
// floats; `gg`: kron(G, G), [(m + 2)^2, 9] f32), for the life of the process (the caller makes
// them once). Null on a bad `gg`.
void* grasp_conv3x3_matrices(int64_t m, const float* bt, const float* at, const at::Tensor* gg) {
  const int64_t n = m + 2;
  if (gg->scalar_type() != at::kFloat || gg->dim() != 2 || gg->size(0) != n * n || gg->size(1) != 9) return nullptr;
  std::vector<float> a(n * m);
  for (int64_t i = 0; i < m; ++i) {
    for (int64_t j = 0; j < n; ++j) a[j * m + i] = at[i * n + j];
  }
  return new Matrices{m, std::vector<float>(bt, bt + n * n), std::vector<float>(at, at + m * n), std::move(a),
                      gg->contiguous(), gg->t().contiguous()};
}

// conv2d(x, w, bias, stride 1, padding 1) tracked by autograd, as Conv3x3 (`path`: a `Path`; `mat`
// from grasp_conv3x3_matrices); with grad mode off, conv2d's. `x` [n, c, h, w] and `w` [k, c, 3, 3]
// f32 on the CPU; `bias` [k] or empty.
char* grasp_conv3x3(const at::Tensor* x, const at::Tensor* w, const at::Tensor* bias, int64_t path, const void* mat,
                    at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("conv3x3", {
    check_f32_cpu(*x, "the input");
    check_f32_cpu(*w, "the weight");
    TORCH_CHECK(x->dim() == 4 && w->dim() == 4 && w->size(1) == x->size(1) && w->size(2) == 3 && w->size(3) == 3,
                "conv3x3: input ", x->sizes(), " and weight ", w->sizes(), " are not a 3x3 convolution");
    TORCH_CHECK(bias->numel() == 0 || bias->numel() == w->size(0), "conv3x3: bias of ", bias->numel(),
                " for ", w->size(0), " output channels");
    TORCH_CHECK(mat != nullptr, "conv3x3: no transform matrices");
    TORCH_CHECK(path >= 0 && path <= 2, "conv3x3: no path ", path);
    // No graph is recorded (evaluation under no_grad): the plain convolution, as conv2d would.
    const bool graph = at::GradMode::is_enabled();
    const c10::optional<at::Tensor> b = bias->numel() > 0 ? c10::optional<at::Tensor>(*bias) : c10::nullopt;
    at::Tensor y = graph ? Conv3x3::apply(*x, *w, *bias, path, static_cast<const Matrices*>(mat))
                         : at::convolution(*x, *w, b, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1);
    *out = new at::Tensor(std::move(y));
  })
}

// conv2d(x, w, bias, stride 2, padding 1) (`kind` 0, `w` [k, c, 3, 3] or [k, c, 4, 4], the
// latter on even sizes) or conv_transpose2d(x, w, bias, stride 2, padding 1) (`kind` 1, `w`
// [c, k, 4, 4]) tracked by autograd as StridedConv; with grad mode off, the plain convolution.
// `x` [n, c, h, w] and `w` f32 on the CPU; `bias` [k] or empty; `mat` from
// grasp_conv3x3_matrices.
char* grasp_conv_strided(const at::Tensor* x, const at::Tensor* w, const at::Tensor* bias, int64_t kind,
                         const void* mat, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("conv_strided", {
    check_f32_cpu(*x, "the input");
    check_f32_cpu(*w, "the weight");
    TORCH_CHECK(kind == 0 || kind == 1, "conv_strided: no kind ", kind);
    const bool up = kind == 1;
    const int64_t taps = w->dim() == 4 ? w->size(2) : 0;
    TORCH_CHECK(x->dim() == 4 && w->dim() == 4 && w->size(up ? 0 : 1) == x->size(1) && w->size(3) == taps &&
                    (up ? taps == 4 : taps == 3 || (taps == 4 && x->size(2) % 2 == 0 && x->size(3) % 2 == 0)),
                "conv_strided: input ", x->sizes(), " and weight ", w->sizes(), " are not a stride-2 ",
                up ? "transposed " : "", "conv it takes");
    const int64_t k = w->size(up ? 1 : 0);
    TORCH_CHECK(bias->numel() == 0 || bias->numel() == k, "conv_strided: bias of ", bias->numel(), " for ", k,
                " output channels");
    TORCH_CHECK(mat != nullptr, "conv_strided: no transform matrices");
    const c10::optional<at::Tensor> b = bias->numel() > 0 ? c10::optional<at::Tensor>(*bias) : c10::nullopt;
    at::Tensor y = at::GradMode::is_enabled()
                       ? StridedConv::apply(*x, *w, *bias, kind, static_cast<const Matrices*>(mat))
                       : strided_conv(static_cast<Strided>(kind), *x, *w, b);
    *out = new at::Tensor(std::move(y));
  })
}

}  // extern "C"
