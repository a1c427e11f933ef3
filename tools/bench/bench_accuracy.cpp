// `aware bench accuracy`: the paper's comparison (APE by method and scene, over seeds), flown in
// one go, in shards (--shard I/N), or as a Slurm job array (--slurm), and tabulated from the
// flights' files (--merge). The parts are in accuracy_suite.hpp.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "board/common/options.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/bench/accuracy_suite.hpp"
#include "tools/sim/realism.hpp"

#ifndef AWARE_SOURCE_DIR
#define AWARE_SOURCE_DIR "."
#endif

namespace aware::tools {
namespace {

namespace acc = accuracy;

constexpr const char* kCmd = "aware bench accuracy";

void usage() {
  std::printf(
      "usage: aware bench accuracy --suite quick|paper [--seeds K] [--methods LIST] [--scenes LIST]\n"
      "                            [--no-maps] [--reference METHOD] [--realism ideal|nominal|harsh|FILE]\n"
      "                            [--obs KEY=V,...] [--jobs J] [--clock sim|wall] --out DIR\n"
      "       aware bench accuracy ... --out DIR --shard I/N       fly one slice of the run list\n"
      "       aware bench accuracy ... --out DIR --slurm [--shards N] [--partition P] [--time T]\n"
      "                            [--cpus-per-task C] [--wait]    submit it as a Slurm job array\n"
      "       aware bench accuracy --from DIR [--shard I/N | --slurm ...]   go on with DIR's suite\n"
      "       aware bench accuracy --from DIR --add-methods LIST  ... with these methods too (the rest kept)\n"
      "       aware bench accuracy --merge DIR                    the tables from DIR's flights\n"
      "  The paper's comparison: every scene x method x seed is one closed-loop `aware sim` flight,\n"
      "  J at a time. quick: 120 s segments, 2 seeds; paper: the whole path of every scene (the\n"
      "  families at the paper's lengths, the maps' whole planned paths), 5 seeds (the paper's five\n"
      "  trials). Rows: the eight scenes and the three real maps in ../shared/maps (--no-maps leaves\n"
      "  those out). `aware` is skipped while no trained policy exists.\n"
      "  --clock sim (default): compute takes no simulated time, so every flight is the same on any\n"
      "  machine and with any --jobs; --clock wall for timing studies.\n"
      "  --realism (default nominal: a well-calibrated real vehicle; see aware sim --help): what the\n"
      "  vehicles do that their stacks are not told; every flight draws its own from its seed.\n"
      "  --obs KEY=V,...: the observability score's options for every flight (as aware sim --obs).\n"
      "  Writes DIR/ape_table.md (mean [95 %% bootstrap interval] ~median per cell; best bold, second\n"
      "  underlined, (≈) where they are not separated; flights under 0.8 of their plan flagged and\n"
      "  not ranked; a paired comparison with --reference, default static:500: wins, median APE\n"
      "  ratio, Wilcoxon p), ape_table.csv, ape_table.json, flights.csv (one line per flight),\n"
      "  speed.json (CPU s per simulated s), plots, and every flight's files under DIR/runs/.\n"
      "  DIR/suite.txt keeps the suite: flights already done in DIR are kept (a resumed or resubmitted\n"
      "  suite flies only what is missing); other options with the same DIR are refused.\n");
}

bool parse_shard(const std::string& v, int* index, int* count) {
  const auto slash = v.find('/');
  if (slash == std::string::npos) return false;
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = v.substr(0, slash), b = v.substr(slash + 1);
  const long i = std::strtol(a.c_str(), &e1, 10), n = std::strtol(b.c_str(), &e2, 10);
  if (a.empty() || b.empty() || *e1 != '\0' || *e2 != '\0' || n < 1 || n > 10000 || i < 0 || i >= n) return false;
  *index = static_cast<int>(i);
  *count = static_cast<int>(n);
  return true;
}

// A method the boards can fly; else its one-line reason on stderr.
bool method_known(const std::string& m) {
  board::StackConfig sc;
  char why[256] = "";
  if (board::configure_method(m.c_str(), &sc, why, sizeof why)) return true;
  std::fprintf(stderr, "%s: %s\n", kCmd, why);
  return false;
}

struct Options {
  acc::Suite suite = acc::default_suite();
  std::string out_dir, from_dir, merge_dir;
  std::vector<std::string> add_methods;  // --from DIR --add-methods LIST
  int jobs = 2, shard = -1, shards = 1;
  bool seeds_given = false, slurm = false, suite_flags = false;
  acc::SlurmOptions slurm_opt;
};

bool parse(const std::vector<std::string>& args, Options* o, bool* help) {
  double v = 0.0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      *help = true;
      return true;
    }
    if (a == "--no-maps") {
      o->suite.maps = false;
      o->suite_flags = true;
      continue;
    }
    if (a == "--slurm") {
      o->slurm = true;
      continue;
    }
    if (a == "--wait") {
      o->slurm_opt.wait = true;
      continue;
    }
    if (i + 1 >= args.size()) {
      std::fprintf(stderr, "%s: unknown or incomplete option '%s'\n", kCmd, a.c_str());
      return false;
    }
    const std::string& val = args[++i];
    if (a == "--suite") {
      if (val != "quick" && val != "paper") {
        std::fprintf(stderr, "%s: --suite must be quick or paper, got '%s'\n", kCmd, val.c_str());
        return false;
      }
      o->suite.suite = val;
      o->suite_flags = true;
    } else if (a == "--seeds") {
      if (!parse_integer(kCmd, a, val, 1, 100, &o->suite.seeds)) return false;
      o->seeds_given = o->suite_flags = true;
    } else if (a == "--duration") {
      if (!parse_number(kCmd, a, val, 1, 36000, &v)) return false;
      o->suite.duration_s = v;
      o->suite_flags = true;
    } else if (a == "--jobs") {
      if (!parse_integer(kCmd, a, val, 1, 256, &o->jobs)) return false;
    } else if (a == "--methods") {
      o->suite.methods = acc::split_list(val);
      o->suite_flags = true;
    } else if (a == "--scenes") {
      o->suite.scenes = acc::split_list(val);
      o->suite.maps = false;
      o->suite_flags = true;
    } else if (a == "--realism") {  // a file by its absolute path: flights resumed elsewhere find it
      const bool profile = val == "ideal" || val == "nominal" || val == "harsh";
      std::error_code ec;
      o->suite.realism = profile ? val : std::filesystem::absolute(val, ec).string();
      o->suite_flags = true;
    } else if (a == "--obs") {
      tasks::ObservabilityConfig oc;
      char why[256] = "";
      if (!board::parse_observability(val.c_str(), &oc, why, sizeof why)) {
        std::fprintf(stderr, "%s: %s\n", kCmd, why);
        return false;
      }
      o->suite.obs = val;
      o->suite_flags = true;
    } else if (a == "--reference") {
      o->suite.reference = val;
      o->suite_flags = true;
    } else if (a == "--out") {
      o->out_dir = val;
    } else if (a == "--from") {
      o->from_dir = val;
    } else if (a == "--add-methods") {
      o->add_methods = acc::split_list(val);
    } else if (a == "--merge") {
      o->merge_dir = val;
    } else if (a == "--clock") {
      if (val != "sim" && val != "wall") {
        std::fprintf(stderr, "%s: --clock must be sim or wall, got '%s'\n", kCmd, val.c_str());
        return false;
      }
      o->suite.clock = val;
      o->suite_flags = true;
    } else if (a == "--shard") {
      if (!parse_shard(val, &o->shard, &o->shards)) {
        std::fprintf(stderr, "%s: --shard must be I/N with 0 <= I < N, got '%s'\n", kCmd, val.c_str());
        return false;
      }
    } else if (a == "--shards") {
      if (!parse_number(kCmd, a, val, 1, 10000, &v)) return false;
      o->slurm_opt.shards = static_cast<int>(v);
    } else if (a == "--cpus-per-task") {
      if (!parse_number(kCmd, a, val, 1, 256, &v)) return false;
      o->slurm_opt.cpus_per_task = static_cast<int>(v);
    } else if (a == "--partition") {
      o->slurm_opt.partition = val;
    } else if (a == "--time") {
      o->slurm_opt.time_limit = val;
    } else {
      std::fprintf(stderr, "%s: unknown option '%s'\n", kCmd, a.c_str());
      return false;
    }
  }
  return true;
}

// The missing flights, by shard where the suite was sharded (DIR/shards.txt).
void report_missing(const std::vector<const acc::Run*>& missing, const std::string& dir) {
  if (missing.empty()) return;
  int shards = 0;
  std::ifstream(dir + "/shards.txt") >> shards;
  std::map<int, std::vector<const acc::Run*>> by_shard;
  for (const auto* r : missing) by_shard[shards > 0 ? static_cast<int>(r->index % static_cast<std::size_t>(shards)) : -1].push_back(r);
  std::fprintf(stderr, "%s: %zu flight(s) missing or failed to run:\n", kCmd, missing.size());
  for (const auto& [shard, list] : by_shard) {
    if (shard >= 0) std::fprintf(stderr, "  shard %d/%d: %zu flight(s), e.g.", shard, shards, list.size());
    else std::fprintf(stderr, "  %zu flight(s), e.g.", list.size());
    for (std::size_t i = 0; i < list.size() && i < 3; ++i)
      std::fprintf(stderr, " %s %s seed %llu;", list[i]->row.c_str(), list[i]->method.c_str(),
                   static_cast<unsigned long long>(list[i]->seed));
    std::fprintf(stderr, "\n");
  }
  std::fprintf(stderr, "  fly them with: aware bench accuracy --from %s [--slurm | --shard I/N]\n", dir.c_str());
}

int merge(const acc::Suite& s, const std::vector<acc::Row>& rows, const std::vector<acc::Run>& runs,
          const std::string& dir) {
  std::vector<const acc::Run*> missing;
  std::string error;
  if (!acc::write_report(s, rows, runs, dir, &missing, &error)) {
    std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
    report_missing(missing, dir);
    return 1;
  }
  std::ifstream md(dir + "/ape_table.md");
  std::printf("%s", std::string(std::istreambuf_iterator<char>(md), {}).c_str());
  const std::string plot = "/usr/bin/python3 " + std::string(AWARE_SOURCE_DIR) + "/tools/plots/aware_plots.py accuracy '" +
                           dir + "' > /dev/null";
  std::printf("%s", std::system(plot.c_str()) == 0 ? "\nplots: ape_boxplot.png, ape_by_scene.png, ape_cdf.png\n"
                                                   : "\nplots: not made (python3-matplotlib missing?)\n");
  std::ifstream sp(dir + "/speed.json");
  std::printf("speed: %s", std::string(std::istreambuf_iterator<char>(sp), {}).c_str());
  std::printf("%zu flights; tables in %s/ape_table.{md,csv,json}, flights.csv\n", runs.size(), dir.c_str());
  report_missing(missing, dir);
  return missing.empty() ? 0 : 1;
}

}  // namespace

int bench_accuracy(const std::vector<std::string>& args) {
  Options o;
  bool help = false;
  if (!parse(args, &o, &help)) return 2;
  if (help) {
    usage();
    return 0;
  }
  std::string error;
  std::string dir = !o.merge_dir.empty() ? o.merge_dir : !o.from_dir.empty() ? o.from_dir : o.out_dir;
  if (dir.empty()) {
    std::fprintf(stderr, "%s: --out DIR is required (or --from DIR, --merge DIR)\n", kCmd);
    return 2;
  }
  acc::Suite s = o.suite;
  if (!o.merge_dir.empty() || !o.from_dir.empty()) {
    if (o.suite_flags) {
      std::fprintf(stderr, "%s: --from and --merge take the suite from DIR/suite.txt; drop the suite options\n", kCmd);
      return 2;
    }
    if (!acc::read_suite(dir, &s, &error)) {
      std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
      return 2;
    }
    if (!o.add_methods.empty()) {  // a method joins a suite: its flights are flown, the others kept
      if (o.from_dir.empty()) {
        std::fprintf(stderr, "%s: --add-methods goes with --from DIR\n", kCmd);
        return 2;
      }
      std::string added;
      for (const auto& m : o.add_methods) {
        if (!method_known(m)) return 2;
        if (std::find(s.methods.begin(), s.methods.end(), m) != s.methods.end()) continue;
        s.methods.push_back(m);
        added += (added.empty() ? "" : ", ") + m;
      }
      if (!added.empty()) {
        if (!acc::rewrite_suite(s, dir, &error)) {
          std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
          return 2;
        }
        std::fprintf(stderr, "%s: %s's suite now also flies %s\n", kCmd, dir.c_str(), added.c_str());
      }
    }
  } else {
    if (s.suite == "paper" && !o.seeds_given) s.seeds = 5;
    if (s.methods.empty()) {
      std::fprintf(stderr, "%s: --methods is empty\n", kCmd);
      return 2;
    }
    // Methods that cannot fly here are reported, not faked.
    for (auto it = s.methods.begin(); it != s.methods.end();) {
      if (*it == "aware" && !std::filesystem::exists("models/policy/aware.int8")) {
        s.skipped.push_back("aware (no trained policy in models/policy/aware.int8)");
        it = s.methods.erase(it);
      } else {
        ++it;
      }
    }
    // Every name checked before anything is written into DIR.
    sim::Realism realism;
    if (!sim::load_realism(s.realism, &realism, &error)) {
      std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
      return 2;
    }
    for (const auto& m : s.methods) {
      if (!method_known(m)) return 2;
    }
    for (const auto& name : s.scenes) {
      if (!acc::check_scene(name, &error)) {
        std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
        return 2;
      }
    }
    std::error_code ec;
    std::filesystem::create_directories(dir + "/runs", ec);
    if (ec) {
      std::fprintf(stderr, "%s: %s: cannot create the output directory\n", kCmd, dir.c_str());
      return 2;
    }
    if (!acc::write_suite(s, dir, &error)) {
      std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
      return 2;
    }
  }
  std::vector<acc::Row> rows;
  if (!acc::make_rows(s, dir, &rows, &error)) {
    std::fprintf(stderr, "%s: %s\n", kCmd, error.c_str());
    return 2;
  }
  std::vector<acc::Run> runs = acc::run_list(s, rows, dir);
  if (!o.merge_dir.empty()) return merge(s, rows, runs, dir);
  if (o.slurm) {
    const int rc = acc::submit_slurm(runs, dir, o.slurm_opt);
    return rc != 0 || !o.slurm_opt.wait ? rc : merge(s, rows, runs, dir);
  }
  if (o.shard >= 0) {
    std::vector<acc::Run> slice;
    for (const auto& r : runs)
      if (static_cast<int>(r.index % static_cast<std::size_t>(o.shards)) == o.shard) slice.push_back(r);
    std::ofstream(dir + "/shards.txt") << o.shards << '\n';
    const acc::FlyResult fr = acc::fly(s, slice, o.jobs, true);
    std::printf("shard %d/%d: %zu flights (%zu flown now, %zu kept, %zu failed) in %.0f s; then aware bench accuracy "
                "--merge %s\n",
                o.shard, o.shards, slice.size(), fr.flown, fr.kept, fr.failed, fr.wall_s, dir.c_str());
    return fr.failed == slice.size() && !slice.empty() ? 1 : 0;
  }
  const acc::FlyResult fr = acc::fly(s, runs, o.jobs, true);
  std::printf("%zu flights (%zu flown now, %zu kept from before, %zu failed) in %.0f s\n\n", runs.size(), fr.flown,
              fr.kept, fr.failed, fr.wall_s);
  const int rc = merge(s, rows, runs, dir);
  return fr.failed == runs.size() ? 1 : rc;
}

}  // namespace aware::tools
