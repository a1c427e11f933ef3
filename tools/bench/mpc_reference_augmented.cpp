#include "tools/bench/mpc_reference_solvers.hpp"

namespace aware::tools::detail {
ReferenceSolver* reference_solver_augmented(int horizon, const Mat<10, 10>& qf) {
  return reference_solver_for<true>(horizon, qf);
}
}  // namespace aware::tools::detail
