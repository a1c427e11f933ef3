#include "tools/sim/pilot.hpp"

#include <algorithm>
#include <cmath>

#include "tools/sim/lidar.hpp"

namespace aware::sim {

NearestIndex::NearestIndex(const Points& map, double cell_m) : cell_(cell_m) {
  for (const auto& p : map) {
    cells_[key(static_cast<int>(std::floor(p.x() / cell_)), static_cast<int>(std::floor(p.y() / cell_)),
               static_cast<int>(std::floor(p.z() / cell_)))]
        .push_back(p);
  }
}

std::int64_t NearestIndex::key(int x, int y, int z) const { return cell_key(x, y, z); }

double NearestIndex::nearest(const Eigen::Vector3d& p, double max_m, Eigen::Vector3d* point, double max_dz) const {
  const int cx = static_cast<int>(std::floor(p.x() / cell_)), cy = static_cast<int>(std::floor(p.y() / cell_)),
            cz = static_cast<int>(std::floor(p.z() / cell_));
  double best2 = max_m * max_m;
  const int rings = static_cast<int>(std::ceil(max_m / cell_));
  const Eigen::Vector3f pf = p.cast<float>();
  for (int r = 0; r <= rings; ++r) {
    // Shell r holds cells at Chebyshev distance r; nothing in it is closer than (r - 1) cells.
    if (r > 1 && (r - 1) * cell_ * (r - 1) * cell_ > best2) break;
    for (int dx = -r; dx <= r; ++dx)
      for (int dy = -r; dy <= r; ++dy)
        for (int dz = -r; dz <= r; ++dz) {
          if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;
          const auto it = cells_.find(key(cx + dx, cy + dy, cz + dz));
          if (it == cells_.end()) continue;
          for (const auto& q : it->second) {
            if (std::fabs(q.z() - pf.z()) > max_dz) continue;
            const double d2 = (q - pf).squaredNorm();
            if (d2 < best2) {
              best2 = d2;
              if (point) *point = q.cast<double>();
            }
          }
        }
  }
  return std::sqrt(best2);
}

ExpertPilot::ExpertPilot(const Path& path, const PilotConfig& config) : path_(path), cfg_(config), rng_(config.seed) {
  arc_.assign(path_.size(), 0.0);
  for (std::size_t i = 1; i < path_.size(); ++i) arc_[i] = arc_[i - 1] + (path_[i] - path_[i - 1]).norm();
}

Eigen::Vector3d ExpertPilot::at(double s) const {
  if (path_.empty()) return Eigen::Vector3d::Zero();
  if (s <= 0.0) return path_.front();
  if (s >= arc_.back()) return path_.back();
  const auto it = std::upper_bound(arc_.begin(), arc_.end(), s);
  const auto i = static_cast<std::size_t>(it - arc_.begin());
  const double t = (s - arc_[i - 1]) / std::max(1e-9, arc_[i] - arc_[i - 1]);
  return path_[i - 1] + t * (path_[i] - path_[i - 1]);
}

StickCommand ExpertPilot::command(const Eigen::Vector3d& p, double dt_s) {
  StickCommand out;
  if (path_.size() < 2) {
    out.finished = true;
    return out;
  }
  // Progress: the nearest point on the next few segments (the path never jumps backwards).
  double best = 1e300;
  std::size_t best_seg = seg_;
  for (std::size_t i = seg_; i + 1 < path_.size() && i < seg_ + 20; ++i) {
    const Eigen::Vector3d a = path_[i], d = path_[i + 1] - a;
    const double t = std::clamp((p - a).dot(d) / std::max(1e-9, d.squaredNorm()), 0.0, 1.0);
    const double dist = (a + t * d - p).squaredNorm();
    if (dist < best) {
      best = dist;
      best_seg = i;
      s_ = std::max(s_, arc_[i] + t * d.norm());
    }
  }
  seg_ = best_seg;
  const double remaining = arc_.back() - s_;
  Eigen::Vector3d desired = Eigen::Vector3d::Zero();
  if (remaining < 0.3) {
    out.finished = true;
  } else {
    // Cruise speed wanders smoothly between the limits and drops in turns, as a pilot's would.
    const double u = 0.5 + 0.5 * std::sin(s_ / cfg_.speed_scale_m + static_cast<double>(cfg_.seed % 97));
    double speed = cfg_.speed_min_mps + (cfg_.speed_max_mps - cfg_.speed_min_mps) * u;
    const Eigen::Vector3d ahead = at(s_ + cfg_.lookahead_m), far = at(s_ + 2 * cfg_.lookahead_m);
    const Eigen::Vector3d d1 = (ahead - at(s_)).normalized(), d2 = (far - ahead).normalized();
    const double turn = std::acos(std::clamp(d1.dot(d2), -1.0, 1.0));
    speed *= std::clamp(1.0 - 0.6 * turn, 0.4, 1.0);
    speed = std::min(speed, remaining);  // slow down to a stop at the end
    desired = (ahead - p).normalized() * speed;
    desired += cfg_.tremor_mps * Eigen::Vector3d(n01_(rng_), n01_(rng_), 0.3 * n01_(rng_));
  }
  const double a = 1.0 - std::exp(-dt_s / cfg_.smoothing_s);
  smoothed_ += a * (desired - smoothed_);
  out.v_world_mps = smoothed_;
  return out;
}

PilotPlan ExpertPilot::plan(const Path& path, const PilotConfig& config, double duration_s, double max_s) {
  PilotPlan out;
  if (path.size() < 2) return out;
  ExpertPilot twin(path, config);
  constexpr double kStick_s = 0.02;  // the pilot's command period in the flights
  Eigen::Vector3d p = path.front();
  const long steps = static_cast<long>(std::ceil(std::max(duration_s, max_s) / kStick_s));
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * kStick_s;
    const StickCommand c = twin.command(p, kStick_s);
    if (t < duration_s) out.progress_m = twin.progress_m();
    if (c.finished) {
      out.time_to_end_s = t;
      break;
    }
    p += c.v_world_mps * kStick_s;
  }
  if (out.time_to_end_s >= 0.0 && out.time_to_end_s <= duration_s) out.progress_m = twin.path_length_m();
  return out;
}

StickCommand WallPushPilot::command(const Eigen::Vector3d& p, double dt_s) {
  StickCommand out;
  Eigen::Vector3d wall;
  Eigen::Vector3d desired = Eigen::Vector3d::Zero();
  if (map_.nearest(p, 20.0, &wall, 0.5) < 20.0) {
    Eigen::Vector3d d = wall - p;
    d.z() = 0.0;  // push sideways, toward the wall, not into the floor
    if (d.norm() > 1e-6) desired = d.normalized() * speed_;
  }
  smoothed_ += (1.0 - std::exp(-dt_s / 0.3)) * (desired - smoothed_);
  out.v_world_mps = smoothed_;
  return out;
}

}  // namespace aware::sim
