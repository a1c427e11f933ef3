// AVX-VNNI kernels (this file is compiled with -mavx2 -mavxvnni). vpdpbusd multiplies unsigned by
// signed bytes, so the 8x8 input is shifted to x + 128 and 128 * sum(w) taken off again (an exact
// integer identity); the 16x8 kernel multiplies int16 pairs with vpdpwssd.
#include <immintrin.h>

#include "tasks/policy/int8_gemv_rows.hpp"
#include "tasks/policy/int8_hsum.hpp"

namespace aware::tasks::policy::detail {
namespace {

struct VnniS8 {
  using Acc = __m256i;
  static constexpr int kStep = 32;
  static Acc zero() { return _mm256_setzero_si256(); }
  static __m256i load_x(const std::int8_t* x) {
    return _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x)),
                            _mm256_set1_epi8(static_cast<char>(0x80)));
  }
  static Acc mac(Acc s, __m256i xu, const std::int8_t* w) {
    return _mm256_dpbusd_avx_epi32(s, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w)));
  }
  static std::int32_t finish(Acc s, const std::int32_t* row_sums, int r) { return hsum_epi32(s) - 128 * row_sums[r]; }
};

struct VnniS16 {
  using Acc = __m256i;
  static constexpr int kStep = 16;
  static Acc zero() { return _mm256_setzero_si256(); }
  static __m256i load_x(const std::int16_t* x) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x)); }
  static Acc mac(Acc s, __m256i xv, const std::int8_t* w) {
    return _mm256_dpwssd_avx_epi32(s, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w))));
  }
  static std::int32_t finish(Acc s, const std::int32_t*, int) { return hsum_epi32(s); }
};

}  // namespace

void gemv_s8_vnni(const std::int8_t* w, const std::int32_t* row_sums, int rows, int cols, const std::int8_t* x,
                  std::int32_t* acc) {
  gemv_rows<VnniS8>(w, rows, cols, x, row_sums, acc);
}

void gemv_s16s8_vnni(const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc) {
  gemv_rows<VnniS16>(w, rows, cols, x, nullptr, acc);
}

}  // namespace aware::tasks::policy::detail
