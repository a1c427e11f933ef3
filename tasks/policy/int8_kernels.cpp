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
// Horizontal sum of eight int32 lanes.
__attribute__((target("avx2"))) inline std::int32_t hsum(__m256i s) {
  __m128i h = _mm_add_epi32(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
  h = _mm_hadd_epi32(h, h);
  h = _mm_hadd_epi32(h, h);
  return _mm_cvtsi128_si32(h);
}

// AVX2: sign-extend 16 int8 to int16 and multiply-add pairs into int32 (exact: |w x| <= 2^14).
// Four rows at a time, so each widened input vector serves four rows.
__attribute__((target("avx2"))) void gemv_avx2(const std::int8_t* w, int rows, int cols, const std::int8_t* x,
                                               std::int32_t* acc) {
  int r = 0;
  for (; r + 4 <= rows; r += 4) {
    const std::int8_t* w0 = w + static_cast<std::ptrdiff_t>(r) * cols;
    const std::int8_t* w1 = w0 + cols;
    const std::int8_t* w2 = w1 + cols;
    const std::int8_t* w3 = w2 + cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = s0, s2 = s0, s3 = s0;
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(x + c)));
      s0 = _mm256_add_epi32(s0, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w0 + c)))));
      s1 = _mm256_add_epi32(s1, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w1 + c)))));
      s2 = _mm256_add_epi32(s2, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w2 + c)))));
      s3 = _mm256_add_epi32(s3, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w3 + c)))));
    }
    acc[r] = hsum(s0);
    acc[r + 1] = hsum(s1);
    acc[r + 2] = hsum(s2);
    acc[r + 3] = hsum(s3);
  }
  for (; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(x + c)));
      s = _mm256_add_epi32(s, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c)))));
    }
    acc[r] = hsum(s);
  }
}

// AVX-VNNI: vpdpbusd multiplies unsigned by signed bytes, so the input is shifted to x + 128 and
// 128 * sum(w) taken off again (exact integer identity).
__attribute__((target("avx2,avxvnni"))) void gemv_vnni(const std::int8_t* w, const std::int32_t* row_sums, int rows,
                                                        int cols, const std::int8_t* x, std::int32_t* acc) {
  const __m256i bias = _mm256_set1_epi8(static_cast<char>(0x80));
  int r = 0;
  for (; r + 4 <= rows; r += 4) {
    const std::int8_t* w0 = w + static_cast<std::ptrdiff_t>(r) * cols;
    const std::int8_t* w1 = w0 + cols;
    const std::int8_t* w2 = w1 + cols;
    const std::int8_t* w3 = w2 + cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = s0, s2 = s0, s3 = s0;
    for (int c = 0; c < cols; c += 32) {
      const __m256i xu = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c)), bias);
      s0 = _mm256_dpbusd_avx_epi32(s0, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w0 + c)));
      s1 = _mm256_dpbusd_avx_epi32(s1, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w1 + c)));
      s2 = _mm256_dpbusd_avx_epi32(s2, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w2 + c)));
      s3 = _mm256_dpbusd_avx_epi32(s3, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(w3 + c)));
    }
    acc[r] = hsum(s0) - 128 * row_sums[r];
    acc[r + 1] = hsum(s1) - 128 * row_sums[r + 1];
    acc[r + 2] = hsum(s2) - 128 * row_sums[r + 2];
    acc[r + 3] = hsum(s3) - 128 * row_sums[r + 3];
  }
  for (; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 32) {
      const __m256i xu = _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c)), bias);
      s = _mm256_dpbusd_avx_epi32(s, xu, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(wr + c)));
    }
    acc[r] = hsum(s) - 128 * row_sums[r];
  }
}

// 16x8: int16 activations times int8 weights (sign-extended to int16), pairs multiply-added into
// int32 by vpmaddwd (AVX2) or vpdpwssd (AVX-VNNI). Exact as long as the sum fits int32, which the
// layer sizes guarantee (see int8_kernels.hpp).
__attribute__((target("avx2"))) void gemv16_avx2(const std::int8_t* w, int rows, int cols, const std::int16_t* x,
                                                 std::int32_t* acc) {
  int r = 0;
  for (; r + 4 <= rows; r += 4) {
    const std::int8_t* w0 = w + static_cast<std::ptrdiff_t>(r) * cols;
    const std::int8_t* w1 = w0 + cols;
    const std::int8_t* w2 = w1 + cols;
    const std::int8_t* w3 = w2 + cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = s0, s2 = s0, s3 = s0;
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      s0 = _mm256_add_epi32(s0, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w0 + c)))));
      s1 = _mm256_add_epi32(s1, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w1 + c)))));
      s2 = _mm256_add_epi32(s2, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w2 + c)))));
      s3 = _mm256_add_epi32(s3, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w3 + c)))));
    }
    acc[r] = hsum(s0);
    acc[r + 1] = hsum(s1);
    acc[r + 2] = hsum(s2);
    acc[r + 3] = hsum(s3);
  }
  for (; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      s = _mm256_add_epi32(s, _mm256_madd_epi16(xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c)))));
    }
    acc[r] = hsum(s);
  }
}

__attribute__((target("avx2,avxvnni"))) void gemv16_vnni(const std::int8_t* w, int rows, int cols,
                                                          const std::int16_t* x, std::int32_t* acc) {
  int r = 0;
  for (; r + 4 <= rows; r += 4) {
    const std::int8_t* w0 = w + static_cast<std::ptrdiff_t>(r) * cols;
    const std::int8_t* w1 = w0 + cols;
    const std::int8_t* w2 = w1 + cols;
    const std::int8_t* w3 = w2 + cols;
    __m256i s0 = _mm256_setzero_si256(), s1 = s0, s2 = s0, s3 = s0;
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      s0 = _mm256_dpwssd_avx_epi32(s0, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w0 + c))));
      s1 = _mm256_dpwssd_avx_epi32(s1, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w1 + c))));
      s2 = _mm256_dpwssd_avx_epi32(s2, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w2 + c))));
      s3 = _mm256_dpwssd_avx_epi32(s3, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(w3 + c))));
    }
    acc[r] = hsum(s0);
    acc[r + 1] = hsum(s1);
    acc[r + 2] = hsum(s2);
    acc[r + 3] = hsum(s3);
  }
  for (; r < rows; ++r) {
    const std::int8_t* wr = w + static_cast<std::ptrdiff_t>(r) * cols;
    __m256i s = _mm256_setzero_si256();
    for (int c = 0; c < cols; c += 16) {
      const __m256i xv = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + c));
      s = _mm256_dpwssd_avx_epi32(s, xv, _mm256_cvtepi8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(wr + c))));
    }
    acc[r] = hsum(s);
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

#if defined(__x86_64__)
namespace {
// The same float operations as pano_to_int8, eight lanes at a time.
__attribute__((target("avx2"))) void quantize_pano_avx2(const float* in, int n, std::int8_t* out,
                                                        std::uint32_t* nonfinite, std::uint32_t* clipped) {
  const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFFFFFF));
  const __m256 fmax = _mm256_set1_ps(3.4e38f), zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 k255 = _mm256_set1_ps(255.0f), half = _mm256_set1_ps(0.5f);
  const __m256i zp = _mm256_set1_epi32(kPanoZeroPointKernel);
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  std::uint32_t bad = 0, clip = 0;
  for (int i = 0; i < n; i += 32) {
    __m256i q[4];
    for (int k = 0; k < 4; ++k) {
      __m256 v = _mm256_loadu_ps(in + i + 8 * k);
      const __m256 good = _mm256_cmp_ps(_mm256_and_ps(v, abs_mask), fmax, _CMP_LE_OQ);
      bad += static_cast<std::uint32_t>(__builtin_popcount(~_mm256_movemask_ps(good) & 0xFF));
      v = _mm256_and_ps(v, good);
      const __m256 out_of = _mm256_or_ps(_mm256_cmp_ps(v, zero, _CMP_LT_OQ), _mm256_cmp_ps(v, one, _CMP_GT_OQ));
      clip += static_cast<std::uint32_t>(__builtin_popcount(_mm256_movemask_ps(out_of)));
      v = _mm256_min_ps(_mm256_max_ps(v, zero), one);
      q[k] = _mm256_add_epi32(_mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(v, k255), half)), zp);
    }
    // int32 -> int8 (values already in [-128, 127]); packs work per 128-bit lane, so restore order.
    const __m256i w01 = _mm256_packs_epi32(q[0], q[1]), w23 = _mm256_packs_epi32(q[2], q[3]);
    const __m256i b = _mm256_packs_epi16(w01, w23);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), _mm256_permutevar8x32_epi32(b, order));
  }
  *nonfinite = bad;
  *clipped = clip;
}
}  // namespace
#endif

void quantize_pano_s8(Kernel k, const float* in, int n, std::int8_t* out, std::uint32_t* nonfinite,
                      std::uint32_t* clipped) {
#if defined(__x86_64__)
  if (k != Kernel::kScalar && kernel_available(Kernel::kAvx2) && n % 32 == 0)
    return quantize_pano_avx2(in, n, out, nonfinite, clipped);
#else
  (void)k;
#endif
  std::uint32_t bad = 0, clip = 0;
  for (int i = 0; i < n; ++i) {
    float v = in[i];
    const bool nf = !(std::fabs(v) <= 3.4e38f);  // NaN or Inf
    bad += nf ? 1u : 0u;
    v = nf ? 0.0f : v;
    clip += (v < 0.0f || v > 1.0f) ? 1u : 0u;
    v = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
    out[i] = static_cast<std::int8_t>(static_cast<int>(v * 255.0f + 0.5f) + kPanoZeroPointKernel);
  }
  *nonfinite = bad;
  *clipped = clip;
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

}  // namespace aware::tasks::policy
