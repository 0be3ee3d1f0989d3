// Winograd's input and output transforms (src/winograd.rs) as fused CPU kernels.
//
// Why C++: as libtorch ops each transform is a gather of the overlapping tiles, a small dense
// matmul and a copy into the layout the next step wants, three passes over a tensor 2.25x the
// activation; that memory traffic, not the multiply-adds, decided when Winograd paid
// (docs/speed.md, stop 23). Here a tile's taps are read once from the channels-last input (rows
// of C contiguous floats), transformed in a small buffer, and written once as the GEMM's rows;
// the output transform reads the GEMM's rows once and writes the channels-last result with its
// bias. Not part of any autograd graph: inference only. `tests` in src/winograd.rs hold these
// against the libtorch-op form and against conv2d.
//
// The same input transform also serves training (`Conv3x3` below): oneDNN's weight gradient of a
// channels-last 3x3 ran at a third of its forward's speed here (docs/speed.md, stop 24), so the
// training graph's 3x3s take their weight gradient in the Winograd domain instead.
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <ATen/record_function.h>
#include <torch/csrc/autograd/custom_function.h>

// SSE's streaming stores where there are any (every x86-64); plain stores elsewhere.
#if defined(__SSE__)
#include <xmmintrin.h>
#define GRASP_STREAM_STORES 1
#else
#define GRASP_STREAM_STORES 0
#endif

#include <algorithm>
#include <exception>
#include <vector>

#include "native.h"

namespace {

// Tile geometry: `a = m + 2` taps per side, `rows x cols` tiles per image (with room for the
// sub-kernel shifts), the first tile's window starting `pad` pixels above and left of the image.
struct Tiles {
  int64_t n, c, h, w, m, a, pad, rows, cols;
  int64_t per_image() const { return rows * cols; }
  int64_t count() const { return n * rows * cols; }
};

// The nonzero entries of each row of a small row-major matrix (rows x cols <= 8 x 8): the
// transforms' matrices are a third zeros, and skipping them is most of the arithmetic saved.
struct Sparse {
  int64_t count[8];
  int64_t col[8][8];
  float value[8][8];
  Sparse(const float* m, int64_t rows, int64_t cols) {
    TORCH_CHECK(rows <= 8 && cols <= 8, "winograd: transform matrices up to 8 x 8, got ", rows, " x ", cols);
    for (int64_t r = 0; r < rows; ++r) {
      count[r] = 0;
      for (int64_t j = 0; j < cols; ++j) {
        if (m[r * cols + j] == 0.0f) continue;
        col[r][count[r]] = j;
        value[r][count[r]++] = m[r * cols + j];
      }
    }
  }
};

// out[0..CB) = sum over row r's nonzeros j of value * in[j][0..CB), each `in[j]` CB floats. CB a
// compile-time width, so the sum stays in vector registers: one store per output row instead of
// a load and a store per multiply-add. STREAM: stored past the caches (`out` 16-byte aligned, CB
// a multiple of 4), for V, written once and read back by the GEMM long after, where caching it
// would only evict the input.
template <int CB, bool STREAM>
GRASP_INLINE inline void combine(const Sparse& s, int64_t r, const float* const* in, float* out) {
  float acc[CB] = {};
  for (int64_t l = 0; l < s.count[r]; ++l) {
    const float f = s.value[r][l];
    const float* src = in[s.col[r][l]];
    for (int kk = 0; kk < CB; ++kk) acc[kk] += f * src[kk];
  }
#if GRASP_STREAM_STORES
  if constexpr (STREAM && CB % 4 == 0) {
    for (int kk = 0; kk < CB; kk += 4) _mm_stream_ps(out + kk, _mm_loadu_ps(acc + kk));
    return;
  }
#endif
  for (int kk = 0; kk < CB; ++kk) out[kk] = acc[kk];
}

// One tile's transform, channels [k0, k0 + CB): rows first (buf[xi, j] = sum_i B^T[xi, i]
// d[i, j]), then columns, straight into the GEMM's row of tap (xi, nu).
template <int CB>
GRASP_INLINE inline void tile_block(const Tiles& t, int64_t win, const Sparse& b, const float* const* src,
                                    int64_t k0, float* buf, float* out, int64_t tap_stride) {
  const int64_t a = t.a;
  const float* in[8];
  for (int64_t j = 0; j < win; ++j) {
    for (int64_t i = 0; i < win; ++i) in[i] = src[i * win + j] + k0;
    for (int64_t xi = 0; xi < a; ++xi) combine<CB, false>(b, xi, in, buf + (xi * win + j) * CB);
  }
  for (int64_t xi = 0; xi < a; ++xi) {
    for (int64_t j = 0; j < win; ++j) in[j] = buf + (xi * win + j) * CB;
    for (int64_t nu = 0; nu < a; ++nu) {
      float* o = out + (xi * a + nu) * tap_stride + k0;
      if (t.c % 4 == 0) {
        combine<CB, true>(b, nu, in, o);
      } else {
        combine<CB, false>(b, nu, in, o);
      }
    }
  }
}

// V[tap, p, :] = (B^T d B)[tap] for tiles [begin, end), d the tile's `win x win` window (stride
// m, from `pad` pixels above and left): `bt` is B^T (a x win, row-major), `x` the channels-last
// input, `zeros` a row of c zeros, `buf` a*win*16 floats of scratch. The input transform has
// win = a; the weight gradient's transform of the output gradient (A dY A^T) has win = m, pad 0
// and A (a x m) for B^T. Channels go 16, then 8, then 1 at a time.
GRASP_CLONES void input_tiles(const Tiles& t, int64_t win, const float* x, const float* bt, const float* zeros,
                              float* v, float* buf, int64_t begin, int64_t end) {
  const int64_t c = t.c;
  const Sparse b(bt, t.a, win);
  std::vector<const float*> src(win * win);
  for (int64_t p = begin; p < end; ++p) {
    const int64_t img = p / t.per_image(), r = (p / t.cols) % t.rows, q = p % t.cols;
    for (int64_t i = 0; i < win; ++i) {
      const int64_t y = r * t.m - t.pad + i;
      for (int64_t j = 0; j < win; ++j) {
        const int64_t xx = q * t.m - t.pad + j;
        const bool inside = y >= 0 && y < t.h && xx >= 0 && xx < t.w;
        src[i * win + j] = inside ? x + ((img * t.h + y) * t.w + xx) * c : zeros;
      }
    }
    // Tile-major: a tile's a*a rows are one contiguous block, so the writes are one stream.
    float* out = v + p * t.a * t.a * c;
    int64_t k = 0;
    for (; k + 16 <= c; k += 16) tile_block<16>(t, win, b, src.data(), k, buf, out, c);
    for (; k + 8 <= c; k += 8) tile_block<8>(t, win, b, src.data(), k, buf, out, c);
    for (; k < c; ++k) tile_block<1>(t, win, b, src.data(), k, buf, out, c);
  }
#if GRASP_STREAM_STORES
  _mm_sfence();  // the streamed rows are visible before the GEMM reads them
#endif
}

// The transform of `x` ([n, c, h, w], f32, channels-last contiguous) by input_tiles, as a new
// [a*a, n*rows*cols, c] tensor.
at::Tensor transform_tiles(const Tiles& t, int64_t win, const at::Tensor& x, const float* bt) {
  // Named in `grasp bench-train --profile` (src/profile.rs), as the other loops here.
  RECORD_FUNCTION("grasp::winograd_tiles", std::vector<c10::IValue>({x}));
  at::Tensor v = at::empty({t.count(), t.a * t.a, t.c}, x.options().memory_format(at::MemoryFormat::Contiguous));
  const std::vector<float> zeros(t.c, 0.0f);
  const float* xp = x.data_ptr<float>();
  float* vp = v.data_ptr<float>();
  at::parallel_for(0, t.count(), 16, [&](int64_t b, int64_t e) {
    std::vector<float> buf(t.a * win * 16);
    input_tiles(t, win, xp, bt, zeros.data(), vp, buf.data(), b, e);
  });
  // [a*a, count, c] with rows a*a*c apart: the GEMMs (bmm, baddbmm) take the stride as is.
  return v.transpose(0, 1);
}

// y = A^T M A + bias for tiles [begin, end) of the valid ones (`tiles_h x tiles_w` per image),
// written into the channels-last output `y` ([n, h, w, k] in memory) where inside the image.
// `prod` is [a*a, count, k] with taps `tap_stride` and tiles `tile_stride` floats apart (k
// contiguous), `at` A^T (m x a), `buf` m*a*k floats of scratch.
GRASP_CLONES void output_tiles(const Tiles& t, int64_t k, int64_t tiles_h, int64_t tiles_w, const float* prod,
                               int64_t tap_stride, int64_t tile_stride, const float* at, const float* bias, float* y,
                               float* buf, int64_t begin, int64_t end) {
  const int64_t a = t.a, m = t.m;
  for (int64_t v = begin; v < end; ++v) {
    const int64_t img = v / (tiles_h * tiles_w), r = (v / tiles_w) % tiles_h, q = v % tiles_w;
    const int64_t p = img * t.per_image() + r * t.cols + q;
    // Rows first: buf[i, nu, :] = sum_xi A^T[i, xi] M[xi, nu, :].
    std::fill(buf, buf + m * a * k, 0.0f);
    for (int64_t xi = 0; xi < a; ++xi) {
      for (int64_t i = 0; i < m; ++i) {
        const float f = at[i * a + xi];
        if (f == 0.0f) continue;
        for (int64_t nu = 0; nu < a; ++nu) {
          const float* s = prod + (xi * a + nu) * tap_stride + p * tile_stride;
          float* o = buf + (i * a + nu) * k;
          for (int64_t kk = 0; kk < k; ++kk) o[kk] += f * s[kk];
        }
      }
    }
    for (int64_t i = 0; i < m; ++i) {
      const int64_t oy = r * m + i;
      if (oy >= t.h) break;
      for (int64_t j = 0; j < m; ++j) {
        const int64_t ox = q * m + j;
        if (ox >= t.w) break;
        float* o = y + ((img * t.h + oy) * t.w + ox) * k;
        std::copy(bias, bias + k, o);
        for (int64_t nu = 0; nu < a; ++nu) {
          const float f = at[j * a + nu];
          if (f == 0.0f) continue;
          const float* s = buf + (i * a + nu) * k;
          for (int64_t kk = 0; kk < k; ++kk) o[kk] += f * s[kk];
        }
      }
    }
  }
}

Tiles tiles_of(const at::Tensor& x, const int64_t* geom) {
  TORCH_CHECK(x.dim() == 4, "winograd: the input must be 4-D, got ", x.dim(), " dimensions");
  return Tiles{x.size(0), x.size(1), x.size(2), x.size(3), geom[0], geom[0] + 2, geom[1], geom[2], geom[3]};
}

void check_f32_cpu(const at::Tensor& t, const char* what) {
  TORCH_CHECK(t.scalar_type() == at::kFloat && t.device().is_cpu(), "winograd: ", what,
              " must be f32 on the CPU, got ", t.scalar_type(), " on ", t.device());
}

// The channels-last [n, K, h, w] output of the products `prod` ([a*a, n*rows*cols, K], f32, K
// contiguous: tap-major as bmm makes it, or tile-major as winograd_conv does) plus `bias` ([K]). `geom`: m, pad, rows, cols, n, h, w; `at`: A^T, m * (m + 2)
// floats.
at::Tensor output_transform(const at::Tensor& prod, const at::Tensor& bias, const int64_t* geom, const float* at) {
  check_f32_cpu(prod, "the products");
  check_f32_cpu(bias, "the bias");
  const int64_t m = geom[0], n = geom[4], h = geom[5], w = geom[6], k = bias.numel();
  const Tiles t{n, k, h, w, m, m + 2, geom[1], geom[2], geom[3]};
  TORCH_CHECK(prod.dim() == 3 && prod.size(0) == t.a * t.a && prod.size(1) == t.count() && prod.size(2) == k &&
                  prod.stride(2) == 1,
              "winograd output: products of shape ", prod.sizes(), " do not match the tiles");
  RECORD_FUNCTION("grasp::winograd_output", std::vector<c10::IValue>({prod}));
  const int64_t th = (h + m - 1) / m, tw = (w + m - 1) / m;
  TORCH_CHECK(th <= t.rows && tw <= t.cols, "winograd output: more output tiles than tiles");
  at::Tensor y = at::empty({n, k, h, w}, prod.options().memory_format(at::MemoryFormat::ChannelsLast));
  const at::Tensor b = bias.contiguous();
  const float* pp = prod.data_ptr<float>();
  const float* bp = b.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  at::parallel_for(0, n * th * tw, 16, [&](int64_t s, int64_t e) {
    std::vector<float> buf(m * t.a * k);
    output_tiles(t, k, th, tw, pp, prod.stride(0), prod.stride(1), at, bp, yp, buf.data(), s, e);
  });
  return y;
}

// The F(m, 3) matrices of src/winograd.rs for the training graph's 3x3s: B^T (a x a), A^T (m x a)
// and A (a x m), kron(G, G) ([a*a, 9] f32) and its transpose.
struct Matrices {
  int64_t m;
  std::vector<float> bt, at, a;
  at::Tensor gg, gg_t;
};

// The Winograd convolution (pad 1) of the channels-last `xc` [n, c, h, w] with `w` [k, c, 3, 3]
// plus `bias` [k], and the input transform V it made.
std::pair<at::Tensor, at::Tensor> winograd_conv(const at::Tensor& xc, const at::Tensor& w, const at::Tensor& bias,
                                                const Matrices& mat) {
  const int64_t n = xc.size(0), c = xc.size(1), h = xc.size(2), wd = xc.size(3), k = w.size(0);
  const int64_t m = mat.m, a = m + 2, rows = (h + m - 1) / m, cols = (wd + m - 1) / m;
  at::Tensor v = transform_tiles(Tiles{n, c, h, wd, m, a, 1, rows, cols}, a, xc, mat.bt.data());
  const at::Tensor u = mat.gg.mm(w.permute({2, 3, 1, 0}).reshape({9, c * k})).view({a * a, c, k});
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

// dL/dW [k, c, 3, 3] of a stride-1 "same" 3x3 cross-correlation from its input `x` [n, c, h, w]
// and output gradient `gy` [n, k, h, w], in the Winograd domain: dU[tap] = V[tap]^T dM[tap] with
// V = B^T d B of the input tiles and dM = A dY A^T of the output gradient's, then
// dW = kron(G, G)^T dU. A few images at a time, so V and dM stay near the cache; dU is summed.
at::Tensor weight_grad(const at::Tensor& x, const at::Tensor& gy, const Matrices& mat) {
  RECORD_FUNCTION("grasp::winograd_weight_grad", std::vector<c10::IValue>({x, gy}));
  const at::Tensor xc = x.contiguous(at::MemoryFormat::ChannelsLast);
  const at::Tensor gc = gy.contiguous(at::MemoryFormat::ChannelsLast);
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3), k = gy.size(1), m = mat.m, a = m + 2;
  const int64_t rows = (h + m - 1) / m, cols = (w + m - 1) / m;
  // About 8 MB per transformed chunk.
  const int64_t per_image = a * a * rows * cols * std::max(c, k) * 4;
  const int64_t chunk = std::max<int64_t>(1, std::min<int64_t>(n, (8 << 20) / std::max<int64_t>(per_image, 1)));
  at::Tensor du = at::zeros({a * a, c, k}, xc.options().memory_format(at::MemoryFormat::Contiguous));
  for (int64_t i = 0; i < n; i += chunk) {
    const int64_t nc = std::min(chunk, n - i);
    const at::Tensor v = transform_tiles(Tiles{nc, c, h, w, m, a, 1, rows, cols}, a, xc.narrow(0, i, nc), mat.bt.data());
    du.baddbmm_(v.transpose(1, 2), grad_tiles(gc.narrow(0, i, nc), mat));
  }
  return weight_from(du, c, k, mat);
}

// A stride-1 "same" 3x3 convolution for the training graph. Its weight gradient is always taken
// in the Winograd domain (weight_grad); a `wide` one (src/winograd.rs `Winograd::fits`) also runs
// its forward and input gradient as Winograd convolutions (the input gradient is the convolution
// of the output gradient with the kernel flipped and transposed) and keeps the forward's V for
// the weight gradient; a narrow one runs them as oneDNN's.
struct Conv3x3 : public torch::autograd::Function<Conv3x3> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x, const at::Tensor& w,
                            const at::Tensor& bias, bool wide, const Matrices* mat) {
    RECORD_FUNCTION("grasp::conv3x3", std::vector<c10::IValue>({x, w}));
    ctx->save_for_backward({x, w});
    ctx->saved_data["has_bias"] = bias.numel() > 0;
    ctx->saved_data["mat"] = reinterpret_cast<int64_t>(mat);
    if (!wide) {
      const c10::optional<at::Tensor> b = bias.numel() > 0 ? c10::optional<at::Tensor>(bias) : c10::nullopt;
      return at::convolution(x, w, b, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1);
    }
    const at::Tensor b = bias.numel() > 0 ? bias : at::zeros({w.size(0)}, w.options());
    auto [y, v] = winograd_conv(x.contiguous(at::MemoryFormat::ChannelsLast), w.contiguous(), b, *mat);
    ctx->saved_data["v"] = v;
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const at::Tensor &x = saved[0], &w = saved[1], &gy = grads[0];
    const auto* mat = reinterpret_cast<const Matrices*>(ctx->saved_data["mat"].toInt());
    const bool wide = ctx->saved_data.count("v") > 0;
    at::Tensor gx, gw, gb;
    if (gy.defined() && ctx->needs_input_grad(0)) {
      if (wide) {
        const at::Tensor flipped = w.transpose(0, 1).flip({2, 3}).contiguous();
        const at::Tensor zeros = at::zeros({w.size(1)}, w.options());
        gx = winograd_conv(gy.contiguous(at::MemoryFormat::ChannelsLast), flipped, zeros, *mat).first;
      } else {
        gx = std::get<0>(at::convolution_backward(gy, x, w, c10::nullopt, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1,
                                                  {true, false, false}));
      }
    }
    if (gy.defined() && ctx->needs_input_grad(1)) {
      if (wide) {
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

// conv2d(x, w, bias, stride 1, padding 1) tracked by autograd, as Conv3x3 (`wide`: Winograd forward
// and input gradient too; `mat` from grasp_conv3x3_matrices); with grad mode off, conv2d's. `x` [n, c, h, w] and `w` [k, c, 3,
// 3] f32 on the CPU; `bias` [k] or empty.
char* grasp_conv3x3(const at::Tensor* x, const at::Tensor* w, const at::Tensor* bias, bool wide, const void* mat,
                    at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("conv3x3", {
    check_f32_cpu(*x, "the input");
    check_f32_cpu(*w, "the weight");
    TORCH_CHECK(x->dim() == 4 && w->dim() == 4 && w->size(1) == x->size(1) && w->size(2) == 3 && w->size(3) == 3,
                "conv3x3: input ", x->sizes(), " and weight ", w->sizes(), " are not a 3x3 convolution");
    TORCH_CHECK(bias->numel() == 0 || bias->numel() == w->size(0), "conv3x3: bias of ", bias->numel(),
                " for ", w->size(0), " output channels");
    TORCH_CHECK(mat != nullptr, "conv3x3: no transform matrices");
    // No graph is recorded (evaluation under no_grad): the plain convolution, as conv2d would.
    const bool graph = at::GradMode::is_enabled();
    const c10::optional<at::Tensor> b = bias->numel() > 0 ? c10::optional<at::Tensor>(*bias) : c10::nullopt;
    at::Tensor y = graph ? Conv3x3::apply(*x, *w, *bias, wide, static_cast<const Matrices*>(mat))
                         : at::convolution(*x, *w, b, {1, 1}, {1, 1}, {1, 1}, false, {0, 0}, 1);
    *out = new at::Tensor(std::move(y));
  })
}

// V [a*a, n*rows*cols, C] of the input `x` ([n, C, h, w], f32, CPU, any layout). `geom`: m, pad,
// rows, cols; `bt`: B^T, (m + 2)^2 floats. Null and `*out` set, or an error to free with
// `grasp_native_free_error` (deform_columns.cpp).
char* grasp_winograd_input(const at::Tensor* x, const int64_t* geom, const float* bt, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("winograd input", {
    check_f32_cpu(*x, "the input");
    const Tiles t = tiles_of(*x, geom);
    *out = new at::Tensor(transform_tiles(t, t.a, x->contiguous(at::MemoryFormat::ChannelsLast), bt));
  })
}

// The channels-last [n, K, h, w] output of the products `prod` ([a*a, n*rows*cols, K], f32, K
// contiguous: tap-major as bmm makes it, or tile-major as winograd_conv does) plus `bias` ([K]). `geom`: m, pad, rows, cols, n, h, w; `at`: A^T, m * (m + 2)
// floats.
char* grasp_winograd_output(const at::Tensor* prod, const at::Tensor* bias, const int64_t* geom,
                            const float* at, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("winograd output", { *out = new at::Tensor(output_transform(*prod, *bias, geom, at)); })
}

}  // extern "C"
