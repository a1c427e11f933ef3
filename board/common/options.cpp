#include "board/common/options.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace aware::board {

bool configure_method(const char* m, StackConfig* sc, char* why, std::size_t why_len) {
  if (std::strcmp(m, "fixed-slow") == 0 || std::strcmp(m, "fixed-fast") == 0) {
    sc->yaw_mode = tasks::YawMode::kFixedRate;
    sc->fixed_yaw_rate_rad_s = std::strcmp(m, "fixed-slow") == 0 ? 1.0 : 8.0;
    return true;
  }
  if (std::strncmp(m, "static:", 7) == 0) {
    char* end = nullptr;
    const double lambda = std::strtod(m + 7, &end);
    if (m[7] == '\0' || *end != '\0' || !(lambda >= 0.0 && lambda <= 1e5)) {
      std::snprintf(why, why_len, "static:LAMBDA needs a lambda_obs in [0, 100000], got '%s'", m + 7);
      return false;
    }
    sc->yaw_mode = tasks::YawMode::kObservability;
    sc->static_weights.lambda_obs = lambda;
    return true;
  }
  if (method_uses_policy(m)) {
    sc->yaw_mode = tasks::YawMode::kObservability;  // the policy sets the weights, lambda_obs included
    return true;
  }
  std::snprintf(why, why_len, "unknown method '%s' (%s)", m, kMethodNames);
  return false;
}

bool method_uses_policy(const char* m) { return std::strcmp(m, "aware") == 0; }

}  // namespace aware::board
