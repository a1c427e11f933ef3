// The SIL board: the onboard stack and its executive, in lockstep with the simulator (tools/sim).
// The simulator's IMU and LiDAR go in through the stack's input topics, the output task's
// setpoints come back to the simulated flight controller, and the flight is evaluated against
// ground truth. `aware-sil` and `aware sim` both run this.
#pragma once

#include <string>
#include <vector>

#include "models/sensor.hpp"

namespace aware::board {

// How the executive's clock advances inside a frame (see SilClock in sil.cpp).
enum class SilClockKind { kWall, kSim };

struct SilConfig {
  std::string scene = "tunnel";   // scene name or map:PATH
  std::string method = "static:500";
  std::uint64_t seed = 1;
  double duration_s = 60.0;       // flight after the initial hover
  std::string out_dir;
  models::LidarModel sensor = models::kAvia;
  std::string pilot = "expert";   // expert | wall-push
  std::string fault;              // "" or lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss
  std::string policy_file;        // for method aware
  int lidar_points = 0;           // 0: every return; else about this many per scan (every k-th)
  std::string record_states;      // write the policy's encoded state every major frame (tools/quantize)
  std::string path_file;          // expert path for a map (x y z per line) instead of planning one
  SilClockKind clock = SilClockKind::kWall;  // kSim: compute takes no simulated time (deterministic)
  bool progress = false;          // a progress line on stderr
};

// Parses the CONTRACT.md flags of `aware sim`; false with a one-line *error (exit status 2).
bool parse_sil_args(const std::vector<std::string>& args, SilConfig* cfg, std::string* error, bool* help);
const char* sil_usage();

// Flies it and writes DIR/metrics.json, gt.tum, est.tum, trace.csv, timing.json. Returns the
// process exit status: 0, or 2 with *error for bad input (files, methods), 1 if the run failed.
int run_sil(const SilConfig& cfg, std::string* error);

}  // namespace aware::board
