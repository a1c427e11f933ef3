// The rule-based meta-controller (--method rule): lambda_obs from the LIO's degeneracy, the sweep's
// gain and coverage, filtered over time; the other weights untouched.
#include <catch2/catch.hpp>

#include <cmath>

#include "tasks/policy/policy.hpp"

using aware::tasks::WeightRule;
using aware::tasks::WeightRuleConfig;
using aware::tasks::WeightRuleInput;

namespace {
WeightRuleInput lio(double info) {
  WeightRuleInput in;
  in.information_known = true;
  in.position_info_min = info;
  return in;
}
}  // namespace

TEST_CASE("rule: lambda_obs falls log-linearly from degenerate to healthy LIO information", "[policy]") {
  const WeightRuleConfig c;
  CHECK(WeightRule::schedule(c, lio(5.0)) == Approx(c.lambda_obs_degenerate));
  CHECK(WeightRule::schedule(c, lio(c.info_degenerate)) == Approx(c.lambda_obs_degenerate));
  CHECK(WeightRule::schedule(c, lio(c.info_healthy)) == Approx(c.lambda_obs_healthy));
  CHECK(WeightRule::schedule(c, lio(1000.0)) == Approx(c.lambda_obs_healthy));
  // Halfway in log(information): the geometric mean of the two weights.
  const double mid = std::sqrt(c.info_degenerate * c.info_healthy);
  CHECK(WeightRule::schedule(c, lio(mid)) == Approx(std::sqrt(c.lambda_obs_degenerate * c.lambda_obs_healthy)));
  double last = 1e300;
  for (double info = 10.0; info < 400.0; info *= 1.2) {
    const double l = WeightRule::schedule(c, lio(info));
    CHECK(l <= last);
    last = l;
  }
  WeightRuleInput unknown;  // an estimator that reports no information: the healthy weight
  CHECK(WeightRule::schedule(c, unknown) == Approx(c.lambda_obs_healthy));
}

TEST_CASE("rule: a clearly better heading boosts lambda_obs, a view that is mostly prior does not", "[policy]") {
  const WeightRuleConfig c;
  WeightRuleInput in = lio(c.info_healthy);
  in.sweep_valid = true;
  in.j_best = 1.0;
  in.j_current = 1.5;  // better, not clearly
  CHECK(WeightRule::schedule(c, in) == Approx(c.lambda_obs_healthy));
  in.j_current = 2.5;
  CHECK(WeightRule::schedule(c, in) == Approx(c.lambda_obs_healthy * c.gain_boost));
  in.position_info_min = 1.0;  // degenerate already: capped at the top
  CHECK(WeightRule::schedule(c, in) == Approx(c.lambda_obs_degenerate));
  in.unknown_current = 0.8;  // most of the view at this heading never looked at: the score is prior
  CHECK(WeightRule::schedule(c, in) == Approx(c.lambda_obs_healthy));
}

TEST_CASE("rule: the weight follows the schedule with its time constant and the others stay static", "[policy]") {
  const WeightRuleConfig c;
  aware::models::MpcWeights base;
  base.lambda_p = 7.0;
  base.lambda_yaw_rate = 0.3;
  WeightRule r;
  aware::models::MpcWeights w = r.step(c, lio(1000.0), base, 0.1);
  CHECK(w.lambda_obs == Approx(c.lambda_obs_healthy));  // the first frame starts on the schedule
  CHECK(w.lambda_p == 7.0);
  CHECK(w.lambda_yaw_rate == 0.3);
  for (int k = 0; k < 10; ++k) w = r.step(c, lio(1.0), base, 0.1);  // 1 s = one time constant
  const double expect =
      c.lambda_obs_healthy + (1.0 - std::exp(-1.0)) * (c.lambda_obs_degenerate - c.lambda_obs_healthy);
  CHECK(w.lambda_obs == Approx(expect).epsilon(1e-9));
  for (int k = 0; k < 200; ++k) w = r.step(c, lio(1.0), base, 0.1);
  CHECK(w.lambda_obs == Approx(c.lambda_obs_degenerate).epsilon(1e-6));
}
