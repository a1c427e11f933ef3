// int8 kernels: the AVX2 and AVX-VNNI kernels agree bit for bit with the scalar reference, and the
// requantisation follows TFLite's fixed-point arithmetic.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "tasks/policy/int8_kernels.hpp"

using namespace aware::tasks::policy;

TEST_CASE("the three kernels give identical int32 accumulators on random layers", "[policy]") {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> B(-128, 127);
  INFO("best kernel here: " << to_string(best_kernel()));
  REQUIRE(kernel_available(Kernel::kScalar));
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int rows = 1 + trial * 7 % 257;
    const int cols = padded(1 + (trial * 131) % 3300);
    std::vector<std::int8_t> w(static_cast<std::size_t>(rows) * cols), x(static_cast<std::size_t>(cols));
    for (auto& v : w) v = static_cast<std::int8_t>(trial % 3 == 0 ? (B(rng) < 0 ? -128 : 127) : B(rng));  // extremes too
    for (auto& v : x) v = static_cast<std::int8_t>(trial % 3 == 0 ? -128 : B(rng));
    std::vector<std::int32_t> sums(static_cast<std::size_t>(rows), 0);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) sums[static_cast<std::size_t>(r)] += w[static_cast<std::size_t>(r) * cols + c];
    std::vector<std::int32_t> ref(static_cast<std::size_t>(rows)), got(static_cast<std::size_t>(rows));
    gemv_s8(Kernel::kScalar, w.data(), sums.data(), rows, cols, x.data(), ref.data());
    for (Kernel k : {Kernel::kAvx2, Kernel::kAvxVnni}) {
      if (!kernel_available(k)) continue;
      gemv_s8(k, w.data(), sums.data(), rows, cols, x.data(), got.data());
      REQUIRE(got == ref);
      ++compared;
    }
  }
  CHECK(compared > 0);  // this machine has at least AVX2
}

TEST_CASE("the 16x8 kernels give identical int32 accumulators and the exact sum", "[policy]") {
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> B(-128, 127), S(-32768, 32767);
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int rows = 1 + trial * 11 % 257;
    const int cols = padded(1 + (trial * 37) % kMaxCols16);
    if (cols > kMaxCols16) continue;
    std::vector<std::int8_t> w(static_cast<std::size_t>(rows) * cols);
    std::vector<std::int16_t> x(static_cast<std::size_t>(cols));
    const bool extreme = trial % 3 == 0;  // the largest sums the layer sizes allow
    for (auto& v : w) v = static_cast<std::int8_t>(extreme ? 127 : B(rng));
    for (auto& v : x) v = static_cast<std::int16_t>(extreme ? 32767 : S(rng));
    std::vector<std::int32_t> ref(static_cast<std::size_t>(rows)), got(static_cast<std::size_t>(rows));
    gemv_s16s8(Kernel::kScalar, w.data(), rows, cols, x.data(), ref.data());
    for (int r = 0; r < rows; ++r) {
      std::int64_t exact = 0;
      for (int c = 0; c < cols; ++c) exact += std::int64_t{w[static_cast<std::size_t>(r) * cols + c]} * x[static_cast<std::size_t>(c)];
      REQUIRE(exact == ref[static_cast<std::size_t>(r)]);  // no int32 overflow within kMaxCols16
    }
    for (Kernel k : {Kernel::kAvx2, Kernel::kAvxVnni}) {
      if (!kernel_available(k)) continue;
      gemv_s16s8(k, w.data(), rows, cols, x.data(), got.data());
      REQUIRE(got == ref);
      ++compared;
    }
  }
  CHECK(compared > 0);
}

TEST_CASE("quantized multipliers reproduce the real multiplier", "[policy]") {
  for (double m : {1e-6, 3.7e-4, 0.0125, 0.5, 0.75, 0.99999, 1.0, 3.25}) {
    std::int32_t m0 = 0;
    int shift = 0;
    quantize_multiplier(m, &m0, &shift);
    CHECK(m0 >= (1 << 30));
    CHECK(std::ldexp(static_cast<double>(m0) / (1ll << 31), shift) == Approx(m).epsilon(1e-9));
    for (std::int32_t x : {0, 1, -1, 1000, -1000, 123456, -654321, 50000000}) {
      const double exact = x * m;
      const std::int32_t q = multiply_by_quantized_multiplier(x, m0, shift);
      CHECK(std::abs(q - exact) <= 1.0);  // rounding, as TFLite
    }
  }
  // Half-way cases as gemmlowp's SaturatingRoundingDoublingHighMul rounds them: +1.5 -> 2, and
  // -1.5 -> -1 (its nudge for negative products is 1 - 2^30, then the division truncates).
  std::int32_t m0 = 0;
  int shift = 0;
  quantize_multiplier(0.5, &m0, &shift);
  CHECK(multiply_by_quantized_multiplier(3, m0, shift) == 2);
  CHECK(multiply_by_quantized_multiplier(-3, m0, shift) == -1);
  // With a right shift the rounding divide (RoundingDivideByPOT) rounds half away from zero.
  quantize_multiplier(0.25, &m0, &shift);  // M0 = 2^30, shift = -1
  CHECK(multiply_by_quantized_multiplier(6, m0, shift) == 2);    // 1.5 -> 2
  CHECK(multiply_by_quantized_multiplier(-6, m0, shift) == -2);  // -1.5 -> -2
  quantize_multiplier(std::nan(""), &m0, &shift);
  CHECK(m0 == 0);
}
