// `aware train`: PPO on closed-loop flights (paper, "Training Implementation"). Every environment
// is a worker process flying the whole onboard stack in the SIL board (board/sil) with the
// simulated clock; its policy task takes the actions from the worker's copy of the float actor
// (sil::SilHooks). The workers fill their share of the rollout in memory shared with the
// trainer, which computes the advantages, updates the network and hands the new weights back.
// Processes rather than threads: each stack's executive forbids heap allocation in its cycle
// process-wide (Eigen's flag is global), and a worker that crashes cannot take the trainer down.
//
// Steps are environment frames (10 per simulated second). The policy decides every
// ActionMap::hold_frames frames; a transition is one decision, its reward the sum over the frames it
// held, and gamma and the GAE lambda per decision are the per-frame values to the hold's power.
//
// Episodes: a scene drawn from the list, a procedural seed drawn from the training seeds (the
// evaluation uses seeds 1, 2, ...; the training range starts at 1000, so evaluation scenes are
// never trained on; for a map, the first half of its planned path), the expert pilot, a fixed duration; an episode ends early when the LIO
// diverges. Time-limit ends bootstrap from the value of the last state. Each episode's vehicle
// carries its own imperfections, drawn from TrainConfig::randomize's ranges.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "models/sensor.hpp"
#include "tasks/policy/state_encoding.hpp"
#include "tools/train/ppo.hpp"
#include "tools/train/reward.hpp"

namespace aware::tools::train {

struct TrainConfig {
  std::string out_dir;
  std::vector<std::string> scenes;  // empty: the eight procedural families
  long total_steps = 3000000;       // the paper's 3e6
  int envs = 2;
  double episode_s = 120.0;         // the paper samples 120 s segments
  std::uint64_t seed = 1;
  std::uint64_t scene_seed_base = 1000;
  int scene_seeds = 1000;           // training seeds: [base, base + n)
  // Episodes start at a uniformly drawn point of the first half of the scene's path (the paper's
  // segments; a map's training path is already its first half, so its first half of that), not
  // always at the path's start.
  bool random_start = true;
  // How often each scene is drawn, one weight per entry of `scenes` (empty: default_scene_weight).
  std::vector<double> scene_weights;
  PpoConfig ppo{};
  RewardConfig reward{};
  models::LidarModel sensor = models::kAvia;
  bool resume = false;              // continue from out_dir/trainer.state
  int checkpoint_every = 5;         // updates
  int calib_states = 1000;          // states kept for `aware quantize --calib`
  bool quiet = false;
  // Domain randomisation: every episode's vehicle draws each imperfection uniformly between zero
  // and this profile's value (sim::randomized); "off" flies the ideal vehicle.
  std::string randomize = "harsh";
  // The warm start (paper's "action priors"): for the first bc_steps environment frames the workers
  // fly an oracle (with noise on its actions, so the clone also sees how to recover) and the network
  // is fitted to it, actor to its actions and critic to its returns; then PPO. Oracles: "rule" (the
  // `--method rule` schedule, computed from the policy's own state), "table:FILE" (per scene, the
  // best static lambda_obs: lines "scene lambda_obs"), "off".
  std::string bc_oracle = "rule";
  long bc_steps = 150000;
  double bc_noise = 0.3;  // standard deviation of the oracle's pre-squash actions while cloning
  int bc_buffer = 40000;        // decisions kept for cloning (4 x 40000 x 3239 bytes: 518 MB)
  long bc_fit_columns = 8192;   // each cloning update fits on this many drawn from them
  int bc_final_epochs = 10;     // and the last one on all of them, this many passes
  double bc_lr = 3e-4;          // Adam's learning rate while cloning (PPO's: PpoConfig)
  std::vector<double> bc_table;  // filled from table:FILE, one lambda_obs per entry of `scenes`
  // Held-out evaluation (as Stable-Baselines3's EvalCallback): every eval_every updates a child
  // process flies the deterministic policy, tanh(mean), one eval_episode_s episode per scene from its
  // path's start, on seeds eval_seed_base + scene index (outside the training seeds), under the
  // nominal profile without randomisation; eval_log.csv and eval_episodes.csv record its reward per
  // frame and APE, the measure of a plateau. 0: off.
  int eval_every = 25;
  double eval_episode_s = 60.0;
  std::uint64_t eval_seed_base = 500;
};

// The draw weight of a scene when none is given: 1 + log2 of the spread of the static weights'
// mean APE in the family (worst over best of static:100 ... static:2000, five-seed quick suite of
// 2026-12-23), so families where the weight matters come up more often and every one still does;
// 1 for a family without that measurement and for maps.
double default_scene_weight(const std::string& scene);

// The rule baseline's lambda_obs (tasks/policy/weight_rule.hpp, WeightRule::schedule) from the
// encoded state: the warm start's default oracle, computed from what the policy itself sees.
double rule_lambda_from_state(const tasks::policy::PolicyInput& in, const tasks::policy::StateEncoding& enc);

// Runs the training; returns the exit status (0, 2 with *error for bad input, 1 if it failed).
// Writes out_dir/policy.f32 (+ .json manifest), train_log.csv, episodes.csv, calib.states,
// trainer.state (to resume), eval_log.csv, eval_episodes.csv and workers/envK/ (the last episode's
// flight files).
int run_training(const TrainConfig& cfg, std::string* error);

}  // namespace aware::tools::train
