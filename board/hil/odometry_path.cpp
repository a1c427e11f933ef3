#include "board/hil/odometry_path.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "hal/linux/monotonic_clock.hpp"
#include "models/can/typed.hpp"

namespace aware::board {
namespace {

namespace mc = models::can;

// One priority above the thread that started it, where that one is real-time (aware-fc).
void above_the_executive() {
  int policy = 0;
  sched_param p{};
  if (pthread_getschedparam(pthread_self(), &policy, &p) != 0 || policy != SCHED_FIFO) return;
  p.sched_priority = std::min(p.sched_priority + 1, sched_get_priority_max(SCHED_FIFO));
  (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
}

}  // namespace

bool OdometryPath::start(const char* can_spec, char* why, std::size_t why_len) {
  if (hal::open_can_bus(can_spec, &storage_, &bus_, why, why_len) != Status::kOk) return false;
  const hal::CanFilter imu_only{mc::kImu.id, 0x7FF};
  (void)bus_->set_filters(&imu_only, 1);
  stop_ = false;
  thread_ = std::thread([this] { run(); });
  return true;
}

void OdometryPath::publish_seed(const tasks::ImuOdometrySeed& s) {
  const std::lock_guard<std::mutex> lock(seed_mutex_);
  seed_slot_ = s;
  ++seed_version_;
}

void OdometryPath::stop() {
  if (!thread_.joinable()) return;
  stop_ = true;
  thread_.join();
}

void OdometryPath::on_imu(const hal::CanFrame& f) {
  static hal::MonotonicClock clock;
  mc::ImuMsg m;
  const std::int64_t offset = offset_ns_.load(std::memory_order_acquire);
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++rejected_;
    return;
  }
  if (offset == INT64_MIN) return;  // the main thread has not synced the rig's clock yet
  msg::ImuSample x{TimeNs(static_cast<std::int64_t>(m.stamp_us) * 1000 + offset),
                   Vec3(m.gyro_rad_s[0], m.gyro_rad_s[1], m.gyro_rad_s[2]),
                   Vec3(m.accel_m_s2[0], m.accel_m_s2[1], m.accel_m_s2[2])};
  const std::int64_t age_ns = (clock.now() - x.stamp).ns;  // a damaged stamp lands far from now
  const Status checked = ingest_.check_imu(x);
  if ((checked != Status::kOk && checked != Status::kTimeout) || age_ns < -1000000000 || age_ns > 1000000000) {
    ++rejected_;
    return;
  }
  ring_[ring_head_] = x;
  ring_head_ = (ring_head_ + 1) % ring_.size();
  ring_n_ = std::min(ring_n_ + 1, ring_.size());
  {
    std::unique_lock<std::mutex> lock(seed_mutex_);
    if (seed_version_ != seed_seen_) {
      seed_seen_ = seed_version_;
      const tasks::ImuOdometrySeed s = seed_slot_;
      lock.unlock();
      prop_.restart(s);
      have_seed_ = true;
      for (std::size_t k = 0; k < ring_n_; ++k)  // oldest first; those before the seed are skipped
        (void)prop_.advance(ring_[(ring_head_ + ring_.size() - ring_n_ + k) % ring_.size()]);
    } else {
      lock.unlock();
      (void)prop_.advance(x);
    }
  }
  const msg::ImuOdometry& o = prop_.odometry();
  if (!have_seed_ || !o.valid) return;
  const std::int64_t latency_us = (clock.now() - x.stamp).ns / 1000;
  // Back on the rig's clock.
  const mc::OdometryMsg out =
      mc::odometry_msg(o, static_cast<std::uint64_t>((o.stamp.ns - offset) / 1000), latency_us, seq_no_++);
  hal::CanFrame fr;
  fr.id = mc::kOdometry.id;
  fr.fd = fr.brs = true;
  fr.len = mc::kOdometry.len;
  if (!mc::encode(out, fr.data.data())) return;
  if (bus_->send(fr) != Status::kOk) return;
  ++sent_;
  latency_max_us_ = std::max(latency_max_us_, latency_us);
  ++hist_[static_cast<std::size_t>(std::clamp<std::int64_t>(latency_us / 50, 0, 999))];
  if (f.rx_time.ns > 0) {  // the board's own part: from the frame's arrival (kernel stamp) to the send
    const std::int64_t own_us = (clock.now() - f.rx_time).ns / 1000;
    ++own_hist_[static_cast<std::size_t>(std::clamp<std::int64_t>(own_us / 10, 0, 999))];
    own_max_us_ = std::max(own_max_us_, own_us);
  }
}

void OdometryPath::run() {
  above_the_executive();
  hal::CanFrame f;
  while (!stop_.load(std::memory_order_relaxed)) {
    pollfd p{bus_->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 5);
    while (bus_->receive(&f) == Status::kOk) {
      if (f.id == mc::kImu.id) on_imu(f);
    }
  }
}

}  // namespace aware::board
