#include "hal/linux/monotonic_clock.hpp"

#include <cerrno>
#include <ctime>

namespace aware::hal {

TimeNs MonotonicClock::now() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return TimeNs{static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec};
}

Status MonotonicClock::sleep_until(TimeNs t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t.ns / 1000000000);
  ts.tv_nsec = static_cast<long>(t.ns % 1000000000);
  if (t.ns < 0) return Status::kOk;  // already in the past
  for (;;) {
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (rc == 0) return Status::kOk;
    if (rc != EINTR) return Status::kIoError;
  }
}

}  // namespace aware::hal
