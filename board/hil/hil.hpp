// The HIL board: the onboard stack and its executive on the real monotonic clock, every input
// and output over CAN (models/can/aware.dbc). Inputs: IMU, pilot, LiDAR sectors. Outputs:
// setpoints every minor frame; status, estimate and timing after every major frame; a 10 Hz
// heartbeat. `aware-hil` runs it; `aware hil-bridge` is the rig on the other end.
//
// CAN I/O is polled between the executive's frames (never inside a cycle). Staleness is the
// health task's: a lost pilot, IMU or LiDAR stream leads to its safe action, reported in STATUS.
#pragma once

#include <algorithm>
#include <array>

#include <cstdint>

#include "core/status.hpp"
#include "models/mount.hpp"
#include "tasks/observability/observability.hpp"
#include "models/sensor.hpp"

namespace aware::board {

struct HilConfig {
  const char* can = "udp";            // udp[:GROUP[:PORT[:TTL]]] or socketcan:IFACE
  const char* method = "static:500";  // static:LAMBDA, fixed-slow, fixed-fast, rule, aware
  const char* policy_file = nullptr;  // for method aware (default models/policy/aware.int8)
  models::LidarModel sensor = models::kAvia;
  models::SensorMount mount{};  // as the stack believes it (--mount)
  tasks::ObservabilityConfig observability{};  // the score's options (--obs, aware-fc observability =)
  double duration_s = 0.0;            // 0: until the rig's heartbeat stops (or SIGINT/SIGTERM)
  double rig_timeout_s = 3.0;         // the rig is gone after this long without its heartbeat
  bool quiet = false;
  bool periodic = false;              // flight board: clock_nanosleep to each minor frame, no poll()
  bool odometry_thread = true;        // ODOMETRY from its own thread (false: from the loop, after minor frames)
  const char* record_file = nullptr;  // --record FILE.mcap: inputs and outputs (board/record/record_queue.hpp)
};

struct HilReport {
  std::uint64_t major_frames = 0, minor_frames = 0, deadline_misses = 0;
  std::uint64_t imu_rx = 0, pilot_rx = 0, sectors_rx = 0, scans = 0, setpoints_tx = 0;
  std::uint64_t frames_malformed = 0, sector_crc_failures = 0, sectors_abandoned = 0, duplicates = 0;
  std::uint64_t points_dropped = 0;  // beyond the scan capacity
  std::uint64_t wakeups = 0;         // periodic mode: how late the loop woke after each sleep
  std::int64_t wakeup_late_max_ns = 0, wakeup_late_sum_ns = 0;
  // ODOMETRY frames sent, and their latency from the IMU stamp (50 us bins up to 50 ms, then the last bin).
  std::uint64_t odometry_tx = 0;
  // --record: records queued by the cycle, dropped on a full queue, bytes on disk.
  std::uint64_t record_records = 0, record_dropped = 0, record_dropped_scans = 0, record_bytes = 0;
  std::size_t record_queue_high_water = 0;
  std::int64_t odometry_latency_max_us = 0;
  std::array<std::uint32_t, 1000> odometry_latency_hist{};
  void note_odometry_latency(std::int64_t us) {
    odometry_latency_max_us = std::max(odometry_latency_max_us, us);
    ++odometry_latency_hist[static_cast<std::size_t>(std::clamp<std::int64_t>(us / 50, 0, 999))];
  }
  // With the ODOMETRY thread: from each IMU frame's arrival to its ODOMETRY's send (10 us bins to 10 ms).
  std::array<std::uint32_t, 1000> odometry_own_latency_hist{};
  std::int64_t odometry_own_latency_max_us = 0;
  // The upper edge of the bin holding the 99th percentile (us); 0 without frames.
  template <std::size_t N>
  static double p99_us(const std::array<std::uint32_t, N>& hist, double bin_us, std::int64_t max_us) {
    std::uint64_t n = 0, seen = 0;
    for (const auto c : hist) n += c;
    for (std::size_t b = 0; b < hist.size(); ++b) {
      seen += hist[b];
      if (n > 0 && seen * 100 >= n * 99) return bin_us * static_cast<double>(b + 1);
    }
    return n > 0 ? static_cast<double>(max_us) : 0.0;
  }
  double odometry_latency_p99_us() const { return p99_us(odometry_latency_hist, 50.0, odometry_latency_max_us); }
  double odometry_own_latency_p99_us() const {
    return p99_us(odometry_own_latency_hist, 10.0, odometry_own_latency_max_us);
  }
};

// 0 on a clean end, 2 on bad configuration (*why says why), 1 on an I/O failure.
int run_hil(const HilConfig& cfg, HilReport* report, char* why, std::size_t why_len);

}  // namespace aware::board
