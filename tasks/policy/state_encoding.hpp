// The policy's state (paper, "State Space"): s_int = [dp, v, a, yaw, yaw rate, c_obs] and
// s_ext = the 40 x 80 low-resolution panorama, normalised to the ranges the network was trained
// on. The normalisation travels in the policy file, so a network always sees what it was trained
// with.
//
// Frames: dp, v and a are rotated into the heading frame (world rotated by -yaw about z), so the
// policy does not depend on where north is; yaw itself enters as (sin, cos).
#pragma once

#include <array>
#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "tasks/policy/mlp.hpp"

namespace aware::tasks::policy {

inline constexpr int kCobsInputs = 8;  // as the observability sweep reports them

struct StateEncoding {
  float pano_range_max_m = 20.0f;   // ranges at or beyond this (and empty pixels) map to 1
  float goal_horizon_s = 3.0f;      // the goal: where the pilot's reference is after this long
  float dp_scale_m = 6.0f;
  float v_scale_m_s = 2.0f;
  float a_scale_m_s2 = 4.0f;
  float yaw_rate_scale_rad_s = 8.0f;
  float c_obs_decades = 4.0f;       // log10 of the current J_obs is divided by this
};

// What the board hands the policy task each frame (plain data, world frame unless named).
struct PolicyObservation {
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Vec3 a_world_m_s2 = Vec3::Zero();
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
  Vec3 pilot_vel_world_m_s = Vec3::Zero();   // the pilot's reference velocity
  std::array<double, kCobsInputs> c_obs{};   // J_obs at the sweep's offsets, [0] at the current yaw
  bool c_obs_valid = false;
  const float* pano_low_range_m = nullptr;   // kPanoInputs ranges, row-major; >= 1e29 is empty
};

// Fills `out`. Non-finite inputs become 0 and are counted in `nonfinite` (the network's own input
// counters see what remains out of range). Returns kDegraded when anything was replaced.
Status encode_state(const StateEncoding& enc, const PolicyObservation& obs, PolicyInput* out, std::uint64_t* nonfinite);

}  // namespace aware::tasks::policy
