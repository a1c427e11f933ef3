#include <catch2/catch.hpp>

#include "support/scripted_tasks.hpp"

using namespace aware;
using aware::test::ScriptCtx;
using aware::test::scripted;

namespace {

constexpr std::array<TaskSpec<ScriptCtx>, 4> kTable{{
    {.name = "major-late", .entry = &scripted<0>, .group = Group::kMajor, .budget_us = 1000, .priority = 20},
    {.name = "major-early", .entry = &scripted<1>, .group = Group::kMajor, .budget_us = 1000, .priority = 10},
    {.name = "minor-fast", .entry = &scripted<2>, .group = Group::kMinor, .budget_us = 100, .priority = 5},
    {.name = "minor-div4", .entry = &scripted<3>, .group = Group::kMinor, .divider = 4, .budget_us = 100,
     .priority = 6},
}};
static_assert(validate_table(kTable) == Status::kOk);
static_assert(group_budget_us(kTable, Group::kMajor) == 2000);

struct Fixture {
  hal::SimClock clock{TimeNs{1'000'000'000}};
  ScriptCtx ctx;
  Executive<ScriptCtx, 4> exec{kTable, ExecConfig{}, clock};
  Fixture() { ctx.clock = &clock; }
};

}  // namespace

TEST_CASE("table validation rejects malformed rows", "[unit]") {
  constexpr std::array<TaskSpec<ScriptCtx>, 2> dup{{
      {.name = "a", .entry = &scripted<0>, .budget_us = 1},
      {.name = "a", .entry = &scripted<1>, .budget_us = 1},
  }};
  STATIC_REQUIRE(validate_table(dup) == Status::kInvalidArgument);
  constexpr std::array<TaskSpec<ScriptCtx>, 1> no_budget{{{.name = "a", .entry = &scripted<0>}}};
  STATIC_REQUIRE(validate_table(no_budget) == Status::kInvalidArgument);
#ifndef AWARE_SANITIZE
  constexpr std::array<TaskSpec<ScriptCtx>, 1> reusable_without_fallback{
      {{.name = "a", .entry = &scripted<0>, .budget_us = 1, .policy = OverrunPolicy::kReusable}}};
  STATIC_REQUIRE(validate_table(reusable_without_fallback) == Status::kInvalidArgument);
#endif
}

TEST_CASE("within a frame tasks run minor first, then major, each group by priority", "[unit]") {
  Fixture f;
  f.clock.advance(DurationNs::from_ms(5));
  f.exec.notify_scan();
  CHECK(f.exec.poll(f.ctx) == 2);
  // Minor frame 0 runs both minor tasks (divider 4 runs on index 0), then the scan frame.
  REQUIRE(f.ctx.trace.size() == 4);
  CHECK(f.ctx.trace[0] == 2);
  CHECK(f.ctx.trace[1] == 3);
  CHECK(f.ctx.trace[2] == 1);
  CHECK(f.ctx.trace[3] == 0);
  CHECK(f.ctx.last_trigger[0] == Trigger::kScan);
  CHECK(f.exec.find("minor-div4") == 3);
  CHECK(f.exec.find("nope") == -1);
}

TEST_CASE("rates: minor every 5 ms, dividers, one major frame per scan", "[unit]") {
  Fixture f;
  aware::test::drive(f.exec, f.clock, f.ctx, 200, 20);  // 1 s, a scan every 100 ms
  CHECK(f.ctx.runs[2] == 200);
  CHECK(f.ctx.runs[3] == 50);
  CHECK(f.ctx.runs[0] == 10);
  CHECK(f.ctx.runs[1] == 10);
  const auto& st = f.exec.status();
  CHECK(st.minor_frames == 200);
  CHECK(st.major_frames == 10);
  CHECK(st.scan_frames == 10);
  CHECK(st.timer_frames == 0);
  CHECK(st.minor_slips == 0);
  CHECK(st.deadline_misses == 0);
  CHECK(f.exec.task_perf(2).count() == 200);
}

TEST_CASE("timer fallback keeps the major frame alive when scans stop", "[unit]") {
  Fixture f;
  aware::test::drive(f.exec, f.clock, f.ctx, 40, 20);  // two scans, the last at +200 ms
  REQUIRE(f.exec.status().scan_frames == 2);
  // No scans from now: the first timer frame is due 120 ms after the last scan, then every 100 ms.
  aware::test::drive(f.exec, f.clock, f.ctx, 23, 0);  // +115 ms: not yet
  CHECK(f.exec.status().timer_frames == 0);
  aware::test::drive(f.exec, f.clock, f.ctx, 1, 0);  // +120 ms
  CHECK(f.exec.status().timer_frames == 1);
  CHECK(f.ctx.last_trigger[0] == Trigger::kTimer);
  aware::test::drive(f.exec, f.clock, f.ctx, 60, 0);  // +420 ms
  CHECK(f.exec.status().timer_frames == 4);
  // Scans return: frames follow the scans again and the timer re-arms behind them.
  aware::test::drive(f.exec, f.clock, f.ctx, 40, 20);
  CHECK(f.exec.status().scan_frames == 4);
  CHECK(f.exec.status().timer_frames == 4);
  CHECK(f.ctx.last_trigger[0] == Trigger::kScan);
}

TEST_CASE("no scan at all from start: timer frames from scan_timeout on", "[unit]") {
  Fixture f;
  aware::test::drive(f.exec, f.clock, f.ctx, 100, 0);  // 500 ms: frames at 120, 220, 320, 420 ms
  CHECK(f.exec.status().timer_frames == 4);
  CHECK(f.exec.status().major_frames == 4);
}

TEST_CASE("a scan arriving before the previous one was handled is counted as dropped", "[unit]") {
  Fixture f;
  f.exec.notify_scan();
  f.exec.notify_scan();
  CHECK(f.exec.status().scans_dropped == 1);
  f.clock.advance(DurationNs::from_ms(5));
  f.exec.poll(f.ctx);
  CHECK(f.exec.status().scan_frames == 1);
}

TEST_CASE("a clock jump loses minor ticks: counted, then the grid re-aligns", "[unit]") {
  Fixture f;
  aware::test::drive(f.exec, f.clock, f.ctx, 10, 0);
  CHECK(f.exec.status().minor_slips == 0);
  f.clock.advance(DurationNs::from_ms(45));  // 9 ticks late at the next poll (which is 5 ms on)
  aware::test::drive(f.exec, f.clock, f.ctx, 1, 0);
  CHECK(f.exec.status().minor_slips == 9);
  aware::test::drive(f.exec, f.clock, f.ctx, 10, 0);
  CHECK(f.exec.status().minor_slips == 9);
  CHECK(f.exec.status().minor_frames == 21);
}
