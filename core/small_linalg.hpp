// Small fixed-size dense kernels written out for the size: Eigen's LLT::solve routes even 3x3 and
// 6x6 systems through its general triangular-solve kernels, which dominate at these sizes.
#pragma once

#include <cmath>

#include "core/math.hpp"

namespace aware {

// L^-1 for the Cholesky factor L (A = L L') of a symmetric positive definite A. Returns false
// (and leaves *linv unspecified) if A is not positive definite or not finite.
template <int N>
bool cholesky_inverse_factor(const Mat<N, N>& a, Mat<N, N>* linv) {
  Mat<N, N> l = Mat<N, N>::Zero();
  for (int j = 0; j < N; ++j) {
    double d = a(j, j);
    for (int m = 0; m < j; ++m) d -= l(j, m) * l(j, m);
    if (!(d > 0.0)) return false;  // also rejects NaN
    l(j, j) = std::sqrt(d);
    for (int i = j + 1; i < N; ++i) {
      double v = a(i, j);
      for (int m = 0; m < j; ++m) v -= l(i, m) * l(j, m);
      l(i, j) = v / l(j, j);
    }
  }
  Mat<N, N>& li = *linv;
  li.setZero();
  for (int j = 0; j < N; ++j) {
    li(j, j) = 1.0 / l(j, j);
    for (int i = j + 1; i < N; ++i) {
      double v = 0.0;
      for (int m = j; m < i; ++m) v -= l(i, m) * li(m, j);
      li(i, j) = v / l(i, i);
    }
  }
  return std::isfinite(li.sum());
}

}  // namespace aware
