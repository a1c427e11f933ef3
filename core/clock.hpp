// The clock is injected: boards pass a monotonic clock, SIL and tests a lockstep simulated one,
// so every timing decision of the executive is reproducible in a unit test.
#pragma once

#include "core/status.hpp"
#include "core/time.hpp"

namespace aware {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
  // Blocks (or, on a simulated clock, jumps) until `t`. Returns kOk once now() >= t.
  virtual Status sleep_until(TimeNs t) = 0;
};

}  // namespace aware
