// Safe flight corridor: the seed inside, every inflated obstacle point outside, open space left
// open, degenerate inputs, and the MPC kept off a wall the pilot pushes towards.
#include <catch2/catch.hpp>

#include <random>
#include <vector>

#include "tasks/mpc/mpc.hpp"
#include "tasks/sfc/sfc.hpp"
#include "support/corridor_check.hpp"

using namespace aware;
using namespace aware::tasks;

namespace {
constexpr int kH = 32;
using Builder = SfcBuilder<kH, 65536>;

struct Cloud {
  std::vector<float> x, y, z;
  void add(const Vec3& p) {
    x.push_back(static_cast<float>(p.x()));
    y.push_back(static_cast<float>(p.y()));
    z.push_back(static_cast<float>(p.z()));
  }
  std::size_t size() const { return x.size(); }
};

using aware::test::worst_inside;
}  // namespace

TEST_CASE("random point sets: the seed is inside and no inflated obstacle point is", "[sfc]") {
  static Builder sfc;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  static Corridor<kH> corridor;
  int shortened = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Cloud cloud;
    const int n = 50 + trial * 10;
    for (int i = 0; i < n; ++i) {
      const Vec3 p(6 * U(rng), 6 * U(rng), 3 * U(rng));
      if (p.norm() > 0.8) cloud.add(p);  // nothing within the margin of the vehicle
    }
    const Mat3 R = Eigen::AngleAxisd(3 * U(rng), Vec3::UnitZ()).toRotationMatrix();
    const Vec3 pos(10 * U(rng), 10 * U(rng), 2 * U(rng));
    const Vec3 ref = pos + R * Vec3(4 * U(rng), 4 * U(rng), U(rng));
    const Status st = sfc.build(cloud.x.data(), cloud.y.data(), cloud.z.data(), cloud.size(), R, pos, ref, &corridor);
    REQUIRE((st == Status::kOk || st == Status::kOverflow));
    const double r = sfc.stats().inflation_m;
    CHECK(r == Approx(0.55));
    // The (possibly shortened) seed is inside.
    const Vec3 dir = ref - pos;
    const double len = std::min(dir.norm(), sfc.config().max_seed_length_m);
    double keep = len;
    if (sfc.stats().seed_shortened) {
      ++shortened;
      keep = 0.0;  // find how far along it is still inside
      for (double t = 0.0; t <= len; t += 0.01)
        if (worst_inside(corridor, pos + dir.normalized() * t) <= 1e-9) keep = t;
    }
    for (double t = 0.0; t <= keep; t += 0.05) REQUIRE(worst_inside(corridor, pos + dir.normalized() * t) <= 1e-6);
    // Every obstacle point is at least r outside some face: its r-ball misses the polytope.
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Vec3 q = pos + R * Vec3(cloud.x[i], cloud.y[i], cloud.z[i]);
      REQUIRE(worst_inside(corridor, q) >= r - 1e-4);
    }
    CHECK(sfc.stats().halfspaces <= kH);
  }
  CHECK(shortened > 0);  // some references ran into obstacles
}

TEST_CASE("open space: only the box, which leaves the pilot's path alone", "[sfc]") {
  static Builder sfc;
  static Corridor<kH> corridor;
  const Vec3 pos(1, 2, 3);
  REQUIRE(sfc.build(nullptr, nullptr, nullptr, 0, Mat3::Identity(), pos, pos + Vec3(3, 0, 0), &corridor) ==
          Status::kOk);
  CHECK(corridor.size() == 6);
  CHECK(worst_inside(corridor, pos) <= -3.9);  // local_range (4 m) of room around the seed
  CHECK(worst_inside(corridor, pos + Vec3(3, 0, 0)) <= -3.9);

  // With the MPC: tracking with the corridor equals tracking without it (within 5 %).
  static MpcTask<30, kH> mpc;
  static MpcPlan<30> with, without;
  MpcInput<kH> in;
  in.state.p_world_m = pos;
  in.pilot.vel_world_m_s = Vec3(1.0, 0, 0);
  REQUIRE(mpc.step(in, &without) == Status::kOk);
  in.corridor = corridor;
  REQUIRE(mpc.step(in, &with) == Status::kOk);
  double e_with = 0, e_without = 0;
  for (int k = 0; k <= 30; ++k) {
    const Vec3 ref = pos + in.pilot.vel_world_m_s * (0.1 * k);
    e_with += (with.p[k] - ref).norm();
    e_without += (without.p[k] - ref).norm();
  }
  CHECK(e_with == Approx(e_without).epsilon(0.05));
}

TEST_CASE("the vehicle already inside the margin: its face keeps the margin so it backs off and never approaches",
          "[sfc][fault]") {
  static Builder sfc;
  static Corridor<kH> corridor;
  Cloud wall;
  for (double y = -3; y <= 3; y += 0.1)
    for (double z = -1; z <= 1; z += 0.1) wall.add(Vec3(0.4, y, z));  // a wall 0.4 m ahead
  // The pilot pushes into the wall.
  CHECK(sfc.build(wall.x.data(), wall.y.data(), wall.z.data(), wall.size(), Mat3::Identity(), Vec3::Zero(),
                  Vec3(3, 0, 0), &corridor) == Status::kDegraded);
  CHECK(sfc.stats().inside_margin);
  CHECK(sfc.stats().inflation_m == Approx(0.55));  // the margin is not given up
  CHECK(worst_inside(corridor, Vec3::Zero()) > 0.0);              // the face cuts the vehicle off
  CHECK(worst_inside(corridor, Vec3(-0.14, 0, 0)) > 0.0);
  CHECK(worst_inside(corridor, Vec3(-0.16, 0, 0)) <= 1e-9);       // 0.55 m from the wall
  CHECK(worst_inside(corridor, Vec3(-0.16, 0.3, 0)) <= 1e-9);     // and along it
  // Repeated frames while the pilot keeps pushing and the vehicle goes as far toward the wall as
  // the corridor lets it, or back to it when cut off: it ends 0.55 m from the wall.
  auto fly = [&](const SfcConfig& cfg) {
    sfc.configure(cfg);
    Vec3 p = Vec3::Zero();
    for (int frame = 0; frame < 50; ++frame) {
      Cloud body;  // the wall seen from p (body frame = world frame shifted)
      for (std::size_t i = 0; i < wall.size(); ++i) body.add(Vec3(wall.x[i], wall.y[i], wall.z[i]) - p);
      REQUIRE(sfc.build(body.x.data(), body.y.data(), body.z.data(), body.size(), Mat3::Identity(), p,
                        p + Vec3(3, 0, 0), &corridor) != Status::kInvalidArgument);
      double x = p.x() - 0.6;  // the farthest point toward the wall the corridor keeps
      while (x < p.x() + 0.4 && worst_inside(corridor, Vec3(x + 0.01, p.y(), p.z())) <= 1e-9) x += 0.01;
      p.x() = x;
    }
    return p.x();
  };
  CHECK(fly(SfcConfig{}) == Approx(-0.15).margin(0.011));
  // Configured to pass the face through the vehicle: it may slide along or back off, never
  // approach, but stays where it was caught (and a tracking error would become the next face).
  SfcConfig through;
  through.margin_faces = SfcConfig::MarginFaces::kThrough;
  sfc.configure(through);
  REQUIRE(sfc.build(wall.x.data(), wall.y.data(), wall.z.data(), wall.size(), Mat3::Identity(), Vec3::Zero(),
                    Vec3(3, 0, 0), &corridor) == Status::kDegraded);
  CHECK(worst_inside(corridor, Vec3::Zero()) <= 1e-9);
  CHECK(worst_inside(corridor, Vec3(0.05, 0, 0)) > 0.0);
  CHECK(worst_inside(corridor, Vec3(-0.3, 0, 0)) <= 1e-9);
  CHECK(worst_inside(corridor, Vec3(0, 0.3, 0)) <= 1e-9);
  CHECK(fly(through) == Approx(0.0).margin(1e-9));
  sfc.configure(SfcConfig{});
}

TEST_CASE("a passage narrower than twice the margin: the faces of both walls meet midway", "[sfc][fault]") {
  static Builder sfc;
  static Corridor<kH> corridor;
  Cloud walls;  // x = 0.3 and x = -0.5: 0.8 m across, the vehicle 0.1 m off the middle
  for (double y = -3; y <= 3; y += 0.1)
    for (double z = -2; z <= 2; z += 0.1) {
      walls.add(Vec3(0.3, y, z));
      walls.add(Vec3(-0.5, y, z));
    }
  REQUIRE(sfc.build(walls.x.data(), walls.y.data(), walls.z.data(), walls.size(), Mat3::Identity(), Vec3::Zero(),
                    Vec3(3, 0, 0), &corridor) == Status::kDegraded);
  CHECK(worst_inside(corridor, Vec3(-0.1, 0, 0)) <= 1e-6);  // the middle
  CHECK(worst_inside(corridor, Vec3(-0.1, 1.0, 0)) <= 1e-6);  // and along it
  CHECK(worst_inside(corridor, Vec3(-0.05, 0, 0)) > 0.0);
  CHECK(worst_inside(corridor, Vec3(-0.15, 0, 0)) > 0.0);
  // Closed loop with the MPC: the pilot pushes into one wall and each frame the vehicle ends 2 cm
  // nearer to it than planned (tracking error, which used to ratchet into the wall).
  static MpcTask<30, kH> mpc;
  static MpcPlan<30> plan;
  MpcInput<kH> in;
  in.pilot.vel_world_m_s = Vec3(1.0, 0.3, 0);
  double nearest_m = 1.0;
  for (int frame = 0; frame < 60; ++frame) {
    Cloud body;
    for (std::size_t i = 0; i < walls.size(); ++i)
      body.add(Vec3(walls.x[i], walls.y[i], walls.z[i]) - in.state.p_world_m);
    const Vec3 ref_end = in.state.p_world_m + in.pilot.vel_world_m_s * 3.0;
    (void)sfc.build(body.x.data(), body.y.data(), body.z.data(), body.size(), Mat3::Identity(), in.state.p_world_m,
                    ref_end, &in.corridor);
    const Status mst = mpc.step(in, &plan);
    REQUIRE(mst != Status::kInvalidArgument);
    in.state.p_world_m = plan.p[1] + Vec3(0.02, 0, 0);
    in.state.v_world_m_s = plan.v[1];
    in.state.a_world_m_s2 = plan.a[1];
    in.state.jerk_prev_m_s3 = plan.jerk[0];
    nearest_m = std::min({nearest_m, 0.3 - in.state.p_world_m.x(), in.state.p_world_m.x() + 0.5});
  }
  INFO("nearest " << nearest_m << " m, x " << in.state.p_world_m.x() << " m");
  CHECK(nearest_m > 0.25);                                       // no contact: the vehicle's radius is 0.25 m
  CHECK(in.state.p_world_m.x() == Approx(-0.1).margin(0.05));     // held near the middle
  CHECK(std::abs(in.state.p_world_m.z()) < 0.1);                  // not squeezed up or down out of it
  CHECK(in.state.p_world_m.y() > 1.0);                            // free to move along the passage
}

TEST_CASE("inside the margin the corridor says which way and how far to back off, and opposite walls cancel",
          "[sfc][fault]") {
  static Builder sfc;
  static Corridor<kH> corridor;
  auto wall_at = [](Cloud* c, double x) {
    for (double y = -3; y <= 3; y += 0.1)
      for (double z = -1; z <= 1; z += 0.1) c->add(Vec3(x, y, z));
  };
  Cloud one;
  wall_at(&one, 0.4);  // 0.15 m inside the 0.55 m margin
  REQUIRE(sfc.build(one.x.data(), one.y.data(), one.z.data(), one.size(), Mat3::Identity(), Vec3::Zero(), Vec3(0, 3, 0),
                    &corridor) == Status::kDegraded);
  const Vec3 b = sfc.stats().backup_body_m;
  CHECK(b.x() < -0.10);  // away from the wall, by about the depth of the nearest point (0.15 m)
  CHECK(b.x() >= -0.15);
  CHECK(std::abs(b.y()) < 0.01);
  CHECK(std::abs(b.z()) < 0.01);
  Cloud two;
  wall_at(&two, 0.4);
  wall_at(&two, -0.4);  // a passage 0.8 m wide: both walls inside the margin, the middle is best
  REQUIRE(sfc.build(two.x.data(), two.y.data(), two.z.data(), two.size(), Mat3::Identity(), Vec3::Zero(), Vec3(0, 3, 0),
                    &corridor) == Status::kDegraded);
  CHECK(sfc.stats().backup_body_m.norm() < 0.01);
  Cloud off_centre;
  wall_at(&off_centre, 0.3);
  wall_at(&off_centre, -0.5);
  REQUIRE(sfc.build(off_centre.x.data(), off_centre.y.data(), off_centre.z.data(), off_centre.size(), Mat3::Identity(),
                    Vec3::Zero(), Vec3(0, 3, 0), &corridor) == Status::kDegraded);
  CHECK(sfc.stats().backup_body_m.x() < -0.05);  // towards the middle
  Cloud far;
  wall_at(&far, 2.0);
  REQUIRE(sfc.build(far.x.data(), far.y.data(), far.z.data(), far.size(), Mat3::Identity(), Vec3::Zero(), Vec3(0, 3, 0),
                    &corridor) == Status::kOk);
  CHECK(sfc.stats().backup_body_m.norm() == 0.0);  // outside the margin: nothing to recover
}

TEST_CASE("a reference that leaves the map is clipped, bad input keeps the last corridor", "[sfc][fault]") {
  static Builder sfc;
  static Corridor<kH> corridor;
  REQUIRE(sfc.build(nullptr, nullptr, nullptr, 0, Mat3::Identity(), Vec3::Zero(), Vec3(1e6, 0, 0), &corridor) ==
          Status::kOk);
  CHECK(worst_inside(corridor, Vec3(6.0, 0, 0)) <= 0.0);
  CHECK(worst_inside(corridor, Vec3(10.5, 0, 0)) > 0.0);  // 6 m seed + 4 m box
  const std::size_t before = corridor.size();
  CHECK(sfc.build(nullptr, nullptr, nullptr, 0, Mat3::Identity(), Vec3(std::nan(""), 0, 0), Vec3::Zero(),
                  &corridor) == Status::kNotFinite);
  CHECK(corridor.size() == before);
  CHECK(sfc.stats().rejected_inputs == 1);
  Cloud c;
  c.add(Vec3(2, 0.0, 0.0));
  c.x.push_back(std::nanf(""));
  c.y.push_back(0);
  c.z.push_back(0);
  CHECK(sfc.build(c.x.data(), c.y.data(), c.z.data(), c.size(), Mat3::Identity(), Vec3::Zero(), Vec3(0, 3, 0),
                  &corridor) == Status::kOk);
  CHECK(sfc.stats().points_considered == 1);  // the NaN point was skipped
}

TEST_CASE("out of faces: the box shrinks so every point stays r away", "[sfc]") {
  static SfcBuilder<8, 4096> small;
  static Corridor<8> corridor;
  Cloud shell;  // a sphere of points around the vehicle
  std::mt19937_64 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int i = 0; i < 2000; ++i) shell.add(2.0 * Vec3(N(rng), N(rng), N(rng)).normalized());
  CHECK(small.build(shell.x.data(), shell.y.data(), shell.z.data(), shell.size(), Mat3::Identity(), Vec3::Zero(),
                    Vec3(1, 0, 0), &corridor) == Status::kOverflow);
  CHECK(small.stats().capacity_reached);
  for (std::size_t i = 0; i < shell.size(); ++i) {
    double w = -1e30;
    for (const auto& h : corridor) w = std::max(w, h.n.dot(Vec3(shell.x[i], shell.y[i], shell.z[i])) - h.d);
    REQUIRE(w >= small.stats().inflation_m - 1e-4);
  }
  double w0 = -1e30;
  for (const auto& h : corridor) w0 = std::max(w0, h.n.dot(Vec3::Zero()) - h.d);
  CHECK(w0 <= 1e-9);  // the vehicle is inside
}

TEST_CASE("the pilot pushes at a wall: the MPC inside the corridor keeps the margin", "[sfc]") {
  static Builder sfc;
  static MpcTask<30, kH> mpc;
  static MpcPlan<30> plan;
  MpcInput<kH> in;
  Cloud wall;  // wall at y = 2 (world = body here)
  for (double x = -6; x <= 6; x += 0.1)
    for (double z = -2; z <= 2; z += 0.1) wall.add(Vec3(x, 2.0, z));
  in.pilot.vel_world_m_s = Vec3(0.5, 2.0, 0);
  in.state.v_world_m_s = Vec3(0.0, 1.0, 0);
  for (int frame = 0; frame < 40; ++frame) {
    // The wall seen from the current position (body frame = world frame shifted).
    Cloud body;
    for (std::size_t i = 0; i < wall.size(); ++i)
      body.add(Vec3(wall.x[i], wall.y[i], wall.z[i]) - in.state.p_world_m);
    const Vec3 ref_end = in.state.p_world_m + in.pilot.vel_world_m_s * 3.0;
    (void)sfc.build(body.x.data(), body.y.data(), body.z.data(), body.size(), Mat3::Identity(), in.state.p_world_m,
                    ref_end, &in.corridor);
    REQUIRE(mpc.step(in, &plan) == Status::kOk);
    for (int k = 0; k <= 30; ++k) REQUIRE(2.0 - plan.p[k].y() >= 0.55 - 1e-3);
    in.state.p_world_m = plan.p[1];
    in.state.v_world_m_s = plan.v[1];
    in.state.a_world_m_s2 = plan.a[1];
    in.state.jerk_prev_m_s3 = plan.jerk[0];
  }
  CHECK(in.state.p_world_m.y() > 1.3);  // it went as close as the margin allows
}
