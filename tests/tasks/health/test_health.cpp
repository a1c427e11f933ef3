#include <catch2/catch.hpp>

#include "tasks/health/health.hpp"

using namespace aware;
using namespace aware::tasks;

namespace {
InputStamps all_fresh(TimeNs t) {
  InputStamps in;
  in.imu = in.scan = in.pilot = t;
  in.imu_seen = in.scan_seen = in.pilot_seen = true;
  return in;
}
}  // namespace

TEST_CASE("fresh inputs and a nominal executive: no safe action", "[unit]") {
  HealthTopic out;
  const TimeNs now{10'000'000'000};
  CHECK(health_step({}, all_fresh(now), Mode::kNominal, TimeNs{0}, now, &out) == Status::kOk);
  CHECK(out.action == SafeAction::kNone);
  CHECK(out.flags == 0);
}

TEST_CASE("each lost stream has its defined safe behaviour", "[unit][fault]") {
  const HealthConfig cfg;
  const TimeNs now{10'000'000'000};
  HealthTopic out;

  InputStamps pilot_lost = all_fresh(now);
  pilot_lost.pilot = now - DurationNs::from_ms(600);
  CHECK(health_step(cfg, pilot_lost, Mode::kNominal, TimeNs{0}, now, &out) == Status::kDegraded);
  CHECK(out.action == SafeAction::kHoldPosition);
  CHECK((out.flags & kPilotStale) != 0);

  InputStamps scan_lost = all_fresh(now);
  scan_lost.scan = now - DurationNs::from_ms(400);
  health_step(cfg, scan_lost, Mode::kNominal, TimeNs{0}, now, &out);
  CHECK(out.action == SafeAction::kHoldPosition);
  scan_lost.scan = now - DurationNs::from_s(6.0);
  health_step(cfg, scan_lost, Mode::kNominal, TimeNs{0}, now, &out);
  CHECK(out.action == SafeAction::kLand);

  InputStamps imu_lost = all_fresh(now);
  imu_lost.imu = now - DurationNs::from_ms(60);
  health_step(cfg, imu_lost, Mode::kNominal, TimeNs{0}, now, &out);
  CHECK(out.action == SafeAction::kLand);
  CHECK((out.flags & kImuStale) != 0);
}

TEST_CASE("executive safe mode holds position, degraded modes only flag", "[unit][fault]") {
  const TimeNs now{10'000'000'000};
  HealthTopic out;
  health_step({}, all_fresh(now), Mode::kSafe, TimeNs{0}, now, &out);
  CHECK(out.action == SafeAction::kHoldPosition);
  CHECK((out.flags & kExecSafeMode) != 0);
  health_step({}, all_fresh(now), Mode::kReuseOutputs, TimeNs{0}, now, &out);
  CHECK(out.action == SafeAction::kNone);
  CHECK((out.flags & kExecDegraded) != 0);
  CHECK(out.action_changes == 2);
}

TEST_CASE("streams never seen are stale once their timeout after start has passed", "[unit][fault]") {
  HealthTopic out;
  const InputStamps none;
  health_step({}, none, Mode::kNominal, TimeNs{0}, TimeNs{10'000'000}, &out);  // 10 ms after start
  CHECK(out.action == SafeAction::kNone);
  health_step({}, none, Mode::kNominal, TimeNs{0}, TimeNs{100'000'000}, &out);  // 100 ms: IMU overdue
  CHECK(out.action == SafeAction::kLand);
  CHECK(health_step({}, none, Mode::kNominal, TimeNs{0}, TimeNs{0}, nullptr) == Status::kInvalidArgument);
}

TEST_CASE("an odometry that re-initialises after a divergence holds position until it has its map again",
          "[unit][fault]") {
  const TimeNs now{10'000'000'000};
  HealthTopic out;
  InputStamps in = all_fresh(now);
  in.odometry_recovering = true;
  CHECK(health_step({}, in, Mode::kNominal, TimeNs{0}, now, &out) == Status::kDegraded);
  CHECK(out.action == SafeAction::kHoldPosition);
  CHECK((out.flags & kOdometryRecovering) != 0);
  in.odometry_recovering = false;
  CHECK(health_step({}, in, Mode::kNominal, TimeNs{0}, now, &out) == Status::kOk);
  CHECK(out.action == SafeAction::kNone);
}
