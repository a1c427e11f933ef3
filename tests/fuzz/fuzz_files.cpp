// Fuzz target for the line- and record-based readers that take a path: the policy's states file
// and the expert path file (byte 0 picks which). The input goes to a private temporary file.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>
#include <vector>

#include "tests/fuzz/fuzz_check.hpp"
#include "tools/quantize/states_io.hpp"
#include "tools/sim/planner.hpp"

namespace {
const std::string& scratch() {
  static const std::string path = [] {
    char t[] = "/tmp/aware_fuzz_XXXXXX";
    const int fd = mkstemp(t);
    if (fd >= 0) close(fd);
    return std::string(t);
  }();
  return path;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  FILE* f = std::fopen(scratch().c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  std::string error;
  if ((data[0] & 1) == 0) {
    std::vector<aware::tasks::policy::PolicyInput> states;
    if (!aware::tools::quantize::read_states(scratch(), &states, &error)) {
      FUZZ_CHECK(one_line_naming(error, scratch()), "a states error is one line naming the file");
      return 0;
    }
    FUZZ_CHECK(!states.empty() && states.size() <= size / 4, "states come from the file's records");
    for (const auto& s : states) {
      for (float v : s.state) FUZZ_CHECK(std::isfinite(v), "loaded states are finite");
    }
  } else {
    aware::sim::Path path;
    std::vector<int> lines;
    if (!aware::sim::load_path_file(scratch(), &path, &error, &lines)) {
      FUZZ_CHECK(one_line_naming(error, scratch()), "a path error is one line naming the file");
      FUZZ_CHECK(path.empty(), "a failed path load leaves no points");
      return 0;
    }
    FUZZ_CHECK(path.size() >= 2 && lines.size() == path.size(), "a path has two points or more, each with its line");
    for (const auto& p : path) FUZZ_CHECK(p.allFinite(), "path points are finite");
  }
  return 0;
}
