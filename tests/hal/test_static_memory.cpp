#include <catch2/catch.hpp>

#include <array>
#include <cstdint>

#include "hal/linux/static_memory.hpp"

using namespace aware;

namespace {
struct Big {
  std::array<std::uint64_t, (3u << 20) / 8> words{};  // 3 MiB: spans two huge pages
  int marker = 42;
};
}  // namespace

TEST_CASE("StaticBox maps its object on a 2 MiB boundary, constructed and writable", "[unit]") {
  hal::StaticBox<Big> box;
  REQUIRE(box);
  CHECK(reinterpret_cast<std::uintptr_t>(box.get()) % (std::uintptr_t{2} << 20) == 0);
  CHECK(box->marker == 42);
  CHECK(box->words.front() == 0);
  CHECK(box->words.back() == 0);
  box->words.back() = 7;
  CHECK(box->words.back() == 7);
}

TEST_CASE("map_static_region rounds up to whole huge pages and unmaps", "[unit]") {
  hal::StaticRegion r = hal::map_static_region(1);
  REQUIRE(r.base != nullptr);
  CHECK(r.bytes == (std::size_t{2} << 20));
  static_cast<char*>(r.base)[r.bytes - 1] = 1;  // the whole rounded size is usable
  hal::unmap_static_region(&r);
  CHECK(r.base == nullptr);
  CHECK(r.bytes == 0);
}
