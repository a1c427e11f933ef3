// Small helpers shared by the `aware` subcommands: option values, sensors, percentiles.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/parse.hpp"
#include "models/sensor.hpp"

namespace aware::tools {

// Sensor by name (avia, mid70, mid360); nullptr for anything else.
inline const models::LidarModel* sensor_by_name(const std::string& s) { return models::sensor_by_name(s.c_str()); }

// Parses a number option strictly (core/parse.hpp: the whole text, finite, in range); prints
// "CMD: NAME must be ..., got 'TEXT'" and returns false otherwise.
inline bool parse_number(const char* cmd, const std::string& name, const std::string& text, double lo, double hi,
                         double* out) {
  char why[256];
  if (!parse_real(name.c_str(), text.c_str(), lo, hi, out, why, sizeof why)) {
    std::fprintf(stderr, "%s: %s\n", cmd, why);
    return false;
  }
  return true;
}

// The same for counts, seeds and indices: "1.5", "1e9" and "3abc" are errors, not 1, 1 and 3.
template <class T>
inline bool parse_integer(const char* cmd, const std::string& name, const std::string& text, std::int64_t lo,
                          std::int64_t hi, T* out) {
  char why[256];
  std::int64_t n = 0;
  if (!parse_int(name.c_str(), text.c_str(), lo, hi, &n, why, sizeof why)) {
    std::fprintf(stderr, "%s: %s\n", cmd, why);
    return false;
  }
  *out = static_cast<T>(n);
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
