#include "tasks/policy/mlp.hpp"

#include <algorithm>
#include <cmath>

namespace aware::tasks::policy {
double clean_input(float v, double lo, double hi, InferenceStats* st) {
  if (!std::isfinite(v)) {
    if (st != nullptr) ++st->nan_inputs;
    return 0.0;
  }
  if (v < lo || v > hi) {
    if (st != nullptr) ++st->clipped_inputs;
    return std::clamp<double>(v, lo, hi);
  }
  return v;
}

Status Int8Policy::infer(const QuantPolicy& q, const PolicyInput& in, std::array<double, kActions>* actions) {
  ++stats_.inferences;
  const std::uint64_t bad_before = stats_.clipped_inputs + stats_.nan_inputs;
  // Inputs: see kPanoScale and kUnitScale.
  std::uint32_t nan = 0, clipped = 0;
  quantize_pano_s8(kernel_, in.pano.data(), kPanoInputs, x_pano_.data(), &nan, &clipped);
  stats_.nan_inputs += nan;
  stats_.clipped_inputs += clipped;
  std::array<std::int32_t, kEncoderOut> acc_enc{};
  run_layer(kernel_, q.enc, x_pano_.data(), acc_enc.data(), x_cat_.data());
  for (int i = 0; i < kStateInputs; ++i) {
    const double v = clean_input(in.state[static_cast<std::size_t>(i)], -1.0, 1.0, &stats_);
    x_cat_[static_cast<std::size_t>(kEncoderOut + i)] = static_cast<std::int16_t>(std::lround(v * kInt16Max));
  }
  run_layer(kernel_, q.l1, x_cat_.data(), acc_.data(), h1_.data());
  run_layer(kernel_, q.l2, h1_.data(), acc_.data(), h2_.data());
  run_layer(kernel_, q.l3, h2_.data(), acc_.data(), h3_.data());
  // Output: dequantise the accumulators, then tanh.
  gemv_s16s8(kernel_, q.out.w.data(), kActions, QLayer<128, kActions>::kInPad, h3_.data(), acc_.data());
  for (int o = 0; o < kActions; ++o) {
    const double a = (acc_[static_cast<std::size_t>(o)] + q.out.bias[static_cast<std::size_t>(o)]) *
                     static_cast<double>(q.out.in_scale) * q.out.w_scale[static_cast<std::size_t>(o)];
    (*actions)[static_cast<std::size_t>(o)] = std::tanh(a);
  }
  return stats_.clipped_inputs + stats_.nan_inputs > bad_before ? Status::kDegraded : Status::kOk;
}

}  // namespace aware::tasks::policy
