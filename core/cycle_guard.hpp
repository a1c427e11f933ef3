// Marks the extent of one executive cycle. With AWARE_NOMALLOC_CHECKS (test builds) Eigen's
// run-time malloc check is switched off inside the cycle, and a counting allocator linked into
// the test can ask active() to attribute every allocation to a cycle.
#pragma once

#include <cstdint>

namespace aware {

class CycleGuard {
 public:
  CycleGuard();
  ~CycleGuard();
  CycleGuard(const CycleGuard&) = delete;
  CycleGuard& operator=(const CycleGuard&) = delete;

  // True on this thread while any guard is alive.
  static bool active();
};

}  // namespace aware
