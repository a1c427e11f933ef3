// Time as integer nanoseconds. Two strong types keep instants and durations apart, so a
// timestamp can never be added to another timestamp by mistake.
#pragma once

#include <compare>
#include <cstdint>

namespace aware {

struct DurationNs {
  std::int64_t ns = 0;

  constexpr DurationNs() = default;
  constexpr explicit DurationNs(std::int64_t v) : ns(v) {}

  static constexpr DurationNs from_us(std::int64_t us) { return DurationNs{us * 1000}; }
  static constexpr DurationNs from_ms(std::int64_t ms) { return DurationNs{ms * 1000000}; }
  static constexpr DurationNs from_s(double s) { return DurationNs{static_cast<std::int64_t>(s * 1e9)}; }

  constexpr double to_s() const { return static_cast<double>(ns) * 1e-9; }
  constexpr double to_ms() const { return static_cast<double>(ns) * 1e-6; }
  constexpr double to_us() const { return static_cast<double>(ns) * 1e-3; }

  friend constexpr DurationNs operator+(DurationNs a, DurationNs b) { return DurationNs{a.ns + b.ns}; }
  friend constexpr DurationNs operator-(DurationNs a, DurationNs b) { return DurationNs{a.ns - b.ns}; }
  friend constexpr DurationNs operator*(DurationNs a, std::int64_t k) { return DurationNs{a.ns * k}; }
  friend constexpr std::int64_t operator/(DurationNs a, DurationNs b) { return a.ns / b.ns; }
  friend constexpr bool operator==(DurationNs, DurationNs) = default;
  friend constexpr auto operator<=>(DurationNs, DurationNs) = default;
};

// An instant on one clock's time line (monotonic on boards, simulated in SIL and tests).
struct TimeNs {
  std::int64_t ns = 0;

  constexpr TimeNs() = default;
  constexpr explicit TimeNs(std::int64_t v) : ns(v) {}

  constexpr double to_s() const { return static_cast<double>(ns) * 1e-9; }

  friend constexpr TimeNs operator+(TimeNs t, DurationNs d) { return TimeNs{t.ns + d.ns}; }
  friend constexpr TimeNs operator-(TimeNs t, DurationNs d) { return TimeNs{t.ns - d.ns}; }
  friend constexpr DurationNs operator-(TimeNs a, TimeNs b) { return DurationNs{a.ns - b.ns}; }
  friend constexpr bool operator==(TimeNs, TimeNs) = default;
  friend constexpr auto operator<=>(TimeNs, TimeNs) = default;
};

namespace literals {
constexpr DurationNs operator""_ns(unsigned long long v) { return DurationNs{static_cast<std::int64_t>(v)}; }
constexpr DurationNs operator""_us(unsigned long long v) { return DurationNs::from_us(static_cast<std::int64_t>(v)); }
constexpr DurationNs operator""_ms(unsigned long long v) { return DurationNs::from_ms(static_cast<std::int64_t>(v)); }
}  // namespace literals

}  // namespace aware
