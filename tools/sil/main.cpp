// aware-sil: the SIL board's executable (the same flight as `aware sim`).
#include <cstdio>
#include <string>
#include <vector>

#include "tools/sil/flight.hpp"

int main(int argc, char** argv) {
  aware::sil::SilConfig cfg;
  std::string error;
  bool help = false;
  if (!aware::sil::parse_sil_args(std::vector<std::string>(argv + 1, argv + argc), &cfg, &error, &help)) {
    std::fprintf(stderr, "aware-sil: %s\n", error.c_str());
    return 2;
  }
  if (help) {
    std::printf("%s", aware::sil::sil_usage());
    return 0;
  }
  const int rc = aware::sil::run_sil(cfg, &error);
  if (rc != 0) std::fprintf(stderr, "aware-sil: %s\n", error.c_str());
  return rc;
}
