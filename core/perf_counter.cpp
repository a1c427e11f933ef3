#include "core/perf_counter.hpp"

#include <algorithm>
#include <cmath>

namespace aware {

std::uint64_t LatencyHistogram::quantile_upper_us(double q, std::uint64_t total) const {
  if (total == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  rank = std::max<std::uint64_t>(rank, 1);
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < kBuckets; ++b) {
    seen += counts_[b];
    if (seen >= rank) return upper_us(b);
  }
  return upper_us(kBuckets - 1);
}

void PerfCounter::record(DurationNs d) {
  const std::int64_t ns = std::max<std::int64_t>(d.ns, 0);  // a clock that went backwards is not negative work
  if (count_ == 0 || ns < min_ns_) min_ns_ = ns;
  if (ns > max_ns_) max_ns_ = ns;
  last_ns_ = ns;
  sum_ns_ += ns;
  ++count_;
  hist_.add(static_cast<std::uint64_t>(ns / 1000));
}

void PerfCounter::reset() { *this = PerfCounter{}; }

DurationNs PerfCounter::quantile(double q) const {
  if (count_ == 0) return DurationNs{0};
  const auto upper_ns = static_cast<std::int64_t>(hist_.quantile_upper_us(q, count_) * 1000);
  return DurationNs{std::clamp(upper_ns, min_ns_, max_ns_)};
}

}  // namespace aware
