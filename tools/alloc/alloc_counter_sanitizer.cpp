// Sanitizer builds keep the sanitizer's own allocator, so nothing is counted; the benchmarks ask
// alloc_counting() and report allocations as not measured instead of zero.
#include "tools/alloc/alloc_counter.hpp"

namespace aware::test {
AllocCounts alloc_counts() { return {}; }
void reset_alloc_counts() {}
bool alloc_counting() { return false; }
}  // namespace aware::test
