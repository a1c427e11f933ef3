// MPC task: the paper's hybrid MPC with the human in the loop ("Hybrid MPC Formulation with
// Human-in-the-Loop"). The pilot owns translation, the MPC owns yaw. Every frame it builds the
// QP from the pilot's reference (paper's T_int), the five policy weights, the observability
// quadratic and the corridor, solves it with the Riccati interior-point method and returns a
// plan; when the solver fails it shifts the previous plan, then brakes.
//
// Frames: positions, velocities and pilot velocity commands are in the world frame (gravity
// aligned, the odometry's frame), so a stick command means the same direction whatever the
// heading the MPC chooses. Yaw is about the world z axis.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "core/status.hpp"
#include "models/messages.hpp"
#include "models/vehicle.hpp"
#include "tasks/mpc/chain_integrator.hpp"
#include "tasks/mpc/riccati_ipm.hpp"

namespace aware::tasks {

enum class YawMode : std::uint8_t {
  kObservability,  // yaw is free: the observability term decides (AWARE and static:LAMBDA)
  kFixedRate,      // constant yaw rate (fixed-slow / fixed-fast baselines)
  kManual,         // the pilot's yaw-rate stick (the pilot takes yaw back with a mode switch)
};

using msg::Corridor;
using msg::Halfspace;
using msg::MpcPlan;
using msg::ObsQuadratic;
using msg::PilotCommand;
using msg::PlanSource;
using msg::VehicleState;

// The MPC's initial state from the latest estimate: pose, velocity and heading from the odometry; the
// acceleration and the last inputs from what is being flown (the setpoint stream), kept from
// before while there is no valid setpoint yet.
inline void update_vehicle_state(const msg::Odometry& odom, const msg::Setpoint& flown, VehicleState* s) {
  s->R_world_body = odom.R_world_body;
  s->p_world_m = odom.p_world_m;
  s->v_world_m_s = odom.v_world_m_s;
  const Vec3 x = odom.R_world_body.col(0);
  s->yaw_rad = std::atan2(x.y(), x.x());
  if (flown.valid) {
    s->a_world_m_s2 = flown.a_world_m_s2;
    s->jerk_prev_m_s3 = flown.jerk_world_m_s3;
    s->yaw_rate_prev_rad_s = flown.yaw_rate_rad_s;
  }
}

template <int NG>
struct MpcInput {
  VehicleState state{};
  PilotCommand pilot{};
  models::MpcWeights weights{};
  ObsQuadratic obs{};
  Corridor<NG> corridor{};
  YawMode yaw_mode = YawMode::kObservability;
  double fixed_yaw_rate_rad_s = 0.0;  // for YawMode::kFixedRate
  bool hold = false;                  // safe action: hold position, yaw rate to zero
  // The corridor holds the pilot at space no scan has shown: yaw turns toward the push
  // (look_yaw_body_rad, from the current heading) instead of following the observability term.
  bool look = false;
  double look_yaw_body_rad = 0.0;
  // YawMode::kObservability turns at most this fast (0: the vehicle's limit).
  double obs_yaw_rate_max_rad_s = 0.0;
};

struct MpcStatus {
  Status status = Status::kOk;
  mpc::QpStatus translation = mpc::QpStatus::kConverged;
  mpc::QpStatus yaw = mpc::QpStatus::kConverged;
  PlanSource source = PlanSource::kBraking;
  int iterations = 0;                 // the larger of the two QPs
  double corridor_violation_m = 0.0;  // largest soft slack: the corridor could not be kept by this much
  bool corridor_violated = false;     // ... by more than MpcConfig::report_violation_m (status flag)
  std::uint64_t violated_solves = 0;
  int shifts = 0;                     // consecutive frames served from the previous plan
  std::uint64_t solves = 0, failures = 0, shifted = 0, braking = 0, invalid_inputs = 0;
  std::uint64_t bounds_widened = 0;  // solves whose v/a bounds were widened to admit the current state
};

// Maps the policy's actions in [-1, 1] to weights (paper's "Action Space" equation, or its log-linear
// form when `log_scale`: bounds must then be positive). Actions are clipped; a NaN action takes the
// middle of its range. Returns the number of actions clipped or replaced.
int weights_from_actions(const std::array<double, 5>& actions, const models::MpcWeights& w_min,
                         const models::MpcWeights& w_max, models::MpcWeights* out, bool log_scale = false);

// The inverse: the actions that give `w` (each clamped to [-1, 1]); the trainer starts from it.
std::array<double, 5> actions_from_weights(const models::MpcWeights& w, const models::MpcWeights& w_min,
                                           const models::MpcWeights& w_max, bool log_scale = false);

struct MpcConfig {
  models::VehicleModel vehicle{};
  mpc::QpSettings qp{};
  double soft_linear = 1e5;  // corridor slack penalty: exact while the multipliers stay below it
  double soft_quadratic = 1e2;
  double accept_violation_m = 0.05;  // an iteration-capped solution is used if its residuals are small
  double report_violation_m = 0.05;  // soft slack above this is reported as a corridor violation
  double brake_gain_v = 2.0;         // braking plan: jerk = -kv v - ka a, clamped
  double brake_gain_a = 3.0;
  // Altitude hold (as a flight controller's position mode): while the pilot's vertical command
  // stays within the deadband, the reference keeps the altitude where it entered it, so that a
  // corridor face that pushed the vehicle up or down does not leave it there. The held altitude
  // follows the vehicle if it is kept farther than the leash (no wind-up against a ramp).
  double alt_hold_deadband_m_s = 0.05;  // 0 turns the hold off
  double alt_hold_leash_m = 0.5;
  double look_weight = 5.0;  // MpcInput::look: the pull toward the push, as fixed_cost.yaw_track
  double look_yaw_rate_max_rad_s = 2.0;
};

template <int N, int NG>
class MpcTask {
 public:
  explicit MpcTask(const MpcConfig& cfg = {}) { configure(cfg); }
  void configure(const MpcConfig& cfg);

  // Solves one frame. Always fills `plan` with something flyable: the solution, the previous plan
  // shifted by one step, or a braking plan.
  Status step(const MpcInput<NG>& in, MpcPlan<N>* plan);
  // The executive's reuse fallback (overrun ladder): shift the previous plan one step.
  Status shift(MpcPlan<N>* plan);

  const MpcStatus& status() const { return status_; }
  const MpcConfig& config() const { return cfg_; }
  // The last QPs, for tests and diagnostics.
  using TransQp = mpc::RiccatiIpm<mpc::TranslationModel, N, NG>;
  using YawQp = mpc::RiccatiIpm<mpc::YawModel, N, 0>;
  const TransQp& translation_qp() const { return tqp_; }
  const YawQp& yaw_qp() const { return yqp_; }
  const typename TransQp::Problem& translation_problem() const { return trans_; }
  const typename YawQp::Problem& yaw_problem() const { return yaw_; }

 private:
  bool valid_input(const MpcInput<NG>& in) const;
  void build_translation(const MpcInput<NG>& in);
  void build_yaw(const MpcInput<NG>& in);
  void terminal_cost(const models::MpcWeights& w);
  void brake(const VehicleState& s, MpcPlan<N>* plan) const;

  MpcConfig cfg_{};
  typename TransQp::Problem trans_{};
  typename YawQp::Problem yaw_{};
  TransQp tqp_;
  YawQp yqp_;
  MpcPlan<N> last_{};
  MpcStatus status_{};
  Vec3 hold_p_world_m_ = Vec3::Zero();
  bool holding_ = false;
  double alt_hold_z_m_ = 0.0;
  bool alt_holding_ = false;
  // Terminal cost cache: the per-axis DARE solution for the weights it was computed with.
  models::MpcWeights terminal_for_{-1, -1, -1, -1, -1};
  Mat<4, 4> terminal_axis_ = Mat<4, 4>::Zero();
};

}  // namespace aware::tasks

#include "tasks/mpc/mpc_impl.hpp"
