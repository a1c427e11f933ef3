// Health task: turns the executive's status and the age of every input stream into one safe
// action for the vehicle, published on the status topic. Tasks downstream (output) obey it.
#pragma once

#include <cstdint>

#include "core/overrun_ladder.hpp"
#include "core/status.hpp"
#include "core/time.hpp"

namespace aware::tasks {

enum class SafeAction : std::uint8_t {
  kNone = 0,      // fly normally
  kHoldPosition,  // hold position, yaw rate zero (pilot link lost, LiDAR lost, executive in safe mode)
  kLand,          // descend slowly: no inertial data or no position estimate for too long
};

constexpr const char* to_string(SafeAction a) {
  switch (a) {
    case SafeAction::kNone: return "none";
    case SafeAction::kHoldPosition: return "hold-position";
    case SafeAction::kLand: return "land";
  }
  return "unknown";
}

// Input streams whose staleness the health task watches.
enum HealthFlag : std::uint32_t {
  kImuStale = 1u << 0,
  kScanStale = 1u << 1,
  kPilotStale = 1u << 2,
  kExecSafeMode = 1u << 3,
  kExecDegraded = 1u << 4,
  kScanLostLong = 1u << 5,
};

struct HealthConfig {
  DurationNs imu_timeout = DurationNs::from_ms(50);     // 10 missed samples at 200 Hz
  DurationNs scan_timeout = DurationNs::from_ms(350);   // 3 missed scans
  DurationNs pilot_timeout = DurationNs::from_ms(500);  // RC link loss
  DurationNs scan_land_after = DurationNs::from_s(5.0);  // LiDAR gone this long: odometry drifts, land
};

// Last arrival time of each stream; a stream never seen counts as stale from start.
struct InputStamps {
  TimeNs imu;
  TimeNs scan;
  TimeNs pilot;
  bool imu_seen = false;
  bool scan_seen = false;
  bool pilot_seen = false;
};

struct HealthTopic {
  SafeAction action = SafeAction::kNone;
  std::uint32_t flags = 0;
  Mode exec_mode = Mode::kNominal;
  std::uint64_t action_changes = 0;  // transitions of `action`, for the log
};

// Pure decision; `start` is when the executive started (grace for streams not yet seen).
Status health_step(const HealthConfig& cfg, const InputStamps& in, Mode exec_mode, TimeNs start, TimeNs now,
                   HealthTopic* out);

}  // namespace aware::tasks
