// The receive time of a datagram or CAN frame on the monotonic clock: the kernel's
// SO_TIMESTAMPNS stamp (realtime clock) moved onto CLOCK_MONOTONIC by its age; the time of the
// call where the kernel gave none (or an implausible one). Shared by both CAN backends.
#pragma once

#include <sys/socket.h>
#include <time.h>

#include <cstdint>
#include <cstring>

#include "core/time.hpp"

namespace aware::hal {

inline TimeNs rx_time_monotonic(msghdr* msg) {
  timespec mono{};
  clock_gettime(CLOCK_MONOTONIC, &mono);
  std::int64_t rx_ns = static_cast<std::int64_t>(mono.tv_sec) * 1000000000 + mono.tv_nsec;
  for (cmsghdr* c = CMSG_FIRSTHDR(msg); c != nullptr; c = CMSG_NXTHDR(msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
      timespec k{}, real{};
      std::memcpy(&k, CMSG_DATA(c), sizeof(k));
      clock_gettime(CLOCK_REALTIME, &real);
      const std::int64_t age =
          (static_cast<std::int64_t>(real.tv_sec) - k.tv_sec) * 1000000000 + (real.tv_nsec - k.tv_nsec);
      if (age >= 0 && age < 1000000000) rx_ns -= age;
    }
  }
  return TimeNs(rx_ns);
}

}  // namespace aware::hal
