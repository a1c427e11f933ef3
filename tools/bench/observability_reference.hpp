// Brute-force reference of the observability sweep: for every candidate a virtual scan is
// re-simulated from the panorama (every pixel tested against the turned field of view) and its
// FIM summed directly. O(K * H * W); for tests and the speed-up figure of `aware bench perception`.
#pragma once

#include <array>
#include <cmath>

#include "tasks/observability/observability.hpp"
#include "tasks/panorama/panorama.hpp"

namespace aware::tools {

template <class Pano, class Sweep, std::size_t K>
void bruteforce_sweep(const Pano& pano, const Sweep& sweep, std::array<double, K>* out) {
  static_assert(Sweep::kCandidates == static_cast<int>(K), "one result per candidate");
  using Grid = typename Pano::Grid;
  constexpr int H = Grid::kRows, W = Grid::kCols;
  const double inv_l = 1.0 / sweep.config().rotation_scale_m;
  for (int k = 0; k < static_cast<int>(K); ++k) {
    const double psi = Sweep::candidate_yaw(k);
    tasks::InfoVec fim = tasks::InfoVec::Zero();
    for (int r = 0; r < H; ++r) {
      const double w = sweep.half_width(r);
      if (w < 0.0) continue;
      const double weight = std::cos(Grid::elevation_of_row(r));
      for (int c = 0; c < W; ++c) {
        if (!pano.has_normal(r, c)) continue;
        if (w < kPi && std::abs(wrap_angle_rad(Grid::azimuth_of_col(c) - psi)) > w) continue;
        fim += tasks::info_of(pano.point(r, c), pano.normal(r, c), inv_l, weight);
      }
    }
    (*out)[static_cast<std::size_t>(k)] = tasks::a_optimality(fim, sweep.config().regularisation);
  }
}

}  // namespace aware::tools
