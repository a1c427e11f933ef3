// The onboard stack every board runs: its topics, its task states and the task table. Boards
// (sil, hil, fc-n305) differ only in how they wire the topics to HAL backends.
#pragma once

#include <array>

#include "board/common/config.hpp"
#include "core/executive.hpp"
#include "tasks/health/health.hpp"

namespace aware::board {

struct Stack {
  // Topics.
  tasks::InputStamps inputs{};
  tasks::HealthTopic health{};
  // Configuration of the tasks.
  tasks::HealthConfig health_cfg{};
  // Wired by the board once the executive exists.
  const ExecStatus* exec_status = nullptr;
  TimeNs start;
};

Status health_task(Stack& s, const FrameInfo& f);

// The task table (ArduPilot-style rows): name, entry, group, rate divider, budget, priority, policy.
inline constexpr std::array<TaskSpec<Stack>, 1> kTaskTable{{
    {.name = "health", .entry = &health_task, .group = Group::kMinor, .divider = 2, .budget_us = 50, .priority = 50},
}};
static_assert(validate_table(kTaskTable) == Status::kOk, "task table is malformed");

using StackExecutive = Executive<Stack, kTaskTable.size()>;

}  // namespace aware::board
