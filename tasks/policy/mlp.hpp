// Quantized MLP of the policy (paper, "Network Architecture"): an encoder 3200 -> 128 on the
// low-resolution panorama, concatenated with the internal state, then the actor 256-256-128 -> 5
// with tanh outputs. Int8 weights (per output channel), int8 activations, int32 accumulators,
// fixed-point requantisation between layers; the last layer is dequantised and passed through tanh.
//
// Design choice (the paper names no activation for the encoder): the encoder output is clipped to
// [-1, 1], the range of the normalised internal state, so the concatenation shares one scale
// (1/127, zero point 0) and needs no requantisation.
#pragma once

#include <array>
#include <cstdint>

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
inline constexpr int kStateInputs = 20;  // dp(3) v(3) a(3) sin/cos yaw(2) yaw rate(1) c_obs(8)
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

// Float reference forward pass (double accumulation).
void forward_float(const FloatPolicy& p, const PolicyInput& in, std::array<double, kActions>* actions);

// Quantizes a float policy, calibrating the hidden activation ranges (maxima) on the given inputs.
Status quantize_policy(const FloatPolicy& fp, const PolicyInput* calibration, int n, QuantPolicy* out);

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
  alignas(32) std::array<std::int8_t, padded(kEncoderOut + kStateInputs)> x_cat_{};
  alignas(32) std::array<std::int8_t, padded(256)> h1_{}, h2_{};
  alignas(32) std::array<std::int8_t, padded(128)> h3_{};
  std::array<std::int32_t, 256> acc_{};
};

}  // namespace aware::tasks::policy
