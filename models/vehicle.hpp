// The vehicle model of the paper's MPC: per axis a triple integrator (jerk input), and a yaw
// integrator (yaw-rate input), sampled at dt. Default limits, weights and the policy's weight
// bounds W_min, W_max (paper: W = W_min + (a + 1)/2 (W_max - W_min); ours on a log scale, below).
#pragma once

namespace aware::models {

struct VehicleLimits {
  double v_max_m_s = 3.0;              // per axis, as in ../shared/bench
  double a_max_m_s2 = 5.0;             // per axis
  double jerk_max_m_s3 = 20.0;         // per axis
  double yaw_rate_max_rad_s = 8.0;     // the fixed-fast baseline turns at 8 rad/s
};

// The five weights the policy sets (paper, "Action Space"): position, velocity and acceleration
// tracking, yaw-rate regularisation and the observability term.
struct MpcWeights {
  double lambda_p = 20.0;
  double lambda_v = 1.0;
  double lambda_a = 0.1;
  double lambda_yaw_rate = 0.5;
  double lambda_obs = 500.0;
};

// Weights that the policy does not set.
struct MpcFixedCost {
  double jerk = 0.05;            // lambda_R on jerk
  double jerk_increment = 0.01;  // lambda_Rcon on the jerk increment
  double yaw_rate_increment = 0.05;  // lambda_Rcon on the yaw-rate increment
  double yaw_track = 5.0;        // yaw tracking in the fixed-rate baselines
};

struct VehicleModel {
  double dt_s = 0.1;  // MPC sampling time; the horizon covers N * dt_s
  VehicleLimits limits{};
  MpcWeights default_weights{};
  MpcFixedCost fixed_cost{};
  // Policy weight bounds: W_min, W_max, mapped log-linearly (log W = log W_min + (a + 1)/2 log(W_max /
  // W_min)): a cost weight acts by ratios, and the static sweep's useful lambda_obs spans 100..2000,
  // which a linear map to 0..2000 squeezes into a twentieth of the action range. Each range is
  // centred (a = 0) on the default weight except lambda_p (10 against 20).
  MpcWeights weights_min{2.0, 0.1, 0.01, 0.05, 10.0};
  MpcWeights weights_max{50.0, 10.0, 1.0, 5.0, 4000.0};
  bool weights_log_scale = true;
};

}  // namespace aware::models
