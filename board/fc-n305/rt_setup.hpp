// Real-time process setup for the flight computer: memory locked and prefaulted, the cycle
// thread pinned to a core and on SCHED_FIFO. Each step that the system does not permit is
// reported as a warning and the executive runs on without it.
#pragma once

#include <cstddef>

namespace aware::board::fc {

struct RtConfig {
  int cpu = -1;              // pin to this core; -1: no pinning
  int priority = 80;         // SCHED_FIFO priority; 0: keep the normal scheduler
  bool lock_memory = true;   // mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t stack_prefault_bytes = 512 * 1024;
};

struct RtResult {
  bool memory_locked = false, pinned = false, realtime = false;
  int warnings = 0;
};

// Prints one "aware-fc: warning: ..." line per step that failed.
RtResult setup_realtime(const RtConfig& cfg);

// cyclictest-style wake-up latency of an absolute-time periodic loop (period_us), for seconds.
struct JitterReport {
  long samples = 0;
  double min_us = 0, mean_us = 0, p99_us = 0, max_us = 0;
};
JitterReport measure_jitter(double seconds, int period_us);

}  // namespace aware::board::fc
