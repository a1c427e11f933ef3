// The trainer's float networks (tools side: Eigen dynamic matrices, may allocate): dense layers
// with hand-written backward passes, the actor-critic of the paper's "Network Architecture" and
// Adam. Batches are columns. Templated on the scalar so the tests can check the gradients in
// double against finite differences; training runs in float.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <random>
#include <vector>

namespace aware::tools::train {

template <typename S>
using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <typename S>
using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;

enum class Act { kLinear, kRelu, kClipUnit, kTanh };

// One parameter block and its gradient (for Adam, clipping and checkpoints).
template <typename S>
struct ParamRef {
  S* value;
  S* grad;
  Eigen::Index size;
};

template <typename S>
struct Dense {
  Mat<S> W, dW;  // out x in
  Vec<S> b, db;
  Act act = Act::kLinear;
  Mat<S> x, y;   // the last forward pass's input and output (backward needs them)

  int in() const { return static_cast<int>(W.cols()); }
  int out() const { return static_cast<int>(W.rows()); }

  // Orthogonal initialisation with a gain (as PPO implementations do: sqrt(2) for ReLU layers,
  // 0.01 for the policy's output, 1 for the value), zero bias.
  void init(int n_in, int n_out, Act a, S gain, std::mt19937& rng) {
    act = a;
    std::normal_distribution<double> g(0.0, 1.0);
    const int big = std::max(n_in, n_out), small = std::min(n_in, n_out);
    Eigen::MatrixXd m(big, small);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = g(rng);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
    // Sign fix so the distribution is uniform over orthogonal matrices.
    const Eigen::MatrixXd r = qr.matrixQR().topRows(small).template triangularView<Eigen::Upper>();
    for (int j = 0; j < small; ++j) q.col(j) *= r(j, j) < 0 ? -1.0 : 1.0;
    const Eigen::MatrixXd w = n_out >= n_in ? q : Eigen::MatrixXd(q.transpose());
    W = (w * static_cast<double>(gain)).template cast<S>();
    b = Vec<S>::Zero(n_out);
    dW = Mat<S>::Zero(n_out, n_in);
    db = Vec<S>::Zero(n_out);
  }

  const Mat<S>& forward(const Mat<S>& input) {
    x = input;
    y.noalias() = W * x;
    y.colwise() += b;
    switch (act) {
      case Act::kLinear: break;
      case Act::kRelu: y = y.cwiseMax(S(0)); break;
      case Act::kClipUnit: y = y.cwiseMax(S(-1)).cwiseMin(S(1)); break;
      case Act::kTanh: y = y.array().tanh().matrix(); break;
    }
    return y;
  }

  // Accumulates dW, db from dL/dy; returns dL/dx (skipped when `need_dx` is false: input layers).
  Mat<S> backward(const Mat<S>& dy, bool need_dx = true) {
    Mat<S> dz = dy;
    switch (act) {
      case Act::kLinear: break;
      case Act::kRelu: dz = (y.array() > S(0)).select(dy.array(), S(0)).matrix(); break;
      case Act::kClipUnit: dz = (y.array().abs() < S(1)).select(dy.array(), S(0)).matrix(); break;
      case Act::kTanh: dz = (dy.array() * (S(1) - y.array().square())).matrix(); break;
    }
    dW.noalias() += dz * x.transpose();
    db += dz.rowwise().sum();
    if (!need_dx) return Mat<S>();
    return W.transpose() * dz;
  }

  void params(std::vector<ParamRef<S>>* out) {
    out->push_back({W.data(), dW.data(), W.size()});
    out->push_back({b.data(), db.data(), b.size()});
  }
};

struct NetDims {
  int pano = 40 * 80;  // the low-resolution panorama (paper: v_raw in R^3200)
  int state = 33;      // s_int (tasks::policy::kStateInputs; the trainer checks)
  int enc = 128;       // s_ext = E_phi(v_raw) (paper: R^128)
  std::array<int, 3> hidden{256, 256, 128};
  int actions = 5;
};

// Paper, "Network Architecture": the encoder E_phi (clipped to [-1, 1], as the flight network
// has it) on the panorama, concatenated with s_int, then separate actor and critic MLPs with
// hidden layers 256-256-128. The actor's output is the mean of a Gaussian before the squash: the
// action flown is tanh of a sample (the actions live in [-1, 1]), and the deterministic action,
// tanh(mean), is what the flight network's tanh output layer computes. Its standard deviation is a
// learned vector, independent of the state. The encoder is shared.
template <typename S>
struct ActorCritic {
  NetDims dims;
  Dense<S> enc;
  std::array<Dense<S>, 4> actor, critic;
  Vec<S> log_std, dlog_std;
  Mat<S> cat;  // [s_ext; s_int] of the last forward

  void init(const NetDims& d, S log_std_init, std::mt19937& rng) {
    dims = d;
    const S relu_gain = std::sqrt(S(2));
    enc.init(d.pano, d.enc, Act::kClipUnit, S(1), rng);
    int in = d.enc + d.state;
    for (int l = 0; l < 3; ++l) {
      actor[static_cast<std::size_t>(l)].init(in, d.hidden[static_cast<std::size_t>(l)], Act::kRelu, relu_gain, rng);
      critic[static_cast<std::size_t>(l)].init(in, d.hidden[static_cast<std::size_t>(l)], Act::kRelu, relu_gain, rng);
      in = d.hidden[static_cast<std::size_t>(l)];
    }
    actor[3].init(in, d.actions, Act::kLinear, S(0.01), rng);
    critic[3].init(in, 1, Act::kLinear, S(1), rng);
    log_std = Vec<S>::Constant(d.actions, log_std_init);
    dlog_std = Vec<S>::Zero(d.actions);
  }

  // pano: dims.pano x B, state: dims.state x B -> mean actions (actions x B), values (1 x B).
  void forward(const Mat<S>& pano, const Mat<S>& state, Mat<S>* mean, Mat<S>* value) {
    const Mat<S>& z = enc.forward(pano);
    cat.resize(dims.enc + dims.state, pano.cols());
    cat.topRows(dims.enc) = z;
    cat.bottomRows(dims.state) = state;
    const Mat<S>* h = &cat;
    for (auto& l : actor) h = &l.forward(*h);
    *mean = *h;
    h = &cat;
    for (auto& l : critic) h = &l.forward(*h);
    *value = *h;
  }

  // Gradients of the loss w.r.t. the mean actions and the values of the last forward pass.
  void backward(const Mat<S>& dmean, const Mat<S>& dvalue) {
    Mat<S> g = dmean;
    for (int l = 3; l >= 0; --l) g = actor[static_cast<std::size_t>(l)].backward(g);
    Mat<S> gc = dvalue;
    for (int l = 3; l >= 0; --l) gc = critic[static_cast<std::size_t>(l)].backward(gc);
    g += gc;
    enc.backward(g.topRows(dims.enc), false);
  }

  std::vector<ParamRef<S>> params() {
    std::vector<ParamRef<S>> p;
    enc.params(&p);
    for (auto& l : actor) l.params(&p);
    for (auto& l : critic) l.params(&p);
    p.push_back({log_std.data(), dlog_std.data(), log_std.size()});
    return p;
  }

  void zero_grad() {
    for (auto& p : params()) std::fill(p.grad, p.grad + p.size, S(0));
  }

  Eigen::Index param_count() {
    Eigen::Index n = 0;
    for (auto& p : params()) n += p.size;
    return n;
  }

  // All parameters in params() order, and back (checkpoints, workers).
  void flatten(S* out) {
    for (auto& p : params()) out = std::copy(p.value, p.value + p.size, out);
  }
  void unflatten(const S* in) {
    for (auto& p : params()) {
      std::copy(in, in + p.size, p.value);
      in += p.size;
    }
  }
};

// Adam (Kingma and Ba 2015) over a list of parameter blocks.
template <typename S>
class Adam {
 public:
  void init(const std::vector<ParamRef<S>>& p, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-5) {
    beta1_ = beta1;
    beta2_ = beta2;
    eps_ = eps;
    m_.clear();
    v_.clear();
    for (const auto& r : p) {
      m_.emplace_back(Vec<S>::Zero(r.size));
      v_.emplace_back(Vec<S>::Zero(r.size));
    }
    t_ = 0;
  }
  void step(const std::vector<ParamRef<S>>& p, double lr) {
    ++t_;
    const double c1 = 1.0 - std::pow(beta1_, static_cast<double>(t_));
    const double c2 = 1.0 - std::pow(beta2_, static_cast<double>(t_));
    const S step = static_cast<S>(lr * std::sqrt(c2) / c1);
    for (std::size_t k = 0; k < p.size(); ++k) {
      Eigen::Map<Vec<S>> w(p[k].value, p[k].size);
      Eigen::Map<const Vec<S>> g(p[k].grad, p[k].size);
      m_[k] = S(beta1_) * m_[k] + S(1 - beta1_) * g;
      v_[k] = S(beta2_) * v_[k] + S(1 - beta2_) * g.cwiseAbs2();
      w.array() -= step * m_[k].array() / (v_[k].array().sqrt() + S(eps_ * std::sqrt(c2)));
    }
  }
  long steps() const { return t_; }
  // Moments, for checkpoints that resume.
  std::vector<Vec<S>>& m() { return m_; }
  std::vector<Vec<S>>& v() { return v_; }
  void set_steps(long t) { t_ = t; }

 private:
  std::vector<Vec<S>> m_, v_;
  double beta1_ = 0.9, beta2_ = 0.999, eps_ = 1e-5;
  long t_ = 0;
};

// Scales the gradients so that their global L2 norm is at most max_norm; returns the norm before.
template <typename S>
double clip_grad_norm(const std::vector<ParamRef<S>>& p, double max_norm) {
  double sq = 0.0;
  for (const auto& r : p) sq += Eigen::Map<const Vec<S>>(r.grad, r.size).squaredNorm();
  const double norm = std::sqrt(sq);
  if (norm > max_norm && norm > 0.0) {
    const S k = static_cast<S>(max_norm / norm);
    for (const auto& r : p) Eigen::Map<Vec<S>>(r.grad, r.size) *= k;
  }
  return norm;
}

}  // namespace aware::tools::train
