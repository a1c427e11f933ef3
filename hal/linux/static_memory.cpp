#include "hal/linux/static_memory.hpp"

#include <sys/mman.h>

#include <cstdint>

namespace aware::hal {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
}

StaticRegion map_static_region(std::size_t bytes) {
  StaticRegion r;
  const std::size_t want = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  // Over-map by one huge page so the region can start on a 2 MiB boundary, then trim.
  void* raw = mmap(nullptr, want + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) return r;
  const auto start = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t aligned = (start + kHugePage - 1) & ~(kHugePage - 1);
  if (aligned > start) munmap(raw, aligned - start);
  const std::uintptr_t end = start + want + kHugePage;
  if (end > aligned + want) munmap(reinterpret_cast<void*>(aligned + want), end - (aligned + want));
  r.base = reinterpret_cast<void*>(aligned);
  r.bytes = want;
#ifdef MADV_HUGEPAGE
  r.huge_pages_advised = madvise(r.base, r.bytes, MADV_HUGEPAGE) == 0;
#endif
  return r;
}

void unmap_static_region(StaticRegion* r) {
  if (r->base != nullptr) munmap(r->base, r->bytes);
  r->base = nullptr;
  r->bytes = 0;
}

}  // namespace aware::hal
