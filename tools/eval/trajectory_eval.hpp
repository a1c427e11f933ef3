// Trajectory evaluation as evo computes it: associate estimate and ground truth by time, align the
// estimate with Umeyama's method (SE(3), no scale), and report the absolute position error (APE)
// statistics; the paper's drift rate (APE max over path length); relative translation error over
// a sliding window of travelled distance.
#pragma once

#include <string>
#include <vector>

#include "tools/sim/world.hpp"

namespace aware::eval {

using Trajectory = std::vector<sim::StampedPose>;

struct Alignment {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

struct ApeStats {
  std::size_t pairs = 0;
  double rmse_m = 0.0, mean_m = 0.0, median_m = 0.0, max_m = 0.0, std_m = 0.0;
  double path_length_m = 0.0, drift_rate_pct = 0.0;
  std::vector<double> errors_m;  // per associated pose, in time order
  Alignment alignment;
};

// Pairs of indices (est, gt) whose stamps differ by at most max_dt_s (nearest gt for each est).
std::vector<std::pair<std::size_t, std::size_t>> associate(const Trajectory& est, const Trajectory& gt, double max_dt_s);

// The rigid transform (R, t) minimising sum |R x_i + t - y_i|^2 (Umeyama 1991 without scale).
Alignment umeyama(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y);

// APE after alignment (align = false compares in the given frames). False with *error when fewer
// than three pairs associate.
bool ape(const Trajectory& est, const Trajectory& gt, bool align, ApeStats* out, std::string* error,
         double max_dt_s = 0.01);

// Relative translation error: for each pose, the error of the estimated displacement over the next
// `window_m` of ground-truth travel, compared after rotating into the ground truth's frame at the
// start; returns the RMSE (m) over all windows, 0 if none.
double relative_translation_rmse(const Trajectory& est, const Trajectory& gt, double window_m, double max_dt_s = 0.01);

}  // namespace aware::eval
