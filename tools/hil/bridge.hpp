// `aware hil-bridge`: the simulated rig on the other end of the CAN bus from aware-hil. It flies
// the simulator in real time: IMU (200 Hz), pilot sticks (50 Hz) and LiDAR scans (decimated to
// the bus's budget, 5 ms sectors as multi-frame transfers) go out; setpoints come back and drive
// the simulated flight controller; the executive's estimates are evaluated against ground truth
// as in aware sim (DIR/metrics.json, gt.tum, est.tum). Faults can be injected on the bus.
#pragma once

#include <cstdint>
#include <string>

#include "models/mount.hpp"
#include "models/sensor.hpp"
#include "tools/sim/realism.hpp"

namespace aware::tools::hil {

struct BridgeConfig {
  std::string can = "udp";
  std::string scene = "tunnel";
  std::uint64_t seed = 1;
  double duration_s = 20.0;       // after the 1.5 s hover
  std::string out_dir;
  std::string pilot = "expert";   // expert | wall-push
  models::LidarModel sensor = models::kAvia;
  models::SensorMount mount{};    // how the rig mounts the sensors (aware-hil must be told the same)
  sim::Realism realism{};         // what the rig does that aware-hil is not told (tools/sim/realism)
  int lidar_points = 3500;        // per scan on the bus (aware can load: about 50 % of 5 Mbit/s)
  double fc_timeout_s = 5.0;      // no executive heartbeat for this long at the start: give up
  // Bus faults (fractions of frames, or a mid-flight outage): drop, duplicate, corrupt, pilot-loss.
  double drop = 0.0, duplicate = 0.0, corrupt = 0.0;
  bool pilot_loss = false;        // no pilot frames for 2 s at mid-flight
  bool progress = false;
  std::string record_file;        // --record FILE.mcap: what the rig sent and the truth (aware replay --method M)
};

// 0 ok, 2 bad configuration (*error), 1 the run failed (no executive, or no estimate).
int run_bridge(const BridgeConfig& cfg, std::string* error);

}  // namespace aware::tools::hil
