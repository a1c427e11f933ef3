// `aware`: the command-line front end of the tools (simulation, benchmarks, training, plots).
#include <cstdio>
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

}  // namespace

int main(int argc, char** argv) {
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
