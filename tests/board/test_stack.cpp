#include <catch2/catch.hpp>

#include "board/common/stack.hpp"
#include "hal/sim/sim_clock.hpp"

using namespace aware;

TEST_CASE("the board's stack runs its table and publishes health from the executive status", "[unit]") {
  hal::SimClock clock;
  board::Stack stack;
  board::StackExecutive exec(board::kTaskTable, board::kExecConfig, clock);
  stack.exec_status = &exec.status();
  stack.start = clock.now();
  for (int i = 0; i < 40; ++i) {  // 200 ms with fresh inputs, no scans: timer frames keep running
    clock.advance(board::kExecConfig.minor_period);
    stack.inputs.imu = stack.inputs.scan = stack.inputs.pilot = clock.now();
    stack.inputs.imu_seen = stack.inputs.scan_seen = stack.inputs.pilot_seen = true;
    exec.poll(stack);
  }
  const int health = exec.find("health");
  REQUIRE(health >= 0);
  CHECK(exec.task_perf(static_cast<std::size_t>(health)).count() == 20);
  CHECK(stack.health.action == tasks::SafeAction::kNone);
  CHECK(exec.status().timer_frames == 1);
  CHECK(exec.status().task_errors == 0);
}
