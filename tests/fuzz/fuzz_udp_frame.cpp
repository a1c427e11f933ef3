// Fuzz target for the UDP multicast frame decoder, run on its corpus (tests/fuzz/corpus/udp_frame)
// plus seeded mutations of every corpus file. Built as a plain driver (no libFuzzer in Debian's
// g++); under the sanitizer preset it runs with ASan and UBSan.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <random>
#include <string>
#include <vector>

#include "hal/can/udp_multicast.hpp"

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

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: fuzz_udp_frame CORPUS_DIR [MUTATIONS_PER_FILE]\n");
    return 2;
  }
  const int mutations = argc > 2 ? std::atoi(argv[2]) : 20000;
  std::vector<std::vector<std::uint8_t>> corpus;
  if (DIR* d = opendir(argv[1])) {
    while (dirent* e = readdir(d)) {
      if (e->d_name[0] == '.') continue;
      const std::string path = std::string(argv[1]) + "/" + e->d_name;
      if (FILE* f = std::fopen(path.c_str(), "rb")) {
        std::vector<std::uint8_t> b(4096);
        b.resize(std::fread(b.data(), 1, b.size(), f));
        std::fclose(f);
        corpus.push_back(b);
      }
    }
    closedir(d);
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "fuzz_udp_frame: no corpus files in %s\n", argv[1]);
    return 2;
  }
  std::mt19937 rng(12345);
  long runs = 0, failures = 0;
  for (const auto& c : corpus) {
    failures += run_one(c.data(), c.size());
    ++runs;
    for (int k = 0; k < mutations; ++k) {
      std::vector<std::uint8_t> m = c;
      const int edits = 1 + static_cast<int>(rng() % 6);
      for (int e = 0; e < edits; ++e) {
        const unsigned op = rng() % 4;
        if (op == 0 && !m.empty()) m[rng() % m.size()] = static_cast<std::uint8_t>(rng());  // overwrite
        if (op == 1 && !m.empty()) m.resize(rng() % m.size());                              // truncate
        if (op == 2) m.insert(m.begin() + static_cast<long>(m.empty() ? 0 : rng() % m.size()), static_cast<std::uint8_t>(rng()));
        if (op == 3 && m.size() > 1) m[rng() % m.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));  // bit flip
      }
      failures += run_one(m.data(), m.size());
      ++runs;
    }
  }
  std::printf("fuzz_udp_frame: %ld inputs from %zu corpus files, %ld invariant failures\n", runs, corpus.size(), failures);
  return failures == 0 ? 0 : 1;
}
