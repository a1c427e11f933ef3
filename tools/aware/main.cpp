// `aware`: the command-line front end of the tools (simulation, benchmarks, training, plots).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "tools/aware/commands.hpp"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>& args);  // nullptr: not available in this build yet
  const char* pending;                               // why not, and where it is tracked
};

const Command kCommands[] = {
    {"footprint", "print the static memory of the onboard stack", &aware::tools::cmd_footprint, nullptr},
    {"scenes", "list the simulator's scenes; export one as PCD/PLY with its expert path", &aware::tools::cmd_scenes,
     nullptr},
    {"render", "fly a scene's expert path and write what the simulated LiDAR saw", &aware::tools::cmd_render, nullptr},
    {"sim", "fly one closed-loop simulation (the onboard stack in lockstep with the simulator)",
     &aware::tools::cmd_sim, nullptr},
    {"replay", "fly the stack again on a recording's inputs (aware sim --record FILE.mcap) and compare",
     &aware::tools::cmd_replay, nullptr},
    {"bench", "micro and frame benchmarks (mpc, perception, policy, sim, lio, accuracy)",
     &aware::tools::cmd_bench, nullptr},
    {"train", "train the policy with PPO on closed-loop flights", &aware::tools::cmd_train, nullptr},
    {"quantize", "quantize a float policy checkpoint to the int8 policy file (GPTQ, calibration)",
     &aware::tools::cmd_quantize, nullptr},
    {"can", "watch or poke a CAN bus (udp multicast as python-can, or socketcan): dump, send",
     &aware::tools::cmd_can, nullptr},
    {"hil-bridge", "the simulated rig for aware-hil over CAN (sensors out, setpoints in, evaluation)",
     &aware::tools::cmd_hil_bridge, nullptr},
    {"plot", "plot flight results (PNG, python3-matplotlib)", &aware::tools::cmd_plot, nullptr},
};

void usage(FILE* out) {
  std::fprintf(out, "usage: aware <command> [options]   (aware <command> --help for details)\n\ncommands:\n");
  for (const auto& c : kCommands) {
    std::fprintf(out, "  %-10s %s%s\n", c.name, c.summary, c.run ? "" : "  [not available yet]");
  }
}

// The simulator and the trainer build large scenes, renderer tables and rollout buffers with
// malloc and read them at random: in 4 KiB pages that is a TLB miss on most reads and a page fault
// for every 4 KiB touched at start-up. glibc (2.35 and later) backs its heap with transparent huge
// pages when the tunable glibc.malloc.hugetlb=1 is set before the process starts, so the front end
// sets it and starts itself again, once. Measured on 30 s flights: forest 7-13 % less CPU time, building 2 %.
// AWARE_MALLOC_HUGETLB=0 keeps the process as it was started.
void restart_with_huge_page_heap(char** argv) {
  const char* off = std::getenv("AWARE_MALLOC_HUGETLB");
  if (off != nullptr && std::strcmp(off, "0") == 0) return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && std::strstr(tunables, "glibc.malloc.hugetlb") != nullptr) return;
  std::string value = tunables != nullptr && *tunables != '\0' ? std::string(tunables) + ":" : std::string();
  value += "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  // The resolved path, not /proc/self/exe: the process keeps its name ("aware", not "exe").
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  if (n > 0) {
    self[n] = '\0';
    execv(self, argv);  // returns only on failure: carry on as started
  }
  unsetenv("GLIBC_TUNABLES");
  if (tunables != nullptr) setenv("GLIBC_TUNABLES", tunables, 1);
}

}  // namespace

int main(int argc, char** argv) {
  restart_with_huge_page_heap(argv);
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    if (c.run == nullptr) {
      std::fprintf(stderr, "aware %s: not available yet in this build; it comes with %s\n", c.name, c.pending);
      return 3;
    }
    return c.run(std::vector<std::string>(argv + 2, argv + argc));
  }
  std::fprintf(stderr, "aware: unknown command '%s' (try aware --help)\n", name.c_str());
  return 2;
}
