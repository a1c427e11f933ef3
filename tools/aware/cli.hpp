// Small helpers shared by the `aware` subcommands: option values, sensors, percentiles.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "models/sensor.hpp"

namespace aware::tools {

// Sensor by name (avia, mid70, mid360); nullptr for anything else.
inline const models::LidarModel* sensor_by_name(const std::string& s) { return models::sensor_by_name(s.c_str()); }

// Parses a number option; prints "CMD: --NAME must be ..." and returns false when out of range.
inline bool parse_number(const char* cmd, const std::string& name, const std::string& text, double lo, double hi,
                         double* out) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
    std::fprintf(stderr, "%s: %s must be a number in [%g, %g], got '%s'\n", cmd, name.c_str(), lo, hi, text.c_str());
    return false;
  }
  *out = v;
  return true;
}

// Nearest-rank percentile (q in [0, 1]).
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::clamp<double>(std::ceil(q * static_cast<double>(v.size())) - 1.0, 0.0, static_cast<double>(v.size() - 1)));
  return v[i];
}

}  // namespace aware::tools
