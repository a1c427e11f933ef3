// A test case that cannot check what it claims on this machine reports a skip, not a pass: it
// prints why and leaves with status 77, which ctest records as "Skipped" (aware_add_test sets
// SKIP_RETURN_CODE 77). ctest runs one test case per process, so nothing else is cut short; run
// by hand with several test cases selected, the run stops at the first skip.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace aware::test {

[[noreturn]] inline void skip(const char* reason) {
  std::printf("SKIPPED: %s\n", reason);
  std::fflush(stdout);
  std::_Exit(77);
}

}  // namespace aware::test
