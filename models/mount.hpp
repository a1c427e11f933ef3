// How the sensors sit on the vehicle, as the user states it: the LiDAR's extrinsic (rotation as
// roll, pitch, yaw in degrees, applied z-y-x like a vehicle attitude; translation in metres, body
// frame: x forward, y left, z up), its time offset, and the IMU's orientation. One typed
// configuration for the SIL, the HIL and the flight board (key = value, the same keys everywhere).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/math.hpp"

namespace aware::models {

struct SensorMount {
  double lidar_rpy_deg[3] = {0.0, 0.0, 0.0};  // R_body_lidar; pitch > 0 tilts the boresight down
  double lidar_xyz_m[3] = {0.0, 0.0, 0.0};    // the LiDAR's origin in the body frame
  double lidar_time_offset_s = 0.0;           // true time of a scan = its stamp + this
  double imu_rpy_deg[3] = {0.0, 0.0, 0.0};    // R_body_imu (the IMU at the body origin)
  // What the LIO refines online from these starting values (estimate_calibration = rotation,time).
  bool estimate_rotation = false, estimate_translation = false, estimate_time_offset = false;
  bool estimates_calibration() const { return estimate_rotation || estimate_translation || estimate_time_offset; }

  bool is_identity() const {
    for (int i = 0; i < 3; ++i)
      if (lidar_rpy_deg[i] != 0.0 || lidar_xyz_m[i] != 0.0 || imu_rpy_deg[i] != 0.0) return false;
    return lidar_time_offset_s == 0.0;
  }
};

// Rotation from roll, pitch, yaw (degrees): Rz(yaw) Ry(pitch) Rx(roll). A positive pitch about the
// body y axis (left) turns x toward -z: the boresight looks down.
inline Mat3 rotation_from_rpy_deg(const double rpy_deg[3]) {
  const double k = kPi / 180.0;
  return (Eigen::AngleAxisd(rpy_deg[2] * k, Vec3::UnitZ()) * Eigen::AngleAxisd(rpy_deg[1] * k, Vec3::UnitY()) *
          Eigen::AngleAxisd(rpy_deg[0] * k, Vec3::UnitX()))
      .toRotationMatrix();
}
inline Mat3 R_body_lidar(const SensorMount& m) { return rotation_from_rpy_deg(m.lidar_rpy_deg); }
inline Vec3 t_body_lidar_m(const SensorMount& m) { return Vec3(m.lidar_xyz_m[0], m.lidar_xyz_m[1], m.lidar_xyz_m[2]); }
inline Mat3 R_body_imu(const SensorMount& m) { return rotation_from_rpy_deg(m.imu_rpy_deg); }

namespace mount_detail {
// "a,b,c" -> three finite numbers within +-limit.
inline bool parse3(const char* v, double limit, double out[3]) {
  const char* p = v;
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    const double x = std::strtod(p, &end);
    if (end == p || !std::isfinite(x) || std::fabs(x) > limit) return false;
    out[i] = x;
    p = end;
    if (i < 2) {
      if (*p != ',') return false;
      ++p;
    }
  }
  return *p == '\0';
}
}  // namespace mount_detail

// The mount's keys; false for a key that is not one of them.
inline bool is_mount_key(const char* key) {
  for (const char* k : {"lidar_rpy_deg", "lidar_xyz_m", "lidar_time_offset_ms", "imu_rpy_deg", "estimate_calibration"})
    if (std::strcmp(key, k) == 0) return true;
  return false;
}

// Sets one key from its text; false with a one-line reason in why.
inline bool set_mount_key(SensorMount* m, const char* key, const char* value, char* why, std::size_t why_len) {
  double v3[3];
  if (std::strcmp(key, "lidar_rpy_deg") == 0 || std::strcmp(key, "imu_rpy_deg") == 0) {
    if (!mount_detail::parse3(value, 180.0, v3)) {
      std::snprintf(why, why_len, "%s must be three angles in degrees within +-180, 'roll,pitch,yaw', got '%s'", key,
                    value);
      return false;
    }
    double* dst = key[0] == 'l' ? m->lidar_rpy_deg : m->imu_rpy_deg;
    for (int i = 0; i < 3; ++i) dst[i] = v3[i];
    return true;
  }
  if (std::strcmp(key, "lidar_xyz_m") == 0) {
    if (!mount_detail::parse3(value, 2.0, v3)) {
      std::snprintf(why, why_len, "lidar_xyz_m must be three lengths in metres within +-2, 'x,y,z', got '%s'", value);
      return false;
    }
    for (int i = 0; i < 3; ++i) m->lidar_xyz_m[i] = v3[i];
    return true;
  }
  if (std::strcmp(key, "lidar_time_offset_ms") == 0) {
    char* end = nullptr;
    const double ms = std::strtod(value, &end);
    if (end == value || *end != '\0' || !std::isfinite(ms) || std::fabs(ms) > 100.0) {
      std::snprintf(why, why_len, "lidar_time_offset_ms must be milliseconds within +-100, got '%s'", value);
      return false;
    }
    m->lidar_time_offset_s = ms * 1e-3;
    return true;
  }
  if (std::strcmp(key, "estimate_calibration") == 0) {
    // "off" or a comma list of rotation, translation, time.
    bool r = false, t = false, d = false;
    if (std::strcmp(value, "off") != 0) {
      const char* p = value;
      for (;;) {
        const char* e = std::strchr(p, ',');
        const std::size_t n = e ? static_cast<std::size_t>(e - p) : std::strlen(p);
        if (n == 8 && std::strncmp(p, "rotation", n) == 0) {
          r = true;
        } else if (n == 11 && std::strncmp(p, "translation", n) == 0) {
          t = true;
        } else if (n == 4 && std::strncmp(p, "time", n) == 0) {
          d = true;
        } else {
          std::snprintf(why, why_len,
                        "estimate_calibration must be 'off' or a list of rotation, translation, time, got '%s'", value);
          return false;
        }
        if (!e) break;
        p = e + 1;
      }
    }
    m->estimate_rotation = r;
    m->estimate_translation = t;
    m->estimate_time_offset = d;
    return true;
  }
  std::snprintf(why, why_len,
                "unknown mount key '%s' (lidar_rpy_deg, lidar_xyz_m, lidar_time_offset_ms, imu_rpy_deg, "
                "estimate_calibration)",
                key);
  return false;
}

// The estimate_calibration value: "off" or the list of what is refined.
struct CalibrationList {
  char text[32];
  const char* c_str() const { return text; }
};
inline CalibrationList calibration_list(const SensorMount& m) {
  CalibrationList l{};
  const char* parts[3] = {m.estimate_rotation ? "rotation" : nullptr, m.estimate_translation ? "translation" : nullptr,
                          m.estimate_time_offset ? "time" : nullptr};
  std::size_t n = 0;
  for (const char* p : parts) {
    if (p == nullptr) continue;
    n += static_cast<std::size_t>(std::snprintf(l.text + n, sizeof l.text - n, "%s%s", n > 0 ? "," : "", p));
  }
  if (n == 0) std::snprintf(l.text, sizeof l.text, "off");
  return l;
}

// Roll, pitch, yaw (degrees, z-y-x) of a rotation: the inverse of rotation_from_rpy_deg.
inline void rpy_deg_from_rotation(const Mat3& R, double rpy_deg[3]) {
  const double deg = kPi / 180.0;
  rpy_deg[0] = std::atan2(R(2, 1), R(2, 2)) / deg;
  rpy_deg[1] = std::asin(std::fmax(-1.0, std::fmin(1.0, -R(2, 0)))) / deg;
  rpy_deg[2] = std::atan2(R(1, 0), R(0, 0)) / deg;
}

// The mount as configuration lines (the keys above), for --print-config and start-up echoes.
inline int format_mount(const SensorMount& m, char* out, std::size_t len) {
  return std::snprintf(out, len,
                       "lidar_rpy_deg = %g,%g,%g\nlidar_xyz_m = %g,%g,%g\nlidar_time_offset_ms = %g\n"
                       "imu_rpy_deg = %g,%g,%g\nestimate_calibration = %s\n",
                       m.lidar_rpy_deg[0], m.lidar_rpy_deg[1], m.lidar_rpy_deg[2], m.lidar_xyz_m[0], m.lidar_xyz_m[1],
                       m.lidar_xyz_m[2], m.lidar_time_offset_s * 1e3, m.imu_rpy_deg[0], m.imu_rpy_deg[1],
                       m.imu_rpy_deg[2], calibration_list(m).c_str());
}

}  // namespace aware::models
