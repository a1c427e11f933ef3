#include "tasks/policy/state_encoding.hpp"

#include <algorithm>
#include <cmath>

namespace aware::tasks::policy {
namespace {
float finite_or_zero(double v, std::uint64_t* bad) {
  if (std::isfinite(v)) return static_cast<float>(v);
  ++*bad;
  return 0.0f;
}
}  // namespace

Status encode_state(const StateEncoding& enc, const PolicyObservation& obs, PolicyInput* out, std::uint64_t* nonfinite) {
  std::uint64_t bad = 0;
  // s_ext: range / max range, empty pixels far (1).
  const float inv_max = 1.0f / enc.pano_range_max_m;
  for (int i = 0; i < kPanoInputs; ++i) {
    const float r = obs.pano_low_range_m != nullptr ? obs.pano_low_range_m[i] : 1e30f;
    float v = 1.0f;
    if (!std::isfinite(r)) {
      if (!(r > 0.0f)) ++bad;  // NaN or -Inf; +Inf is just "no return"
    } else if (r < 1e29f) {
      v = std::fmin(std::fmax(r * inv_max, 0.0f), 1.0f);
    }
    out->pano[static_cast<std::size_t>(i)] = v;
  }
  // s_int in the heading frame.
  const double yaw = std::isfinite(obs.yaw_rad) ? obs.yaw_rad : 0.0;
  if (!std::isfinite(obs.yaw_rad)) ++bad;
  const double c = std::cos(yaw), s = std::sin(yaw);
  const auto heading = [&](const Vec3& w) { return Vec3(c * w.x() + s * w.y(), -s * w.x() + c * w.y(), w.z()); };
  // Paper: dp is the position relative to the goal; the goal is the pilot's reference end point.
  const Vec3 dp = heading(-obs.pilot_vel_world_m_s * enc.goal_horizon_s);
  const Vec3 v = heading(obs.v_world_m_s), a = heading(obs.a_world_m_s2);
  int k = 0;
  for (int i = 0; i < 3; ++i) out->state[static_cast<std::size_t>(k++)] = finite_or_zero(dp[i] / enc.dp_scale_m, &bad);
  for (int i = 0; i < 3; ++i) out->state[static_cast<std::size_t>(k++)] = finite_or_zero(v[i] / enc.v_scale_m_s, &bad);
  for (int i = 0; i < 3; ++i) out->state[static_cast<std::size_t>(k++)] = finite_or_zero(a[i] / enc.a_scale_m_s2, &bad);
  out->state[static_cast<std::size_t>(k++)] = static_cast<float>(s);
  out->state[static_cast<std::size_t>(k++)] = static_cast<float>(c);
  out->state[static_cast<std::size_t>(k++)] = finite_or_zero(obs.yaw_rate_rad_s / enc.yaw_rate_scale_rad_s, &bad);
  // c_obs: the current level in decades, then each offset relative to it (log10 ratio), so the
  // network sees which way the cost falls whatever the scene's absolute information.
  const double c0 = obs.c_obs[0];
  const bool ok = obs.c_obs_valid && std::isfinite(c0) && c0 > 0.0;
  out->state[static_cast<std::size_t>(k++)] = ok ? static_cast<float>(std::log10(c0) / enc.c_obs_decades) : 0.0f;
  for (int j = 1; j < kCobsInputs; ++j) {
    const double cj = obs.c_obs[static_cast<std::size_t>(j)];
    const bool okj = ok && std::isfinite(cj) && cj > 0.0;
    if (obs.c_obs_valid && !okj) ++bad;
    out->state[static_cast<std::size_t>(k++)] = okj ? static_cast<float>(std::log10(cj / c0)) : 0.0f;
  }
  // Coverage: the unknown share of each offset's view (0 without a sweep: nothing to say).
  for (int j = 0; j < kCobsInputs; ++j) {
    const double u = obs.c_obs_valid ? obs.unknown_cobs[static_cast<std::size_t>(j)] : 0.0;
    out->state[static_cast<std::size_t>(k++)] = static_cast<float>(std::clamp(finite_or_zero(u, &bad), 0.0f, 1.0f));
  }
  // The LIO's weakest position information, in decades, with a flag for "reported".
  const bool info = obs.information_known && std::isfinite(obs.position_info_min);
  if (obs.information_known && !info) ++bad;
  out->state[static_cast<std::size_t>(k++)] = info ? 1.0f : 0.0f;
  out->state[static_cast<std::size_t>(k++)] =
      info ? static_cast<float>(std::log10(std::max(obs.position_info_min, 1.0)) / enc.info_decades) : 0.0f;
  // The sweep's best heading (sin, cos of its offset) and its gain log10(J(current) / J(best)).
  const bool best = ok && std::isfinite(obs.best_yaw_body_rad) && std::isfinite(obs.j_best) && obs.j_best > 0.0;
  if (ok && !best) ++bad;
  out->state[static_cast<std::size_t>(k++)] = best ? static_cast<float>(std::sin(obs.best_yaw_body_rad)) : 0.0f;
  out->state[static_cast<std::size_t>(k++)] = best ? static_cast<float>(std::cos(obs.best_yaw_body_rad)) : 1.0f;
  out->state[static_cast<std::size_t>(k++)] =
      best ? static_cast<float>(std::max(0.0, std::log10(c0 / obs.j_best)) / enc.c_obs_decades) : 0.0f;
  static_assert(kStateBest + 3 == kStateInputs, "state layout");
  if (nonfinite != nullptr) *nonfinite += bad;
  return bad > 0 ? Status::kDegraded : Status::kOk;
}

}  // namespace aware::tasks::policy
