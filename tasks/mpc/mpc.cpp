#include "tasks/mpc/mpc.hpp"

namespace aware::tasks {

int weights_from_actions(const std::array<double, 5>& actions, const models::MpcWeights& w_min,
                         const models::MpcWeights& w_max, models::MpcWeights* out) {
  const double lo[5] = {w_min.lambda_p, w_min.lambda_v, w_min.lambda_a, w_min.lambda_yaw_rate, w_min.lambda_obs};
  const double hi[5] = {w_max.lambda_p, w_max.lambda_v, w_max.lambda_a, w_max.lambda_yaw_rate, w_max.lambda_obs};
  double w[5];
  int corrected = 0;
  for (int i = 0; i < 5; ++i) {
    double a = actions[static_cast<std::size_t>(i)];
    if (std::isnan(a)) {
      a = 0.0;
      ++corrected;
    } else if (a < -1.0 || a > 1.0) {
      a = std::clamp(a, -1.0, 1.0);
      ++corrected;
    }
    // Paper, "Action Space": W = W_min + (a + 1)/2 (W_max - W_min), element-wise.
    w[i] = lo[i] + 0.5 * (a + 1.0) * (hi[i] - lo[i]);
  }
  *out = models::MpcWeights{w[0], w[1], w[2], w[3], w[4]};
  return corrected;
}

}  // namespace aware::tasks
