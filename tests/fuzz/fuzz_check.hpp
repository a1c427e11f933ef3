// A broken invariant in a fuzz target: say which, then abort (libFuzzer and the driver both keep
// the input that did it).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#define FUZZ_CHECK(cond, what)                                              \
  do {                                                                      \
    if (!(cond)) {                                                          \
      std::fprintf(stderr, "fuzz: invariant broken: %s (%s)\n", what, #cond); \
      std::abort();                                                         \
    }                                                                       \
  } while (0)

// The loaders' promise: a failure is one line that names the input first.
inline bool one_line_naming(const std::string& error, const std::string& name) {
  return !error.empty() && error.rfind(name, 0) == 0 && error.find('\n') == std::string::npos;
}
