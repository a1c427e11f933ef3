// Fuzz target for the policy file loader (int8 and float32 kinds): any input is refused with a
// reason or decodes to a policy that encodes back to the same bytes.
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "core/crc.hpp"
#include "tasks/policy/policy_file.hpp"
#include "tests/fuzz/fuzz_check.hpp"

using namespace aware;
using namespace aware::tasks::policy;

namespace {
template <class P>
void check(const std::uint8_t* data, std::size_t size, std::size_t file_bytes) {
  static P p;  // large: kept off the stack
  StateEncoding enc;
  const char* why = nullptr;
  const Status st = decode_policy(data, size, &p, &enc, &why);
  if (st != Status::kOk) {
    FUZZ_CHECK(why != nullptr && why[0] != '\0', "a refused policy file has a reason");
    return;
  }
  static std::vector<std::uint8_t> back(file_bytes);
  std::size_t n = 0;
  FUZZ_CHECK(encode_policy(p, enc, back.data(), back.size(), &n) == Status::kOk, "a decoded policy encodes");
  FUZZ_CHECK(n == size && std::memcmp(back.data(), data, n) == 0, "a decoded policy encodes back to its bytes");
}
}  // namespace

// Byte 0 picks the mode: bit 0 set, the last four bytes are replaced by the CRC of the rest, so
// that mutations reach the checks behind the checksum (scales, zero points, shapes).
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static std::vector<std::uint8_t> file;
  file.assign(data + 1, data + size);
  if ((data[0] & 1) != 0 && file.size() >= 4) {
    const std::uint32_t c = crc32(file.data(), file.size() - 4);
    std::memcpy(file.data() + file.size() - 4, &c, 4);
  }
  check<QuantPolicy>(file.data(), file.size(), kQuantFileBytes);
  check<FloatPolicy>(file.data(), file.size(), kFloatFileBytes);
  return 0;
}
