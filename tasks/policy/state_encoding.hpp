// The policy's state (paper, "State Space"): s_int = [dp, v, a, yaw, yaw rate, c_obs] and
// s_ext = the 40 x 80 low-resolution panorama, normalised to the ranges the network was trained
// on. Beyond the paper, s_int carries what the rule baseline reads (so the policy can at least do
// what the rule does): the coverage of each c_obs window (issue 23: a heading's score is partly a
// prior where its pixels are unknown), the LIO's weakest position information, and where the
// sweep's best heading is and how much it gains. The normalisation and the action map travel in
// the policy file, so a network always sees and acts as it was trained.
//
// Frames: dp, v and a are rotated into the heading frame (world rotated by -yaw about z), so the
// policy does not depend on where north is; yaw itself enters as (sin, cos).
#pragma once

#include <array>
#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "models/vehicle.hpp"
#include "tasks/policy/mlp.hpp"

namespace aware::tasks::policy {

inline constexpr int kCobsInputs = 8;  // as the observability sweep reports them

// Where each part of s_int starts (encode_state writes them in this order).
inline constexpr int kStateCobs = 3 + 3 + 3 + 2 + 1;            // after dp, v, a, sin/cos yaw, yaw rate
inline constexpr int kStateCoverage = kStateCobs + kCobsInputs;  // unknown share per c_obs offset
inline constexpr int kStateInfo = kStateCoverage + kCobsInputs;  // LIO information: flag, decades
inline constexpr int kStateBest = kStateInfo + 2;                // best heading: sin, cos, gain
static_assert(kStateBest + 3 == kStateInputs, "state layout");

// The network's outputs as MPC weights (tasks/mpc weights_from_actions), and how long one decision
// holds: yaw pays off over seconds, so an action lasts hold_frames major frames (the trainer's
// transitions are these decisions and their rewards the sum over the hold).
struct ActionMap {
  models::MpcWeights w_min = models::VehicleModel{}.weights_min;
  models::MpcWeights w_max = models::VehicleModel{}.weights_max;
  bool log_scale = models::VehicleModel{}.weights_log_scale;
  int hold_frames = 5;
};
inline constexpr int kHoldFramesMax = 100;

// State normalisation (and the action map, which the file carries beside it).
struct StateEncoding {
  float pano_range_max_m = 20.0f;   // ranges at or beyond this (and empty pixels) map to 1
  float goal_horizon_s = 3.0f;      // the goal: where the pilot's reference is after this long
  float dp_scale_m = 6.0f;
  float v_scale_m_s = 2.0f;
  float a_scale_m_s2 = 4.0f;
  float yaw_rate_scale_rad_s = 8.0f;
  float c_obs_decades = 4.0f;       // log10 of the current J_obs is divided by this
  float info_decades = 4.0f;        // log10 of the LIO's weakest position information (planes)
  ActionMap action{};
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
  std::array<double, kCobsInputs> unknown_cobs{};  // share of unknown pixels in each offset's view
  double best_yaw_body_rad = 0.0;            // the sweep's best heading, relative to the current one
  double j_best = 0.0;                       // J_obs there
  bool information_known = false;            // the LIO reported its position information
  double position_info_min = 0.0;            // its smallest eigenvalue (planes)
  const float* pano_low_range_m = nullptr;   // kPanoInputs ranges, row-major; >= 1e29 is empty
};

// Fills `out`. Non-finite inputs become 0 and are counted in `nonfinite` (the network's own input
// counters see what remains out of range). Returns kDegraded when anything was replaced.
Status encode_state(const StateEncoding& enc, const PolicyObservation& obs, PolicyInput* out, std::uint64_t* nonfinite);

}  // namespace aware::tasks::policy
