// Closed-loop flights through the SIL board: every method, every fault, bad input.
#include <catch2/catch.hpp>

#include <filesystem>
#include <memory>
#include <fstream>
#include <algorithm>
#include <cstring>
#include <sstream>

#include "tools/sil/flight.hpp"
#include "tools/quantize/quantize.hpp"
#include "tools/quantize/states_io.hpp"
#include "tasks/sfc/sfc.hpp"
#include "tools/sim/world.hpp"

using namespace aware;

namespace {

std::string slurp(const std::string& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A number field of a flat JSON object (our writers put one space after the colon).
double field(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

sil::SilConfig flight(const std::string& method, const std::string& fault, double seconds) {
  sil::SilConfig c;
  c.scene = "tunnel";
  c.method = method;
  c.fault = fault;
  c.duration_s = seconds;
  c.clock = sil::SilClockKind::kSim;  // the same flight on any machine, sanitizers included
  c.out_dir = "/tmp/aware_test_sil_" + method.substr(0, method.find(':')) + (fault.empty() ? "" : "_" + fault);
  return c;
}

void check_outputs(const sil::SilConfig& c) {
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  for (const char* k : {"ape_rmse_m", "ape_max_m", "drift_rate_pct", "min_clearance_m", "frame_ms_p99",
                        "yaw_rate_abs_mean", "lambda_obs_mean", "path_length_m"}) {
    CHECK(std::isfinite(field(m, k)));
  }
  CHECK(m.find("\"diverged\": false") != std::string::npos);
  CHECK(field(m, "setpoints_rejected") == 0);
  std::vector<sim::StampedPose> gt, est;
  std::string error;
  REQUIRE(sim::read_tum(c.out_dir + "/gt.tum", &gt, &error));
  REQUIRE(sim::read_tum(c.out_dir + "/est.tum", &est, &error));
  CHECK(est.size() == gt.size());
  CHECK(est.size() > 5);
  const std::string timing = slurp(c.out_dir + "/timing.json");
  CHECK(timing.find("\"tasks\": {\"ingest\"") != std::string::npos);
  const std::string trace = slurp(c.out_dir + "/trace.csv");
  CHECK(std::count(trace.begin(), trace.end(), '\n') > 5);
}

}  // namespace

#ifdef AWARE_SANITIZE
constexpr double kScale = 0.5;  // sanitizer builds fly shorter (same code paths, faults included)
#else
constexpr double kScale = 1.0;
#endif

TEST_CASE("a short closed-loop flight per method completes with finite metrics", "[sim][sil]") {
  for (const char* method : {"fixed-slow", "fixed-fast", "static:500"}) {
    const sil::SilConfig c = flight(method, "", 8.0 * kScale);
    std::string error;
    const auto rc = sil::run_sil(c, &error);
    INFO(method << ": " << error);
    REQUIRE(rc == 0);
    check_outputs(c);
    const std::string m = slurp(c.out_dir + "/metrics.json");
    if (std::string(method) == "fixed-fast") CHECK(field(m, "yaw_rate_abs_mean") > 5.0);
    if (std::string(method) == "fixed-slow") CHECK(field(m, "yaw_rate_abs_mean") == Approx(1.0).margin(0.3));
    CHECK(field(m, "path_length_m") > 3.0 * kScale);  // it flew (about 1 m/s after the hover)
  }
}

TEST_CASE("with the simulated clock a flight is reproducible to the last digit", "[sim][sil]") {
  sil::SilConfig a = flight("static:500", "", 3.0);
  a.out_dir = "/tmp/aware_test_sil_repro_a";  // its own directories: ctest runs the others in parallel
  sil::SilConfig b = a;
  b.out_dir = "/tmp/aware_test_sil_repro_b";
  std::string error;
  REQUIRE(sil::run_sil(a, &error) == 0);
  REQUIRE(sil::run_sil(b, &error) == 0);
  const std::string est = slurp(a.out_dir + "/est.tum");
  CHECK(est.size() > 100);
  CHECK(est == slurp(b.out_dir + "/est.tum"));
  CHECK(slurp(a.out_dir + "/trace.csv") == slurp(b.out_dir + "/trace.csv"));
  CHECK(slurp(a.out_dir + "/timing.json").find("\"clock\": \"sim\"") != std::string::npos);
}

TEST_CASE("tilted and rolled mounts fly end to end: a 30 deg pitched-down Avia, a 90 deg rolled Mid-70", "[sim][sil]") {
  struct Case {
    const char* name;
    models::LidarModel sensor;
    double rpy[3], xyz[3];
  };
  for (const Case& k : {Case{"avia_pitched", models::kAvia, {0.0, 30.0, 0.0}, {0.1, 0.0, -0.05}},
                        Case{"mid70_rolled", models::kMid70, {90.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}}) {
    sil::SilConfig c = flight("static:500", "", 12.0 * kScale);
    c.scene = "building";
    c.sensor = k.sensor;
    for (int i = 0; i < 3; ++i) {
      c.mount.lidar_rpy_deg[i] = k.rpy[i];
      c.mount.lidar_xyz_m[i] = k.xyz[i];
    }
    c.out_dir = std::string("/tmp/aware_test_sil_mount_") + k.name;
    std::string error;
    const auto rc = sil::run_sil(c, &error);
    INFO(k.name << ": " << error);
    REQUIRE(rc == 0);
    check_outputs(c);
    const std::string m = slurp(c.out_dir + "/metrics.json");
    INFO(m);
    CHECK(field(m, "ape_rmse_m") < 0.1);
    CHECK(field(m, "collisions") == 0);
    CHECK(field(m, "path_progress") > 0.8);
    CHECK(m.find("\"lidar_rpy_deg\": [" + std::string(k.rpy[0] == 90.0 ? "90, 0, 0" : "0, 30, 0") + "]") !=
          std::string::npos);
  }
}

TEST_CASE("a realism profile changes the flight and is recorded, ideal is the flight without one", "[sim][sil]") {
  sil::SilConfig ideal = flight("fixed-fast", "", 4.0);
  ideal.scene = "building";
  ideal.out_dir = "/tmp/aware_test_sil_realism_ideal";
  sil::SilConfig harsh = ideal;
  harsh.out_dir = "/tmp/aware_test_sil_realism_harsh";
  std::string error;
  REQUIRE(sim::load_realism("harsh", &harsh.realism, &error));
  REQUIRE(sil::run_sil(ideal, &error) == 0);
  REQUIRE(sil::run_sil(harsh, &error) == 0);
  check_outputs(harsh);
  CHECK(slurp(ideal.out_dir + "/est.tum") != slurp(harsh.out_dir + "/est.tum"));
  const std::string m = slurp(harsh.out_dir + "/metrics.json");
  CHECK(m.find("\"realism\": {\"profile\": \"harsh\"") != std::string::npos);
  CHECK(m.find("\"mount_true\"") != std::string::npos);
  CHECK(slurp(ideal.out_dir + "/metrics.json").find("\"mount_true\"") == std::string::npos);
}

TEST_CASE("every fault is survived with a status and finite outputs", "[sim][sil][fault]") {
  for (const char* fault : {"lidar-dropout", "imu-gap", "nan-points", "clock-jump", "overrun", "pilot-loss"}) {
    const sil::SilConfig c = flight("static:500", fault, 10.0 * kScale);
    std::string error;
    const auto rc = sil::run_sil(c, &error);
    INFO(fault << ": " << error);
    REQUIRE(rc == 0);
    check_outputs(c);
    const std::string m = slurp(c.out_dir + "/metrics.json");
    if (std::string(fault) == "nan-points") CHECK(field(m, "points_rejected") > 1000);
    if (std::string(fault) == "overrun") CHECK(field(m, "deadline_misses") >= 1);
  }
}

TEST_CASE("an odometry pushed metres away re-initialises in flight, holds, and flies on without contact",
          "[sim][sil][fault]") {
  // In the building the push (3 m, 0.7 m/s, 29 deg of yaw) leaves the scans without their map: the filter
  // must notice (in some scenes the iterations pull it onto a wrong alignment unseen; README).
  sil::SilConfig c = flight("static:500", "lio-kick", 20.0 * kScale);
  c.scene = "building";
  std::string error;
  REQUIRE(sim::load_realism("nominal", &c.realism, &error));
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  CHECK(field(m, "lio_resets") >= 1);
  // Lost (no plane near the pushed state) or, where a few scans match again onto a worse fit, a jump.
  CHECK((m.find("\"lio_first_divergence\": \"lost_registration\"") != std::string::npos ||
         m.find("\"lio_first_divergence\": \"registration_jump\"") != std::string::npos));
  const double kicked_s = 1.5 + c.duration_s / 2;  // the fault's time (after the 1.5 s hover)
  CHECK(field(m, "lio_first_reset_s") > kicked_s);
  CHECK(field(m, "lio_first_reset_s") < kicked_s + 1.0);
  CHECK(field(m, "lio_recovered_s") < field(m, "lio_first_reset_s") + 3.0);
  CHECK(field(m, "ape_after_recovery_m") < 0.3);
  CHECK(field(m, "collisions") == 0);
  CHECK(field(m, "min_clearance_m") > 0.25);
  CHECK(field(m, "path_progress") > 0.8);  // a second of hold, then on along the path
  CHECK(m.find("\"diverged\": false") != std::string::npos);
}

#ifndef AWARE_SANITIZE  // the flight below is this one (sanitizer builds fly shorter ones)
TEST_CASE("a push the registration pulls onto a wrong alignment is caught as a registration jump", "[sim][sil][fault]") {
  // In the subway the same push is matched again one scan later, onto a worse fit: no scan streak
  // is lost, the collapse and the fit that does not come back are what show it.
  sil::SilConfig c = flight("static:500", "lio-kick", 30.0);
  c.scene = "subway";
  c.seed = 2;
  c.out_dir += "_subway";
  std::string error;
  REQUIRE(sim::load_realism("nominal", &c.realism, &error));
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  // The push is what the first divergence says; what happens later in the flight (a second reset on
  // the biases here, on some machines) depends on the last bits of libm's results.
  CHECK(m.find("\"lio_first_divergence\": \"registration_jump\"") != std::string::npos);
  CHECK(field(m, "lio_resets") >= 1);
  CHECK(field(m, "lio_first_reset_s") < 1.5 + 15.0 + 1.0);
  CHECK(field(m, "lio_recovered_s") < field(m, "lio_first_reset_s") + 3.0);
  CHECK(field(m, "ape_after_recovery_m") < 0.3);
  CHECK(field(m, "collisions") == 0);
}
#endif

#if defined(AWARE_SHARED_DIR) && !defined(AWARE_SANITIZE)  // two 30 s flights in a real map
TEST_CASE("the corridor keeps its memory across an odometry reset: a wall seen before it stays an obstacle",
          "[sim][sil][sfc]") {
  // The shared mine map, a pilot pushing into the wall: 7 s in, the wall fills the view at 1-2 m where
  // the young LIO map has nothing, the registration counts as lost and the LIO re-anchors at the same
  // pose. Forgetting the corridor's near-field memory then left that wall unknown beside the vehicle
  // (the ablation below reaches it); kept, the plan holds off it.
  sil::SilConfig c = flight("static:500", "", 30.0);
  c.scene = "map:" AWARE_SHARED_DIR "/maps/mine_drift_jinchuan.pcd";
  c.pilot = "wall-push";
  c.seed = 4;
  std::string error;
  REQUIRE(sim::load_realism("nominal", &c.realism, &error));
  // The memory alone, with the faces of the corridor before 2026-12-24 (through the vehicle inside
  // the margin): the default faces hold this pilot off the wall even without the memory.
  c.margin_faces = tasks::SfcConfig::MarginFaces::kThrough;
  c.corridor_memory_on_reset = false;
  c.out_dir = "/tmp/aware_test_sil_reset_forget";
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string forget = slurp(c.out_dir + "/metrics.json");
  INFO(forget);
  REQUIRE(field(forget, "lio_resets") >= 1);  // the scenario: if no reset happens, this test checks nothing
  CHECK(field(forget, "collisions_seen") > 0);
  c.corridor_memory_on_reset = true;
  c.out_dir = "/tmp/aware_test_sil_reset_keep";
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string keep = slurp(c.out_dir + "/metrics.json");
  INFO(keep);
  CHECK(field(keep, "lio_resets") >= 1);
  CHECK(field(keep, "collisions_seen") == 0);
  CHECK(field(keep, "min_clearance_seen_m") > 0.25);
  c.margin_faces = tasks::SfcConfig::MarginFaces::kKeep;  // the default stack
  c.out_dir = "/tmp/aware_test_sil_reset_default";
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string dflt = slurp(c.out_dir + "/metrics.json");
  INFO(dflt);
  CHECK(field(dflt, "collisions_seen") == 0);
  CHECK(field(dflt, "min_clearance_seen_m") > 0.25);
}
#endif

TEST_CASE("bad flags, scenes, files and methods are refused with one line", "[sim][sil][fault]") {
  sil::SilConfig c;
  std::string error;
  bool help = false;
  CHECK_FALSE(sil::parse_sil_args({"--scene", "tunnel"}, &c, &error, &help));
  CHECK(error == "--out DIR is required");
  CHECK_FALSE(sil::parse_sil_args({"--duration", "abc", "--out", "/tmp/x"}, &c, &error, &help));
  CHECK_FALSE(sil::parse_sil_args({"--sensor", "velodyne", "--out", "/tmp/x"}, &c, &error, &help));
  CHECK_FALSE(sil::parse_sil_args({"--fault", "meteor", "--out", "/tmp/x"}, &c, &error, &help));
  CHECK_FALSE(sil::parse_sil_args({"--wat"}, &c, &error, &help));
  CHECK_FALSE(sil::parse_sil_args({"--clock", "sundial", "--out", "/tmp/x"}, &c, &error, &help));
  CHECK(error == "unknown clock 'sundial' (wall, sim)");
  REQUIRE(sil::parse_sil_args({"--clock", "sim", "--out", "/tmp/x"}, &c, &error, &help));
  CHECK(c.clock == sil::SilClockKind::kSim);
  c = sil::SilConfig{};
  REQUIRE(sil::parse_sil_args({"--out", "/tmp/aware_test_sil_bad"}, &c, &error, &help));
  c.duration_s = 2.0;
  for (const auto& [scene, method] : std::vector<std::pair<std::string, std::string>>{
           {"moon", "static:500"}, {"map:/nonexistent.pcd", "static:500"}, {"tunnel", "static:-5"},
           {"tunnel", "wobble"}, {"tunnel", "aware"}}) {
    c.scene = scene;
    c.method = method;
    error.clear();
    CHECK(sil::run_sil(c, &error) == 2);
    CHECK_FALSE(error.empty());
    CHECK(error.find('\n') == std::string::npos);
  }
}

TEST_CASE("start_along_m: the flight starts that far along the expert path", "[sim][sil]") {
  sil::SilConfig c = flight("static:500", "", 2.0);
  c.scene = "spine";
  c.seed = 3;
  c.start_along_m = 60.0;
  c.out_dir = "/tmp/aware_test_sil_start_along";
  std::string error;
  REQUIRE(sil::run_sil(c, &error) == 0);
  // The path the flight would have flown from its start, generated as the flight generates it.
  sim::Scene sc;
  sim::SceneOptions so;
  so.seed = 3;
  so.length_m = c.start_along_m + c.duration_s * 1.6 + 20.0;
  REQUIRE(sim::make_scene("spine", so, &sc, &error));
  Eigen::Vector3d at = sc.path.back();
  double along = 0.0;
  for (std::size_t k = 1; k < sc.path.size(); ++k) {
    const double seg = (sc.path[k] - sc.path[k - 1]).norm();
    if (along + seg >= c.start_along_m) {
      at = sc.path[k - 1] + (sc.path[k] - sc.path[k - 1]) * ((c.start_along_m - along) / seg);
      break;
    }
    along += seg;
  }
  std::istringstream gt(slurp(c.out_dir + "/gt.tum"));
  double t = 0, x = 0, y = 0, z = 0;
  gt >> t >> x >> y >> z;
  INFO("first true position " << x << ' ' << y << ' ' << z << ", the path 60 m along " << at.transpose());
  CHECK((Eigen::Vector3d(x, y, z) - at).norm() < 0.1);
  CHECK((at - sc.path.front()).norm() > 20.0);  // not the path's start
  CHECK(slurp(c.out_dir + "/metrics.json").find("\"start_along_m\": 60") != std::string::npos);

  c.start_along_m = 1e4;  // beyond the path: refused, with a reason
  c.whole_path = true;
  error.clear();
  CHECK(sil::run_sil(c, &error) == 2);
  CHECK(error.find("along a path of") != std::string::npos);
}

TEST_CASE("method aware flies a policy file calibrated on states recorded in flight", "[sim][sil][policy]") {
  namespace q = aware::tools::quantize;
  // 1. Record the encoded states of a static flight.
  sil::SilConfig rec = flight("static:500", "", 5.0 * kScale);
  rec.out_dir = "/tmp/aware_test_sil_record";
  rec.record_states = rec.out_dir + ".states";
  std::string error;
  REQUIRE(sil::run_sil(rec, &error) == 0);
  std::vector<tasks::policy::PolicyInput> states;
  REQUIRE(q::read_states(rec.record_states, &states, &error));
  CHECK(field(slurp(rec.out_dir + "/metrics.json"), "states_recorded") == static_cast<double>(states.size()));
  REQUIRE(states.size() > 20);
  for (const auto& s : states)
    for (float v : s.state) REQUIRE(std::abs(v) <= 4.0f);  // normalised, finite
  // 2. Quantize a (random, untrained) network on them and write the policy file.
  auto fp = std::make_unique<tasks::policy::FloatPolicy>();
  q::random_policy(11, fp.get());
  REQUIRE(q::write_float_checkpoint("/tmp/aware_test_sil_policy.f32", *fp, {}, &error));
  auto qp = std::make_unique<tasks::policy::QuantPolicy>();
  REQUIRE(q::quantize_policy(*fp, states, {.rounding = q::WeightRounding::kNearest}, qp.get(), nullptr, &error));
  CHECK(q::evaluate(*fp, *qp, states).max_abs_err <= 0.02);
  const std::string file = "/tmp/aware_test_sil_policy.int8";
  REQUIRE(q::write_quant_policy(file, *qp, tasks::policy::StateEncoding{}, &error));
  // 3. Fly it: the weights come from the network, one decision every hold_frames frames.
  sil::SilConfig c = flight("aware", "", 5.0 * kScale);
  c.policy_file = file;
  const auto rc = sil::run_sil(c, &error);
  INFO(error);
  REQUIRE(rc == 0);
  check_outputs(c);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  const double decisions = field(m, "policy_inferences"), held = field(m, "policy_held_frames");
  const int hold = tasks::policy::ActionMap{}.hold_frames;
  CHECK(decisions + held > 20);
  CHECK(held >= (hold - 1) * (decisions - 1));
  CHECK(held <= (hold - 1) * decisions);
  const models::VehicleModel vm{};
  CHECK(field(m, "lambda_obs_mean") != Approx(500.0));
  CHECK(field(m, "lambda_obs_mean") >= vm.weights_min.lambda_obs);
  CHECK(field(m, "lambda_obs_mean") <= vm.weights_max.lambda_obs);
  // 4. A corrupt policy file is refused with its reason.
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(1000);
    f.put('\x5a');
  }
  error.clear();
  CHECK(sil::run_sil(c, &error) == 2);
  CHECK(error.find("checksum") != std::string::npos);
}

// The pilot keeps pushing toward the nearest wall; the corridor must hold in every scene: no
// collision, and the vehicle's surface stays the corridor margin (0.3 m) away from the map.
static void wall_push(const char* scene) {
  sil::SilConfig c = flight("static:500", "", 12.0 * kScale);
  c.scene = scene;
  c.pilot = "wall-push";
  c.out_dir = std::string("/tmp/aware_test_sil_wallpush_") + scene;
  std::string error;
  const auto rc = sil::run_sil(c, &error);
  INFO(scene << ": " << error);
  REQUIRE(rc == 0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  CHECK(field(m, "collisions") == 0);
  const tasks::SfcConfig sfc;
  CHECK(field(m, "min_clearance_m") - sfc.vehicle_radius_m >= sfc.margin_m - 0.02);
  // The stack was fed returns from the map, and touched none of what it saw.
  CHECK(field(m, "seen_cells") > 1000);
  CHECK(field(m, "collisions_seen") == 0);
  const bool never_seen_nearest = m.find("\"min_clearance_seen_m\": null") != std::string::npos;
  CHECK((never_seen_nearest || field(m, "min_clearance_seen_m") >= field(m, "min_clearance_m")));
  // It did move (along or away from the walls; sanitizer builds fly half as long).
  CHECK(field(m, "path_length_m") > 1.0 * kScale);
  CHECK(field(m, "corridor_violation_max_m") < 0.1);  // the plans kept the corridor (soft slack only)
}

#define AWARE_WALL_PUSH_TEST(scene) \
  TEST_CASE("wall-push pilot: the corridor holds in " scene, "[sim][sil][sfc]") { wall_push(scene); }
AWARE_WALL_PUSH_TEST("spine")
AWARE_WALL_PUSH_TEST("subway")
AWARE_WALL_PUSH_TEST("building")
// In the featureless long tunnel the position along the axis comes from the IMU alone (the LIO's
// degeneracy rule); the flight controller flies that estimate, velocity included.
AWARE_WALL_PUSH_TEST("tunnel-long")
AWARE_WALL_PUSH_TEST("tunnel")
AWARE_WALL_PUSH_TEST("lava-tube")
AWARE_WALL_PUSH_TEST("forest")
AWARE_WALL_PUSH_TEST("karst-cave")

// The Mid-360 sees the narrow shared map all round, so right after take-off the vehicle is within
// the margin of walls, floor and ceiling at once; the faces that kept the margin there left room
// only far off and the plans dived for it at up to 3.7 m/s, into a wall (seeds 1, 2 and 4, in the
// first 3.5 s). Now the faces give way to the backup point (SfcConfig::give_way_beyond_m).
TEST_CASE("wall-push pilot with a Mid-360 in the narrow shared map: inside the margin on every side nothing is touched",
          "[sim][sil][sfc]") {
  for (int seed : {1, 4}) {
    sil::SilConfig c = flight("static:500", "", 5.0);
    c.scene = "map:" AWARE_SHARED_DIR "/maps/subt_urban_lower_floor_5cm.pcd";
    c.sensor = models::kMid360;
    c.pilot = "wall-push";
    c.seed = static_cast<std::uint64_t>(seed);
    c.out_dir = "/tmp/aware_test_sil_mid360_push_" + std::to_string(seed);
    std::string error;
    REQUIRE(sim::load_realism("nominal", &c.realism, &error));
    REQUIRE(sil::run_sil(c, &error) == 0);
    const std::string m = slurp(c.out_dir + "/metrics.json");
    INFO("seed " << seed << ": " << m);
    CHECK(field(m, "collisions") == 0);
    CHECK(field(m, "min_clearance_m") > tasks::SfcConfig{}.vehicle_radius_m + 0.05);
  }
}

// A level Avia sees nothing straight up: in the shaft the corridor stops the climb at the bottom,
// and the flight says why (issue 26: progress or a hold with its reason, never a contact).
TEST_CASE("shaft: a level sensor holds the climb at the bottom and says it would climb into unseen space",
          "[sim][sil][sfc]") {
  sil::SilConfig c = flight("static:500", "", 24.0);  // about 9 m of gallery, then the climb
  c.scene = "shaft";
  c.seed = 1;
  c.out_dir = "/tmp/aware_test_sil_shaft";
  std::string error;
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  CHECK(field(m, "collisions") == 0);
  CHECK(field(m, "min_clearance_m") > 0.5);
  CHECK(field(m, "push_unseen_above_frames") > 20);
  CHECK(field(m, "push_unseen_below_frames") == 0);
  CHECK(m.find("\"stop_reason\": \"unseen_above\"") != std::string::npos);
  CHECK(field(m, "path_progress") < 0.8);
}

namespace {
// Share of the trace's frames from t0 on whose heading faces back down the adit (|yaw| > 135 deg:
// the end wall), and the first such frame's time (-1: none).
std::pair<double, double> facing_back(const std::string& trace_csv, double t0) {
  std::istringstream in(slurp(trace_csv));
  std::string line;
  std::getline(in, line);  // header: t_s,yaw_rad,...
  int frames = 0, back = 0;
  double first = -1.0;
  while (std::getline(in, line)) {
    const double t = std::strtod(line.c_str(), nullptr);
    const double yaw = std::strtod(line.c_str() + line.find(',') + 1, nullptr);
    const bool b = std::fabs(yaw) > 135.0 * kPi / 180.0;
    if (b && first < 0.0) first = t;
    if (t < t0) continue;
    ++frames;
    back += b ? 1 : 0;
  }
  return {frames > 0 ? static_cast<double>(back) / frames : 0.0, first};
}

// A static:500 flight of one seed under the nominal realism profile.
sil::SilConfig nominal_flight(const char* scene, std::uint64_t seed, double duration_s, const char* out_dir) {
  sil::SilConfig c = flight("static:500", "", duration_s);
  c.scene = scene;
  c.seed = seed;
  std::string error;
  REQUIRE(sim::load_realism("nominal", &c.realism, &error));
  c.out_dir = out_dir;
  return c;
}
}  // namespace

#ifndef AWARE_SANITIZE  // behaviour of one chaotic flight: the Release build's
TEST_CASE("adit: the IMU-aware score turns toward the only wall across the axis (behind) and fixed-slow does not",
          "[sim][sil][perception]") {
  // The adit runs on past the sensor's range ahead and is closed 4 m behind the start: the only
  // geometry that fixes the position along it lies behind the direction of travel.
  sil::SilConfig c = nominal_flight("adit", 2, 40.0, "/tmp/aware_test_sil_adit");
  std::string error;
  c.observability.rotation_prior_rad = 0.002;
  c.observability.unknown_prior_isotropic = 0.5;
  c.observability.look_at_unseen_push = true;  // it flies away from what it looks at
  c.observability.lio_view_information = false;  // the panorama predicts the wall behind; the LIO never saw it
  REQUIRE(sil::run_sil(c, &error) == 0);
  const auto [back, first] = facing_back(c.out_dir + "/trace.csv", 5.0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m << "\nfacing the end wall " << back << " of the frames after 5 s, first at " << first << " s");
  CHECK(first > 0.0);
  CHECK(first < 10.0);
  CHECK(back > 0.5);
  CHECK(field(m, "collisions") == 0);
  CHECK(field(m, "path_progress") > 0.8);

  sil::SilConfig f = c;
  f.method = "fixed-slow";
  f.observability = tasks::ObservabilityConfig{};
  f.out_dir = "/tmp/aware_test_sil_adit_fixed";
  REQUIRE(sil::run_sil(f, &error) == 0);
  const auto [back_fixed, first_fixed] = facing_back(f.out_dir + "/trace.csv", 5.0);
  INFO("fixed-slow faces it " << back_fixed << " of the frames (a uniform turn: a quarter)");
  CHECK(back_fixed < 0.35);
  CHECK(back > 1.5 * back_fixed);
}

TEST_CASE("tunnel: scored by what the LIO registered static:500 keeps the view that fixes the axis and the panorama's score drifts",
          "[sim][sil][perception]") {
  // The road tunnel's position along the axis comes from its ceiling lights, 0.2 m faces that
  // the panorama's 1 degree pixels give no normal; the LIO registers them (ViewInformation).
  sil::SilConfig c = nominal_flight("tunnel", 2, 60.0, "/tmp/aware_test_sil_tunnel_view");
  std::string error;
  c.observability.lio_view_information = true;
  REQUIRE(sil::run_sil(c, &error) == 0);
  const std::string m = slurp(c.out_dir + "/metrics.json");
  INFO(m);
  CHECK(field(m, "ape_rmse_m") < 0.2);
  CHECK(field(m, "path_progress") > 0.8);
  CHECK(field(m, "collisions") == 0);

  sil::SilConfig p = c;
  p.observability.lio_view_information = false;  // the paper's panorama score
  p.out_dir = "/tmp/aware_test_sil_tunnel_panorama";
  REQUIRE(sil::run_sil(p, &error) == 0);
  const std::string mp = slurp(p.out_dir + "/metrics.json");
  INFO(mp);
  CHECK(field(mp, "ape_rmse_m") > 1.0);  // the panorama's score turns toward a wall, and the axis is lost
}

namespace {
// The median of trace.csv's column `name` over the frames from t0 on.
double trace_median(const std::string& trace_csv, const std::string& name, double t0) {
  std::istringstream in(slurp(trace_csv));
  std::string line;
  std::getline(in, line);
  int col = -1;
  for (int k = 0, start = 0;; ++k) {
    const auto comma = line.find(',', start);
    if (line.substr(start, comma - start) == name) col = k;
    if (comma == std::string::npos) break;
    start = static_cast<int>(comma) + 1;
  }
  REQUIRE(col >= 0);
  std::vector<double> v;
  while (std::getline(in, line)) {
    const char* c = line.c_str();
    if (std::strtod(c, nullptr) < t0) continue;
    for (int k = 0; k < col; ++k) c = std::strchr(c, ',') + 1;
    v.push_back(std::strtod(c, nullptr));
  }
  REQUIRE(!v.empty());
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
}  // namespace

TEST_CASE("rule: lambda_obs is high where the LIO is degenerate (tunnel-long) and low where it is not (subway)",
          "[sim][sil][policy]") {
  std::string error;
  sil::SilConfig t = nominal_flight("tunnel-long", 1, 20.0, "/tmp/aware_test_sil_rule_tunnel_long");
  t.method = "rule";
  REQUIRE(sil::run_sil(t, &error) == 0);
  sil::SilConfig s = nominal_flight("subway", 1, 20.0, "/tmp/aware_test_sil_rule_subway");
  s.method = "rule";
  REQUIRE(sil::run_sil(s, &error) == 0);
  const double lt = trace_median(t.out_dir + "/trace.csv", "lambda_obs", 5.0);
  const double ls = trace_median(s.out_dir + "/trace.csv", "lambda_obs", 5.0);
  const double it = trace_median(t.out_dir + "/trace.csv", "lio_info_min", 5.0);
  const double is = trace_median(s.out_dir + "/trace.csv", "lio_info_min", 5.0);
  INFO("median lambda_obs tunnel-long " << lt << " (LIO information " << it << "), subway " << ls << " (" << is << ")");
  const tasks::WeightRuleConfig rc;
  CHECK(it < rc.info_healthy);
  CHECK(is > rc.info_healthy);
  CHECK(ls == Approx(rc.lambda_obs_healthy).epsilon(0.05));
  CHECK(lt > 3.0 * ls);
  CHECK(field(slurp(s.out_dir + "/metrics.json"), "collisions") == 0);
  CHECK(field(slurp(t.out_dir + "/metrics.json"), "collisions") == 0);
}
#endif
