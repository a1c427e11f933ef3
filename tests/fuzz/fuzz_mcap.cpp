// Fuzz target for the MCAP reader and the recordings' JSON (board/record/mcap.hpp): any bytes read to an end
// with a report, never past what is there; every message's JSON parses or is refused with a reason,
// and the configuration metadata decodes or is refused with one.
#include <cstdint>
#include <cstdio>
#include <string>

#include "board/record/recorder.hpp"
#include "board/record/json.hpp"
#include "board/record/mcap.hpp"
#include "tests/fuzz/fuzz_check.hpp"

using namespace aware;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::FILE* f = fmemopen(const_cast<std::uint8_t*>(data), size, "rb");
  if (f == nullptr) return 0;  // fmemopen refuses a zero-length buffer
  std::uint64_t messages = 0;
  mcap::ReadHandlers h;
  h.message = [&](const mcap::Message& m) {
    ++messages;
    record::json::Value v;
    std::string why;
    if (!record::json::parse(reinterpret_cast<const char*>(m.data), m.size, &v, &why))
      FUZZ_CHECK(!why.empty(), "refused JSON has a reason");
    return true;
  };
  h.metadata = [](const std::string&, const mcap::KeyValues& kv) {
    record::RecordConfig c;
    std::string why;
    if (!record::decode_config(kv, &c, &why)) FUZZ_CHECK(!why.empty(), "a refused configuration has a reason");
  };
  mcap::ReadReport r;
  std::string error;
  const bool ok = mcap::read_stream(f, size, h, &r, &error);
  std::fclose(f);
  if (!ok) {
    FUZZ_CHECK(!error.empty(), "a refused file has a reason");
    return 0;
  }
  FUZZ_CHECK(r.read_bytes <= r.file_bytes, "never read past the end");
  FUZZ_CHECK(r.messages == messages, "every message counted was delivered");
  FUZZ_CHECK(!r.complete || r.problem.empty(), "a complete file has no problem");
  return 0;
}
