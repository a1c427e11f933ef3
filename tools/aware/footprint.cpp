// `aware footprint`: the static memory of the onboard stack, tracked from the foundation on.
#include <cstdio>

#include "board/common/stack.hpp"
#include "tools/aware/commands.hpp"

namespace aware::tools {

int cmd_footprint(const std::vector<std::string>& args) {
  bool json = false;
  for (const auto& a : args) {
    if (a == "--json") {
      json = true;
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: aware footprint [--json]\n  Prints the bytes of static state of the onboard stack "
                  "(executive with its task table and perf counters, topics, task states).\n");
      return 0;
    } else {
      std::fprintf(stderr, "aware footprint: unknown option '%s'\n", a.c_str());
      return 2;
    }
  }
  const std::size_t exec_bytes = sizeof(board::StackExecutive);
  const std::size_t stack_bytes = sizeof(board::Stack);
  const std::size_t tasks = board::kTaskTable.size();
  const std::size_t total = exec_bytes + stack_bytes;
  if (json) {
    std::printf("{\"tasks\": %zu, \"executive_bytes\": %zu, \"stack_bytes\": %zu, \"total_static_bytes\": %zu}\n",
                tasks, exec_bytes, stack_bytes, total);
  } else {
    std::printf("tasks in table          %zu\n", tasks);
    std::printf("executive (table, perf) %zu bytes\n", exec_bytes);
    std::printf("stack (topics, tasks)   %zu bytes\n", stack_bytes);
    std::printf("total static state      %zu bytes (%.2f MiB)\n", total, static_cast<double>(total) / 1048576.0);
  }
  return 0;
}

}  // namespace aware::tools
