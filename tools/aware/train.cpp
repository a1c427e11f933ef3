// `aware train`: PPO on closed-loop SIL flights (tools/train), writing the float checkpoint that
// `aware quantize` turns into the flight stack's int8 policy.
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/train/trainer.hpp"

namespace aware::tools {
namespace {

const char* kUsage =
    "usage: aware train --out DIR [--steps N] [--envs K] [--episode-s S] [--scenes LIST] [--seed K]\n"
    "                   [--scene-weights W,...] [--scene-seeds N] [--scene-seed-base N] [--rollout N] [--batch N] [--epochs N]\n"
    "                   [--lr START[,END]] [--lr-decay-steps N] [--gamma G] [--gae-lambda L] [--clip E] [--target-kl K]\n"
    "                   [--vf-coef C] [--ent-coef C] [--log-std-init L] [--alpha ACC,EXP,SMOOTH]\n"
    "                   [--rte-window FRAMES] [--rte-kernel log|exp[,G]|linear[,G]] [--exp-per-scan] [--sensor avia|mid70|mid360] [--checkpoint-every N]\n"
    "                   [--calib-states N] [--randomize harsh|nominal|FILE|off] [--start first-half|path-start]\n"
    "                   [--bc-oracle rule|table:FILE|off] [--bc-steps N] [--bc-noise S] [--bc-buffer N] [--bc-final-epochs E] [--bc-lr LR]\n"
    "                   [--eval-every UPDATES] [--eval-episode-s S] [--eval-seed-base N] [--resume] [--quiet]\n"
    "  Trains the policy with PPO (paper, \"Training Implementation\"; the defaults are its\n"
    "  hyperparameters: 3e6 steps, rollout 1024, batch 512, 8 epochs, gamma 0.99,\n"
    "  GAE 0.95, clip 0.2, KL 0.01, value 0.6, entropy 1e-4, 120 s episodes, rewards scaled online).\n"
    "  K worker processes (default 2) each fly the whole onboard stack in the SIL simulator (simulated\n"
    "  clock) with the expert pilot; the policy sets the MPC weights (held 5 frames). Scenes: a\n"
    "  comma-separated list of scene names or map:PATH (default: the eight procedural families),\n"
    "  procedural seeds drawn from [base, base + N) (default [1000, 2000): the evaluation's seeds 1, 2,\n"
    "  ... are never trained on; a map's planned path is flown only in its first half). Reward: ACC -log10(RTE / 1 cm) clipped to\n"
    "  [-2, 2], RTE over the last 5 s (--rte-window 50; --rte-kernel exp,300 over --rte-window 20 is the\n"
    "  paper's exp(-300 RTE) over 2 s) + EXP sqrt(new voxels / voxels observed in the episode; --exp-per-scan:\n"
    "  / this scan's voxels) +\n"
    "  SMOOTH exp(-var(yaw rate)) (default 1, 0.3, 0.3).\n"
    "  --scene-weights: how often each scene is drawn (default: 1 + log2 of the spread of the static\n"
    "  weights' mean APE in the family, measured on the quick suite; 1 for maps).\n"
    "  --start (default first-half): each episode starts at a uniformly drawn point of the first half\n"
    "  of its path (a map's training half: its first half), as the paper draws its segments.\n"
    "  --randomize (default harsh): domain randomisation; every episode's vehicle draws each\n"
    "  imperfection of aware sim --realism uniformly between zero and the profile's value.\n"
    "  Writes DIR/policy.f32 and policy.f32.json (every --checkpoint-every updates and at the end),\n"
    "  train_log.csv (one row per update), episodes.csv, calib.states (states for aware quantize\n"
    "  --calib) and trainer.state (--resume continues from it, --steps is then the new total).\n"
    "  PPO's learning rate falls linearly from START to END (default 1e-4 -> 5e-5, not the paper's\n"
    "  3e-4 -> 1e-4: after the warm start 3e-4 passed the KL limit within one minibatch) over\n"
    "  --lr-decay-steps (default 3e6, the paper's run), then stays at END: it depends on the steps\n"
    "  done, not on --steps. Cloning uses --bc-lr (default 3e-4).\n"
    "  Steps are environment frames; the policy decides every 5 frames (its action map's hold), and\n"
    "  gamma and the GAE lambda apply per frame (per decision: to the hold's power).\n"
    "  Warm start (the paper's action priors): for the first --bc-steps frames (default 150000) the\n"
    "  workers fly an oracle with noise --bc-noise (default 0.3, pre-squash) on its actions and the\n"
    "  network is fitted to it (actor to its actions, critic to its returns), then PPO goes on. The\n"
    "  cloning rollouts are kept (--bc-buffer decisions, default 40000, a reservoir sample beyond);\n"
    "  each cloning update fits on 8192 drawn from them, the last on all of them (--bc-final-epochs,\n"
    "  default 10). A run resumed during the warm start begins a new dataset.\n"
    "  --bc-oracle rule (default: the --method rule schedule, from the policy's own state),\n"
    "  table:FILE (lines 'scene lambda_obs': the best static weight per scene), off.\n"
    "  Held-out evaluation: every --eval-every updates (default 25; 0 off) a child process flies the\n"
    "  deterministic policy once per scene, --eval-episode-s (default 60) from the path's start, on\n"
    "  seeds --eval-seed-base + scene index (default 500: neither training nor evaluation seeds),\n"
    "  nominal realism; eval_log.csv (reward per frame, APE) and eval_episodes.csv show the plateau.\n"
    "  Then: aware quantize --in DIR/policy.f32 --calib DIR/calib.states --out models/policy/aware.int8\n";

bool parse_list(const std::string& s, std::vector<std::string>* out) {
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) return false;
    out->push_back(item);
  }
  return !out->empty();
}

}  // namespace

int cmd_train(const std::vector<std::string>& args) {
  train::TrainConfig cfg;
  const char* cmd = "aware train";
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (a == "--resume") {
      cfg.resume = true;
      continue;
    }
    if (a == "--quiet") {
      cfg.quiet = true;
      continue;
    }
    if (a == "--exp-per-scan") {
      cfg.reward.exp_per_scan = true;
      continue;
    }
    if (i + 1 >= args.size()) {
      std::fprintf(stderr, "%s: unknown flag or missing value '%s' (see --help)\n", cmd, a.c_str());
      return 2;
    }
    const std::string& v = args[++i];
    double x = 0.0;
    auto num = [&](double lo, double hi) { return parse_number(cmd, a, v, lo, hi, &x); };
    auto count = [&](std::int64_t lo, std::int64_t hi) {  // counts and seeds: integers only
      std::int64_t k = 0;
      const bool ok = parse_integer(cmd, a, v, lo, hi, &k);
      x = static_cast<double>(k);
      return ok;
    };
    if (a == "--out") {
      cfg.out_dir = v;
    } else if (a == "--eval-every") {
      if (!count(0, 1000000)) return 2;
      cfg.eval_every = static_cast<int>(x);
    } else if (a == "--eval-episode-s") {
      if (!num(2, 3600)) return 2;
      cfg.eval_episode_s = x;
    } else if (a == "--eval-seed-base") {
      if (!count(0, 1000000000000)) return 2;
      cfg.eval_seed_base = static_cast<std::uint64_t>(x);
    } else if (a == "--bc-lr") {
      if (!num(1e-8, 1)) return 2;
      cfg.bc_lr = x;
    } else if (a == "--bc-buffer") {
      if (!count(0, 100000000)) return 2;
      cfg.bc_buffer = static_cast<int>(x);
    } else if (a == "--bc-final-epochs") {
      if (!count(0, 1000)) return 2;
      cfg.bc_final_epochs = static_cast<int>(x);
    } else if (a == "--bc-oracle") {
      cfg.bc_oracle = v;
    } else if (a == "--bc-steps") {
      if (!count(0, 10000000000)) return 2;
      cfg.bc_steps = static_cast<long>(x);
    } else if (a == "--bc-noise") {
      if (!num(0, 3)) return 2;
      cfg.bc_noise = x;
    } else if (a == "--steps") {
      if (!count(1, 10000000000)) return 2;
      cfg.total_steps = static_cast<long>(x);
    } else if (a == "--envs") {
      if (!count(1, 64)) return 2;
      cfg.envs = static_cast<int>(x);
    } else if (a == "--episode-s") {
      if (!num(2, 3600)) return 2;
      cfg.episode_s = x;
    } else if (a == "--scenes") {
      if (!parse_list(v, &cfg.scenes)) {
        std::fprintf(stderr, "%s: --scenes must be a comma-separated list, got '%s'\n", cmd, v.c_str());
        return 2;
      }
    } else if (a == "--seed") {
      if (!count(0, 4000000000)) return 2;
      cfg.seed = static_cast<std::uint64_t>(x);
    } else if (a == "--scene-seeds") {
      if (!count(1, 1000000)) return 2;
      cfg.scene_seeds = static_cast<int>(x);
    } else if (a == "--start") {
      if (v != "first-half" && v != "path-start") {
        std::fprintf(stderr, "%s: --start must be first-half or path-start, got '%s'\n", cmd, v.c_str());
        return 2;
      }
      cfg.random_start = v == "first-half";
    } else if (a == "--scene-seed-base") {
      if (!count(0, 1000000000000)) return 2;
      cfg.scene_seed_base = static_cast<std::uint64_t>(x);
    } else if (a == "--rollout") {
      if (!count(2, 1000000)) return 2;
      cfg.ppo.n_steps = static_cast<int>(x);
    } else if (a == "--batch") {
      if (!count(1, 1000000)) return 2;
      cfg.ppo.batch = static_cast<int>(x);
    } else if (a == "--epochs") {
      if (!count(1, 1000)) return 2;
      cfg.ppo.epochs = static_cast<int>(x);
    } else if (a == "--lr") {
      std::vector<std::string> p;
      if (!parse_list(v, &p) || p.size() > 2 || !parse_number(cmd, a, p[0], 1e-8, 1, &cfg.ppo.lr_start)) return 2;
      cfg.ppo.lr_end = cfg.ppo.lr_start;
      if (p.size() == 2 && !parse_number(cmd, a, p[1], 0, 1, &cfg.ppo.lr_end)) return 2;
    } else if (a == "--lr-decay-steps") {
      if (!count(1, 1000000000000LL)) return 2;
      cfg.ppo.lr_decay_steps = x;
    } else if (a == "--gamma") {
      if (!num(0, 1)) return 2;
      cfg.ppo.gamma = x;
    } else if (a == "--gae-lambda") {
      if (!num(0, 1)) return 2;
      cfg.ppo.gae_lambda = x;
    } else if (a == "--clip") {
      if (!num(1e-3, 10)) return 2;
      cfg.ppo.clip = x;
    } else if (a == "--target-kl") {
      if (!num(0, 100)) return 2;
      cfg.ppo.target_kl = x;
    } else if (a == "--vf-coef") {
      if (!num(0, 100)) return 2;
      cfg.ppo.vf_coef = x;
    } else if (a == "--ent-coef") {
      if (!num(0, 10)) return 2;
      cfg.ppo.ent_coef = x;
    } else if (a == "--log-std-init") {
      if (!num(-10, 2)) return 2;
      cfg.ppo.log_std_init = x;
    } else if (a == "--alpha") {
      std::vector<std::string> p;
      if (!parse_list(v, &p) || p.size() != 3 || !parse_number(cmd, a, p[0], 0, 100, &cfg.reward.alpha_acc) ||
          !parse_number(cmd, a, p[1], 0, 100, &cfg.reward.alpha_exp) ||
          !parse_number(cmd, a, p[2], 0, 100, &cfg.reward.alpha_smooth)) {
        std::fprintf(stderr, "%s: --alpha needs three weights ACC,EXP,SMOOTH, got '%s'\n", cmd, v.c_str());
        return 2;
      }
    } else if (a == "--rte-window") {
      if (!num(3, 10000)) return 2;
      cfg.reward.rte_window_frames = static_cast<int>(x);
    } else if (a == "--scene-weights") {
      std::vector<std::string> p;
      if (!parse_list(v, &p) || p.empty()) return 2;
      cfg.scene_weights.clear();
      for (const auto& t : p) {
        double w = 0;
        if (!parse_number(cmd, a, t, 0.0, 1e6, &w)) return 2;
        cfg.scene_weights.push_back(w);
      }
    } else if (a == "--rte-kernel") {
      std::vector<std::string> p;
      if (!parse_list(v, &p) || p.empty() || p.size() > 2 || (p[0] != "exp" && p[0] != "linear" && p[0] != "log")) {
        std::fprintf(stderr, "%s: --rte-kernel must be exp, linear or log (with ,GAIN for exp and linear), got '%s'\n",
                     cmd, v.c_str());
        return 2;
      }
      cfg.reward.rte_kernel = p[0] == "exp"      ? train::RteKernel::kExp
                              : p[0] == "linear" ? train::RteKernel::kLinear
                                                 : train::RteKernel::kLog;
      if (p.size() == 2 && !parse_number(cmd, a, p[1], 1e-6, 1e6, &cfg.reward.rte_gain_1_m)) return 2;
    } else if (a == "--sensor") {
      const models::LidarModel* s = sensor_by_name(v);
      if (s == nullptr) {
        std::fprintf(stderr, "%s: unknown sensor '%s' (avia, mid70, mid360)\n", cmd, v.c_str());
        return 2;
      }
      cfg.sensor = *s;
    } else if (a == "--checkpoint-every") {
      if (!num(1, 1e6)) return 2;
      cfg.checkpoint_every = static_cast<int>(x);
    } else if (a == "--randomize") {
      cfg.randomize = v;
    } else if (a == "--calib-states") {
      if (!num(0, 100000)) return 2;
      cfg.calib_states = static_cast<int>(x);
    } else {
      std::fprintf(stderr, "%s: unknown flag '%s' (see --help)\n", cmd, a.c_str());
      return 2;
    }
  }
  if (cfg.out_dir.empty()) {
    std::fprintf(stderr, "%s: --out DIR is required (see --help)\n", cmd);
    return 2;
  }
  std::string error;
  const int rc = train::run_training(cfg, &error);
  if (rc != 0) std::fprintf(stderr, "%s: %s\n", cmd, error.c_str());
  return rc;
}

}  // namespace aware::tools
