#include "board/common/options.hpp"

#include "core/parse.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace aware::board {

bool configure_method(const char* m, StackConfig* sc, char* why, std::size_t why_len) {
  if (std::strcmp(m, "fixed-slow") == 0 || std::strcmp(m, "fixed-fast") == 0) {
    sc->yaw_mode = tasks::YawMode::kFixedRate;
    sc->fixed_yaw_rate_rad_s = std::strcmp(m, "fixed-slow") == 0 ? 1.0 : 8.0;
    return true;
  }
  if (std::strncmp(m, "static:", 7) == 0) {
    double lambda = 0.0;
    if (!parse_real("static:LAMBDA's lambda_obs", m + 7, 0.0, 1e5, &lambda, why, why_len)) return false;
    sc->yaw_mode = tasks::YawMode::kObservability;
    sc->static_weights.lambda_obs = lambda;
    return true;
  }
  if (std::strcmp(m, "rule") == 0) {
    sc->yaw_mode = tasks::YawMode::kObservability;
    sc->weight_rule = true;
    return true;
  }
  if (method_uses_policy(m)) {
    sc->yaw_mode = tasks::YawMode::kObservability;  // the policy sets the weights, lambda_obs included
    return true;
  }
  std::snprintf(why, why_len, "unknown method '%s' (%s)", m, kMethodNames);
  return false;
}

bool method_uses_policy(const char* m) { return std::strcmp(m, "aware") == 0; }

namespace {

// One "key=value" or "key = value" item (trimmed) into the mount.
bool mount_item(const std::string& item, const std::string& where, models::SensorMount* m, char* why,
                std::size_t why_len) {
  const auto eq = item.find('=');
  auto trim = [](const std::string& x) {
    const auto a = x.find_first_not_of(" \t"), b = x.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : x.substr(a, b - a + 1);
  };
  if (eq == std::string::npos) {
    std::snprintf(why, why_len, "%s: '%s' is not key=value", where.c_str(), item.c_str());
    return false;
  }
  char reason[256];
  if (!models::set_mount_key(m, trim(item.substr(0, eq)).c_str(), trim(item.substr(eq + 1)).c_str(), reason,
                             sizeof reason)) {
    std::snprintf(why, why_len, "%s: %s", where.c_str(), reason);
    return false;
  }
  return true;
}

}  // namespace

bool parse_mount(const char* text, models::SensorMount* mount, char* why, std::size_t why_len) {
  const std::string v = text != nullptr ? text : "";
  if (v.find('=') != std::string::npos) {
    std::stringstream ss(v);
    for (std::string item; ss >> item;)
      if (!mount_item(item, "--mount", mount, why, why_len)) return false;
    return true;
  }
  std::error_code ec;
  std::ifstream in(v);
  if (v.empty() || !in || std::filesystem::is_directory(v, ec)) {
    std::snprintf(why, why_len, "--mount: '%s': cannot read (key=value pairs, or a file of key = value lines)",
                  v.c_str());
    return false;
  }
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    line = line.substr(0, line.find('#'));
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (!mount_item(line, v + ":" + std::to_string(n), mount, why, why_len)) return false;
  }
  return true;
}

namespace {

struct ObsKey {
  const char* name;
  double tasks::ObservabilityConfig::*field;
  double lo, hi;
};
constexpr ObsKey kObsKeys[] = {
    {"guide_ratio", &tasks::ObservabilityConfig::guide_ratio, 0.0, 0.95},
    {"rotation_prior_rad", &tasks::ObservabilityConfig::rotation_prior_rad, 0.0, 1.0},
    {"flat_gain", &tasks::ObservabilityConfig::flat_gain, 0.0, 0.9},
    {"unknown_prior_scale", &tasks::ObservabilityConfig::unknown_prior_scale, 0.0, 10.0},
    {"unknown_prior_isotropic", &tasks::ObservabilityConfig::unknown_prior_isotropic, 0.0, 1.0},
    {"lio_view_memory_s", &tasks::ObservabilityConfig::lio_view_memory_s, 0.1, 60.0},
    {"yaw_rate_max_rad_s", &tasks::ObservabilityConfig::yaw_rate_max_rad_s, 0.0, 100.0},
};
struct ObsFlag {
  const char* name;
  bool tasks::ObservabilityConfig::*field;
};
constexpr ObsFlag kObsFlags[] = {
    {"look_at_unseen_push", &tasks::ObservabilityConfig::look_at_unseen_push},
    {"lio_view_information", &tasks::ObservabilityConfig::lio_view_information},
};

}  // namespace

bool parse_observability(const char* text, tasks::ObservabilityConfig* cfg, char* why, std::size_t why_len) {
  std::string v = text != nullptr ? text : "";
  for (char& c : v) c = c == ',' ? ' ' : c;
  std::stringstream ss(v);
  int items = 0;
  for (std::string item; ss >> item; ++items) {
    const auto eq = item.find('=');
    const std::string key = item.substr(0, eq);
    const ObsFlag* f = nullptr;
    for (const auto& o : kObsFlags) f = key == o.name ? &o : f;
    if (f != nullptr && eq != std::string::npos) {
      const std::string b = item.substr(eq + 1);
      if (b != "0" && b != "1") {
        std::snprintf(why, why_len, "--obs %s must be 0 or 1, got '%s'", f->name, b.c_str());
        return false;
      }
      cfg->*(f->field) = b == "1";
      continue;
    }
    const ObsKey* k = nullptr;
    for (const auto& o : kObsKeys) k = key == o.name ? &o : k;
    if (eq == std::string::npos || k == nullptr) {
      std::snprintf(why, why_len, "--obs: '%s' is not KEY=VALUE with KEY one of %s", item.c_str(), kObservabilityKeys);
      return false;
    }
    const std::string name = "--obs " + key;
    if (!parse_real(name.c_str(), item.c_str() + eq + 1, k->lo, k->hi, &(cfg->*(k->field)), why, why_len)) return false;
  }
  if (items == 0) {
    std::snprintf(why, why_len, "--obs: expected KEY=VALUE[,KEY=VALUE...] with KEY one of %s", kObservabilityKeys);
    return false;
  }
  return true;
}

std::vector<std::pair<std::string, std::string>> observability_items(const tasks::ObservabilityConfig& cfg) {
  std::vector<std::pair<std::string, std::string>> items;
  for (const auto& o : kObsKeys) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", cfg.*(o.field));  // reads back to the same bits
    items.emplace_back(o.name, buf);
  }
  for (const auto& f : kObsFlags) items.emplace_back(f.name, cfg.*(f.field) ? "1" : "0");
  return items;
}

std::string observability_json(const tasks::ObservabilityConfig& cfg) {
  std::string out = "{";
  for (const auto& [key, value] : observability_items(cfg)) {
    bool flag = false;
    for (const auto& f : kObsFlags) flag = flag || key == f.name;
    out += (out.size() > 1 ? ", \"" : "\"") + key + "\": " + (flag ? (value == "1" ? "true" : "false") : value);
  }
  return out + "}";
}

}  // namespace aware::board
