// `aware bench mpc --data CSV [--json] [--repeats R]`: solves the reference problem at every step
// of the CSV and compares u0 with u0*. Timing as in ../shared/bench: the median of R repeats of
// each step, then the mean and max over the steps.
#include <algorithm>
#include <iterator>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "tools/alloc/alloc_counter.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/bench/mpc_reference.hpp"

namespace aware::tools {
namespace {

struct RunFigures {
  bool corridor = false;
  int steps = 0;
  double mean_us = 0.0, max_us = 0.0, iters_mean = 0.0;
  int iters_max = 0;
  double max_u0_err = 0.0;
  double mallocs_per_solve = 0.0;
  int not_converged = 0;
};

RunFigures run(ReferenceSolver& solver, const MpcReference& ref, bool corridor, int repeats,
               const tasks::mpc::QpSettings& st) {
  RunFigures f;
  f.corridor = corridor;
  std::vector<double> samples(static_cast<std::size_t>(repeats));
  double sum_us = 0.0, sum_it = 0.0;
  std::uint64_t allocs = 0;
  for (const auto& row : ref.rows) {
    if (row.corridor != corridor) continue;
    int iters = 0;
    tasks::mpc::QpStatus status{};
    Vec4 u0 = Vec4::Zero();
    for (int r = 0; r < repeats; ++r) {
      const auto before = test::alloc_counts().total;
      const auto t0 = std::chrono::steady_clock::now();
      u0 = solver.solve(row.x0, corridor, st, &iters, &status);
      const auto t1 = std::chrono::steady_clock::now();
      allocs += test::alloc_counts().total - before;
      samples[static_cast<std::size_t>(r)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    }
    std::nth_element(samples.begin(), samples.begin() + repeats / 2, samples.end());
    const double med = samples[static_cast<std::size_t>(repeats / 2)];
    sum_us += med;
    f.max_us = std::max(f.max_us, med);
    sum_it += iters;
    f.iters_max = std::max(f.iters_max, iters);
    f.max_u0_err = std::max(f.max_u0_err, (u0 - row.u0).cwiseAbs().maxCoeff());
    if (status != tasks::mpc::QpStatus::kConverged) ++f.not_converged;
    ++f.steps;
  }
  if (f.steps > 0) {
    f.mean_us = sum_us / f.steps;
    f.iters_mean = sum_it / f.steps;
    f.mallocs_per_solve = static_cast<double>(allocs) / (static_cast<double>(f.steps) * repeats);
  }
  return f;
}

RunFigures dispatch(bool augmented, const MpcReference& ref, bool corridor, int repeats,
                    const tasks::mpc::QpSettings& st) {
  ReferenceSolver* solver = reference_solver(ref.horizon, augmented, ref.qf);
  return solver != nullptr ? run(*solver, ref, corridor, repeats, st) : RunFigures{};
}

// Allocations are reported as null where they were not counted (sanitizer builds), never as 0.
std::string mallocs(const RunFigures& f) {
  if (!test::alloc_counting()) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", f.mallocs_per_solve);
  return b;
}

void print_json_fields(const RunFigures& f) {
  std::printf("\"corridor\": %s, \"steps\": %d, \"mean_us\": %.1f, \"max_us\": %.1f, \"iters_mean\": %.2f, "
              "\"iters_max\": %d, \"max_u0_err\": %.3g, \"mallocs_per_solve\": %s, \"not_converged\": %d",
              f.corridor ? "true" : "false", f.steps, f.mean_us, f.max_us, f.iters_mean, f.iters_max, f.max_u0_err,
              mallocs(f).c_str(), f.not_converged);
}

}  // namespace

int bench_mpc(const std::vector<std::string>& args) {
  std::string data;
  bool json = false;
  int repeats = 5;
  tasks::mpc::QpSettings st;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* flag) -> const std::string* {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "aware bench mpc: %s needs a value\n", flag);
        return nullptr;
      }
      return &args[++i];
    };
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware bench mpc --data CSV [--json] [--repeats R] [--max-iters K] [--tol T] [--init-slack S]\n"
          "  Solves the reference MPC problem (../shared/bench/README.md) at every step of CSV with the\n"
          "  Riccati interior-point solver and compares u0 with the CSV's u0*. Time per step is the\n"
          "  median of R repeats (default 5); mean_us and max_us are over the steps. The first object\n"
          "  fields are the corridor-on run; \"corridor_off\" holds the other. The problem is posed as\n"
          "  it is (x = [p, v, a], [yaw]); \"flight_model\" repeats the corridor-on run with the flight\n"
          "  MPC's models, which carry the previous input in the state for the increment cost (zero here).\n");
      return 0;
    } else if (a == "--data") {
      const auto* v = value("--data");
      if (v == nullptr) return 2;
      data = *v;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--repeats") {
      const auto* v = value("--repeats");
      if (v == nullptr) return 2;
      if (!parse_integer("aware bench mpc", a, *v, 1, 1000, &repeats)) return 2;
    } else if (a == "--max-iters") {
      const auto* v = value("--max-iters");
      if (v == nullptr) return 2;
      if (!parse_integer("aware bench mpc", a, *v, 1, 1000, &st.max_iters)) return 2;
    } else if (a == "--init-slack") {
      const auto* v = value("--init-slack");
      if (v == nullptr) return 2;
      if (!parse_number("aware bench mpc", a, *v, 1e-9, 1e6, &st.init_slack)) return 2;
    } else if (a == "--tol") {
      const auto* v = value("--tol");
      if (v == nullptr) return 2;
      double t = 0.0;
      if (!parse_number("aware bench mpc", a, *v, 1e-12, 0.5, &t)) return 2;
      st.tol_stat = t;
      st.tol_ineq = t * 1e-1;
      st.tol_comp = t * 1e-1;
    } else {
      std::fprintf(stderr, "aware bench mpc: unknown option '%s'\n", a.c_str());
      return 2;
    }
  }
  if (data.empty()) {
    std::fprintf(stderr, "aware bench mpc: --data CSV is required (e.g. ../shared/bench/mpc-reference-n30.csv)\n");
    return 2;
  }
  MpcReference ref;
  std::string err;
  if (!load_mpc_reference(data, &ref, &err)) {
    std::fprintf(stderr, "aware bench mpc: %s\n", err.c_str());
    return 2;
  }
  if (std::find(std::begin(kReferenceHorizons), std::end(kReferenceHorizons), ref.horizon) == std::end(kReferenceHorizons)) {
    std::fprintf(stderr, "aware bench mpc: %s: horizon N=%d not built (10, 20, 30, 40 are)\n", data.c_str(),
                 ref.horizon);
    return 2;
  }
  const RunFigures on = dispatch(false, ref, true, repeats, st);
  const RunFigures off = dispatch(false, ref, false, repeats, st);
  const RunFigures flight = dispatch(true, ref, true, repeats, st);
  if (json) {
    std::printf("{\"n\": %d, ", ref.horizon);
    print_json_fields(on);
    std::printf(", \"repeats\": %d, \"corridor_off\": {", repeats);
    print_json_fields(off);
    std::printf("}, \"flight_model\": {");
    print_json_fields(flight);
    std::printf("}}\n");
  } else {
    for (const auto* f : {&on, &off, &flight}) {
      std::printf("%sN=%d corridor %-3s  steps %d  mean %.1f us  max %.1f us  iters %.2f/%d  max|u0-u0*| %.3g  "
                  "mallocs/solve %s  not converged %d\n",
                  f == &flight ? "flight model " : "", ref.horizon, f->corridor ? "on" : "off", f->steps, f->mean_us, f->max_us, f->iters_mean,
                  f->iters_max, f->max_u0_err, mallocs(*f).c_str(), f->not_converged);
    }
  }
  return 0;
}

}  // namespace aware::tools
