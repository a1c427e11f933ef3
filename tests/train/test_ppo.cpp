// The trainer's pieces with known answers: gradients against finite differences, GAE, the running
// statistics, the reward terms, and PPO learning a small problem whose best actions are known.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tasks/policy/weight_rule.hpp"
#include "tools/train/ppo.hpp"
#include "tools/train/rollout.hpp"
#include "tools/train/reward.hpp"
#include "tools/train/trainer.hpp"
#include "tools/sim/scenes.hpp"

using namespace aware::tools::train;

namespace {

NetDims tiny_dims() {
  NetDims d;
  d.pano = 12;
  d.state = 3;
  d.enc = 4;
  d.hidden = {8, 7, 5};
  d.actions = 2;
  return d;
}

struct MiniBatch {
  Mat<double> pano, state, action;
  Vec<double> old_logp, adv, ret;
};

MiniBatch random_batch(ActorCritic<double>& net, int B, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0), s(-1.0, 1.0), off(-0.4, 0.4);
  std::normal_distribution<double> g(0.0, 1.0);
  MiniBatch m;
  m.pano = Mat<double>(net.dims.pano, B);
  m.state = Mat<double>(net.dims.state, B);
  for (Eigen::Index i = 0; i < m.pano.size(); ++i) m.pano.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < m.state.size(); ++i) m.state.data()[i] = s(rng);
  Mat<double> mean, value;
  net.forward(m.pano, m.state, &mean, &value);
  m.action = Mat<double>(net.dims.actions, B);
  m.old_logp = Vec<double>(B);
  m.adv = Vec<double>(B);
  m.ret = Vec<double>(B);
  for (int i = 0; i < B; ++i) {
    for (int j = 0; j < net.dims.actions; ++j) m.action(j, i) = mean(j, i) + 0.5 * g(rng);
    // Old log-probabilities away from the current ones, so some ratios fall outside the clip.
    m.old_logp(i) = gaussian_log_prob<double>(m.action.col(i), mean.col(i), net.log_std) + off(rng);
    m.adv(i) = g(rng);
    m.ret(i) = g(rng);
  }
  return m;
}

double loss_of(ActorCritic<double>& net, const MiniBatch& m, const PpoConfig& cfg) {
  UpdateStats st;
  net.zero_grad();
  return ppo_loss_and_grad(net, m.pano, m.state, m.action, m.old_logp, m.adv, m.ret, cfg, &st);
}

}  // namespace

TEST_CASE("PPO loss gradient matches finite differences in every parameter block", "[train]") {
  std::mt19937 rng(7);
  ActorCritic<double> net;
  net.init(tiny_dims(), -0.7, rng);
  // Non-zero biases and a larger output layer, so no unit sits exactly on a kink.
  for (auto& p : net.params()) {
    std::normal_distribution<double> g(0.0, 0.05);
    for (Eigen::Index i = 0; i < p.size; ++i) p.value[i] += g(rng);
  }
  net.actor[3].W *= 30.0;
  PpoConfig cfg;
  cfg.ent_coef = 0.05;  // large enough that its gradient shows
  cfg.mean_bound = 0.5;
  cfg.mean_bound_coef = 0.05;
  const MiniBatch m = random_batch(net, 16, rng);
  (void)loss_of(net, m, cfg);
  auto params = net.params();
  std::vector<std::vector<double>> analytic;
  for (auto& p : params) analytic.emplace_back(p.grad, p.grad + p.size);
  int checked = 0, clipped_samples = 0;
  {
    Mat<double> mean, value;
    net.forward(m.pano, m.state, &mean, &value);
    for (int i = 0; i < 16; ++i) {
      const double r = std::exp(gaussian_log_prob<double>(m.action.col(i), mean.col(i), net.log_std) - m.old_logp(i));
      clipped_samples += std::abs(r - 1.0) > cfg.clip ? 1 : 0;
    }
  }
  CHECK(clipped_samples > 0);  // the clipped branch is exercised
  CHECK(clipped_samples < 16);
  {
    // Some pre-squash means lie beyond the bound, so the penalty's gradient is checked too.
    Mat<double> mean, value;
    net.forward(m.pano, m.state, &mean, &value);
    CHECK(mean.cwiseAbs().maxCoeff() > cfg.mean_bound);
  }
  for (std::size_t b = 0; b < params.size(); ++b) {
    for (Eigen::Index i = 0; i < params[b].size; i += std::max<Eigen::Index>(1, params[b].size / 7)) {
      double& w = params[b].value[i];
      const double w0 = w, h = 1e-6;
      w = w0 + h;
      const double lp = loss_of(net, m, cfg);
      w = w0 - h;
      const double lm = loss_of(net, m, cfg);
      w = w0;
      const double fd = (lp - lm) / (2 * h);
      INFO("block " << b << " index " << i << " analytic " << analytic[b][static_cast<std::size_t>(i)] << " fd " << fd);
      CHECK(analytic[b][static_cast<std::size_t>(i)] == Approx(fd).margin(1e-6).epsilon(1e-4));
      ++checked;
    }
  }
  CHECK(checked > 50);
}

TEST_CASE("GAE gives the discounted returns and stops at episode ends", "[train]") {
  const float reward[4] = {1.0f, 2.0f, 3.0f, 4.0f};
  const float value[4] = {0.5f, 0.5f, 0.5f, 0.5f};
  const std::uint8_t done[4] = {0, 1, 0, 0};
  float adv[4], ret[4];
  // lambda = 1: the return is the discounted sum of rewards up to the episode end (or bootstrap).
  gae(reward, value, done, 4, 10.0f, 0.9, 1.0, adv, ret);
  CHECK(ret[1] == Approx(2.0));
  CHECK(ret[0] == Approx(1.0 + 0.9 * 2.0));
  CHECK(ret[3] == Approx(4.0 + 0.9 * 10.0));
  CHECK(ret[2] == Approx(3.0 + 0.9 * (4.0 + 0.9 * 10.0)));
  // lambda = 0: one-step TD errors.
  gae(reward, value, done, 4, 10.0f, 0.9, 0.0, adv, ret);
  CHECK(adv[0] == Approx(1.0 + 0.9 * 0.5 - 0.5));
  CHECK(adv[1] == Approx(2.0 - 0.5));
  CHECK(adv[3] == Approx(4.0 + 0.9 * 10.0 - 0.5));
}

TEST_CASE("Running statistics match the batch mean and variance and rewards are scaled by the spread of the return",
          "[train]") {
  RunningMeanStd r;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(5.0, 2.0);
  std::vector<double> xs;
  for (int i = 0; i < 5000; ++i) {
    xs.push_back(g(rng));
    r.update(xs.back());
  }
  double m = 0, v = 0;
  for (double x : xs) m += x;
  m /= xs.size();
  for (double x : xs) v += (x - m) * (x - m);
  v /= xs.size();
  CHECK(r.mean() == Approx(m).epsilon(1e-9));
  CHECK(r.var() == Approx(v).epsilon(1e-9));
  // A constant reward of 3 with gamma 0.5: returns go 3, 4.5, 5.25, ... -> 6; their spread
  // shrinks, so the scaled reward grows large but is clipped.
  RewardScaler s(1, 0.5, 10.0);
  double last = 0.0;
  for (int i = 0; i < 200; ++i) last = s.scale(0, 3.0, false);
  CHECK(last == Approx(10.0));
  // Episodes of two steps: returns 3, 4.5, 3, 4.5, ...: std 0.75, so the reward scales to 4.
  RewardScaler e(1, 0.5, 100.0);
  for (int i = 0; i < 2000; ++i) last = e.scale(0, 3.0, i % 2 == 1);
  CHECK(last == Approx(4.0).epsilon(0.01));
}

TEST_CASE("Reward terms: aligned accuracy, new voxels, yaw-rate variance", "[train]") {
  RewardConfig paper;  // the paper's accuracy kernel over 2 s
  paper.rte_kernel = RteKernel::kExp;
  paper.rte_window_frames = 20;
  RewardTracker rt(paper);
  std::vector<aware::sim::StampedPose> truth_scan{{0.0, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()},
                                                  {0.1, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()}};
  std::vector<aware::sim::LidarPoint> scan;
  for (int i = 0; i < 400; ++i) scan.push_back({static_cast<float>(i % 20), static_cast<float>(i / 20), 1.0f, 0.05f});
  RewardParts p{};
  // The estimate is the truth moved rigidly (an old drift): the aligned window has no error.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  for (int f = 0; f < 25; ++f) {
    const Eigen::Vector3d pt(0.5 * f, 0.1 * std::sin(f * 0.3), 1.0);
    const aware::sim::StampedPose t{0.1 * f, pt, Eigen::Quaterniond::Identity()};
    const aware::sim::StampedPose e{0.1 * f, q * pt + Eigen::Vector3d(3, -2, 0.5), q};
    p = rt.frame(true, t, e, false, f == 0 ? &truth_scan : nullptr, f == 0 ? &scan : nullptr, 0.1, 0.7);
    if (f == 0) CHECK(p.exp == Approx(1.0));  // every voxel is new
  }
  CHECK(p.rte_m < 1e-9);
  CHECK(p.acc == Approx(1.0));
  CHECK(p.smooth == Approx(1.0));  // constant yaw rate
  // The same scan again: nothing new.
  p = rt.frame(false, {}, {}, false, &truth_scan, &scan, 0.1, 0.7);
  CHECK(p.exp == Approx(0.0));
  // Jitter of the estimate: the aligned error shows, and r_acc = exp(-300 RTE).
  RewardTracker noisy(paper);
  for (int f = 0; f < 25; ++f) {
    const Eigen::Vector3d pt(0.5 * f, 0.0, 1.0);
    const aware::sim::StampedPose t{0.1 * f, pt, Eigen::Quaterniond::Identity()};
    const aware::sim::StampedPose e{0.1 * f, pt + Eigen::Vector3d(0, 0.01 * (f % 2 ? 1 : -1), 0), t.q_world_body};
    p = noisy.frame(true, t, e, false, nullptr, nullptr, 0.1, f % 2 ? 1.0 : -1.0);
  }
  CHECK(p.rte_m == Approx(0.01).epsilon(0.05));
  CHECK(p.acc == Approx(std::exp(-300.0 * p.rte_m)));
  CHECK(p.smooth == Approx(std::exp(-1.0)));  // yaw rate +-1: variance 1
  // Divergence: the accuracy term of a lost estimate (exp(-300), nothing).
  p = noisy.frame(false, {}, {}, true, nullptr, nullptr, 0.1, 0.0);
  CHECK(p.acc < 1e-100);
}

TEST_CASE("r_exp: new voxels over all observed so far (the paper's N_total), or over this scan's", "[train]") {
  std::vector<aware::sim::StampedPose> truth_scan{{0.0, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()},
                                                  {0.1, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()}};
  std::vector<aware::sim::LidarPoint> a, b;  // 20 x 20 voxels each; b shifted by half: 200 of its 400 new
  for (int i = 0; i < 400; ++i) a.push_back({static_cast<float>(i % 20), static_cast<float>(i / 20), 1.0f, 0.05f});
  for (int i = 0; i < 400; ++i) b.push_back({static_cast<float>(i % 20 + 10), static_cast<float>(i / 20), 1.0f, 0.05f});
  for (const bool per_scan : {false, true}) {
    RewardConfig c;
    c.point_stride = 1;
    c.exp_per_scan = per_scan;
    RewardTracker r(c);
    CHECK(r.frame(false, {}, {}, false, &truth_scan, &a, 0.1, 0.0).exp == Approx(1.0));
    const double e = r.frame(false, {}, {}, false, &truth_scan, &b, 0.1, 0.0).exp;
    CHECK(e == Approx(per_scan ? std::sqrt(200.0 / 400.0) : std::sqrt(200.0 / 600.0)));
  }
}

TEST_CASE("The default accuracy kernel: -log10(RTE / 1 cm) over 5 s, bounded, a lost estimate the worst", "[train]") {
  const RewardConfig c;
  CHECK(c.rte_kernel == RteKernel::kLog);
  CHECK(c.rte_window_frames == 50);
  CHECK(acc_kernel(c, 0.01) == Approx(0.0).margin(1e-12));
  CHECK(acc_kernel(c, 0.1) == Approx(-1.0));
  CHECK(acc_kernel(c, 0.001) == Approx(1.0));
  CHECK(acc_kernel(c, 1e-9) == 2.0);   // clipped: a perfect window is not worth more than 0.1 mm
  CHECK(acc_kernel(c, 50.0) == -2.0);  // nor a runaway less than 1 m
  // Doubling the drift costs the same at any size (what makes it rank 1 cm and 10 m flights alike).
  CHECK(acc_kernel(c, 0.02) - acc_kernel(c, 0.04) == Approx(acc_kernel(c, 0.2) - acc_kernel(c, 0.4)));
  RewardTracker r(c);
  const RewardParts lost = r.frame(false, {}, {}, true, nullptr, nullptr, 0.1, 0.0);
  CHECK(lost.acc == -2.0);
}

TEST_CASE("PPO learns a contextual bandit: the mean action moves to the best one", "[train]") {
  // One-step episodes: state s in [-1, 1]^3, best action a*(s) = (0.6 s0, -0.4), reward
  // -|a - a*|^2. The policy starts at a = 0 (error about 0.26).
  std::mt19937 rng(11);
  ActorCritic<float> net;
  NetDims d = tiny_dims();
  d.hidden = {32, 32, 16};
  net.init(d, -1.0f, rng);
  Adam<float> opt;
  opt.init(net.params());
  PpoConfig cfg;
  cfg.n_steps = 256;
  cfg.batch = 64;
  cfg.epochs = 8;
  cfg.target_kl = 0.0;  // no early stop: the test is about the gradient's direction
  const int N = cfg.n_steps;
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> g(0.0f, 1.0f);
  auto best = [](float s0) { return std::array<float, 2>{0.6f * s0, -0.4f}; };
  auto mean_error = [&](int n) {
    Mat<float> pano = Mat<float>::Zero(d.pano, n), state(d.state, n), mean, value;
    for (Eigen::Index i = 0; i < state.size(); ++i) state.data()[i] = u(rng);
    net.forward(pano, state, &mean, &value);
    double e = 0;
    for (int i = 0; i < n; ++i) {
      const auto b = best(state(0, i));
      e += std::hypot(mean(0, i) - b[0], mean(1, i) - b[1]);
    }
    return e / n;
  };
  const double before = mean_error(500);
  for (int it = 0; it < 40; ++it) {
    Mat<float> pano = Mat<float>::Zero(d.pano, N), state(d.state, N), action(d.actions, N), mean, value;
    for (Eigen::Index i = 0; i < state.size(); ++i) state.data()[i] = u(rng);
    net.forward(pano, state, &mean, &value);
    Vec<float> logp(N), adv(N), ret(N), val(N);
    std::vector<float> r(N), v(N), a(N), rt(N);
    std::vector<std::uint8_t> done(N, 1);
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < d.actions; ++j) action(j, i) = mean(j, i) + std::exp(net.log_std(j)) * g(rng);
      logp(i) = gaussian_log_prob<float>(action.col(i), mean.col(i), net.log_std);
      const auto b = best(state(0, i));
      r[i] = -(std::pow(action(0, i) - b[0], 2.0f) + std::pow(action(1, i) - b[1], 2.0f));
      v[i] = value(0, i);
    }
    gae(r.data(), v.data(), done.data(), N, 0.0f, cfg.gamma, cfg.gae_lambda, a.data(), rt.data());
    for (int i = 0; i < N; ++i) {
      adv(i) = a[i];
      ret(i) = rt[i];
      val(i) = v[i];
    }
    ppo_update(net, opt, pano, state, action, logp, adv, ret, val, cfg, 1e-3, rng);
  }
  const double after = mean_error(500);
  INFO("mean action error before " << before << " after " << after);
  CHECK(before > 0.2);
  CHECK(after < before / 3.0);
}

TEST_CASE("Adam and gradient clipping", "[train]") {
  // Adam on f(w) = |w - c|^2 reaches c; the clip scales a gradient to the given norm.
  Vec<double> w = Vec<double>::Zero(3), gw(3), c(3);
  c << 1.0, -2.0, 0.5;
  std::vector<ParamRef<double>> p{{w.data(), gw.data(), 3}};
  Adam<double> opt;
  opt.init(p);
  for (int i = 0; i < 3000; ++i) {
    gw = 2.0 * (w - c);
    opt.step(p, 0.01);
  }
  CHECK((w - c).norm() < 1e-3);
  gw << 3.0, 4.0, 0.0;
  CHECK(clip_grad_norm(p, 0.5) == Approx(5.0));
  CHECK(gw.norm() == Approx(0.5));
}

TEST_CASE("The learning rate depends on the steps done only: a resumed run does not re-base its schedule", "[train]") {
  PpoConfig c;
  c.lr_start = 3e-4;  // the paper's: 3e-4 -> 1e-4 over 3e6 steps
  c.lr_end = 1e-4;
  CHECK(learning_rate(c, 0.0) == Approx(3e-4));
  CHECK(learning_rate(c, 1.5e6) == Approx(2e-4));
  CHECK(learning_rate(c, 3e6) == Approx(1e-4));
  CHECK(learning_rate(c, 9e6) == Approx(1e-4));  // past the decay: the end value
  c.lr_decay_steps = 0.0;  // no decay: the end value throughout
  CHECK(learning_rate(c, 0.0) == Approx(1e-4));
}

TEST_CASE("An episode cut by the time limit bootstraps its last counted step with the value of the state it led to",
          "[train]") {
  // Three acts of one episode: transitions 0 and 1 counted, 2 pending (state s_2, V(s_2) = 5).
  float value[4] = {1.0f, 2.0f, 5.0f, 0.0f}, bootstrap[4] = {0, 0, 0, 0};
  std::uint8_t done[4] = {0, 0, 0, 0};
  int steps = 2;
  CHECK(close_episode(false, 2, &steps, value, bootstrap, done) == 0);
  CHECK(steps == 2);  // the pending transition is not counted
  CHECK(done[1] == 1);
  CHECK(bootstrap[1] == 5.0f);  // V(s_2), not V(s_1) = 2
  // Through GAE (rewards with the bootstrap folded in, as the trainer does): the return of step 1
  // is r_1 + gamma V(s_2).
  const double gamma = 0.9;
  float rew[2] = {1.0f, static_cast<float>(1.0 + gamma * bootstrap[1])}, adv[2], ret[2];
  gae(rew, value, done, 2, 0.0f, gamma, 0.95, adv, ret);
  CHECK(ret[1] == Approx(1.0 + gamma * 5.0));
  CHECK(ret[0] == Approx(1.0 + gamma * (0.05 * value[1] + 0.95 * ret[1])));

  SECTION("a termination counts the last transition with no future") {
    int n = 2;
    float b[4] = {0, 0, 0, 0};
    std::uint8_t d[4] = {0, 0, 0, 0};
    CHECK(close_episode(true, 2, &n, value, b, d) == 1);
    CHECK(n == 3);
    CHECK(d[2] == 1);
    CHECK(b[2] == 0.0f);
    CHECK(d[1] == 0);
  }
  SECTION("right after a rollout boundary the step before is the previous rollout's, already bootstrapped") {
    int n = 0;
    float b[4] = {0, 0, 0, 0};
    std::uint8_t d[4] = {0, 0, 0, 0};
    CHECK(close_episode(false, 7, &n, value, b, d) == 0);
    CHECK(n == 0);
    CHECK((d[0] | d[1] | d[2] | d[3]) == 0);
  }
  SECTION("an episode of one act leaves the transition before it (another episode's) alone") {
    int n = 2;
    float b[4] = {0, 0, 0, 0};
    std::uint8_t d[4] = {0, 1, 0, 0};
    CHECK(close_episode(false, 0, &n, value, b, d) == 0);
    CHECK(b[1] == 0.0f);
  }
}

TEST_CASE("Training draws every family, the ones where the weight matters more often", "[train]") {
  double lowest = 1e9;
  for (const auto& s : aware::sim::scene_names()) {
    const double w = default_scene_weight(s);
    CHECK(w >= 1.0);
    lowest = std::min(lowest, w);
  }
  CHECK(lowest == 1.0);  // spine: every static weight flies it alike
  CHECK(default_scene_weight("building") > 2.0 * default_scene_weight("spine"));
  CHECK(default_scene_weight("map:/some/map.pcd") == 1.0);
}

TEST_CASE("Behaviour cloning: its gradient matches finite differences and the clone reaches the oracle", "[train]") {
  std::mt19937 rng(3);
  ActorCritic<double> net;
  net.init(tiny_dims(), -1.0, rng);
  for (auto& p : net.params()) {  // non-zero biases: no ReLU sits exactly on its kink
    std::normal_distribution<double> g(0.0, 0.05);
    for (Eigen::Index i = 0; i < p.size; ++i) p.value[i] += g(rng);
  }
  MiniBatch m = random_batch(net, 32, rng);
  // The oracle: a fixed function of the state (as the rule is), pre-squash.
  for (int i = 0; i < 32; ++i) {
    m.action(0, i) = 0.8 * m.state(0, i) - 0.3;
    m.action(1, i) = std::atanh(0.9) * (m.state(1, i) > 0.0 ? 1.0 : -1.0);
  }
  const auto bc_loss = [&] {
    UpdateStats st;
    net.zero_grad();
    return bc_loss_and_grad(net, m.pano, m.state, m.action, m.ret, 0.6, &st);
  };
  (void)bc_loss();
  auto params = net.params();
  std::vector<std::vector<double>> analytic;
  for (auto& p : params) analytic.emplace_back(p.grad, p.grad + p.size);
  int checked = 0;
  for (std::size_t b = 0; b + 1 < params.size(); ++b) {  // every block but log_std (no gradient)
    for (Eigen::Index i = 0; i < params[b].size; i += std::max<Eigen::Index>(1, params[b].size / 5)) {
      double& w = params[b].value[i];
      const double w0 = w, h = 1e-6;
      w = w0 + h;
      const double lp = bc_loss();
      w = w0 - h;
      const double lm = bc_loss();
      w = w0;
      CHECK(analytic[b][static_cast<std::size_t>(i)] == Approx((lp - lm) / (2 * h)).margin(1e-6).epsilon(1e-4));
      ++checked;
    }
  }
  CHECK(checked > 30);
  CHECK(analytic.back()[0] == 0.0);
  // Fitted with the update the trainer runs (clone = true), the actions approach the oracle's.
  Adam<double> opt;
  opt.init(net.params());
  PpoConfig cfg;
  cfg.batch = 32;
  cfg.epochs = 1;
  const double before = bc_loss();
  UpdateStats last;
  for (int k = 0; k < 400; ++k)
    last = ppo_update(net, opt, m.pano, m.state, m.action, m.old_logp, m.adv, m.ret, m.ret, cfg, 3e-3, rng, true);
  const double after = bc_loss();
  INFO("before " << before << " after " << after);
  CHECK(after < 0.05 * before);
  CHECK(last.pg_loss < 0.05);  // the imitation error
}

TEST_CASE("The warm start's oracle is the rule's schedule, read back from the encoded state", "[train]") {
  namespace pol = aware::tasks::policy;
  const pol::StateEncoding enc{};
  std::vector<float> pano(pol::kPanoInputs, 5.0f);
  struct Case {
    bool known;
    double info, j_current, j_best, unknown;
  };
  for (const Case& k : {Case{true, 40.0, 100.0, 90.0, 0.0}, Case{true, 90.0, 100.0, 90.0, 0.1},
                        Case{true, 500.0, 100.0, 90.0, 0.0}, Case{true, 90.0, 100.0, 20.0, 0.0},
                        Case{true, 90.0, 100.0, 20.0, 0.8}, Case{false, 0.0, 100.0, 90.0, 0.0}}) {
    pol::PolicyObservation o;
    o.pano_low_range_m = pano.data();
    o.c_obs.fill(k.j_current);
    o.c_obs_valid = true;
    o.unknown_cobs.fill(k.unknown);
    o.j_best = k.j_best;
    o.best_yaw_body_rad = 1.0;
    o.information_known = k.known;
    o.position_info_min = k.info;
    pol::PolicyInput in;
    std::uint64_t bad = 0;
    REQUIRE(pol::encode_state(enc, o, &in, &bad) == aware::Status::kOk);
    aware::tasks::WeightRuleInput r;
    r.information_known = k.known;
    r.position_info_min = k.info;
    r.sweep_valid = true;
    r.j_current = k.j_current;
    r.j_best = k.j_best;
    r.unknown_current = k.unknown;
    INFO("info " << k.info << " gain " << k.j_current / k.j_best << " unknown " << k.unknown);
    CHECK(rule_lambda_from_state(in, enc) ==
          Approx(aware::tasks::WeightRule::schedule(aware::tasks::WeightRuleConfig{}, r)).epsilon(1e-4));
  }
}
