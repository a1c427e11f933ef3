#include "tools/quantize/quantize.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

namespace aware::tools::quantize {

using namespace tasks::policy;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

template <int In, int Out>
void dense(const FLayer<In, Out>& l, const double* x, Activation act, double* y, double* pre = nullptr) {
  for (int o = 0; o < Out; ++o) {
    double s = l.b[static_cast<std::size_t>(o)];
    const float* w = l.w.data() + static_cast<std::size_t>(o) * In;
    for (int i = 0; i < In; ++i) s += static_cast<double>(w[i]) * x[i];
    if (pre != nullptr) pre[o] = s;
    switch (act) {
      case Activation::kClipUnit: s = std::clamp(s, -1.0, 1.0); break;
      case Activation::kRelu: s = std::max(s, 0.0); break;
      case Activation::kTanhOut: s = std::tanh(s); break;
    }
    y[o] = s;
  }
}

// Float weights of a layer as an Out x In matrix, and the float pre-activations of every
// calibration state (computed from the float network's own inputs: the target).
template <int In, int Out>
MatrixXd weights(const FLayer<In, Out>& l) {
  MatrixXd w(Out, In);
  for (int o = 0; o < Out; ++o)
    for (int i = 0; i < In; ++i) w(o, i) = l.w[static_cast<std::size_t>(o) * In + i];
  return w;
}

// GPTQ: rounds W (rows = output channels with fixed scales) column by column, compensating the
// rounding error of each column on the later ones with the inverse Hessian of the inputs X.
MatrixXd round_gptq(MatrixXd w, const MatrixXd& x, const VectorXd& scale, double damp) {
  const int n_in = static_cast<int>(w.cols());
  MatrixXd h = x.transpose() * x / static_cast<double>(x.rows());
  const double mean_diag = std::max(h.diagonal().mean(), 1e-12);
  for (int i = 0; i < n_in; ++i)
    if (h(i, i) <= 1e-15) h(i, i) = mean_diag;  // an input that never varies: nothing to compensate
  h.diagonal().array() += damp * mean_diag;
  // The upper Cholesky factor of H^-1 (H^-1 = U' U) from one factorisation: with J the reversal,
  // J H J = L L' gives U = J L^-1 J (upper, since L^-1 is lower).
  const MatrixXd hr = h.reverse();
  const Eigen::LLT<MatrixXd> llt(hr);
  MatrixXd l_inv = MatrixXd::Identity(n_in, n_in);
  llt.matrixL().solveInPlace(l_inv);
  const MatrixXd u = l_inv.reverse();
  MatrixXd q(w.rows(), w.cols());
  for (int j = 0; j < n_in; ++j) {
    VectorXd err(w.rows());
    for (int r = 0; r < w.rows(); ++r) {
      const double v = std::clamp(std::round(w(r, j) / scale(r)), -127.0, 127.0);
      q(r, j) = v;
      err(r) = (w(r, j) - v * scale(r)) / u(j, j);
    }
    if (j + 1 < n_in) w.rightCols(n_in - j - 1).noalias() -= err * u.row(j).tail(n_in - j - 1);
  }
  return q;
}

MatrixXd round_nearest(const MatrixXd& w, const VectorXd& scale) {
  MatrixXd q(w.rows(), w.cols());
  for (int r = 0; r < w.rows(); ++r)
    for (int j = 0; j < w.cols(); ++j) q(r, j) = std::clamp(std::round(w(r, j) / scale(r)), -127.0, 127.0);
  return q;
}

// The ReLU output range that minimises the squared quantisation error (clipping against
// resolution) over the calibration activations, among fractions of their maximum.
double mse_range(const MatrixXd& h) {
  const double hmax = std::max(h.maxCoeff(), 1e-6);
  double best = hmax, best_err = 1e300;
  for (int k = 0; k <= 40; ++k) {
    const double range = hmax * (1.0 - 0.0175 * k);
    const double s = range / kInt16Max;
    double e = 0.0;
    for (Eigen::Index i = 0; i < h.size(); ++i) {
      const double v = h.data()[i];
      const double qv = std::min(std::round(v / s), kInt16Max) * s;
      e += (v - qv) * (v - qv);
    }
    if (e < best_err) {
      best_err = e;
      best = range;
    }
  }
  return best;
}

// Quantizes one layer given the int8 inputs the quantized network produces on the calibration
// states (xq, dequantised) and the float pre-activations the float network produces (target).
// Sets everything but out_scale/out_zp for ReLU layers, which need the quantized pre-activations
// first: those are returned in `pre_q` (without activation).
template <int In, int Out>
void quantize_weights(const FLayer<In, Out>& f, const MatrixXd& xq, const MatrixXd& pre_f, float in_scale, int in_zp,
                      const QuantizeOptions& opt, QLayer<In, Out>* q, MatrixXd* pre_q) {
  const MatrixXd w = weights(f);
  VectorXd scale(Out);
  for (int o = 0; o < Out; ++o) {
    const double amax = w.row(o).cwiseAbs().maxCoeff();
    scale(o) = amax > 0.0 ? amax / 127.0 : 1.0;  // symmetric, per output channel
  }
  const MatrixXd qi = opt.rounding == WeightRounding::kGptq ? round_gptq(w, xq, scale, opt.gptq_damp)
                                                            : round_nearest(w, scale);
  VectorXd b(Out);
  for (int o = 0; o < Out; ++o) b(o) = f.b[static_cast<std::size_t>(o)];
  const MatrixXd wq = scale.asDiagonal() * qi;
  MatrixXd pre = xq * wq.transpose();
  pre.rowwise() += b.transpose();
  if (opt.bias_correction) {
    const VectorXd shift = (pre_f - pre).colwise().mean();
    b += shift;
    pre.rowwise() += shift.transpose();
  }
  q->in_scale = in_scale;
  q->in_zp = in_zp;
  q->w.fill(0);
  for (int o = 0; o < Out; ++o) {
    q->w_scale[static_cast<std::size_t>(o)] = static_cast<float>(scale(o));
    std::int32_t sum = 0;
    for (int i = 0; i < In; ++i) {
      const auto v = static_cast<std::int8_t>(qi(o, i));
      q->w[static_cast<std::size_t>(o) * QLayer<In, Out>::kInPad + i] = v;
      sum += v;
    }
    const double acc_scale = static_cast<double>(in_scale) * static_cast<float>(scale(o));
    const double bias = std::round(b(o) / acc_scale) - static_cast<double>(in_zp) * sum;
    q->bias[static_cast<std::size_t>(o)] = static_cast<std::int32_t>(std::clamp(bias, -2147483647.0, 2147483647.0));
  }
  *pre_q = std::move(pre);
}

template <int In, int Out>
void set_output(float out_scale, int out_zp, Activation act, QLayer<In, Out>* q) {
  q->out_scale = out_scale;
  q->out_zp = out_zp;
  q->act = act;
  finalize_layer(q);
}

// Runs an int8 layer on every calibration state: int8 outputs and their dequantised values.
template <int In, int Out, typename X>
void run_all(const QLayer<In, Out>& l, const std::vector<std::vector<X>>& x, std::vector<std::vector<std::int16_t>>* y,
             MatrixXd* y_deq) {
  const std::size_t n = x.size();
  y->assign(n, std::vector<std::int16_t>(static_cast<std::size_t>(padded(Out)), 0));
  y_deq->resize(static_cast<Eigen::Index>(n), Out);
  std::vector<std::int32_t> acc(Out);
  for (std::size_t s = 0; s < n; ++s) {
    run_layer(Kernel::kScalar, l, x[s].data(), acc.data(), (*y)[s].data());
    for (int o = 0; o < Out; ++o)
      (*y_deq)(static_cast<Eigen::Index>(s), o) = ((*y)[s][static_cast<std::size_t>(o)] - l.out_zp) * l.out_scale;
  }
}

template <typename X>
MatrixXd dequant(const std::vector<std::vector<X>>& x, int cols, float s, int zp) {
  MatrixXd m(static_cast<Eigen::Index>(x.size()), cols);
  for (std::size_t r = 0; r < x.size(); ++r)
    for (int c = 0; c < cols; ++c) m(static_cast<Eigen::Index>(r), c) = (x[r][static_cast<std::size_t>(c)] - zp) * s;
  return m;
}

template <int In, int Out>
LayerReport report(const char* name, const MatrixXd& pre_q, const MatrixXd& pre_f, float out_scale) {
  LayerReport r;
  r.name = name;
  r.in = In;
  r.out = Out;
  r.out_scale = out_scale;
  r.pre_rms_err = std::sqrt((pre_q - pre_f).squaredNorm() / static_cast<double>(pre_f.size()));
  r.pre_rms = std::sqrt(pre_f.squaredNorm() / static_cast<double>(pre_f.size()));
  return r;
}

}  // namespace

void forward_float(const FloatPolicy& p, const PolicyInput& in, FloatActivations* a) {
  for (int i = 0; i < kPanoInputs; ++i)
    a->pano[static_cast<std::size_t>(i)] = clean_input(in.pano[static_cast<std::size_t>(i)], 0.0, 1.0, nullptr);
  dense(p.enc, a->pano.data(), Activation::kClipUnit, a->cat.data());
  for (int i = 0; i < kStateInputs; ++i)
    a->cat[static_cast<std::size_t>(kEncoderOut + i)] =
        clean_input(in.state[static_cast<std::size_t>(i)], -1.0, 1.0, nullptr);
  dense(p.l1, a->cat.data(), Activation::kRelu, a->h1.data());
  dense(p.l2, a->h1.data(), Activation::kRelu, a->h2.data());
  dense(p.l3, a->h2.data(), Activation::kRelu, a->h3.data());
  dense(p.out, a->h3.data(), Activation::kTanhOut, a->out.data());
}

std::array<double, kActions> forward_float(const FloatPolicy& p, const PolicyInput& in) {
  auto a = std::make_unique<FloatActivations>();
  forward_float(p, in, a.get());
  return a->out;
}

const char* degenerate_calibration(const std::vector<PolicyInput>& calib) {
  // The ranges of every layer come from these states: a set that does not vary gives ranges of
  // zero width, and a network pinned at one output that still "matches" the float one on them.
  if (calib.size() < kMinCalibrationStates) return "fewer than 16 states";
  std::size_t varying = 0, nonzero = 0;
  const auto scan = [&](auto member, std::size_t count) {
    for (std::size_t i = 0; i < count; ++i) {
      float lo = (calib[0].*member)[i], hi = lo;
      for (const auto& c : calib) {
        const float v = (c.*member)[i];
        if (!std::isfinite(v)) return false;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      varying += hi > lo;
      nonzero += hi != 0.0f || lo != 0.0f;
    }
    return true;
  };
  if (!scan(&PolicyInput::pano, kPanoInputs) || !scan(&PolicyInput::state, kStateInputs)) {
    return "a state holds NaN or Inf";
  }
  if (nonzero == 0) return "every input is zero in every state";
  if (varying == 0) return "every state is the same";
  return nullptr;
}

bool quantize_policy(const FloatPolicy& fp, const std::vector<PolicyInput>& calib, const QuantizeOptions& opt,
                     QuantPolicy* q, std::vector<LayerReport>* layers, std::string* error) {
  if (calib.empty()) {
    *error = "quantize: no calibration states";
    return false;
  }
  if (const char* why = degenerate_calibration(calib)) {
    *error = std::string("quantize: degenerate calibration set: ") + why;
    return false;
  }
  const auto n = static_cast<Eigen::Index>(calib.size());
  // Float pre-activations of every layer (the targets), from the float network.
  MatrixXd pf_enc(n, kEncoderOut), pf1(n, 256), pf2(n, 256), pf3(n, 128), pf_out(n, kActions);
  auto a = std::make_unique<FloatActivations>();
  std::vector<double> pre(256);
  for (Eigen::Index s = 0; s < n; ++s) {
    forward_float(fp, calib[static_cast<std::size_t>(s)], a.get());
    std::array<double, 256> y{};
    dense(fp.enc, a->pano.data(), Activation::kClipUnit, y.data(), pre.data());
    for (int o = 0; o < kEncoderOut; ++o) pf_enc(s, o) = pre[static_cast<std::size_t>(o)];
    dense(fp.l1, a->cat.data(), Activation::kRelu, y.data(), pre.data());
    for (int o = 0; o < 256; ++o) pf1(s, o) = pre[static_cast<std::size_t>(o)];
    dense(fp.l2, a->h1.data(), Activation::kRelu, y.data(), pre.data());
    for (int o = 0; o < 256; ++o) pf2(s, o) = pre[static_cast<std::size_t>(o)];
    dense(fp.l3, a->h2.data(), Activation::kRelu, y.data(), pre.data());
    for (int o = 0; o < 128; ++o) pf3(s, o) = pre[static_cast<std::size_t>(o)];
    dense(fp.out, a->h3.data(), Activation::kTanhOut, y.data(), pre.data());
    for (int o = 0; o < kActions; ++o) pf_out(s, o) = pre[static_cast<std::size_t>(o)];
  }
  // Int8 network inputs exactly as Int8Policy::infer builds them.
  std::vector<std::vector<std::int8_t>> x_pano(calib.size(), std::vector<std::int8_t>(padded(kPanoInputs), 0));
  std::vector<std::vector<std::int16_t>> x_cat(calib.size(),
                                               std::vector<std::int16_t>(padded(kEncoderOut + kStateInputs), 0));
  for (std::size_t s = 0; s < calib.size(); ++s) {
    for (int i = 0; i < kPanoInputs; ++i)
      x_pano[s][static_cast<std::size_t>(i)] =
          pano_to_int8(static_cast<float>(clean_input(calib[s].pano[static_cast<std::size_t>(i)], 0.0, 1.0, nullptr)));
    for (int i = 0; i < kStateInputs; ++i)
      x_cat[s][static_cast<std::size_t>(kEncoderOut + i)] = static_cast<std::int16_t>(
          std::lround(clean_input(calib[s].state[static_cast<std::size_t>(i)], -1.0, 1.0, nullptr) * kInt16Max));
  }
  if (layers != nullptr) layers->clear();
  MatrixXd pre_q, y_deq;
  std::vector<std::vector<std::int16_t>> y;
  // Encoder: output clipped to [-1, 1] at 1/32767, shared with the state (see mlp.hpp).
  quantize_weights(fp.enc, dequant(x_pano, kPanoInputs, kPanoScale, kPanoZeroPoint), pf_enc, kPanoScale,
                   kPanoZeroPoint, opt, &q->enc, &pre_q);
  set_output(kUnitScale, 0, Activation::kClipUnit, &q->enc);
  if (layers != nullptr) layers->push_back(report<kPanoInputs, kEncoderOut>("encoder", pre_q, pf_enc, kUnitScale));
  run_all(q->enc, x_pano, &y, &y_deq);
  for (std::size_t s = 0; s < calib.size(); ++s) std::copy(y[s].begin(), y[s].begin() + kEncoderOut, x_cat[s].begin());

  const auto relu_scale = [&](const MatrixXd& p) {
    const MatrixXd h = p.cwiseMax(0.0);
    const double range = opt.mse_ranges ? mse_range(h) : std::max(h.maxCoeff(), 1e-6);
    return static_cast<float>(range * opt.range_margin / kInt16Max);
  };
  quantize_weights(fp.l1, dequant(x_cat, kEncoderOut + kStateInputs, kUnitScale, 0), pf1, kUnitScale, 0, opt, &q->l1,
                   &pre_q);
  set_output(relu_scale(pre_q), 0, Activation::kRelu, &q->l1);
  if (layers != nullptr) layers->push_back(report<kEncoderOut + kStateInputs, 256>("l1", pre_q, pf1, q->l1.out_scale));
  std::vector<std::vector<std::int16_t>> h;
  run_all(q->l1, x_cat, &h, &y_deq);

  quantize_weights(fp.l2, y_deq, pf2, q->l1.out_scale, 0, opt, &q->l2, &pre_q);
  set_output(relu_scale(pre_q), 0, Activation::kRelu, &q->l2);
  if (layers != nullptr) layers->push_back(report<256, 256>("l2", pre_q, pf2, q->l2.out_scale));
  run_all(q->l2, h, &y, &y_deq);

  quantize_weights(fp.l3, y_deq, pf3, q->l2.out_scale, 0, opt, &q->l3, &pre_q);
  set_output(relu_scale(pre_q), 0, Activation::kRelu, &q->l3);
  if (layers != nullptr) layers->push_back(report<256, 128>("l3", pre_q, pf3, q->l3.out_scale));
  run_all(q->l3, y, &h, &y_deq);

  // Output layer: accumulators dequantised, then tanh (no output quantisation).
  quantize_weights(fp.out, y_deq, pf_out, q->l3.out_scale, 0, opt, &q->out, &pre_q);
  set_output(1.0f, 0, Activation::kTanhOut, &q->out);
  if (layers != nullptr) layers->push_back(report<128, kActions>("out", pre_q, pf_out, 1.0f));
  return true;
}

ErrorReport evaluate(const FloatPolicy& fp, const QuantPolicy& qp, const std::vector<PolicyInput>& states) {
  ErrorReport r;
  r.states = static_cast<int>(states.size());
  auto net = std::make_unique<Int8Policy>(Kernel::kScalar);
  auto a = std::make_unique<FloatActivations>();
  std::vector<double> errs;
  for (const auto& s : states) {
    forward_float(fp, s, a.get());
    std::array<double, kActions> act{};
    (void)net->infer(qp, s, &act);
    for (int k = 0; k < kActions; ++k) {
      const double e = std::abs(act[static_cast<std::size_t>(k)] - a->out[static_cast<std::size_t>(k)]);
      errs.push_back(e);
      r.max_abs_err_per_action[static_cast<std::size_t>(k)] =
          std::max(r.max_abs_err_per_action[static_cast<std::size_t>(k)], e);
    }
  }
  if (errs.empty()) return r;
  std::sort(errs.begin(), errs.end());
  r.max_abs_err = errs.back();
  double sum = 0.0;
  for (double e : errs) sum += e;
  r.mean_abs_err = sum / static_cast<double>(errs.size());
  r.p99_abs_err = errs[std::min(errs.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(errs.size())))];
  return r;
}

namespace {
template <int In, int Out>
void glorot(FLayer<In, Out>* l, std::mt19937* rng, double gain) {
  const double a = gain * std::sqrt(6.0 / (In + Out));
  std::uniform_real_distribution<double> u(-a, a);
  for (auto& w : l->w) w = static_cast<float>(u(*rng));
  for (auto& b : l->b) b = static_cast<float>(0.1 * u(*rng));
}
}  // namespace

void random_policy(unsigned seed, FloatPolicy* p) {
  std::mt19937 rng(seed);
  glorot(&p->enc, &rng, 1.0);
  glorot(&p->l1, &rng, 1.4);  // about He gain for ReLU layers
  glorot(&p->l2, &rng, 1.4);
  glorot(&p->l3, &rng, 1.4);
  glorot(&p->out, &rng, 1.0);
}

std::vector<PolicyInput> synthetic_states(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<PolicyInput> v(static_cast<std::size_t>(std::max(n, 0)));
  for (auto& s : v) {
    // A corridor-like panorama: near walls to the sides, far along the axis, with noise.
    const float wall = 0.1f + 0.5f * u(rng);
    const float phase = 6.2832f * u(rng);
    for (int r = 0; r < 40; ++r)
      for (int c = 0; c < 80; ++c)
        s.pano[static_cast<std::size_t>(r * 80 + c)] =
            std::min(1.0f, wall / (0.2f + std::abs(std::sin(0.08f * c + phase))) + 0.05f * u(rng));
    for (auto& x : s.state) x = 2.0f * u(rng) - 1.0f;
  }
  return v;
}

}  // namespace aware::tools::quantize
