// LIO on simulated flights (accuracy, degeneracy, deskew) and on bad input.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>

#include "board/common/options.hpp"
#include "tools/eval/lio_flight.hpp"

using namespace aware;
using namespace aware::eval;

namespace {

LioFlightResult fly(const std::string& scene, double seconds, double yaw_rate, bool deskew = true) {
  LioFlightConfig cfg;
  cfg.scene = scene;
  cfg.seconds = seconds;
  cfg.yaw_rate_rad_s = yaw_rate;
  cfg.lio.deskew = deskew;
  LioFlightResult r;
  std::string error;
  const bool ok = fly_lio(cfg, &r, &error);
  INFO(error);
  REQUIRE(ok);
  return r;
}

double rmse_over_length_pct(const LioFlightResult& r) { return r.ape.rmse_m / r.ape.path_length_m * 100.0; }

double smallest_position_info(const LioFlightResult& r) {
  double m = 1e300;
  for (const auto& e : r.position_info) {
    if (e[2] > 0.0) m = std::min(m, e[0]);
  }
  return m;
}

}  // namespace

// The accuracy flights take minutes under sanitizers; there one short flight keeps the whole LIO
// path covered (the accuracy itself is checked in the optimised build).
#ifdef AWARE_SANITIZE
TEST_CASE("LIO flies a short simulated flight under sanitizers", "[lio]") {
  const LioFlightResult r = fly("building", 6.0, 2.0);
  CHECK(r.status.divergences == 0);
  CHECK(std::isfinite(r.ape.rmse_m));
}
#else
TEST_CASE("LIO drifts less than 1% of the distance in building and forest", "[lio]") {
  for (const char* scene : {"building", "forest"}) {
    const LioFlightResult r = fly(scene, 40.0, 0.0);
    INFO(scene << ": APE rmse " << r.ape.rmse_m << " m over " << r.ape.path_length_m << " m");
    CHECK(r.ape.path_length_m > 30.0);
    CHECK(rmse_over_length_pct(r) < 1.0);
    CHECK(r.status.divergences == 0);
  }
}

#ifdef AWARE_SHARED_DIR
TEST_CASE("LIO drifts less than 1% of the distance in the real mine map", "[lio]") {
  const LioFlightResult r = fly(std::string("map:") + AWARE_SHARED_DIR + "/maps/mine_drift_jinchuan.pcd", 40.0, 0.0);
  INFO("APE rmse " << r.ape.rmse_m << " m over " << r.ape.path_length_m << " m");
  CHECK(r.ape.path_length_m > 25.0);
  CHECK(rmse_over_length_pct(r) < 1.0);
}
#endif

TEST_CASE("in the long featureless tunnel the error grows along the axis and the status shows it", "[lio]") {
  const LioFlightResult tunnel = fly("tunnel-long", 40.0, 0.0);
  const LioFlightResult forest = fly("forest", 20.0, 0.0);
  const double t_info = smallest_position_info(tunnel), f_info = smallest_position_info(forest);
  INFO("tunnel: APE max " << tunnel.ape.max_m << " m, smallest position information " << t_info << "; forest: "
                          << forest.ape.max_m << " m, " << f_info);
  CHECK(tunnel.ape.max_m > 10.0 * forest.ape.max_m);
  CHECK(t_info < 0.1 * f_info);
  // The error at the end is along the tunnel (the ground truth's direction of travel).
  const auto& gt = tunnel.gt;
  const Eigen::Vector3d axis = (gt.back().p_world_m - gt[gt.size() / 2].p_world_m).normalized();
  const auto& a = tunnel.ape.alignment;
  const Eigen::Vector3d err = a.R * tunnel.est.back().p_world_m + a.t - gt.back().p_world_m;
  INFO("final error " << err.transpose() << ", axis " << axis.transpose());
  CHECK(std::fabs(err.dot(axis)) > 0.8 * err.norm());
}

TEST_CASE("the featureless tunnel's axis is left to the IMU: less drift than with its weak plane constraints", "[lio]") {
  LioFlightConfig cfg;
  cfg.scene = "tunnel-long";
  cfg.seconds = 40.0;
  LioFlightResult aware_of_it, not_aware;
  std::string error;
  REQUIRE(fly_lio(cfg, &aware_of_it, &error));
  cfg.lio.degenerate_info_min = 0.0;
  REQUIRE(fly_lio(cfg, &not_aware, &error));
  const LioFlightResult forest = fly("forest", 20.0, 0.0);
  INFO("APE max " << aware_of_it.ape.max_m << " m with the degeneracy rule, " << not_aware.ape.max_m << " m without; degenerate scans "
                  << aware_of_it.status.degenerate_scans << " of " << aware_of_it.status.scans << ", forest " << forest.status.degenerate_scans);
  // The rule engages in a good part of the flight, not in all of it: looking ahead along the tube
  // sees some axial relief.
  CHECK(aware_of_it.status.degenerate_scans > aware_of_it.status.scans / 10);
  CHECK(not_aware.status.degenerate_scans == 0);
  CHECK(forest.status.degenerate_scans == 0);
  CHECK(aware_of_it.ape.max_m < 0.5 * not_aware.ape.max_m);
}

namespace {

// 60 s in building at 2 rad/s with the calibration manoeuvre, the LIO refining `what` of a mount
// that is off by `realism` (the vehicle's true mount).
LioFlightResult fly_calibrating(const char* what, const sim::Realism& realism, std::uint64_t seed) {
  LioFlightConfig cfg;
  cfg.scene = "building";
  cfg.seconds = 60.0;
  cfg.yaw_rate_rad_s = 2.0;
  cfg.seed = seed;
  cfg.realism = realism;
  cfg.excite_circle_m = 0.15;
  cfg.excite_yaw_rad = 1.0;
  char why[200];
  const std::string key = std::string("estimate_calibration=") + what;
  REQUIRE(board::parse_mount(key.c_str(), &cfg.mount, why, sizeof why));
  LioFlightResult r;
  std::string error;
  const bool ok = fly_lio(cfg, &r, &error);
  INFO(error);
  REQUIRE(ok);
  return r;
}

}  // namespace

TEST_CASE("online calibration: a 1 deg / 3 ms error is corrected to within a third during a flight", "[lio]") {
  sim::Realism off;
  off.name = "calibration error";
  off.extrinsic_rotation_error_rad = 1.0 * kPi / 180.0;
  off.extrinsic_translation_error_m = 0.005;
  off.lidar_time_offset_s = 0.003;
  for (std::uint64_t seed : {1u, 2u}) {
    const LioFlightResult r = fly_calibrating("rotation,time", off, seed);
    INFO("seed " << seed << ": rotation " << r.extrinsic_rotation_error0_deg << " -> " << r.extrinsic_rotation_error_deg
                 << " deg, time offset " << r.time_offset_error0_ms << " -> " << r.time_offset_error_ms
                 << " ms, translation " << r.extrinsic_translation_error_mm << " mm, APE " << r.ape.rmse_m << " m");
    CHECK(r.extrinsic_rotation_error0_deg == Approx(1.0).epsilon(1e-6));
    CHECK(r.time_offset_error0_ms == Approx(3.0).epsilon(1e-6));
    CHECK(r.extrinsic_rotation_error_deg < 1.0 / 3.0);
    CHECK(r.time_offset_error_ms < 3.0 / 3.0);
    CHECK(r.extrinsic_translation_error_mm == Approx(5.0).epsilon(1e-6));  // not refined: left as it was
    CHECK(r.status.divergences == 0);
  }
}

TEST_CASE("a calibration flight in place stays over the start while it turns", "[lio]") {
  LioFlightConfig cfg;
  cfg.seconds = 8.0;
  cfg.yaw_rate_rad_s = 2.0;
  cfg.excite_circle_m = 0.15;
  cfg.in_place = true;
  LioFlightResult r;
  std::string error;
  REQUIRE(fly_lio(cfg, &r, &error));
  REQUIRE(r.gt.size() > 50);
  double far_m = 0.0, yaw_turned = 0.0;
  for (std::size_t i = 1; i < r.gt.size(); ++i) {
    far_m = std::max(far_m, (r.gt[i].p_world_m - r.gt.front().p_world_m).norm());
    yaw_turned += Eigen::AngleAxisd(r.gt[i - 1].q_world_body.inverse() * r.gt[i].q_world_body).angle();
  }
  CHECK(r.flown_m == 0.0);       // the pilot never moved along the path
  CHECK(far_m < 0.5);            // the excitation circle, its tilt and the tracking error only
  CHECK(yaw_turned > 0.8 * 2.0 * 8.0);  // it still turned at the yaw rate
  CHECK(r.status.divergences == 0);
}

TEST_CASE("the IMU is integrated without lag: from a perfect start the time offset stays within 0.5 ms", "[lio]") {
  // Holding each IMU sample until the next lags the state by half a sample (2.5 ms at 200 Hz);
  // the time-offset state would then settle there.
  const LioFlightResult r = fly_calibrating("time", sim::Realism{}, 1);
  INFO("time offset error " << r.time_offset_error_ms << " ms");
  CHECK(r.time_offset_error_ms < 0.5);
}

TEST_CASE("deskew matters at 8 rad/s of yaw", "[lio]") {
  const LioFlightResult with = fly("building", 20.0, 8.0, true);
  const LioFlightResult without = fly("building", 20.0, 8.0, false);
  INFO("APE rmse with deskew " << with.ape.rmse_m << " m, without " << without.ape.rmse_m << " m");
  CHECK(with.ape.rmse_m * 4.0 < without.ape.rmse_m);
}

#endif  // AWARE_SANITIZE

namespace {

// A small synthetic setup: the LIO task fed by hand with IMU at rest and scans of a box room.
struct Bench {
  std::unique_ptr<Lio> lio = std::make_unique<Lio>();
  std::vector<tasks::TimedPoint> room;
  Lio::Output out;
  std::int64_t t_ns = 0;
  Bench() {
    for (double u = -4; u <= 4; u += 0.1)
      for (double v = -2; v <= 3; v += 0.1) {
        room.push_back({6.0f, static_cast<float>(u), static_cast<float>(v), 0.0f});
        room.push_back({static_cast<float>(u + 2), 5.0f, static_cast<float>(v), 0.0f});
        room.push_back({static_cast<float>(u + 2), -4.0f, static_cast<float>(v), 0.0f});
        room.push_back({static_cast<float>(u + 2), static_cast<float>(v), -1.5f, 0.0f});
      }
    for (std::size_t i = 0; i < room.size(); ++i) room[i].dt_s = 0.1f * static_cast<float>(i) / room.size();
  }
  void imu_until(std::int64_t end_ns) {
    for (; t_ns < end_ns; t_ns += 5000000) {
      lio->add_imu({TimeNs(t_ns), Vec3::Zero(), Vec3(0, 0, 9.80665)});
    }
  }
  Status scan(const std::vector<tasks::TimedPoint>& pts) {
    const std::int64_t start = t_ns;
    imu_until(start + 100000000);
    return lio->process_scan(TimeNs(start), DurationNs::from_ms(100), pts.data(), pts.size(), &out);
  }
  bool finite() const { return out.state.p_world_m.allFinite() && out.state.R_world_body.allFinite(); }
};

}  // namespace

TEST_CASE("LIO initialises from still IMU, then holds still against a static room", "[lio]") {
  Bench b;
  CHECK(b.scan(b.room) == Status::kSkipped);  // still initialising
  b.imu_until(1200000000);
  CHECK(b.lio->status().phase == tasks::LioPhase::kRunning);
  for (int k = 0; k < 20; ++k) REQUIRE(b.scan(b.room) == Status::kOk);
  CHECK(b.out.state.p_world_m.norm() < 0.01);
  CHECK(b.lio->status().correspondences > 100);
  CHECK(b.lio->status().info_eigenvalues[0] > 0.0);
}

TEST_CASE("the registration planes are this scan's: none before the map exists, then the matched points", "[lio]") {
  Bench b;
  b.imu_until(1200000000);
  REQUIRE(b.scan(b.room) == Status::kOk);  // the first scan builds the map: no search, so no planes to report
  CHECK(b.lio->registration_planes().n == 0);
  REQUIRE(b.scan(b.room) == Status::kOk);
  const msg::RegistrationPlanes p = b.lio->registration_planes();
  REQUIRE(p.n > 0);
  std::size_t ok = 0;
  for (std::size_t i = 0; i < p.n; ++i) {
    if (!p.ok[i]) continue;
    ++ok;
    CHECK(p.n_world[i].norm() == Approx(1.0f).margin(1e-4));
  }
  CHECK(static_cast<int>(ok) >= b.lio->status().correspondences);  // the gate drops some matched points
}

TEST_CASE("LIO survives bad input with a status and never a NaN", "[lio][fault]") {
  Bench b;
  b.imu_until(1200000000);
  REQUIRE(b.scan(b.room) == Status::kOk);
  // NaN points are rejected and counted.
  auto bad = b.room;
  for (std::size_t i = 0; i < bad.size(); i += 7) bad[i].x_m = std::nanf("");
  CHECK(b.scan(bad) == Status::kOk);
  CHECK(b.lio->status().points_rejected >= bad.size() / 7);
  CHECK(b.finite());
  // An empty scan propagates and says so.
  CHECK(b.scan({}) == Status::kEmpty);
  CHECK(b.lio->status().empty_scans == 1);
  CHECK(b.finite());
  // IMU going backwards and non-finite IMU are rejected; a gap is counted.
  CHECK(b.lio->add_imu({TimeNs(b.t_ns - 20000000), Vec3::Zero(), Vec3(0, 0, 9.8)}) == Status::kOutOfOrder);
  CHECK(b.lio->add_imu({TimeNs(b.t_ns + 1000), Vec3(std::nan(""), 0, 0), Vec3(0, 0, 9.8)}) == Status::kNotFinite);
  CHECK(b.lio->status().imu_rejected == 2);
  b.t_ns += 300000000;  // 300 ms without IMU
  CHECK(b.scan(b.room) == Status::kOk);
  CHECK(b.lio->status().imu_gaps >= 1);
  CHECK(b.finite());
  // A scan older than the state is refused as stale.
  CHECK(b.lio->process_scan(TimeNs(0), DurationNs::from_ms(100), b.room.data(), b.room.size(), &b.out) ==
        Status::kStale);
  CHECK(b.out.state.p_world_m.allFinite());
}

TEST_CASE("the voxel map keeps probing intact through LRU evictions", "[lio][unit]") {
  tasks::VoxelMap<64, 4> map(1.0f);
  map.configure(1.0f, 0.0f);
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> cell(-20, 20);
  // Insert into many more voxels than fit; the most recent 64 must always be found.
  std::vector<Vec3f> recent;
  for (int k = 0; k < 5000; ++k) {
    const Vec3f p(cell(rng) + 0.5f, cell(rng) + 0.5f, cell(rng) + 0.5f);
    map.insert(p);
    recent.push_back(p);
    if (recent.size() > 64) recent.erase(recent.begin());
    REQUIRE(map.voxels() <= 64);
  }
  CHECK(map.evictions() > 4000);
  int found = 0;
  for (const auto& p : recent) {
    Vec3f nb[1];
    float d2[1];
    found += map.knn(p, 1, 0.01f, nb, d2) == 1 ? 1 : 0;
  }
  CHECK(found >= 60);  // the last 64 distinct voxels (repeats in the window make it fewer)
}

TEST_CASE("a full voxel keeps its points spread: a thin trunk seen from one side, then the other", "[lio][unit]") {
  tasks::VoxelMap<16, 8> map(0.5f);
  map.configure(0.5f, 0.05f);
  // A trunk of radius 0.15 m inside one 0.5 m voxel: many returns from its -x side first.
  const Vec3f c(0.25f, 0.25f, 0.25f);
  auto on_trunk = [&](float th, float z) { return Vec3f(c.x() + 0.15f * std::cos(th), c.y() + 0.15f * std::sin(th), z); };
  for (int i = 0; i < 40; ++i) map.insert(on_trunk(3.1416f + 0.6f * (i % 5 - 2) / 2.0f, 0.05f + 0.01f * i));
  // Later the +x side comes into view.
  for (int i = 0; i < 40; ++i) map.insert(on_trunk(0.6f * (i % 5 - 2) / 2.0f, 0.05f + 0.01f * i));
  float near_far_side = 1e9f;
  const Vec3f far_side = on_trunk(0.0f, 0.25f);
  map.for_each_near(c, 0.1f, [&](const Vec3f& q) { near_far_side = std::min(near_far_side, (q - far_side).norm()); });
  CHECK(map.points() == 8);
  CHECK(map.replacements() > 0);
  CHECK(near_far_side < 0.2f);  // first come, first kept would leave it 0.3 m (the diameter) away
}

TEST_CASE("the voxel map's k nearest equal a brute-force search over the query's voxel and its face neighbours",
          "[lio][unit]") {
  // The search skips a face neighbour that is farther than all k points already found; it must
  // still return exactly the k nearest of the seven voxels, in order.
  static tasks::VoxelMap<4096, 8> map(0.5f);
  map.configure(0.5f, 0.0f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-2.0f, 2.0f);
  std::vector<Vec3f> pts;
  for (int i = 0; i < 1200; ++i) {
    const Vec3f p(U(rng), U(rng), U(rng));
    if (map.insert(p)) pts.push_back(p);
  }
  REQUIRE(map.replacements() == 0);  // every inserted point is still stored
  REQUIRE(map.points() == pts.size());
  const auto voxel = [](float v) { return static_cast<int>(std::floor(v / 0.5f)); };
  int compared = 0;
  for (int q = 0; q < 2000; ++q) {
    const Vec3f p(U(rng), U(rng), U(rng));
    for (const int k : {1, 5, 8}) {
      const float max_d2 = 1.5f * 1.5f;
      std::vector<float> ref;
      for (const auto& s : pts) {
        const int dx = voxel(s.x()) - voxel(p.x()), dy = voxel(s.y()) - voxel(p.y()), dz = voxel(s.z()) - voxel(p.z());
        if (std::abs(dx) + std::abs(dy) + std::abs(dz) > 1) continue;  // not the voxel or a face neighbour
        const float d2 = (s - p).squaredNorm();
        if (d2 <= max_d2) ref.push_back(d2);
      }
      std::sort(ref.begin(), ref.end());
      Vec3f nb[8];
      float d2[8];
      const int n = map.knn(p, k, max_d2, nb, d2);
      REQUIRE(n == std::min<int>(k, static_cast<int>(ref.size())));
      for (int i = 0; i < n; ++i) {
        CHECK(d2[i] == ref[static_cast<std::size_t>(i)]);
        CHECK((nb[i] - p).squaredNorm() == d2[i]);
      }
      ++compared;
    }
  }
  CHECK(compared == 6000);
}

TEST_CASE("a state pushed away from the map is detected as lost registration and re-initialised in flight",
          "[lio][fault]") {
  Bench b;
  b.imu_until(1200000000);
  for (int k = 0; k <= tasks::LioConfig{}.lost_min_map_scans; ++k) REQUIRE(b.scan(b.room) == Status::kOk);
  CHECK(b.lio->status().matched_frac > 0.8);
  // Farther than a plane is searched (a smaller push the iterations pull back onto the walls).
  b.lio->kick(Vec3(6.0, 6.0, 3.0), Vec3::Zero());
  const Vec3 kicked = b.lio->state().p_world_m;
  const int lost = tasks::LioConfig{}.lost_scans;
  for (int k = 1; k < lost; ++k) {
    (void)b.scan(b.room);
    INFO("scan " << k << " after the kick, matched " << b.lio->status().matched_frac);
    CHECK(b.lio->status().lost_streak == k);
    CHECK(b.lio->status().resets == 0);
  }
  (void)b.scan(b.room);
  CHECK(b.lio->status().resets == 1);
  CHECK(b.lio->status().last_divergence == tasks::LioDivergence::kLostRegistration);
  CHECK(b.lio->status().phase == tasks::LioPhase::kRecovering);
  CHECK(b.out.valid);
  CHECK(b.out.recovering);
  CHECK(b.out.reset_counter == 1);
  // Re-anchored where the state was: the output does not jump, and the new map holds it there.
  CHECK((b.out.state.p_world_m - kicked).norm() < 0.05);
  const int recovery = tasks::LioConfig{}.recovery_scans;
  for (int k = 0; k < recovery; ++k) {
    REQUIRE(b.scan(b.room) == Status::kOk);
    CHECK(b.lio->status().matched_frac > 0.8);
  }
  CHECK(b.lio->status().phase == tasks::LioPhase::kRunning);
  CHECK_FALSE(b.out.recovering);
  CHECK((b.out.state.p_world_m - kicked).norm() < 0.05);
  CHECK(b.out.state.v_world_m_s.norm() < 0.05);
  CHECK(b.lio->status().resets == 1);
  // A young map does not count: the same push right after the reset is not detected as lost.
  b.lio->kick(Vec3(6.0, 6.0, 3.0), Vec3::Zero());
  for (int k = 0; k < lost + 2; ++k) (void)b.scan(b.room);
  CHECK(b.lio->status().resets == 1);
  CHECK(b.lio->status().lost_streak == 0);
}

TEST_CASE("an implausible speed re-initialises with the velocity zeroed, and without resets the filter stops",
          "[lio][fault]") {
  for (const bool resets : {true, false}) {
    INFO("reset_on_divergence " << resets);
    tasks::LioConfig c;
    c.reset_on_divergence = resets;
    Bench b;
    b.lio->configure(c);
    b.imu_until(1200000000);
    for (int k = 0; k < 5; ++k) REQUIRE(b.scan(b.room) == Status::kOk);
    b.lio->kick(Vec3::Zero(), Vec3(0.0, 0.0, 40.0));
    (void)b.scan(b.room);
    CHECK(b.lio->status().divergences == 1);
    CHECK(b.lio->status().last_divergence == tasks::LioDivergence::kSpeed);
    CHECK(b.finite());
    if (resets) {
      CHECK(b.lio->status().phase == tasks::LioPhase::kRecovering);
      CHECK(b.out.state.v_world_m_s.norm() < 1e-9);
      for (int k = 0; k < 12; ++k) (void)b.scan(b.room);
      CHECK(b.lio->status().phase == tasks::LioPhase::kRunning);
      CHECK(b.out.state.v_world_m_s.norm() < 0.05);
    } else {
      CHECK(b.lio->status().phase == tasks::LioPhase::kDiverged);
      CHECK(b.scan(b.room) == Status::kNumericalFailure);
    }
  }
}

TEST_CASE("the odometry at IMU rate carries the last scan's state through every sample since", "[lio][unit]") {
  Bench b;
  b.imu_until(1200000000);
  for (int k = 0; k < 5; ++k) REQUIRE(b.scan(b.room) == Status::kOk);
  const msg::ImuOdometry at_scan = b.lio->imu_odometry();
  CHECK(at_scan.valid);
  CHECK(at_scan.quality == 100);
  CHECK(at_scan.scan_stamp.ns == b.out.stamp.ns);
  CHECK((at_scan.p_world_m - b.out.state.p_world_m).norm() < 1e-3);
  // 100 ms of 1 m/s^2 forward: each sample moves it on, as p = a t^2 / 2 and v = a t would.
  const std::int64_t t0 = b.t_ns;
  for (int k = 1; k <= 20; ++k) {
    b.lio->add_imu({TimeNs(t0 + k * 5000000), Vec3::Zero(), Vec3(1.0, 0.0, 9.80665)});
    const msg::ImuOdometry& o = b.lio->imu_odometry();
    REQUIRE(o.stamp.ns == t0 + k * 5000000);
    CHECK(o.scan_stamp.ns == at_scan.scan_stamp.ns);
  }
  const msg::ImuOdometry& o = b.lio->imu_odometry();
  const double t = (o.stamp.ns - at_scan.scan_stamp.ns) * 1e-9;
  INFO("v " << o.v_world_m_s.transpose() << " p " << o.p_world_m.transpose() << " after " << t << " s");
  CHECK(o.v_world_m_s.x() - at_scan.v_world_m_s.x() == Approx(t).margin(0.01));
  CHECK(o.p_world_m.x() - at_scan.p_world_m.x() == Approx(at_scan.v_world_m_s.x() * t + 0.5 * t * t).margin(0.001));
  CHECK(std::fabs(o.v_world_m_s.z() - at_scan.v_world_m_s.z()) < 0.01);
  // Its uncertainty grew with the time since the scan.
  CHECK(o.velocity_covariance.trace() > at_scan.velocity_covariance.trace());
  CHECK(o.pose_covariance.block<3, 3>(3, 3).trace() > at_scan.pose_covariance.block<3, 3>(3, 3).trace());
}

TEST_CASE("ingest: a sample with a flipped high bit is refused and a real step is believed after three", "[lio][fault]") {
  tasks::Ingest in;
  const auto sample = [](int k, double gz, double az) {
    return msg::ImuSample{TimeNs(5000000LL * (k + 1)), Vec3(0.0, 0.0, gz), Vec3(0.0, 0.0, az)};
  };
  int k = 0;
  for (; k < 10; ++k) REQUIRE(in.check_imu(sample(k, 0.5 + 0.01 * k, 9.81)) == Status::kOk);
  CHECK(in.check_imu(sample(k++, 0.6 + 16.384, 9.81)) != Status::kOk);  // bit 14 of a 1 mrad/s field
  CHECK(in.check_imu(sample(k++, 0.61, 9.81 + 32.768)) != Status::kOk);  // bit 14 of a 2 mm/s^2 field
  CHECK(in.check_imu(sample(k++, 0.62, 9.81)) == Status::kOk);           // the stream goes on
  CHECK(in.stats().imu_spikes == 2);
  for (int i = 0; i < 3; ++i) CHECK(in.check_imu(sample(k++, 5.0 + 9.0, 9.81)) != Status::kOk);
  CHECK(in.check_imu(sample(k++, 5.0 + 9.0, 9.81)) == Status::kOk);  // the fourth in a row: a real step
  CHECK(in.check_imu(sample(k++, 5.0 + 9.01, 9.81)) == Status::kOk);
}
