// Counting replacements of malloc and the global operator new, linked into the nomalloc tests and
// the `aware` tool (benchmarks report allocations per call). Not linked in sanitizer builds.
#pragma once

#include <cstdint>

namespace aware::test {

struct AllocCounts {
  std::uint64_t total = 0;     // every allocation since reset
  std::uint64_t in_cycle = 0;  // those made while a CycleGuard was active
};

AllocCounts alloc_counts();
void reset_alloc_counts();
bool alloc_counting();  // false where the counting allocator is not linked (sanitizer builds)

}  // namespace aware::test
