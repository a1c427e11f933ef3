// `aware bench <what>`: dispatch to the benchmarks.
#include <cstdio>

#include "tools/aware/commands.hpp"

namespace aware::tools {

int cmd_bench(const std::vector<std::string>& args) {
  const char* usage =
      "usage: aware bench <mpc|perception|policy|timing|sim|lio|can|accuracy|reward> [options]   (--help on each)\n"
      "  mpc        reference MPC problem: speed, iterations, u0 error, allocations\n"
      "  policy     the int8 actor: time per kernel, bit-exactness, error against float\n"
      "  perception ScanBlock, panorama and observability sweep on a full ScanBlock\n"
      "  sim        simulator: LiDAR rendering from a real map and the whole 100 ms simulation step\n"
      "  lio        LIO per-scan time and accuracy on a simulated flight\n"
      "  timing     the whole executive on simulated inputs: per-task and frame times, allocations\n"
      "  can        the UDP multicast CAN backend: frame latency and loss under the HIL load\n"
      "  accuracy   the paper's APE comparison: closed-loop flights by scene, method and seed\n"
      "  reward     does the training reward rank recorded flights as their APE does\n";
  if (args.empty()) {
    std::fprintf(stderr, "%s", usage);
    return 2;
  }
  const std::string& what = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (what == "--help" || what == "-h") {
    std::printf("%s", usage);
    return 0;
  }
  if (what == "mpc") return bench_mpc(rest);
  if (what == "perception") return bench_perception(rest);
  if (what == "sim") return bench_sim(rest);
  if (what == "lio") return bench_lio(rest);
  if (what == "accuracy") return bench_accuracy(rest);
  if (what == "policy") return bench_policy(rest);
  if (what == "timing") return bench_timing(rest);
  if (what == "can") return bench_can(rest);
  if (what == "reward") return bench_reward(rest);
  std::fprintf(stderr, "aware bench: unknown benchmark '%s'\n", what.c_str());
  return 2;
}

}  // namespace aware::tools
