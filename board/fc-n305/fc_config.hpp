// aware-fc's configuration: `key = value` lines from the defaults, a file and the command line (later
// ones win), each value remembered with where it came from, then validated as a whole. Tools code
// (start-up only): it allocates.
#pragma once

#include <cstddef>
#include <map>
#include <string>

#include "models/mount.hpp"
#include "models/sensor.hpp"
#include "tasks/observability/observability.hpp"

namespace aware::board::fc {

// The default configuration, as a file (the --help text and the first source of every key).
extern const char* const kDefaults;
// A configuration file is a few hundred bytes; anything far larger is refused before it is read.
inline constexpr std::size_t kMaxFileBytes = 1u << 20;

// The keys as given, with where each came from ("FILE:LINE", "command line" or "default").
struct FcKeys {
  std::map<std::string, std::string> value;
  std::map<std::string, std::string> origin;
};

// The configuration in effect, validated.
struct FcConfig {
  std::string can, method, policy;
  std::string record;  // "" : not recording
  const models::LidarModel* sensor = nullptr;
  int cpu = 1, priority = 80;
  bool lock_memory = true;
  double duration_s = 0.0, rig_timeout_s = 3.0;
  models::SensorMount mount{};
  tasks::ObservabilityConfig observability{};  // observability = KEY=V,... (default: the paper's score)
  std::string effective;  // every key in order, as a file that parses back to this configuration
};

FcKeys default_keys();
// One line: blank, a comment, or `key = value` with a known key. Error: what is wrong with it.
bool parse_line(const std::string& line, const std::string& origin, FcKeys* keys, std::string* error);
// Every line of `text` (a file's contents), origin "NAME:LINE"; the error names the line.
bool parse_text(const std::string& text, const std::string& name, FcKeys* keys, std::string* error);
// Every value checked (numbers strictly, the method, the sensor, the mount); the error names the
// key's origin, the key and the bad value.
bool resolve(const FcKeys& keys, FcConfig* out, std::string* error);

}  // namespace aware::board::fc
