// `aware replay`: the stack flown again on a recording's inputs (tools/replay).
#include <cstdio>

#include "tools/aware/commands.hpp"
#include "tools/replay/replay.hpp"

namespace aware::tools {

int cmd_replay(const std::vector<std::string>& args) {
  replay::ReplayConfig cfg;
  std::string error;
  bool help = false;
  if (!replay::parse_replay_args(args, &cfg, &error, &help)) {
    std::fprintf(stderr, "aware replay: %s\n", error.c_str());
    return 2;
  }
  if (help) {
    std::printf("%s", replay::replay_usage());
    return 0;
  }
  const int rc = replay::run_replay(cfg, &error);
  if (rc != 0) std::fprintf(stderr, "aware replay: %s\n", error.c_str());
  return rc;
}

}  // namespace aware::tools
