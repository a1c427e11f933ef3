// Replays a fuzz target's corpus and a fixed total of seeded mutations of it, for builds without
// libFuzzer (Debian's g++; the `fuzz` CTest label). The same targets link libFuzzer under clang
// for campaigns (tools/fuzz). A target reports a broken invariant by aborting; this driver then
// names the input and writes it to fuzz-crash-<target>.bin in the working directory.
//   fuzz_TARGET CORPUS_DIR [MUTATIONS] [SEED]   (MUTATIONS in all, shared evenly by the corpus files,
//   so a corpus that grows with campaigns does not make the test longer)
#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
const std::vector<std::uint8_t>* g_current = nullptr;
char g_origin[512] = "";
char g_crash_file[256] = "fuzz-crash.bin";

void on_fatal(int sig) {
  // Async-signal-safe only: write the input and a line, then leave.
  const char* msg = sig == SIGALRM ? "fuzz: a single input ran longer than 10 s (hang) on " : "fuzz: crash on ";
  (void)!write(2, msg, std::strlen(msg));
  (void)!write(2, g_origin, std::strlen(g_origin));
  (void)!write(2, "\n", 1);
  if (g_current != nullptr) {
    FILE* f = std::fopen(g_crash_file, "wb");
    if (f != nullptr) {
      std::fwrite(g_current->data(), 1, g_current->size(), f);
      std::fclose(f);
    }
  }
  _exit(1);
}

bool parse_count(const char* s, long lo, long hi, long* out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (*s == '\0' || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

// Interesting values: counts and sizes at the edges of their types.
constexpr std::uint64_t kEdges[] = {0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF, ~0ull};
const char* const kTokens[] = {"999999999999", "-1", "nan", "inf", "1e308", "0", "4294967296", "\n", " "};

void mutate(std::vector<std::uint8_t>* m, std::mt19937_64* rng) {
  const int edits = 1 + static_cast<int>((*rng)() % 6);
  for (int e = 0; e < edits; ++e) {
    const std::size_t at = m->empty() ? 0 : (*rng)() % m->size();
    switch ((*rng)() % 7) {
      case 0: if (!m->empty()) (*m)[at] = static_cast<std::uint8_t>((*rng)()); break;
      case 1: if (!m->empty()) m->resize(at); break;
      case 2: m->insert(m->begin() + static_cast<long>(at), static_cast<std::uint8_t>((*rng)())); break;
      case 3: if (!m->empty()) (*m)[at] ^= static_cast<std::uint8_t>(1u << ((*rng)() % 8)); break;
      case 4: {  // an edge value over 1, 2, 4 or 8 bytes
        const std::uint64_t v = kEdges[(*rng)() % (sizeof kEdges / sizeof kEdges[0])];
        const std::size_t w = std::size_t{1} << ((*rng)() % 4);
        for (std::size_t i = 0; i < w && at + i < m->size(); ++i) (*m)[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
        break;
      }
      case 5: {  // a text token (headers and number fields)
        const char* t = kTokens[(*rng)() % (sizeof kTokens / sizeof kTokens[0])];
        m->insert(m->begin() + static_cast<long>(at), t, t + std::strlen(t));
        break;
      }
      default:  // erase a run
        if (!m->empty()) m->erase(m->begin() + static_cast<long>(at), m->begin() + static_cast<long>(std::min(m->size(), at + 1 + (*rng)() % 16)));
    }
  }
}
}  // namespace

int main(int argc, char** argv) {
  long mutations = 2000, seed = 1;
  if (argc < 2 || (argc > 2 && !parse_count(argv[2], 0, 100000000, &mutations)) ||
      (argc > 3 && !parse_count(argv[3], 0, 1000000000, &seed))) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR [MUTATIONS] [SEED]\n", argv[0]);
    return 2;
  }
  const char* base = std::strrchr(argv[0], '/');
  std::snprintf(g_crash_file, sizeof g_crash_file, "fuzz-crash-%s.bin", base ? base + 1 : argv[0]);
  std::vector<std::pair<std::string, std::vector<std::uint8_t>>> corpus;
  if (DIR* d = opendir(argv[1])) {
    while (dirent* e = readdir(d)) {
      if (e->d_name[0] == '.') continue;
      const std::string path = std::string(argv[1]) + "/" + e->d_name;
      if (FILE* f = std::fopen(path.c_str(), "rb")) {
        std::vector<std::uint8_t> b;
        std::uint8_t buf[65536];
        for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0 && b.size() < (std::size_t{16} << 20);) b.insert(b.end(), buf, buf + n);
        std::fclose(f);
        corpus.emplace_back(path, std::move(b));
      }
    }
    closedir(d);
  }
  if (corpus.empty()) {
    std::fprintf(stderr, "%s: no corpus files in %s\n", argv[0], argv[1]);
    return 2;
  }
  std::sort(corpus.begin(), corpus.end());  // readdir order differs between file systems
  std::signal(SIGSEGV, on_fatal);
  std::signal(SIGABRT, on_fatal);
  std::signal(SIGBUS, on_fatal);
  std::signal(SIGFPE, on_fatal);
  std::signal(SIGALRM, on_fatal);
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
  const long per_file = std::max(1L, mutations / static_cast<long>(corpus.size()));
  long runs = 0;
  for (const auto& [path, bytes] : corpus) {
    std::snprintf(g_origin, sizeof g_origin, "%s", path.c_str());
    g_current = &bytes;
    alarm(10);
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    ++runs;
    for (long k = 0; k < per_file; ++k) {
      std::vector<std::uint8_t> m = bytes;
      mutate(&m, &rng);
      std::snprintf(g_origin, sizeof g_origin, "%s, mutation %ld (seed %ld)", path.c_str(), k, seed);
      g_current = &m;
      alarm(10);
      LLVMFuzzerTestOneInput(m.data(), m.size());
      ++runs;
    }
  }
  alarm(0);
  std::printf("%s: %ld inputs from %zu corpus files, no crash, hang or broken invariant\n", argv[0], runs, corpus.size());
  return 0;
}
