// The odometry at IMU rate: the filter's state and covariance at its last scan (the seed) carried
// through IMU samples one at a time, with the same midpoint rule as the filter's propagation but
// without its covariance products (the [position, velocity] block grows by the accelerometer's
// noise, the rotation's by the gyro's). The LIO runs one itself (LioTask::imu_odometry()) and
// publishes its seed after every scan, so a board can carry the same odometry on another thread
// (board/hil's ODOMETRY path) and get the same numbers.
#pragma once

#include <algorithm>
#include <cstdint>

#include "core/math.hpp"
#include "models/messages.hpp"
#include "tasks/lio/so3.hpp"

namespace aware::tasks {

struct ImuOdometrySeed {
  Mat3 R_world_body = Mat3::Identity();
  Vec3 p_world_m = Vec3::Zero(), v_world_m_s = Vec3::Zero();
  Vec3 gyro_bias = Vec3::Zero(), accel_bias = Vec3::Zero(), gravity_m_s2 = Vec3(0.0, 0.0, -9.81);
  Mat6 pose_covariance = Mat6::Identity();  // [rotation, position]
  Mat6 P_pv = Mat6::Identity();             // [position, velocity]
  double t_s = 0.0;                         // the state's time (the scan end)
  msg::ImuSample last{};                    // the sample held at that time (the midpoint rule's start)
  double accel_noise_m_s2 = 0.0, gyro_noise_rad_s = 0.0;
  std::uint8_t quality = 0;
  std::uint32_t reset_counter = 0;
  bool valid = false;
};

class ImuOdometryPropagator {
 public:
  void restart(const ImuOdometrySeed& s) {
    seed_ = s;
    odo_.R_world_body = s.R_world_body;
    odo_.p_world_m = s.p_world_m;
    odo_.v_world_m_s = s.v_world_m_s;
    odo_.w_body_rad_s = s.last.gyro_rad_s - s.gyro_bias;
    odo_.stamp = TimeNs{static_cast<std::int64_t>(std::llround(s.t_s * 1e9))};
    odo_.scan_stamp = odo_.stamp;
    odo_.pose_covariance = s.pose_covariance;
    P_pv_ = s.P_pv;
    odo_.velocity_covariance = P_pv_.template block<3, 3>(3, 3);
    odo_.reset_counter = s.reset_counter;
    odo_.quality = s.quality;
    odo_.valid = s.valid;
    last_ = s.last;
    t_s_ = s.t_s;
  }
  void invalidate() { odo_.valid = false; }

  // One sample; one at or before the state's time is skipped. False: skipped.
  bool advance(const msg::ImuSample& next) {
    const double t1 = next.stamp.to_s(), dt = t1 - t_s_;
    if (!(dt > 0.0)) return false;
    const double qa = seed_.accel_noise_m_s2, qg = seed_.gyro_noise_rad_s;
    const double t0 = last_.stamp.to_s();
    const double u = t1 > t0 ? std::clamp((0.5 * (t_s_ + t1) - t0) / (t1 - t0), 0.0, 1.0) : 1.0;
    const Vec3 gyro = last_.gyro_rad_s + u * (next.gyro_rad_s - last_.gyro_rad_s);
    const Vec3 accel = last_.accel_m_s2 + u * (next.accel_m_s2 - last_.accel_m_s2);
    const Vec3 a_world = odo_.R_world_body * (accel - seed_.accel_bias) + seed_.gravity_m_s2;
    odo_.p_world_m += odo_.v_world_m_s * dt + 0.5 * a_world * dt * dt;
    odo_.v_world_m_s += a_world * dt;
    // [position, velocity] through p += v dt, with the accelerometer's noise on v (as the filter's predict()).
    Mat6 F = Mat6::Identity();
    F.template block<3, 3>(0, 3) = Mat3::Identity() * dt;
    P_pv_ = F.lazyProduct(P_pv_).lazyProduct(F.transpose());
    P_pv_.diagonal().template tail<3>().array() += (qa * dt) * (qa * dt);
    odo_.pose_covariance.diagonal().template head<3>().array() += (qg * dt) * (qg * dt);
    odo_.R_world_body = odo_.R_world_body * lio_detail::so3_exp((gyro - seed_.gyro_bias) * dt);
    odo_.w_body_rad_s = next.gyro_rad_s - seed_.gyro_bias;
    t_s_ = t1;
    last_ = next;
    odo_.stamp = next.stamp;
    odo_.pose_covariance.template block<3, 3>(3, 3) = P_pv_.template block<3, 3>(0, 0);
    odo_.velocity_covariance = P_pv_.template block<3, 3>(3, 3);
    return true;
  }

  const msg::ImuOdometry& odometry() const { return odo_; }
  const ImuOdometrySeed& seed() const { return seed_; }

 private:
  ImuOdometrySeed seed_{};
  msg::ImuOdometry odo_{};
  msg::ImuSample last_{};
  double t_s_ = 0.0;
  Mat6 P_pv_ = Mat6::Identity();
};

}  // namespace aware::tasks
