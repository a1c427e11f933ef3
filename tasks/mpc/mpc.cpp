#include "tasks/mpc/mpc.hpp"

namespace aware::tasks {

namespace {
std::array<double, 5> as_array(const models::MpcWeights& w) {
  return {w.lambda_p, w.lambda_v, w.lambda_a, w.lambda_yaw_rate, w.lambda_obs};
}
}  // namespace

std::array<double, 5> actions_from_weights(const models::MpcWeights& w, const models::MpcWeights& w_min,
                                           const models::MpcWeights& w_max, bool log_scale) {
  const auto v = as_array(w), lo = as_array(w_min), hi = as_array(w_max);
  std::array<double, 5> a{};
  for (std::size_t i = 0; i < 5; ++i) {
    const double f = log_scale ? std::log(std::max(v[i], lo[i]) / lo[i]) / std::log(hi[i] / lo[i])
                               : (v[i] - lo[i]) / (hi[i] - lo[i]);
    a[i] = std::clamp(2.0 * f - 1.0, -1.0, 1.0);
  }
  return a;
}

int weights_from_actions(const std::array<double, 5>& actions, const models::MpcWeights& w_min,
                         const models::MpcWeights& w_max, models::MpcWeights* out, bool log_scale) {
  const auto lo = as_array(w_min), hi = as_array(w_max);
  double w[5];
  int corrected = 0;
  for (std::size_t i = 0; i < 5; ++i) {
    double a = actions[i];
    if (std::isnan(a)) {
      a = 0.0;
      ++corrected;
    } else if (a < -1.0 || a > 1.0) {
      a = std::clamp(a, -1.0, 1.0);
      ++corrected;
    }
    // Paper, "Action Space": W = W_min + (a + 1)/2 (W_max - W_min), element-wise; or in log W.
    w[i] = log_scale ? lo[i] * std::pow(hi[i] / lo[i], 0.5 * (a + 1.0)) : lo[i] + 0.5 * (a + 1.0) * (hi[i] - lo[i]);
  }
  *out = models::MpcWeights{w[0], w[1], w[2], w[3], w[4]};
  return corrected;
}

}  // namespace aware::tasks
