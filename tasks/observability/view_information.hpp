// Part of the observability task (included by observability.hpp). What the LIO's registration got
// from each direction, remembered per world azimuth: the scoring alternative to the panorama's
// normals (ObservabilityConfig::lio_view_information). A panorama pixel of 1 degree gets no normal
// on a surface smaller than a few pixels (a tunnel's ceiling lights, 0.2 m faces that fix the
// position along the axis), while the LIO fits planes to its own map at 0.5 m and registers every
// matched point. So each registered scan's matched points and their planes' normals fill the FIM
// rows J = [(p x n)' / L, n'] of the columns the field of view covered; a column keeps what it got
// the last time the sensor looked there, until memory_s passes (then it is unknown again), and a
// column never seen is unknown (the sweep's prior).
//
// Columns are indexed by world azimuth and the rows kept in world axes: every column's
// information is in the same frame, and the A-optimality trace (and the isotropic rotation prior
// and regularisation) does not change when the whole FIM is rotated, so nothing is rotated when
// the vehicle turns; the lever arms p are those at capture (the translation since is not applied).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/math.hpp"
#include "tasks/observability/observability.hpp"

namespace aware::tasks {

template <int W>
class ViewInformation {
 public:
  // half_width_rad: the field of view's azimuth half-width (the sweep's widest row);
  // fov_weight: the panorama's solid-angle weight of one field of view (sum of cos(elevation) over
  // its pixels), so that a scan whose every point matched carries the same total weight as a view
  // of surfaces in the panorama and lambda_obs keeps its scale.
  void configure(double half_width_rad, double fov_weight, double rotation_scale_m, double memory_s) {
    half_width_rad_ = half_width_rad;
    fov_weight_ = fov_weight;
    inv_l_ = 1.0 / rotation_scale_m;
    memory_s_ = memory_s;
    forget();
  }
  void forget() {
    for (auto& v : info_) v.setZero();
    seen_s_.fill(-1.0);
    any_ = false;
  }

  void add_scan(const msg::RegistrationPlanes& s) {
    if (s.n == 0 || s.p_body == nullptr || s.n_world == nullptr || s.ok == nullptr) return;
    for (auto& v : scratch_) v.setZero();
    const double w = fov_weight_ / static_cast<double>(s.n);
    for (std::size_t i = 0; i < s.n; ++i) {
      if (!s.ok[i]) continue;
      const Vec3 p = s.R_world_body * s.p_body[i].cast<double>();
      const Vec3 n = s.n_world[i].cast<double>();
      if (!p.allFinite() || !n.allFinite()) continue;
      scratch_[static_cast<std::size_t>(col_of(std::atan2(p.y(), p.x())))] += info_of(p, n, inv_l_, w);
    }
    const double yaw = yaw_of(s.R_world_body);
    for (int c = 0; c < W; ++c) {
      if (std::fabs(wrap_angle_rad(azimuth_of(c) - yaw)) > half_width_rad_) continue;
      info_[static_cast<std::size_t>(c)] = scratch_[static_cast<std::size_t>(c)];
      seen_s_[static_cast<std::size_t>(c)] = s.stamp_s;
    }
    any_ = true;
  }

  // The columns in the body frame of attitude R_world_body at time now_s.
  void body_columns(const Mat3& R_world_body, double now_s, ViewColumns<W>* out) const {
    out->valid = any_;
    const double yaw = yaw_of(R_world_body);
    for (int c = 0; c < W; ++c) {
      const auto wc = static_cast<std::size_t>(col_of(wrap_angle_rad(yaw + azimuth_of(c))));
      const double seen = seen_s_[wc];
      const bool known = seen >= 0.0 && now_s - seen <= memory_s_;
      out->known[static_cast<std::size_t>(c)] = known ? 1 : 0;
      if (known) out->info[static_cast<std::size_t>(c)] = info_[wc];
      else out->info[static_cast<std::size_t>(c)].setZero();
    }
  }

  static double azimuth_of(int c) { return -kPi + (c + 0.5) * (2.0 * kPi / W); }
  static int col_of(double az) {
    int c = static_cast<int>(std::floor((az + kPi) / (2.0 * kPi) * W));
    return c < 0 ? 0 : (c >= W ? W - 1 : c);
  }

 private:
  static double yaw_of(const Mat3& R) { return std::atan2(R(1, 0), R(0, 0)); }

  double half_width_rad_ = 0.6;
  double fov_weight_ = 1.0;
  double inv_l_ = 0.1;
  double memory_s_ = 10.0;
  bool any_ = false;
  std::array<InfoVec, W> info_{};
  std::array<InfoVec, W> scratch_{};
  std::array<double, W> seen_s_{};
};

}  // namespace aware::tasks
