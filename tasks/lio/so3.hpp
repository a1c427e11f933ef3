// Rotations as rotation vectors (the LIO's error state and its IMU-rate odometry).
#pragma once

#include <algorithm>
#include <cmath>

#include "core/math.hpp"

namespace aware::tasks::lio_detail {

inline Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Rodrigues: exp of the rotation vector w.
inline Mat3 so3_exp(const Vec3& w) {
  const double th = w.norm();
  const Mat3 K = skew(w);
  if (th < 1e-8) return Mat3::Identity() + K;
  return Mat3::Identity() + (std::sin(th) / th) * K + ((1.0 - std::cos(th)) / (th * th)) * K * K;
}

inline Vec3 so3_log(const Mat3& R) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  const double th = std::acos(c);
  const Vec3 v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  if (th < 1e-8) return 0.5 * v;
  return (th / (2.0 * std::sin(th))) * v;
}

}  // namespace aware::tasks::lio_detail
