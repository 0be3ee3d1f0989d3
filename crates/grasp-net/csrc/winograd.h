// What csrc/winograd.cpp's transforms offer the training graph's 3x3s (csrc/winograd_train.cpp).
#pragma once

#include <ATen/ATen.h>

#include "native.h"

namespace grasp::winograd {

// Tile geometry: `a = m + 2` taps per side, `rows x cols` tiles per image (with room for the
// sub-kernel shifts), the first tile's window starting `pad` pixels above and left of the image.
struct Tiles {
  int64_t n, c, h, w, m, a, pad, rows, cols;
  int64_t per_image() const { return rows * cols; }
  int64_t count() const { return n * rows * cols; }
};

// V = B^T d B of tiles [begin, end) of the channels-last `x` (`win x win` windows; see the
// definition), tile p's tap rows at v + (p - base) * tile_stride + tap * tap_stride (by default
// tile-major: tile_stride a*a*c, tap_stride c); `stream`: stores past the caches.
GRASP_CLONES void input_tiles(const Tiles& t, int64_t win, const float* x, const float* bt, const float* zeros,
                              float* v, float* buf, int64_t begin, int64_t end, int64_t base = 0,
                              int64_t tile_stride = -1, int64_t tap_stride = -1, bool stream = true);

// y = A^T M A + bias for tiles [begin, end), M read at prod + tap * tap_stride + (p - base) *
// tile_stride (see the definition).
GRASP_CLONES void output_tiles(const Tiles& t, int64_t k, int64_t tiles_h, int64_t tiles_w, const float* prod,
                               int64_t tap_stride, int64_t tile_stride, const float* at, const float* bias, float* y,
                               float* buf, int64_t begin, int64_t end, int64_t base = 0);

// The whole input transform as a [a*a, count, c] tensor (a strided view of tile-major memory).
at::Tensor transform_tiles(const Tiles& t, int64_t win, const at::Tensor& x, const float* bt);

// The channels-last output of the products `prod` [a*a, count, k] plus `bias`.
at::Tensor output_transform(const at::Tensor& prod, const at::Tensor& bias, const int64_t* geom, const float* at);

void check_f32_cpu(const at::Tensor& t, const char* what);

}  // namespace grasp::winograd
