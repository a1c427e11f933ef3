// Output: streams the MPC plan to the flight controller as setpoints (position, velocity,
// acceleration, yaw, yaw rate) at the minor-frame rate, evaluated on the plan's own model between
// its knots (constant jerk and yaw rate per step), so the controller sees a smooth reference.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/math.hpp"
#include "core/status.hpp"
#include "core/time.hpp"
#include "models/messages.hpp"

namespace aware::tasks {

using msg::MpcPlan;
using msg::Setpoint;

struct OutputStats {
  std::uint64_t published = 0, held = 0, rejected = 0;
};

// The plan starts at plan_stamp (the state it was solved from); a setpoint at `now` is the plan
// evaluated `now - plan_stamp` into it, held at its end beyond the horizon. A plan that is invalid
// or not finite leaves the previous setpoint in place and is counted.
template <int N>
Status sample_plan(const MpcPlan<N>& plan, TimeNs plan_stamp, TimeNs now, Setpoint* out, OutputStats* stats) {
  if (!plan.valid) {
    ++stats->held;
    return Status::kStale;
  }
  const double t = std::max(0.0, (now - plan_stamp).to_s());
  const int k = std::min(N - 1, static_cast<int>(t / plan.dt_s));
  const double tau = std::min(t - k * plan.dt_s, plan.dt_s);
  const auto ku = static_cast<std::size_t>(k);
  const Vec3& j = plan.jerk[ku];
  Setpoint s;
  s.stamp = now;
  s.p_world_m = plan.p[ku] + plan.v[ku] * tau + plan.a[ku] * (tau * tau / 2) + j * (tau * tau * tau / 6);
  s.v_world_m_s = plan.v[ku] + plan.a[ku] * tau + j * (tau * tau / 2);
  s.a_world_m_s2 = plan.a[ku] + j * tau;
  s.jerk_world_m_s3 = j;
  s.yaw_rate_rad_s = plan.yaw_rate[ku];
  s.yaw_rad = wrap_angle_rad(plan.yaw[ku] + plan.yaw_rate[ku] * tau);
  s.valid = true;
  if (!s.p_world_m.allFinite() || !s.v_world_m_s.allFinite() || !s.a_world_m_s2.allFinite() || !std::isfinite(s.yaw_rad) ||
      !std::isfinite(s.yaw_rate_rad_s)) {
    ++stats->rejected;  // never a NaN in a setpoint: keep the last good one
    return Status::kNotFinite;
  }
  *out = s;
  ++stats->published;
  return Status::kOk;
}

}  // namespace aware::tasks
