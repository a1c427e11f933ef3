// Strict numbers: what strtol/strtod/atoi quietly accept is refused, with the flag and the value.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

#include "core/parse.hpp"

using namespace aware;

TEST_CASE("integers: the whole text, decimal, in range", "[unit]") {
  char why[256];
  std::int64_t v = 0;
  CHECK(parse_int("--seed", "42", 0, 100, &v, why, sizeof why));
  CHECK(v == 42);
  CHECK(parse_int("--n", "-7", -10, 10, &v, why, sizeof why));
  CHECK(v == -7);
  CHECK(parse_int("--n", "9223372036854775807", 0, INT64_MAX, &v, why, sizeof why));
  for (const char* bad : {"", " 7", "7 ", "3abc", "1e9", "1.5", "0x10", "-1", "+", "99999999999999999999", "101", "--3"}) {
    INFO(bad);
    CHECK_FALSE(parse_int("--seed", bad, 0, 100, &v, why, sizeof why));
    CHECK(std::string(why) == std::string("--seed must be an integer in [0, 100], got '") + bad + "'");
  }
  CHECK_FALSE(parse_int("--seed", nullptr, 0, 100, &v, why, sizeof why));
}

TEST_CASE("reals: finite, the whole text, in range", "[unit]") {
  char why[256];
  double v = 0;
  CHECK(parse_real("--duration", "2.5", 1, 10, &v, why, sizeof why));
  CHECK(v == 2.5);
  CHECK(parse_real("--tol", "1e-6", 0, 1, &v, why, sizeof why));
  CHECK(v == 1e-6);
  for (const char* bad : {"", "nan", "inf", "-inf", "1e999", "2.5s", " 2", "0x1p3", "11", "1,5", "e"}) {
    INFO(bad);
    CHECK_FALSE(parse_real("--duration", bad, 1, 10, &v, why, sizeof why));
    CHECK(std::string(why).find(std::string("got '") + bad + "'") != std::string::npos);
  }
}
