// F(4,3)'s transform matrices and their sums written out (csrc/winograd.cpp's Fixed path): the
// rows' common terms shared and every loop unrolled at compile time, so that the sums stay in
// vector registers. The matrices are what src/winograd.rs hands in; winograd.cpp compares the
// matrix it is given with these before it takes the written-out sums (`written_out`).
#pragma once

#include "native.h"

namespace grasp::winograd::f43 {

// B^T (6 x 6, the input's), A (6 x 4, the output gradient's) and A^T (4 x 6, the output's),
// row-major.
constexpr float F4_BT[36] = {4, 0, -5, 0, 1, 0, 0, -4, -4, 1, 1, 0, 0, 4, -4, -1, 1, 0,
                             0, -2, -1, 2, 1, 0, 0, 2, -1, -2, 1, 0, 0, 4, 0, -5, 0, 1};
constexpr float F4_A[24] = {1, 0, 0, 0, 1, 1, 1, 1, 1, -1, 1, -1, 1, 2, 4, 8, 1, -2, 4, -8, 0, 0, 0, 1};
constexpr float F4_AT[24] = {1, 1, 1, 1, 1, 0, 0, 1, -1, 2, -2, 0, 0, 1, 1, 4, 4, 0, 0, 1, -1, 8, -8, 1};

// r[i][0..CB) = (B^T d)[i] for the six rows d = in[0..6), CB floats each.
template <int CB>
GRASP_INLINE inline void bt_rows(const float* const* in, float (*r)[CB]) {
  for (int k = 0; k < CB; ++k) {
    const float d0 = in[0][k], d1 = in[1][k], d2 = in[2][k], d3 = in[3][k], d4 = in[4][k], d5 = in[5][k];
    const float p = d4 - 4.0f * d2, q = d3 - 4.0f * d1, u = d4 - d2, w = 2.0f * (d3 - d1);
    r[0][k] = 4.0f * d0 - 5.0f * d2 + d4;
    r[1][k] = p + q;
    r[2][k] = p - q;
    r[3][k] = u + w;
    r[4][k] = u - w;
    r[5][k] = 4.0f * d1 - 5.0f * d3 + d5;
  }
}

// r[i][0..CB) = (A d)[i] for the four rows d = in[0..4).
template <int CB>
GRASP_INLINE inline void a_rows(const float* const* in, float (*r)[CB]) {
  for (int k = 0; k < CB; ++k) {
    const float d0 = in[0][k], d1 = in[1][k], d2 = in[2][k], d3 = in[3][k];
    const float e = d0 + d2, o = d1 + d3, e4 = d0 + 4.0f * d2, o8 = 2.0f * d1 + 8.0f * d3;
    r[0][k] = d0;
    r[1][k] = e + o;
    r[2][k] = e - o;
    r[3][k] = e4 + o8;
    r[4][k] = e4 - o8;
    r[5][k] = d3;
  }
}

// out[j][0..CB) = (A^T m)[j] for the six rows m = in[0..6).
template <int CB>
GRASP_INLINE inline void at_rows(const float* const* in, float (*out)[CB]) {
  for (int k = 0; k < CB; ++k) {
    const float m0 = in[0][k], m1 = in[1][k], m2 = in[2][k], m3 = in[3][k], m4 = in[4][k], m5 = in[5][k];
    const float s = m1 + m2, d = m1 - m2, s2 = m3 + m4, d2 = m3 - m4;
    out[0][k] = m0 + s + s2;
    out[1][k] = d + 2.0f * d2;
    out[2][k] = s + 4.0f * s2;
    out[3][k] = d + 8.0f * d2 + m5;
  }
}

}  // namespace grasp::winograd::f43
