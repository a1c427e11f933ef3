// Test tasks whose run time is scripted on the simulated clock: a task "takes" exactly the
// duration the test sets, so overruns, slips and the ladder are reproducible to the nanosecond.
#pragma once

#include <array>
#include <cstdint>

#include "core/executive.hpp"
#include "core/fixed_vector.hpp"
#include "hal/sim/sim_clock.hpp"

namespace aware::test {

struct ScriptCtx {
  hal::SimClock* clock = nullptr;
  std::array<DurationNs, 8> cost{};
  std::array<int, 8> runs{};
  std::array<int, 8> fallbacks{};
  std::array<Mode, 8> last_mode{};
  std::array<Trigger, 8> last_trigger{};
  FixedVector<int, 8192> trace;  // task ids in execution order; fallbacks as 100 + id
};

template <int Id>
Status scripted(ScriptCtx& c, const FrameInfo& f) {
  c.clock->advance(c.cost[Id]);
  ++c.runs[Id];
  c.last_mode[Id] = f.mode;
  c.last_trigger[Id] = f.trigger;
  (void)c.trace.push_back(Id);
  return Status::kOk;
}

template <int Id>
Status scripted_fallback(ScriptCtx& c, const FrameInfo&) {
  ++c.fallbacks[Id];
  (void)c.trace.push_back(100 + Id);
  return Status::kOk;
}

// Advances the clock by one minor period at a time, announcing a scan every `scan_every` ticks
// (0: never), and polls the executive after each step.
template <class Exec>
void drive(Exec& exec, hal::SimClock& clock, ScriptCtx& ctx, int ticks, int scan_every) {
  for (int i = 0; i < ticks; ++i) {
    clock.advance(exec.config().minor_period);
    if (scan_every > 0 && (i + 1) % scan_every == 0) exec.notify_scan();
    exec.poll(ctx);
  }
}

}  // namespace aware::test
