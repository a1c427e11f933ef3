// `aware replay FILE.mcap --out DIR`: the recorded inputs (board/record/recorder.hpp) fed into a SIL board with
// the recorded configuration, as fast as the CPU allows, writing the flight's files again and
// comparing every output with the recorded one.
#pragma once

#include <string>
#include <vector>

namespace aware::replay {

struct ReplayConfig {
  std::string file, out_dir;
  std::string method;       // "" : the recorded one
  std::string policy_file;  // "" : the recorded attachment
};

bool parse_replay_args(const std::vector<std::string>& args, ReplayConfig* cfg, std::string* error, bool* help);
const char* replay_usage();
// 0; 2 with *error for bad input (not an MCAP recording, no configuration); 1 if the replayed outputs
// differ from a --clock sim recording's (the replay is not the flight it should be).
int run_replay(const ReplayConfig& cfg, std::string* error);

}  // namespace aware::replay
