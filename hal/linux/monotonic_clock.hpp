// CLOCK_MONOTONIC with absolute-time sleeps (clock_nanosleep TIMER_ABSTIME), so a periodic loop
// does not accumulate drift from the time spent between wake-up and the next sleep.
#pragma once

#include "core/clock.hpp"

namespace aware::hal {

class MonotonicClock final : public Clock {
 public:
  TimeNs now() const override;
  // Retries on EINTR; returns kIoError if the kernel rejects the request.
  Status sleep_until(TimeNs t) override;
};

}  // namespace aware::hal
