#include "tasks/policy/mlp.hpp"

#include <algorithm>
#include <cmath>

namespace aware::tasks::policy {
namespace {

template <int In, int Out>
void dense(const FLayer<In, Out>& l, const double* x, Activation act, double* y) {
  for (int o = 0; o < Out; ++o) {
    double s = l.b[static_cast<std::size_t>(o)];
    const float* w = l.w.data() + static_cast<std::size_t>(o) * In;
    for (int i = 0; i < In; ++i) s += static_cast<double>(w[i]) * x[i];
    switch (act) {
      case Activation::kClipUnit: s = std::clamp(s, -1.0, 1.0); break;
      case Activation::kRelu: s = std::max(s, 0.0); break;
      case Activation::kTanhOut: s = std::tanh(s); break;
    }
    y[o] = s;
  }
}

// Input normalisation shared by both paths: clip to the range, NaN to 0.
double clean(float v, double lo, double hi, InferenceStats* st) {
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

struct Activations {
  std::array<double, kPanoInputs> pano{};
  std::array<double, kEncoderOut + kStateInputs> cat{};
  std::array<double, 256> h1{}, h2{};
  std::array<double, 128> h3{};
  std::array<double, kActions> out{};
};

void forward_all(const FloatPolicy& p, const PolicyInput& in, Activations* a) {
  for (int i = 0; i < kPanoInputs; ++i) a->pano[static_cast<std::size_t>(i)] = clean(in.pano[static_cast<std::size_t>(i)], 0.0, 1.0, nullptr);
  dense(p.enc, a->pano.data(), Activation::kClipUnit, a->cat.data());
  for (int i = 0; i < kStateInputs; ++i)
    a->cat[static_cast<std::size_t>(kEncoderOut + i)] = clean(in.state[static_cast<std::size_t>(i)], -1.0, 1.0, nullptr);
  dense(p.l1, a->cat.data(), Activation::kRelu, a->h1.data());
  dense(p.l2, a->h1.data(), Activation::kRelu, a->h2.data());
  dense(p.l3, a->h2.data(), Activation::kRelu, a->h3.data());
  dense(p.out, a->h3.data(), Activation::kTanhOut, a->out.data());
}

template <int In, int Out>
void quantize_layer(const FLayer<In, Out>& f, float in_scale, int in_zp, float out_scale, int out_zp, Activation act,
                    QLayer<In, Out>* q) {
  q->in_scale = in_scale;
  q->in_zp = in_zp;
  q->out_scale = out_scale;
  q->out_zp = out_zp;
  q->act = act;
  q->w.fill(0);
  for (int o = 0; o < Out; ++o) {
    const float* w = f.w.data() + static_cast<std::size_t>(o) * In;
    float amax = 0.0f;
    for (int i = 0; i < In; ++i) amax = std::max(amax, std::abs(w[i]));
    const float sw = amax > 0.0f ? amax / 127.0f : 1.0f;  // symmetric, per output channel
    q->w_scale[static_cast<std::size_t>(o)] = sw;
    std::int32_t sum = 0;
    for (int i = 0; i < In; ++i) {
      const auto v = static_cast<std::int8_t>(std::clamp(std::lround(w[i] / sw), -127l, 127l));
      q->w[static_cast<std::size_t>(o) * QLayer<In, Out>::kInPad + i] = v;
      sum += v;
    }
    q->row_sum[static_cast<std::size_t>(o)] = sum;
    const double acc_scale = static_cast<double>(in_scale) * sw;
    q->bias[static_cast<std::size_t>(o)] =
        static_cast<std::int32_t>(std::lround(f.b[static_cast<std::size_t>(o)] / acc_scale)) - in_zp * sum;
    std::int32_t m0 = 0;
    int shift = 0;
    quantize_multiplier(acc_scale / out_scale, &m0, &shift);
    q->m0[static_cast<std::size_t>(o)] = m0;
    q->shift[static_cast<std::size_t>(o)] = static_cast<std::int8_t>(shift);
  }
}

template <int In, int Out>
void run_layer(Kernel k, const QLayer<In, Out>& l, const std::int8_t* x, std::int32_t* acc, std::int8_t* y) {
  gemv_s8(k, l.w.data(), l.row_sum.data(), Out, QLayer<In, Out>::kInPad, x, acc);
  const int lo = l.act == Activation::kRelu ? l.out_zp : -127;  // ReLU: real 0; clip: real -1
  for (int o = 0; o < Out; ++o) {
    const std::int32_t a = acc[o] + l.bias[static_cast<std::size_t>(o)];
    const std::int32_t v =
        l.out_zp + multiply_by_quantized_multiplier(a, l.m0[static_cast<std::size_t>(o)], l.shift[static_cast<std::size_t>(o)]);
    y[o] = static_cast<std::int8_t>(std::clamp(v, lo, 127));
  }
}

}  // namespace

void forward_float(const FloatPolicy& p, const PolicyInput& in, std::array<double, kActions>* actions) {
  static thread_local Activations a;  // large; tools and tests only
  forward_all(p, in, &a);
  *actions = a.out;
}

Status quantize_policy(const FloatPolicy& fp, const PolicyInput* calibration, int n, QuantPolicy* q) {
  if (calibration == nullptr || n <= 0 || q == nullptr) return Status::kInvalidArgument;
  static thread_local Activations a;
  double m1 = 0.0, m2 = 0.0, m3 = 0.0;  // activation ranges: maxima over the calibration states
  for (int s = 0; s < n; ++s) {
    forward_all(fp, calibration[s], &a);
    for (double v : a.h1) m1 = std::max(m1, v);
    for (double v : a.h2) m2 = std::max(m2, v);
    for (double v : a.h3) m3 = std::max(m3, v);
  }
  const auto relu_scale = [](double v) { return static_cast<float>(std::max(v, 1e-6) / 255.0); };
  const float s_pano = 1.0f / 255.0f, s_unit = 1.0f / 127.0f;
  quantize_layer(fp.enc, s_pano, -128, s_unit, 0, Activation::kClipUnit, &q->enc);
  quantize_layer(fp.l1, s_unit, 0, relu_scale(m1), -128, Activation::kRelu, &q->l1);
  quantize_layer(fp.l2, relu_scale(m1), -128, relu_scale(m2), -128, Activation::kRelu, &q->l2);
  quantize_layer(fp.l3, relu_scale(m2), -128, relu_scale(m3), -128, Activation::kRelu, &q->l3);
  quantize_layer(fp.out, relu_scale(m3), -128, 1.0f, 0, Activation::kTanhOut, &q->out);
  return Status::kOk;
}

Status Int8Policy::infer(const QuantPolicy& q, const PolicyInput& in, std::array<double, kActions>* actions) {
  ++stats_.inferences;
  const std::uint64_t bad_before = stats_.clipped_inputs + stats_.nan_inputs;
  // Inputs: panorama [0, 1] at 1/255 with zero point -128; state [-1, 1] at 1/127.
  for (int i = 0; i < kPanoInputs; ++i) {
    const double v = clean(in.pano[static_cast<std::size_t>(i)], 0.0, 1.0, &stats_);
    x_pano_[static_cast<std::size_t>(i)] = static_cast<std::int8_t>(std::lround(v * 255.0) - 128);
  }
  std::array<std::int32_t, kEncoderOut> acc_enc{};
  run_layer(kernel_, q.enc, x_pano_.data(), acc_enc.data(), x_cat_.data());
  for (int i = 0; i < kStateInputs; ++i) {
    const double v = clean(in.state[static_cast<std::size_t>(i)], -1.0, 1.0, &stats_);
    x_cat_[static_cast<std::size_t>(kEncoderOut + i)] = static_cast<std::int8_t>(std::lround(v * 127.0));
  }
  run_layer(kernel_, q.l1, x_cat_.data(), acc_.data(), h1_.data());
  run_layer(kernel_, q.l2, h1_.data(), acc_.data(), h2_.data());
  run_layer(kernel_, q.l3, h2_.data(), acc_.data(), h3_.data());
  // Output: dequantise the accumulators, then tanh.
  gemv_s8(kernel_, q.out.w.data(), q.out.row_sum.data(), kActions, QLayer<128, kActions>::kInPad, h3_.data(), acc_.data());
  for (int o = 0; o < kActions; ++o) {
    const double a = (acc_[static_cast<std::size_t>(o)] + q.out.bias[static_cast<std::size_t>(o)]) *
                     static_cast<double>(q.out.in_scale) * q.out.w_scale[static_cast<std::size_t>(o)];
    (*actions)[static_cast<std::size_t>(o)] = std::tanh(a);
  }
  return stats_.clipped_inputs + stats_.nan_inputs > bad_before ? Status::kDegraded : Status::kOk;
}

}  // namespace aware::tasks::policy
