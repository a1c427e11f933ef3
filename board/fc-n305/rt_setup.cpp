#include "board/fc-n305/rt_setup.hpp"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <vector>

namespace aware::board::fc {
namespace {
// Touches the stack so that its pages are resident before the first cycle (after mlockall they
// stay so): no page fault inside a frame.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  volatile unsigned char* p = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
}
}  // namespace

RtResult setup_realtime(const RtConfig& cfg) {
  RtResult r;
  if (cfg.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.memory_locked = true;
    } else {
      std::fprintf(stderr, "aware-fc: warning: mlockall failed (%s): memory may page; run as root or raise "
                   "LimitMEMLOCK (see aware-fc.service)\n", std::strerror(errno));
      ++r.warnings;
    }
  }
  prefault_stack(cfg.stack_prefault_bytes);
  if (cfg.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cfg.cpu, &set);
    if (sched_setaffinity(0, sizeof(set), &set) == 0) {
      r.pinned = true;
    } else {
      std::fprintf(stderr, "aware-fc: warning: cannot pin to CPU %d (%s)\n", cfg.cpu, std::strerror(errno));
      ++r.warnings;
    }
  }
  if (cfg.priority > 0) {
    sched_param sp{};
    sp.sched_priority = std::clamp(cfg.priority, sched_get_priority_min(SCHED_FIFO), sched_get_priority_max(SCHED_FIFO));
    if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
      r.realtime = true;
    } else {
      std::fprintf(stderr, "aware-fc: warning: SCHED_FIFO priority %d not permitted (%s); running on the normal "
                   "scheduler (needs CAP_SYS_NICE or root; see aware-fc.service)\n", cfg.priority, std::strerror(errno));
      ++r.warnings;
    }
  }
  return r;
}

JitterReport measure_jitter(double seconds, int period_us) {
  JitterReport j;
  std::vector<double> late;
  late.reserve(static_cast<std::size_t>(seconds * 1e6 / period_us) + 1);
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const long n = static_cast<long>(seconds * 1e6 / period_us);
  for (long i = 0; i < n; ++i) {
    next.tv_nsec += period_us * 1000L;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      ++next.tv_sec;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    late.push_back(((now.tv_sec - next.tv_sec) * 1000000000.0 + (now.tv_nsec - next.tv_nsec)) * 1e-3);
  }
  if (late.empty()) return j;
  std::sort(late.begin(), late.end());
  j.samples = static_cast<long>(late.size());
  j.min_us = late.front();
  j.max_us = late.back();
  double s = 0;
  for (double v : late) s += v;
  j.mean_us = s / static_cast<double>(late.size());
  j.p99_us = late[std::min(late.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(late.size())))];
  return j;
}

}  // namespace aware::board::fc
