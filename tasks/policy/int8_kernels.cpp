#include "tasks/policy/int8_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tasks/policy/int8_gemv_rows.hpp"

#if defined(__x86_64__)
#include <cpuid.h>
#include <immintrin.h>
#endif

namespace aware::tasks::policy {

#if defined(__x86_64__)
namespace {
// CPUID leaf 7, sub-leaf 1, EAX bit 4 (Intel SDM): clang 14's __builtin_cpu_supports has no name for it.
bool cpu_has_avx_vnni() {
  unsigned a = 0, b = 0, c = 0, d = 0;
  return __get_cpuid_count(7, 1, &a, &b, &c, &d) != 0 && ((a >> 4) & 1u) != 0;
}
}  // namespace
#endif

bool kernel_available(Kernel k) {
  switch (k) {
    case Kernel::kScalar: return true;
#if defined(__x86_64__)
    case Kernel::kAvx2: return __builtin_cpu_supports("avx2");
    case Kernel::kAvxVnni: return __builtin_cpu_supports("avx2") && cpu_has_avx_vnni();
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
  if (k == Kernel::kAvxVnni && kernel_available(k)) return detail::gemv_s8_vnni(w, w_row_sums, rows, cols, x, acc);
  if (k == Kernel::kAvx2 && kernel_available(k)) return detail::gemv_s8_avx2(w, rows, cols, x, acc);
#else
  (void)w_row_sums;
  (void)k;
#endif
  detail::gemv_scalar(w, rows, cols, x, acc);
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
  if (k == Kernel::kAvxVnni && kernel_available(k)) return detail::gemv_s16s8_vnni(w, rows, cols, x, acc);
  if (k == Kernel::kAvx2 && kernel_available(k)) return detail::gemv_s16s8_avx2(w, rows, cols, x, acc);
#else
  (void)k;
#endif
  detail::gemv_scalar(w, rows, cols, x, acc);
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
