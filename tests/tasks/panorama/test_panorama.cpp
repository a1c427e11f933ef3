// ScanBlock and panoramic depth map: projection, wrap-around, minimum range, normals, carrying
// the block by the pose increment, voxel filter, the scan window, overflow, bad points.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstring>
#include <random>

#include "tools/bench/synthetic_scenes.hpp"
#include "support/skip.hpp"
#include "tasks/panorama/panorama.hpp"

using namespace aware;
using namespace aware::tasks;
using aware::tools::Points;

namespace {
using Pano = Panorama<180, 360, 40, 80>;
using Grid = Pano::Grid;

struct Soa {
  std::vector<float> x, y, z;
  explicit Soa(const Points& p) {
    for (const auto& q : p) {
      x.push_back(q.x);
      y.push_back(q.y);
      z.push_back(q.z);
    }
  }
};

Vec3 direction(double az, double el) { return Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)); }
}  // namespace

TEST_CASE("fast_atan2f is within 2e-5 rad of atan2 everywhere", "[perception]") {
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double a = -kPi + 2 * kPi * i / 20000.0;
    for (double r : {1e-3, 1.0, 100.0}) {
      const float y = static_cast<float>(r * std::sin(a)), x = static_cast<float>(r * std::cos(a));
      worst = std::max(worst, std::abs(wrap_angle_rad(fast_atan2f(y, x) - std::atan2(y, x))));
    }
  }
  CHECK(worst < 2e-5);
  CHECK(fast_atan2f(0.0f, 0.0f) == 0.0f);
}

TEST_CASE("projection round trip: a point at each pixel centre lands in that pixel", "[perception]") {
  // One build with a point at every pixel centre, each at its own range (2 m + 1 mm per pixel, mod
  // 1 m): a point in the wrong pixel, or a shift of all of them, shows as a wrong range.
  static Pano pano;
  constexpr int kN = Grid::kRows * Grid::kCols;
  static std::array<float, kN> x, y, z;
  const auto range_of = [](int r, int c) { return 2.0 + 0.001 * ((r * Grid::kCols + c) % 1000); };
  for (int r = 0; r < Grid::kRows; ++r) {
    for (int c = 0; c < Grid::kCols; ++c) {
      const Vec3 p = range_of(r, c) * direction(Grid::azimuth_of_col(c), Grid::elevation_of_row(r));
      const int i = r * Grid::kCols + c;
      x[i] = static_cast<float>(p.x());
      y[i] = static_cast<float>(p.y());
      z[i] = static_cast<float>(p.z());
    }
  }
  REQUIRE(pano.build(x.data(), y.data(), z.data(), kN) == Status::kOk);
  int wrong = 0;
  for (int r = 0; r < Grid::kRows; ++r) {
    for (int c = 0; c < Grid::kCols; ++c) {
      const bool ok = pano.has_point(r, c) && std::fabs(pano.range(r, c) - range_of(r, c)) < 1e-4 &&
                      Grid::col_of_azimuth(Grid::azimuth_of_col(c)) == c &&
                      Grid::row_of_elevation(Grid::elevation_of_row(r)) == r;
      if (!ok && ++wrong <= 5) {  // the first few by name
        INFO("pixel " << r << ", " << c);
        CHECK(ok);
      }
    }
  }
  CHECK(wrong == 0);
}

TEST_CASE("azimuth wraps at +-180 deg into one column, the minimum range wins", "[perception]") {
  static Pano pano;
  // Straight behind: atan2(+0, -1) = +pi and atan2(-0, -1) = -pi are the same direction.
  const float x[4] = {-5.0f, -3.0f, -7.0f, 2.0f}, y[4] = {0.0f, -0.0f, 1e-7f, 0.0f}, z[4] = {0, 0, 0, 0};
  REQUIRE(pano.build(x, y, z, 4) == Status::kOk);
  const int row = Grid::row_of_elevation(0.0);
  CHECK(pano.has_point(row, 0));
  CHECK(pano.range(row, 0) == Approx(3.0));  // min of 5, 3, 7
  CHECK_FALSE(pano.has_point(row, 359));
  CHECK(pano.has_point(row, 180));  // straight ahead is the middle column
  CHECK(pano.range(row, 180) == Approx(2.0));
  // Straight up and down clamp to the first and last rows.
  const float ux[2] = {0, 0}, uy[2] = {0, 0}, uz[2] = {3, -3};
  REQUIRE(pano.build(ux, uy, uz, 2) == Status::kOk);
  CHECK(pano.stats().valid_pixels == 2);
}

TEST_CASE("normals on a plane point at the sensor, edges and corners have none", "[perception]") {
  static Pano pano;
  Points pts;
  // A corner: walls x = 4 and y = 4 meeting at (4, 4).
  aware::tools::add_rect(&pts, Vec3(4, -6, -2), Vec3(0, 10, 0), Vec3(0, 0, 4), 0.02);
  aware::tools::add_rect(&pts, Vec3(-6, 4, -2), Vec3(10, 0, 0), Vec3(0, 0, 4), 0.02);
  const Soa s(pts);
  REQUIRE(pano.build(s.x.data(), s.y.data(), s.z.data(), s.x.size()) == Status::kOk);
  const int row = Grid::row_of_elevation(0.0);
  const int c_wall = Grid::col_of_azimuth(-0.4);  // on the x = 4 wall
  REQUIRE(pano.has_normal(row, c_wall));
  CHECK(pano.normal(row, c_wall).dot(Vec3(-1, 0, 0)) > 0.999);
  const int c_wall2 = Grid::col_of_azimuth(1.2);  // on the y = 4 wall
  REQUIRE(pano.has_normal(row, c_wall2));
  CHECK(pano.normal(row, c_wall2).dot(Vec3(0, -1, 0)) > 0.999);
  const int c_edge = Grid::col_of_azimuth(kPi / 4);  // the corner line
  CHECK_FALSE(pano.has_normal(row, c_edge));
  // Depth edge: a near box in front of the far wall; its silhouette pixels have no normal.
  Points pts2;
  aware::tools::add_rect(&pts2, Vec3(8, -8, -3), Vec3(0, 16, 0), Vec3(0, 0, 6), 0.04);
  aware::tools::add_rect(&pts2, Vec3(3, -0.5, -0.5), Vec3(0, 1, 0), Vec3(0, 0, 1), 0.01);
  const Soa s2(pts2);
  REQUIRE(pano.build(s2.x.data(), s2.y.data(), s2.z.data(), s2.x.size()) == Status::kOk);
  // Both surfaces face -x: a normal mixing the two across the depth edge would be slanted.
  int normals = 0, slanted = 0;
  for (int r = 0; r < 180; ++r)
    for (int c = 0; c < 360; ++c) {
      if (!pano.has_normal(r, c)) continue;
      ++normals;
      slanted += pano.normal(r, c).dot(Vec3(-1, 0, 0)) < 0.99 ? 1 : 0;
    }
  CHECK(normals > 1000);
  CHECK(slanted == 0);
  CHECK(pano.has_normal(row, 180));  // the middle of the box face
  CHECK(pano.normal(row, 180).dot(Vec3(-1, 0, 0)) > 0.999);
}

TEST_CASE("the low-resolution map is the minimum over the pixels it covers", "[perception]") {
  static Pano pano;
  Points pts = aware::tools::random_scene(3);
  const Soa s(pts);
  REQUIRE(pano.build(s.x.data(), s.y.data(), s.z.data(), s.x.size()) == Status::kOk);
  for (int rl = 0; rl < 40; ++rl)
    for (int cl = 0; cl < 80; ++cl) {
      float m = Pano::kEmpty;
      for (int r = 0; r < 180; ++r)
        for (int c = 0; c < 360; ++c)
          if (r * 40 / 180 == rl && c * 80 / 360 == cl) m = std::min(m, pano.range(r, c));
      REQUIRE(pano.low_range(rl, cl) == m);
    }
}

TEST_CASE("bad points are rejected and counted, never projected", "[perception][fault]") {
  static Pano pano;
  const float nan = std::nanf(""), inf = std::numeric_limits<float>::infinity();
  const float x[5] = {nan, inf, 0.0f, 1.0f, 2.0f}, y[5] = {0, 0, 0, nan, 0}, z[5] = {0, 0, 0, 0, 0};
  CHECK(pano.build(x, y, z, 5) == Status::kNotFinite);
  CHECK(pano.stats().rejected_points == 4);
  CHECK(pano.stats().valid_pixels == 1);
  CHECK(pano.build(nullptr, nullptr, nullptr, 0) == Status::kOk);  // empty is fine
  CHECK(pano.stats().valid_pixels == 0);
}

TEST_CASE("ScanBlock carries the block by the pose increment and keeps the last N scans", "[perception]") {
  static ScanBlock<4096> block(ScanBlockConfig{.voxel_m = 0.1f, .max_scans = 3, .min_range_m = 0.3f,
                                               .max_range_m = 100.0f});
  const PointXYZ p{5.0f, 0.0f, 0.0f};
  const Mat3 I = Mat3::Identity();
  REQUIRE(block.update(I, Vec3::Zero(), &p, 1) == Status::kOk);
  // The vehicle moves 1 m forward: the old point is now 1 m closer, in the new body frame.
  REQUIRE(block.update(I, Vec3(-1.0, 0, 0), nullptr, 0) == Status::kOk);
  REQUIRE(block.size() == 1);
  CHECK(block.body_point(0).x() == Approx(4.0));
  // Turn 90 deg left: what was ahead is now on the right (-y).
  const Mat3 R = Eigen::AngleAxisd(-kPi / 2, Vec3::UnitZ()).toRotationMatrix();
  REQUIRE(block.update(R, Vec3::Zero(), nullptr, 0) == Status::kOk);
  CHECK(block.body_point(0).y() == Approx(-4.0).margin(1e-5));
  CHECK(block.age()[0] == 2);
  REQUIRE(block.update(I, Vec3::Zero(), nullptr, 0) == Status::kOk);  // age 3 = max_scans: gone
  CHECK(block.size() == 0);
}

TEST_CASE("ScanBlock voxel filter keeps the newest point per voxel", "[perception]") {
  static ScanBlock<4096> block(ScanBlockConfig{.voxel_m = 0.5f});
  const PointXYZ a{5.1f, 0.1f, 0.1f}, b{5.2f, 0.2f, 0.2f}, c{7.0f, 0.0f, 0.0f};
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), &a, 1) == Status::kOk);
  const PointXYZ scan2[2] = {b, c};
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), scan2, 2) == Status::kOk);
  REQUIRE(block.size() == 2);
  CHECK(block.body_point(0).x() == Approx(5.2));  // b replaced a in their voxel
  CHECK(block.age()[0] == 0);
  CHECK(block.stats().merged_in_voxel == 1);
}

TEST_CASE("ScanBlock at capacity drops the oldest points and counts them", "[perception]") {
  static ScanBlock<100> block(ScanBlockConfig{.voxel_m = 0.05f, .max_scans = 10});
  std::vector<PointXYZ> scan;
  for (int i = 0; i < 60; ++i) scan.push_back({5.0f, 0.1f * i, 0.0f});
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), scan.data(), scan.size()) == Status::kOk);
  for (auto& p : scan) p.z = 1.0f;  // a new scan somewhere else
  CHECK(block.update(Mat3::Identity(), Vec3::Zero(), scan.data(), scan.size()) == Status::kOverflow);
  CHECK(block.size() == 100);
  CHECK(block.stats().dropped_overflow == 20);
  int newest = 0;
  for (std::size_t i = 0; i < block.size(); ++i) newest += block.age()[i] == 0 ? 1 : 0;
  CHECK(newest == 60);  // all of the newest scan kept
}

TEST_CASE("ScanBlock grid is fixed in the odometry frame: a turning vehicle keeps its carried points", "[perception]") {
  // Points 0.12 m apart with a 0.1 m voxel: one per voxel where they were seen. A grid that turned
  // with the body would put pairs of them into one voxel and lose points every frame.
  static ScanBlock<8192> block(ScanBlockConfig{.voxel_m = 0.1f, .max_scans = 10});
  std::vector<PointXYZ> wall;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 25; ++j) wall.push_back({5.0f, -2.4f + 0.12f * i + 0.001f, -1.5f + 0.12f * j + 0.001f});
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), wall.data(), wall.size()) == Status::kOk);
  REQUIRE(block.size() == wall.size());
  const Mat3 turn = Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix();
  for (int f = 1; f < 9; ++f) {
    REQUIRE(block.update(turn, Vec3(0.05, -0.03, 0.0), nullptr, 0) == Status::kOk);
    CHECK(block.size() == wall.size());
  }
  CHECK(block.stats().merged_in_voxel == 0);
}

TEST_CASE("ScanBlock newest point wins its odometry-frame voxel after the vehicle moved and turned", "[perception]") {
  static ScanBlock<1024> block(ScanBlockConfig{.voxel_m = 0.5f});
  // Seen from the start pose: a point at (5.1, 0.1, 0.1).
  const PointXYZ a{5.1f, 0.1f, 0.1f};
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), &a, 1) == Status::kOk);
  // The vehicle moves 1 m forward and turns 90 deg left: T_curr_prev maps p_prev to
  // R^T (p_prev - (1, 0, 0)). The same spot is now at (0.1, -4.1, 0.1) in the body frame.
  const Mat3 R_prev_curr = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();
  const Mat3 R_cp = R_prev_curr.transpose();
  const Vec3 t_cp = -R_cp * Vec3(1.0, 0.0, 0.0);
  const PointXYZ scan[2] = {{0.2f, -4.2f, 0.2f},   // same world voxel [5, 5.5) x [0, 0.5) x [0, 0.5)
                            {0.2f, -4.7f, 0.2f}};  // one voxel further out along world x
  REQUIRE(block.update(R_cp, t_cp, scan, 2) == Status::kOk);
  REQUIRE(block.size() == 2);
  CHECK(block.stats().merged_in_voxel == 1);
  for (std::size_t i = 0; i < block.size(); ++i) CHECK(block.age()[i] == 0);  // the old point left
}

TEST_CASE("ScanBlock drops scan points beyond its per-scan capacity and says so", "[perception][fault]") {
  static ScanBlock<100, 10> block(ScanBlockConfig{.voxel_m = 0.05f});
  std::vector<PointXYZ> scan;
  for (int i = 0; i < 20; ++i) scan.push_back({5.0f, 0.1f * i, 0.0f});
  CHECK(block.update(Mat3::Identity(), Vec3::Zero(), scan.data(), scan.size()) == Status::kOverflow);
  CHECK(block.size() == 10);
  CHECK(block.stats().dropped_overflow == 10);
}

TEST_CASE("ScanBlock rejects NaN, Inf, too close and too far, a bad pose restarts the block", "[perception][fault]") {
  static ScanBlock<1000> block;
  const float nan = std::nanf("");
  const PointXYZ pts[5] = {{nan, 0, 0}, {std::numeric_limits<float>::infinity(), 0, 0}, {0.0f, 0.0f, 0.0f},
                           {1000.0f, 0, 0}, {3.0f, 0, 0}};
  REQUIRE(block.update(Mat3::Identity(), Vec3::Zero(), pts, 5) == Status::kOk);
  CHECK(block.size() == 1);
  CHECK(block.stats().rejected_invalid == 4);
  Mat3 bad = Mat3::Identity();
  bad(0, 0) = nan;
  CHECK(block.update(bad, Vec3::Zero(), pts + 4, 1) == Status::kNotFinite);
  CHECK(block.size() == 1);  // only the new scan
  CHECK(block.body_point(0).allFinite());
}

TEST_CASE("ScanBlock: the AVX-512 carry and the scalar loop give the same block, bit for bit", "[perception]") {
#if !defined(AWARE_SCANBLOCK_AVX512)
  aware::test::skip("this build has no AVX-512 path: both blocks would take the scalar loop, nothing to compare");
#endif
  // Revisited voxels (merges), a short range (points leave by range), a short window (by age) and
  // a capacity the scans overflow, so that every way out of the block is taken on both paths.
  ScanBlockConfig cfg{.voxel_m = 0.2f, .max_scans = 4, .min_range_m = 0.5f, .max_range_m = 14.0f};
  static ScanBlock<4096, 2048> wide(cfg);
  cfg.wide_carry = false;
  static ScanBlock<4096, 2048> scalar(cfg);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  std::vector<PointXYZ> scan;
  for (int f = 0; f < 40; ++f) {
    scan.clear();
    for (int i = 0; i < 1800; ++i) {  // a room 24 x 16 x 6 m, wall points at random
      const float a = U(rng), b = U(rng);
      switch (i % 3) {
        case 0: scan.push_back({12.0f * a, 8.0f * (i % 2 ? 1.0f : -1.0f), 3.0f * b}); break;
        case 1: scan.push_back({12.0f * (i % 2 ? 1.0f : -1.0f), 8.0f * a, 3.0f * b}); break;
        default: scan.push_back({12.0f * a, 8.0f * b, -3.0f}); break;
      }
    }
    scan[5].x = std::nanf("");
    const Mat3 R = Eigen::AngleAxisd(0.05 * U(rng), Vec3::UnitZ()).toRotationMatrix();
    const Vec3 t(0.3 * U(rng), 0.3 * U(rng), 0.05 * U(rng));
    REQUIRE(wide.update(R, t, scan.data(), scan.size()) == scalar.update(R, t, scan.data(), scan.size()));
    REQUIRE(wide.size() == scalar.size());
    for (std::size_t i = 0; i < wide.size(); ++i) {
      REQUIRE(std::memcmp(&wide.x()[i], &scalar.x()[i], sizeof(float)) == 0);
      REQUIRE(std::memcmp(&wide.y()[i], &scalar.y()[i], sizeof(float)) == 0);
      REQUIRE(std::memcmp(&wide.z()[i], &scalar.z()[i], sizeof(float)) == 0);
      REQUIRE(wide.age()[i] == scalar.age()[i]);
    }
  }
  CHECK(wide.stats().merged_in_voxel == scalar.stats().merged_in_voxel);
  CHECK(wide.stats().dropped_overflow == scalar.stats().dropped_overflow);
  CHECK(wide.stats().rejected_invalid == scalar.stats().rejected_invalid);
  CHECK(wide.stats().merged_in_voxel > 0);
  CHECK(wide.stats().dropped_overflow > 0);
  CHECK(wide.size() > 2000);
}

TEST_CASE("panorama of a ScanBlock through its transform equals the panorama of its body-frame points", "[perception]") {
  static ScanBlock<8192, 4096> block(ScanBlockConfig{.voxel_m = 0.1f});
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  std::vector<PointXYZ> scan;
  for (int f = 0; f < 6; ++f) {
    scan.clear();
    for (int i = 0; i < 1200; ++i) scan.push_back({8.0f, 2.0f * U(rng), 1.0f * U(rng)});  // a wall ahead
    const Mat3 R = Eigen::AngleAxisd(0.02, Vec3::UnitZ()).toRotationMatrix();
    REQUIRE(block.update(R, Vec3(-0.2, 0.1, 0.0), scan.data(), scan.size()) == Status::kOk);
  }
  REQUIRE(block.size() > 3000);
  std::vector<float> bx(block.size()), by(block.size()), bz(block.size());
  block.to_body(bx.data(), by.data(), bz.data());
  static Pano a, b;
  REQUIRE(a.build(block.x(), block.y(), block.z(), block.size(), block.R_body_block(), block.t_body_block()) ==
          Status::kOk);
  REQUIRE(b.build(bx.data(), by.data(), bz.data(), bx.size()) == Status::kOk);
  int valid = 0, normals = 0;
  for (int r = 0; r < Grid::kRows; ++r) {
    for (int c = 0; c < Grid::kCols; ++c) {
      REQUIRE(a.has_point(r, c) == b.has_point(r, c));
      if (!a.has_point(r, c)) continue;
      ++valid;
      REQUIRE(a.range(r, c) == b.range(r, c));
      REQUIRE((a.point(r, c) - b.point(r, c)).norm() == 0.0);
      REQUIRE(a.has_normal(r, c) == b.has_normal(r, c));
      normals += a.has_normal(r, c) ? 1 : 0;
    }
  }
  CHECK(valid > 500);
  CHECK(normals > 20);  // the comparison covered pixels with normals too
  // The block frame is not the body frame here: the wall was seen from six poses.
  CHECK(std::abs(block.x()[0] - bx[0]) > 0.1f);
}
