// Fixed-size Eigen aliases. Only fixed sizes (or a fixed maximum) may be used in the cycle path.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aware {

using Vec2 = Eigen::Matrix<double, 2, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec4 = Eigen::Matrix<double, 4, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat2 = Eigen::Matrix<double, 2, 2>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat4 = Eigen::Matrix<double, 4, 4>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Quat = Eigen::Quaternion<double>;
using Iso3 = Eigen::Transform<double, 3, Eigen::Isometry>;

using Vec3f = Eigen::Matrix<float, 3, 1>;
using Mat3f = Eigen::Matrix<float, 3, 3>;

template <int R, int C>
using Mat = Eigen::Matrix<double, R, C>;
template <int R>
using Vec = Eigen::Matrix<double, R, 1>;

// A matrix whose size varies at run time up to compile-time maxima: storage is inline, never on the heap.
template <int MaxR, int MaxC>
using BoundedMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MaxR, MaxC>;
template <int MaxR>
using BoundedVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MaxR, 1>;

constexpr double kPi = 3.14159265358979323846;

// Wraps an angle to [-pi, pi).
// Slot of a 64-bit key in a table of 2^bits slots by Fibonacci hashing: the product's top bits
// depend on every key bit (its low bits would ignore the key's high fields, e.g. a voxel's z).
inline std::size_t hash_slot(std::uint64_t key, int bits) {
  return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - bits));
}

inline double wrap_angle_rad(double a_rad) {
  const double r = std::remainder(a_rad, 2.0 * kPi);  // in [-pi, pi]
  return r >= kPi ? r - 2.0 * kPi : r;
}

}  // namespace aware
