// ODOMETRY through a real bus while the executive runs (`aware bench timing`, odometry_bus_*): the
// boards' ODOMETRY thread (board/hil/odometry_path) on its own bus handle, a rig thread that sends an
// IMU frame every 5 ms stamped as it leaves and hands the thread a seed every 100 ms (as the
// board's main thread does after each scan), and a listener on a third handle that takes each
// ODOMETRY frame and measures its age from the IMU stamp it carries: the latency a flight
// controller on the bus sees.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "board/hil/odometry_path.hpp"

namespace aware::tools {

class OdometryBusProbe {
 public:
  ~OdometryBusProbe() { stop(); }
  // False with the reason where the bus cannot be opened (no IPv4 multicast loopback, say).
  bool start(const std::string& can_spec, std::string* why);
  void stop();
  // After stop(): the figures as JSON keys (", \"odometry_bus_...\": ..."), null where none came.
  std::string json_fields() const;

 private:
  void rig();
  void listen();

  board::OdometryPath path_;
  hal::CanBusStorage rig_storage_, listen_storage_;
  hal::CanBus *rig_bus_ = nullptr, *listen_bus_ = nullptr;
  std::thread rig_thread_, listen_thread_;
  std::atomic<bool> stop_rig_{false}, stop_listen_{false};
  std::string spec_;
  std::uint64_t imu_sent_ = 0, odometry_received_ = 0;
  std::vector<double> latency_us_;  // per ODOMETRY frame: its arrival minus its IMU stamp
};

}  // namespace aware::tools
