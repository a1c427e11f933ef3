// Instantiates the reference solvers (mpc_reference_plain.cpp, mpc_reference_augmented.cpp: one
// unit per model, so that a two-core build compiles them side by side).
#pragma once

#include <optional>

#include "tools/bench/mpc_reference.hpp"

namespace aware::tools::detail {

template <int N, bool Augmented>
ReferenceSolver* set_up_reference_solver(const Mat<10, 10>& qf) {
  struct Impl final : ReferenceSolver {
    explicit Impl(const Mat<10, 10>& terminal) : solver(terminal) {}
    Vec4 solve(const Vec<10>& x0, bool corridor, const tasks::mpc::QpSettings& st, int* iters,
               tasks::mpc::QpStatus* status) override {
      return solver.solve(x0, corridor, st, iters, status);
    }
    MpcReferenceSolver<N, Augmented> solver;
  };
  static std::optional<Impl> impl;  // static: large
  impl.emplace(qf);
  return &*impl;
}

template <bool Augmented>
ReferenceSolver* reference_solver_for(int horizon, const Mat<10, 10>& qf) {
  switch (horizon) {
    case 10: return set_up_reference_solver<10, Augmented>(qf);
    case 20: return set_up_reference_solver<20, Augmented>(qf);
    case 30: return set_up_reference_solver<30, Augmented>(qf);
    case 40: return set_up_reference_solver<40, Augmented>(qf);
    default: return nullptr;
  }
}

ReferenceSolver* reference_solver_plain(int horizon, const Mat<10, 10>& qf);
ReferenceSolver* reference_solver_augmented(int horizon, const Mat<10, 10>& qf);

}  // namespace aware::tools::detail
