#include "tools/bench/accuracy_suite.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <cstring>
#include <sstream>

#include "core/parse.hpp"
#include "tools/sim/planner.hpp"

#ifndef AWARE_SHARED_DIR
#define AWARE_SHARED_DIR "../shared"
#endif

extern char** environ;

namespace aware::tools::accuracy {
namespace {

constexpr const char* kMaps[] = {"mine_drift_jinchuan", "subt_urban_lower_floor_5cm", "livox_hall_corridor_surf"};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + v[i];
  return out;
}

bool write_atomically(const std::string& file, const std::string& text, std::string* error) {
  const std::string tmp = file + ".tmp." + std::to_string(getpid());
  {
    std::ofstream f(tmp);
    f << text;
    if (!f) {
      *error = tmp + ": cannot write";
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    *error = file + ": " + ec.message();
    return false;
  }
  return true;
}

std::string self_exe() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("aware") : p.string();
}

}  // namespace

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

Suite default_suite() {
  Suite s;
  // static:25 extends the paper's sweep (100 to 2000) to where the learned policy's lambda_obs lies.
  s.methods = {"fixed-fast", "fixed-slow", "static:25",   "static:100", "static:500",
               "static:1000", "static:1500", "static:2000", "rule",       "aware"};
  s.scenes = sim::scene_names();
  return s;
}

bool check_scene(const std::string& name, std::string* error) {
  if (sim::is_scene_family(name) || name.rfind("map:", 0) == 0) return true;
  *error = "unknown scene '";  // appended piece by piece: GCC 12 warns (-Wrestrict) on the + chain
  *error += name;
  *error += "' (aware scenes lists them)";
  return false;
}

bool make_rows(const Suite& s, const std::string& out_dir, std::vector<Row>* rows, std::string* error) {
  rows->clear();
  for (const auto& name : s.scenes) {
    if (!check_scene(name, error)) return false;
    rows->push_back({name, name, "", sim::paper_length_m(name) > 0.0});
  }
  if (!s.maps) return true;
  for (const char* m : kMaps) {
    const std::string spec = std::string("map:") + AWARE_SHARED_DIR + "/maps/" + m + ".pcd";
    if (!std::filesystem::exists(spec.substr(4))) continue;
    const std::string pf = out_dir + "/runs/" + m + ".path.txt";
    if (!std::filesystem::exists(pf)) {
      sim::Scene sc;
      if (!sim::open_scene(spec, sim::SceneOptions{}, "", &sc, error)) return false;
      std::ostringstream f;
      f << "# expert path planned through the map's free space\n";
      for (const auto& p : sc.path) f << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
      if (!write_atomically(pf, f.str(), error)) return false;
    }
    rows->push_back({m, spec, pf, false});
  }
  return true;
}

std::vector<Run> run_list(const Suite& s, const std::vector<Row>& rows, const std::string& out_dir) {
  std::vector<Run> runs;
  for (const auto& r : rows)
    for (const auto& m : s.methods)
      for (int k = 1; k <= s.seeds; ++k) {
        Run run;
        run.row = r.name;
        run.spec = r.spec;
        run.method = m;
        run.path_file = r.path_file;
        run.seed = static_cast<std::uint64_t>(k);
        run.index = runs.size();
        std::string mdir = m;
        std::replace(mdir.begin(), mdir.end(), ':', '_');
        run.dir = out_dir + "/runs/" + r.name + "/" + mdir + "/seed" + std::to_string(k);
        runs.push_back(run);
      }
  return runs;
}

std::string suite_text(const Suite& s) {
  std::ostringstream t;
  t << "# aware bench accuracy: the suite flown into this directory (shards, --slurm and --merge read it)\n"
    << "suite = " << s.suite << "\nclock = " << s.clock << "\nseeds = " << s.seeds << "\nmethods = " << join(s.methods)
    << "\nscenes = " << join(s.scenes) << "\nmaps = " << (s.maps ? "yes" : "no") << "\nreference = " << s.reference
    << "\nskipped = " << join(s.skipped) << '\n';
  if (s.suite == "quick") t << "duration_s = " << s.duration_s << '\n';
  t << "realism = " << s.realism << '\n';
  if (!s.obs.empty()) t << "obs = " << s.obs << '\n';  // absent: the defaults (suites before the key)
  return t.str();
}

bool write_suite(const Suite& s, const std::string& out_dir, std::string* error) {
  const std::string file = out_dir + "/suite.txt";
  if (std::filesystem::exists(file)) {
    Suite old;
    if (!read_suite(out_dir, &old, error)) return false;
    if (suite_text(old) != suite_text(s)) {
      *error = file + " holds a different suite than these options (a new --out DIR, or --from " + out_dir +
               " to go on with that one)";
      return false;
    }
    return true;
  }
  return write_atomically(file, suite_text(s), error);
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

std::string json_string(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\": \"");
  if (at == std::string::npos) return "";
  const auto start = at + key.size() + 5;
  return json.substr(start, json.find('"', start) - start);
}

bool rewrite_suite(const Suite& s, const std::string& out_dir, std::string* error) {
  return write_atomically(out_dir + "/suite.txt", suite_text(s), error);
}

bool read_suite(const std::string& out_dir, Suite* s, std::string* error) {
  const std::string file = out_dir + "/suite.txt";
  std::ifstream in(file);
  if (!in) {
    *error = file + ": no suite here (not an aware bench accuracy directory)";
    return false;
  }
  *s = Suite{};
  s->realism = "ideal";  // suites flown before the key existed were ideal
  int keys = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) {
      *error = file + ": bad line '" + line + "'";
      return false;
    }
    const std::string k = line.substr(0, eq), v = line.substr(eq + 3);
    ++keys;
    if (k == "suite") s->suite = v;
    else if (k == "clock") s->clock = v;
    else if (k == "seeds" || k == "duration_s") {
      char why[256];
      std::int64_t n = 0;
      const bool ok = k == "seeds" ? parse_int("seeds", v.c_str(), 1, 100, &n, why, sizeof why)
                                   : parse_real("duration_s", v.c_str(), 1, 36000, &s->duration_s, why, sizeof why);
      if (!ok) {
        *error = file + ": " + why;
        return false;
      }
      if (k == "seeds") s->seeds = static_cast<int>(n);
    }
    else if (k == "methods") s->methods = split_list(v);
    else if (k == "scenes") s->scenes = split_list(v);
    else if (k == "maps") s->maps = v == "yes";
    else if (k == "reference") s->reference = v;
    else if (k == "skipped") s->skipped = split_list(v);
    else if (k == "realism") s->realism = v;
    else if (k == "obs") { s->obs = v; --keys; }  // optional: not one of the seven required keys
    else --keys;
  }
  if (keys < 7 || s->seeds < 1 || s->seeds > 100 || s->methods.empty() || (s->suite != "quick" && s->suite != "paper")) {
    *error = file + ": incomplete or invalid suite";
    return false;
  }
  return true;
}

bool flight_done(const Run& r) {
  std::ifstream in(r.dir + "/status");
  int rc = -1;
  return (in >> rc) && (rc == 0 || rc == 1);
}

FlyResult fly(const Suite& s, const std::vector<Run>& runs, int jobs, bool progress) {
  FlyResult res;
  std::vector<const Run*> pending;
  for (const auto& r : runs) {
    if (flight_done(r)) ++res.kept;
    else pending.push_back(&r);
  }
  const std::string exe = self_exe();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::pair<pid_t, const Run*>> running;
  std::size_t next = 0, done = 0;
  while (done < pending.size()) {
    while (running.size() < static_cast<std::size_t>(jobs) && next < pending.size()) {
      const Run& r = *pending[next++];
      std::error_code ec;
      std::filesystem::remove(r.dir + "/status", ec);
      std::filesystem::create_directories(r.dir, ec);
      std::vector<std::string> a = {exe, "sim", "--scene", r.spec, "--method", r.method, "--seed",
                                    std::to_string(r.seed), "--clock", s.clock, "--out", r.dir};
      if (s.realism != "ideal") {
        a.push_back("--realism");
        a.push_back(s.realism);
      }
      if (!s.obs.empty()) {
        a.push_back("--obs");
        a.push_back(s.obs);
      }
      if (s.suite == "paper") {
        a.push_back("--whole-path");
      } else {
        a.push_back("--duration");
        a.push_back(std::to_string(s.duration_s));
      }
      if (!r.path_file.empty()) {
        a.push_back("--path");
        a.push_back(r.path_file);
      }
      std::vector<char*> argv;
      for (auto& x : a) argv.push_back(x.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      const std::string log = r.dir + "/log.txt";
      posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      pid_t pid = 0;
      if (posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ) != 0) {
        std::ofstream(r.dir + "/status") << "127 0\n";
        ++done;
        ++res.failed;
      } else {
        running.push_back({pid, &r});
      }
      posix_spawn_file_actions_destroy(&fa);
    }
    if (running.empty()) continue;
    int st = 0;
    struct rusage ru {};
    const pid_t pid = wait4(-1, &st, 0, &ru);
    if (pid <= 0) break;
    const auto it = std::find_if(running.begin(), running.end(), [&](const auto& p) { return p.first == pid; });
    if (it == running.end()) continue;
    const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    std::ofstream(it->second->dir + "/status") << rc << ' ' << cpu_s << '\n';
    running.erase(it);
    ++done;
    ++res.flown;
    if (rc != 0) ++res.failed;
    if (progress) {
      std::fprintf(stderr, "\r[%zu/%zu] flown (%zu kept from before), %zu running, %zu failed, %.0f s   ", done,
                   pending.size(), res.kept, running.size(), res.failed,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  if (progress && !pending.empty()) std::fprintf(stderr, "\n");
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace aware::tools::accuracy
