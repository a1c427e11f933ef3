// The MPC task: reference from the pilot, yaw modes, observability term, soft corridor,
// changing weights, fallbacks.
#include <catch2/catch.hpp>

#include <limits>
#include <random>

#include "tasks/mpc/mpc.hpp"

using namespace aware;
using namespace aware::tasks;

namespace {
constexpr int kN = 30;
constexpr int kNg = 16;
using Task = MpcTask<kN, kNg>;

bool finite_plan(const MpcPlan<kN>& p) {
  double s = 0.0;
  for (int k = 0; k <= kN; ++k) s += p.p[k].sum() + p.v[k].sum() + p.a[k].sum() + p.yaw[k];
  for (int k = 0; k < kN; ++k) s += p.jerk[k].sum() + p.yaw_rate[k];
  return std::isfinite(s);
}
}  // namespace

TEST_CASE("policy actions map to weights by the paper's linear scaling", "[mpc]") {
  const models::MpcWeights lo{1, 2, 3, 4, 0}, hi{11, 12, 13, 14, 2000};
  models::MpcWeights w;
  CHECK(weights_from_actions({-1, -1, -1, -1, -1}, lo, hi, &w) == 0);
  CHECK(w.lambda_p == 1.0);
  CHECK(w.lambda_obs == 0.0);
  CHECK(weights_from_actions({1, 1, 1, 1, 1}, lo, hi, &w) == 0);
  CHECK(w.lambda_v == 12.0);
  CHECK(w.lambda_obs == 2000.0);
  CHECK(weights_from_actions({0, 0.5, 0, 0, 0}, lo, hi, &w) == 0);
  CHECK(w.lambda_p == 6.0);
  CHECK(w.lambda_v == 9.5);
  const auto a = actions_from_weights(w, lo, hi);  // and back
  CHECK(a[0] == Approx(0.0).margin(1e-12));
  CHECK(a[1] == Approx(0.5));
  CHECK(weights_from_actions({std::nan(""), 3.0, -7.0, 0, 0}, lo, hi, &w) == 3);  // replaced or clipped
  CHECK(w.lambda_p == 6.0);
  CHECK(w.lambda_v == 12.0);
  CHECK(w.lambda_a == 3.0);
}

TEST_CASE("policy actions map to weights on a log scale, centred on the defaults", "[mpc][policy]") {
  const models::VehicleModel vm{};
  const auto& lo = vm.weights_min;
  const auto& hi = vm.weights_max;
  models::MpcWeights w{};
  CHECK(weights_from_actions({-1, -1, -1, -1, -1}, lo, hi, &w, true) == 0);
  CHECK(w.lambda_obs == Approx(lo.lambda_obs));
  CHECK(weights_from_actions({1, 1, 1, 1, 1}, lo, hi, &w, true) == 0);
  CHECK(w.lambda_obs == Approx(hi.lambda_obs));
  // a = 0: the geometric middle, the default weights but lambda_p and lambda_obs (their ranges
  // reach further up than down).
  CHECK(weights_from_actions({0, 0, 0, 0, 0}, lo, hi, &w, true) == 0);
  CHECK(w.lambda_obs == Approx(std::sqrt(lo.lambda_obs * hi.lambda_obs)));
  CHECK(w.lambda_v == Approx(vm.default_weights.lambda_v));
  CHECK(w.lambda_a == Approx(vm.default_weights.lambda_a));
  CHECK(w.lambda_yaw_rate == Approx(vm.default_weights.lambda_yaw_rate));
  // Equal steps in the action are equal ratios of the weight; the inverse gives the actions back.
  models::MpcWeights w1{}, w2{};
  weights_from_actions({0, 0, 0, 0, 0.2}, lo, hi, &w1, true);
  weights_from_actions({0, 0, 0, 0, 0.4}, lo, hi, &w2, true);
  CHECK(w2.lambda_obs / w1.lambda_obs == Approx(w1.lambda_obs / w.lambda_obs));
  const auto a = actions_from_weights(w2, lo, hi, true);
  CHECK(a[4] == Approx(0.4));
  CHECK(a[0] == Approx(0.0).margin(1e-12));
  // The static sweep's 100..2000 spans about half the action range (a linear map: a twentieth).
  const auto a100 = actions_from_weights(models::MpcWeights{.lambda_obs = 100.0}, lo, hi, true);
  const auto a2000 = actions_from_weights(models::MpcWeights{.lambda_obs = 2000.0}, lo, hi, true);
  CHECK(a2000[4] - a100[4] > 0.9);
}

TEST_CASE("the reference follows the pilot's world-frame velocity", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(1.0, -0.5, 0.2);
  in.state.v_world_m_s = in.pilot.vel_world_m_s;  // already at the commanded velocity
  in.state.yaw_rad = 1.2;                          // heading does not rotate the command
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.source == PlanSource::kSolved);
  for (int k = 0; k <= kN; ++k) {
    CHECK((plan.v[k] - in.pilot.vel_world_m_s).norm() < 1e-3);
    CHECK((plan.p[k] - in.pilot.vel_world_m_s * (k * 0.1)).norm() < 1e-3);
  }
  // A command beyond the velocity limit is clamped, never violated.
  in.pilot.vel_world_m_s = Vec3(10.0, 0, 0);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  for (int k = 0; k <= kN; ++k) CHECK(plan.v[k].x() <= 3.0 + 1e-6);
}

TEST_CASE("observability term: yaw moves to the quadratic's minimum, the short way across +-pi", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.weights.lambda_obs = 50.0;
  in.obs = ObsQuadratic{4.0, -2.0, 0.0, true};  // minimum at d = +0.5 rad
  in.state.yaw_rad = 3.0;                       // 3.0 + 0.5 is across +pi
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] > 0.0);  // turns the short way (positive), not 5.8 rad the other way
  CHECK(wrap_angle_rad(plan.yaw[kN] - 3.5) == Approx(0.0).margin(0.05));
  CHECK(plan.yaw[kN] < 0.0);  // wrapped into [-pi, pi)

  // More weight on observability: the yaw gets there sooner.
  in.state.yaw_rad = 0.0;
  in.weights.lambda_obs = 5.0;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  const double slow = plan.yaw[5];
  in.weights.lambda_obs = 500.0;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw[5] > slow);
  // No valid quadratic: no observability pull; yaw stays.
  in.obs.valid = false;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(std::abs(plan.yaw[kN]) < 1e-6);
}

TEST_CASE("look: a push held at unseen space turns yaw toward it whatever the observability term says", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.weights.lambda_obs = 500.0;
  in.obs = ObsQuadratic{4.0, 2.0, 0.0, true};  // the observability term pulls to -0.5 rad
  in.state.yaw_rad = 1.0;
  in.look = true;
  in.look_yaw_body_rad = 2.5;  // the push lies behind-left: world yaw 3.5, across +pi
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] > 0.0);
  CHECK(wrap_angle_rad(plan.yaw[kN] - 3.5) == Approx(0.0).margin(0.3));
  const double bound = MpcConfig{}.look_yaw_rate_max_rad_s;
  for (int k = 0; k < kN; ++k) CHECK(std::abs(plan.yaw_rate[k]) <= bound + 1e-6);  // a look turns at a bounded rate
  // A non-finite target is ignored: the observability term is back.
  in.look_yaw_body_rad = std::numeric_limits<double>::quiet_NaN();
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] < 0.0);
  CHECK(finite_plan(plan));
  in.obs = ObsQuadratic{400.0, -400.0 * 3.0, 0.0, true};  // without a look the vehicle's own limit applies
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] > bound);
  // Only the observability mode looks: a fixed-rate baseline keeps its rate.
  in.look_yaw_body_rad = 2.5;
  in.yaw_mode = YawMode::kFixedRate;
  in.fixed_yaw_rate_rad_s = -1.0;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] == Approx(-1.0).margin(0.1));
}

TEST_CASE("obs_yaw_rate_max bounds the turns the observability term asks for and no other yaw mode", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.weights.lambda_obs = 500.0;
  in.obs = ObsQuadratic{400.0, -400.0 * 3.0, 0.0, true};  // a strong pull to +3 rad
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] > 2.0);  // unbounded: up to the vehicle's limit
  in.obs_yaw_rate_max_rad_s = 1.5;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[0] > 1.0);
  for (int k = 0; k < kN; ++k) CHECK(std::abs(plan.yaw_rate[k]) <= 1.5 + 1e-6);
  in.yaw_mode = YawMode::kFixedRate;  // the baselines keep their rate
  in.fixed_yaw_rate_rad_s = 8.0;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.yaw_rate[kN / 2] == Approx(8.0).margin(0.2));
}

TEST_CASE("fixed-yaw-rate mode turns at the commanded rate, manual mode follows the stick", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.yaw_mode = YawMode::kFixedRate;
  for (double rate : {1.0, 8.0}) {  // fixed-slow and fixed-fast
    in.fixed_yaw_rate_rad_s = rate;
    in.state.yaw_rate_prev_rad_s = rate;
    REQUIRE(task.step(in, &plan) == Status::kOk);
    for (int k = 0; k < kN; ++k) {
      INFO("stage " << k << ", yaw QP " << to_string(task.status().yaw));
      CHECK(plan.yaw_rate[k] == Approx(rate).margin(1e-3));
    }
    CHECK(wrap_angle_rad(plan.yaw[10] - rate * 1.0) == Approx(0.0).margin(1e-3));
  }
  in.fixed_yaw_rate_rad_s = 20.0;  // beyond the limit: clamped to it
  REQUIRE(task.step(in, &plan) == Status::kOk);
  for (int k = 0; k < kN; ++k) CHECK(plan.yaw_rate[k] <= 8.0 + 1e-6);

  in.yaw_mode = YawMode::kManual;
  in.pilot.yaw_rate_rad_s = -0.7;
  in.state.yaw_rate_prev_rad_s = -0.7;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  for (int k = 0; k < kN; ++k) CHECK(plan.yaw_rate[k] == Approx(-0.7).margin(1e-3));
}

TEST_CASE("a state the velocity bound cannot hold (fast and still accelerating) is solved, not failed", "[mpc][fault]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(0.5, 0, 0);
  // Near the 3 m/s bound and accelerating at 5 m/s^2 toward it: the 20 m/s^3 jerk limit needs
  // 0.25 s to stop the acceleration, by which time v is past 3.5 m/s whatever the plan does.
  in.state.v_world_m_s = Vec3(2.9, -3.4, 0.0);  // y already past the bound
  in.state.a_world_m_s2 = Vec3(5.0, -1.0, 0.0);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.source == PlanSource::kSolved);
  CHECK(finite_plan(plan));
  CHECK(task.status().bounds_widened == 1);
  double vx_peak = 0.0;
  for (int k = 0; k <= kN; ++k) vx_peak = std::max(vx_peak, plan.v[k].x());
  CHECK(vx_peak > 3.0);                          // the bound could not be kept ...
  CHECK(plan.v[kN].x() == Approx(0.5).margin(0.2));  // ... and the plan comes back to the pilot's 0.5 m/s
  CHECK(std::fabs(plan.v[kN].y()) < 0.2);
  // Inside the bounds again: nothing widened.
  in.state.v_world_m_s = Vec3(0.5, 0, 0);
  in.state.a_world_m_s2.setZero();
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(task.status().bounds_widened == 1);
}

TEST_CASE("a corridor that excludes the start: soft solution, violation reported, no NaN", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  // The vehicle is at x = 0 but the corridor is x >= 1 (and |y|, |z| <= 2).
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(-1, 0, 0), -1.0}) == Status::kOk);
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, 1, 0), 2.0}) == Status::kOk);
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, -1, 0), 2.0}) == Status::kOk);
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, 0, 1), 2.0}) == Status::kOk);
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, 0, -1), 2.0}) == Status::kOk);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(finite_plan(plan));
  CHECK(plan.source == PlanSource::kSolved);
  CHECK(task.status().corridor_violation_m > 0.5);    // the first stages cannot be inside
  CHECK(task.status().corridor_violation_m <= 1.0 + 1e-6);
  CHECK(task.status().corridor_violated);  // reported (the status flag, metrics.json)
  CHECK(task.status().violated_solves == 1);
  CHECK(plan.p[kN].x() > 0.9);  // and the plan heads into the corridor
}

TEST_CASE("the corridor holds when the pilot pushes toward a wall", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(0, 2.0, 0);                                    // toward y = 1
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, 1, 0), 1.0}) == Status::kOk);  // wall at y = 1
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(task.status().corridor_violation_m < 1e-6);
  CHECK_FALSE(task.status().corridor_violated);
  for (int k = 0; k <= kN; ++k) CHECK(plan.p[k].y() <= 1.0 + 1e-6);
  CHECK(plan.p[kN].y() > 0.9);  // gets close to the wall, but no further
}

TEST_CASE("weights and the observability term changing every frame", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const auto& vm = task.config().vehicle;
  MpcInput<kNg> in;
  in.corridor.clear();
  REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, 0, 1), 1.0}) == Status::kOk);
  int solved = 0;
  for (int frame = 0; frame < 200; ++frame) {
    const std::array<double, 5> act{U(rng), U(rng), U(rng), U(rng), U(rng)};
    weights_from_actions(act, vm.weights_min, vm.weights_max, &in.weights);
    in.obs = ObsQuadratic{std::abs(U(rng)) * 1e-2, U(rng) * 1e-2, 0.0, true};
    in.pilot.vel_world_m_s = Vec3(U(rng), U(rng), U(rng));
    const Status st = task.step(in, &plan);
    REQUIRE(finite_plan(plan));
    CHECK((st == Status::kOk || st == Status::kDegraded));  // degraded: iteration cap, residuals small
    solved += plan.source == PlanSource::kSolved ? 1 : 0;
    // Fly the first step of the plan, as the flight controller would.
    in.state.p_world_m = plan.p[1];
    in.state.v_world_m_s = plan.v[1];
    in.state.a_world_m_s2 = plan.a[1];
    in.state.yaw_rad = plan.yaw[1];
    in.state.jerk_prev_m_s3 = plan.jerk[0];
    in.state.yaw_rate_prev_rad_s = plan.yaw_rate[0];
    CHECK(in.state.p_world_m.z() <= 1.0 + 1e-6);
  }
  CHECK(solved == 200);
  CHECK(task.status().failures == 0);
}

TEST_CASE("fallback: bad input shifts the previous plan, then brakes, never a NaN", "[mpc][fault]") {
  static Task task;
  static MpcPlan<kN> plan, first;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(2.0, 0, 0);
  in.state.v_world_m_s = Vec3(2.0, 0, 0);
  REQUIRE(task.step(in, &first) == Status::kOk);
  MpcInput<kNg> bad = in;
  bad.state.p_world_m.x() = std::nan("");
  CHECK(task.step(bad, &plan) == Status::kNotFinite);
  CHECK(plan.source == PlanSource::kShifted);
  CHECK((plan.p[0] - first.p[1]).norm() < 1e-12);  // one step on
  CHECK(finite_plan(plan));
  for (int i = 1; i < kN - 1; ++i) REQUIRE(task.step(bad, &plan) == Status::kNotFinite);
  CHECK(plan.source == PlanSource::kShifted);
  CHECK(task.step(bad, &plan) == Status::kNotFinite);  // the previous plan is used up
  CHECK(plan.source == PlanSource::kBraking);
  CHECK(finite_plan(plan));
  CHECK(plan.v[kN].norm() < 0.5 * plan.v[0].norm());  // it slows down
  CHECK(task.status().invalid_inputs == kN);
  // A NaN weight or an infinite corridor offset is rejected the same way.
  MpcInput<kNg> bad2 = in;
  bad2.weights.lambda_obs = std::numeric_limits<double>::infinity();
  CHECK(task.step(bad2, &plan) == Status::kNotFinite);
  CHECK(finite_plan(plan));
  // Good input again: solved.
  CHECK(task.step(in, &plan) == Status::kOk);
  CHECK(plan.source == PlanSource::kSolved);
  CHECK(task.status().shifts == 0);
}

TEST_CASE("hold: position held where the hold began, yaw rate to zero", "[mpc][fault]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(1.0, 0, 0);
  in.state.p_world_m = Vec3(5, 1, 2);
  in.yaw_mode = YawMode::kFixedRate;
  in.fixed_yaw_rate_rad_s = 8.0;
  in.hold = true;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK((plan.p[kN] - Vec3(5, 1, 2)).norm() < 0.05);
  CHECK(std::abs(plan.yaw_rate[kN - 1]) < 1e-3);
  // Drifted 0.3 m while holding: the hold point stays where it began.
  in.state.p_world_m = Vec3(5.3, 1, 2);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK((plan.p[kN] - Vec3(5, 1, 2)).norm() < 0.1);
}

TEST_CASE("the executive's reuse fallback shifts the last plan", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan, solved;
  MpcPlan<kN> none;
  CHECK(task.shift(&none) == Status::kDegraded);  // nothing to shift yet: braking
  CHECK(none.source == PlanSource::kBraking);
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(1, 0, 0);
  REQUIRE(task.step(in, &solved) == Status::kOk);
  CHECK(task.shift(&plan) == Status::kDegraded);
  CHECK(plan.source == PlanSource::kShifted);
  CHECK((plan.v[0] - solved.v[1]).norm() < 1e-12);
}

TEST_CASE("altitude hold: with the vertical stick centred the plan returns to the held altitude", "[mpc]") {
  static Task task;
  static MpcPlan<kN> plan;
  MpcInput<kNg> in;
  in.pilot.vel_world_m_s = Vec3(1.0, 0.0, 0.0);  // forward, no vertical command
  in.state.v_world_m_s = in.pilot.vel_world_m_s;
  in.state.p_world_m = Vec3(0.0, 0.0, 1.5);
  REQUIRE(task.step(in, &plan) == Status::kOk);  // the hold begins at 1.5 m
  // Something (a corridor face) pushed the vehicle 0.3 m down: the plan climbs back.
  in.state.p_world_m = Vec3(0.1, 0.0, 1.2);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.source == PlanSource::kSolved);
  CHECK(plan.p[kN].z() > 1.45);
  CHECK(plan.v[3].z() > 0.0);
  // Farther than the leash (0.5 m): the held altitude follows to 0.5 m above the vehicle.
  in.state.p_world_m = Vec3(0.2, 0.0, 0.5);
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.p[kN].z() == Approx(1.0).margin(0.05));
  // A vertical command releases the hold: the reference runs from the current altitude.
  in.pilot.vel_world_m_s = Vec3(1.0, 0.0, -0.3);
  in.state.v_world_m_s = in.pilot.vel_world_m_s;
  REQUIRE(task.step(in, &plan) == Status::kOk);
  CHECK(plan.p[kN].z() == Approx(0.5 - 0.3 * kN * 0.1).margin(0.05));
  // Turned off, nothing is held.
  MpcConfig cfg;
  cfg.alt_hold_deadband_m_s = 0.0;
  static Task off(cfg);
  in.pilot.vel_world_m_s = Vec3(1.0, 0.0, 0.0);
  in.state.v_world_m_s = in.pilot.vel_world_m_s;
  in.state.p_world_m = Vec3(0.0, 0.0, 1.5);
  REQUIRE(off.step(in, &plan) == Status::kOk);
  in.state.p_world_m = Vec3(0.1, 0.0, 1.2);
  REQUIRE(off.step(in, &plan) == Status::kOk);
  CHECK(plan.p[kN].z() == Approx(1.2).margin(0.02));
}
