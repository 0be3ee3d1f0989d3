// Winograd's input and output transforms (src/winograd.rs) as fused CPU kernels.
//
// Why C++: as libtorch ops each transform is a gather of the overlapping tiles, a small dense
// matmul and a copy into the layout the next step wants, three passes over a tensor 2.25x the
// activation; that memory traffic, not the multiply-adds, decided when Winograd paid
// (docs/speed.md, stop 23). Here a tile's taps are read once from the channels-last input (rows
// of C contiguous floats), transformed in a small buffer, and written once as the GEMM's rows;
// the output transform reads the GEMM's rows once and writes the channels-last result with its
// bias. `tests` in src/winograd.rs hold these against the libtorch-op form and against conv2d.
//
// The same transforms also serve training: csrc/winograd_train.cpp (through winograd.h).
#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <ATen/record_function.h>

// SSE's streaming stores where there are any (every x86-64); plain stores elsewhere.
#if defined(__SSE__)
#include <xmmintrin.h>
#define GRASP_STREAM_STORES 1
#else
#define GRASP_STREAM_STORES 0
#endif

#include <algorithm>
#include <atomic>
#include <exception>
#include <vector>

#include "native.h"
#include "winograd.h"
#include "winograd_f43.h"

namespace {

using grasp::winograd::Tiles;
using namespace grasp::winograd::f43;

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

// Stores CB floats of `acc` at `out`; STREAM: past the caches (`out` 16-byte aligned, CB a
// multiple of 4), for V, written once and read back by the GEMM long after, where caching it
// would only evict the input.
template <int CB, bool STREAM>
GRASP_INLINE inline void store(float* out, const float* acc) {
#if GRASP_STREAM_STORES
  if constexpr (STREAM && CB % 4 == 0) {
    for (int kk = 0; kk < CB; kk += 4) _mm_stream_ps(out + kk, _mm_loadu_ps(acc + kk));
    return;
  }
#endif
  for (int kk = 0; kk < CB; ++kk) out[kk] = acc[kk];
}

// out[0..CB) = sum over row r's nonzeros j of value * in[j][0..CB), each `in[j]` CB floats. CB a
// compile-time width, so the sum stays in vector registers: one store per output row instead of
// a load and a store per multiply-add.
template <int CB, bool STREAM>
GRASP_INLINE inline void combine(const Sparse& s, int64_t r, const float* const* in, float* out) {
  float acc[CB] = {};
  for (int64_t l = 0; l < s.count[r]; ++l) {
    const float f = s.value[r][l];
    const float* src = in[s.col[r][l]];
    for (int kk = 0; kk < CB; ++kk) acc[kk] += f * src[kk];
  }
  store<CB, STREAM>(out, acc);
}

// The transforms written out (winograd_f43.h): F(4,3)'s B^T (the input's) and A (the output
// gradient's). Through Sparse the same sums ran at about a tenth of the FMA peak and 40 % of the
// copy bandwidth: each multiply-add waited on a nonzero's column index and pointer
// (docs/speed.md, stop 27).
enum class Fixed { None, F4Input, F4Grad };

// Set by grasp_winograd_generic (tests and races): every matrix through Sparse.
std::atomic<bool> generic_only{false};

// Whether the matrix `m` handed in is the written-out `f` (and not switched off): the one test
// every transform's choice goes through.
template <size_t N>
bool written_out(const float* m, const float (&f)[N]) {
  return !generic_only.load(std::memory_order_relaxed) && std::equal(m, m + N, f);
}

Fixed fixed_of(const float* m, int64_t rows, int64_t cols) {
  if (rows != 6) return Fixed::None;
  if (cols == 6 && written_out(m, F4_BT)) return Fixed::F4Input;
  if (cols == 4 && written_out(m, F4_A)) return Fixed::F4Grad;
  return Fixed::None;
}

// out[r][0..CB) = (M in)[r] for every row r of the transform (`a` rows): a Fixed one's formulas,
// or Sparse's.
template <Fixed F, int CB, bool STREAM>
GRASP_INLINE inline void rows(const Sparse& s, int64_t a, const float* const* in, float* const* out) {
  if constexpr (F == Fixed::None) {
    for (int64_t r = 0; r < a; ++r) combine<CB, STREAM>(s, r, in, out[r]);
  } else {
    float r[6][CB];
    if constexpr (F == Fixed::F4Input) {
      bt_rows<CB>(in, r);
    } else {
      a_rows<CB>(in, r);
    }
    for (int i = 0; i < 6; ++i) store<CB, STREAM>(out[i], r[i]);
  }
}

// One tile's transform, channels [k0, k0 + CB): rows first (buf[xi, j] = sum_i B^T[xi, i]
// d[i, j]), then columns, straight into the GEMM's row of tap (xi, nu).
template <Fixed F, int CB, bool STREAM>
GRASP_INLINE inline void tile_block(const Tiles& t, int64_t win, const Sparse& b, const float* const* src,
                                    int64_t k0, float* buf, float* out, int64_t tap_stride) {
  const int64_t a = t.a;
  const float* in[8];
  float* o[8];
  for (int64_t j = 0; j < win; ++j) {
    for (int64_t i = 0; i < win; ++i) in[i] = src[i * win + j] + k0;
    for (int64_t xi = 0; xi < a; ++xi) o[xi] = buf + (xi * win + j) * CB;
    rows<F, CB, false>(b, a, in, o);
  }
  for (int64_t xi = 0; xi < a; ++xi) {
    for (int64_t j = 0; j < win; ++j) in[j] = buf + (xi * win + j) * CB;
    for (int64_t nu = 0; nu < a; ++nu) o[nu] = out + (xi * a + nu) * tap_stride + k0;
    if (STREAM && t.c % 4 == 0) {
      rows<F, CB, true>(b, a, in, o);
    } else {
      rows<F, CB, false>(b, a, in, o);
    }
  }
}

// Every channel of one tile: 16, then 8, then 1 at a time.
template <Fixed F>
GRASP_INLINE inline void tile_channels(const Tiles& t, int64_t win, const Sparse& b, const float* const* src,
                                       float* buf, float* out, int64_t ts, bool stream) {
  const int64_t c = t.c;
  int64_t k = 0;
  if (stream) {
    for (; k + 16 <= c; k += 16) tile_block<F, 16, true>(t, win, b, src, k, buf, out, ts);
    for (; k + 8 <= c; k += 8) tile_block<F, 8, true>(t, win, b, src, k, buf, out, ts);
  } else {
    for (; k + 16 <= c; k += 16) tile_block<F, 16, false>(t, win, b, src, k, buf, out, ts);
    for (; k + 8 <= c; k += 8) tile_block<F, 8, false>(t, win, b, src, k, buf, out, ts);
  }
  for (; k < c; ++k) tile_block<F, 1, false>(t, win, b, src, k, buf, out, ts);
}


// Channels [k0, k0 + CB) of one F(4,3) output tile (rows r*4.., columns q*4.. of image `img`):
// y = A^T M A + bias from the tile's products `tile` (taps `tap_stride` floats apart), the pixels
// inside the image written into the channels-last `y` ([n, h, w, k] in memory).
template <int CB>
GRASP_INLINE inline void f4_output_block(const Tiles& t, int64_t k, const float* tile, int64_t tap_stride,
                                         const float* bias, float* y, int64_t img, int64_t r, int64_t q, int64_t k0) {
  float rows[4][6][CB];  // [i][nu] = sum_xi A^T[i, xi] M[xi, nu]
  const float* in[6];
  for (int nu = 0; nu < 6; ++nu) {
    for (int xi = 0; xi < 6; ++xi) in[xi] = tile + (xi * 6 + nu) * tap_stride + k0;
    float o[4][CB];
    at_rows<CB>(in, o);
    for (int i = 0; i < 4; ++i) std::copy(o[i], o[i] + CB, rows[i][nu]);
  }
  for (int64_t i = 0; i < 4 && r * 4 + i < t.h; ++i) {
    for (int nu = 0; nu < 6; ++nu) in[nu] = rows[i][nu];
    float o[4][CB];
    at_rows<CB>(in, o);
    for (int64_t j = 0; j < 4 && q * 4 + j < t.w; ++j) {
      float* dst = y + ((img * t.h + r * 4 + i) * t.w + q * 4 + j) * k + k0;
      for (int kk = 0; kk < CB; ++kk) dst[kk] = o[j][kk] + bias[k0 + kk];
    }
  }
}

}  // namespace

namespace grasp::winograd {

// V[tap, p, :] = (B^T d B)[tap] for tiles [begin, end), d the tile's `win x win` window (stride
// m, from `pad` pixels above and left): `bt` is B^T (a x win, row-major), `x` the channels-last
// input, `zeros` a row of c zeros, `buf` a*win*16 floats of scratch. The input transform has
// win = a; the weight gradient's transform of the output gradient (A dY A^T) has win = m, pad 0
// and A (a x m) for B^T. Channels go 16, then 8, then 1 at a time.
//
// Where: tile p's tap row at v + (p - base) * tile_stride + tap * tap_stride (tile-major by
// default); `stream`: past the caches (for a V the GEMM reads long after), else through them (a
// block the same thread multiplies next, winograd_conv_blocked).
GRASP_CLONES void input_tiles(const Tiles& t, int64_t win, const float* x, const float* bt, const float* zeros,
                              float* v, float* buf, int64_t begin, int64_t end, int64_t base,
                              int64_t tile_stride, int64_t tap_stride, bool stream) {
  const int64_t c = t.c;
  const Sparse b(bt, t.a, win);
  const Fixed fixed = fixed_of(bt, t.a, win);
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
    float* out = v + (p - base) * (tile_stride < 0 ? t.a * t.a * c : tile_stride);
    const int64_t ts = tap_stride < 0 ? c : tap_stride;
    switch (fixed) {
      case Fixed::F4Input:
        tile_channels<Fixed::F4Input>(t, win, b, src.data(), buf, out, ts, stream);
        break;
      case Fixed::F4Grad:
        tile_channels<Fixed::F4Grad>(t, win, b, src.data(), buf, out, ts, stream);
        break;
      case Fixed::None:
        tile_channels<Fixed::None>(t, win, b, src.data(), buf, out, ts, stream);
        break;
    }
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
                               float* buf, int64_t begin, int64_t end, int64_t base) {
  const int64_t a = t.a, m = t.m;
  if (a == 6 && written_out(at, F4_AT)) {
    for (int64_t v = begin; v < end; ++v) {
      const int64_t img = v / (tiles_h * tiles_w), r = (v / tiles_w) % tiles_h, q = v % tiles_w;
      const float* tile = prod + (img * t.per_image() + r * t.cols + q - base) * tile_stride;
      int64_t k0 = 0;
      for (; k0 + 16 <= k; k0 += 16) f4_output_block<16>(t, k, tile, tap_stride, bias, y, img, r, q, k0);
      for (; k0 + 8 <= k; k0 += 8) f4_output_block<8>(t, k, tile, tap_stride, bias, y, img, r, q, k0);
      for (; k0 < k; ++k0) f4_output_block<1>(t, k, tile, tap_stride, bias, y, img, r, q, k0);
    }
    return;
  }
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
          const float* s = prod + (xi * a + nu) * tap_stride + (p - base) * tile_stride;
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

// Every transform through the general sparse form (`generic`), or F(4,3)'s written out where a
// transform is one of them (the default): for tests and races of the two.
void grasp_winograd_generic(bool generic) { generic_only.store(generic, std::memory_order_relaxed); }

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

}  // namespace grasp::winograd

using namespace grasp::winograd;

extern "C" {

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

// Every transform through the general sparse form (`generic`), or F(4,3)'s written out where a
// transform is one of them (the default): for tests and races of the two.
void grasp_winograd_generic(bool generic) { generic_only.store(generic, std::memory_order_relaxed); }

// The channels-last [n, K, h, w] output of the products `prod` ([a*a, n*rows*cols, K], f32, K
// contiguous: tap-major as bmm makes it, or tile-major as winograd_conv does) plus `bias` ([K]). `geom`: m, pad, rows, cols, n, h, w; `at`: A^T, m * (m + 2)
// floats.
char* grasp_winograd_output(const at::Tensor* prod, const at::Tensor* bias, const int64_t* geom,
                            const float* at, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("winograd output", { *out = new at::Tensor(output_transform(*prod, *bias, geom, at)); })
}

}  // extern "C"
