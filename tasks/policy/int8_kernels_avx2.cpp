// AVX2 kernels (this file is compiled with -mavx2): int8 weights sign-extended to int16 and
// multiplied pairwise into int32 by vpmaddwd (exact: |w x| <= 2^14 for 8x8, and the 16x8 sums fit
// int32 for the layer sizes in int8_kernels.hpp).
#include <immintrin.h>

#include "tasks/policy/int8_gemv_rows.hpp"
#include "tasks/policy/int8_hsum.hpp"

namespace aware::tasks::policy::detail {
namespace {

inline __m256i widen(const std::int8_t* p) {
  return _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
}

struct Avx2S8 {  // int8 input, widened like the weights
  using Acc = __m256i;
  static constexpr int kStep = 16;
  static Acc zero() { return _mm256_setzero_si256(); }
  static __m256i load_x(const std::int8_t* x) { return widen(x); }
  static Acc mac(Acc s, __m256i xv, const std::int8_t* w) { return _mm256_add_epi32(s, _mm256_madd_epi16(xv, widen(w))); }
  static std::int32_t finish(Acc s, const std::int32_t*, int) { return hsum_epi32(s); }
};

struct Avx2S16 : Avx2S8 {  // int16 input, loaded as it is
  static __m256i load_x(const std::int16_t* x) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x)); }
};

}  // namespace

void gemv_s8_avx2(const std::int8_t* w, int rows, int cols, const std::int8_t* x, std::int32_t* acc) {
  gemv_rows<Avx2S8>(w, rows, cols, x, nullptr, acc);
}

void gemv_s16s8_avx2(const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc) {
  gemv_rows<Avx2S16>(w, rows, cols, x, nullptr, acc);
}

}  // namespace aware::tasks::policy::detail
