#include "tools/train/reward.hpp"

#include <algorithm>
#include <cmath>

#include "tools/eval/trajectory_eval.hpp"

namespace aware::tools::train {

double acc_kernel(const RewardConfig& c, double rte_m) {
  switch (c.rte_kernel) {
    case RteKernel::kLinear:
      return -c.rte_gain_1_m * rte_m;
    case RteKernel::kLog:
      return std::clamp(-std::log10(std::max(rte_m, 1e-6) / 0.01), -2.0, 2.0);
    case RteKernel::kExp:
      break;
  }
  return std::exp(-c.rte_gain_1_m * rte_m);
}

void RewardTracker::reset() {
  win_truth_.clear();
  win_est_.clear();
  yaw_rates_.clear();
  seen_.clear();
  last_acc_ = 0.0;
}

RewardParts RewardTracker::frame(bool have_estimate, const sim::StampedPose& truth, const sim::StampedPose& est,
                                 bool diverged, const std::vector<sim::StampedPose>* scan_truth,
                                 const std::vector<sim::LidarPoint>* scan_body, double scan_period_s,
                                 double yaw_rate_rad_s) {
  RewardParts r;
  // r_acc: local accuracy, independent of the drift accumulated before the window.
  if (have_estimate) {
    win_truth_.push_back(truth.p_world_m);
    win_est_.push_back(est.p_world_m);
    while (static_cast<int>(win_truth_.size()) > cfg_.rte_window_frames) {
      win_truth_.pop_front();
      win_est_.pop_front();
    }
    if (win_truth_.size() >= 3) {
      const std::vector<Eigen::Vector3d> x(win_est_.begin(), win_est_.end()), y(win_truth_.begin(), win_truth_.end());
      const eval::Alignment al = eval::umeyama(x, y);
      double sq = 0.0;
      for (std::size_t i = 0; i < x.size(); ++i) sq += (al.R * x[i] + al.t - y[i]).squaredNorm();
      r.rte_m = std::sqrt(sq / static_cast<double>(x.size()));
      last_acc_ = std::isfinite(r.rte_m) ? acc_kernel(cfg_, r.rte_m) : acc_kernel(cfg_, kLostRte_m);
    }
  }
  r.acc = diverged ? acc_kernel(cfg_, kLostRte_m) : last_acc_;
  // r_exp: the share of this scan's voxels that no earlier scan of the episode hit.
  if (scan_body != nullptr && scan_truth != nullptr && !scan_truth->empty() && !scan_body->empty()) {
    scan_voxels_.clear();
    const double inv = 1.0 / cfg_.voxel_m;
    const double n_truth = static_cast<double>(scan_truth->size() - 1);
    for (std::size_t i = 0; i < scan_body->size(); i += static_cast<std::size_t>(cfg_.point_stride)) {
      const auto& p = (*scan_body)[i];
      // The true pose at the point's own time (the scan is not deskewed).
      const double u = std::clamp(static_cast<double>(p.dt_s) / scan_period_s, 0.0, 1.0);
      const auto& T = (*scan_truth)[static_cast<std::size_t>(std::lround(u * n_truth))];
      const Eigen::Vector3d w = T.q_world_body * Eigen::Vector3d(p.x_m, p.y_m, p.z_m) + T.p_world_m;
      const auto kx = static_cast<std::int64_t>(std::floor(w.x() * inv));
      const auto ky = static_cast<std::int64_t>(std::floor(w.y() * inv));
      const auto kz = static_cast<std::int64_t>(std::floor(w.z() * inv));
      scan_voxels_.insert(((kx & 0x1FFFFF) << 42) | ((ky & 0x1FFFFF) << 21) | (kz & 0x1FFFFF));
    }
    std::size_t fresh = 0;
    for (const std::int64_t k : scan_voxels_) fresh += seen_.insert(k).second ? 1 : 0;
    const std::size_t total = cfg_.exp_per_scan ? scan_voxels_.size() : seen_.size();
    r.exp = total == 0 ? 0.0 : std::sqrt(static_cast<double>(fresh) / static_cast<double>(total));
  }
  // r_smooth: the variance of the yaw rate over the last k frames.
  yaw_rates_.push_back(std::isfinite(yaw_rate_rad_s) ? yaw_rate_rad_s : 0.0);
  while (static_cast<int>(yaw_rates_.size()) > cfg_.smooth_window_frames) yaw_rates_.pop_front();
  double m = 0.0;
  for (const double w : yaw_rates_) m += w;
  m /= static_cast<double>(yaw_rates_.size());
  double var = 0.0;
  for (const double w : yaw_rates_) var += (w - m) * (w - m);
  var /= static_cast<double>(yaw_rates_.size());
  r.smooth = std::exp(-var);
  r.total = cfg_.alpha_acc * r.acc + cfg_.alpha_exp * r.exp + cfg_.alpha_smooth * r.smooth;
  return r;
}

}  // namespace aware::tools::train
