#include "tools/eval/trajectory_eval.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

namespace aware::eval {

std::vector<std::pair<std::size_t, std::size_t>> associate(const Trajectory& est, const Trajectory& gt, double max_dt_s) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  std::size_t j = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double t = est[i].t_s;
    while (j + 1 < gt.size() && std::fabs(gt[j + 1].t_s - t) <= std::fabs(gt[j].t_s - t)) ++j;
    if (!gt.empty() && std::fabs(gt[j].t_s - t) <= max_dt_s) out.emplace_back(i, j);
  }
  return out;
}

Alignment umeyama(const std::vector<Eigen::Vector3d>& x, const std::vector<Eigen::Vector3d>& y) {
  Alignment a;
  const std::size_t n = x.size();
  if (n == 0 || y.size() != n) return a;
  Eigen::Vector3d mx = Eigen::Vector3d::Zero(), my = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) C += (y[i] - my) * (x[i] - mx).transpose();
  C /= static_cast<double>(n);
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;  // no reflection
  a.R = svd.matrixU() * S * svd.matrixV().transpose();
  a.t = my - a.R * mx;
  return a;
}

bool ape(const Trajectory& est, const Trajectory& gt, bool align, ApeStats* out, std::string* error, double max_dt_s) {
  *out = ApeStats{};
  const auto pairs = associate(est, gt, max_dt_s);
  if (pairs.size() < 3) {
    if (error) *error = "fewer than three poses associate in time (" + std::to_string(pairs.size()) + ")";
    return false;
  }
  std::vector<Eigen::Vector3d> x, y;
  for (const auto& [i, j] : pairs) {
    x.push_back(est[i].p_world_m);
    y.push_back(gt[j].p_world_m);
  }
  if (align) out->alignment = umeyama(x, y);
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double e = (out->alignment.R * x[k] + out->alignment.t - y[k]).norm();
    out->errors_m.push_back(e);
    sum += e;
    sum2 += e * e;
    out->max_m = std::max(out->max_m, e);
  }
  const double n = static_cast<double>(x.size());
  out->pairs = x.size();
  out->mean_m = sum / n;
  out->rmse_m = std::sqrt(sum2 / n);
  out->std_m = std::sqrt(std::max(0.0, sum2 / n - out->mean_m * out->mean_m));
  std::vector<double> sorted = out->errors_m;
  std::sort(sorted.begin(), sorted.end());
  out->median_m = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                    : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  for (std::size_t k = 1; k < y.size(); ++k) out->path_length_m += (y[k] - y[k - 1]).norm();
  out->drift_rate_pct = out->path_length_m > 0.0 ? out->max_m / out->path_length_m * 100.0 : 0.0;
  return true;
}

double relative_translation_rmse(const Trajectory& est, const Trajectory& gt, double window_m, double max_dt_s) {
  const auto pairs = associate(est, gt, max_dt_s);
  if (pairs.size() < 2) return 0.0;
  std::vector<double> dist(pairs.size(), 0.0);
  for (std::size_t k = 1; k < pairs.size(); ++k) {
    dist[k] = dist[k - 1] + (gt[pairs[k].second].p_world_m - gt[pairs[k - 1].second].p_world_m).norm();
  }
  double sum2 = 0.0;
  std::size_t n = 0, end = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    while (end < pairs.size() && dist[end] - dist[k] < window_m) ++end;
    if (end == pairs.size()) break;
    const auto& e0 = est[pairs[k].first];
    const auto& e1 = est[pairs[end].first];
    const auto& g0 = gt[pairs[k].second];
    const auto& g1 = gt[pairs[end].second];
    // Displacements in each trajectory's own start frame, so a global misalignment does not count.
    const Eigen::Vector3d de = e0.q_world_body.conjugate() * (e1.p_world_m - e0.p_world_m);
    const Eigen::Vector3d dg = g0.q_world_body.conjugate() * (g1.p_world_m - g0.p_world_m);
    sum2 += (de - dg).squaredNorm();
    ++n;
  }
  return n ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
}

}  // namespace aware::eval
