// Quantized MLP of the policy (paper, "Network Architecture"): an encoder 3200 -> 128 on the
// low-resolution panorama, concatenated with the internal state, then the actor 256-256-128 -> 5
// with tanh outputs. Int8 weights (symmetric, per output channel), int32 accumulators, fixed-point
// requantisation between layers; the last layer is dequantised and passed through tanh.
//
// Activations: the panorama enters as int8 (8x8 encoder); everything after it is symmetric int16
// (TFLite's 16x8 mode). Measured with 8-bit activations on three random networks: max action
// error 0.025 to 0.047 even with GPTQ and bias correction, the ReLU rounding of every layer adding
// up (tools/quantize); the requirement is 0.02. 16-bit activations cost nothing on AVX2, whose
// int8 path widens to int16 anyway.
//
// Design choice (the paper names no activation for the encoder): the encoder output is clipped to
// [-1, 1], the range of the normalised internal state, so the concatenation shares one scale
// (1/32767, zero point 0) and needs no requantisation.
#pragma once

#include <array>
#include <climits>
#include <cstdint>
#include <type_traits>

#include "core/status.hpp"
#include "tasks/policy/int8_kernels.hpp"

namespace aware::tasks::policy {

enum class Activation : std::uint8_t { kClipUnit, kRelu, kTanhOut };

// One quantized fully connected layer with compile-time sizes.
template <int In, int Out>
struct QLayer {
  static constexpr int kIn = In;
  static constexpr int kInPad = padded(In);
  static constexpr int kOut = Out;
  std::array<std::int8_t, static_cast<std::size_t>(Out) * kInPad> w{};  // row-major, zero padded
  std::array<std::int32_t, Out> bias{};      // bias / (s_in s_w) - zp_in * sum(w): the whole constant term
  std::array<std::int32_t, Out> row_sum{};   // sum(w) per row, for the VNNI kernel
  std::array<std::int32_t, Out> m0{};        // requantisation multiplier per output channel
  std::array<std::int8_t, Out> shift{};
  std::array<float, Out> w_scale{};
  float in_scale = 1.0f;
  std::int32_t in_zp = 0;
  float out_scale = 1.0f;
  std::int32_t out_zp = 0;
  Activation act = Activation::kRelu;
};

// Float weights of one layer (training side, calibration and the accuracy check).
template <int In, int Out>
struct FLayer {
  std::array<float, static_cast<std::size_t>(In) * Out> w{};  // row-major
  std::array<float, Out> b{};
};

inline constexpr int kPanoInputs = 40 * 80;
// dp(3) v(3) a(3) sin/cos yaw(2) yaw rate(1) c_obs(8) coverage(8) LIO information(2) best heading(3)
inline constexpr int kStateInputs = 33;
inline constexpr int kEncoderOut = 128;
inline constexpr int kActions = 5;

struct FloatPolicy {
  FLayer<kPanoInputs, kEncoderOut> enc;
  FLayer<kEncoderOut + kStateInputs, 256> l1;
  FLayer<256, 256> l2;
  FLayer<256, 128> l3;
  FLayer<128, kActions> out;
};

struct QuantPolicy {
  QLayer<kPanoInputs, kEncoderOut> enc;
  QLayer<kEncoderOut + kStateInputs, 256> l1;
  QLayer<256, 256> l2;
  QLayer<256, 128> l3;
  QLayer<128, kActions> out;
};

// Normalised inputs: panorama in [0, 1] (range / max range), state in [-1, 1].
struct PolicyInput {
  std::array<float, kPanoInputs> pano{};
  std::array<float, kStateInputs> state{};
};

struct InferenceStats {
  std::uint64_t inferences = 0;
  std::uint64_t clipped_inputs = 0;  // out of range, clipped
  std::uint64_t nan_inputs = 0;      // NaN or Inf, replaced by 0
};

// Input normalisation shared by the float and int8 paths: NaN/Inf to 0 (counted), clip to
// [lo, hi] (counted). `st` may be null.
double clean_input(float v, double lo, double hi, InferenceStats* st);

// Recomputes what follows from the weights and scales: row sums, the requantisation multipliers.
// The file stores only weights, biases and scales; the loader and the quantizer call this.
template <int In, int Out>
void finalize_layer(QLayer<In, Out>* q) {
  for (int o = 0; o < Out; ++o) {
    std::int32_t sum = 0;
    for (int i = 0; i < In; ++i) sum += q->w[static_cast<std::size_t>(o) * QLayer<In, Out>::kInPad + i];
    q->row_sum[static_cast<std::size_t>(o)] = sum;
    std::int32_t m0 = 0;
    int shift = 0;
    quantize_multiplier(static_cast<double>(q->in_scale) * q->w_scale[static_cast<std::size_t>(o)] / q->out_scale, &m0,
                        &shift);
    q->m0[static_cast<std::size_t>(o)] = m0;
    q->shift[static_cast<std::size_t>(o)] = static_cast<std::int8_t>(shift);
  }
}

// One hidden layer: int32 accumulators (int8 or int16 input), bias, requantisation, activation
// (ReLU or clip to [-1, 1]) into int16. The quantizer runs it too, so calibration sees exactly
// what flies.
template <int In, int Out, typename X>
void run_layer(Kernel k, const QLayer<In, Out>& l, const X* x, std::int32_t* acc, std::int16_t* y) {
  static_assert(std::is_same_v<X, std::int8_t> || QLayer<In, Out>::kInPad <= kMaxCols16, "int32 may overflow");
  if constexpr (std::is_same_v<X, std::int8_t>) {
    gemv_s8(k, l.w.data(), l.row_sum.data(), Out, QLayer<In, Out>::kInPad, x, acc);
  } else {
    gemv_s16s8(k, l.w.data(), Out, QLayer<In, Out>::kInPad, x, acc);
  }
  const std::int32_t lo = l.act == Activation::kRelu ? l.out_zp : -32767;  // ReLU: real 0; clip: real -1
  for (int o = 0; o < Out; ++o) {
    std::int64_t a = static_cast<std::int64_t>(acc[o]) + l.bias[static_cast<std::size_t>(o)];
    a = a < INT32_MIN ? INT32_MIN : (a > INT32_MAX ? INT32_MAX : a);
    const std::int32_t v =
        l.out_zp + multiply_by_quantized_multiplier(static_cast<std::int32_t>(a), l.m0[static_cast<std::size_t>(o)],
                                                    l.shift[static_cast<std::size_t>(o)]);
    y[o] = static_cast<std::int16_t>(v < lo ? lo : (v > 32767 ? 32767 : v));
  }
}

// Input quantisation: panorama [0, 1] at 1/255 with zero point -128 (int8); the state and the
// encoder output [-1, 1] at 1/32767 (int16, symmetric).
inline constexpr float kPanoScale = 1.0f / 255.0f;
inline constexpr int kPanoZeroPoint = kPanoZeroPointKernel;
inline constexpr float kUnitScale = 1.0f / 32767.0f;
inline constexpr double kInt16Max = 32767.0;

// A finite panorama input to int8: clipped to [0, 1], round half up (the inference and the
// quantizer's calibration both call this, so they agree exactly).
inline std::int8_t pano_to_int8(float v) {
  v = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
  return static_cast<std::int8_t>(static_cast<int>(v * 255.0f + 0.5f) + kPanoZeroPoint);
}

// Int8 forward pass with the chosen kernel; no heap, no exceptions.
class Int8Policy {
 public:
  explicit Int8Policy(Kernel k = best_kernel()) : kernel_(kernel_available(k) ? k : Kernel::kScalar) {}
  void set_kernel(Kernel k) { kernel_ = kernel_available(k) ? k : Kernel::kScalar; }
  Kernel kernel() const { return kernel_; }
  Status infer(const QuantPolicy& q, const PolicyInput& in, std::array<double, kActions>* actions);
  const InferenceStats& stats() const { return stats_; }

 private:
  Kernel kernel_;
  InferenceStats stats_{};
  alignas(32) std::array<std::int8_t, padded(kPanoInputs)> x_pano_{};
  alignas(32) std::array<std::int16_t, padded(kEncoderOut + kStateInputs)> x_cat_{};
  alignas(32) std::array<std::int16_t, padded(256)> h1_{}, h2_{};
  alignas(32) std::array<std::int16_t, padded(128)> h3_{};
  std::array<std::int32_t, 256> acc_{};
};

}  // namespace aware::tasks::policy
