#pragma once

#include <string>
#include <vector>

namespace aware::tools {

// Each returns the process exit status: 0 ok, 2 bad usage or input.
int cmd_footprint(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);
int bench_mpc(const std::vector<std::string>& args);
int bench_perception(const std::vector<std::string>& args);
int bench_sim(const std::vector<std::string>& args);
int bench_lio(const std::vector<std::string>& args);
int bench_accuracy(const std::vector<std::string>& args);
int cmd_scenes(const std::vector<std::string>& args);
int cmd_render(const std::vector<std::string>& args);
int cmd_sim(const std::vector<std::string>& args);
int cmd_replay(const std::vector<std::string>& args);
int cmd_plot(const std::vector<std::string>& args);
int cmd_quantize(const std::vector<std::string>& args);
int cmd_train(const std::vector<std::string>& args);
int cmd_can(const std::vector<std::string>& args);
int cmd_hil_bridge(const std::vector<std::string>& args);
int bench_policy(const std::vector<std::string>& args);
int bench_timing(const std::vector<std::string>& args);
int bench_reward(const std::vector<std::string>& args);
int bench_can(const std::vector<std::string>& args);

}  // namespace aware::tools
