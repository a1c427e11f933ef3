// APE as evo computes it, on synthetic trajectories with known answers.
#include <catch2/catch.hpp>

#include <random>

#include "tools/eval/trajectory_eval.hpp"

using namespace aware;

namespace {

eval::Trajectory spiral(int n) {
  eval::Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double s = 0.1 * i;
    t.push_back({s, Eigen::Vector3d(3 * std::cos(s), 2 * std::sin(0.7 * s), 0.3 * s),
                 Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * s, Eigen::Vector3d::UnitZ()))});
  }
  return t;
}

}  // namespace

TEST_CASE("a rigidly moved estimate aligns to zero error", "[sim][eval]") {
  const eval::Trajectory gt = spiral(300);
  eval::Trajectory est = gt;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.3, -0.2, 1).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(5, -7, 2);
  for (auto& p : est) p.p_world_m = R * p.p_world_m + t;
  eval::ApeStats a;
  std::string error;
  REQUIRE(eval::ape(est, gt, true, &a, &error));
  CHECK(a.pairs == gt.size());
  CHECK(a.rmse_m < 1e-9);
  CHECK(a.max_m < 1e-9);
  // Without alignment the offset is all error.
  REQUIRE(eval::ape(est, gt, false, &a, &error));
  CHECK(a.rmse_m > 1.0);
}

TEST_CASE("known noise gives the known RMSE, mean, drift rate", "[sim][eval]") {
  const eval::Trajectory gt = spiral(20000);
  eval::Trajectory est = gt;
  std::mt19937 rng(4);
  const double sigma = 0.05;
  std::normal_distribution<double> n(0.0, sigma);
  for (auto& p : est) p.p_world_m += Eigen::Vector3d(n(rng), n(rng), n(rng));
  eval::ApeStats a;
  std::string error;
  REQUIRE(eval::ape(est, gt, true, &a, &error));
  CHECK(a.rmse_m == Approx(sigma * std::sqrt(3.0)).epsilon(0.02));        // |e| of a 3-D Gaussian
  CHECK(a.mean_m == Approx(sigma * 2.0 * std::sqrt(2.0 / 3.14159265358979)).epsilon(0.02));  // Maxwell mean
  CHECK(a.drift_rate_pct == Approx(a.max_m / a.path_length_m * 100.0));
  CHECK(a.median_m < a.mean_m);
}

TEST_CASE("association pairs poses by time and refuses too few", "[sim][eval]") {
  eval::Trajectory gt = spiral(100), est = spiral(100);
  for (auto& p : est) p.t_s += 0.004;  // within 10 ms
  CHECK(eval::associate(est, gt, 0.01).size() == 100);
  CHECK(eval::associate(est, gt, 0.001).empty());
  eval::ApeStats a;
  std::string error;
  CHECK_FALSE(eval::ape(eval::Trajectory(est.begin(), est.begin() + 2), gt, true, &a, &error));
  CHECK(error.find("fewer than three") != std::string::npos);
  // A constant drift of 1 m over every 10 m window gives that relative error.
  eval::Trajectory line, drift;
  for (int i = 0; i < 200; ++i) {
    line.push_back({0.1 * i, Eigen::Vector3d(0.5 * i, 0, 0), Eigen::Quaterniond::Identity()});
    drift.push_back({0.1 * i, Eigen::Vector3d(0.55 * i, 0, 0), Eigen::Quaterniond::Identity()});
  }
  CHECK(eval::relative_translation_rmse(drift, line, 10.0) == Approx(1.0).epsilon(0.01));
}
