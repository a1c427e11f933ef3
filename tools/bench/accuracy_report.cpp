// The comparison tables of `aware bench accuracy`, built from the flights' files alone.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "tools/bench/accuracy_suite.hpp"
#include "tools/eval/stats.hpp"

namespace aware::tools::accuracy {
namespace {

constexpr double kFairProgress = 0.8;  // a flight below this share of its plan is flagged (metrics.json stop_reason)

// What the method did (metrics.json keys, also flights.csv's columns and ape_table.json's `behaviour`), and how
// the behaviour table prints each: the paper's "r_obs_real" table and the predictor's gap.
constexpr const char* kBehaviourKeys[] = {"lambda_obs_mean", "yaw_rate_abs_mean", "heading_gap_deg_median",
                                          "obs_gain_over_2_frac"};
constexpr const char* kBehaviourMd[] = {"%.0f", "%.3f", "%.0f", "%.2f"};
constexpr std::size_t kBehaviour = std::size(kBehaviourKeys);
using Behaviour = std::array<double, kBehaviour>;
constexpr Behaviour kNoBehaviour{NAN, NAN, NAN, NAN};

struct Flight {
  const Run* run = nullptr;
  bool present = false;  // flown (status 0 or 1) with a metrics.json
  int rc = -1;
  double cpu_s = 0.0;
  double ape_m = NAN, ape_max_m = NAN, drift_pct = NAN, progress = NAN, path_m = NAN, flown_s = NAN, clearance_m = NAN;
  int collisions = 0;
  bool diverged = false;
  Behaviour behaviour = kNoBehaviour;
  std::string stop_reason;
  bool fair() const { return !(progress < kFairProgress); }  // NaN (wall-push) counts as fair
};

Flight read_flight(const Run& r) {
  Flight f;
  f.run = &r;
  std::ifstream st(r.dir + "/status");
  if (!(st >> f.rc) || (f.rc != 0 && f.rc != 1)) return f;
  st >> f.cpu_s;
  const std::string m = slurp(r.dir + "/metrics.json");
  if (m.empty()) return f;
  f.present = true;
  f.ape_m = json_number(m, "ape_rmse_m");
  f.ape_max_m = json_number(m, "ape_max_m");
  f.drift_pct = json_number(m, "drift_rate_pct");
  f.progress = json_number(m, "path_progress");
  f.path_m = json_number(m, "path_length_m");
  f.flown_s = json_number(m, "duration_s");
  f.clearance_m = json_number(m, "min_clearance_m");
  f.collisions = static_cast<int>(json_number(m, "collisions"));
  f.diverged = m.find("\"diverged\": true") != std::string::npos;
  f.stop_reason = json_string(m, "stop_reason");
  for (std::size_t k = 0; k < kBehaviour; ++k) f.behaviour[k] = json_number(m, kBehaviourKeys[k]);
  return f;
}

// One table cell: a method's flights in one row, over the seeds.
struct Cell {
  std::vector<double> ape;  // finite APE per seed, in seed order
  std::vector<double> ape_by_seed;  // NaN where a flight failed or is missing
  std::vector<bool> short_by_seed;  // the flight flew under kFairProgress of its plan
  double mean = NAN, median = NAN;
  eval::Interval ci{NAN, NAN};
  int failed = 0, unfair = 0, missing = 0;
  double progress_min = NAN;
  Behaviour behaviour = kNoBehaviour;  // means over the flown seeds
  bool eligible() const { return failed == 0 && unfair == 0 && missing == 0 && std::isfinite(mean); }
};

std::string fmt(double v, const char* f = "%.3f") {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string cell_text(const Cell& c, int seeds) {
  if (c.missing == seeds) return "missing";
  if (c.ape.empty()) return "fail";
  return fmt(c.mean) + " [" + fmt(c.ci.lo, "%.2f") + ", " + fmt(c.ci.hi, "%.2f") + "] ~" + fmt(c.median);
}

struct Table {
  std::vector<std::vector<Cell>> cells;  // [row][method]
  std::vector<int> best, second;         // per row: method index or -1
  std::vector<bool> separated;           // best's interval clear of the second's
};

Table build_table(const Suite& s, const std::vector<Row>& rows, const std::map<std::pair<std::string, std::string>,
                                                                               std::vector<Flight>>& by_cell) {
  Table t;
  for (const auto& row : rows) {
    std::vector<Cell> line;
    for (const auto& m : s.methods) {
      Cell c;
      const auto it = by_cell.find({row.name, m});
      for (const Flight& f : it->second) {
        c.short_by_seed.push_back(f.present && !f.fair());
        if (!f.present) {
          ++c.missing;
          c.ape_by_seed.push_back(NAN);
          continue;
        }
        c.ape_by_seed.push_back(f.ape_m);
        if (!std::isfinite(f.ape_m)) {
          ++c.failed;
          continue;
        }
        c.ape.push_back(f.ape_m);
        if (!f.fair()) ++c.unfair;
        if (std::isfinite(f.progress)) c.progress_min = std::isfinite(c.progress_min) ? std::min(c.progress_min, f.progress) : f.progress;
      }
      for (std::size_t k = 0; k < kBehaviour; ++k) {
        std::vector<double> v;
        for (const Flight& f : it->second)
          if (f.present && std::isfinite(f.behaviour[k])) v.push_back(f.behaviour[k]);
        if (!v.empty()) c.behaviour[k] = eval::mean(v);
      }
      if (!c.ape.empty()) {
        c.mean = eval::mean(c.ape);
        c.median = eval::median(c.ape);
        c.ci = eval::bootstrap_mean_interval(c.ape);
      }
      line.push_back(c);
    }
    // Best and second by mean among cells whose every seed flew fairly and has an estimate.
    std::vector<int> order;
    for (int i = 0; i < static_cast<int>(line.size()); ++i)
      if (line[i].eligible()) order.push_back(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return line[a].mean < line[b].mean; });
    t.best.push_back(order.size() > 0 ? order[0] : -1);
    t.second.push_back(order.size() > 1 ? order[1] : -1);
    t.separated.push_back(order.size() > 1 && !eval::intervals_overlap(line[order[0]].ci, line[order[1]].ci));
    t.cells.push_back(line);
  }
  return t;
}

struct Paired {
  int wins = 0, n = 0, short_pairs = 0;  // short_pairs: either flight under kFairProgress of its plan
  double ratio_median = NAN, p = NAN;
};

Paired pair_with(const Cell& c, const Cell& ref) {
  Paired out;
  std::vector<double> x, y, ratios;
  for (std::size_t k = 0; k < c.ape_by_seed.size() && k < ref.ape_by_seed.size(); ++k) {
    const double a = c.ape_by_seed[k], b = ref.ape_by_seed[k];
    if (!std::isfinite(a) || !std::isfinite(b)) continue;
    x.push_back(a);
    y.push_back(b);
    ++out.n;
    if (c.short_by_seed[k] || ref.short_by_seed[k]) ++out.short_pairs;
    if (a < b) ++out.wins;
    if (b > 0.0) ratios.push_back(a / b);
  }
  if (out.n == 0) return out;
  out.ratio_median = eval::median(ratios);
  out.p = eval::wilcoxon_signed_rank(x, y).p_two_sided;
  return out;
}

// Summary over rows: the cell means of the procedural rows (mean, median, geometric mean) and
// each method's mean rank over all rows where every method has a mean.
struct Summary {
  std::vector<double> mean, median, gmean, rank;
};

Summary summarize(const Suite& s, const std::vector<Row>& rows, const Table& t) {
  Summary out;
  const std::size_t nm = s.methods.size();
  std::vector<double> rank_sum(nm, 0.0);
  int ranked_rows = 0;
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    std::vector<double> means;
    for (const Cell& c : t.cells[ri]) means.push_back(c.mean);
    if (std::any_of(means.begin(), means.end(), [](double v) { return !std::isfinite(v); })) continue;
    const std::vector<double> r = eval::ranks_with_ties(means);
    for (std::size_t m = 0; m < nm; ++m) rank_sum[m] += r[m];
    ++ranked_rows;
  }
  for (std::size_t m = 0; m < nm; ++m) {
    std::vector<double> v;
    bool complete = true;
    for (std::size_t ri = 0; ri < rows.size(); ++ri) {
      if (!rows[ri].procedural) continue;
      if (!std::isfinite(t.cells[ri][m].mean)) complete = false;
      v.push_back(t.cells[ri][m].mean);
    }
    const bool ok = complete && !v.empty();
    out.mean.push_back(ok ? eval::mean(v) : NAN);
    out.median.push_back(ok ? eval::median(v) : NAN);
    out.gmean.push_back(ok ? eval::geometric_mean(v) : NAN);
    out.rank.push_back(ranked_rows > 0 ? rank_sum[m] / ranked_rows : NAN);
  }
  return out;
}

void write_markdown(const Suite& s, const std::vector<Row>& rows, const Table& t, const Summary& sum,
                    const std::string& file) {
  std::ofstream md(file);
  const int ref = static_cast<int>(std::find(s.methods.begin(), s.methods.end(), s.reference) - s.methods.begin());
  md << "APE RMSE (m) over " << s.seeds << " seed(s), suite " << s.suite << ", clock " << s.clock << ", realism "
     << s.realism
     << ": mean [95 % bootstrap interval of the mean] ~median. Lower is better; **best**, <u>second</u> by mean;\n"
     << "(≈) where the best's interval overlaps the second's (not separated); † a seed flew under "
     << kFairProgress << " of its plan (path_progress; not ranked); ‡ a flight without an estimate (not ranked).\n\n| scene |";
  for (const auto& m : s.methods) md << ' ' << m << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < s.methods.size(); ++i) md << "---|";
  md << '\n';
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    md << "| " << rows[ri].name << (t.best[ri] >= 0 && t.second[ri] >= 0 && !t.separated[ri] ? " (≈)" : "") << " |";
    for (std::size_t m = 0; m < s.methods.size(); ++m) {
      const Cell& c = t.cells[ri][m];
      std::string text = cell_text(c, s.seeds);
      if (static_cast<int>(m) == t.best[ri]) text = "**" + text + "**";
      else if (static_cast<int>(m) == t.second[ri]) text = "<u>" + text + "</u>";
      if (c.unfair) text += " †" + std::to_string(c.unfair);
      if (c.failed) text += " ‡" + std::to_string(c.failed);
      md << ' ' << text << " |";
    }
    md << '\n';
  }
  auto summary_row = [&](const char* name, const std::vector<double>& v, const char* f) {
    md << "| " << name << " |";
    for (double x : v) md << ' ' << (std::isfinite(x) ? fmt(x, f) : std::string("-")) << " |";
    md << '\n';
  };
  summary_row("mean (procedural)", sum.mean, "%.3f");
  summary_row("median (procedural)", sum.median, "%.3f");
  summary_row("geometric mean (procedural)", sum.gmean, "%.3f");
  summary_row("mean rank (all rows)", sum.rank, "%.2f");
  if (ref < static_cast<int>(s.methods.size())) {
    md << "\nPaired with " << s.reference << " on the same seeds: wins (lower APE) / seeds, median APE ratio "
       << "(method / " << s.reference << "), Wilcoxon signed-rank p (two-sided; with " << s.seeds
       << " seeds the smallest possible p is " << fmt(std::ldexp(2.0, -s.seeds), "%.3g")
       << "); †k: k pairs with a flight under " << kFairProgress << " of its plan.\n\n| scene |";
    for (std::size_t m = 0; m < s.methods.size(); ++m)
      if (static_cast<int>(m) != ref) md << ' ' << s.methods[m] << " |";
    md << "\n|---|";
    for (std::size_t m = 1; m < s.methods.size(); ++m) md << "---|";
    md << '\n';
    for (std::size_t ri = 0; ri < rows.size(); ++ri) {
      md << "| " << rows[ri].name << " |";
      for (std::size_t m = 0; m < s.methods.size(); ++m) {
        if (static_cast<int>(m) == ref) continue;
        const Paired p = pair_with(t.cells[ri][m], t.cells[ri][static_cast<std::size_t>(ref)]);
        if (p.n == 0) md << " - |";
        else
          md << ' ' << p.wins << '/' << p.n << ", " << fmt(p.ratio_median, "%.2f") << "x, p " << fmt(p.p, "%.3f")
             << (p.short_pairs ? " †" + std::to_string(p.short_pairs) : std::string()) << " |";
      }
      md << '\n';
    }
  }
  else {
    md << "\nNo paired comparison: the reference " << s.reference << " is not among the methods (--reference).\n";
  }
  md << "\nWhat each method did, means over the seeds flown: lambda_obs (mean over the flight), |yaw rate| (rad/s),\n"
     << "the median gap between the sweep's best heading and the yaw (deg), and the share of frames where the best\n"
     << "heading scores at most half of the current one (J(best) <= 0.5 J(current)). The fixed-rate methods set the yaw\n"
     << "rate themselves: their lambda_obs is the static weight they carry, unused.\n\n| scene |";
  for (const auto& m : s.methods) md << ' ' << m << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < s.methods.size(); ++i) md << "---|";
  md << '\n';
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    md << "| " << rows[ri].name << " |";
    for (const Cell& c : t.cells[ri]) {
      for (std::size_t k = 0; k < kBehaviour; ++k) {
        const double v = c.behaviour[k];
        md << (k ? " / " : " ") << (std::isfinite(v) ? fmt(v, kBehaviourMd[k]) : std::string("-"));
      }
      md << " |";
    }
    md << '\n';
  }
  for (const auto& sk : s.skipped) md << "\nSkipped: " << sk << '\n';
}

void write_json(const Suite& s, const std::vector<Row>& rows, const Table& t, const Summary& sum, const std::string& file) {
  std::ofstream js(file);
  const int ref = static_cast<int>(std::find(s.methods.begin(), s.methods.end(), s.reference) - s.methods.begin());
  js << "{\"suite\": \"" << s.suite << "\", \"clock\": \"" << s.clock << "\", \"realism\": \"" << s.realism
     << "\", \"seeds\": " << s.seeds
     << ", \"metric\": \"ape_rmse_m\", \"reference\": \"" << s.reference << "\", \"skipped\": [";
  for (std::size_t i = 0; i < s.skipped.size(); ++i) js << (i ? ", " : "") << '"' << s.skipped[i] << '"';
  js << "], \"rows\": {";  // the cell means, as before
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    js << (ri ? ", " : "") << '"' << rows[ri].name << "\": {";
    for (std::size_t m = 0; m < s.methods.size(); ++m)
      js << (m ? ", " : "") << '"' << s.methods[m] << "\": " << fmt(t.cells[ri][m].mean, "%.6g");
    js << '}';
  }
  js << "}, \"cells\": {";
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    js << (ri ? ", " : "") << '"' << rows[ri].name << "\": {";
    for (std::size_t m = 0; m < s.methods.size(); ++m) {
      const Cell& c = t.cells[ri][m];
      js << (m ? ", " : "") << '"' << s.methods[m] << "\": {\"mean\": " << fmt(c.mean, "%.6g")
         << ", \"median\": " << fmt(c.median, "%.6g") << ", \"ci95\": [" << fmt(c.ci.lo, "%.6g") << ", "
         << fmt(c.ci.hi, "%.6g") << "], \"ape_by_seed\": [";
      for (std::size_t k = 0; k < c.ape_by_seed.size(); ++k) js << (k ? ", " : "") << fmt(c.ape_by_seed[k], "%.6g");
      js << "], \"failed\": " << c.failed << ", \"missing\": " << c.missing << ", \"below_progress\": " << c.unfair
         << ", \"progress_min\": " << fmt(c.progress_min, "%.4g") << ", \"ranked\": " << (c.eligible() ? "true" : "false")
         << ", \"behaviour\": {";
      for (std::size_t k = 0; k < kBehaviour; ++k)
        js << (k ? ", " : "") << '"' << kBehaviourKeys[k] << "\": " << fmt(c.behaviour[k], "%.6g");
      js << '}';
      if (ref < static_cast<int>(s.methods.size()) && static_cast<int>(m) != ref) {
        const Paired p = pair_with(c, t.cells[ri][static_cast<std::size_t>(ref)]);
        js << ", \"paired\": {\"wins\": " << p.wins << ", \"n\": " << p.n << ", \"short_pairs\": " << p.short_pairs
           << ", \"ratio_median\": "
           << fmt(p.ratio_median, "%.6g") << ", \"wilcoxon_p\": " << fmt(p.p, "%.6g") << '}';
      }
      js << '}';
    }
    js << "}";
  }
  js << "}, \"best\": {";
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    auto name_of = [&](int i) { return i >= 0 ? '"' + s.methods[static_cast<std::size_t>(i)] + '"' : std::string("null"); };
    js << (ri ? ", " : "") << '"' << rows[ri].name << "\": {\"best\": " << name_of(t.best[ri])
       << ", \"second\": " << name_of(t.second[ri]) << ", \"separated\": " << (t.separated[ri] ? "true" : "false") << '}';
  }
  js << "}, \"summary\": {";
  const char* names[] = {"mean_procedural", "median_procedural", "geometric_mean_procedural", "mean_rank"};
  const std::vector<double>* vals[] = {&sum.mean, &sum.median, &sum.gmean, &sum.rank};
  for (int k = 0; k < 4; ++k) {
    js << (k ? ", " : "") << '"' << names[k] << "\": {";
    for (std::size_t m = 0; m < s.methods.size(); ++m)
      js << (m ? ", " : "") << '"' << s.methods[m] << "\": " << fmt((*vals[k])[m], "%.6g");
    js << '}';
  }
  js << "}}\n";
}

void write_csv(const Suite& s, const std::vector<Row>& rows, const Table& t, const std::string& file) {
  std::ofstream csv(file);
  csv << "scene";
  for (const auto& m : s.methods) csv << ',' << m;
  csv << '\n';
  for (std::size_t ri = 0; ri < rows.size(); ++ri) {
    csv << rows[ri].name;
    for (const Cell& c : t.cells[ri]) csv << ',' << (std::isfinite(c.mean) ? fmt(c.mean) : std::string("fail"));
    csv << '\n';
  }
}

}  // namespace

bool write_report(const Suite& s, const std::vector<Row>& rows, const std::vector<Run>& runs, const std::string& out_dir,
                  std::vector<const Run*>* missing, std::string* error) {
  std::map<std::pair<std::string, std::string>, std::vector<Flight>> by_cell;
  std::ofstream fl(out_dir + "/flights.csv");
  fl << "scene,method,seed,status,ape_rmse_m,ape_max_m,drift_rate_pct,path_progress,stop_reason,path_length_m,"
        "duration_s,collisions,min_clearance_m,diverged";
  for (const char* k : kBehaviourKeys) fl << ',' << k;
  fl << '\n';
  double cpu = 0.0, flown = 0.0;
  std::size_t present = 0;
  for (const auto& r : runs) {
    const Flight f = read_flight(r);
    by_cell[{r.row, r.method}].push_back(f);
    if (!f.present) {
      missing->push_back(&r);
      continue;
    }
    ++present;
    cpu += f.cpu_s;
    if (std::isfinite(f.flown_s)) flown += f.flown_s;
    fl << r.row << ',' << r.method << ',' << r.seed << ',' << f.rc << ',' << fmt(f.ape_m, "%.6g") << ','
       << fmt(f.ape_max_m, "%.6g") << ',' << fmt(f.drift_pct, "%.6g") << ',' << fmt(f.progress, "%.6g") << ','
       << f.stop_reason << ',' << fmt(f.path_m, "%.6g") << ',' << fmt(f.flown_s, "%.6g") << ',' << f.collisions << ','
       << fmt(f.clearance_m, "%.6g") << ',' << (f.diverged ? "true" : "false");
    for (double v : f.behaviour) fl << ',' << fmt(v, "%.6g");
    fl << '\n';
  }
  if (present == 0) {
    *error = out_dir + ": no flown flights to report";
    return false;
  }
  const Table t = build_table(s, rows, by_cell);
  const Summary sum = summarize(s, rows, t);
  write_markdown(s, rows, t, sum, out_dir + "/ape_table.md");
  write_json(s, rows, t, sum, out_dir + "/ape_table.json");
  write_csv(s, rows, t, out_dir + "/ape_table.csv");
  // The machine-dependent part on its own: CPU seconds per simulated second (one process per flight).
  std::ofstream(out_dir + "/speed.json") << "{\"flights\": " << present << ", \"cpu_s\": " << fmt(cpu, "%.1f")
                                          << ", \"flown_s\": " << fmt(flown, "%.1f") << ", \"cpu_s_per_sim_s\": "
                                          << fmt(flown > 0 ? cpu / flown : NAN, "%.4f") << "}\n";
  return true;
}

}  // namespace aware::tools::accuracy
