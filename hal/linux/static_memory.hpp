// Memory for the onboard state, taken once at start-up: anonymous pages on 2 MiB boundaries,
// advised as transparent huge pages. The stack's large tables (the LIO map
// is 22 MiB and is read at random) then cost one TLB entry per 2 MiB instead of per 4 KiB, and
// the start-up takes a few hundred page faults instead of thousands. Where the kernel gives no
// huge pages the memory is still valid, in small pages.
#pragma once

#include <cstddef>
#include <new>
#include <utility>

namespace aware::hal {

struct StaticRegion {
  void* base = nullptr;
  std::size_t bytes = 0;
  bool huge_pages_advised = false;  // madvise(MADV_HUGEPAGE) accepted
};

// Maps at least `bytes` (rounded up to 2 MiB), zeroed. base is null when the mapping failed.
StaticRegion map_static_region(std::size_t bytes);
void unmap_static_region(StaticRegion* r);

// One object of T in its own region (for the boards' stack; the cycle never allocates).
template <class T>
class StaticBox {
 public:
  StaticBox() : region_(map_static_region(sizeof(T))) {
    if (region_.base != nullptr) obj_ = ::new (region_.base) T();
  }
  ~StaticBox() {
    if (obj_ != nullptr) obj_->~T();
    unmap_static_region(&region_);
  }
  StaticBox(const StaticBox&) = delete;
  StaticBox& operator=(const StaticBox&) = delete;
  explicit operator bool() const { return obj_ != nullptr; }
  T* get() const { return obj_; }
  T* operator->() const { return obj_; }
  T& operator*() const { return *obj_; }
  bool huge_pages() const { return region_.huge_pages_advised; }

 private:
  StaticRegion region_;
  T* obj_ = nullptr;
};

}  // namespace aware::hal
