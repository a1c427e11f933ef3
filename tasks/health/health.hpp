// Health task: turns the executive's status and the age of every input stream into one safe
// action for the vehicle, published on the status topic. Tasks downstream (output) obey it.
#pragma once

#include <cstdint>

#include "core/overrun_ladder.hpp"
#include "core/status.hpp"
#include "core/time.hpp"
#include "models/messages.hpp"

namespace aware::tasks {

using msg::HealthFlag;
using enum msg::HealthFlag;
using msg::SafeAction;

struct HealthConfig {
  DurationNs imu_timeout = DurationNs::from_ms(50);     // 10 missed samples at 200 Hz
  DurationNs scan_timeout = DurationNs::from_ms(350);   // 3 missed scans
  DurationNs pilot_timeout = DurationNs::from_ms(500);  // RC link loss
  DurationNs scan_land_after = DurationNs::from_s(5.0);  // LiDAR gone this long: odometry drifts, land
};

using msg::HealthTopic;
using msg::InputStamps;

// Pure decision; `start` is when the executive started (grace for streams not yet seen).
Status health_step(const HealthConfig& cfg, const InputStamps& in, Mode exec_mode, TimeNs start, TimeNs now,
                   HealthTopic* out);

}  // namespace aware::tasks
