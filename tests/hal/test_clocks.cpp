#include <catch2/catch.hpp>

#include "hal/linux/monotonic_clock.hpp"
#include "hal/sim/sim_clock.hpp"

using namespace aware;

TEST_CASE("SimClock moves only when told, sleep_until jumps forward only", "[unit]") {
  hal::SimClock c{TimeNs{100}};
  CHECK(c.now() == TimeNs{100});
  c.advance(DurationNs{50});
  CHECK(c.now() == TimeNs{150});
  c.advance(DurationNs{-10});  // ignored: advance never goes back
  CHECK(c.now() == TimeNs{150});
  CHECK(c.sleep_until(TimeNs{1000}) == Status::kOk);
  CHECK(c.now() == TimeNs{1000});
  CHECK(c.sleep_until(TimeNs{10}) == Status::kOk);
  CHECK(c.now() == TimeNs{1000});
  c.set(TimeNs{5});  // explicit jump backwards, for fault injection
  CHECK(c.now() == TimeNs{5});
}

TEST_CASE("MonotonicClock is monotonic and sleeps to an absolute time", "[unit]") {
  hal::MonotonicClock c;
  const TimeNs a = c.now();
  const TimeNs target = a + DurationNs::from_ms(2);
  REQUIRE(c.sleep_until(target) == Status::kOk);
  const TimeNs b = c.now();
  CHECK(b >= target);           // never wakes early
  CHECK(c.sleep_until(a) == Status::kOk);  // a past time returns at once
  CHECK(c.now() >= b);
}
