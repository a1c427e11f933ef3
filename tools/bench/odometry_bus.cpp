#include "tools/bench/odometry_bus.hpp"

#include "board/hil/hil.hpp"

#include <poll.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <sstream>

#include "hal/linux/monotonic_clock.hpp"
#include "models/can/typed.hpp"

namespace aware::tools {
namespace {

namespace mc = models::can;

constexpr std::int64_t kImuPeriodNs = 5000000;  // 200 Hz, as the IMU frame's schedule
constexpr int kSamplesPerSeed = 20;             // a seed every 100 ms: one per LiDAR scan

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

}  // namespace

bool OdometryBusProbe::start(const std::string& can_spec, std::string* why) {
  char w[256] = "";
  spec_ = can_spec;
  if (hal::open_can_bus(can_spec.c_str(), &rig_storage_, &rig_bus_, w, sizeof w) != Status::kOk ||
      hal::open_can_bus(can_spec.c_str(), &listen_storage_, &listen_bus_, w, sizeof w) != Status::kOk ||
      !path_.start(can_spec.c_str(), w, sizeof w)) {
    *why = w;
    return false;
  }
  const hal::CanFilter odometry_only{mc::kOdometry.id, 0x7FF};
  (void)listen_bus_->set_filters(&odometry_only, 1);
  path_.publish_rig_offset(0);  // the rig stamps on this process's monotonic clock
  latency_us_.reserve(1 << 20);
  stop_rig_ = stop_listen_ = false;
  listen_thread_ = std::thread([this] { listen(); });
  rig_thread_ = std::thread([this] { rig(); });
  return true;
}

void OdometryBusProbe::stop() {
  if (rig_thread_.joinable()) {
    stop_rig_ = true;
    rig_thread_.join();
  }
  if (listen_thread_.joinable()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the last frames in flight
    stop_listen_ = true;
    listen_thread_.join();
  }
  path_.stop();
}

// A vehicle at hover: gyro at rest, the accelerometer reading +g.
void OdometryBusProbe::rig() {
  hal::MonotonicClock clock;
  TimeNs next = clock.now();
  tasks::ImuOdometrySeed seed;
  seed.valid = true;
  seed.quality = 100;
  seed.pose_covariance = Mat6::Identity() * 1e-4;
  seed.P_pv = Mat6::Identity() * 1e-4;
  std::uint8_t seq = 0;
  for (int k = 0; !stop_rig_.load(std::memory_order_relaxed); ++k) {
    next = TimeNs(next.ns + kImuPeriodNs);
    (void)clock.sleep_until(next);
    mc::ImuMsg m;
    m.accel_m_s2[2] = 9.81;
    m.seq = seq++;
    m.stamp_us = static_cast<std::uint64_t>(clock.now().ns / 1000);
    hal::CanFrame f;
    f.id = mc::kImu.id;
    f.fd = f.brs = true;
    f.len = mc::kImu.len;
    if (k % kSamplesPerSeed == 0) {  // a scan's state, half a sample before this one: it is carried through it
      const std::int64_t t_ns = static_cast<std::int64_t>(m.stamp_us) * 1000 - kImuPeriodNs / 2;
      seed.t_s = static_cast<double>(t_ns) * 1e-9;
      seed.last = msg::ImuSample{TimeNs(t_ns), Vec3::Zero(), Vec3(0.0, 0.0, 9.81)};
      path_.publish_seed(seed);
    }
    if (!mc::encode(m, f.data.data()) || rig_bus_->send(f) != Status::kOk) continue;
    ++imu_sent_;
  }
}

void OdometryBusProbe::listen() {
  hal::MonotonicClock clock;
  hal::CanFrame f;
  while (!stop_listen_.load(std::memory_order_relaxed)) {
    pollfd p{listen_bus_->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 5);
    while (listen_bus_->receive(&f) == Status::kOk) {
      const std::int64_t now_us = clock.now().ns / 1000;
      mc::OdometryMsg m;
      if (f.id != mc::kOdometry.id || mc::decode(f.data.data(), f.len, &m) != Status::kOk) continue;
      ++odometry_received_;
      if (latency_us_.size() < latency_us_.capacity())
        latency_us_.push_back(static_cast<double>(now_us - static_cast<std::int64_t>(m.stamp_us)));
    }
  }
}

std::string OdometryBusProbe::json_fields() const {
  // The thread's own part (10 us bins), from the IMU frame's kernel receive stamp to the send.
  const auto& own = path_.own_latency_hist();
  const bool any_own = std::accumulate(own.begin(), own.end(), std::uint64_t{0}) > 0;
  const double own_p99 = board::HilReport::p99_us(own, 10.0, path_.own_latency_max_us());
  std::ostringstream o;
  o << ", \"odometry_bus\": \"" << spec_ << "\", \"odometry_bus_imu_sent\": " << imu_sent_
    << ", \"odometry_bus_odometry_sent\": " << path_.sent() << ", \"odometry_bus_received\": " << odometry_received_;
  if (latency_us_.empty()) {
    o << ", \"odometry_bus_latency_us_p50\": null, \"odometry_bus_latency_us_p99\": null"
         ", \"odometry_bus_latency_us_max\": null";
  } else {
    o << ", \"odometry_bus_latency_us_p50\": " << percentile(latency_us_, 0.5)
      << ", \"odometry_bus_latency_us_p99\": " << percentile(latency_us_, 0.99)
      << ", \"odometry_bus_latency_us_max\": " << percentile(latency_us_, 1.0);
  }
  o << ", \"odometry_bus_own_us_p99\": ";
  if (any_own) {
    o << own_p99;
  } else {
    o << "null";
  }
  return o.str();
}

}  // namespace aware::tools
