// Lockstep simulated clock: time moves only when the owner (simulator, test) advances it, so
// every run is deterministic. sleep_until() jumps straight to the target.
#pragma once

#include "core/clock.hpp"

namespace aware::hal {

class SimClock final : public Clock {
 public:
  explicit SimClock(TimeNs start = TimeNs{0}) : now_(start) {}

  TimeNs now() const override { return now_; }
  Status sleep_until(TimeNs t) override {
    if (t > now_) now_ = t;
    return Status::kOk;
  }

  void advance(DurationNs d) {
    if (d.ns > 0) now_ = now_ + d;
  }
  // Sets the time, backwards included: tests use it to inject a clock jump.
  void set(TimeNs t) { now_ = t; }

 private:
  TimeNs now_;
};

}  // namespace aware::hal
