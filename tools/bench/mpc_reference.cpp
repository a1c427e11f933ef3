#include "tools/bench/mpc_reference.hpp"
#include "tools/bench/mpc_reference_solvers.hpp"

#include <fstream>
#include <sstream>

namespace aware::tools {
namespace {

bool parse_row(const std::string& line, std::vector<double>* v) {
  v->clear();
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str()) return false;
    v->push_back(d);
  }
  return true;
}

}  // namespace

bool load_mpc_reference(const std::string& path, MpcReference* out, std::string* err) {
  std::ifstream in(path);
  if (!in) {
    *err = path + ": cannot open";
    return false;
  }
  *out = MpcReference{};
  std::string line;
  std::vector<double> v;
  int qf_rows = 0;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty()) continue;
    if (line[0] == '#') {
      const auto pos = line.find("N=");
      if (pos != std::string::npos) out->horizon = std::atoi(line.c_str() + pos + 2);
      continue;
    }
    if (!parse_row(line, &v)) {
      *err = path + ":" + std::to_string(lineno) + ": not a row of numbers";
      return false;
    }
    if (qf_rows < 10) {
      if (v.size() != 10) {
        *err = path + ":" + std::to_string(lineno) + ": Qf row needs 10 values, has " + std::to_string(v.size());
        return false;
      }
      for (int j = 0; j < 10; ++j) out->qf(qf_rows, j) = v[static_cast<std::size_t>(j)];
      ++qf_rows;
      continue;
    }
    if (v.size() != 16) {
      *err = path + ":" + std::to_string(lineno) + ": step row needs 16 values, has " + std::to_string(v.size());
      return false;
    }
    MpcReference::Row r;
    r.corridor = v[0] != 0.0;
    r.step = static_cast<int>(v[1]);
    for (int j = 0; j < 10; ++j) r.x0(j) = v[static_cast<std::size_t>(2 + j)];
    for (int j = 0; j < 4; ++j) r.u0(j) = v[static_cast<std::size_t>(12 + j)];
    out->rows.push_back(r);
  }
  if (qf_rows < 10 || out->rows.empty()) {
    *err = path + ": incomplete (needs a 10x10 Qf block and step rows)";
    return false;
  }
  if (out->horizon <= 0) {
    *err = path + ": no horizon (a comment with N=...)";
    return false;
  }
  return true;
}

ReferenceSolver* reference_solver(int horizon, bool augmented, const Mat<10, 10>& qf) {
  return augmented ? detail::reference_solver_augmented(horizon, qf) : detail::reference_solver_plain(horizon, qf);
}

}  // namespace aware::tools
