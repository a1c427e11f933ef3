// The shared reference MPC problem (../shared/bench): u0 against HPIPM's high-accuracy u0*.
#include <catch2/catch.hpp>

#include "tools/bench/mpc_reference.hpp"

using namespace aware;
using namespace aware::tasks::mpc;

namespace {
void check_reference(int horizon, const char* file, bool augmented = false) {
  tools::MpcReference ref;
  std::string err;
  REQUIRE(tools::load_mpc_reference(std::string(AWARE_SHARED_DIR) + "/bench/" + file, &ref, &err));
  REQUIRE(ref.horizon == horizon);
  tools::ReferenceSolver* solver = tools::reference_solver(horizon, augmented, ref.qf);
  REQUIRE(solver != nullptr);
  double max_err_on = 0.0, max_err_off = 0.0;
  int rows_on = 0, rows_off = 0;
  for (const auto& row : ref.rows) {
    int iters = 0;
    QpStatus status{};
    const Vec4 u0 = solver->solve(row.x0, row.corridor, QpSettings{}, &iters, &status);
    const double e = (u0 - row.u0).cwiseAbs().maxCoeff();
    (row.corridor ? max_err_on : max_err_off) = std::max(row.corridor ? max_err_on : max_err_off, e);
    ++(row.corridor ? rows_on : rows_off);
    CHECK(status != QpStatus::kNumericalFailure);
  }
  INFO(file << ": max |u0 - u0*| corridor on " << max_err_on << ", off " << max_err_off);
  CHECK(rows_on == 60);
  CHECK(rows_off == 60);
  CHECK(max_err_on <= 1e-4);
  CHECK(max_err_off <= 1e-4);
}
}  // namespace

TEST_CASE("u0 matches the reference solutions, N = 30, corridor on and off", "[mpc]") {
  check_reference(30, "mpc-reference-n30.csv");
}

TEST_CASE("the flight MPC's augmented models (previous input in the state) give the same u0", "[mpc]") {
  check_reference(30, "mpc-reference-n30.csv", true);
}

TEST_CASE("u0 matches the reference solutions, N = 20, corridor on and off", "[mpc]") {
  check_reference(20, "mpc-reference-n20.csv");
}

TEST_CASE("reference CSV errors are one line and name the file", "[mpc]") {
  tools::MpcReference ref;
  std::string err;
  CHECK_FALSE(tools::load_mpc_reference("/nonexistent.csv", &ref, &err));
  CHECK(err.find("/nonexistent.csv") != std::string::npos);
  CHECK(err.find('\n') == std::string::npos);
}
