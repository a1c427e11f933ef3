// Fuzz target for the PCD and PLY readers (the first byte picks the format): any input either
// loads finite points inside the map bounds or fails with one line naming the file.
#include <cmath>
#include <cstdint>
#include <string>

#include "tests/fuzz/fuzz_check.hpp"
#include "tools/sim/map_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool ply = (data[0] & 1) != 0;
  const std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  const std::string name = ply ? "fuzz.ply" : "fuzz.pcd";
  aware::sim::MapCloud cloud;
  std::string error;
  const bool ok = ply ? aware::sim::parse_ply(bytes, name, &cloud, &error) : aware::sim::parse_pcd(bytes, name, &cloud, &error);
  if (!ok) {
    FUZZ_CHECK(one_line_naming(error, name), "a map error is one line naming the file");
    FUZZ_CHECK(cloud.points.empty(), "a failed load leaves no points");
    return 0;
  }
  FUZZ_CHECK(cloud.points.size() <= bytes.size(), "no more points than bytes");
  for (const auto& p : cloud.points) {
    FUZZ_CHECK(p.allFinite(), "loaded points are finite");
    FUZZ_CHECK(p.cwiseAbs().maxCoeff() <= aware::sim::kMapCoordMax_m, "loaded points are inside the map bounds");
  }
  return 0;
}
