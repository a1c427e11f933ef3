// `aware bench accuracy`: the paper's comparison (APE by method and scene). Every flight is an
// `aware sim` child process (run in parallel with --jobs); the table is the mean APE RMSE over
// seeds, methods as columns, scenes as rows (the eight procedural families plus the real maps).
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/sim/planner.hpp"

#ifndef AWARE_SOURCE_DIR
#define AWARE_SOURCE_DIR "."
#endif
#ifndef AWARE_SHARED_DIR
#define AWARE_SHARED_DIR "../shared"
#endif

extern char** environ;

namespace aware::tools {
namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string slurp(const std::string& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  const char* p = json.c_str() + at + key.size() + 4;
  if (std::strncmp(p, "null", 4) == 0) return std::nan("");
  return std::strtod(p, nullptr);
}

struct Run {
  std::string row, scene_spec, method, path_file, dir;
  std::uint64_t seed;
  double duration_s;
  pid_t pid = 0;
  int status = -1;
  double cpu_s = 0.0;  // user + system time of the flight's process
};

std::string self_exe() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("aware") : p.string();
}

}  // namespace

int bench_accuracy(const std::vector<std::string>& args) {
  std::string suite = "quick", out_dir, clock = "sim";
  int seeds = 2, jobs = 2;
  std::vector<std::string> methods = {"fixed-fast", "fixed-slow", "static:100", "static:500",
                                      "static:1000", "static:1500", "static:2000", "aware"};
  std::vector<std::string> scenes = sim::scene_names();
  bool maps = true;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    double v = 0.0;
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware bench accuracy --suite quick|paper [--seeds K] [--methods LIST] [--scenes LIST]\n"
          "                            [--jobs J] [--no-maps] [--clock sim|wall] --out DIR\n"
          "  The paper's comparison: every scene x method x seed is one closed-loop `aware sim` flight\n"
          "  (quick: 120 s segments; paper: the whole path at about 1 m/s), J at a time. Writes\n"
          "  DIR/ape_table.md (best bold, second underlined), ape_table.csv, ape_table.json and every\n"
          "  flight's files under DIR/runs/. LISTs are comma-separated. Rows: the eight scenes and the\n"
          "  three real maps in ../shared/maps (--no-maps leaves those out). `aware` is skipped while no\n"
          "  trained policy exists. --clock sim (default): compute takes no simulated time, so every\n"
          "  flight is the same on any machine and with any --jobs; --clock wall for timing studies.\n");
      return 0;
    } else if (a == "--no-maps") {
      maps = false;
    } else if (i + 1 >= args.size()) {
      std::fprintf(stderr, "aware bench accuracy: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    } else if (a == "--suite") {
      suite = args[++i];
      if (suite != "quick" && suite != "paper") {
        std::fprintf(stderr, "aware bench accuracy: --suite must be quick or paper\n");
        return 2;
      }
    } else if (a == "--seeds") {
      if (!parse_number("aware bench accuracy", a, args[++i], 1, 100, &v)) return 2;
      seeds = static_cast<int>(v);
    } else if (a == "--jobs") {
      if (!parse_number("aware bench accuracy", a, args[++i], 1, 256, &v)) return 2;
      jobs = static_cast<int>(v);
    } else if (a == "--methods") {
      methods = split(args[++i]);
    } else if (a == "--scenes") {
      scenes = split(args[++i]);
      maps = false;
    } else if (a == "--out") {
      out_dir = args[++i];
    } else if (a == "--clock") {
      clock = args[++i];
      if (clock != "sim" && clock != "wall") {
        std::fprintf(stderr, "aware bench accuracy: --clock must be sim or wall, got '%s'\n", clock.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware bench accuracy: unknown option '%s'\n", a.c_str());
      return 2;
    }
  }
  if (out_dir.empty()) {
    std::fprintf(stderr, "aware bench accuracy: --out DIR is required\n");
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir + "/runs", ec);
  if (ec) {
    std::fprintf(stderr, "aware bench accuracy: %s: cannot create the output directory\n", out_dir.c_str());
    return 2;
  }
  // Methods that cannot run here are reported, not faked.
  std::vector<std::string> skipped;
  methods.erase(std::remove_if(methods.begin(), methods.end(), [&](const std::string& m) {
                  if (m == "aware" && !std::filesystem::exists("models/policy/aware.int8")) {
                    skipped.push_back("aware (no trained policy in models/policy/aware.int8)");
                    return true;
                  }
                  return false;
                }),
                methods.end());
  // Rows: scenes, then the real maps with an expert path planned once here.
  struct Row {
    std::string name, spec, path_file;
    double paper_length_m;
  };
  std::vector<Row> rows;
  for (const auto& s : scenes) {
    if (sim::paper_length_m(s) <= 0.0 && s.rfind("map:", 0) != 0) {
      std::fprintf(stderr, "aware bench accuracy: unknown scene '%s' (aware scenes lists them)\n", s.c_str());
      return 2;
    }
    rows.push_back({s, s, "", sim::paper_length_m(s)});
  }
  if (maps) {
    for (const char* m : {"mine_drift_jinchuan", "subt_urban_lower_floor_5cm", "livox_hall_corridor_surf"}) {
      const std::string spec = std::string("map:") + AWARE_SHARED_DIR + "/maps/" + m + ".pcd";
      if (!std::filesystem::exists(spec.substr(4))) continue;
      sim::Scene sc;
      std::string error;
      if (!sim::open_scene(spec, sim::SceneOptions{}, "", &sc, &error)) {
        std::fprintf(stderr, "aware bench accuracy: %s\n", error.c_str());
        continue;
      }
      const std::string pf = out_dir + "/runs/" + m + ".path.txt";
      std::ofstream f(pf);
      f << "# expert path planned through the map's free space\n";
      for (const auto& p : sc.path) f << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
      rows.push_back({m, spec, pf, sc.path_length_m});
    }
  }
  std::vector<Run> runs;
  for (const auto& r : rows)
    for (const auto& m : methods)
      for (int k = 1; k <= seeds; ++k) {
        Run run;
        run.row = r.name;
        run.scene_spec = r.spec;
        run.method = m;
        run.path_file = r.path_file;
        run.seed = static_cast<std::uint64_t>(k);
        run.duration_s = suite == "quick" ? 120.0 : std::max(30.0, r.paper_length_m / 1.0);
        std::string mdir = m;
        std::replace(mdir.begin(), mdir.end(), ':', '_');
        run.dir = out_dir + "/runs/" + r.name + "/" + mdir + "/seed" + std::to_string(k);
        runs.push_back(run);
      }
  const std::string exe = self_exe();
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t next = 0, done = 0, running = 0, failed = 0;
  auto progress = [&] {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "\r[%zu/%zu] done, %zu running, %zu failed, %.0f s elapsed   ", done, runs.size(), running,
                 failed, el);
  };
  while (done < runs.size()) {
    while (running < static_cast<std::size_t>(jobs) && next < runs.size()) {
      Run& r = runs[next++];
      std::filesystem::create_directories(r.dir, ec);
      std::vector<std::string> argv_s = {exe, "sim", "--scene", r.scene_spec, "--method", r.method, "--seed",
                                         std::to_string(r.seed), "--duration", std::to_string(r.duration_s),
                                         "--clock", clock, "--out", r.dir};
      if (!r.path_file.empty()) {
        argv_s.push_back("--path");
        argv_s.push_back(r.path_file);
      }
      std::vector<char*> argv;
      for (auto& s : argv_s) argv.push_back(s.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      const std::string log = r.dir + "/log.txt";
      posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (posix_spawn(&r.pid, exe.c_str(), &fa, nullptr, argv.data(), environ) != 0) {
        r.status = 127;
        ++done;
        ++failed;
      } else {
        ++running;
      }
      posix_spawn_file_actions_destroy(&fa);
    }
    int st = 0;
    struct rusage ru {};
    const pid_t pid = wait4(-1, &st, 0, &ru);
    if (pid <= 0) break;
    for (auto& r : runs) {
      if (r.pid != pid) continue;
      r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      r.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
      --running;
      ++done;
      if (r.status != 0) ++failed;
    }
    progress();
  }
  std::fprintf(stderr, "\n");
  // Aggregate: mean APE RMSE over seeds per (row, method).
  std::map<std::pair<std::string, std::string>, std::vector<double>> ape;
  for (const auto& r : runs) {
    const double v = r.status == 0 ? json_number(slurp(r.dir + "/metrics.json"), "ape_rmse_m") : std::nan("");
    ape[{r.row, r.method}].push_back(v);
  }
  auto mean_of = [&](const std::string& row, const std::string& m) {
    const auto& v = ape[{row, m}];
    double s = 0.0;
    for (double x : v) {
      if (!std::isfinite(x)) return std::nan("");
      s += x;
    }
    return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
  };
  std::ofstream md(out_dir + "/ape_table.md"), csv(out_dir + "/ape_table.csv"), js(out_dir + "/ape_table.json");
  md << "APE RMSE (m), mean over " << seeds << " seed(s), suite " << suite << ", clock " << clock
     << ". Lower is better; **best**, <u>second</u>.\n\n| scene |";
  csv << "scene";
  for (const auto& m : methods) {
    md << ' ' << m << " |";
    csv << ',' << m;
  }
  md << "\n|---|";
  for (std::size_t i = 0; i < methods.size(); ++i) md << "---|";
  md << '\n';
  csv << '\n';
  js << "{\"suite\": \"" << suite << "\", \"clock\": \"" << clock << "\", \"seeds\": " << seeds << ", \"metric\": \"ape_rmse_m\", \"skipped\": [";
  for (std::size_t i = 0; i < skipped.size(); ++i) js << (i ? ", " : "") << '"' << skipped[i] << '"';
  js << "], \"rows\": {";
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    const auto& row = rows[ri].name;
    std::vector<double> vals;
    for (const auto& m : methods) vals.push_back(mean_of(row, m));
    std::vector<double> sorted;
    for (double v : vals) {
      if (std::isfinite(v)) sorted.push_back(v);
    }
    std::sort(sorted.begin(), sorted.end());
    md << "| " << row << " |";
    csv << row;
    js << (ri ? ", " : "") << '"' << row << "\": {";
    for (std::size_t i = 0; i < vals.size(); ++i) {
      char cell[64];
      if (std::isfinite(vals[i])) std::snprintf(cell, sizeof cell, "%.3f", vals[i]);
      else std::snprintf(cell, sizeof cell, "fail");
      std::string c = cell;
      if (!sorted.empty() && std::isfinite(vals[i]) && vals[i] == sorted[0]) c = "**" + c + "**";
      else if (sorted.size() > 1 && std::isfinite(vals[i]) && vals[i] == sorted[1]) c = "<u>" + c + "</u>";
      md << ' ' << c << " |";
      csv << ',' << cell;
      js << (i ? ", " : "") << '"' << methods[i] << "\": " << (std::isfinite(vals[i]) ? std::string(cell) : "null");
    }
    md << '\n';
    csv << '\n';
    js << '}';
  }
  // Speed: CPU seconds per simulated second, per row and in all (the closed loop on one core:
  // render, LIO and the decision loop; each flight is one single-threaded process).
  double cpu_all = 0.0, flown_all = 0.0;
  std::map<std::string, std::pair<double, double>> speed;  // row -> (cpu, flown)
  for (const auto& r : runs) {
    if (r.status != 0) continue;
    cpu_all += r.cpu_s;
    flown_all += r.duration_s;
    speed[r.row].first += r.cpu_s;
    speed[r.row].second += r.duration_s;
  }
  auto factor = [](double cpu, double flown) { return cpu > 0.0 ? flown / cpu : 0.0; };
  const double factor_all = factor(cpu_all, flown_all);
  js << "}, \"cpu_s\": " << cpu_all << ", \"flown_s\": " << flown_all << ", \"realtime_factor_per_core\": " << factor_all
     << ", \"realtime_factor_by_row\": {";
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    const auto& sp = speed[rows[ri].name];
    js << (ri ? ", " : "") << '"' << rows[ri].name << "\": " << factor(sp.first, sp.second);
  }
  js << "}}\n";
  for (const auto& s : skipped) md << "\nSkipped: " << s << '\n';
  md.close();
  std::printf("%s", slurp(out_dir + "/ape_table.md").c_str());
  // Plots (box plots and error CDF) when Debian's python3-matplotlib is there.
  const std::string plot = "/usr/bin/python3 " + std::string(AWARE_SOURCE_DIR) + "/tools/plots/aware_plots.py accuracy '" +
                           out_dir + "' > /dev/null";
  const bool plotted = std::system(plot.c_str()) == 0;
  std::printf("%s", plotted ? "plots: ape_boxplot.png, ape_cdf.png\n" : "plots: not made (python3-matplotlib missing?)\n");
  std::printf("\nspeed (simulated s per CPU s, one process per flight):");
  for (const auto& row : rows) {
    const auto& sp = speed[row.name];
    if (sp.first > 0.0) std::printf(" %s %.1fx;", row.name.c_str(), factor(sp.first, sp.second));
  }
  std::printf("\n  in all %.0f CPU s for %.0f s flown: %.2fx real time per core\n", cpu_all, flown_all, factor_all);
  std::printf("\n%zu flights, %zu failed, %.0f s; tables in %s/ape_table.{md,csv,json}\n", runs.size(), failed,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), out_dir.c_str());
  return failed == runs.size() ? 1 : 0;
}

}  // namespace aware::tools
