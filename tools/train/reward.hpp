// The training reward (paper, "Reward Design"): r = a1 r_acc + a2 r_exp + a3 r_smooth, one value
// per LiDAR frame of the flight.
//   r_acc    = exp(-300 RTE): RTE is the RMS position error of the estimate after Umeyama
//              alignment (SE(3)) with the ground truth over a sliding window of recent frames;
//   r_exp    = sqrt(N_new / N_total): design choice, the paper leaves N_total open: the voxels the
//              current scan hits, N_new those no scan of the episode had hit before (so the term
//              stays in [0, 1] through a whole episode instead of fading as the map grows);
//   r_smooth = exp(-Var(yaw rate)) over a sliding window.
// The weights a1..a3 are not in the paper; ours are RewardConfig's defaults.
#pragma once

#include <cstdint>
#include <deque>
#include <unordered_set>
#include <vector>

#include <Eigen/Geometry>

#include "tools/sim/lidar.hpp"
#include "tools/sim/world.hpp"

namespace aware::tools::train {

struct RewardConfig {
  double alpha_acc = 1.0, alpha_exp = 0.3, alpha_smooth = 0.3;
  int rte_window_frames = 20;     // 2 s at 10 Hz
  double rte_gain_1_m = 300.0;    // the paper's kernel
  int smooth_window_frames = 10;  // k
  double voxel_m = 0.5;
  int point_stride = 4;           // every k-th return counts for exploration
};

struct RewardParts {
  double acc = 0.0, exp = 0.0, smooth = 0.0, total = 0.0;
  double rte_m = 0.0;
};

class RewardTracker {
 public:
  explicit RewardTracker(const RewardConfig& c = {}) : cfg_(c) {}
  void reset();
  // One frame: the estimate and truth at the last processed scan (when there is a new one), the
  // scan just rendered (sensor = body frame, per-point times) with the true poses through it, and
  // the true yaw rate. Either scan pointer may be null (no exploration term).
  RewardParts frame(bool have_estimate, const sim::StampedPose& truth, const sim::StampedPose& est, bool diverged,
                    const std::vector<sim::StampedPose>* scan_truth, const std::vector<sim::LidarPoint>* scan_body,
                    double scan_period_s, double yaw_rate_rad_s);
  const RewardConfig& config() const { return cfg_; }

 private:
  RewardConfig cfg_;
  std::deque<Eigen::Vector3d> win_truth_, win_est_;
  std::deque<double> yaw_rates_;
  std::unordered_set<std::int64_t> seen_;
  std::unordered_set<std::int64_t> scan_voxels_;
  double last_acc_ = 0.0;
};

}  // namespace aware::tools::train
