// The training reward (paper, "Reward Design"): r = a1 r_acc + a2 r_exp + a3 r_smooth, one value
// per LiDAR frame of the flight.
//   r_acc    = a kernel of the RTE, the RMS position error of the estimate after Umeyama alignment
//              (SE(3)) with the ground truth over a sliding window of recent frames. Ours:
//              -log10(RTE / 1 cm) clipped to [-2, 2] over 5 s: a doubling of the drift costs the
//              same at any size, so it orders flights of centimetres and of metres alike. The
//              paper's exp(-300 RTE) over 2 s is near 0 once a flight drifts a few cm and could not
//              order the drifting ones (measured with `aware bench reward`: README, The policy);
//   r_exp    = sqrt(N_new / N_total): N_new the voxels of this scan that no scan of the episode had
//              hit before, N_total the voxels observed so far in the episode (the paper's; the term
//              fades as the map grows), or those this scan hits (exp_per_scan: it stays in [0, 1]);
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

// How r_acc maps the window's RTE: exp(-gain RTE) (the paper's, gain 300), -gain RTE (linear),
// or -log10(RTE / 1 cm) clipped to [-2, 2] (a drift that doubles costs the same at any size).
enum class RteKernel { kExp, kLinear, kLog };

struct RewardConfig {
  double alpha_acc = 1.0, alpha_exp = 0.3, alpha_smooth = 0.3;
  int rte_window_frames = 50;     // 5 s at 10 Hz
  RteKernel rte_kernel = RteKernel::kLog;
  double rte_gain_1_m = 300.0;    // exp and linear kernels (the paper's exp: 300)
  int smooth_window_frames = 10;  // k
  double voxel_m = 0.5;
  bool exp_per_scan = false;      // N_total: this scan's voxels instead of all observed
  int point_stride = 4;           // every k-th return counts for exploration
};

struct RewardParts {
  double acc = 0.0, exp = 0.0, smooth = 0.0, total = 0.0;
  double rte_m = 0.0;
};

double acc_kernel(const RewardConfig& c, double rte_m);
inline constexpr double kLostRte_m = 1.0;  // a diverged or non-finite estimate scores as this RTE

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
