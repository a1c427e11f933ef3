// Fixed-size timing statistics for one task or frame, in the spirit of PX4's perf counters:
// count, min, max, mean, overruns, skips, errors and a log-linear histogram for p50/p99.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/time.hpp"

namespace aware {

// Histogram over whole microseconds: exact below 64 us, then 32 sub-buckets per power of two
// (relative resolution 1/32), saturating at 2^27 us (~134 s). Memory is fixed: kBuckets counters.
class LatencyHistogram {
 public:
  static constexpr int kSubBits = 5;                     // 32 sub-buckets per octave
  static constexpr std::uint64_t kSub = 1u << kSubBits;  // 32
  static constexpr int kMaxExponent = 26;                // last octave starts at 2^26 us
  static constexpr std::size_t kBuckets = 2 * kSub + (kMaxExponent - kSubBits) * kSub;

  static constexpr std::size_t bucket_of(std::uint64_t us) {
    if (us < 2 * kSub) return static_cast<std::size_t>(us);
    int e = 63 - __builtin_clzll(us);  // us >= 64, so e >= 6
    if (e > kMaxExponent) return kBuckets - 1;
    const int shift = e - kSubBits;
    const std::uint64_t mantissa = us >> shift;  // in [32, 63]
    return static_cast<std::size_t>(2 * kSub + static_cast<std::uint64_t>(e - kSubBits - 1) * kSub +
                                    (mantissa - kSub));
  }
  // Largest whole-microsecond value that falls into bucket b.
  static constexpr std::uint64_t upper_us(std::size_t b) {
    if (b < 2 * kSub) return b;
    const std::uint64_t octave = (b - 2 * kSub) / kSub;  // 0 for [64, 128)
    const std::uint64_t mantissa = kSub + (b - 2 * kSub) % kSub;
    const int shift = static_cast<int>(octave) + 1;
    return ((mantissa + 1) << shift) - 1;
  }

  void add(std::uint64_t us) { ++counts_[bucket_of(us)]; }
  void clear() { counts_.fill(0); }
  std::uint32_t count(std::size_t b) const { return counts_[b]; }

  // Nearest-rank quantile: the upper edge of the bucket that holds the ceil(q * total)-th sample.
  std::uint64_t quantile_upper_us(double q, std::uint64_t total) const;

 private:
  std::array<std::uint32_t, kBuckets> counts_{};
};

class PerfCounter {
 public:
  void record(DurationNs d);
  void count_overrun() { ++overruns_; }
  void count_skip() { ++skips_; }
  void count_error() { ++errors_; }
  void reset();

  std::uint64_t count() const { return count_; }
  std::uint64_t overruns() const { return overruns_; }
  std::uint64_t skips() const { return skips_; }
  std::uint64_t errors() const { return errors_; }
  DurationNs min() const { return DurationNs{count_ ? min_ns_ : 0}; }
  DurationNs max() const { return DurationNs{max_ns_}; }
  DurationNs last() const { return DurationNs{last_ns_}; }
  double mean_us() const { return count_ ? static_cast<double>(sum_ns_) / static_cast<double>(count_) * 1e-3 : 0.0; }
  // Quantile from the histogram (bucket upper edge, clamped to the observed min and max).
  DurationNs quantile(double q) const;
  DurationNs p50() const { return quantile(0.50); }
  DurationNs p99() const { return quantile(0.99); }
  const LatencyHistogram& histogram() const { return hist_; }

 private:
  std::uint64_t count_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t skips_ = 0;
  std::uint64_t errors_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  std::int64_t last_ns_ = 0;
  std::int64_t sum_ns_ = 0;
  LatencyHistogram hist_;
};

}  // namespace aware
