// Observability sweep: geometry (tunnel axis, side features, corner vs wall), equality with the
// brute-force virtual-scan reference, the quadratic fit, degenerate inputs.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>

#include "tools/bench/synthetic_scenes.hpp"
#include "models/mount.hpp"
#include "tasks/observability/observability.hpp"
#include "tools/bench/observability_reference.hpp"

using namespace aware;
using namespace aware::tasks;
using aware::tools::Points;

namespace {
template <class P>
void build(P* pano, const Points& pts) {
  std::vector<float> x, y, z;
  for (const auto& q : pts) {
    x.push_back(q.x);
    y.push_back(q.y);
    z.push_back(q.z);
  }
  (void)pano->build(x.data(), y.data(), z.data(), x.size());
}

using Pano = Panorama<180, 360, 40, 80>;
using Sweep = ObservabilitySweep<180, 360, 360>;
int cand(double yaw_deg) { return static_cast<int>(std::lround(yaw_deg)) % 360; }
}  // namespace

TEST_CASE("straight tunnel: the weakest direction is the tunnel axis, a side feature scores better", "[perception]") {
  static Pano pano;
  static Sweep sweep;
  Points pts;
  aware::tools::add_tunnel(&pts, -40.0, 40.0, 3.0, 2.4, 0.05);
  build(&pano, pts);
  REQUIRE(sweep.sweep(pano) == Status::kOk);
  // Looking along the axis: the eigenvector of the smallest eigenvalue is translation along x.
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(sweep.fim(cand(0)));
  const Vec6 weakest = eig.eigenvectors().col(0);
  const double angle = std::acos(std::min(1.0, std::abs(weakest(3)) / weakest.norm()));
  INFO("weakest eigenvector " << weakest.transpose() << " eigenvalues " << eig.eigenvalues().transpose());
  CHECK(angle < 5.0 * kPi / 180.0);

  const double j_axis = sweep.j(cand(0));
  // A feature on the left wall (+y): boxes that stick out of the tunnel wall near x = 0..3.
  aware::tools::add_box(&pts, Vec3(0.0, 2.2, -1.0), Vec3(0.8, 3.0, 0.5), 0.03);
  aware::tools::add_box(&pts, Vec3(2.0, 2.0, 0.2), Vec3(2.6, 3.0, 1.2), 0.03);
  build(&pano, pts);
  REQUIRE(sweep.sweep(pano) == Status::kOk);
  INFO("J along the axis " << sweep.j(cand(0)) << ", at the side feature " << sweep.j(cand(60)));
  CHECK(sweep.j(cand(60)) < sweep.j(cand(0)));
  CHECK(sweep.j(cand(0)) <= j_axis * 1.0001);  // the feature is outside the forward view
}

TEST_CASE("a room corner scores better than a flat wall", "[perception]") {
  static Pano pano;
  static Sweep sweep;
  Points wall, corner;
  aware::tools::add_rect(&wall, Vec3(4, -10, -2), Vec3(0, 20, 0), Vec3(0, 0, 4), 0.04);
  aware::tools::add_rect(&corner, Vec3(4, -10, -2), Vec3(0, 14, 0), Vec3(0, 0, 4), 0.04);
  aware::tools::add_rect(&corner, Vec3(-10, 4, -2), Vec3(14, 0, 0), Vec3(0, 0, 4), 0.04);
  build(&pano, wall);
  sweep.sweep(pano);
  const double j_wall = sweep.j(cand(0));
  build(&pano, corner);
  sweep.sweep(pano);
  const double j_corner = sweep.j(cand(45));
  INFO("flat wall " << j_wall << ", corner " << j_corner);
  CHECK(j_corner < j_wall);
  CHECK(std::abs(wrap_angle_rad(sweep.result().best_yaw_body_rad - kPi / 4)) < 0.6);
}

TEST_CASE("the sweep equals the brute-force virtual-scan reference to 1e-9 at every candidate", "[perception]") {
  static Panorama<90, 180, 40, 80> small;
  static ObservabilitySweep<90, 180, 180> sweep;
  static std::array<double, 180> ref;
  for (const models::LidarModel* sensor : {&models::kAvia, &models::kMid70, &models::kMid360}) {
    sweep.configure(*sensor, ObservabilityConfig{});
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      build(&small, aware::tools::random_scene(seed, 0.1));
      sweep.sweep(small);
      tools::bruteforce_sweep(small, sweep, &ref);
      double worst = 0.0;
      for (int k = 0; k < 180; ++k) worst = std::max(worst, std::abs(sweep.j(k) - ref[k]) / ref[k]);
      INFO(sensor->name << " seed " << seed << " max relative difference " << worst);
      CHECK(worst < 1e-9);
    }
  }
  // Production size once (Avia, 180 x 360, 360 candidates).
  static Pano pano;
  static Sweep full;
  static std::array<double, 360> ref_full;
  build(&pano, aware::tools::random_scene(9));
  full.sweep(pano);
  tools::bruteforce_sweep(pano, full, &ref_full);
  double worst = 0.0;
  for (int k = 0; k < 360; ++k) worst = std::max(worst, std::abs(full.j(k) - ref_full[k]) / ref_full[k]);
  CHECK(worst < 1e-9);
}

TEST_CASE("fields of view: Avia band, Mid-70 cone, Mid-360 all around", "[perception]") {
  static Sweep sweep;
  using Grid = PanoramaGrid<180, 360>;
  sweep.configure(models::kAvia, {});
  CHECK(sweep.half_width(Grid::row_of_elevation(0.0)) == Approx(models::deg(35.2)));
  CHECK(sweep.half_width(Grid::row_of_elevation(models::deg(45))) < 0.0);
  sweep.configure(models::kMid70, {});
  CHECK(sweep.half_width(Grid::row_of_elevation(0.0)) == Approx(models::deg(35.2)).epsilon(0.01));
  CHECK(sweep.half_width(Grid::row_of_elevation(models::deg(30))) < models::deg(25));  // narrower off-axis
  sweep.configure(models::kMid360, {});
  CHECK(sweep.half_width(Grid::row_of_elevation(models::deg(20))) >= kPi);
  CHECK(sweep.half_width(Grid::row_of_elevation(models::deg(-20))) < 0.0);
  // 360 deg: every heading sees the same, so the landscape is flat.
  static Pano pano;
  build(&pano, aware::tools::random_scene(4));
  sweep.sweep(pano);
  for (int k = 1; k < 360; ++k) REQUIRE(sweep.j(k) == Approx(sweep.j(0)).epsilon(1e-12));
}

TEST_CASE("the quadratic fit recovers a parabola and clamps a concave landscape", "[perception]") {
  static Sweep sweep;
  std::array<double, 360> j{};
  for (int k = 0; k < 360; ++k) {
    const double d = Sweep::candidate_yaw(k);
    j[static_cast<std::size_t>(k)] = 0.5 * 3.0 * d * d - 0.7 * d + 2.0;
  }
  REQUIRE(sweep.fit_landscape(j) == Status::kOk);
  CHECK(sweep.result().h == Approx(3.0).epsilon(1e-9));
  CHECK(sweep.result().g == Approx(-0.7).epsilon(1e-9));
  CHECK(sweep.result().c == Approx(2.0).epsilon(1e-9));
  CHECK_FALSE(sweep.result().clamped);
  for (int k = 0; k < 360; ++k) {
    const double d = Sweep::candidate_yaw(k);
    j[static_cast<std::size_t>(k)] = -0.5 * d * d + 0.3 * d + 1.0;  // concave
  }
  REQUIRE(sweep.fit_landscape(j) == Status::kOk);
  CHECK(sweep.result().clamped);
  CHECK(sweep.result().h == sweep.config().h_min);
  CHECK(sweep.result().g == Approx(0.3).epsilon(1e-3));
  // The global best heading wraps: a minimum at 190 deg is reported as -170 deg.
  for (int k = 0; k < 360; ++k) j[static_cast<std::size_t>(k)] = 5.0 + std::abs(wrap_angle_rad(Sweep::candidate_yaw(k) - models::deg(190)));
  sweep.fit_landscape(j);
  CHECK(sweep.result().best_yaw_body_rad == Approx(models::deg(-170)).margin(1e-9));
  CHECK(sweep.result().c_obs[4] == Approx(j[180]));  // the sample behind
}

TEST_CASE("guidance: a basin beyond the fit window pulls toward its minimum, a flat window alone does not", "[perception]") {
  static Sweep sweep;
  // Flat within +-60 deg, a basin centred at -120 deg (a third of J at its bottom), a shallower one at +150.
  std::array<double, 360> j{};
  for (int k = 0; k < 360; ++k) {
    const double d = Sweep::candidate_yaw(k) * 180.0 / kPi;
    double v = 3.0;
    if (std::abs(d + 120.0) < 40.0) v -= 2.0 * (1.0 - std::abs(d + 120.0) / 40.0);
    if (std::abs(d - 150.0) < 20.0) v -= 1.0 * (1.0 - std::abs(d - 150.0) / 20.0);
    j[static_cast<std::size_t>(k)] = v;
  }
  REQUIRE(sweep.fit_landscape(j) == Status::kOk);  // default: the paper's local fit, flat here
  CHECK_FALSE(sweep.result().guided);
  CHECK(std::abs(sweep.result().g) < 1e-9);
  ObservabilityConfig cfg;
  cfg.guide_ratio = 0.5;
  sweep.configure(models::kAvia, cfg);
  REQUIRE(sweep.fit_landscape(j) == Status::kOk);
  REQUIRE(sweep.result().guided);
  const double d = sweep.result().target_yaw_body_rad;
  CHECK(d == Approx(models::deg(-120)).margin(models::deg(1)));
  // The quadratic passes through J(current) at 0 and has its minimum J(target) at the target.
  const double h = sweep.result().h, g = sweep.result().g;
  CHECK(-g / h == Approx(d).margin(1e-9));
  CHECK(sweep.result().c + 0.5 * h * d * d + g * d == Approx(1.0).margin(1e-2));
  // Only 0.5 x J(current) counts: with the ratio at 0.2 neither basin is good enough.
  cfg.guide_ratio = 0.2;
  sweep.configure(models::kAvia, cfg);
  REQUIRE(sweep.fit_landscape(j) == Status::kOk);
  CHECK_FALSE(sweep.result().guided);
}

TEST_CASE("degenerate inputs: empty, a single plane, NaN points: finite scores and a status", "[perception][fault]") {
  static Pano pano;
  static Sweep sweep;
  REQUIRE(pano.build(nullptr, nullptr, nullptr, 0) == Status::kOk);
  CHECK(sweep.sweep(pano) == Status::kEmpty);
  for (int k = 0; k < 360; ++k) REQUIRE(sweep.j(k) == Approx(6.0 / sweep.config().regularisation));
  CHECK(sweep.result().fit_valid);
  CHECK(sweep.result().h == sweep.config().h_min);  // flat: clamped convex, no pull

  Points plane;  // one plane only: three directions unconstrained, still finite
  aware::tools::add_rect(&plane, Vec3(-10, -10, -1.5), Vec3(20, 0, 0), Vec3(0, 20, 0), 0.05);
  build(&pano, plane);
  CHECK(sweep.sweep(pano) == Status::kOk);
  for (int k = 0; k < 360; ++k) REQUIRE(std::isfinite(sweep.j(k)));
  CHECK(sweep.j(0) > 1.0);  // large: a floor alone leaves x, y and yaw free

  Points nasty = aware::tools::random_scene(5);
  nasty.push_back({std::nanf(""), 1.0f, 1.0f});
  nasty.push_back({std::numeric_limits<float>::infinity(), 0.0f, 0.0f});
  nasty.push_back({0.0f, 0.0f, 0.0f});
  build(&pano, nasty);
  CHECK(pano.stats().rejected_points == 3);
  CHECK(sweep.sweep(pano) == Status::kOk);
  for (int k = 0; k < 360; ++k) REQUIRE(std::isfinite(sweep.j(k)));
}

TEST_CASE("a mounted sensor's windows: yawed, rolled and pitched mounts", "[perception]") {
  static Sweep level, mounted;
  using Grid = PanoramaGrid<180, 360>;
  const double tol = models::deg(0.15);  // the window search's 0.1 deg grid
  // Yawed 30 deg left: the same windows, centred 30 deg left.
  level.configure(models::kAvia, {});
  const double yaw30[3] = {0.0, 0.0, 30.0};
  mounted.configure(models::kAvia, {}, models::rotation_from_rpy_deg(yaw30));
  for (double el : {-30.0, 0.0, 30.0}) {
    const int r = Grid::row_of_elevation(models::deg(el));
    CHECK(mounted.half_width(r) == Approx(level.half_width(r)).margin(tol));
    CHECK(mounted.window_centre(r) == Approx(models::deg(30.0)).margin(tol));
  }
  // A cone rolled about its axis covers the same directions.
  level.configure(models::kMid70, {});
  const double roll90[3] = {90.0, 0.0, 0.0};
  mounted.configure(models::kMid70, {}, models::rotation_from_rpy_deg(roll90));
  for (int r = 0; r < 180; r += 7) {
    if (level.half_width(r) < 0.0) {
      CHECK(mounted.half_width(r) < 0.0);
      continue;
    }
    CHECK(mounted.half_width(r) == Approx(level.half_width(r)).margin(tol));
    CHECK(mounted.window_centre(r) == Approx(0.0).margin(tol));
  }
  // Pitched 30 deg down: the Avia's band (+-38.6 deg) reaches from -68.6 deg (bottom edge ahead) to
  // +12.8 deg (the top corners rise above the top edge's +8.6 deg ahead).
  const double pitch30[3] = {0.0, 30.0, 0.0};
  mounted.configure(models::kAvia, {}, models::rotation_from_rpy_deg(pitch30));
  CHECK(mounted.half_width(Grid::row_of_elevation(models::deg(20.0))) < 0.0);
  CHECK(mounted.half_width(Grid::row_of_elevation(models::deg(0.0))) > models::deg(30.0));
  CHECK(mounted.half_width(Grid::row_of_elevation(models::deg(-60.0))) > 0.0);
  CHECK(mounted.half_width(Grid::row_of_elevation(models::deg(-75.0))) < 0.0);
  CHECK(mounted.elevation_min_rad() == Approx(models::deg(-68.6)).margin(models::deg(1.0)));
  CHECK(mounted.elevation_max_rad() == Approx(models::deg(12.8)).margin(models::deg(1.0)));
}

namespace {
// A panorama with memory whose coverage follows the sweep's field of view (as the board wires it).
void remember_like_the_board(Pano* pano, const Sweep& sweep) {
  PanoramaConfig pc;
  pc.memory_frames = 100;
  pc.normal_elev_min_rad = sweep.elevation_min_rad();
  pc.normal_elev_max_rad = sweep.elevation_max_rad();
  pano->configure(pc);
  std::array<double, 180> half{}, centre{};
  for (int r = 0; r < 180; ++r) {
    half[static_cast<std::size_t>(r)] = sweep.half_width(r);
    centre[static_cast<std::size_t>(r)] = sweep.window_centre(r);
  }
  pano->set_field_of_view(half.data(), centre.data());
}

// Points of `all` the sensor sees from the origin at heading 0 (Avia: +-35.2 deg, -38.6..+38.6 deg).
Points in_view(const Points& all) {
  Points v;
  for (const auto& q : all) {
    const double az = std::atan2(q.y, q.x), el = std::atan2(q.z, std::hypot(q.x, q.y));
    if (std::fabs(az) <= 0.5 * models::kAvia.fov_h_rad && el >= models::kAvia.elev_min_rad &&
        el <= models::kAvia.elev_max_rad) {
      v.push_back(q);
    }
  }
  return v;
}
}  // namespace

TEST_CASE("unknown pixels: a panorama with nothing in it gives a flat curve and no preference", "[perception]") {
  static Pano never, looked;
  static Sweep sweep;
  PanoramaConfig pc;
  pc.memory_frames = 100;
  never.configure(pc);  // its field of view never set: it has covered nothing, all of it is unknown
  build(&never, Points{});
  CHECK(sweep.sweep(never) == Status::kEmpty);
  CHECK(never.stats().unknown_pixels == 180u * 360u);
  for (int k = 1; k < 360; ++k) CHECK(sweep.j(k) == sweep.j(0));
  CHECK(sweep.result().unknown_current == Approx(1.0));
  // Looked ahead and saw nothing: ahead is open (not unknown), the rest unknown; still flat.
  remember_like_the_board(&looked, sweep);
  build(&looked, Points{});
  CHECK(sweep.sweep(looked) == Status::kEmpty);
  for (int k = 1; k < 360; ++k) CHECK(sweep.j(k) == sweep.j(0));
  CHECK(sweep.result().unknown_current == Approx(0.0));
  CHECK(sweep.result().unknown_cobs[4] == Approx(1.0));
}

TEST_CASE("unknown pixels get the prior: an unseen heading is neither forbidden nor preferred", "[perception]") {
  // A closed box room; the sensor has looked only ahead, so behind is unknown.
  Points room;
  aware::tools::add_box(&room, Vec3(-6.0, -4.0, -1.5), Vec3(6.0, 4.0, 2.5), 0.05);
  const Points seen = in_view(room);
  static Pano pano;
  static Sweep with_prior, without;
  ObservabilityConfig none;
  none.unknown_prior_scale = 0.0;
  without.configure(models::kAvia, none);
  remember_like_the_board(&pano, with_prior);
  build(&pano, seen);
  REQUIRE(with_prior.sweep(pano) == Status::kOk);
  REQUIRE(without.sweep(pano) == Status::kOk);
  const double nothing = 6.0 / with_prior.config().regularisation;
  INFO("J ahead " << with_prior.j(cand(0)) << ", behind " << with_prior.j(cand(180)) << " (without the prior "
                  << without.j(cand(180)) << ", nothing " << nothing << "); unknown behind "
                  << with_prior.result().unknown_cobs[4]);
  CHECK(with_prior.result().unknown_current < 0.05);
  CHECK(with_prior.result().unknown_cobs[4] > 0.95);  // c_obs sample 4 looks back (180 deg)
  CHECK(without.j(cand(180)) == Approx(nothing).epsilon(1e-9));  // today's "constrains nothing"
  CHECK(with_prior.j(cand(180)) < 0.5 * nothing);                 // not forbidden
  // Nor preferred: behind scores like the average of what was seen (here: the view ahead).
  CHECK(std::fabs(std::log(with_prior.j(cand(180)) / with_prior.j(cand(0)))) < std::log(2.0));
  CHECK(with_prior.j(cand(0)) == Approx(without.j(cand(0))).epsilon(1e-9));  // seen headings are unchanged
}

TEST_CASE("the memory carries the surroundings: a wall seen before stays behind the vehicle after it turns", "[perception]") {
  Points room;
  aware::tools::add_box(&room, Vec3(-6.0, -4.0, -1.5), Vec3(6.0, 4.0, 2.5), 0.05);
  static Pano pano;
  static Sweep sweep;
  remember_like_the_board(&pano, sweep);
  // Look ahead, then turn by 180 deg in 18 steps of 10 deg, each frame seeing only its own view.
  const Mat3 step = Eigen::AngleAxisd(-10.0 * kPi / 180.0, Vec3::UnitZ()).toRotationMatrix();  // p_curr = R p_prev
  Mat3 R_body_world = Mat3::Identity();
  for (int f = 0; f <= 18; ++f) {
    if (f > 0) {
      pano.move_memory(step, Vec3::Zero());
      R_body_world = step * R_body_world;
    }
    Points body;
    for (const auto& q : room) {
      const Vec3 b = R_body_world * Vec3(q.x, q.y, q.z);
      body.push_back({static_cast<float>(b.x()), static_cast<float>(b.y()), static_cast<float>(b.z())});
    }
    build(&pano, in_view(body));
  }
  REQUIRE(sweep.sweep(pano) == Status::kOk);
  INFO("remembered " << pano.stats().remembered_pixels << ", unknown " << pano.stats().unknown_pixels << ", J ahead "
                     << sweep.j(cand(0)) << ", behind " << sweep.j(cand(180)));
  CHECK(pano.stats().remembered_pixels > 5000);
  CHECK(sweep.result().unknown_cobs[4] < 0.05);  // where it looked first is behind it now, and known
  // The first wall, now behind, is in the panorama where it is: x < 0 in the body frame.
  int behind = 0;
  for (int c = 0; c < 360; ++c) {
    if (pano.has_point(90, c) && pano.remembered(90, c) && pano.point(90, c).x() < -5.5) ++behind;
  }
  CHECK(behind > 20);
}

TEST_CASE("a surface remembered from sparse views gets its normals from the memory around it", "[perception]") {
  // A wall behind the sensor's field of view, seen in two earlier frames, each with every second
  // column only (a fast turn sweeps a direction past the sensor in a scan or two): neither frame
  // alone has the neighbours a normal needs; their memories together do.
  static Pano pano;
  static Sweep sweep;
  remember_like_the_board(&pano, sweep);
  auto wall_columns = [](int parity) {
    Points pts;
    for (int c = 0; c < 360; ++c) {
      const double az = -kPi + (c + 0.5) * 2.0 * kPi / 360.0;
      if (c % 2 != parity || std::cos(az) > -0.6) continue;  // the wall x = -5, behind
      for (double z = -2.0; z <= 2.0; z += 0.04) {
        const double y = -5.0 * std::tan(az);
        pts.push_back({-5.0f, static_cast<float>(y), static_cast<float>(z)});
      }
    }
    return pts;
  };
  build(&pano, wall_columns(0));
  build(&pano, wall_columns(1));
  build(&pano, Points{});
  int remembered = 0, with_normal = 0;
  for (int r = 70; r < 110; ++r) {
    for (int c = 0; c < 360; ++c) {
      if (!pano.remembered(r, c)) continue;
      ++remembered;
      with_normal += pano.has_normal(r, c) ? 1 : 0;
      if (pano.has_normal(r, c)) CHECK(pano.normal(r, c).x() > 0.99f);  // faces the sensor: +x
    }
  }
  INFO("remembered " << remembered << ", with a normal " << with_normal);
  REQUIRE(remembered > 2000);
  CHECK(with_normal > 0.8 * remembered);
  REQUIRE(sweep.sweep(pano) == Status::kOk);
  CHECK(std::abs(sweep.result().best_yaw_body_rad) > models::deg(150));  // the wall is what constrains
}

TEST_CASE("with the gyro's rotation prior the end wall behind beats the long view down a tube", "[perception]") {
  // An adit: a smooth tube ahead past 60 m, closed 5 m behind. Looking down it, far points fix the
  // rotation well and the axis not at all; the end wall fixes the axis. The LiDAR-only score
  // weighs the rotation (which the LIO's gyro already knows) and keeps the long view.
  Points adit;
  aware::tools::add_tunnel(&adit, -5.0, 60.0, 3.0, 2.4, 0.05);
  aware::tools::add_rect(&adit, Vec3(-5.0, -3.0, -2.4), Vec3(0, 6.0, 0), Vec3(0, 0, 4.8), 0.05);
  static Pano pano;
  build(&pano, adit);
  static Sweep lidar_only, with_gyro;
  ObservabilityConfig cfg;
  cfg.rotation_prior_rad = 0.002;
  with_gyro.configure(models::kAvia, cfg);
  REQUIRE(lidar_only.sweep(pano) == Status::kOk);
  REQUIRE(with_gyro.sweep(pano) == Status::kOk);
  INFO("LiDAR only: ahead " << lidar_only.j(cand(0)) << ", behind " << lidar_only.j(cand(180)) << "; with the prior: "
                            << with_gyro.j(cand(0)) << ", " << with_gyro.j(cand(180)));
  CHECK(with_gyro.j(cand(180)) < 0.5 * with_gyro.j(cand(0)));
  CHECK(std::abs(with_gyro.result().best_yaw_body_rad) > models::deg(150));
  CHECK(with_gyro.j(cand(180)) / with_gyro.j(cand(0)) < 0.5 * lidar_only.j(cand(180)) / lidar_only.j(cand(0)));
  // The prior adds information: no heading scores worse with it.
  for (int k = 0; k < 360; k += 15) CHECK(with_gyro.j(k) <= lidar_only.j(k));
}

TEST_CASE("flat_gain: the heading is held unless a heading in the fit window gains that share", "[perception]") {
  static Sweep sweep;
  ObservabilityConfig cfg;
  cfg.flat_gain = 0.1;
  sweep.configure(models::kAvia, cfg);
  // A dip of 5 % at +20 deg: below the threshold, the fit is replaced by a flat bowl at zero.
  auto dip = [](double depth) {
    std::array<double, 360> j{};
    for (int k = 0; k < 360; ++k) {
      const double d = Sweep::candidate_yaw(k) * 180.0 / kPi;
      j[static_cast<std::size_t>(k)] = 1.0 - depth * std::exp(-0.5 * (d - 20.0) * (d - 20.0) / 64.0);
    }
    return j;
  };
  REQUIRE(sweep.fit_landscape(dip(0.05)) == Status::kOk);
  CHECK(sweep.result().flat);
  CHECK(sweep.result().g == 0.0);
  CHECK(sweep.result().h == Approx(cfg.h_min));
  REQUIRE(sweep.fit_landscape(dip(0.3)) == Status::kOk);
  CHECK_FALSE(sweep.result().flat);
  CHECK(sweep.result().g < 0.0);  // pulls toward +20 deg
  sweep.configure(models::kAvia, ObservabilityConfig{});
  REQUIRE(sweep.fit_landscape(dip(0.05)) == Status::kOk);  // the default keeps the paper's fit
  CHECK_FALSE(sweep.result().flat);
  CHECK(sweep.result().g < 0.0);
}

namespace {
Mat3 yaw_rotation(double yaw_rad) { return Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()).toRotationMatrix(); }

// A registered scan of planes: points at body azimuth az_deg, 8 m away, each with normal n_world.
struct PlaneScan {
  std::vector<Vec3f> p, n;
  std::vector<std::uint8_t> ok;
  void add(double az_deg, const Vec3& n_world, int count) {
    for (int i = 0; i < count; ++i) {
      const double az = models::deg(az_deg) + 0.002 * (i % 10), el = 0.01 * (i / 10) - 0.2;
      p.push_back(Vec3f(8.0f * static_cast<float>(std::cos(el) * std::cos(az)),
                        8.0f * static_cast<float>(std::cos(el) * std::sin(az)), 8.0f * static_cast<float>(std::sin(el))));
      n.push_back(n_world.cast<float>());
      ok.push_back(1);
    }
  }
  msg::RegistrationPlanes view(const Mat3& R_world_body, double t_s) const {
    msg::RegistrationPlanes r;
    r.p_body = p.data();
    r.n_world = n.data();
    r.ok = ok.data();
    r.n = p.size();
    r.R_world_body = R_world_body;
    r.stamp_s = t_s;
    return r;
  }
};
}  // namespace

TEST_CASE("the LIO's view memory: a direction keeps what registration got from it, turns with the vehicle and expires",
          "[perception]") {
  static ViewInformation<360> vi;
  static ViewColumns<360> cols;
  vi.configure(models::deg(35.2), 1000.0, 10.0, 5.0);
  vi.body_columns(Mat3::Identity(), 0.0, &cols);
  CHECK_FALSE(cols.valid);
  PlaneScan scan;
  scan.add(0.0, Vec3::UnitX(), 400);  // a wall across the view: the position along x
  vi.add_scan(scan.view(Mat3::Identity(), 0.0));
  auto col = [](double az_deg) { return ViewInformation<360>::col_of(models::deg(az_deg)); };
  vi.body_columns(Mat3::Identity(), 0.1, &cols);
  REQUIRE(cols.valid);
  CHECK(cols.known[col(0)]);
  CHECK(cols.known[col(30)]);
  CHECK_FALSE(cols.known[col(40)]);   // outside the field of view: never looked at
  CHECK_FALSE(cols.known[col(180)]);
  CHECK(fim_of(cols.info[col(0.1)])(3, 3) > 100.0);  // 400 points x 1000 / 400 in x
  CHECK(fim_of(cols.info[col(20)])(3, 3) == 0.0);     // looked at, nothing registered: known and empty
  // Turned 90 deg left: the wall is now at body azimuth -90 deg, what is ahead was never seen.
  vi.body_columns(yaw_rotation(models::deg(90)), 0.2, &cols);
  CHECK(cols.known[col(-90)]);
  CHECK(fim_of(cols.info[col(-89.9)])(3, 3) > 100.0);
  CHECK_FALSE(cols.known[col(0)]);
  // Past the memory every column is unknown again; a reset forgets at once.
  vi.body_columns(Mat3::Identity(), 5.5, &cols);
  CHECK_FALSE(cols.known[col(0)]);
  vi.forget();
  vi.body_columns(Mat3::Identity(), 0.2, &cols);
  CHECK_FALSE(cols.valid);
}

TEST_CASE("with lio_view_information the sweep ranks headings by what the LIO registered, not by the panorama",
          "[perception]") {
  // The panorama: a straight tube, the same to every side. The LIO registered, all around, only
  // the walls (lateral and vertical normals); 90 deg left, also planes across the axis (a
  // tunnel's lights, too small for the panorama's 1 degree pixels).
  Points tube;
  aware::tools::add_tunnel(&tube, -40.0, 40.0, 3.0, 2.4, 0.05);
  static Pano pano;
  build(&pano, tube);
  static ViewInformation<360> vi;
  static ViewColumns<360> cols;
  vi.configure(models::deg(35.2), 1000.0, 10.0, 10.0);
  const double headings[] = {0.0, 45.0, 135.0, 180.0, 225.0, 270.0, 315.0, 90.0};  // every direction, left last
  for (int i = 0; i < 8; ++i) {
    PlaneScan scan;
    scan.add(-20.0, Vec3::UnitY(), 300);
    scan.add(20.0, -Vec3::UnitY(), 300);
    scan.add(0.0, Vec3::UnitZ(), 200);
    if (headings[i] == 90.0) scan.add(0.0, Vec3::UnitX(), 100);
    vi.add_scan(scan.view(yaw_rotation(models::deg(headings[i])), 0.1 * i));
  }
  vi.body_columns(Mat3::Identity(), 0.9, &cols);
  static Sweep panorama_score, lio_score, reference;
  ObservabilityConfig cfg;
  cfg.lio_view_information = false;
  panorama_score.configure(models::kAvia, cfg);
  reference.configure(models::kAvia, cfg);
  cfg.lio_view_information = true;
  lio_score.configure(models::kAvia, cfg);
  REQUIRE(panorama_score.sweep(pano, &cols) == Status::kOk);  // the option off: the view is ignored
  REQUIRE(reference.sweep(pano) == Status::kOk);
  for (int k = 0; k < 360; k += 10) CHECK(panorama_score.j(k) == reference.j(k));
  REQUIRE(lio_score.sweep(pano, &cols) == Status::kOk);
  INFO("J ahead " << lio_score.j(cand(0)) << ", left " << lio_score.j(cand(90)) << ", right " << lio_score.j(cand(270)));
  CHECK(lio_score.j(cand(90)) < 0.5 * lio_score.j(cand(0)));
  CHECK(lio_score.j(cand(90)) < 0.7 * lio_score.j(cand(270)));
  CHECK(std::abs(lio_score.result().best_yaw_body_rad - models::deg(90)) < models::deg(20));  // within the axial planes' 70 deg
  CHECK(lio_score.result().unknown_current == 0.0);
  // Without any scan the view is not valid and the panorama's score stands.
  vi.forget();
  vi.body_columns(Mat3::Identity(), 0.5, &cols);
  REQUIRE(lio_score.sweep(pano, &cols) == Status::kOk);
  for (int k = 0; k < 360; k += 10) CHECK(lio_score.j(k) == reference.j(k));
}
