// Board configuration: every capacity and every executive constant, at compile time. Tasks take
// their capacities as template parameters so they never include board/ (dependency rule).
#pragma once

#include <cstddef>

#include "core/executive.hpp"

namespace aware::board {

struct Capacity {
  static constexpr std::size_t kImuRing = 64;  // 200 Hz IMU: 320 ms of samples between major frames
};

// The executive: a major frame per 100 ms LiDAR scan, 5 ms minor frames, a timer frame when no
// scan came for 120 ms, safe mode after K = 3 consecutive misses, recovery after M = 10 clean frames.
inline constexpr ExecConfig kExecConfig{
    .major_period = DurationNs::from_ms(100),
    .major_deadline = DurationNs::from_ms(100),
    .minor_period = DurationNs::from_ms(5),
    .scan_timeout = DurationNs::from_ms(120),
    .ladder = {.skip_after_misses = 1, .reuse_after_misses = 2, .safe_after_misses = 3, .recover_after_clean = 10},
};

}  // namespace aware::board
