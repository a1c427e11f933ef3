#include "tools/train/ppo.hpp"

#include <algorithm>
#include <cmath>

namespace aware::tools::train {

void gae(const float* reward, const float* value, const std::uint8_t* done, int steps, float last_value, double gamma,
         double lambda, float* advantage, float* ret) {
  double a = 0.0;
  for (int t = steps - 1; t >= 0; --t) {
    const double next_value = t == steps - 1 ? last_value : value[t + 1];
    const double nonterminal = done[t] ? 0.0 : 1.0;
    const double delta = reward[t] + gamma * next_value * nonterminal - value[t];
    a = delta + gamma * lambda * nonterminal * a;
    advantage[t] = static_cast<float>(a);
    ret[t] = static_cast<float>(a + value[t]);
  }
}

void RunningMeanStd::update(double x) {
  count_ += 1.0;
  const double d = x - mean_;
  mean_ += d / count_;
  m2_ += d * (x - mean_);
}

double RewardScaler::scale(int env, double r, bool done) {
  double& g = ret_[static_cast<std::size_t>(env)];
  g = g * gamma_ + r;
  rms_.update(g);
  if (done) g = 0.0;
  return std::clamp(r / std::sqrt(rms_.var() + 1e-8), -clip_, clip_);
}

}  // namespace aware::tools::train
