// The LiDAR renderer against exact ray-plane and ray-box intersections, the scan patterns' fields
// of view and coverage, and motion distortion from per-point poses.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "tools/sim/lidar.hpp"

using namespace aware::sim;
using aware::models::FovShape;
using aware::models::LidarModel;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Inside of an axis-aligned box sampled on a jittered grid, with its normals.
void box_room(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double step, Points* pts, Points* normals) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> j(-0.35, 0.35);
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      for (double u = lo[a]; u <= hi[a]; u += step)
        for (double v = lo[b]; v <= hi[b]; v += step) {
          Eigen::Vector3d p;
          p[axis] = side ? hi[axis] : lo[axis];
          p[a] = std::clamp(u + j(rng) * step, lo[a], hi[a]);
          p[b] = std::clamp(v + j(rng) * step, lo[b], hi[b]);
          Eigen::Vector3f n = Eigen::Vector3f::Zero();
          n[axis] = 1.0f;
          pts->push_back(p.cast<float>());
          normals->push_back(n);
        }
    }
}

// Exact range from o along unit d to the inside of the box.
double box_range(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double t = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) t = std::min(t, (hi[a] - o[a]) / d[a]);
    if (d[a] < -1e-12) t = std::min(t, (lo[a] - o[a]) / d[a]);
  }
  return t;
}

std::vector<Pose> still(const Eigen::Vector3d& p, double yaw) {
  Pose q;
  q.p_world_m = p;
  q.q_world_sensor = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return {q, q};
}

// Whether a sensor-frame direction lies in the sensor's field of view (plus eps).
bool in_fov(const LidarModel& s, const Eigen::Vector3f& d, double eps) {
  const double az = std::atan2(d.y(), d.x()), el = std::asin(std::clamp<double>(d.z(), -1, 1));
  if (s.shape == FovShape::kCircular) return std::acos(std::clamp<double>(d.x(), -1, 1)) <= s.fov_h_rad / 2 + eps;
  return std::fabs(az) <= s.fov_h_rad / 2 + eps && el >= s.elev_min_rad - eps && el <= s.elev_max_rad + eps;
}

}  // namespace

TEST_CASE("ranges match exact ray-plane intersections within the noise", "[sim][lidar]") {
  // A wall 8 m ahead, much larger than the field of view.
  Points pts, normals;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> j(-0.35, 0.35);
  const double step = 0.05;
  for (double y = -12; y <= 12; y += step)
    for (double z = -12; z <= 12; z += step) {
      pts.emplace_back(8.0f, static_cast<float>(y + j(rng) * step), static_cast<float>(z + j(rng) * step));
      normals.emplace_back(1.0f, 0.0f, 0.0f);
    }
  for (bool noise : {false, true}) {
    RenderConfig cfg;
    cfg.noise = noise;
    LidarRenderer r(pts, normals, step, aware::models::kAvia, cfg);
    std::vector<LidarPoint> scan;
    r.render(0.0, still(Eigen::Vector3d::Zero(), 0.0), &scan);
    REQUIRE(scan.size() > 23000);  // every ray of the 24,000 hits the wall
    double sum = 0, sum2 = 0, worst = 0;
    for (const auto& p : scan) {
      const Eigen::Vector3d v(p.x_m, p.y_m, p.z_m);
      const double err = v.norm() - 8.0 / v.normalized().x();
      sum += err;
      sum2 += err * err;
      worst = std::max(worst, std::fabs(err));
    }
    const double n = static_cast<double>(scan.size());
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    INFO("noise " << noise << ": mean " << mean << " sd " << sd << " worst " << worst);
    CHECK(std::fabs(mean) < 0.003);
    if (noise) {
      CHECK(sd == Approx(aware::models::kAvia.range_noise_m).epsilon(0.1));
    } else {
      CHECK(worst < 0.002);
    }
  }
}

TEST_CASE("ranges match exact ray-box intersections from inside a room", "[sim][lidar]") {
  const Eigen::Vector3d lo(-6, -4, -1.5), hi(9, 5, 3);
  Points pts, normals;
  box_room(lo, hi, 0.06, &pts, &normals);
  RenderConfig cfg;
  cfg.noise = false;
  for (const LidarModel* s : {&aware::models::kAvia, &aware::models::kMid70, &aware::models::kMid360}) {
    LidarRenderer r(pts, normals, 0.06, *s, cfg);
    const Eigen::Vector3d o(0.5, -0.3, 0.2);
    std::vector<LidarPoint> scan;
    r.render(0.0, still(o, 0.7), &scan);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    std::size_t bad = 0;
    for (const auto& p : scan) {
      const Eigen::Vector3d v(p.x_m, p.y_m, p.z_m);
      const double exact = box_range(lo, hi, o, R * v.normalized());
      if (std::fabs(v.norm() - exact) > 0.01) ++bad;
    }
    INFO(s->name << ": " << bad << " of " << scan.size() << " off by more than 1 cm");
    CHECK(scan.size() > 0.98 * s->points_per_scan());
    // Only rays that graze an edge of the room may land on the neighbouring face's sample.
    CHECK(static_cast<double>(bad) < 0.01 * static_cast<double>(scan.size()));
  }
}

TEST_CASE("each sensor's rays stay inside its field of view", "[sim][lidar]") {
  for (const LidarModel* s : {&aware::models::kAvia, &aware::models::kMid70, &aware::models::kMid360}) {
    ScanPattern pat(*s);
    std::vector<Eigen::Vector3f> dirs;
    std::vector<float> dt;
    pat.generate(3.7, &dirs, &dt);
    INFO(s->name);
    REQUIRE(dirs.size() == static_cast<std::size_t>(s->points_per_scan()));
    std::size_t outside = 0;
    double el_min = 1, el_max = -1, az_min = 4, az_max = -4;
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      if (!in_fov(*s, dirs[k], 1e-4)) ++outside;
      CHECK(dt[k] >= 0.0f);
      CHECK(dt[k] < 1.0 / s->rate_hz);
      el_min = std::min<double>(el_min, std::asin(dirs[k].z()));
      el_max = std::max<double>(el_max, std::asin(dirs[k].z()));
      az_min = std::min<double>(az_min, std::atan2(dirs[k].y(), dirs[k].x()));
      az_max = std::max<double>(az_max, std::atan2(dirs[k].y(), dirs[k].x()));
    }
    CHECK(outside == 0);
    // The pattern reaches the edges of its field (within 3 deg).
    CHECK(az_max - az_min > std::min(s->fov_h_rad, 2 * kPi) - 0.05);
    if (s->shape == FovShape::kRectangular) CHECK(el_max - el_min > s->elev_max_rad - s->elev_min_rad - 0.05);
  }
}

TEST_CASE("one second of the Avia rosette covers its field of view", "[sim][lidar]") {
  const LidarModel& s = aware::models::kAvia;
  ScanPattern pat(s);
  std::set<std::pair<int, int>> hit;
  std::vector<Eigen::Vector3f> dirs;
  std::vector<float> dt;
  for (int k = 0; k < 10; ++k) {
    pat.generate(0.1 * k, &dirs, &dt);
    for (const auto& d : dirs) {
      const double u = std::atan2(d.y(), d.x()) * 180 / kPi, v = std::asin(d.z()) * 180 / kPi;
      hit.insert({static_cast<int>(std::floor(u)), static_cast<int>(std::floor(v))});
    }
  }
  // 1 x 1 deg cells inside the pattern's envelope (the rosette circle stretched by the laser
  // offsets), 2 deg in from the edge.
  int cells = 0, covered = 0;
  const double rho = std::tan(s.fov_h_rad / 2);
  for (int u = -40; u < 40; ++u)
    for (int v = -40; v < 40; ++v) {
      const double tu = std::tan((u + 0.5) * kPi / 180) / rho;
      const double tv = std::tan((v + 0.5) * kPi / 180);
      const double off = std::max(0.0, std::tan(s.elev_max_rad) - rho);
      const double dv = std::max(0.0, std::fabs(tv) - off) / rho;
      if (std::hypot(tu, dv) > 1.0 - 2.0 * kPi / 180 / rho) continue;
      ++cells;
      covered += hit.count({u, v}) ? 1 : 0;
    }
  INFO(covered << " of " << cells << " cells");
  REQUIRE(cells > 3000);
  CHECK(covered >= 0.99 * cells);
}

TEST_CASE("points are rendered from the pose at their own time (motion distortion)", "[sim][lidar]") {
  const Eigen::Vector3d lo(-6, -5, -1.5), hi(6, 5, 3);
  Points pts, normals;
  box_room(lo, hi, 0.06, &pts, &normals);
  RenderConfig cfg;
  cfg.noise = false;
  LidarRenderer r(pts, normals, 0.06, aware::models::kAvia, cfg);
  // Yaw at 8 rad/s while moving at 1.5 m/s: 0.8 rad of turn during the scan.
  std::vector<Pose> poses;
  auto pose_at = [](double t) {
    Pose p;
    p.p_world_m = Eigen::Vector3d(-1.0 + 1.5 * t, 0.2, 0.3);
    p.q_world_sensor = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 + 8.0 * t, Eigen::Vector3d::UnitZ()));
    return p;
  };
  for (int k = 0; k <= 20; ++k) poses.push_back(pose_at(0.005 * k));
  std::vector<LidarPoint> scan;
  r.render(0.0, poses, &scan);
  REQUIRE(scan.size() > 23000);
  auto off_box = [&](const Eigen::Vector3d& w) {
    double d = 1e9;
    for (int a = 0; a < 3; ++a) d = std::min({d, std::fabs(w[a] - lo[a]), std::fabs(w[a] - hi[a])});
    return d;
  };
  std::vector<double> own, end;
  for (const auto& p : scan) {
    const Eigen::Vector3d v(p.x_m, p.y_m, p.z_m);
    const Pose a = pose_at(p.dt_s), b = pose_at(0.1);
    own.push_back(off_box(a.q_world_sensor * v + a.p_world_m));
    end.push_back(off_box(b.q_world_sensor * v + b.p_world_m));
  }
  std::sort(own.begin(), own.end());
  std::sort(end.begin(), end.end());
  INFO("p99 with per-point poses " << own[own.size() * 99 / 100] << " m, median with the end pose "
                                   << end[end.size() / 2] << " m");
  CHECK(own[own.size() * 99 / 100] < 0.01);  // placed with their own poses they lie on the walls
  CHECK(end[end.size() / 2] > 0.1);          // placed with one pose for the scan they do not
}

TEST_CASE("map spacing and normals are estimated from the points", "[sim][lidar]") {
  const Eigen::Vector3d lo(-3, -3, -3), hi(3, 3, 3);
  Points pts, normals;
  box_room(lo, hi, 0.08, &pts, &normals);
  CHECK(estimate_spacing_m(pts) == Approx(0.08).epsilon(0.15));
  const Points est = estimate_normals(pts, 0.25);
  std::size_t good = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) good += std::fabs(est[i].dot(normals[i])) > 0.95f ? 1 : 0;
  CHECK(static_cast<double>(good) > 0.9 * static_cast<double>(pts.size()));  // all but near the edges
}
