#include "tasks/observability/observability.hpp"

#include "core/small_linalg.hpp"

namespace aware::tasks {

double a_optimality(const InfoVec& fim, double eps, double rotation_prior) {
  Mat6 f = fim_of(fim);
  f.diagonal().array() += eps;
  f.diagonal().head<3>().array() += rotation_prior;
  Mat6 linv;
  // FIM + eps I is positive definite unless the input was not finite: score that as a view that
  // constrains nothing rather than letting a NaN reach the fit.
  if (!cholesky_inverse_factor<6>(f, &linv)) return 6.0 / eps;
  return linv.squaredNorm();  // Tr(F^-1) = Tr(L^-T L^-1) = |L^-1|_F^2
}

}  // namespace aware::tasks
