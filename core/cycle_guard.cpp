#include "core/cycle_guard.hpp"

#ifdef EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>
#endif

namespace aware {
namespace {
thread_local int g_cycle_depth = 0;
}

CycleGuard::CycleGuard() {
  if (g_cycle_depth++ == 0) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(false);
#endif
  }
}

CycleGuard::~CycleGuard() {
  if (--g_cycle_depth == 0) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(true);
#endif
  }
}

bool CycleGuard::active() { return g_cycle_depth > 0; }

}  // namespace aware
