// Horizontal sum of eight int32 lanes (for the files compiled with AVX2 or more).
#pragma once

#include <immintrin.h>

#include <cstdint>

namespace aware::tasks::policy::detail {

inline std::int32_t hsum_epi32(__m256i s) {
  __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
  h = _mm_hadd_epi32(h, h);
  h = _mm_hadd_epi32(h, h);
  return _mm_cvtsi128_si32(h);
}

}  // namespace aware::tasks::policy::detail
