// Fuzz target for aware-fc's configuration (board/fc-n305/fc_config): the input is a config file's
// text over the defaults. A bad file is one error line naming where; a good one resolves, and the
// configuration in effect that --print-config writes parses back to itself.
#include <cstdint>
#include <string>

#include "board/fc-n305/fc_config.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace fc = aware::board::fc;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fc::FcKeys keys = fc::default_keys();
  std::string error;
  if (!fc::parse_text(text, "fuzz.conf", &keys, &error)) {
    FUZZ_CHECK(one_line_naming(error, "fuzz.conf:"), "a parse error is one line naming the file and line");
    return 0;
  }
  fc::FcConfig c;
  if (!fc::resolve(keys, &c, &error)) {
    FUZZ_CHECK(!error.empty() && error.find('\n') == std::string::npos, "a value error is one line");
    FUZZ_CHECK(error.rfind("fuzz.conf:", 0) == 0 || error.rfind("default", 0) == 0, "it names where the value came from");
    return 0;
  }
  FUZZ_CHECK(c.sensor != nullptr && c.priority >= 0 && c.priority <= 99 && c.cpu >= -1, "resolved values in range");
  fc::FcKeys again;
  fc::FcConfig c2;
  FUZZ_CHECK(fc::parse_text(c.effective, "effective", &again, &error), "the configuration in effect parses");
  FUZZ_CHECK(fc::resolve(again, &c2, &error), "... and resolves");
  FUZZ_CHECK(c2.effective == c.effective, "... to itself");
  return 0;
}
