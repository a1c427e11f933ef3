// Ingest: every IMU sample and LiDAR point is checked before LIO sees it: NaN or Inf, values
// beyond the sensor's range, timestamps that go backwards, gaps. Rejections are counted, never
// fatal; the counters go to the status topic.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "core/time.hpp"
#include "models/messages.hpp"

namespace aware::tasks {

using msg::ImuSample;
using msg::TimedPoint;

struct IngestConfig {
  double max_gyro_rad_s = 35.0;      // BMI088 full scale is 2000 deg/s
  double max_accel_m_s2 = 24.0 * 9.81;
  DurationNs max_imu_gap = DurationNs::from_ms(50);
  // A sample that jumps this far from the last accepted one within max_imu_gap is a damaged frame
  // (a flipped high bit: 8 rad/s is 1600 rad/s^2 at 200 Hz, far beyond a multirotor's dynamics;
  // 30 m/s^2 above any vibration a mounted IMU passes). Rejected, counted; after spike_accept_after
  // such samples in a row the stream is believed again (a real step, e.g. an impact).
  double spike_gyro_rad_s = 8.0, spike_accel_m_s2 = 30.0;
  int spike_accept_after = 3;
  float range_min_m = 0.1f, range_max_m = 500.0f;
  float max_point_dt_s = 0.2f;
};

struct IngestStats {
  std::uint64_t imu_ok = 0, imu_not_finite = 0, imu_out_of_range = 0, imu_out_of_order = 0, imu_gaps = 0;
  std::uint64_t imu_spikes = 0;
  std::uint64_t points_ok = 0, points_not_finite = 0, points_out_of_range = 0;
};

// Every sample refused (not finite, out of range, out of order, a spike).
inline std::uint64_t imu_rejected(const IngestStats& s) {
  return s.imu_not_finite + s.imu_out_of_range + s.imu_out_of_order + s.imu_spikes;
}

class Ingest {
 public:
  explicit Ingest(const IngestConfig& cfg = {}) : cfg_(cfg) {}
  void configure(const IngestConfig& cfg) { cfg_ = cfg; }

  // kOk, or why the sample is rejected; a gap is accepted but counted (kTimeout is returned).
  Status check_imu(const ImuSample& s) {
    if (!s.gyro_rad_s.allFinite() || !s.accel_m_s2.allFinite()) return reject(&stats_.imu_not_finite, Status::kNotFinite);
    if (s.gyro_rad_s.cwiseAbs().maxCoeff() > cfg_.max_gyro_rad_s || s.accel_m_s2.cwiseAbs().maxCoeff() > cfg_.max_accel_m_s2) {
      return reject(&stats_.imu_out_of_range, Status::kInvalidArgument);
    }
    if (have_last_ && s.stamp <= last_imu_) return reject(&stats_.imu_out_of_order, Status::kOutOfOrder);
    const bool gap = have_last_ && s.stamp - last_imu_ > cfg_.max_imu_gap;
    if (have_last_ && !gap &&
        ((s.gyro_rad_s - last_gyro_).cwiseAbs().maxCoeff() > cfg_.spike_gyro_rad_s ||
         (s.accel_m_s2 - last_accel_).cwiseAbs().maxCoeff() > cfg_.spike_accel_m_s2) &&
        ++spikes_in_row_ <= cfg_.spike_accept_after) {
      return reject(&stats_.imu_spikes, Status::kInvalidArgument);
    }
    spikes_in_row_ = 0;
    last_gyro_ = s.gyro_rad_s;
    last_accel_ = s.accel_m_s2;
    last_imu_ = s.stamp;
    have_last_ = true;
    ++stats_.imu_ok;
    if (gap) {
      ++stats_.imu_gaps;
      return Status::kTimeout;
    }
    return Status::kOk;
  }

  bool check_point(const TimedPoint& p) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m) || !std::isfinite(p.dt_s)) {
      ++stats_.points_not_finite;
      return false;
    }
    const float r2 = p.x_m * p.x_m + p.y_m * p.y_m + p.z_m * p.z_m;
    if (r2 < cfg_.range_min_m * cfg_.range_min_m || r2 > cfg_.range_max_m * cfg_.range_max_m || p.dt_s < 0.0f ||
        p.dt_s > cfg_.max_point_dt_s) {
      ++stats_.points_out_of_range;
      return false;
    }
    ++stats_.points_ok;
    return true;
  }

  const IngestStats& stats() const { return stats_; }
  void reset_clock() { have_last_ = false; }

 private:
  Status reject(std::uint64_t* counter, Status s) {
    ++*counter;
    return s;
  }
  IngestConfig cfg_;
  IngestStats stats_{};
  TimeNs last_imu_{};
  Vec3 last_gyro_ = Vec3::Zero(), last_accel_ = Vec3::Zero();
  int spikes_in_row_ = 0;
  bool have_last_ = false;
};

// The ingest task's frame: drains the board's IMU queue, checks every sample and hands each
// accepted one to `sink(sample, after_gap)` (the LIO). Rejections are counted in the checker.
template <class Queue, class Sink>
void ingest_imu(Queue& queue, Ingest& check, Sink&& sink) {
  ImuSample m;
  while (queue.pop_front(&m) == Status::kOk) {
    const Status st = check.check_imu(m);
    if (st == Status::kOk || st == Status::kTimeout) sink(m, st == Status::kTimeout);
  }
}

}  // namespace aware::tasks
