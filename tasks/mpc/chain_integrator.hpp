// Chains of integrators with the previous input appended to the state, the structure of the
// paper's LTI model: x = [p, v, a, u_prev] per axis with jerk input (D = 3, K = 3), or
// [yaw, yaw_rate_prev] with yaw-rate input (D = 1, K = 1). Keeping u_prev in the state makes the
// input-increment cost lambda_Rcon ||u_k - u_{k-1}||^2 an ordinary stage cost (exact, no
// approximation). Without an increment cost the augmentation is dead weight (Augmented = false:
// x = [p, v, a], a quarter fewer states and about half the Riccati work). Products with A and B
// are written block by block: A is block upper triangular with scalar blocks dt^(j-i)/(j-i)!, so
// P*A costs O(nx^2 K) instead of O(nx^3).
#pragma once

#include "core/math.hpp"

namespace aware::tasks::mpc {

template <int D, int K, bool Augmented = true>
struct ChainIntegrator {
  static constexpr int kDim = D;     // axes per block
  static constexpr int kOrder = K;   // integrator order (3: jerk to position)
  static constexpr int kBlocks = Augmented ? K + 1 : K;  // state blocks of D entries
  static constexpr int kNx = D * kBlocks;
  static constexpr int kNu = D;
  using VecX = Vec<kNx>;
  using VecU = Vec<kNu>;
  using MatXX = Mat<kNx, kNx>;
  using MatXU = Mat<kNx, kNu>;

  constexpr ChainIntegrator() : ChainIntegrator(0.1) {}
  constexpr explicit ChainIntegrator(double dt) : dt_s(dt) {
    // taylor_[n] = dt^n / n!
    taylor_[0] = 1.0;
    for (int n = 1; n <= K; ++n) taylor_[n] = taylor_[n - 1] * dt / n;
  }

  double dt_s;

  // Scalar block A(i, j) for i, j < K (dt^(j-i)/(j-i)!), and B(i) = dt^(K-i)/(K-i)!, B(K) = 1.
  constexpr double a(int i, int j) const { return j < i ? 0.0 : taylor_[j - i]; }
  constexpr double b(int i) const { return i == K ? 1.0 : taylor_[K - i]; }

  VecX A_mul(const VecX& x) const {
    VecX y = VecX::Zero();
    for (int i = 0; i < K; ++i)
      for (int j = i; j < K; ++j) y.template segment<D>(i * D) += a(i, j) * x.template segment<D>(j * D);
    return y;
  }
  VecX B_mul(const VecU& u) const {
    VecX y;
    for (int i = 0; i < kBlocks; ++i) y.template segment<D>(i * D) = b(i) * u;
    return y;
  }
  // A' M for M with any number of columns (row blocks: (A'M)_j = sum_i A(i,j) M_i).
  template <int C>
  Mat<kNx, C> At_mul(const Mat<kNx, C>& m) const {
    Mat<kNx, C> y = Mat<kNx, C>::Zero();
    for (int j = 0; j < K; ++j)
      for (int i = 0; i <= j; ++i) y.template middleRows<D>(j * D) += a(i, j) * m.template middleRows<D>(i * D);
    return y;
  }
  template <int C>
  Mat<kNu, C> Bt_mul(const Mat<kNx, C>& m) const {
    Mat<kNu, C> y;
    if constexpr (Augmented) y = m.template middleRows<D>(K * D);
    else y.setZero();
    for (int i = 0; i < K; ++i) y += b(i) * m.template middleRows<D>(i * D);
    return y;
  }
  // P A (column blocks: (PA)_j = sum_i P_i A(i,j)).
  MatXX mul_A(const MatXX& p) const {
    MatXX y = MatXX::Zero();
    for (int j = 0; j < K; ++j)
      for (int i = 0; i <= j; ++i) y.template middleCols<D>(j * D) += a(i, j) * p.template middleCols<D>(i * D);
    return y;
  }
  MatXU mul_B(const MatXX& p) const {
    MatXU y;
    if constexpr (Augmented) y = p.template middleCols<D>(K * D);
    else y.setZero();
    for (int i = 0; i < K; ++i) y += b(i) * p.template middleCols<D>(i * D);
    return y;
  }
  // Dense A and B, for tests and for the terminal-cost DARE.
  MatXX A_dense() const {
    MatXX m = MatXX::Zero();
    for (int i = 0; i < K; ++i)
      for (int j = i; j < K; ++j) m.template block<D, D>(i * D, j * D) = a(i, j) * Mat<D, D>::Identity();
    return m;
  }
  MatXU B_dense() const {
    MatXU m;
    for (int i = 0; i < kBlocks; ++i) m.template middleRows<D>(i * D) = b(i) * Mat<D, D>::Identity();
    return m;
  }

 private:
  double taylor_[K + 1] = {};
};

using TranslationModel = ChainIntegrator<3, 3>;  // [p, v, a, jerk_prev], input jerk
using YawModel = ChainIntegrator<1, 1>;          // [yaw, yaw_rate_prev], input yaw rate
using PlainTranslationModel = ChainIntegrator<3, 3, false>;  // [p, v, a]: no increment cost
using PlainYawModel = ChainIntegrator<1, 1, false>;          // [yaw]

}  // namespace aware::tasks::mpc
