// Synthetic point sets for perception tests and benchmarks: planes, boxes, tunnels, sampled densely.
#pragma once

#include <random>
#include <vector>

#include "core/math.hpp"
#include "tasks/panorama/panorama.hpp"

namespace aware::tools {

using Points = std::vector<tasks::PointXYZ>;

// Points on the rectangle origin + s u + t v, s, t in [0, 1], spaced about `step` metres.
inline void add_rect(Points* pts, const Vec3& origin, const Vec3& u, const Vec3& v, double step) {
  const int nu = std::max(1, static_cast<int>(u.norm() / step));
  const int nv = std::max(1, static_cast<int>(v.norm() / step));
  for (int i = 0; i <= nu; ++i)
    for (int j = 0; j <= nv; ++j) {
      const Vec3 p = origin + u * (static_cast<double>(i) / nu) + v * (static_cast<double>(j) / nv);
      pts->push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
    }
}

// Axis-aligned box surface.
inline void add_box(Points* pts, const Vec3& lo, const Vec3& hi, double step) {
  const Vec3 d = hi - lo;
  const Vec3 ex(d.x(), 0, 0), ey(0, d.y(), 0), ez(0, 0, d.z());
  add_rect(pts, lo, ex, ey, step);
  add_rect(pts, lo + ez, ex, ey, step);
  add_rect(pts, lo, ex, ez, step);
  add_rect(pts, lo + ey, ex, ez, step);
  add_rect(pts, lo, ey, ez, step);
  add_rect(pts, lo + ex, ey, ez, step);
}

// Elliptic tunnel along x (semi-axes ry, rz), from x0 to x1.
inline void add_tunnel(Points* pts, double x0, double x1, double ry, double rz, double step) {
  const int nth = static_cast<int>(2 * kPi * std::max(ry, rz) / step);
  for (double x = x0; x <= x1; x += step)
    for (int i = 0; i < nth; ++i) {
      const double th = 2 * kPi * i / nth;
      pts->push_back({static_cast<float>(x), static_cast<float>(ry * std::cos(th)),
                      static_cast<float>(rz * std::sin(th))});
    }
}

// A random cluttered scene: a room with random boxes.
inline Points random_scene(std::uint64_t seed, double step = 0.08) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Points pts;
  const Vec3 half(8 + 4 * U(rng), 6 + 3 * U(rng), 2.5);
  add_rect(&pts, Vec3(-half.x(), -half.y(), -1.5), Vec3(2 * half.x(), 0, 0), Vec3(0, 2 * half.y(), 0), step * 2);
  add_rect(&pts, Vec3(half.x(), -half.y(), -1.5), Vec3(0, 2 * half.y(), 0), Vec3(0, 0, 4), step);
  add_rect(&pts, Vec3(-half.x(), half.y(), -1.5), Vec3(2 * half.x(), 0, 0), Vec3(0, 0, 4), step);
  for (int b = 0; b < 6; ++b) {
    const Vec3 c(U(rng) * (half.x() - 2), U(rng) * (half.y() - 2), -1.5);
    if (c.head<2>().norm() < 2.0) continue;
    add_box(&pts, c, c + Vec3(0.5 + std::abs(U(rng)), 0.5 + std::abs(U(rng)), 1.0 + 2 * std::abs(U(rng))), step);
  }
  return pts;
}

}  // namespace aware::tools
