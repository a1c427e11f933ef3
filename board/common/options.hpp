// What every front end (aware sim, aware-sil, aware-hil, aware-fc) parses the same way: the
// method names of the paper's comparison, mapped onto the stack's configuration.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "board/common/stack.hpp"

namespace aware::board {

inline constexpr const char* kMethodNames = "fixed-slow, fixed-fast, static:LAMBDA, rule, aware";
inline constexpr const char* kDefaultPolicyFile = "models/policy/aware.int8";

// fixed-slow (1 rad/s) and fixed-fast (8 rad/s) yaw at a constant rate; static:LAMBDA fixes
// lambda_obs (in [0, 100000]); rule schedules it (tasks/policy/weight_rule.hpp); aware lets the
// policy set the weights. False with a one-line reason.
bool configure_method(const char* method, StackConfig* sc, char* why, std::size_t why_len);

// The method flies a policy file (aware).
bool method_uses_policy(const char* method);

// The sensors' mount (models/mount.hpp) from one argument: "key=value key=value ..." or the name
// of a file of `key = value` lines ('#' comments). False with a one-line reason naming the input.
bool parse_mount(const char* text, models::SensorMount* mount, char* why, std::size_t why_len);

// The observability score's tunables (tasks/observability ObservabilityConfig) from
// "KEY=VALUE[,KEY=VALUE...]" (aware sim --obs); false with a one-line reason. The JSON object
// of the same keys (metrics.json "observability").
inline constexpr const char* kObservabilityKeys =
    "guide_ratio, rotation_prior_rad, flat_gain, unknown_prior_scale, unknown_prior_isotropic, look_at_unseen_push, "
    "lio_view_information, lio_view_memory_s, yaw_rate_max_rad_s";
bool parse_observability(const char* text, tasks::ObservabilityConfig* cfg, char* why, std::size_t why_len);
// Every key with its value as parse_observability reads it back (the recordings' obs.* metadata).
std::vector<std::pair<std::string, std::string>> observability_items(const tasks::ObservabilityConfig& cfg);
std::string observability_json(const tasks::ObservabilityConfig& cfg);

}  // namespace aware::board
