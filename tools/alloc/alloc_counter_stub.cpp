// Sanitizer builds keep the sanitizer's own allocator: no counting, counts stay zero.
#include "tools/alloc/alloc_counter.hpp"

namespace aware::test {
AllocCounts alloc_counts() { return {}; }
void reset_alloc_counts() {}
}  // namespace aware::test
