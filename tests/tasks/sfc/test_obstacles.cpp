// The corridor's obstacles (tasks/sfc/obstacles.hpp) alone, with stand-ins for the ScanBlock, the
// LIO map and the panorama: map points pulled toward the vehicle and capped, virtual walls raised
// in unseen directions and dropped once seen or passed, the corridor they give, the backup speed.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "tasks/panorama/panorama.hpp"
#include "tasks/sfc/obstacles.hpp"
#include "support/corridor_check.hpp"

using namespace aware;
using namespace aware::tasks;

namespace {
constexpr std::size_t kBlock = 1024, kMap = 64, kWalls = 4;
constexpr int kHalf = 7;
using Obs = SfcObstacles<kBlock, kMap, kWalls, kHalf>;
constexpr int kH = 32;
using Builder = SfcBuilder<kH, Obs::kCapacity>;

struct FakeBlock {  // body-frame points, as ScanBlock::to_body gives them
  std::vector<Vec3> pts;
  std::size_t size() const { return pts.size(); }
  void to_body(float* x, float* y, float* z) const {
    for (std::size_t i = 0; i < pts.size(); ++i) {
      x[i] = static_cast<float>(pts[i].x());
      y[i] = static_cast<float>(pts[i].y());
      z[i] = static_cast<float>(pts[i].z());
    }
  }
};

struct FakeMap {  // world-frame points; for_each_near as VoxelMap's (a cube of half-size half_m)
  std::vector<Vec3f> pts;
  template <class F>
  void for_each_near(const Vec3f& c, float half_m, F&& f) const {
    for (const auto& p : pts)
      if ((p - c).cwiseAbs().maxCoeff() <= half_m) f(p);
  }
};

struct FakePano {  // returns in the pixels marked
  using Grid = PanoramaGrid<180, 360>;
  std::vector<bool> hit = std::vector<bool>(180 * 360, false), memory = std::vector<bool>(180 * 360, false);
  bool has_point(int r, int c) const { return hit[static_cast<std::size_t>(r * 360 + c)]; }
  bool remembered(int r, int c) const { return memory[static_cast<std::size_t>(r * 360 + c)]; }
  float range_m = 1.0f;  // every marked pixel's range
  float range(int, int) const { return range_m; }
  static std::size_t at(const Vec3& u_body) {
    return static_cast<std::size_t>(Grid::row_of_elevation(std::asin(u_body.normalized().z())) * 360 +
                                    Grid::col_of_azimuth(std::atan2(u_body.y(), u_body.x())));
  }
  void see(const Vec3& u_body) { hit[at(u_body)] = true; }
  void remember(const Vec3& u_body) { hit[at(u_body)] = memory[at(u_body)] = true; }
};

using aware::test::worst_inside;
}  // namespace

TEST_CASE("map points come in pulled toward the vehicle by the gap, and beyond the capacity are counted", "[sfc]") {
  static Obs obs;
  SfcConfig cfg;
  cfg.map_gap_m = 0.3;
  obs.configure(cfg);
  FakeBlock block;
  block.pts = {Vec3(5, 0, 0)};
  FakeMap map;
  map.pts = {Vec3f(12, 3, 0), Vec3f(10, 1, 0.2f), Vec3f(10, 30, 0)};  // world; the last is far away
  const Mat3 R = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();  // facing +y
  const Vec3 p(10, 1, 0);
  obs.begin(block);
  obs.add_map_points(map, R, p);
  REQUIRE(obs.size() == 3);  // the block's point, two map points (the far one is out of reach)
  CHECK(obs.x()[0] == 5.0f);
  // (12, 3, 0) is 2 right of and 2 ahead of the vehicle facing +y: body (2, -2, 0), 2.83 m away.
  const Vec3 b(obs.x()[1], obs.y()[1], obs.z()[1]);
  CHECK(b.norm() == Approx(std::sqrt(8.0) - 0.3).margin(1e-5));
  CHECK(b.normalized().x() == Approx(1 / std::sqrt(2.0)).margin(1e-5));
  CHECK(b.normalized().y() == Approx(-1 / std::sqrt(2.0)).margin(1e-5));
  // A point nearer than the gap lands on the vehicle (the corridor then shrinks), never beyond it.
  CHECK(Vec3(obs.x()[2], obs.y()[2], obs.z()[2]).norm() < 1e-6);
  // More map points than MapPoints: the rest are dropped and counted.
  for (int i = 0; i < 100; ++i) map.pts.push_back(Vec3f(11, 1 + 0.01f * i, 0));
  obs.begin(block);
  obs.add_map_points(map, R, p);
  CHECK(obs.size() == 1 + kMap);
  CHECK(obs.stats().map_points_dropped == 100 + 2 - kMap);  // the far one is never visited
}

TEST_CASE("pushing into unseen space raises one virtual wall, dropped once that direction is seen", "[sfc]") {
  static Obs obs;
  SfcConfig cfg;
  obs.configure(cfg);  // unseen_obstacle_m = 0.6: 0.05 m beyond radius + margin (0.55 m)
  FakeBlock block;
  FakePano pano;
  const Mat3 R = Mat3::Identity();
  const Vec3 p(0, 0, 1), still = Vec3::Zero();
  const Vec3 ref_end = p + Vec3(4.5, 0, 0);  // the pilot wants to go 4.5 m ahead
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, still, ref_end);
  REQUIRE(obs.walls().size() == 1);
  CHECK(obs.stats().unseen_walls_added == 1);
  CHECK(obs.stats().push_unseen);
  CHECK((obs.walls()[0].point - Vec3(0.6, 0, 1)).norm() < 1e-12);
  CHECK(obs.size() == Obs::kWallPoints);  // a 15 x 15 patch across the direction
  double xmin = 1e9, xmax = -1e9, ymax = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    xmin = std::min<double>(xmin, obs.x()[i]);
    xmax = std::max<double>(xmax, obs.x()[i]);
    ymax = std::max<double>(ymax, std::fabs(obs.y()[i]));
  }
  CHECK(xmin == Approx(0.6).margin(1e-5));
  CHECK(xmax == Approx(0.6).margin(1e-5));
  CHECK(ymax == Approx(0.4 * kHalf).margin(1e-5));
  // The same push again: the wall is kept (in the world frame), not duplicated.
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p + Vec3(0.02, 0, 0), still, ref_end + Vec3(0.02, 0, 0));
  CHECK(obs.walls().size() == 1);
  CHECK(obs.stats().unseen_walls_added == 1);
  CHECK(obs.x()[0] == Approx(0.58).margin(1e-5));  // 0.02 m nearer now
  // The corridor built on it lets the vehicle go at most 0.05 m into the unseen space.
  static Builder builder;
  builder.configure(cfg);
  msg::SafeCorridor<kH> out;
  REQUIRE(sfc_frame(builder, obs, block, static_cast<const FakeMap*>(nullptr), pano, R, p, still, ref_end, &out) ==
          Status::kOk);
  CHECK(worst_inside(out.faces, p + Vec3(0.04, 0, 0)) <= 0.0);
  CHECK(worst_inside(out.faces, p + Vec3(0.06, 0, 0)) > 0.0);
  CHECK(builder.stats().seed_shortened);     // the push is refused ...
  CHECK(obs.stats().push_unseen);           // ... because that space is unseen
  CHECK(out.backup_world_m_s.isZero(0.0));  // 0.8 m from the wall: outside the margin
  // A near return the panorama only remembers (its point is not among the obstacles): still unseen.
  pano.remember(Vec3(1, 0, 0));
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, still, ref_end);
  CHECK(obs.walls().size() == 1);
  // A remembered return beyond where the wall stands (0.6 + 0.55 m) shows the space before it free.
  pano.range_m = 3.0f;
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, still, ref_end);
  CHECK(obs.walls().empty());
  CHECK_FALSE(obs.stats().push_unseen);
  // The direction is seen now (a live return straight ahead): the wall goes, and no new one comes.
  pano = FakePano{};
  pano.see(Vec3(1, 0, 0));
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, still, ref_end);
  CHECK(obs.walls().empty());
  CHECK(obs.size() == 0);
}

TEST_CASE("only a return within a few degrees of the push shows it free, and a faster push meets the wall sooner",
          "[sfc]") {
  static Obs obs;
  obs.configure(SfcConfig{});
  FakeBlock block;
  const Mat3 R = Mat3::Identity();
  const Vec3 p = Vec3::Zero(), ref_end(3, 0, 0);
  FakePano pano;  // a live return 6 deg off the push (through a gap, or off a wall farther along)
  pano.range_m = 5.0f;
  pano.see(Vec3(std::cos(6 * kPi / 180), std::sin(6 * kPi / 180), 0));
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, Vec3::Zero(), ref_end);
  CHECK(obs.walls().size() == 1);  // not evidence that the space straight ahead is free
  FakePano near;  // 2 deg off: that is
  near.range_m = 5.0f;
  near.see(Vec3(std::cos(2 * kPi / 180), std::sin(2 * kPi / 180), 0));
  static Obs obs2;
  obs2.configure(SfcConfig{});
  obs2.begin(block);
  obs2.add_unseen_walls(near, R, p, Vec3::Zero(), ref_end);
  CHECK(obs2.walls().empty());
  // At 2 m/s toward unseen space the wall stands 0.6 m + 0.3 s of reaction + 1 m of braking at 2 m/s^2; the
  // sideways part of the velocity does not count.
  static Obs fast;
  fast.configure(SfcConfig{});
  fast.begin(block);
  fast.add_unseen_walls(pano, R, p, Vec3(2, 1.5, 0), ref_end);
  REQUIRE(fast.walls().size() == 1);
  CHECK(fast.walls()[0].point.x() == Approx(0.6 + 2.0 * 0.3 + 1.0).margin(1e-12));
}

TEST_CASE("a virtual wall behind the vehicle or far away is dropped, and at most MaxWalls are kept", "[sfc]") {
  static Obs obs;
  obs.configure(SfcConfig{});
  FakeBlock block;
  FakePano pano;
  const Mat3 R = Mat3::Identity();
  obs.begin(block);
  obs.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(), Vec3(3, 0, 0));
  REQUIRE(obs.walls().size() == 1);
  // The vehicle got past the wall (its estimate jumped): the wall is behind it and goes.
  obs.begin(block);
  obs.add_unseen_walls(pano, R, Vec3(2, 0, 0), Vec3::Zero(), Vec3(2, 0, 0));  // no push: nothing new
  CHECK(obs.walls().empty());
  // Pushes in many directions (on a 55 deg cone around +x: each more than 0.6 rad from the next, none
  // opposite another): no more than MaxWalls at once, the oldest replaced.
  for (int k = 0; k < 8; ++k) {
    const double a = k * kPi / 4, c = 55.0 * kPi / 180.0;
    obs.begin(block);
    obs.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(),
                         3.0 * Vec3(std::cos(c), std::sin(c) * std::cos(a), std::sin(c) * std::sin(a)));
  }
  CHECK(obs.walls().size() == kWalls);
  CHECK(obs.stats().unseen_walls_added == 1 + 8);
  CHECK(obs.size() == kWalls * Obs::kWallPoints);
}

TEST_CASE("the backup velocity is the builder's vector times the gain, capped, and zero outside the margin",
          "[sfc]") {
  SfcConfig cfg;
  cfg.backup_gain_1_s = 1.0;
  cfg.backup_speed_m_s = 0.5;
  const Mat3 R = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();
  CHECK(backup_velocity_world(cfg, R, Vec3::Zero()).isZero(0.0));
  const Vec3 slow = backup_velocity_world(cfg, R, Vec3(0.2, 0, 0));  // 0.2 m inside: 0.2 m/s
  CHECK((slow - Vec3(0, 0.2, 0)).norm() < 1e-12);                     // body x is world y
  const Vec3 fast = backup_velocity_world(cfg, R, Vec3(0, -2.0, 0));
  CHECK((fast - Vec3(0.5, 0, 0)).norm() < 1e-12);  // capped at 0.5 m/s
  cfg.backup_gain_1_s = 0.0;                        // off
  CHECK(backup_velocity_world(cfg, R, Vec3(0, -2.0, 0)).isZero(0.0));
}


TEST_CASE("space the vehicle flew through needs no virtual wall, and only along its own trail", "[sfc]") {
  static Obs obs;
  obs.configure(SfcConfig{});
  FakeBlock block;
  FakePano pano;  // nothing seen anywhere: a sensor that cannot look down
  const Mat3 R = Mat3::Identity();
  // The vehicle climbed from z = 0 to z = 3 straight up, then the pilot wants to go back down.
  for (int k = 0; k <= 30; ++k) obs.note_position(Vec3(0, 0, 0.1 * k));
  const Vec3 p(0, 0, 3);
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, Vec3::Zero(), p + Vec3(0, 0, -3));
  CHECK(obs.walls().empty());
  CHECK_FALSE(obs.stats().push_unseen);
  CHECK(obs.stats().flown_frames == 1);
  // Down and 0.5 m to the side is not where it was: a wall.
  obs.begin(block);
  obs.add_unseen_walls(pano, R, p, Vec3::Zero(), p + Vec3(0.5, 0, -1.0));
  CHECK(obs.walls().size() == 1);
  CHECK(obs.stats().push_unseen);
  // Descending faster: the wall would stand farther down, the trail still covers it (3 m of trail).
  static Obs fast;
  fast.configure(SfcConfig{});
  for (int k = 0; k <= 30; ++k) fast.note_position(Vec3(0, 0, 0.1 * k));
  fast.begin(block);
  fast.add_unseen_walls(pano, R, p, Vec3(0, 0, -1.5), p + Vec3(0, 0, -3));
  CHECK(fast.walls().empty());
  // From 1 m below the trail's bottom the push down goes beyond it: a wall.
  fast.begin(block);
  fast.add_unseen_walls(pano, R, Vec3(0, 0, 0.3), Vec3::Zero(), Vec3(0, 0, -2.7));
  CHECK(fast.walls().size() == 1);
  // A wall raised on the way up is dropped once the vehicle has flown through where it stands.
  static Obs up;
  up.configure(SfcConfig{});
  up.begin(block);
  up.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(), Vec3(0, 0, 3));
  REQUIRE(up.walls().size() == 1);
  for (int k = 0; k <= 20; ++k) up.note_position(Vec3(0, 0, 0.1 * k));  // a trail up to 2 m (the wall at 0.8 m)
  up.begin(block);
  up.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(), Vec3::Zero());
  CHECK(up.walls().empty());
  // Turned off: the same descent meets a wall.
  static Obs off;
  SfcConfig cfg;
  cfg.trail_tolerance_m = 0.0;
  off.configure(cfg);
  for (int k = 0; k <= 30; ++k) off.note_position(Vec3(0, 0, 0.1 * k));
  off.begin(block);
  off.add_unseen_walls(pano, R, p, Vec3::Zero(), p + Vec3(0, 0, -3));
  CHECK(off.walls().size() == 1);
}

TEST_CASE("the near-field memory keeps a wall the sensor no longer sees, forgets it far away, and ignores stray returns",
          "[sfc]") {
  static NearFieldMemory<1024> mem;
  mem.configure(NearFieldConfig{});  // 0.1 m cells, kept within 3.5 m, two returns make an obstacle
  const Mat3 R = Mat3::Identity();
  // A wall 2 m ahead seen twice, and one stray return 1.5 m to the left.
  std::vector<msg::PointXYZ> scan;
  for (int i = -5; i <= 5; ++i) scan.push_back({2.05f, 0.1f * i + 0.05f, 0.05f});
  mem.update(scan.data(), scan.size(), R, Vec3::Zero());
  std::vector<msg::PointXYZ> stray = {{0.05f, 1.55f, 0.05f}};
  mem.update(stray.data(), stray.size(), R, Vec3::Zero());
  CHECK(mem.size() == 12);
  int obstacles = 0;
  mem.for_each_obstacle([&](const Vec3&) { ++obstacles; });
  CHECK(obstacles == 0);  // each cell hit once so far
  mem.update(scan.data(), scan.size(), R, Vec3::Zero());
  obstacles = 0;
  double xmin = 1e9;
  mem.for_each_obstacle([&](const Vec3& q) {
    ++obstacles;
    xmin = std::min(xmin, q.x());
  });
  CHECK(obstacles == 11);  // the wall, not the stray return
  CHECK(xmin == Approx(2.05).margin(1e-9));  // cell centres
  // The vehicle moves 1.7 m toward the wall: the sensor (1 m minimum range) sees nothing, the wall stays.
  mem.update(nullptr, 0, R, Vec3(1.7, 0, 0));
  static Obs obs;
  SfcConfig cfg;
  obs.configure(cfg);
  for (int k = 0; k < 2; ++k) obs.remember_scan(scan.data(), scan.size(), R, Vec3::Zero());
  obs.remember_scan(nullptr, 0, R, Vec3(1.7, 0, 0));
  FakeBlock block;
  obs.begin(block);
  obs.add_near_field(R, Vec3(1.7, 0, 0));
  CHECK(obs.size() == 11);
  CHECK(obs.x()[0] == Approx(0.35).margin(1e-5));  // 0.35 m ahead, in the body frame
  // Farther than 3.5 m it is forgotten (the stray cell too), and a point beyond 3 m is never taken in.
  mem.update(nullptr, 0, R, Vec3(-4.0, 0, 0));
  CHECK(mem.size() == 0);
  std::vector<msg::PointXYZ> far = {{3.5f, 0.0f, 0.0f}};
  mem.update(far.data(), far.size(), R, Vec3::Zero());
  CHECK(mem.size() == 0);
  // Full: further cells are counted, not stored.
  static NearFieldMemory<16> small;
  small.configure(NearFieldConfig{});
  small.update(scan.data(), scan.size(), R, Vec3::Zero());
  std::vector<msg::PointXYZ> more;
  for (int i = 0; i < 10; ++i) more.push_back({1.05f, 0.1f * i + 0.05f, 0.05f});
  small.update(more.data(), more.size(), R, Vec3::Zero());
  CHECK(small.size() == 16);
  CHECK(small.stats().full_dropped == 5);
}

TEST_CASE("the backup never moves the vehicle toward unseen space", "[sfc]") {
  static Obs obs;
  SfcConfig cfg;
  obs.configure(cfg);
  static Builder builder;
  builder.configure(cfg);
  FakeBlock block;
  block.pts = {Vec3(0.3, 0, 0)};  // a wall 0.3 m ahead: inside the 0.55 m margin
  const Mat3 R = Mat3::Identity();
  const Vec3 p = Vec3::Zero();
  msg::SafeCorridor<kH> out;
  FakePano behind_seen;  // a return straight behind: backing away is toward seen space
  behind_seen.range_m = 5.0f;
  behind_seen.see(Vec3(-1, 0, 0));
  const Status st_behind_seen =
      sfc_frame(builder, obs, block, static_cast<const FakeMap*>(nullptr), behind_seen, R, p, Vec3::Zero(), p, &out);
  CHECK((st_behind_seen == Status::kOk || st_behind_seen == Status::kDegraded));  // degraded: the vehicle is inside the margin
  CHECK(out.backup_world_m_s.x() < -0.1);
  FakePano nothing;  // behind unseen: no backing into it
  const Status st_nothing =
      sfc_frame(builder, obs, block, static_cast<const FakeMap*>(nullptr), nothing, R, p, Vec3::Zero(), p, &out);
  CHECK((st_nothing == Status::kOk || st_nothing == Status::kDegraded));  // degraded: the vehicle is inside the margin
  CHECK(out.backup_world_m_s.isZero(0.0));
}

TEST_CASE("inside the margin the face keeps it (keep) or only where the way back is seen (seen)", "[sfc]") {
  using MF = SfcConfig::MarginFaces;
  FakeBlock block;
  block.pts = {Vec3(0.3, 0, 0)};  // 0.25 m inside the 0.55 m margin
  const Mat3 R = Mat3::Identity();
  const Vec3 p = Vec3::Zero();
  FakePano behind_seen;
  behind_seen.range_m = 5.0f;
  behind_seen.see(Vec3(-1, 0, 0));
  const FakePano nothing;
  // Whether the vehicle (the origin) is cut off: the face keeps the margin (x <= -0.25).
  auto cut_off = [&](MF mode, const FakePano& pano) {
    static Obs obs;
    static Builder builder;
    SfcConfig cfg;
    cfg.margin_faces = mode;
    obs.configure(cfg);
    builder.configure(cfg);
    msg::SafeCorridor<kH> out;
    (void)sfc_frame(builder, obs, block, static_cast<const FakeMap*>(nullptr), pano, R, p, Vec3::Zero(),
                    Vec3(3, 0, 0), &out);
    return worst_inside(out.faces, p) > 1e-9;
  };
  CHECK(cut_off(MF::kKeep, behind_seen));
  CHECK(cut_off(MF::kKeep, nothing));
  CHECK(cut_off(MF::kKeepWhereSeen, behind_seen));
  CHECK_FALSE(cut_off(MF::kKeepWhereSeen, nothing));  // backing out would go where no scan has shown
  CHECK_FALSE(cut_off(MF::kThrough, behind_seen));
}

TEST_CASE("a push the other way drops the virtual wall behind it (or, configured, keeps it where it stood)", "[sfc]") {
  for (const bool drop : {false, true}) {
    static Obs obs;
    SfcConfig cfg;
    cfg.unseen_drop_opposite = drop;
    obs.configure(cfg);
    obs.forget();
    FakeBlock block;
    FakePano pano;  // nothing seen
    const Mat3 R = Mat3::Identity();
    const std::uint64_t added0 = obs.stats().unseen_walls_added;
    obs.begin(block);
    obs.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(), Vec3(3, 0, 0));  // push +x
    obs.begin(block);
    obs.add_unseen_walls(pano, R, Vec3::Zero(), Vec3::Zero(), Vec3(0, 3, 0));  // then +y: both stand
    REQUIRE(obs.walls().size() == 2);
    // Then -x from 0.1 m on: by default the +x wall goes; kept, it stays where it was raised, so
    // the reversal gains no room toward it.
    obs.begin(block);
    obs.add_unseen_walls(pano, R, Vec3(0.1, 0, 0), Vec3::Zero(), Vec3(-3, 0, 0));
    INFO("drop_opposite " << drop);
    CHECK(obs.walls().size() == (drop ? 2u : 3u));
    bool plus_x = false;
    for (const auto& w : obs.walls()) plus_x = plus_x || w.normal.x() > 0.5;
    CHECK(plus_x == !drop);
    if (!drop) {
      for (const auto& w : obs.walls())
        if (w.normal.x() > 0.5) CHECK(w.point.x() == Approx(SfcConfig{}.unseen_obstacle_m));
    }
    CHECK(obs.stats().unseen_walls_added - added0 == 3);
  }
}
