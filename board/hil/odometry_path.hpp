// ODOMETRY off the executive's loop: a thread with its own handle on the bus takes each IMU frame
// as it arrives, carries the LIO's last seed (tasks/lio/imu_odometry.hpp) through it and sends
// ODOMETRY at once, so a major frame running on the main thread no longer delays it. On the flight
// board it runs one SCHED_FIFO priority above the executive, on its CPU: it preempts the major
// frame for the few microseconds an IMU sample takes. Fixed memory; started and stopped outside
// the cycle.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>

#include "hal/can/open_bus.hpp"
#include "tasks/ingest/ingest.hpp"
#include "tasks/lio/imu_odometry.hpp"

namespace aware::board {

class OdometryPath {
 public:
  OdometryPath() = default;
  OdometryPath(const OdometryPath&) = delete;
  OdometryPath& operator=(const OdometryPath&) = delete;
  ~OdometryPath() { stop(); }

  bool start(const char* can_spec, char* why, std::size_t why_len);
  bool running() const { return thread_.joinable(); }
  // The main thread, between frames: the LIO's seed after each scan, and the rig's clock offset.
  void publish_seed(const tasks::ImuOdometrySeed& s);
  void publish_rig_offset(std::int64_t offset_ns) { offset_ns_.store(offset_ns, std::memory_order_release); }
  void stop();

  // After stop(): ODOMETRY frames sent and their latency from the IMU stamp (50 us bins to 50 ms).
  std::uint64_t sent() const { return sent_; }
  std::uint64_t rejected() const { return rejected_; }  // IMU frames that did not decode or were not finite
  const std::array<std::uint32_t, 1000>& latency_hist() const { return hist_; }
  std::int64_t latency_max_us() const { return latency_max_us_; }
  // From the IMU frame's arrival to the send (10 us bins to 10 ms): what the board adds.
  const std::array<std::uint32_t, 1000>& own_latency_hist() const { return own_hist_; }
  std::int64_t own_latency_max_us() const { return own_max_us_; }

 private:
  void run();
  void on_imu(const hal::CanFrame& f);

  hal::CanBusStorage storage_;
  hal::CanBus* bus_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  // The seed handed over under a lock held for one copy (about 600 bytes) on either side.
  std::mutex seed_mutex_;
  tasks::ImuOdometrySeed seed_slot_{};
  std::uint64_t seed_version_ = 0, seed_seen_ = 0;
  bool have_seed_ = false;
  std::atomic<std::int64_t> offset_ns_{INT64_MIN};  // not synced yet
  // The samples since (at least) the last seed's time: a new seed is carried through them.
  std::array<msg::ImuSample, 64> ring_{};
  std::size_t ring_n_ = 0, ring_head_ = 0;
  tasks::ImuOdometryPropagator prop_{};
  tasks::Ingest ingest_{};  // the same sample checks as the stack's (range, order, spikes)
  std::uint8_t seq_no_ = 0;
  std::uint64_t sent_ = 0, rejected_ = 0;
  std::array<std::uint32_t, 1000> hist_{};
  std::int64_t latency_max_us_ = 0;
  std::array<std::uint32_t, 1000> own_hist_{};
  std::int64_t own_max_us_ = 0;
};

}  // namespace aware::board
