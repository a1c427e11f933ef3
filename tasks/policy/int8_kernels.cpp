#include "tasks/policy/int8_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace aware::tasks::policy {
namespace {

void gemv_scalar(const std::int8_t* w, int rows, int cols, const std::int8_t* x, std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    std::int32_t s = 0;
    for (int c = 0; c < cols; ++c) s += static_cast<std::int32_t>(wr[c]) * static_cast<std::int32_t>(x[c]);
    acc[r] = s;
  }
}

#if defined(__x86_64__)
// AVX2: sign-extend 16 int8 to int16 and multiply-add pairs into int32 (exact: |w x| <= 2^14).
__attribute__((target("avx2"))) void gemv_avx2(const std::int8_t* w, int rows, int cols, const std::int8_t* x,
                                               std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 32) {
      const __m256i x0 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(x + c)));
      const __m256i x1 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(x + c + 16)));
      const __m256i w0 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c)));
      const __m256i w1 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c + 16)));
      s0 = _mm256_add_epi32(s0, _mm256_madd_epi16(x0, w0));
      s1 = _mm256_add_epi32(s1, _mm256_madd_epi16(x1, w1));
    }
    const __m256i s = _mm256_add_epi32(s0, s1);
    __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
    h = _mm_hadd_epi32(h, h);
    h = _mm_hadd_epi32(h, h);
    acc[r] = _mm_cvtsi128_si32(h);
  }
}

// AVX-VNNI: vpdpbusd multiplies unsigned by signed bytes, so the input is shifted to x + 128 and
// 128 * sum(w) taken off again (exact integer identity).
__attribute__((target("avx2,avxvnni"))) void gemv_vnni(const std::int8_t* w, const std::int32_t* row_sums, int rows,
                                                        int cols, const std::int8_t* x, std::int32_t* acc) {
  const __m256i bias = _mm256_set1_epi8(static_cast<char>(0x80));
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 32) {
      const __m256i xu = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c)), bias);
      const __m256i wv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(wr + c));
      s = _mm256_dpbusd_avx_epi32(s, xu, wv);
    }
    __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
    h = _mm_hadd_epi32(h, h);
    h = _mm_hadd_epi32(h, h);
    acc[r] = _mm_cvtsi128_si32(h) - 128 * row_sums[r];
  }
}

// 16x8: int16 activations times int8 weights (sign-extended to int16), pairs multiply-added into
// int32 by vpmaddwd (AVX2) or vpdpwssd (AVX-VNNI). Exact as long as the sum fits int32, which the
// layer sizes guarantee (see int8_kernels.hpp).
__attribute__((target("avx2"))) void gemv16_avx2(const std::int8_t* w, int rows, int cols, const std::int16_t* x,
                                                 std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 32) {
      const __m256i x0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      const __m256i x1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c + 16));
      const __m256i w0 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c)));
      const __m256i w1 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c + 16)));
      s0 = _mm256_add_epi32(s0, _mm256_madd_epi16(x0, w0));
      s1 = _mm256_add_epi32(s1, _mm256_madd_epi16(x1, w1));
    }
    const __m256i s = _mm256_add_epi32(s0, s1);
    __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
    h = _mm_hadd_epi32(h, h);
    h = _mm_hadd_epi32(h, h);
    acc[r] = _mm_cvtsi128_si32(h);
  }
}

__attribute__((target("avx2,avxvnni"))) void gemv16_vnni(const std::int8_t* w, int rows, int cols,
                                                          const std::int16_t* x, std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 32) {
      const __m256i x0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      const __m256i x1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c + 16));
      const __m256i w0 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c)));
      const __m256i w1 = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c + 16)));
      s0 = _mm256_dpwssd_avx_epi32(s0, x0, w0);
      s1 = _mm256_dpwssd_avx_epi32(s1, x1, w1);
    }
    const __m256i s = _mm256_add_epi32(s0, s1);
    __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
    h = _mm_hadd_epi32(h, h);
    h = _mm_hadd_epi32(h, h);
    acc[r] = _mm_cvtsi128_si32(h);
  }
}
#endif

void gemv16_scalar(const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc) {
  for (int r = 0; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    std::int32_t s = 0;
    for (int c = 0; c < cols; ++c) s += static_cast<std::int32_t>(wr[c]) * static_cast<std::int32_t>(x[c]);
    acc[r] = s;
  }
}

}  // namespace

bool kernel_available(Kernel k) {
  switch (k) {
    case Kernel::kScalar: return true;
#if defined(__x86_64__)
    case Kernel::kAvx2: return __builtin_cpu_supports("avx2");
    case Kernel::kAvxVnni: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avxvnni");
#else
    default: return false;
#endif
  }
  return false;
}

Kernel best_kernel() {
  if (kernel_available(Kernel::kAvxVnni)) return Kernel::kAvxVnni;
  if (kernel_available(Kernel::kAvx2)) return Kernel::kAvx2;
  return Kernel::kScalar;
}

void gemv_s8(Kernel k, const std::int8_t* w, const std::int32_t* w_row_sums, int rows, int cols,
             const std::int8_t* x, std::int32_t* acc) {
#if defined(__x86_64__)
  if (k == Kernel::kAvxVnni && kernel_available(k)) return gemv_vnni(w, w_row_sums, rows, cols, x, acc);
  if (k == Kernel::kAvx2 && kernel_available(k)) return gemv_avx2(w, rows, cols, x, acc);
#else
  (void)w_row_sums;
  (void)k;
#endif
  gemv_scalar(w, rows, cols, x, acc);
}

void gemv_s16s8(Kernel k, const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc) {
#if defined(__x86_64__)
  if (k == Kernel::kAvxVnni && kernel_available(k)) return gemv16_vnni(w, rows, cols, x, acc);
  if (k == Kernel::kAvx2 && kernel_available(k)) return gemv16_avx2(w, rows, cols, x, acc);
#else
  (void)k;
#endif
  gemv16_scalar(w, rows, cols, x, acc);
}

void quantize_multiplier(double m, std::int32_t* m0, int* shift) {
  if (!(m > 0.0) || !std::isfinite(m)) {
    *m0 = 0;
    *shift = 0;
    return;
  }
  int e = 0;
  const double q = std::frexp(m, &e);  // m = q * 2^e, q in [0.5, 1)
  auto q31 = static_cast<std::int64_t>(std::llround(q * (1ll << 31)));
  if (q31 == (1ll << 31)) {
    q31 /= 2;
    ++e;
  }
  *m0 = static_cast<std::int32_t>(q31);
  *shift = e;
}

std::int32_t multiply_by_quantized_multiplier(std::int32_t x, std::int32_t m0, int shift) {
  const int left = shift > 0 ? shift : 0;
  const int right = shift > 0 ? 0 : -shift;
  // Saturating left shift, then the saturating rounding doubling high multiply.
  const std::int64_t xl = static_cast<std::int64_t>(x) * (1ll << left);
  const std::int32_t a = static_cast<std::int32_t>(
      std::clamp<std::int64_t>(xl, std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()));
  std::int32_t hi;
  if (a == std::numeric_limits<std::int32_t>::min() && m0 == std::numeric_limits<std::int32_t>::min()) {
    hi = std::numeric_limits<std::int32_t>::max();
  } else {
    const std::int64_t ab = static_cast<std::int64_t>(a) * m0;
    const std::int64_t nudge = ab >= 0 ? (1ll << 30) : (1 - (1ll << 30));
    hi = static_cast<std::int32_t>((ab + nudge) / (1ll << 31));
  }
  if (right == 0) return hi;
  // Rounding divide by 2^right (round half away from zero).
  const std::int32_t mask = static_cast<std::int32_t>((1ll << right) - 1);
  const std::int32_t rem = hi & mask;
  const std::int32_t threshold = (mask >> 1) + ((hi < 0) ? 1 : 0);
  return (hi >> right) + ((rem > threshold) ? 1 : 0);
}

}  // namespace aware::tasks::policy
