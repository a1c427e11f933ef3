// Deadline monitor and overrun ladder on the simulated clock: every duration is scripted, so the
// counts below are exact (F Prime-style forced cycle slips without a wall clock).
#include <catch2/catch.hpp>

#include "support/scripted_tasks.hpp"

using namespace aware;
using aware::test::ScriptCtx;
using aware::test::scripted;
using aware::test::scripted_fallback;

namespace {

enum : int { kLio = 0, kPolicy = 1, kMpc = 2, kImu = 3 };

constexpr std::array<TaskSpec<ScriptCtx>, 4> kTable{{
    {.name = "lio", .entry = &scripted<kLio>, .group = Group::kMajor, .budget_us = 10000, .priority = 10},
    {.name = "policy", .entry = &scripted<kPolicy>, .group = Group::kMajor, .budget_us = 2000, .priority = 20,
     .policy = OverrunPolicy::kOptional, .fallback = &scripted_fallback<kPolicy>},
    {.name = "mpc", .entry = &scripted<kMpc>, .group = Group::kMajor, .budget_us = 1000, .priority = 30,
     .policy = OverrunPolicy::kReusable, .fallback = &scripted_fallback<kMpc>},
    {.name = "imu", .entry = &scripted<kImu>, .group = Group::kMinor, .budget_us = 100, .priority = 0},
}};

constexpr ExecConfig kConfig{
    .major_period = DurationNs::from_ms(100),
    .major_deadline = DurationNs::from_ms(60),  // shorter than the period: a miss is not yet a slip
    .minor_period = DurationNs::from_ms(5),
    .scan_timeout = DurationNs::from_ms(120),
    .ladder = {.skip_after_misses = 1, .reuse_after_misses = 2, .safe_after_misses = 3, .recover_after_clean = 4},
};

struct Fixture {
  hal::SimClock clock{TimeNs{0}};
  ScriptCtx ctx;
  Executive<ScriptCtx, 4> exec{kTable, kConfig, clock};
  Fixture() {
    ctx.clock = &clock;
    ctx.cost[kLio] = DurationNs::from_ms(8);
    ctx.cost[kPolicy] = DurationNs::from_ms(1);
    ctx.cost[kMpc] = DurationNs::from_us(500);
  }
  // One major frame due now; the clock then moves to the next period boundary.
  Mode frame() {
    const TimeNs due = clock.now();
    exec.run_major_frame(ctx, due, Trigger::kScan);
    clock.set(due + kConfig.major_period);
    return exec.status().mode;
  }
};

}  // namespace

TEST_CASE("a task over its budget is blamed, the frame is not a miss", "[timing]") {
  Fixture f;
  f.ctx.cost[kPolicy] = DurationNs::from_us(3000);  // budget 2000 us
  for (int i = 0; i < 5; ++i) f.frame();
  const auto& st = f.exec.status();
  CHECK(f.exec.task_perf(kPolicy).overruns() == 5);
  CHECK(f.exec.task_perf(kLio).overruns() == 0);
  CHECK(f.exec.task_perf(kMpc).overruns() == 0);
  CHECK(st.last_overrun_task == kPolicy);
  CHECK(st.task_overruns == 5);
  CHECK(st.deadline_misses == 0);
  CHECK(st.frame_slips == 0);
  CHECK(st.mode == Mode::kNominal);
  CHECK(f.exec.task_perf(kPolicy).p99() == DurationNs::from_us(3000));
  CHECK(f.exec.major_perf().max() == DurationNs::from_us(11500));
}

TEST_CASE("a deadline miss that is not a slip, and a slip", "[timing]") {
  Fixture f;
  f.ctx.cost[kLio] = DurationNs::from_ms(70);  // ends at 71.5 ms: past the 60 ms deadline, before the next frame
  f.frame();
  CHECK(f.exec.status().deadline_misses == 1);
  CHECK(f.exec.status().frame_slips == 0);
  CHECK(f.exec.status().last_overrun_task == kLio);

  Fixture g;
  g.ctx.cost[kMpc] = DurationNs::from_ms(95);  // frame k still running when frame k+1 is due
  g.frame();
  CHECK(g.exec.status().frame_slips == 1);
  CHECK(g.exec.status().deadline_misses == 1);
  CHECK(g.exec.status().last_overrun_task == kMpc);
}

TEST_CASE("the ladder: skip, reuse, safe mode, recovery at the configured counts", "[timing]") {
  Fixture f;
  f.ctx.cost[kLio] = DurationNs::from_ms(65);  // every frame misses while this holds

  CHECK(f.frame() == Mode::kSkipOptional);  // miss 1
  CHECK(f.ctx.runs[kPolicy] == 1);
  CHECK(f.ctx.fallbacks[kPolicy] == 0);

  CHECK(f.frame() == Mode::kReuseOutputs);  // miss 2: ran in skip mode
  CHECK(f.ctx.runs[kPolicy] == 1);          // skipped ...
  CHECK(f.ctx.fallbacks[kPolicy] == 1);     // ... its output held by the fallback
  CHECK(f.ctx.runs[kMpc] == 2);             // reusable still solves in skip mode
  CHECK(f.ctx.last_mode[kLio] == Mode::kSkipOptional);

  CHECK(f.frame() == Mode::kSafe);  // miss 3 = K: ran in reuse mode
  CHECK(f.ctx.runs[kMpc] == 2);
  CHECK(f.ctx.fallbacks[kMpc] == 1);  // shifted the previous plan instead of solving
  CHECK(f.exec.status().safe_mode_entries == 1);

  CHECK(f.frame() == Mode::kSafe);  // miss 4, still safe, entered once
  CHECK(f.exec.status().safe_mode_entries == 1);
  CHECK(f.ctx.last_mode[kLio] == Mode::kSafe);

  f.ctx.cost[kLio] = DurationNs::from_ms(8);  // load goes back to nominal
  for (int clean = 1; clean < 4; ++clean) {
    CHECK(f.frame() == Mode::kSafe);  // M - 1 clean frames are not enough
    CHECK(f.exec.status().consecutive_clean == static_cast<std::uint32_t>(clean));
  }
  CHECK(f.frame() == Mode::kNominal);  // clean frame M
  CHECK(f.exec.status().recoveries == 1);
  const int policy_runs = f.ctx.runs[kPolicy];
  f.frame();
  CHECK(f.ctx.runs[kPolicy] == policy_runs + 1);  // optional work is back
  CHECK(f.exec.status().deadline_misses == 4);
  CHECK(f.exec.task_perf(kPolicy).skips() == 7);  // 3 misses after the first + 4 degraded clean frames
}

TEST_CASE("a clean frame between misses restarts the count", "[timing]") {
  Fixture f;
  f.ctx.cost[kLio] = DurationNs::from_ms(65);
  CHECK(f.frame() == Mode::kSkipOptional);
  f.ctx.cost[kLio] = DurationNs::from_ms(8);
  CHECK(f.frame() == Mode::kSkipOptional);
  f.ctx.cost[kLio] = DurationNs::from_ms(65);
  CHECK(f.frame() == Mode::kSkipOptional);  // one consecutive miss again, not two
  CHECK(f.exec.status().consecutive_misses == 1);
}

TEST_CASE("skipping the culprit clears the overload, and it returns after M clean frames", "[timing]") {
  Fixture f;
  f.ctx.cost[kPolicy] = DurationNs::from_ms(55);  // the optional task alone breaks the 60 ms deadline
  CHECK(f.frame() == Mode::kSkipOptional);
  for (int i = 0; i < 3; ++i) CHECK(f.frame() == Mode::kSkipOptional);  // policy skipped: frames clean
  CHECK(f.frame() == Mode::kNominal);                                    // 4th clean frame
  CHECK(f.frame() == Mode::kSkipOptional);  // policy runs again and overruns again
  CHECK(f.exec.status().deadline_misses == 2);
  CHECK(f.exec.status().safe_mode_entries == 0);
}

TEST_CASE("scan-driven loop with a forced slip: the driver sees misses and minor slips", "[timing]") {
  Fixture f;
  f.ctx.cost = {};  // instantaneous work: a single thread then loses no minor tick
  aware::test::drive(f.exec, f.clock, f.ctx, 100, 20);
  CHECK(f.exec.status().deadline_misses == 0);
  CHECK(f.exec.status().minor_slips == 0);
  f.ctx.cost[kLio] = DurationNs::from_ms(120);
  aware::test::drive(f.exec, f.clock, f.ctx, 20, 20);
  f.ctx.cost[kLio] = DurationNs{0};
  aware::test::drive(f.exec, f.clock, f.ctx, 100, 20);
  const auto& st = f.exec.status();
  CHECK(st.frame_slips == 1);
  CHECK(st.deadline_misses == 1);
  CHECK(st.minor_slips == 24);  // 120 ms of major work in one thread hides 24 minor ticks
  CHECK(st.last_overrun_task == kLio);
}
