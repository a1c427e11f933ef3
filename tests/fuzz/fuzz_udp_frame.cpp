// Fuzz target for the UDP multicast frame decoder (corpus: tests/fuzz/corpus/udp_frame): a decoded
// frame keeps the bus rules and re-encodes to one that decodes the same.
#include <cstdio>
#include <cstring>

#include "hal/can/udp_multicast.hpp"
#include "tests/fuzz/fuzz_check.hpp"

using namespace aware;

namespace {
int run_one(const std::uint8_t* d, std::size_t n) {
  hal::CanFrame f;
  double ts = 0;
  if (hal::udp_decode_frame(d, n, &f, &ts) != Status::kOk) return 0;
  // A decoded frame must satisfy the bus rules, and re-encode to something that decodes the same.
  if (f.len > (f.fd ? 64 : 8) || (!f.extended && f.id > 0x7FF)) {
    std::fprintf(stderr, "decoded frame breaks the bus rules: id %x len %u fd %d\n", f.id, f.len, f.fd);
    return 1;
  }
  std::uint8_t buf[hal::kUdpMaxDatagram];
  std::size_t m = 0;
  hal::CanFrame g;
  if (hal::udp_encode_frame(f, ts, buf, sizeof(buf), &m) != Status::kOk) {
    std::fprintf(stderr, "decoded but not re-encodable: id %x len %u fd %d\n", f.id, f.len, f.fd);
    return 1;
  }
  if (hal::udp_decode_frame(buf, m, &g, nullptr) != Status::kOk) {
    std::fprintf(stderr, "re-encoded frame does not decode: id %x len %u fd %d ext %d\n", f.id, f.len, f.fd, f.extended);
    return 1;
  }
  return (g.id == f.id && g.len == f.len && std::memcmp(g.data.data(), f.data.data(), f.len) == 0) ? 0 : 1;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FUZZ_CHECK(run_one(data, size) == 0, "a decoded frame re-encodes and decodes the same");
  return 0;
}
