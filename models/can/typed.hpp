// Typed views of the message set (models/can/messages.hpp): SI units in, frames' bytes out.
// Each encode returns false (nothing written) for a non-finite value; each decode returns
// kCorrupt for a wrong length.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "models/can/messages.hpp"
#include "models/messages.hpp"

namespace aware::models::can {

struct HeartbeatMsg {
  std::uint8_t node_id = 0, state = 0, seq = 0;
  std::uint32_t uptime_ms = 0;
};
struct SetpointMsg {
  double p[3]{}, v[3]{}, a[3]{};
  double yaw_rad = 0, yaw_rate_rad_s = 0;
  bool valid = false, hold = false;
  std::uint8_t seq = 0;
};
struct ImuMsg {
  std::uint64_t stamp_us = 0;
  double gyro_rad_s[3]{}, accel_m_s2[3]{};
  std::uint8_t seq = 0;
};
struct PilotMsg {
  double v_m_s[3]{};
  double yaw_rate_rad_s = 0;
  std::uint8_t mode = 0, seq = 0;
};
struct StatusMsg {
  std::uint8_t exec_mode = 0, safe_action = 0, lio_phase = 0, flags = 0;
  std::uint32_t deadline_misses = 0, frames = 0, inputs_rejected = 0;
  std::uint8_t hold_reason = 0;  // msg::HoldReason: why the corridor stopped the pilot's push
  std::uint8_t lio_resets = 0;   // the odometry's in-flight re-initialisations, modulo 256
};
inline constexpr std::uint8_t kStatusOdometryValid = 1, kStatusPolicyLoaded = 2, kStatusPilotStale = 4,
                              kStatusImuStale = 8, kStatusLidarStale = 16, kStatusCorridorViolated = 32,
                              kStatusPushRefused = 64, kStatusPushUnseen = 128;
struct EstimateMsg {
  std::uint64_t stamp_us = 0;
  double p[3]{};
  double q_xyzw[4]{0, 0, 0, 1};
  std::uint8_t seq = 0;
};
struct OdometryMsg {
  std::uint64_t stamp_us = 0;  // the newest IMU sample in it (the rig's clock)
  double p[3]{};
  double q_xyzw[4]{0, 0, 0, 1};
  double v[3]{}, w[3]{};       // world-frame velocity, body-frame angular rate
  double pos_sigma[3]{}, rot_sigma[3]{}, vel_sigma[3]{};
  std::uint16_t latency_us = 0;  // from that sample's stamp to the frame's send
  std::uint8_t quality = 0, reset_counter = 0, seq = 0;
};
struct TimingMsg {
  std::uint32_t frame_us = 0, decision_us = 0, lio_us = 0;
  std::uint16_t overruns = 0, seq = 0;
};

// An attitude as a quaternion with w >= 0 (x, y, z, w): the sign the 16-bit fields carry.
inline void quat_xyzw_of(const Mat3& R_world_body, double* q_xyzw) {
  const Eigen::Quaterniond q(R_world_body);
  const double sgn = q.w() < 0 ? -1.0 : 1.0;
  q_xyzw[0] = sgn * q.x();
  q_xyzw[1] = sgn * q.y();
  q_xyzw[2] = sgn * q.z();
  q_xyzw[3] = sgn * q.w();
}

// ODOMETRY from the odometry at IMU rate (stamp_us: its stamp on the sender's sensor clock). The
// covariances' diagonal as sigmas.
inline OdometryMsg odometry_msg(const msg::ImuOdometry& o, std::uint64_t stamp_us, std::int64_t latency_us,
                                std::uint8_t seq) {
  OdometryMsg m;
  m.stamp_us = stamp_us;
  quat_xyzw_of(o.R_world_body, m.q_xyzw);
  for (int i = 0; i < 3; ++i) {
    m.p[i] = o.p_world_m[i];
    m.v[i] = o.v_world_m_s[i];
    m.w[i] = o.w_body_rad_s[i];
    m.rot_sigma[i] = std::sqrt(std::max(0.0, o.pose_covariance(i, i)));
    m.pos_sigma[i] = std::sqrt(std::max(0.0, o.pose_covariance(3 + i, 3 + i)));
    m.vel_sigma[i] = std::sqrt(std::max(0.0, o.velocity_covariance(i, i)));
  }
  m.latency_us = static_cast<std::uint16_t>(std::clamp<std::int64_t>(latency_us, 0, 65535));
  m.quality = o.quality;
  m.reset_counter = static_cast<std::uint8_t>(o.reset_counter & 0xffu);
  m.seq = seq;
  return m;
}

inline bool encode(const HeartbeatMsg& m, std::uint8_t* d) {
  const double v[] = {double(m.node_id), double(m.state), double(m.seq), double(m.uptime_ms)};
  return encode(kHeartbeat, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, HeartbeatMsg* m) {
  double v[4];
  const Status st = decode(kHeartbeat, d, n, v);
  if (st != Status::kOk) return st;
  *m = {static_cast<std::uint8_t>(v[0]), static_cast<std::uint8_t>(v[1]), static_cast<std::uint8_t>(v[2]),
        static_cast<std::uint32_t>(v[3])};
  return Status::kOk;
}

inline bool encode(const SetpointMsg& m, std::uint8_t* d) {
  const double v[] = {m.p[0], m.p[1], m.p[2], m.v[0], m.v[1], m.v[2], m.a[0], m.a[1], m.a[2],
                      m.yaw_rad, m.yaw_rate_rad_s, m.valid ? 1.0 : 0.0, m.hold ? 1.0 : 0.0, double(m.seq)};
  return encode(kSetpoint, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, SetpointMsg* m) {
  double v[14];
  const Status st = decode(kSetpoint, d, n, v);
  if (st != Status::kOk) return st;
  for (int i = 0; i < 3; ++i) {
    m->p[i] = v[i];
    m->v[i] = v[3 + i];
    m->a[i] = v[6 + i];
  }
  m->yaw_rad = v[9];
  m->yaw_rate_rad_s = v[10];
  m->valid = v[11] != 0;
  m->hold = v[12] != 0;
  m->seq = static_cast<std::uint8_t>(v[13]);
  return Status::kOk;
}

inline bool encode(const ImuMsg& m, std::uint8_t* d) {
  const double v[] = {double(m.stamp_us), m.gyro_rad_s[0], m.gyro_rad_s[1], m.gyro_rad_s[2],
                      m.accel_m_s2[0], m.accel_m_s2[1], m.accel_m_s2[2], double(m.seq)};
  return encode(kImu, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, ImuMsg* m) {
  double v[8];
  const Status st = decode(kImu, d, n, v);
  if (st != Status::kOk) return st;
  m->stamp_us = static_cast<std::uint64_t>(v[0]);
  for (int i = 0; i < 3; ++i) {
    m->gyro_rad_s[i] = v[1 + i];
    m->accel_m_s2[i] = v[4 + i];
  }
  m->seq = static_cast<std::uint8_t>(v[7]);
  return Status::kOk;
}

inline bool encode(const PilotMsg& m, std::uint8_t* d) {
  const double v[] = {m.v_m_s[0], m.v_m_s[1], m.v_m_s[2], m.yaw_rate_rad_s, double(m.mode), double(m.seq)};
  return encode(kPilot, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, PilotMsg* m) {
  double v[6];
  const Status st = decode(kPilot, d, n, v);
  if (st != Status::kOk) return st;
  for (int i = 0; i < 3; ++i) m->v_m_s[i] = v[i];
  m->yaw_rate_rad_s = v[3];
  m->mode = static_cast<std::uint8_t>(v[4]);
  m->seq = static_cast<std::uint8_t>(v[5]);
  return Status::kOk;
}

inline bool encode(const StatusMsg& m, std::uint8_t* d) {
  const double v[] = {double(m.exec_mode), double(m.safe_action), double(m.lio_phase), double(m.flags),
                      double(m.deadline_misses), double(m.frames), double(m.inputs_rejected), double(m.hold_reason),
                      double(m.lio_resets)};
  return encode(kStatus, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, StatusMsg* m) {
  double v[9];
  const Status st = decode(kStatus, d, n, v);
  if (st != Status::kOk) return st;
  *m = {static_cast<std::uint8_t>(v[0]), static_cast<std::uint8_t>(v[1]), static_cast<std::uint8_t>(v[2]),
        static_cast<std::uint8_t>(v[3]), static_cast<std::uint32_t>(v[4]), static_cast<std::uint32_t>(v[5]),
        static_cast<std::uint32_t>(v[6]), static_cast<std::uint8_t>(v[7]), static_cast<std::uint8_t>(v[8])};
  return Status::kOk;
}

inline bool encode(const EstimateMsg& m, std::uint8_t* d) {
  const double v[] = {double(m.stamp_us), m.p[0], m.p[1], m.p[2], m.q_xyzw[0], m.q_xyzw[1], m.q_xyzw[2], m.q_xyzw[3],
                      double(m.seq)};
  return encode(kEstimate, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, EstimateMsg* m) {
  double v[9];
  const Status st = decode(kEstimate, d, n, v);
  if (st != Status::kOk) return st;
  m->stamp_us = static_cast<std::uint64_t>(v[0]);
  for (int i = 0; i < 3; ++i) m->p[i] = v[1 + i];
  for (int i = 0; i < 4; ++i) m->q_xyzw[i] = v[4 + i];
  m->seq = static_cast<std::uint8_t>(v[8]);
  return Status::kOk;
}

inline bool encode(const OdometryMsg& m, std::uint8_t* d) {
  double v[27];
  v[0] = double(m.stamp_us);
  for (int i = 0; i < 3; ++i) {
    v[1 + i] = m.p[i];
    v[8 + i] = m.v[i];
    v[11 + i] = m.w[i];
    v[14 + i] = m.pos_sigma[i];
    v[17 + i] = m.rot_sigma[i];
    v[20 + i] = m.vel_sigma[i];
  }
  for (int i = 0; i < 4; ++i) v[4 + i] = m.q_xyzw[i];
  v[23] = m.latency_us;
  v[24] = m.quality;
  v[25] = m.reset_counter;
  v[26] = m.seq;
  return encode(kOdometry, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, OdometryMsg* m) {
  double v[27];
  const Status st = decode(kOdometry, d, n, v);
  if (st != Status::kOk) return st;
  m->stamp_us = static_cast<std::uint64_t>(v[0]);
  for (int i = 0; i < 3; ++i) {
    m->p[i] = v[1 + i];
    m->v[i] = v[8 + i];
    m->w[i] = v[11 + i];
    m->pos_sigma[i] = v[14 + i];
    m->rot_sigma[i] = v[17 + i];
    m->vel_sigma[i] = v[20 + i];
  }
  for (int i = 0; i < 4; ++i) m->q_xyzw[i] = v[4 + i];
  m->latency_us = static_cast<std::uint16_t>(v[23]);
  m->quality = static_cast<std::uint8_t>(v[24]);
  m->reset_counter = static_cast<std::uint8_t>(v[25]);
  m->seq = static_cast<std::uint8_t>(v[26]);
  return Status::kOk;
}

inline bool encode(const TimingMsg& m, std::uint8_t* d) {
  const double v[] = {double(m.frame_us), double(m.decision_us), double(m.lio_us), double(m.overruns), double(m.seq)};
  return encode(kTiming, v, d);
}
inline Status decode(const std::uint8_t* d, std::size_t n, TimingMsg* m) {
  double v[5];
  const Status st = decode(kTiming, d, n, v);
  if (st != Status::kOk) return st;
  *m = {static_cast<std::uint32_t>(v[0]), static_cast<std::uint32_t>(v[1]), static_cast<std::uint32_t>(v[2]),
        static_cast<std::uint16_t>(v[3]), static_cast<std::uint16_t>(v[4])};
  return Status::kOk;
}

}  // namespace aware::models::can
