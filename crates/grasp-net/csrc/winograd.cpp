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
#include <ATen/ATen.h>
#include <ATen/Parallel.h>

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

// V[tap, p, :] for tiles [begin, end): `bt` is B^T (a x a, row-major), `x` the channels-last
// input, `zeros` a row of c zeros, `buf` a*a*c floats of scratch.
GRASP_CLONES void input_tiles(const Tiles& t, const float* x, const float* bt, const float* zeros, float* v,
                              float* buf, int64_t begin, int64_t end) {
  const int64_t a = t.a, c = t.c, tiles = t.count();
  std::vector<const float*> src(a * a);
  for (int64_t p = begin; p < end; ++p) {
    const int64_t img = p / t.per_image(), r = (p / t.cols) % t.rows, q = p % t.cols;
    for (int64_t i = 0; i < a; ++i) {
      const int64_t y = r * t.m - t.pad + i;
      for (int64_t j = 0; j < a; ++j) {
        const int64_t xx = q * t.m - t.pad + j;
        const bool inside = y >= 0 && y < t.h && xx >= 0 && xx < t.w;
        src[i * a + j] = inside ? x + ((img * t.h + y) * t.w + xx) * c : zeros;
      }
    }
    // Rows first: buf[xi, j, :] = sum_i B^T[xi, i] d[i, j, :].
    std::fill(buf, buf + a * a * c, 0.0f);
    for (int64_t i = 0; i < a; ++i) {
      for (int64_t xi = 0; xi < a; ++xi) {
        const float b = bt[xi * a + i];
        if (b == 0.0f) continue;
        for (int64_t j = 0; j < a; ++j) {
          const float* s = src[i * a + j];
          float* o = buf + (xi * a + j) * c;
          for (int64_t k = 0; k < c; ++k) o[k] += b * s[k];
        }
      }
    }
    // Then columns, straight into the GEMM's row of tap (xi, nu).
    for (int64_t xi = 0; xi < a; ++xi) {
      for (int64_t nu = 0; nu < a; ++nu) {
        float* o = v + ((xi * a + nu) * tiles + p) * c;
        std::fill(o, o + c, 0.0f);
        for (int64_t j = 0; j < a; ++j) {
          const float b = bt[nu * a + j];
          if (b == 0.0f) continue;
          const float* s = buf + (xi * a + j) * c;
          for (int64_t k = 0; k < c; ++k) o[k] += b * s[k];
        }
      }
    }
  }
}

// y = A^T M A + bias for tiles [begin, end) of the valid ones (`tiles_h x tiles_w` per image),
// written into the channels-last output `y` ([n, h, w, k] in memory) where inside the image.
// `prod` is [a*a, count, k], `at` A^T (m x a), `buf` m*a*k floats of scratch.
GRASP_CLONES void output_tiles(const Tiles& t, int64_t k, int64_t tiles_h, int64_t tiles_w, const float* prod,
                               const float* at, const float* bias, float* y, float* buf, int64_t begin,
                               int64_t end) {
  const int64_t a = t.a, m = t.m, tiles = t.count();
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
          const float* s = prod + ((xi * a + nu) * tiles + p) * k;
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

}  // namespace

extern "C" {

// V [a*a, n*rows*cols, C] of the input `x` ([n, C, h, w], f32, CPU, any layout). `geom`: m, pad,
// rows, cols; `bt`: B^T, (m + 2)^2 floats. Null and `*out` set, or an error to free with
// `grasp_native_free_error` (deform_columns.cpp).
char* grasp_winograd_input(const at::Tensor* x, const int64_t* geom, const float* bt, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("winograd input", {
    check_f32_cpu(*x, "the input");
    const Tiles t = tiles_of(*x, geom);
    const at::Tensor xc = x->contiguous(at::MemoryFormat::ChannelsLast);
    at::Tensor v = at::empty({t.a * t.a, t.count(), t.c}, xc.options());
    const std::vector<float> zeros(t.c, 0.0f);
    const float* xp = xc.data_ptr<float>();
    float* vp = v.data_ptr<float>();
    at::parallel_for(0, t.count(), 16, [&](int64_t b, int64_t e) {
      std::vector<float> buf(t.a * t.a * t.c);
      input_tiles(t, xp, bt, zeros.data(), vp, buf.data(), b, e);
    });
    *out = new at::Tensor(std::move(v));
  })
}

// The channels-last [n, K, h, w] output of the products `prod` ([a*a, n*rows*cols, K], f32,
// contiguous) plus `bias` ([K]). `geom`: m, pad, rows, cols, n, h, w; `at`: A^T, m * (m + 2)
// floats.
char* grasp_winograd_output(const at::Tensor* prod, const at::Tensor* bias, const int64_t* geom,
                            const float* at, at::Tensor** out) {
  GRASP_TRY_RETURN_ERROR("winograd output", {
    check_f32_cpu(*prod, "the products");
    check_f32_cpu(*bias, "the bias");
    const int64_t m = geom[0], n = geom[4], h = geom[5], w = geom[6], k = bias->numel();
    const Tiles t{n, k, h, w, m, m + 2, geom[1], geom[2], geom[3]};
    TORCH_CHECK(prod->dim() == 3 && prod->size(0) == t.a * t.a && prod->size(1) == t.count() &&
                    prod->size(2) == k && prod->is_contiguous(),
                "winograd output: products of shape ", prod->sizes(), " do not match the tiles");
    const int64_t th = (h + m - 1) / m, tw = (w + m - 1) / m;
    TORCH_CHECK(th <= t.rows && tw <= t.cols, "winograd output: more output tiles than tiles");
    at::Tensor y = at::empty({n, k, h, w}, prod->options().memory_format(at::MemoryFormat::ChannelsLast));
    const at::Tensor b = bias->contiguous();
    const float* pp = prod->data_ptr<float>();
    const float* bp = b.data_ptr<float>();
    float* yp = y.data_ptr<float>();
    at::parallel_for(0, n * th * tw, 16, [&](int64_t s, int64_t e) {
      std::vector<float> buf(m * t.a * k);
      output_tiles(t, k, th, tw, pp, at, bp, yp, buf.data(), s, e);
    });
    *out = new at::Tensor(std::move(y));
  })
}

}  // extern "C"
