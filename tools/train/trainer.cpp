#include "tools/train/trainer.hpp"
#include "tools/train/rollout.hpp"

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <new>
#include <numeric>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "tools/sil/flight.hpp"
#include "models/vehicle.hpp"
#include "tasks/mpc/mpc.hpp"
#include "tasks/policy/mlp.hpp"
#include "tasks/policy/state_encoding.hpp"
#include "tasks/policy/weight_rule.hpp"
#include "tools/quantize/states_io.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/scenes.hpp"

#ifdef EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>
#endif

namespace aware::tools::train {
namespace {

namespace pol = tasks::policy;
static_assert(NetDims{}.state == pol::kStateInputs, "the trainer's network and the flight network's state differ");


// The pre-squash actions that fly the default weights with this lambda_obs.
std::array<float, pol::kActions> oracle_u(double lambda_obs, const pol::ActionMap& m) {
  models::MpcWeights w{};
  w.lambda_obs = lambda_obs;
  const auto a = tasks::actions_from_weights(w, m.w_min, m.w_max, m.log_scale);
  std::array<float, pol::kActions> u{};
  for (int j = 0; j < pol::kActions; ++j) u[static_cast<std::size_t>(j)] = static_cast<float>(std::atanh(std::clamp(a[static_cast<std::size_t>(j)], -0.995, 0.995)));
  return u;
}

// Training runs the float network inside the executive's cycle: Eigen's heap is allowed for the
// scope of this guard only.
struct HeapAllowed {
#ifdef EIGEN_RUNTIME_NO_MALLOC
  HeapAllowed() { Eigen::internal::set_is_malloc_allowed(true); }
  ~HeapAllowed() { Eigen::internal::set_is_malloc_allowed(false); }
#endif
};

// The actor-critic on one encoded state.
void forward_one(ActorCritic<float>& net, const pol::PolicyInput& in, Mat<float>* mean, Mat<float>* value) {
  const Mat<float> pano = Eigen::Map<const Mat<float>>(in.pano.data(), pol::kPanoInputs, 1);
  const Mat<float> state = Eigen::Map<const Mat<float>>(in.state.data(), pol::kStateInputs, 1);
  net.forward(pano, state, mean, value);
}

// One flown frame's reward (tools/train/reward.hpp).
RewardParts frame_reward(RewardTracker* reward, const TrainConfig& cfg, const sil::SilFrameSample& s) {
  return reward->frame(s.have_estimate, s.truth, s.est, s.diverged, &s.frame->truth, &s.frame->scan,
                       1.0 / cfg.sensor.rate_hz, s.yaw_rate_rad_s);
}

constexpr int kMaxEpisodes = 64;  // per worker and rollout

struct EpisodeRecord {
  std::int32_t scene = 0;
  std::int32_t steps = 0;
  std::uint64_t seed = 0;
  double ret = 0.0;  // raw reward, summed
  double ape_rmse_m = 0.0, lambda_obs_mean = 0.0, yaw_rate_abs_mean = 0.0, path_m = 0.0;
  double start_along_m = 0.0;
  std::int32_t collisions = 0;
  std::int32_t diverged = 0;
};

// What a worker reports with its rollout share (plain data in shared memory).
struct SegHeader {
  std::int32_t clone = 0;  // set by the trainer: this rollout flies the oracle (warm start)
  std::int32_t steps = 0;
  float last_value = 0.0f;
  std::int32_t episodes = 0;
  std::int32_t calib = 0;
  std::int64_t frames = 0;
  double sum_acc = 0.0, sum_exp = 0.0, sum_smooth = 0.0, sum_rte = 0.0;
  std::int32_t failed_flights = 0;
  char last_error[200] = {};
  EpisodeRecord ep[kMaxEpisodes];
};

std::size_t align64(std::size_t n) { return (n + 63) / 64 * 64; }

// One worker's share of the shared memory.
struct Segment {
  SegHeader* h = nullptr;
  float *pano = nullptr, *state = nullptr, *action = nullptr, *logp = nullptr, *value = nullptr, *reward = nullptr,
        *bootstrap = nullptr, *calib_pano = nullptr, *calib_state = nullptr;
  std::uint8_t* done = nullptr;
};

struct Layout {
  int steps = 0, calib = 0;
  std::size_t params_bytes = 0, segment_bytes = 0, total = 0;
  std::size_t off[11] = {};
  void plan(std::size_t params, int T, int C) {
    steps = T;
    calib = C;
    params_bytes = align64(params * sizeof(float));
    const std::size_t sizes[11] = {sizeof(SegHeader),
                                   sizeof(float) * static_cast<std::size_t>(T) * pol::kPanoInputs,
                                   sizeof(float) * static_cast<std::size_t>(T) * pol::kStateInputs,
                                   sizeof(float) * static_cast<std::size_t>(T) * pol::kActions,
                                   sizeof(float) * static_cast<std::size_t>(T),
                                   sizeof(float) * static_cast<std::size_t>(T),
                                   sizeof(float) * static_cast<std::size_t>(T),
                                   sizeof(float) * static_cast<std::size_t>(T),
                                   static_cast<std::size_t>(T),
                                   sizeof(float) * static_cast<std::size_t>(C) * pol::kPanoInputs,
                                   sizeof(float) * static_cast<std::size_t>(C) * pol::kStateInputs};
    std::size_t o = 0;
    for (int i = 0; i < 11; ++i) {
      off[i] = o;
      o += align64(sizes[i]);
    }
    segment_bytes = o;
  }
  Segment segment(std::uint8_t* base, int k) const {
    std::uint8_t* s = base + params_bytes + segment_bytes * static_cast<std::size_t>(k);
    Segment g;
    g.h = reinterpret_cast<SegHeader*>(s + off[0]);
    g.pano = reinterpret_cast<float*>(s + off[1]);
    g.state = reinterpret_cast<float*>(s + off[2]);
    g.action = reinterpret_cast<float*>(s + off[3]);
    g.logp = reinterpret_cast<float*>(s + off[4]);
    g.value = reinterpret_cast<float*>(s + off[5]);
    g.reward = reinterpret_cast<float*>(s + off[6]);
    g.bootstrap = reinterpret_cast<float*>(s + off[7]);
    g.done = s + off[8];
    g.calib_pano = reinterpret_cast<float*>(s + off[9]);
    g.calib_state = reinterpret_cast<float*>(s + off[10]);
    return g;
  }
};

double json_number(const std::string& text, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const auto p = text.find(k);
  if (p == std::string::npos) return NAN;
  const char* s = text.c_str() + p + k.size();
  if (std::strncmp(s, "true", 4) == 0) return 1.0;
  if (std::strncmp(s, "false", 5) == 0) return 0.0;
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  return end == s ? NAN : v;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<double> scene_weights(const TrainConfig& cfg, const std::vector<std::string>& scenes) {
  if (!cfg.scene_weights.empty()) return cfg.scene_weights;
  std::vector<double> w;
  for (const auto& s : scenes) w.push_back(default_scene_weight(s));
  return w;
}

// The worker: flies episodes and acts with its copy of the network.
class Worker final : public sil::SilHooks {
 public:
  Worker(const TrainConfig& cfg, const std::vector<std::string>& scenes, const std::vector<std::string>& path_files,
         const std::vector<double>& start_max_m, const Layout& lay, std::uint8_t* shm, int k, int up_fd, int down_fd, std::uint64_t steps_done)
      : cfg_(cfg), scenes_(scenes), path_files_(path_files), start_max_m_(start_max_m), weights_(scene_weights(cfg, scenes)), lay_(lay), shm_(shm), k_(k), up_(up_fd), down_(down_fd), reward_(cfg.reward) {
    // A resumed run draws new episodes, not the first run's again.
    std::seed_seq seq{static_cast<std::uint32_t>(cfg.seed), static_cast<std::uint32_t>(cfg.seed >> 32),
                      static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(steps_done),
                      static_cast<std::uint32_t>(steps_done >> 32)};
    rng_.seed(seq);
    seg_ = lay.segment(shm, k);
    std::string why;
    randomize_ = cfg.randomize != "off" && sim::load_realism(cfg.randomize, &range_, &why);  // checked by run_training
    std::mt19937 init_rng(1);
    net_.init(NetDims{}, static_cast<float>(cfg.ppo.log_std_init), init_rng);
    net_.unflatten(reinterpret_cast<const float*>(shm_));
  }

  [[noreturn]] void run() {
    const std::string dir = cfg_.out_dir + "/workers/env" + std::to_string(k_);
    std::discrete_distribution<std::size_t> pick_scene(weights_.begin(), weights_.end());
    std::uniform_int_distribution<int> pick_seed(0, std::max(0, cfg_.scene_seeds - 1));
    for (;;) {
      const std::size_t si = pick_scene(rng_);
      scene_index_ = si;
      const std::uint64_t seed = cfg_.scene_seed_base + static_cast<std::uint64_t>(pick_seed(rng_));
      sil::SilConfig sc;
      sc.scene = scenes_[si];
      sc.path_file = path_files_[si];
      sc.method = "aware";
      sc.seed = seed;
      sc.duration_s = cfg_.episode_s;
      if (cfg_.random_start) sc.start_along_m = std::uniform_real_distribution<double>(0.0, start_max_m_[si])(rng_);
      start_along_m_ = sc.start_along_m;
      sc.out_dir = dir;
      sc.sensor = cfg_.sensor;
      sc.clock = sil::SilClockKind::kSim;
      sc.hooks = this;
      sc.track_seen = false;  // the episode's contacts with seen surfaces are not part of training
      if (randomize_) sc.realism = sim::randomized(range_, std::uniform_int_distribution<std::uint64_t>()(rng_));
      reward_.reset();
      flying_ = false;
      terminated_ = false;
      pending_ = false;
      episode_return_ = 0.0;
      episode_steps_ = 0;
      std::string error;
      const int rc = sil::run_sil(sc, &error);
      if (rc == 2) {  // bad scene or file: nothing was flown; say so and try another episode
        ++seg_.h->failed_flights;
        std::snprintf(seg_.h->last_error, sizeof(seg_.h->last_error), "%s", error.c_str());
        if (seg_.h->failed_flights > 50) _exit(3);
      }
      if (pending_) {  // the episode's last transition (tools/train/rollout.hpp)
        episode_steps_ += close_episode(terminated_, episode_steps_, &seg_.h->steps, seg_.value, seg_.bootstrap,
                                        seg_.done);
        pending_ = false;
      }
      if (rc != 2) record_episode(static_cast<int>(si), seed, dir);
      if (seg_.h->steps >= lay_.steps) {
        seg_.h->last_value = 0.0f;
        sync();
      }
    }
  }

  bool act(const pol::PolicyInput& in, std::array<double, pol::kActions>* actions) override {
    if (!flying_) return false;  // the hover for the LIO's initialisation: static weights, no step
    const HeapAllowed heap;
    Mat<float> mean, value;
    forward_one(net_, in, &mean, &value);
    if (pending_) {
      seg_.done[seg_.h->steps] = 0;
      seg_.bootstrap[seg_.h->steps] = 0.0f;
      ++seg_.h->steps;
      ++episode_steps_;
      pending_ = false;
      if (seg_.h->steps >= lay_.steps) {
        seg_.h->last_value = value(0, 0);
        sync();
        forward_one(net_, in, &mean, &value);  // with the new weights
      }
    }
    const int t = seg_.h->steps;
    std::normal_distribution<float> n01(0.0f, 1.0f);
    Vec<float> u(pol::kActions);  // pre-squash: the flown action is tanh(u) (tools/train/ppo.hpp)
    if (seg_.h->clone != 0) {
      // Warm start: the oracle's action is the target; the flown one carries noise around it.
      const std::array<float, pol::kActions> target = oracle_u(oracle_lambda(in), enc_.action);
      for (int j = 0; j < pol::kActions; ++j) {
        seg_.action[t * pol::kActions + j] = target[static_cast<std::size_t>(j)];
        u(j) = target[static_cast<std::size_t>(j)] + static_cast<float>(cfg_.bc_noise) * n01(rng_);
      }
      seg_.logp[t] = 0.0f;
    } else {
      for (int j = 0; j < pol::kActions; ++j) u(j) = mean(j, 0) + std::exp(net_.log_std(j)) * n01(rng_);
      for (int j = 0; j < pol::kActions; ++j) seg_.action[t * pol::kActions + j] = u(j);
      seg_.logp[t] = gaussian_log_prob<float>(u, mean.col(0), net_.log_std);
    }
    std::copy(in.pano.begin(), in.pano.end(), seg_.pano + static_cast<std::size_t>(t) * pol::kPanoInputs);
    std::copy(in.state.begin(), in.state.end(), seg_.state + static_cast<std::size_t>(t) * pol::kStateInputs);
    seg_.value[t] = value(0, 0);
    seg_.reward[t] = 0.0f;
    pending_ = true;
    for (int j = 0; j < pol::kActions; ++j) (*actions)[static_cast<std::size_t>(j)] = std::tanh(u(j));
    if (acts_++ % 5 == 0 && seg_.h->calib < lay_.calib) {  // every 5th decision from the first
      const int c = seg_.h->calib++;
      std::copy(in.pano.begin(), in.pano.end(), seg_.calib_pano + static_cast<std::size_t>(c) * pol::kPanoInputs);
      std::copy(in.state.begin(), in.state.end(), seg_.calib_state + static_cast<std::size_t>(c) * pol::kStateInputs);
    }
    return true;
  }

  bool on_frame(const sil::SilFrameSample& s) override {
    if (!s.flying) return true;
    flying_ = true;
    const RewardParts r = frame_reward(&reward_, cfg_, s);
    if (pending_) {
      seg_.reward[seg_.h->steps] += static_cast<float>(r.total);
      episode_return_ += r.total;
      seg_.h->sum_acc += r.acc;
      seg_.h->sum_exp += r.exp;
      seg_.h->sum_smooth += r.smooth;
      seg_.h->sum_rte += r.rte_m;
      ++seg_.h->frames;
    }
    if (s.diverged) {
      terminated_ = true;
      return false;
    }
    return true;
  }

 private:
  void sync() {
    const char f = 'F';
    if (write(up_, &f, 1) != 1) _exit(4);
    char c = 0;
    if (read(down_, &c, 1) != 1 || c != 'G') _exit(0);  // 'S' or the trainer is gone
    net_.unflatten(reinterpret_cast<const float*>(shm_));
  }

  void record_episode(int scene, std::uint64_t seed, const std::string& dir) {
    if (seg_.h->episodes >= kMaxEpisodes) return;
    EpisodeRecord& e = seg_.h->ep[seg_.h->episodes++];
    const std::string m = read_text(dir + "/metrics.json");
    e.scene = scene;
    e.seed = seed;
    e.steps = episode_steps_;
    e.ret = episode_return_;
    e.ape_rmse_m = json_number(m, "ape_rmse_m");
    e.lambda_obs_mean = json_number(m, "lambda_obs_mean");
    e.yaw_rate_abs_mean = json_number(m, "yaw_rate_abs_mean");
    e.path_m = json_number(m, "path_length_m");
    e.start_along_m = start_along_m_;
    const double col = json_number(m, "collisions");
    e.collisions = std::isfinite(col) ? static_cast<std::int32_t>(col) : -1;
    e.diverged = terminated_ || json_number(m, "diverged") == 1.0 ? 1 : 0;
  }

  double oracle_lambda(const pol::PolicyInput& in) const {
    if (!cfg_.bc_table.empty()) return cfg_.bc_table[scene_index_];
    return rule_lambda_from_state(in, enc_);
  }

  const TrainConfig& cfg_;
  const pol::StateEncoding enc_{};  // what the worker's policy task encodes with (no file loaded)
  std::size_t scene_index_ = 0;
  const std::vector<std::string>& scenes_;
  const std::vector<std::string>& path_files_;
  const std::vector<double>& start_max_m_;
  std::vector<double> weights_;
  double start_along_m_ = 0.0;
  const Layout& lay_;
  std::uint8_t* shm_;
  int k_, up_, down_;
  Segment seg_;
  ActorCritic<float> net_;
  RewardTracker reward_;
  std::mt19937 rng_;
  bool randomize_ = false;
  sim::Realism range_;
  bool flying_ = false, terminated_ = false, pending_ = false;
  double episode_return_ = 0.0;
  int episode_steps_ = 0;
  long acts_ = 0;
};

// The held-out evaluation's hooks: the deterministic action, the reward summed over the flight.
class EvalHooks final : public sil::SilHooks {
 public:
  EvalHooks(const TrainConfig& cfg, ActorCritic<float>& net) : cfg_(cfg), net_(net), reward_(cfg.reward) {}

  bool act(const pol::PolicyInput& in, std::array<double, pol::kActions>* actions) override {
    if (!flying_) return false;
    const HeapAllowed heap;
    Mat<float> mean, value;
    forward_one(net_, in, &mean, &value);
    for (int j = 0; j < pol::kActions; ++j) (*actions)[static_cast<std::size_t>(j)] = std::tanh(mean(j, 0));
    return true;
  }

  bool on_frame(const sil::SilFrameSample& s) override {
    if (!s.flying) return true;
    flying_ = true;
    const RewardParts r = frame_reward(&reward_, cfg_, s);
    sum += r.total;
    ++frames;
    if (s.diverged) {
      diverged = true;
      return false;
    }
    return true;
  }

  double sum = 0.0;
  long frames = 0;
  bool diverged = false;

 private:
  const TrainConfig& cfg_;
  ActorCritic<float>& net_;
  RewardTracker reward_;
  bool flying_ = false;
};

// One evaluation: every scene once; writes DIR/eval/update_N.csv (rows as eval_episodes.csv).
void run_eval(const TrainConfig& cfg, const std::vector<std::string>& scenes,
              const std::vector<std::string>& path_files, ActorCritic<float>& net, long update, long steps) {
  sim::Realism nominal;
  std::string why;
  const bool have_nominal = sim::load_realism("nominal", &nominal, &why);
  const std::string dir = cfg.out_dir + "/eval";
  std::ostringstream rows;
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    sil::SilConfig sc;
    sc.scene = scenes[i];
    sc.path_file = path_files[i];
    sc.method = "aware";
    sc.seed = cfg.eval_seed_base + i;
    sc.duration_s = cfg.eval_episode_s;
    sc.out_dir = dir + "/flight";
    sc.sensor = cfg.sensor;
    sc.clock = sil::SilClockKind::kSim;
    sc.track_seen = false;
    if (have_nominal) sc.realism = nominal;
    EvalHooks hooks(cfg, net);
    sc.hooks = &hooks;
    std::string error;
    if (sil::run_sil(sc, &error) == 2) continue;
    const std::string m = read_text(sc.out_dir + "/metrics.json");
    rows << update << ',' << steps << ',' << scenes[i] << ',' << sc.seed << ',' << hooks.frames << ','
         << (hooks.frames > 0 ? hooks.sum / static_cast<double>(hooks.frames) : NAN) << ','
         << json_number(m, "ape_rmse_m") << ',' << json_number(m, "lambda_obs_mean") << ','
         << json_number(m, "yaw_rate_abs_mean") << ',' << (hooks.diverged ? 1 : 0) << '\n';
  }
  const std::string out = dir + "/update_" + std::to_string(update) + ".csv";
  {
    std::ofstream f(out + ".tmp");
    f << rows.str();
  }
  std::filesystem::rename(out + ".tmp", out);
}

// The float network as the flight stack's checkpoint (the actor and the shared encoder).
void export_policy(ActorCritic<float>& net, pol::FloatPolicy* fp) {
  auto copy = [](const Dense<float>& d, float* w, float* b) {
    for (int o = 0; o < d.out(); ++o)
      for (int i = 0; i < d.in(); ++i) w[static_cast<std::size_t>(o) * d.in() + i] = d.W(o, i);
    for (int o = 0; o < d.out(); ++o) b[o] = d.b(o);
  };
  copy(net.enc, fp->enc.w.data(), fp->enc.b.data());
  copy(net.actor[0], fp->l1.w.data(), fp->l1.b.data());
  copy(net.actor[1], fp->l2.w.data(), fp->l2.b.data());
  copy(net.actor[2], fp->l3.w.data(), fp->l3.b.data());
  copy(net.actor[3], fp->out.w.data(), fp->out.b.data());
}

struct TrainerState {
  long steps = 0, updates = 0, episodes = 0;  // steps: environment frames
  long decisions = 0;                         // transitions (one per hold)
  double wall_s = 0.0;
};

bool write_state(const std::string& path, ActorCritic<float>& net, Adam<float>& opt, const TrainerState& ts,
                 RunningMeanStd& rms, std::string* error) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    *error = tmp + ": cannot write";
    return false;
  }
  const std::int64_t n = net.param_count();
  std::vector<float> buf(static_cast<std::size_t>(n));
  const std::int64_t head[6] = {n, ts.steps, ts.updates, ts.episodes, opt.steps(), ts.decisions};
  const double dh[4] = {rms.mean(), rms.m2(), rms.count(), ts.wall_s};
  bool ok = std::fwrite("AWTRAIN1", 1, 8, f) == 8 && std::fwrite(head, sizeof head, 1, f) == 1 &&
            std::fwrite(dh, sizeof dh, 1, f) == 1;
  net.flatten(buf.data());
  ok = ok && std::fwrite(buf.data(), sizeof(float), buf.size(), f) == buf.size();
  for (auto* mv : {&opt.m(), &opt.v()})
    for (const auto& v : *mv) ok = ok && std::fwrite(v.data(), sizeof(float), static_cast<std::size_t>(v.size()), f) == static_cast<std::size_t>(v.size());
  ok = std::fclose(f) == 0 && ok;
  if (!ok) {
    *error = tmp + ": write failed";
    return false;
  }
  std::filesystem::rename(tmp, path);
  return true;
}

bool read_state(const std::string& path, ActorCritic<float>& net, Adam<float>& opt, TrainerState* ts,
                RunningMeanStd& rms, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open (nothing to resume)";
    return false;
  }
  char magic[8];
  std::int64_t head[6];
  double dh[4];
  bool ok = std::fread(magic, 1, 8, f) == 8 && std::memcmp(magic, "AWTRAIN1", 8) == 0 &&
            std::fread(head, sizeof head, 1, f) == 1 && std::fread(dh, sizeof dh, 1, f) == 1 &&
            head[0] == net.param_count();
  if (ok) {
    std::vector<float> buf(static_cast<std::size_t>(head[0]));
    ok = std::fread(buf.data(), sizeof(float), buf.size(), f) == buf.size();
    if (ok) net.unflatten(buf.data());
    for (auto* mv : {&opt.m(), &opt.v()})
      for (auto& v : *mv) ok = ok && std::fread(v.data(), sizeof(float), static_cast<std::size_t>(v.size()), f) == static_cast<std::size_t>(v.size());
  }
  std::fclose(f);
  if (!ok) {
    *error = path + ": not a trainer state of this network (or truncated)";
    return false;
  }
  ts->steps = head[1];
  ts->updates = head[2];
  ts->episodes = head[3];
  opt.set_steps(head[4]);
  ts->decisions = head[5];
  rms.set(dh[0], dh[1], dh[2]);
  ts->wall_s = dh[3];
  return true;
}

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

bool write_checkpoint(const TrainConfig& cfg, const std::vector<std::string>& scenes, ActorCritic<float>& net,
                      const TrainerState& ts, const UpdateStats& last, double recent_return, double recent_ape,
                      std::string* error) {
  auto fp = std::make_unique<pol::FloatPolicy>();
  export_policy(net, fp.get());
  const std::string path = cfg.out_dir + "/policy.f32";
  if (!quantize::write_float_checkpoint(path + ".tmp", *fp, pol::StateEncoding{}, error)) return false;
  std::filesystem::rename(path + ".tmp", path);
  std::ofstream m(path + ".json");
  const auto& p = cfg.ppo;
  const auto& r = cfg.reward;
  m << "{\"trainer\": \"aware train\", \"algorithm\": \"PPO\", \"written\": \"" << now_iso() << "\", \"steps\": "
    << ts.steps << ", \"updates\": " << ts.updates << ", \"episodes\": " << ts.episodes
    << ", \"wall_s\": " << ts.wall_s << ", \"total_steps_planned\": " << cfg.total_steps << ", \"envs\": " << cfg.envs
    << ", \"episode_s\": " << cfg.episode_s << ", \"seed\": " << cfg.seed << ", \"start\": \"" << (cfg.random_start ? "first-half" : "path-start") << "\"" << ", \"randomize\": \"" << cfg.randomize
    << "\", \"decisions\": " << ts.decisions << ", \"hold_frames\": " << pol::ActionMap{}.hold_frames
    << ", \"log_scale_actions\": " << (pol::ActionMap{}.log_scale ? "true" : "false")
    << ", \"action_space\": \"squashed Gaussian\", \"bc_oracle\": \"" << cfg.bc_oracle << "\", \"bc_steps\": " << cfg.bc_steps
    << ", \"bc_noise\": " << cfg.bc_noise << ", \"bc_buffer\": " << cfg.bc_buffer << ", \"bc_final_epochs\": "
    << cfg.bc_final_epochs << ", \"scenes\": [";
  for (std::size_t i = 0; i < scenes.size(); ++i) m << (i ? ", " : "") << '"' << scenes[i] << '"';
  m << "], \"scene_weights\": [";
  const std::vector<double> w = scene_weights(cfg, scenes);
  for (std::size_t i = 0; i < w.size(); ++i) m << (i ? ", " : "") << w[i];
  m << "], \"scene_seeds\": [" << cfg.scene_seed_base << ", " << cfg.scene_seed_base + cfg.scene_seeds
    << "], \"sensor\": \"" << cfg.sensor.name << "\", \"ppo\": {\"n_steps\": " << p.n_steps << ", \"batch\": " << p.batch
    << ", \"epochs\": " << p.epochs << ", \"gamma\": " << p.gamma << ", \"gae_lambda\": " << p.gae_lambda
    << ", \"clip\": " << p.clip << ", \"target_kl\": " << p.target_kl << ", \"vf_coef\": " << p.vf_coef
    << ", \"ent_coef\": " << p.ent_coef << ", \"lr_start\": " << p.lr_start << ", \"lr_end\": " << p.lr_end
    << ", \"lr_decay_steps\": " << p.lr_decay_steps
    << ", \"max_grad_norm\": " << p.max_grad_norm << ", \"log_std_init\": " << p.log_std_init
    << "}, \"reward\": {\"alpha_acc\": " << r.alpha_acc << ", \"alpha_exp\": " << r.alpha_exp
    << ", \"alpha_smooth\": " << r.alpha_smooth << ", \"rte_window_frames\": " << r.rte_window_frames << ", \"rte_kernel\": \""
    << (r.rte_kernel == RteKernel::kExp ? "exp" : r.rte_kernel == RteKernel::kLinear ? "linear" : "log") << "\""
    << ", \"rte_gain_1_m\": " << r.rte_gain_1_m << ", \"smooth_window_frames\": " << r.smooth_window_frames
    << ", \"voxel_m\": " << r.voxel_m << ", \"exp_per_scan\": " << (r.exp_per_scan ? "true" : "false") << "}, \"last_update\": {\"approx_kl\": " << last.approx_kl
    << ", \"clip_frac\": " << last.clip_frac << ", \"entropy\": " << last.entropy
    << ", \"explained_var\": " << last.explained_var << "}, \"recent_episode_return\": " << recent_return
    << ", \"recent_episode_ape_rmse_m\": " << recent_ape << "}\n";
  return true;
}

}  // namespace

double rule_lambda_from_state(const pol::PolicyInput& in, const pol::StateEncoding& enc) {
  const auto at = [&](int i) { return static_cast<double>(in.state[static_cast<std::size_t>(i)]); };
  tasks::WeightRuleInput r;
  r.information_known = at(pol::kStateInfo) > 0.5;
  r.position_info_min = std::pow(10.0, at(pol::kStateInfo + 1) * enc.info_decades);
  r.sweep_valid = at(pol::kStateCobs) != 0.0;
  r.j_current = std::pow(10.0, at(pol::kStateCobs) * enc.c_obs_decades);
  r.j_best = r.j_current / std::pow(10.0, at(pol::kStateBest + 2) * enc.c_obs_decades);
  r.unknown_current = at(pol::kStateCoverage);
  return tasks::WeightRule::schedule(tasks::WeightRuleConfig{}, r);
}

double default_scene_weight(const std::string& scene) {
  // Worst over best static-weight mean APE per family (README, Results: the quick suite).
  static const std::pair<const char*, double> kSpread[] = {{"spine", 1.0},     {"subway", 1.1}, {"building", 5.4},
                                                           {"tunnel-long", 2.7}, {"tunnel", 1.2}, {"lava-tube", 1.2},
                                                           {"forest", 2.6},    {"karst-cave", 1.7}};
  for (const auto& [name, spread] : kSpread)
    if (scene == name) return 1.0 + std::log2(spread);
  return 1.0;
}

int run_training(const TrainConfig& cfg_in, std::string* error) {
  TrainConfig cfg = cfg_in;
  if (sim::Realism range; cfg.randomize != "off" && !sim::load_realism(cfg.randomize, &range, error)) {
    if (error->rfind("--realism: ", 0) == 0) error->erase(0, 11);
    *error = "--randomize: " + *error;
    return 2;
  }
  const std::vector<std::string> scenes = cfg.scenes.empty() ? sim::scene_names() : cfg.scenes;
  if (!cfg.scene_weights.empty() && cfg.scene_weights.size() != scenes.size()) {
    *error = "--scene-weights: " + std::to_string(cfg.scene_weights.size()) + " weights for " +
             std::to_string(scenes.size()) + " scenes";
    return 2;
  }
  if (double sum = 0.0; !cfg.scene_weights.empty()) {
    for (const double w : cfg.scene_weights) sum += w;
    if (!(sum > 0.0)) {
      *error = "--scene-weights: every weight is zero";
      return 2;
    }
  }
  if (cfg.bc_oracle.rfind("table:", 0) == 0) {
    const std::string path = cfg.bc_oracle.substr(6);
    std::ifstream f(path);
    if (!f) {
      *error = "--bc-oracle: cannot open " + path;
      return 2;
    }
    std::vector<std::pair<std::string, double>> rows;
    std::string line;
    for (int no = 1; std::getline(f, line); ++no) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      std::string name, extra;
      double lambda = 0.0;
      if (!(ls >> name >> lambda) || (ls >> extra) || !std::isfinite(lambda) || lambda <= 0.0 || lambda > 1e6) {
        *error = "--bc-oracle: " + path + ":" + std::to_string(no) + ": expected 'scene lambda_obs' (0 < lambda <= 1e6), got '" + line + "'";
        return 2;
      }
      rows.emplace_back(name, lambda);
    }
    for (const std::string& sc : scenes) {
      const auto it = std::find_if(rows.begin(), rows.end(), [&](const auto& r) { return r.first == sc; });
      if (it == rows.end()) {
        *error = "--bc-oracle: " + path + " has no lambda_obs for scene '" + sc + "'";
        return 2;
      }
      cfg.bc_table.push_back(it->second);
    }
  }
  // The cloning dataset is allocated when the warm start begins: bounded here (16 GiB).
  if (cfg.bc_buffer < 0 || static_cast<double>(cfg.bc_buffer) * sizeof(float) *
                                   (pol::kPanoInputs + pol::kStateInputs + pol::kActions + 1) > 16.0 * (1ull << 30)) {
    *error = "--bc-buffer: " + std::to_string(cfg.bc_buffer) + " decisions would need more than 16 GiB";
    return 2;
  }
  if (cfg.bc_oracle.rfind("table:", 0) != 0 && cfg.bc_oracle != "rule" && cfg.bc_oracle != "off") {
    *error = "--bc-oracle must be rule, table:FILE or off, got '" + cfg.bc_oracle + "'";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(cfg.out_dir + "/workers", ec);
  if (ec) {
    *error = cfg.out_dir + ": cannot create the output directory";
    return 2;
  }
  // Maps: the expert path is planned once here (the workers read it from a file), and only its
  // first half is flown in training, as the paper splits its expert trajectories; the second
  // half is left for evaluation.
  std::vector<std::string> path_files(scenes.size());
  std::vector<double> start_max_m(scenes.size(), 0.0);  // an episode's start: uniform in [0, this]
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const std::string& s = scenes[i];
    if (s.rfind("map:", 0) == 0) {
      sim::Scene sc;
      if (!sim::open_scene(s, sim::SceneOptions{}, "", &sc, error)) return 2;
      double total = 0.0;
      for (std::size_t k = 1; k < sc.path.size(); ++k) total += (sc.path[k] - sc.path[k - 1]).norm();
      const std::string pf = cfg.out_dir + "/workers/map" + std::to_string(i) + ".path.txt";
      std::ofstream f(pf);
      f << "# the first half of the expert path planned through " << s.substr(4) << " (training split)\n";
      double along = 0.0;
      for (std::size_t k = 0; k < sc.path.size(); ++k) {
        if (k > 0) along += (sc.path[k] - sc.path[k - 1]).norm();
        if (k >= 2 && along > 0.5 * total) break;
        f << sc.path[k].x() << ' ' << sc.path[k].y() << ' ' << sc.path[k].z() << '\n';
      }
      if (!f) {
        *error = pf + ": cannot write";
        return 2;
      }
      path_files[i] = pf;
      start_max_m[i] = 0.25 * total;  // the first half of its training half
    } else if (!sim::is_scene_family(s)) {
      *error = "unknown scene '" + s + "' (aware scenes lists them)";
      return 2;
    } else {
      start_max_m[i] = 0.5 * sim::default_length_m(s);
    }
  }
  if (cfg.eval_every > 0 && cfg.eval_seed_base < cfg.scene_seed_base + static_cast<std::uint64_t>(cfg.scene_seeds) &&
      cfg.scene_seed_base < cfg.eval_seed_base + scenes.size()) {
    *error = "--eval-seed-base: the evaluation seeds [" + std::to_string(cfg.eval_seed_base) + ", " +
             std::to_string(cfg.eval_seed_base + scenes.size()) + ") overlap the training seeds [" +
             std::to_string(cfg.scene_seed_base) + ", " + std::to_string(cfg.scene_seed_base + cfg.scene_seeds) + ")";
    return 2;
  }
  if (cfg.envs < 1 || cfg.ppo.n_steps < cfg.envs || cfg.ppo.batch < 1) {
    *error = "need envs >= 1, rollout steps >= envs and a batch >= 1";
    return 2;
  }
  for (int k = 0; k < cfg.envs; ++k) std::filesystem::create_directories(cfg.out_dir + "/workers/env" + std::to_string(k), ec);

  // The network, its optimiser and the trainer's state.
  std::mt19937 rng(static_cast<std::uint32_t>(cfg.seed));
  ActorCritic<float> net;
  net.init(NetDims{}, static_cast<float>(cfg.ppo.log_std_init), rng);
  Adam<float> opt;
  opt.init(net.params());
  TrainerState ts;
  // Per decision (TrainConfig: steps and transitions).
  const int hold = pol::ActionMap{}.hold_frames;
  const double gamma = std::pow(cfg.ppo.gamma, hold), gae_lambda = std::pow(cfg.ppo.gae_lambda, hold);
  RewardScaler scaler(cfg.envs, gamma);
  if (cfg.resume) {
    if (!read_state(cfg.out_dir + "/trainer.state", net, opt, &ts, scaler.stats(), error)) return 2;
  } else {
    // Start from the static weights (the paper warms up from expert behaviour): the output bias
    // puts the initial mean action at models::MpcWeights' defaults, which fly every scene.
    const pol::ActionMap m{};
    const auto a0 = tasks::actions_from_weights(models::MpcWeights{}, m.w_min, m.w_max, m.log_scale);
    for (int j = 0; j < pol::kActions; ++j)
      net.actor[3].b(j) = static_cast<float>(std::atanh(std::clamp(a0[static_cast<std::size_t>(j)], -0.95, 0.95)));
  }

  // Shared memory: the weights, then one rollout segment per worker.
  const int T = (cfg.ppo.n_steps + cfg.envs - 1) / cfg.envs;
  const int C = (cfg.calib_states + cfg.envs - 1) / cfg.envs;
  Layout lay;
  lay.plan(static_cast<std::size_t>(net.param_count()), T, C);
  lay.total = lay.params_bytes + lay.segment_bytes * static_cast<std::size_t>(cfg.envs);
  void* mem = mmap(nullptr, lay.total, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (mem == MAP_FAILED) {
    *error = "cannot map the trainer's shared memory";
    return 1;
  }
  auto* shm = static_cast<std::uint8_t*>(mem);
  net.flatten(reinterpret_cast<float*>(shm));
  const auto cloning = [&](long steps) { return cfg.bc_oracle != "off" && steps < cfg.bc_steps; };
  for (int k = 0; k < cfg.envs; ++k) new (lay.segment(shm, k).h) SegHeader();
  for (int k = 0; k < cfg.envs; ++k) lay.segment(shm, k).h->clone = cloning(ts.steps) ? 1 : 0;

  // The workers.
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<int> up(static_cast<std::size_t>(cfg.envs)), down(static_cast<std::size_t>(cfg.envs));
  std::vector<pid_t> pids;
  std::fflush(nullptr);
  for (int k = 0; k < cfg.envs; ++k) {
    int u[2], d[2];
    if (pipe(u) != 0 || pipe(d) != 0) {
      *error = "cannot create the workers' pipes";
      return 1;
    }
    const pid_t pid = fork();
    if (pid == 0) {
      close(u[0]);
      close(d[1]);
      for (int j = 0; j < k; ++j) {  // the earlier workers' pipe ends are not this one's
        close(up[static_cast<std::size_t>(j)]);
        close(down[static_cast<std::size_t>(j)]);
      }
      Worker w(cfg, scenes, path_files, start_max_m, lay, shm, k, u[1], d[0], static_cast<std::uint64_t>(ts.steps));
      w.run();
    }
    close(u[1]);
    close(d[0]);
    up[static_cast<std::size_t>(k)] = u[0];
    down[static_cast<std::size_t>(k)] = d[1];
    pids.push_back(pid);
  }
  auto stop_workers = [&](char c) {
    for (int k = 0; k < cfg.envs; ++k) {
      (void)!write(down[static_cast<std::size_t>(k)], &c, 1);
      close(down[static_cast<std::size_t>(k)]);
    }
    for (const pid_t p : pids) waitpid(p, nullptr, 0);
  };

  const bool fresh_log = !cfg.resume || !std::filesystem::exists(cfg.out_dir + "/train_log.csv");
  std::ofstream log(cfg.out_dir + "/train_log.csv", fresh_log ? std::ios::trunc : std::ios::app);
  std::ofstream eplog(cfg.out_dir + "/episodes.csv", fresh_log ? std::ios::trunc : std::ios::app);
  if (fresh_log) {
    log << "update,steps,episodes,wall_s,steps_per_s,lr,ep_return_mean,ep_ape_rmse_mean,r_acc_mean,r_exp_mean,"
           "r_smooth_mean,rte_mean_m,pg_loss,v_loss,entropy,approx_kl,clip_frac,explained_var,grad_norm,std_mean,"
           "epochs_run,kl_stop,decisions,clone\n";
    eplog << "episode,update,worker,scene,seed,steps,return,ape_rmse_m,lambda_obs_mean,yaw_rate_abs_mean,path_m,"
             "collisions,diverged,start_along_m\n";
  }
  // Held-out evaluation in a child process while the workers fly (TrainConfig::eval_every).
  std::filesystem::create_directories(cfg.out_dir + "/eval", ec);
  const bool fresh_eval = fresh_log || !std::filesystem::exists(cfg.out_dir + "/eval_log.csv");  // a run from before
  std::ofstream evlog(cfg.out_dir + "/eval_log.csv", fresh_eval ? std::ios::trunc : std::ios::app);
  std::ofstream evep(cfg.out_dir + "/eval_episodes.csv", fresh_eval ? std::ios::trunc : std::ios::app);
  if (fresh_eval) {
    evlog << "update,steps,episodes,reward_per_frame_mean,ape_rmse_mean_m,ape_rmse_median_m,diverged,lambda_obs_mean,"
             "yaw_rate_abs_mean\n";
    evep << "update,steps,scene,seed,frames,reward_per_frame,ape_rmse_m,lambda_obs_mean,yaw_rate_abs_mean,diverged\n";
  }
  pid_t eval_pid = -1;
  long eval_update = -1, last_eval_update = -1;
  auto start_eval = [&] {
    std::fflush(stdout);
    const pid_t p = fork();
    if (p == 0) {
      run_eval(cfg, scenes, path_files, net, ts.updates, ts.steps);
      _exit(0);
    }
    if (p > 0) {
      eval_pid = p;
      eval_update = ts.updates;
      last_eval_update = ts.updates;
    }
  };
  auto collect_eval = [&](bool wait) {
    if (eval_pid <= 0 || waitpid(eval_pid, nullptr, wait ? 0 : WNOHANG) != eval_pid) return;
    eval_pid = -1;
    std::ifstream f(cfg.out_dir + "/eval/update_" + std::to_string(eval_update) + ".csv");
    std::string line;
    std::vector<double> ape;
    double sum_r = 0.0, sum_l = 0.0, sum_y = 0.0;
    int n = 0, diverged = 0;
    long steps = 0;
    while (std::getline(f, line)) {
      evep << line << '\n';
      std::vector<std::string> c;
      std::stringstream ls(line);
      for (std::string x; std::getline(ls, x, ',');) c.push_back(x);
      if (c.size() != 10) continue;
      steps = std::atol(c[1].c_str());
      sum_r += std::atof(c[5].c_str());
      ape.push_back(std::atof(c[6].c_str()));
      sum_l += std::atof(c[7].c_str());
      sum_y += std::atof(c[8].c_str());
      diverged += std::atoi(c[9].c_str());
      ++n;
    }
    evep.flush();
    if (n == 0) return;
    std::sort(ape.begin(), ape.end());
    double mean_ape = 0.0;
    for (double a : ape) mean_ape += a / n;
    const double median = n % 2 ? ape[static_cast<std::size_t>(n / 2)] : 0.5 * (ape[static_cast<std::size_t>(n / 2 - 1)] + ape[static_cast<std::size_t>(n / 2)]);
    evlog << eval_update << ',' << steps << ',' << n << ',' << sum_r / n << ',' << mean_ape << ',' << median << ','
          << diverged << ',' << sum_l / n << ',' << sum_y / n << '\n';
    evlog.flush();
    if (!cfg.quiet) {
      std::printf("eval (update %ld, %ld steps): reward/frame %.3f  ape mean %.3f median %.3f m  diverged %d  lambda_obs %.0f\n",
                  eval_update, steps, sum_r / n, mean_ape, median, diverged, sum_l / n);
      std::fflush(stdout);
    }
  };
  // The calibration states the workers kept (every 25th they acted on), for aware quantize. Read
  // while every worker waits for its go, so none is writing.
  int calib_written = 0;
  auto write_calib = [&](int* written) {
    std::vector<pol::PolicyInput> calib;
    for (int k = 0; k < cfg.envs; ++k) {
      const Segment g = lay.segment(shm, k);
      for (int c = 0; c < g.h->calib; ++c) {
        pol::PolicyInput in;
        std::copy(g.calib_pano + static_cast<std::size_t>(c) * pol::kPanoInputs,
                  g.calib_pano + static_cast<std::size_t>(c + 1) * pol::kPanoInputs, in.pano.begin());
        std::copy(g.calib_state + static_cast<std::size_t>(c) * pol::kStateInputs,
                  g.calib_state + static_cast<std::size_t>(c + 1) * pol::kStateInputs, in.state.begin());
        calib.push_back(in);
      }
    }
    *written = static_cast<int>(calib.size());
    return calib.empty() || quantize::write_states(cfg.out_dir + "/calib.states", calib, error);
  };
  const int N = T * cfg.envs;
  Mat<float> pano(pol::kPanoInputs, N), state(pol::kStateInputs, N), action(pol::kActions, N);
  Vec<float> logp(N), value(N), adv(N), ret(N);
  std::vector<float> rew(static_cast<std::size_t>(T)), a(static_cast<std::size_t>(T)), r(static_cast<std::size_t>(T));
  std::deque<double> recent_ret, recent_ape;
  UpdateStats last;
  // The warm start's dataset: every cloning rollout is kept (a reservoir sample once full), and each
  // cloning update fits on a draw from all of it, not on its own rollout alone (on its own, each
  // update forgot the scenes of the ones before).
  // At most what the warm start can fill (its frames over the hold, plus a rollout's overshoot).
  const std::size_t bc_cap =
      cfg.bc_oracle == "off"
          ? 0
          : std::min(static_cast<std::size_t>(std::max(0, cfg.bc_buffer)),
                     static_cast<std::size_t>(std::max(0L, cfg.bc_steps)) / static_cast<std::size_t>(hold) +
                         2 * static_cast<std::size_t>(N));
  Mat<float> bc_pano, bc_state, bc_target;
  Vec<float> bc_ret;
  long bc_n = 0, bc_seen = 0;
  const auto bc_keep = [&] {
    if (bc_pano.cols() == 0 && bc_cap > 0) {
      const auto c = static_cast<Eigen::Index>(bc_cap);
      bc_pano.resize(pol::kPanoInputs, c);
      bc_state.resize(pol::kStateInputs, c);
      bc_target.resize(pol::kActions, c);
      bc_ret.resize(c);
    }
    for (int i = 0; i < N && bc_cap > 0; ++i) {
      ++bc_seen;
      long slot = bc_n;
      if (bc_n < static_cast<long>(bc_cap)) {
        ++bc_n;
      } else {
        slot = std::uniform_int_distribution<long>(0, bc_seen - 1)(rng);
        if (slot >= static_cast<long>(bc_cap)) continue;
      }
      bc_pano.col(slot) = pano.col(i);
      bc_state.col(slot) = state.col(i);
      bc_target.col(slot) = action.col(i);
      bc_ret(slot) = ret(i);
    }
  };
  // Cloning on `n` columns drawn from the dataset (all of it when n >= its size), `epochs` passes.
  const auto bc_fit = [&](long n, int epochs, double lr) {
    n = std::min(n, bc_n);
    Mat<float> p(pol::kPanoInputs, n), st(pol::kStateInputs, n), tg(pol::kActions, n);
    Vec<float> rt(n), unused = Vec<float>::Zero(n);
    std::vector<long> idx(static_cast<std::size_t>(bc_n));
    std::iota(idx.begin(), idx.end(), 0L);
    std::shuffle(idx.begin(), idx.end(), rng);
    for (long k = 0; k < n; ++k) {
      const long j = idx[static_cast<std::size_t>(k)];
      p.col(k) = bc_pano.col(j);
      st.col(k) = bc_state.col(j);
      tg.col(k) = bc_target.col(j);
      rt(k) = bc_ret(j);
    }
    PpoConfig c = cfg.ppo;
    c.epochs = epochs;
    return ppo_update(net, opt, p, st, tg, unused, unused, rt, unused, c, lr, rng, true);
  };
  const auto t_start = std::chrono::steady_clock::now();
  const double wall0 = ts.wall_s;
  int status = 0;
  while (ts.steps < cfg.total_steps) {
    const bool clone = lay.segment(shm, 0).h->clone != 0;  // what this rollout flew
    // Wait for every worker's share.
    bool lost = false;
    for (int k = 0; k < cfg.envs; ++k) {
      char c = 0;
      if (read(up[static_cast<std::size_t>(k)], &c, 1) != 1) {
        const Segment g = lay.segment(shm, k);
        *error = "training worker " + std::to_string(k) + " stopped" +
                 (g.h->last_error[0] ? std::string(": ") + g.h->last_error : std::string(""));
        lost = true;
      }
    }
    if (lost) {
      status = 1;
      break;
    }
    // Advantages per worker, then one batch.
    double sum_acc = 0, sum_exp = 0, sum_smooth = 0, sum_rte = 0;
    long frames = 0;
    for (int k = 0; k < cfg.envs; ++k) {
      const Segment g = lay.segment(shm, k);
      for (int t = 0; t < T; ++t) {
        rew[static_cast<std::size_t>(t)] =
            static_cast<float>(scaler.scale(k, g.reward[t], g.done[t] != 0) + gamma * g.bootstrap[t]);
      }
      // Cloning fits the critic to the oracle's Monte Carlo returns (lambda 1).
      gae(rew.data(), g.value, g.done, T, g.h->last_value, gamma, clone ? 1.0 : gae_lambda, a.data(), r.data());
      const int o = k * T;
      pano.middleCols(o, T) = Eigen::Map<const Mat<float>>(g.pano, pol::kPanoInputs, T);
      state.middleCols(o, T) = Eigen::Map<const Mat<float>>(g.state, pol::kStateInputs, T);
      action.middleCols(o, T) = Eigen::Map<const Mat<float>>(g.action, pol::kActions, T);
      logp.segment(o, T) = Eigen::Map<const Vec<float>>(g.logp, T);
      value.segment(o, T) = Eigen::Map<const Vec<float>>(g.value, T);
      adv.segment(o, T) = Eigen::Map<const Vec<float>>(a.data(), T);
      ret.segment(o, T) = Eigen::Map<const Vec<float>>(r.data(), T);
      sum_acc += g.h->sum_acc;
      sum_exp += g.h->sum_exp;
      sum_smooth += g.h->sum_smooth;
      sum_rte += g.h->sum_rte;
      frames += g.h->frames;
      for (int e = 0; e < g.h->episodes; ++e) {
        const EpisodeRecord& ep = g.h->ep[e];
        ++ts.episodes;
        eplog << ts.episodes << ',' << ts.updates + 1 << ',' << k << ',' << scenes[static_cast<std::size_t>(ep.scene)]
              << ',' << ep.seed << ',' << ep.steps << ',' << ep.ret << ',' << ep.ape_rmse_m << ','
              << ep.lambda_obs_mean << ',' << ep.yaw_rate_abs_mean << ',' << ep.path_m << ',' << ep.collisions << ','
              << ep.diverged << ',' << ep.start_along_m << '\n';
        recent_ret.push_back(ep.ret / std::max(1, ep.steps));
        if (std::isfinite(ep.ape_rmse_m)) recent_ape.push_back(ep.ape_rmse_m);
        while (recent_ret.size() > 20) recent_ret.pop_front();
        while (recent_ape.size() > 20) recent_ape.pop_front();
      }
    }
    eplog.flush();
    const double lr = clone ? cfg.bc_lr : learning_rate(cfg.ppo, static_cast<double>(ts.steps));
    if (clone && bc_cap > 0) {
      bc_keep();
      last = bc_fit(cfg.bc_fit_columns, cfg.ppo.epochs, lr);
    } else {
      last = ppo_update(net, opt, pano, state, action, logp, adv, ret, value, cfg.ppo, lr, rng, clone);
    }
    ts.steps += frames;
    ts.decisions += N;
    if (clone && bc_cap > 0 && !cloning(ts.steps)) {
      // The end of the warm start: a last fit on the whole dataset before PPO takes over.
      last = bc_fit(bc_n, cfg.bc_final_epochs, lr);
      // PPO starts with a fresh optimiser: Adam's second moments from the converged fit are tiny, so
      // the first policy gradients would take huge steps (every PPO update of a run that kept them
      // stopped at its KL limit after one minibatch).
      opt.init(net.params());
      // The clone is kept beside the run (warm_start.f32): the baseline PPO has to improve on.
      auto fp = std::make_unique<pol::FloatPolicy>();
      export_policy(net, fp.get());
      if (!quantize::write_float_checkpoint(cfg.out_dir + "/warm_start.f32", *fp, pol::StateEncoding{}, error)) {
        status = 1;
        break;
      }
      if (!cfg.quiet) {
        std::printf("warm start done: %ld decisions kept of %ld, imitation error %.4f after %d epochs (warm_start.f32)\n",
                    bc_n, bc_seen, last.pg_loss, cfg.bc_final_epochs);
        std::fflush(stdout);
      }
    }
    ++ts.updates;
    ts.wall_s = wall0 + std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    auto mean_of = [](const std::deque<double>& d) {
      double s = 0;
      for (double v : d) s += v;
      return d.empty() ? NAN : s / static_cast<double>(d.size());
    };
    const double f = frames > 0 ? 1.0 / static_cast<double>(frames) : 0.0;
    const double sps = static_cast<double>(ts.steps) / std::max(1e-9, ts.wall_s);
    log << ts.updates << ',' << ts.steps << ',' << ts.episodes << ',' << ts.wall_s << ',' << sps << ',' << lr << ','
        << mean_of(recent_ret) << ',' << mean_of(recent_ape) << ',' << sum_acc * f << ',' << sum_exp * f << ','
        << sum_smooth * f << ',' << sum_rte * f << ',' << last.pg_loss << ',' << last.v_loss << ',' << last.entropy
        << ',' << last.approx_kl << ',' << last.clip_frac << ',' << last.explained_var << ',' << last.grad_norm << ','
        << net.log_std.array().exp().mean() << ',' << last.epochs_run << ',' << (last.kl_stop ? 1 : 0) << ','
        << ts.decisions << ',' << (clone ? 1 : 0) << '\n';
    log.flush();
    if (!cfg.quiet) {
      std::printf("%s %ld  steps %ld/%ld  episodes %ld  reward/step %.3f  ape %.3f m  r_acc %.3f r_exp %.3f "
                  "r_smooth %.3f  kl %.4f clip %.2f ev %.2f std %.3f  %.1f steps/s\n",
                  clone ? "clone" : "update", ts.updates, ts.steps, cfg.total_steps, ts.episodes, mean_of(recent_ret), mean_of(recent_ape),
                  sum_acc * f, sum_exp * f, sum_smooth * f, last.approx_kl, last.clip_frac, last.explained_var,
                  static_cast<double>(net.log_std.array().exp().mean()), sps);
      std::fflush(stdout);
    }
    const bool done = ts.steps >= cfg.total_steps;
    if (done || ts.updates % cfg.checkpoint_every == 0) {
      if (!write_checkpoint(cfg, scenes, net, ts, last, mean_of(recent_ret), mean_of(recent_ape), error) ||
          !write_state(cfg.out_dir + "/trainer.state", net, opt, ts, scaler.stats(), error) ||
          !write_calib(&calib_written)) {
        status = 1;
        break;
      }
    }
    collect_eval(false);
    if (cfg.eval_every > 0 && eval_pid <= 0 && ts.updates % cfg.eval_every == 0) start_eval();
    if (done) break;
    // Hand the new weights out and let the workers go on.
    net.flatten(reinterpret_cast<float*>(shm));
    for (int k = 0; k < cfg.envs; ++k) {
      SegHeader* h = lay.segment(shm, k).h;
      h->clone = cloning(ts.steps) ? 1 : 0;
      h->steps = 0;
      h->episodes = 0;
      h->frames = 0;
      h->sum_acc = h->sum_exp = h->sum_smooth = h->sum_rte = 0.0;
      const char c = 'G';
      if (write(down[static_cast<std::size_t>(k)], &c, 1) != 1) {
        *error = "training worker " + std::to_string(k) + " is gone";
        status = 1;
      }
    }
    if (status != 0) break;
  }
  stop_workers('S');
  if (status == 0 && cfg.eval_every > 0) {  // the final network is evaluated too
    collect_eval(true);
    if (last_eval_update != ts.updates) {
      start_eval();
      collect_eval(true);
    }
  } else if (eval_pid > 0) {
    kill(eval_pid, SIGTERM);
    waitpid(eval_pid, nullptr, 0);
  }
  munmap(mem, lay.total);
  if (status == 0 && !cfg.quiet) {
    std::printf("wrote %s/policy.f32 (+ .json), train_log.csv, episodes.csv, calib.states (%d states), trainer.state\n",
                cfg.out_dir.c_str(), calib_written);
  }
  return status;
}

}  // namespace aware::tools::train
