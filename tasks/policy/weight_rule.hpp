// A rule-based meta-controller (`--method rule`): lambda_obs scheduled from what the stack measures,
// the baseline the learned policy has to beat (issue 25). The other four weights stay static.
//  - The LIO's degeneracy: the smallest eigenvalue of the scan's position information (about "this
//    many planes facing the weakest direction"). Where it is low the odometry needs a better view,
//    so lambda_obs rises from its healthy value to its degenerate one, log-linearly between the two
//    information levels.
//  - The sweep's gain J(current) / J(best): where another heading is clearly better (at least
//    gain_ratio), lambda_obs is multiplied by gain_boost, so the vehicle turns there.
//  - Coverage: where most of the field of view at the current heading has not been looked at within
//    the panorama's memory (after take-off, a reset or a fast turn), the score is mostly prior, so
//    lambda_obs falls back to the healthy value.
// The scheduled value is low-pass filtered (time_constant_s): yaw needs a horizon to pay off, a
// weight that flips every frame does not give it one.
#pragma once

#include <algorithm>
#include <cmath>

#include "models/vehicle.hpp"

namespace aware::tasks {

struct WeightRuleConfig {
  double lambda_obs_healthy = 100.0;      // the best single static weight of the quick suite
  double lambda_obs_degenerate = 2000.0;  // the top of the static sweep
  // LioStatus::position_info_eigenvalues' smallest, in planes: the LIO drops a direction below 40
  // (LioConfig::degenerate_info_min); the road tunnel's lights give about 90 (10th percentile),
  // subway 245.
  double info_degenerate = 40.0;
  double info_healthy = 200.0;
  double gain_ratio = 2.0;
  double gain_boost = 2.0;
  double unknown_max = 0.5;  // share of unknown pixels at the current heading beyond which the score is mostly prior
  double time_constant_s = 1.0;
};

// What the rule reads each major frame.
struct WeightRuleInput {
  bool information_known = false;  // the odometry reported its position information this frame
  double position_info_min = 0.0;
  bool sweep_valid = false;
  double j_current = 0.0, j_best = 0.0;
  double unknown_current = 0.0;
};

class WeightRule {
 public:
  // The scheduled lambda_obs before filtering (exposed for tests and the trace).
  static double schedule(const WeightRuleConfig& c, const WeightRuleInput& in) {
    double lambda = c.lambda_obs_healthy;
    if (in.information_known && c.info_healthy > c.info_degenerate && c.info_degenerate > 0.0) {
      const double info = std::max(in.position_info_min, 1e-9);
      const double s = std::clamp((std::log(info) - std::log(c.info_degenerate)) /
                                      (std::log(c.info_healthy) - std::log(c.info_degenerate)),
                                  0.0, 1.0);
      lambda = std::exp(std::log(c.lambda_obs_degenerate) + s * (std::log(c.lambda_obs_healthy) -
                                                                  std::log(c.lambda_obs_degenerate)));
    }
    if (in.sweep_valid && in.unknown_current > c.unknown_max) return c.lambda_obs_healthy;
    if (in.sweep_valid && in.j_best > 0.0 && in.j_current >= c.gain_ratio * in.j_best)
      lambda = std::min(lambda * c.gain_boost, c.lambda_obs_degenerate);
    return lambda;
  }

  // One major frame of dt_s: the static weights with the filtered lambda_obs.
  models::MpcWeights step(const WeightRuleConfig& c, const WeightRuleInput& in, const models::MpcWeights& base,
                          double dt_s) {
    const double target = schedule(c, in);
    if (!started_) {
      lambda_ = target;
      started_ = true;
    } else {
      const double a = c.time_constant_s > 0.0 ? 1.0 - std::exp(-dt_s / c.time_constant_s) : 1.0;
      lambda_ += a * (target - lambda_);
    }
    models::MpcWeights w = base;
    w.lambda_obs = lambda_;
    return w;
  }
  void reset() { started_ = false; }
  double lambda_obs() const { return lambda_; }

 private:
  double lambda_ = 0.0;
  bool started_ = false;
};

}  // namespace aware::tasks
