#include <catch2/catch.hpp>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "core/ring_buffer.hpp"
#include "core/time.hpp"

using namespace aware;

TEST_CASE("FixedVector fills to capacity and reports overflow", "[unit]") {
  FixedVector<int, 4> v;
  CHECK(v.empty());
  for (int i = 0; i < 4; ++i) REQUIRE(v.push_back(i) == Status::kOk);
  CHECK(v.full());
  CHECK(v.push_back(99) == Status::kOverflow);
  CHECK(v.emplace_back() == nullptr);
  CHECK(v.overflows() == 2);
  CHECK(v.size() == 4);
  CHECK(v[3] == 3);  // the rejected element did not overwrite anything
  int sum = 0;
  for (int x : v) sum += x;
  CHECK(sum == 6);
}

TEST_CASE("FixedVector checked access, pop and shrink", "[unit]") {
  FixedVector<double, 3> v;
  CHECK(v.at(0) == nullptr);
  CHECK(v.pop_back() == Status::kEmpty);
  REQUIRE(v.push_back(1.5) == Status::kOk);
  REQUIRE(v.push_back(2.5) == Status::kOk);
  REQUIRE(v.at(1) != nullptr);
  CHECK(*v.at(1) == 2.5);
  CHECK(v.at(2) == nullptr);
  CHECK(v.resize_down(3) == Status::kInvalidArgument);
  CHECK(v.resize_down(1) == Status::kOk);
  CHECK(v.size() == 1);
  CHECK(v.pop_back() == Status::kOk);
  CHECK(v.empty());
  v.reset_overflows();
  CHECK(v.overflows() == 0);
}

TEST_CASE("FixedVector holds fixed-size Eigen types", "[unit]") {
  FixedVector<Vec3, 8> v;
  Vec3* p = v.emplace_back(Vec3::Zero());
  REQUIRE(p != nullptr);
  CHECK(p->isZero());
  *p = Vec3(1, 2, 3);
  CHECK(v[0].sum() == 6.0);
}

TEST_CASE("RingBuffer keeps FIFO order across wrap-around", "[unit]") {
  RingBuffer<int, 3> r;
  for (int i = 0; i < 3; ++i) REQUIRE(r.push(i) == Status::kOk);
  int out = -1;
  REQUIRE(r.pop_front(&out) == Status::kOk);
  CHECK(out == 0);
  REQUIRE(r.push(3) == Status::kOk);  // wraps
  CHECK(r[0] == 1);
  CHECK(r[1] == 2);
  CHECK(r[2] == 3);
  CHECK(r.front() == 1);
  CHECK(r.back() == 3);
  CHECK(r.at(3) == nullptr);
}

TEST_CASE("RingBuffer push rejects when full, push_overwrite drops the oldest", "[unit]") {
  RingBuffer<int, 3> r;
  for (int i = 0; i < 3; ++i) REQUIRE(r.push(i) == Status::kOk);
  CHECK(r.push(7) == Status::kOverflow);
  CHECK(r.rejected() == 1);
  CHECK(r.back() == 2);
  CHECK(r.push_overwrite(8) == Status::kOverflow);
  CHECK(r.push_overwrite(9) == Status::kOverflow);
  CHECK(r.dropped_oldest() == 2);
  CHECK(r.size() == 3);
  CHECK(r[0] == 2);
  CHECK(r[1] == 8);
  CHECK(r[2] == 9);
}

TEST_CASE("RingBuffer drop_front and empty pops", "[unit]") {
  RingBuffer<int, 4> r;
  CHECK(r.pop_front() == Status::kEmpty);
  for (int i = 0; i < 4; ++i) REQUIRE(r.push(i) == Status::kOk);
  r.drop_front(2);
  CHECK(r.size() == 2);
  CHECK(r.front() == 2);
  r.drop_front(10);
  CHECK(r.empty());
  REQUIRE(r.push(5) == Status::kOk);
  CHECK(r.front() == 5);
}

TEST_CASE("Time types keep instants and durations apart", "[unit]") {
  using namespace aware::literals;
  const TimeNs t0{1'000'000};
  const TimeNs t1 = t0 + 5_ms;
  CHECK((t1 - t0) == DurationNs::from_us(5000));
  CHECK((t1 - t0).to_ms() == Approx(5.0));
  CHECK(DurationNs::from_s(0.1) == 100_ms);
  CHECK((100_ms / 5_ms) == 20);
  CHECK(t1 > t0);
}

TEST_CASE("wrap_angle_rad maps to -pi inclusive to pi exclusive", "[unit]") {
  CHECK(wrap_angle_rad(0.0) == 0.0);
  CHECK(wrap_angle_rad(kPi) == Approx(-kPi));
  CHECK(wrap_angle_rad(3.0 * kPi + 0.25) == Approx(-kPi + 0.25));
  CHECK(wrap_angle_rad(-kPi - 0.25) == Approx(kPi - 0.25));
  CHECK(wrap_angle_rad(1e6) >= -kPi);
  CHECK(wrap_angle_rad(1e6) < kPi);
}
