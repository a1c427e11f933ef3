// Fuzz target for the CAN LiDAR sector reassembler: the input is cut into 64-byte CAN FD frames
// (a short last one included) and pushed in order. Whatever arrives, the reassembler's counters
// add up, a completed sector has at most its capacity of finite points, and nothing crashes.
#include <cmath>
#include <cstdint>

#include "models/can/messages.hpp"
#include "tests/fuzz/fuzz_check.hpp"

using namespace aware;
using namespace aware::models::can;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static SectorReassembler<4> r;
  r = SectorReassembler<4>{};
  static SectorPoint pts[kMaxSectorPoints];
  std::uint64_t ok = 0, refused = 0;
  for (std::size_t at = 0; at < size; at += 64) {
    const std::size_t len = size - at < 64 ? size - at : 64;
    SectorHeader h;
    const Status st = r.push(data + at, len, &h, pts);
    if (st == Status::kOk) {
      ++ok;
      FUZZ_CHECK(h.n_points <= kMaxSectorPoints, "a sector holds at most its capacity");
      for (int k = 0; k < h.n_points; ++k) {
        FUZZ_CHECK(std::isfinite(pts[k].x) && std::isfinite(pts[k].y) && std::isfinite(pts[k].z) &&
                       std::isfinite(pts[k].t_s),
                   "decoded points are finite");
      }
    } else if (st != Status::kEmpty) {
      ++refused;
    }
  }
  const ReassemblyStats& s = r.stats();
  FUZZ_CHECK(s.completed == ok, "completed sectors are counted");
  FUZZ_CHECK(s.frames == (size + 63) / 64, "every frame is counted");
  FUZZ_CHECK(s.bad_length + s.bad_index + s.crc_failures >= refused, "every refusal is counted");
  return 0;
}
