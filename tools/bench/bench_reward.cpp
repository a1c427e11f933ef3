// `aware bench reward DIR... [--rte-window FRAMES] [--kernel exp|linear|log] [--gain G] [--json]`:
// does the training reward order flights as their APE does? Each flight found under DIR (its
// metrics.json, gt.tum, est.tum and trace.csv: a suite's runs/ or single flights) is replayed
// through the trainer's RewardTracker frame by frame (the accuracy term from the estimate and the
// truth at each scan, the smoothness term from the trace's yaw rate; the exploration term needs
// the scans and is left out), and per scene the Spearman rank correlation between the flights'
// mean reward and their negative APE is reported (1: the reward ranks them exactly as APE does).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/bench/accuracy_suite.hpp"
#include "tools/sim/world.hpp"
#include "tools/train/reward.hpp"

namespace aware::tools {
namespace {

struct FlightReward {
  std::string scene, method, dir;
  double ape_m = 0.0, acc = 0.0, smooth = 0.0;
  int frames = 0;
};

using accuracy::json_number;
using accuracy::json_string;
using accuracy::slurp;

// Ranks with ties averaged (1-based).
std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && v[idx[j + 1]] == v[idx[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = 0.5 * static_cast<double>(i + j) + 1.0;
    i = j + 1;
  }
  return r;
}

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += ra[i] / n, mb += rb[i] / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : NAN;
}

bool replay_flight(const std::string& dir, const train::RewardConfig& rc, FlightReward* out, std::string* why) {
  const std::string m = slurp(dir + "/metrics.json");
  out->dir = dir;
  out->scene = json_string(m, "scene");
  out->method = json_string(m, "method");
  out->ape_m = json_number(m, "ape_rmse_m");
  if (out->scene.empty() || !std::isfinite(out->ape_m)) return (*why = dir + ": no scene or APE in metrics.json", false);
  std::vector<sim::StampedPose> gt, est;
  if (!sim::read_tum(dir + "/gt.tum", &gt, why) || !sim::read_tum(dir + "/est.tum", &est, why)) return false;
  if (gt.size() != est.size() || gt.size() < 10) return (*why = dir + ": gt.tum and est.tum do not pair", false);
  // The trace's yaw rate by time (its first column t_s, third yaw_rate_rad_s).
  std::map<long, double> yaw_rate;
  std::istringstream tr(slurp(dir + "/trace.csv"));
  std::string line;
  std::getline(tr, line);
  while (std::getline(tr, line)) {
    const char* c = line.c_str();
    char* e = nullptr;
    const double t = std::strtod(c, &e);
    const char* c2 = std::strchr(e, ',');
    if (c2 == nullptr) continue;
    const char* c3 = std::strchr(c2 + 1, ',');
    if (c3 == nullptr) continue;
    yaw_rate[std::lround(t * 1000.0)] = std::strtod(c3 + 1, nullptr);
  }
  train::RewardTracker r(rc);
  r.reset();
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (gt[i].t_s < 1.6) continue;  // the hover before the flight (training counts no reward there)
    const auto it = yaw_rate.find(std::lround(gt[i].t_s * 1000.0));
    const train::RewardParts p =
        r.frame(true, gt[i], est[i], false, nullptr, nullptr, 0.1, it != yaw_rate.end() ? it->second : 0.0);
    out->acc += p.acc;
    out->smooth += p.smooth;
    ++out->frames;
  }
  if (out->frames == 0) return (*why = dir + ": no frame after the hover", false);
  out->acc /= out->frames;
  out->smooth /= out->frames;
  return true;
}

}  // namespace

int bench_reward(const std::vector<std::string>& args) {
  train::RewardConfig rc;
  bool json = false;
  std::vector<std::string> roots;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool v = i + 1 < args.size();
    double x = 0;
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware bench reward DIR... [--rte-window FRAMES] [--kernel exp|linear|log] [--gain G] [--json]\n"
          "  Does the training reward order flights as their APE does? Every flight under DIR (a suite's\n"
          "  runs, or flight directories) is replayed through aware train's reward (accuracy: the kernel\n"
          "  of the RTE over the last FRAMES scans, default 20 = 2 s; smoothness: exp(-var(yaw rate))\n"
          "  over 1 s; exploration needs the scans and is left out). Per scene: the Spearman rank\n"
          "  correlation of the flights' mean r_acc, and of r_acc + alpha_smooth r_smooth, with -APE\n"
          "  (1: the same order). Kernels: exp = exp(-G RTE) (the paper's, G 300), linear = -G RTE,\n"
          "  log = -log10(RTE / 1 cm) clipped to [-2, 2].\n");
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (v && a == "--rte-window") {
      if (!parse_integer("aware bench reward", a, args[++i], 3, 100000, &x)) return 2;
      rc.rte_window_frames = static_cast<int>(x);
    } else if (v && a == "--gain") {
      if (!parse_number("aware bench reward", a, args[++i], 1e-6, 1e6, &x)) return 2;
      rc.rte_gain_1_m = x;
    } else if (v && a == "--kernel") {
      const std::string k = args[++i];
      if (k == "exp") {
        rc.rte_kernel = train::RteKernel::kExp;
      } else if (k == "linear") {
        rc.rte_kernel = train::RteKernel::kLinear;
      } else if (k == "log") {
        rc.rte_kernel = train::RteKernel::kLog;
      } else {
        std::fprintf(stderr, "aware bench reward: --kernel must be exp, linear or log, got '%s'\n", k.c_str());
        return 2;
      }
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "aware bench reward: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    } else {
      roots.push_back(a);
    }
  }
  if (roots.empty()) {
    std::fprintf(stderr, "aware bench reward: name at least one directory of flights\n");
    return 2;
  }
  std::vector<FlightReward> flights;
  for (const std::string& root : roots) {
    std::error_code ec;
    if (!std::filesystem::is_directory(root, ec)) {
      std::fprintf(stderr, "aware bench reward: %s is not a directory\n", root.c_str());
      return 2;
    }
    std::vector<std::string> dirs;
    if (std::filesystem::exists(root + "/metrics.json")) dirs.push_back(root);
    for (auto it = std::filesystem::recursive_directory_iterator(root, ec);
         it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      if (ec) break;
      if (it->path().filename() == "metrics.json" && it->path().parent_path() != std::filesystem::path(root))
        dirs.push_back(it->path().parent_path().string());
    }
    std::sort(dirs.begin(), dirs.end());
    for (const std::string& d : dirs) {
      if (!std::filesystem::exists(d + "/gt.tum") || !std::filesystem::exists(d + "/est.tum")) continue;
      FlightReward f;
      std::string why;
      if (replay_flight(d, rc, &f, &why)) {
        flights.push_back(f);
      } else {
        std::fprintf(stderr, "aware bench reward: skipped %s\n", why.c_str());
      }
    }
  }
  std::map<std::string, std::vector<const FlightReward*>> by_scene;
  for (const auto& f : flights) by_scene[f.scene].push_back(&f);
  const char* kname = rc.rte_kernel == train::RteKernel::kExp      ? "exp"
                      : rc.rte_kernel == train::RteKernel::kLinear ? "linear"
                                                                   : "log";
  if (!json) {
    std::printf("reward kernel %s, gain %g, RTE window %d frames; %zu flights\n", kname, rc.rte_gain_1_m,
                rc.rte_window_frames, flights.size());
    std::printf("%-28s %6s %12s %12s\n", "scene", "flights", "rho(r_acc)", "rho(r_acc+s)");
  } else {
    std::printf("{\"kernel\": \"%s\", \"gain\": %g, \"rte_window_frames\": %d, \"flights\": %zu, \"scenes\": {", kname,
                rc.rte_gain_1_m, rc.rte_window_frames, flights.size());
  }
  double sum_acc = 0, sum_tot = 0, min_acc = 1e9;
  int n = 0;
  for (const auto& [scene, fs] : by_scene) {
    if (fs.size() < 3) continue;
    std::vector<double> neg_ape, acc, tot;
    for (const FlightReward* f : fs) {
      neg_ape.push_back(-f->ape_m);
      acc.push_back(f->acc);
      tot.push_back(rc.alpha_acc * f->acc + rc.alpha_smooth * f->smooth);
    }
    const double ra = spearman(acc, neg_ape), rt = spearman(tot, neg_ape);
    if (json) {
      std::printf("%s\"%s\": {\"flights\": %zu, \"rho_acc\": %.4f, \"rho_total\": %.4f}", n ? ", " : "", scene.c_str(),
                  fs.size(), ra, rt);
    } else {
      std::printf("%-28s %6zu %12.3f %12.3f\n", scene.c_str(), fs.size(), ra, rt);
    }
    sum_acc += ra;
    sum_tot += rt;
    min_acc = std::min(min_acc, ra);
    ++n;
  }
  if (json) {
    std::printf("}, \"rho_acc_mean\": %.4f, \"rho_acc_min\": %.4f, \"rho_total_mean\": %.4f}\n", n ? sum_acc / n : NAN,
                n ? min_acc : NAN, n ? sum_tot / n : NAN);
  } else if (n > 0) {
    std::printf("%-28s %6s %12.3f %12.3f   (min r_acc %.3f)\n", "mean over scenes", "", sum_acc / n, sum_tot / n,
                min_acc);
  }
  return flights.empty() ? 1 : 0;
}

}  // namespace aware::tools
