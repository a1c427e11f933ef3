// Proximal Policy Optimization (Schulman et al. 2017) as the paper trains the policy (section
// "Training Implementation"): clipped surrogate, generalised advantage estimation, a value loss,
// an entropy bonus, Adam with a linearly decaying learning rate, a KL limit that ends the epochs
// early, and rewards scaled online by the standard deviation of the discounted return (Welford).
// The defaults are the paper's hyperparameters; the loss and its gradient follow the usual
// Gaussian-policy PPO (as Stable-Baselines3 computes it), on a squashed Gaussian: the rollout keeps
// the pre-squash sample u and the environment flies tanh(u). The log-probability of the flown action
// is log N(u) - sum log(1 - tanh(u)^2); the correction depends on u alone, so it cancels in PPO's
// ratio and the ratio is computed on u. No clipping after sampling: every flown action is one the
// network's distribution gave, and the deterministic action tanh(mean) lies inside what it trained
// on (a clipped Gaussian drifted its mean past the bound, where tanh saturated and the gradient
// vanished).
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "tools/train/nn.hpp"

namespace aware::tools::train {

struct PpoConfig {
  int n_steps = 1024;       // rollout steps per update (all environments together)
  int batch = 512;          // minibatch size
  int epochs = 8;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip = 0.2;
  double target_kl = 0.01;  // epochs stop once the approximate KL exceeds 1.5 x this
  double vf_coef = 0.6;
  double ent_coef = 1e-4;
  // Linear in the steps done, from lr_start to lr_end over lr_decay_steps (the paper's whole run),
  // then lr_end: a function of the steps alone, so a resumed run with a new --steps goes on where
  // its schedule was instead of re-basing it on the new total.
  // Below the paper's 3e-4 -> 1e-4: after the warm start the actor's output is an undamped
  // pre-squash mean, and at 3e-4 one minibatch's step already passed the KL limit (README).
  double lr_start = 1e-4, lr_end = 5e-5;
  double lr_decay_steps = 3e6;
  double max_grad_norm = 0.5;
  double log_std_init = -1.0;  // exploration: sigma = 0.37 in pre-squash units
  // A quadratic penalty on pre-squash means beyond +-mean_bound (tanh(3) = 0.995): past it the
  // flown actions no longer differ, so nothing else would pull a drifting mean back.
  double mean_bound = 3.0;
  double mean_bound_coef = 0.01;
};

// The penalty above for one minibatch: adds its gradient into dmean (scaled by inv_b), returns it.
template <typename S>
double mean_bound_penalty(const Mat<S>& mean, double bound, double coef, S inv_b, Mat<S>* dmean) {
  double pen = 0.0;
  for (Eigen::Index i = 0; i < mean.cols(); ++i)
    for (Eigen::Index j = 0; j < mean.rows(); ++j) {
      const S m = mean(j, i), over = std::abs(m) - S(bound);
      if (over <= S(0)) continue;
      pen += coef * static_cast<double>(over * over);
      (*dmean)(j, i) += S(2 * coef) * over * (m > S(0) ? S(1) : S(-1)) * inv_b;
    }
  return pen * static_cast<double>(inv_b);
}

inline double learning_rate(const PpoConfig& c, double steps_done) {
  const double frac = c.lr_decay_steps > 0.0 ? std::min(1.0, std::max(0.0, steps_done / c.lr_decay_steps)) : 1.0;
  return c.lr_start + (c.lr_end - c.lr_start) * frac;
}

struct UpdateStats {
  double pg_loss = 0.0, v_loss = 0.0, entropy = 0.0, approx_kl = 0.0, clip_frac = 0.0;
  double explained_var = 0.0, grad_norm = 0.0;
  int epochs_run = 0, minibatches = 0;
  bool kl_stop = false;
};

// Generalised advantage estimation over one environment's consecutive steps. done[t]: step t
// ended its episode (no bootstrap through it); last_value: V of the state after the last step.
void gae(const float* reward, const float* value, const std::uint8_t* done, int steps, float last_value, double gamma,
         double lambda, float* advantage, float* ret);

// Running mean and variance (Welford, merged batch-wise as Chan et al.).
class RunningMeanStd {
 public:
  void update(double x);
  double mean() const { return mean_; }
  double var() const { return count_ > 1 ? m2_ / count_ : 1.0; }
  double count() const { return count_; }
  void set(double mean, double m2, double count) {
    mean_ = mean;
    m2_ = m2;
    count_ = count;
  }
  double m2() const { return m2_; }

 private:
  double mean_ = 0.0, m2_ = 0.0, count_ = 0.0;
};

// Rewards divided by the running standard deviation of the discounted return (one return per
// environment, shared statistics), clipped to +-clip.
class RewardScaler {
 public:
  explicit RewardScaler(int envs = 1, double gamma = 0.99, double clip = 10.0)
      : ret_(static_cast<std::size_t>(envs), 0.0), gamma_(gamma), clip_(clip) {}
  double scale(int env, double r, bool done);
  RunningMeanStd& stats() { return rms_; }

 private:
  std::vector<double> ret_;
  RunningMeanStd rms_;
  double gamma_, clip_;
};

template <typename S>
S gaussian_log_prob(const Vec<S>& a, const Vec<S>& mean, const Vec<S>& log_std) {
  const S half_log_2pi = S(0.5 * std::log(2.0 * 3.14159265358979323846));
  S lp = 0;
  for (Eigen::Index j = 0; j < a.size(); ++j) {
    const S z = (a(j) - mean(j)) / std::exp(log_std(j));
    lp += -S(0.5) * z * z - log_std(j) - half_log_2pi;
  }
  return lp;
}

// The PPO loss of one minibatch and its gradient (accumulated into the network's gradients;
// zero them first). `adv` is already normalised. Fills the loss parts in *st (added).
template <typename S>
double ppo_loss_and_grad(ActorCritic<S>& net, const Mat<S>& pano, const Mat<S>& state, const Mat<S>& action,
                         const Vec<S>& old_logp, const Vec<S>& adv, const Vec<S>& ret, const PpoConfig& cfg,
                         UpdateStats* st) {
  Mat<S> mean, value;
  net.forward(pano, state, &mean, &value);
  const Eigen::Index B = pano.cols(), A = mean.rows();
  const S inv_b = S(1) / static_cast<S>(B);
  const S half_log_2pi = S(0.5 * std::log(2.0 * 3.14159265358979323846));
  const Vec<S> std_dev = net.log_std.array().exp().matrix();
  Mat<S> dmean(A, B), dvalue(1, B);
  double pg = 0.0, vl = 0.0, kl = 0.0, clipped = 0.0;
  for (Eigen::Index i = 0; i < B; ++i) {
    S lp = 0;
    for (Eigen::Index j = 0; j < A; ++j) {
      const S z = (action(j, i) - mean(j, i)) / std_dev(j);
      lp += -S(0.5) * z * z - net.log_std(j) - half_log_2pi;
    }
    const S log_ratio = lp - old_logp(i);
    const S ratio = std::exp(log_ratio);
    const S a = adv(i);
    const S unclipped = ratio * a;
    const S clipped_ratio = std::clamp(ratio, S(1 - cfg.clip), S(1 + cfg.clip));
    const bool use_unclipped = unclipped <= clipped_ratio * a;  // min(r A, clip(r) A)
    pg += -static_cast<double>(std::min(unclipped, clipped_ratio * a));
    kl += static_cast<double>((ratio - 1) - log_ratio);
    clipped += std::abs(static_cast<double>(ratio) - 1.0) > cfg.clip ? 1.0 : 0.0;
    // d(-min)/d logp: -r A where the unclipped term is the minimum, else 0 (its clip is flat).
    const S dlogp = use_unclipped ? -unclipped * inv_b : S(0);
    for (Eigen::Index j = 0; j < A; ++j) {
      const S z = (action(j, i) - mean(j, i)) / std_dev(j);
      dmean(j, i) = dlogp * z / std_dev(j);
      net.dlog_std(j) += dlogp * (z * z - S(1));
    }
    const S e = value(0, i) - ret(i);
    vl += static_cast<double>(e * e);
    dvalue(0, i) = S(cfg.vf_coef) * S(2) * e * inv_b;
  }
  const double pen = mean_bound_penalty(mean, cfg.mean_bound, cfg.mean_bound_coef, inv_b, &dmean);
  // Entropy of the diagonal Gaussian: sum(log_std) + A (0.5 + 0.5 log 2 pi); its loss is -H.
  const double entropy = static_cast<double>(net.log_std.sum()) + static_cast<double>(A) * (0.5 + static_cast<double>(half_log_2pi));
  net.dlog_std.array() -= S(cfg.ent_coef);
  net.backward(dmean, dvalue);
  pg /= static_cast<double>(B);
  vl /= static_cast<double>(B);
  st->pg_loss += pg;
  st->v_loss += vl;
  st->entropy += entropy;
  st->approx_kl += kl / static_cast<double>(B);
  st->clip_frac += clipped / static_cast<double>(B);
  return pg + cfg.vf_coef * vl - cfg.ent_coef * entropy + pen;
}

// Behaviour cloning (the warm start, paper's "action priors"): the squared error of the pre-squash
// mean against the oracle's pre-squash action, plus the value loss on the oracle's returns, so PPO
// starts from the oracle's behaviour with a critic that knows what it earns.
template <typename S>
double bc_loss_and_grad(ActorCritic<S>& net, const Mat<S>& pano, const Mat<S>& state, const Mat<S>& target,
                        const Vec<S>& ret, double vf_coef, UpdateStats* st) {
  Mat<S> mean, value;
  net.forward(pano, state, &mean, &value);
  const S inv_b = S(1) / static_cast<S>(pano.cols());
  const Mat<S> e = mean - target;
  const Mat<S> dmean = S(2) * inv_b * e;
  const Mat<S> ev = value - ret.transpose();
  const Mat<S> dvalue = S(2 * vf_coef) * inv_b * ev;
  net.backward(dmean, dvalue);
  const double pl = static_cast<double>(e.squaredNorm() * inv_b), vl = static_cast<double>(ev.squaredNorm() * inv_b);
  st->pg_loss += pl;  // the imitation error, in the policy-loss column
  st->v_loss += vl;
  return pl + vf_coef * vl;
}

// The approximate KL of a minibatch under the current network (no gradient).
template <typename S>
double approx_kl(ActorCritic<S>& net, const Mat<S>& pano, const Mat<S>& state, const Mat<S>& action,
                 const Vec<S>& old_logp) {
  Mat<S> mean, value;
  net.forward(pano, state, &mean, &value);
  double kl = 0.0;
  for (Eigen::Index i = 0; i < pano.cols(); ++i) {
    const S lr = gaussian_log_prob<S>(action.col(i), mean.col(i), net.log_std) - old_logp(i);
    kl += static_cast<double>((std::exp(lr) - 1) - lr);
  }
  return kl / static_cast<double>(pano.cols());
}

// One PPO update on a rollout (columns are transitions), or with `clone` one behaviour-cloning
// update on the same minibatches (no KL limit). Returns the averaged statistics.
template <typename S>
UpdateStats ppo_update(ActorCritic<S>& net, Adam<S>& opt, const Mat<S>& pano, const Mat<S>& state,
                       const Mat<S>& action, const Vec<S>& old_logp, const Vec<S>& adv_raw, const Vec<S>& ret,
                       const Vec<S>& old_value, const PpoConfig& cfg, double lr, std::mt19937& rng,
                       bool clone = false) {
  UpdateStats st;
  const int n = static_cast<int>(pano.cols());
  const int b = std::min(cfg.batch, n);
  std::vector<int> idx(static_cast<std::size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  auto params = net.params();
  Mat<S> mp(pano.rows(), b), ms(state.rows(), b), ma(action.rows(), b);
  Vec<S> mlp(b), madv(b), mret(b);
  double gn = 0.0;
  for (int epoch = 0; epoch < cfg.epochs && !st.kl_stop; ++epoch) {
    std::shuffle(idx.begin(), idx.end(), rng);
    for (int start = 0; start + b <= n; start += b) {
      for (int k = 0; k < b; ++k) {
        const int i = idx[static_cast<std::size_t>(start + k)];
        mp.col(k) = pano.col(i);
        ms.col(k) = state.col(i);
        ma.col(k) = action.col(i);
        mlp(k) = old_logp(i);
        madv(k) = adv_raw(i);
        mret(k) = ret(i);
      }
      // Advantages normalised per minibatch.
      const S mu = madv.mean();
      const S sd = std::sqrt((madv.array() - mu).square().mean());
      madv = ((madv.array() - mu) / (sd + S(1e-8))).matrix();
      net.zero_grad();
      UpdateStats part;
      if (clone) {
        bc_loss_and_grad(net, mp, ms, ma, mret, cfg.vf_coef, &part);  // `action` holds the oracle's targets
      } else {
        ppo_loss_and_grad(net, mp, ms, ma, mlp, madv, mret, cfg, &part);
      }
      // The KL limit: stop before stepping on a minibatch that already went too far.
      if (cfg.target_kl > 0.0 && part.approx_kl > 1.5 * cfg.target_kl) {
        st.kl_stop = true;
        break;
      }
      gn += clip_grad_norm(params, cfg.max_grad_norm);
      opt.step(params, lr);
      st.pg_loss += part.pg_loss;
      st.v_loss += part.v_loss;
      st.entropy += part.entropy;
      st.approx_kl += part.approx_kl;
      st.clip_frac += part.clip_frac;
      ++st.minibatches;
    }
    ++st.epochs_run;
  }
  if (st.minibatches > 0) {
    const double k = 1.0 / st.minibatches;
    st.pg_loss *= k;
    st.v_loss *= k;
    st.entropy *= k;
    st.approx_kl *= k;
    st.clip_frac *= k;
    st.grad_norm = gn * k;
  }
  // Explained variance of the rollout's values (before the update) for its returns.
  const double rm = static_cast<double>(ret.mean());
  const double var_ret = (ret.array().template cast<double>() - rm).square().mean();
  const double var_res = (ret - old_value).template cast<double>().array().square().mean() -
                         std::pow(static_cast<double>((ret - old_value).mean()), 2.0);
  st.explained_var = var_ret > 0.0 ? 1.0 - var_res / var_ret : 0.0;
  return st;
}

}  // namespace aware::tools::train
