// `aware bench can [--can SPEC] [--seconds S] [--json]`: the UDP multicast CAN backend on this
// host, between two buses on one group: end-to-end latency of single 64-byte FD frames (sender's
// monotonic clock before send to the receiver's kernel timestamp), then frames lost while the
// default HIL schedule runs at full rate (IMU and setpoints at 200 Hz, LiDAR at 3000 frames/s in
// bursts of one scan every 100 ms).
#include <poll.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "hal/can/open_bus.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"

namespace aware::tools {
namespace {
std::int64_t mono_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}
}  // namespace

int bench_can(const std::vector<std::string>& args) {
  std::string spec = "udp:239.74.163.40:43240";
  double seconds = 5;
  bool json = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: aware bench can [--can SPEC] [--seconds S] [--json]\n"
                  "  Latency of 64-byte CAN FD frames between two buses on one UDP multicast group (p50, p99,\n"
                  "  max over 2000 frames, 1 ms apart), then frames lost under the default HIL load for S seconds\n"
                  "  (default 5). Default group 239.74.163.40:43240 (not the python-can default).\n");
      return 0;
    } else if (i + 1 < args.size() && a == "--can") {
      spec = args[++i];
    } else if (i + 1 < args.size() && a == "--seconds") {
      if (!parse_number("aware bench can", a, args[++i], 1, 600, &seconds)) return 2;
    } else {
      std::fprintf(stderr, "aware bench can: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  static hal::CanBusStorage sa, sb;
  hal::CanBus *tx = nullptr, *rx = nullptr;
  char why[256] = "";
  if (hal::open_can_bus(spec.c_str(), &sa, &tx, why, sizeof(why)) != Status::kOk ||
      hal::open_can_bus(spec.c_str(), &sb, &rx, why, sizeof(why)) != Status::kOk) {
    std::fprintf(stderr, "aware bench can: %s\n", why);
    return 2;
  }
  hal::CanFrame f;
  f.fd = f.brs = true;
  f.len = 64;
  f.id = 0x100;
  // 1. Latency: the send time travels in the payload.
  std::vector<double> lat_us;
  int lost_quiet = 0;
  for (int k = 0; k < 2000; ++k) {
    const std::int64_t t0 = mono_ns();
    std::memcpy(f.data.data(), &t0, sizeof(t0));
    (void)tx->send(f);
    hal::CanFrame g;
    bool got = false;
    const std::int64_t give_up = t0 + 100000000;
    while (!got && mono_ns() < give_up) {
      if (rx->receive(&g) == Status::kOk) {
        std::int64_t sent = 0;
        std::memcpy(&sent, g.data.data(), sizeof(sent));
        if (sent == t0) {
          lat_us.push_back((g.rx_time.ns - t0) * 1e-3);
          got = true;
        }
      } else {
        pollfd p{rx->fd(), POLLIN, 0};
        (void)::poll(&p, 1, 10);
      }
    }
    if (!got) ++lost_quiet;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // 2. Loss under load: every 5 ms an IMU and a setpoint frame; every 100 ms a scan of 300 LiDAR
  // frames at once. The receiver drains every 5 ms as aware-hil does.
  std::uint64_t sent = 0, received = 0;
  const std::int64_t end = mono_ns() + static_cast<std::int64_t>(seconds * 1e9);
  std::int64_t next = mono_ns();
  int tick = 0;
  while (mono_ns() < end) {
    hal::CanFrame small;
    small.fd = small.brs = true;
    small.len = 20;
    small.id = 0x030;
    if (tx->send(small) == Status::kOk) ++sent;
    small.id = 0x020;
    small.len = 32;
    if (tx->send(small) == Status::kOk) ++sent;
    if (tick % 20 == 0)
      for (int k = 0; k < 300; ++k)
        if (tx->send(f) == Status::kOk) ++sent;
    ++tick;
    hal::CanFrame g;
    while (rx->receive(&g) == Status::kOk) ++received;
    next += 5000000;
    while (mono_ns() < next) {
      pollfd p{rx->fd(), POLLIN, 0};
      (void)::poll(&p, 1, 1);
      while (rx->receive(&g) == Status::kOk) ++received;
    }
  }
  const std::int64_t drain = mono_ns() + 200000000;
  while (mono_ns() < drain) {
    hal::CanFrame g;
    while (rx->receive(&g) == Status::kOk) ++received;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::uint64_t refused = tx->stats().tx_dropped;
  if (lat_us.empty()) {
    std::fprintf(stderr, "aware bench can: no frame came back (no multicast loopback on this host?)\n");
    return 1;
  }
  if (json) {
    std::printf("{\"bus\": \"%s\", \"latency_us_p50\": %.1f, \"latency_us_p99\": %.1f, \"latency_us_max\": %.1f, "
                "\"latency_frames\": %zu, \"lost_quiet\": %d, \"load_seconds\": %.0f, \"load_frames_sent\": %llu, "
                "\"load_frames_received\": %llu, \"load_frames_lost\": %lld, \"send_refused\": %llu}\n",
                spec.c_str(), percentile(lat_us, 0.5), percentile(lat_us, 0.99), percentile(lat_us, 1.0), lat_us.size(),
                lost_quiet, seconds, (unsigned long long)sent, (unsigned long long)received,
                static_cast<long long>(sent) - static_cast<long long>(received), (unsigned long long)refused);
  } else {
    std::printf("%s: latency p50 %.1f us, p99 %.1f us, max %.1f us over %zu frames (%d lost)\n", spec.c_str(),
                percentile(lat_us, 0.5), percentile(lat_us, 0.99), percentile(lat_us, 1.0), lat_us.size(), lost_quiet);
    std::printf("under load for %.0f s: %llu frames sent, %llu received, %lld lost, %llu refused by the socket\n", seconds,
                (unsigned long long)sent, (unsigned long long)received,
                static_cast<long long>(sent) - static_cast<long long>(received), (unsigned long long)refused);
  }
  return 0;
}

}  // namespace aware::tools
