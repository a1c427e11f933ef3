// int8 inference kernels in TFLite-Micro / CMSIS-NN conventions: int8 weights (symmetric, one
// scale per output channel), int8 activations with a zero point (8x8) or symmetric int16
// activations (16x8), int32 accumulation and fixed-point requantisation. Three kernels compute the same int32 accumulators (exact integer
// arithmetic, so they agree bit for bit): a scalar reference, AVX2 and AVX-VNNI; the fastest
// one the CPU has is chosen at run time.
#pragma once

#include <cstddef>
#include <algorithm>
#include <cstdint>
#include <limits>

namespace aware::tasks::policy {

enum class Kernel : std::uint8_t { kScalar, kAvx2, kAvxVnni };

constexpr const char* to_string(Kernel k) {
  switch (k) {
    case Kernel::kScalar: return "scalar";
    case Kernel::kAvx2: return "avx2";
    case Kernel::kAvxVnni: return "avxvnni";
  }
  return "unknown";
}

// Rows of weights and the input are padded with zeros to a multiple of this.
inline constexpr int kColumnPad = 32;
constexpr int padded(int n) { return (n + kColumnPad - 1) / kColumnPad * kColumnPad; }

bool kernel_available(Kernel k);
Kernel best_kernel();

// acc[r] = sum_c w[r * cols + c] * x[c] for r < rows; cols is a multiple of kColumnPad.
// `w_row_sums` (sum_c w[r][c]) is needed by the VNNI kernel, which works on x + 128.
void gemv_s8(Kernel k, const std::int8_t* w, const std::int32_t* w_row_sums, int rows, int cols,
             const std::int8_t* x, std::int32_t* acc);

// 16x8 (TFLite's int16-activation mode): acc[r] = sum_c w[r * cols + c] * x[c] with int16 x.
// Exact while cols * 127 * 32767 < 2^31, i.e. cols <= 516: the hidden layers (<= 288 padded).
inline constexpr int kMaxCols16 = 516;
void gemv_s16s8(Kernel k, const std::int8_t* w, int rows, int cols, const std::int16_t* x, std::int32_t* acc);

// Real multiplier M = s_in * s_w / s_out as M0 * 2^shift, M0 in [2^30, 2^31) (Q31), as TFLite does.
void quantize_multiplier(double m, std::int32_t* m0, int* shift);

// Panorama inputs in [0, 1] to int8 at 1/255 with zero point -128, round half up; NaN/Inf become 0
// and are counted, out-of-range values are clipped and counted. n a multiple of 32 for the
// vector path. All kernels give the same bytes.
inline constexpr int kPanoZeroPointKernel = -128;
void quantize_pano_s8(Kernel k, const float* in, int n, std::int8_t* out, std::uint32_t* nonfinite,
                      std::uint32_t* clipped);

// TFLite's MultiplyByQuantizedMultiplier: round(x * M0 * 2^shift / 2^31) with its exact rounding
// (saturating rounding doubling high multiply, then rounding right shift).
inline std::int32_t multiply_by_quantized_multiplier(std::int32_t x, std::int32_t m0, int shift) {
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
