#include <catch2/catch.hpp>

#include <algorithm>
#include <random>
#include <vector>

#include "core/perf_counter.hpp"

using namespace aware;

namespace {
// Nearest-rank quantile of a sample, the definition the histogram approximates.
std::int64_t exact_quantile_ns(std::vector<std::int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  rank = std::max<std::size_t>(rank, 1);
  return v[rank - 1];
}
}  // namespace

TEST_CASE("histogram buckets tile the axis without gaps", "[unit][timing]") {
  for (std::size_t b = 0; b + 1 < LatencyHistogram::kBuckets; ++b) {
    const auto hi = LatencyHistogram::upper_us(b);
    REQUIRE(LatencyHistogram::bucket_of(hi) == b);
    REQUIRE(LatencyHistogram::bucket_of(hi + 1) == b + 1);
  }
  CHECK(LatencyHistogram::bucket_of(~0ull >> 1) == LatencyHistogram::kBuckets - 1);  // saturates
}

TEST_CASE("p50 and p99 are exact below 64 us", "[unit][timing]") {
  PerfCounter pc;
  for (int us = 1; us <= 60; ++us) pc.record(DurationNs::from_us(us));
  CHECK(pc.p50() == DurationNs::from_us(30));
  CHECK(pc.p99() == DurationNs::from_us(60));
  CHECK(pc.min() == DurationNs::from_us(1));
  CHECK(pc.max() == DurationNs::from_us(60));
  CHECK(pc.mean_us() == Approx(30.5));
  CHECK(pc.count() == 60);
}

TEST_CASE("a constant distribution gives its value exactly", "[unit][timing]") {
  PerfCounter pc;
  for (int i = 0; i < 1000; ++i) pc.record(DurationNs::from_us(2500));
  CHECK(pc.p50() == DurationNs::from_us(2500));
  CHECK(pc.p99() == DurationNs::from_us(2500));
}

TEST_CASE("uniform distribution: quantiles within one bucket above the exact value", "[unit][timing]") {
  std::vector<std::int64_t> v;
  PerfCounter pc;
  for (int us = 1; us <= 1000; ++us) {
    v.push_back(us * 1000);
    pc.record(DurationNs::from_us(us));
  }
  CHECK(exact_quantile_ns(v, 0.5) == 500'000);
  CHECK(exact_quantile_ns(v, 0.99) == 990'000);
  // Bucket upper edges: 500 us lies in [496, 503], 990 us in [976, 991].
  CHECK(pc.p50() == DurationNs::from_us(503));
  CHECK(pc.p99() == DurationNs::from_us(991));
}

TEST_CASE("random log-normal latencies: relative error at most 1/32, never below exact", "[unit][timing]") {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> dist(7.0, 1.0);  // median ~1.1 ms
  std::vector<std::int64_t> v;
  PerfCounter pc;
  for (int i = 0; i < 20000; ++i) {
    const auto ns = static_cast<std::int64_t>(dist(rng) * 1000.0);
    v.push_back(ns);
    pc.record(DurationNs{ns});
  }
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = static_cast<double>(exact_quantile_ns(v, q));
    const double got = static_cast<double>(pc.quantile(q).ns);
    INFO("q = " << q << " exact " << exact << " got " << got);
    CHECK(got >= exact - 1000.0);  // whole-microsecond buckets floor sub-microsecond parts
    CHECK(got <= exact * (1.0 + 1.0 / 32.0) + 1000.0);
  }
}

TEST_CASE("nearest-rank semantics on a bimodal distribution", "[unit][timing]") {
  PerfCounter pc;
  for (int i = 0; i < 990; ++i) pc.record(DurationNs::from_us(10));
  for (int i = 0; i < 10; ++i) pc.record(DurationNs::from_us(5000));
  CHECK(pc.p99() == DurationNs::from_us(10));          // the 990th sample
  CHECK(pc.quantile(0.995) == DurationNs::from_us(5000));  // the 995th
  CHECK(pc.max() == DurationNs::from_us(5000));
}

TEST_CASE("counters: overruns, skips, errors, reset, negative durations", "[unit][timing]") {
  PerfCounter pc;
  CHECK(pc.p99() == DurationNs{0});
  pc.count_overrun();
  pc.count_skip();
  pc.count_skip();
  pc.count_error();
  pc.record(DurationNs{-5});  // a clock stepping backwards is recorded as zero work
  CHECK(pc.min() == DurationNs{0});
  CHECK(pc.overruns() == 1);
  CHECK(pc.skips() == 2);
  CHECK(pc.errors() == 1);
  pc.reset();
  CHECK(pc.count() == 0);
  CHECK(pc.skips() == 0);
}
