// Strict numbers for every front end (flags, config keys, suite and realism files): the whole text
// is the number, it lies in the stated range, and a failure says why in one line that names the
// flag or key and quotes the value. No allocation, no exceptions (usable on the flight board).
#pragma once

#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace aware {

namespace parse_detail {
inline bool fail(const char* name, const char* what, const char* text, char* why, std::size_t why_len) {
  if (why != nullptr && why_len > 0) std::snprintf(why, why_len, "%s must be %s, got '%s'", name, what, text);
  return false;
}
// Refuses what strtol/strtod would quietly accept: leading spaces, an empty text, a trailing rest.
inline bool clean(const char* text) {
  return text != nullptr && text[0] != '\0' && text[0] != ' ' && text[0] != '\t' && text[0] != '\n';
}
}  // namespace parse_detail

// A decimal integer in [lo, hi] ("1e9", "3abc", " 7", "0x10" and "-1" for a count are errors).
inline bool parse_int(const char* name, const char* text, std::int64_t lo, std::int64_t hi, std::int64_t* out,
                      char* why, std::size_t why_len) {
  char what[96];
  std::snprintf(what, sizeof what, "an integer in [%lld, %lld]", static_cast<long long>(lo), static_cast<long long>(hi));
  if (!parse_detail::clean(text)) return parse_detail::fail(name, what, text ? text : "", why, why_len);
  for (const char* p = text; *p != '\0'; ++p) {
    const bool sign = (*p == '-' || *p == '+') && p == text;
    if (!sign && (*p < '0' || *p > '9')) return parse_detail::fail(name, what, text, why, why_len);
  }
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  if (errno == ERANGE || end == text || *end != '\0' || v < lo || v > hi) {
    return parse_detail::fail(name, what, text, why, why_len);
  }
  *out = static_cast<std::int64_t>(v);
  return true;
}

// A finite real in [lo, hi] (decimal or exponent notation; "nan", "inf", hex floats and a trailing
// rest are errors).
inline bool parse_real(const char* name, const char* text, double lo, double hi, double* out, char* why,
                       std::size_t why_len) {
  char what[96];
  std::snprintf(what, sizeof what, "a number in [%g, %g]", lo, hi);
  if (!parse_detail::clean(text)) return parse_detail::fail(name, what, text ? text : "", why, why_len);
  for (const char* p = text; *p != '\0'; ++p) {
    const char c = *p;
    const bool ok = (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e' || c == 'E';
    if (!ok) return parse_detail::fail(name, what, text, why, why_len);
  }
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (errno == ERANGE || end == text || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
    return parse_detail::fail(name, what, text, why, why_len);
  }
  *out = v;
  return true;
}

}  // namespace aware
