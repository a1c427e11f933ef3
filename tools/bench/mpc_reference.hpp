// The reference MPC problem of ../shared/bench (README there): its CSV files and a solver that
// poses it to our Riccati IPM as two decoupled QPs (translation with the corridor, and yaw).
#pragma once

#include <string>
#include <vector>

#include "core/math.hpp"
#include "tasks/mpc/chain_integrator.hpp"
#include "tasks/mpc/riccati_ipm.hpp"

namespace aware::tools {

struct MpcReference {
  int horizon = 0;
  Mat<10, 10> qf = Mat<10, 10>::Zero();
  struct Row {
    bool corridor = false;
    int step = 0;
    Vec<10> x0 = Vec<10>::Zero();  // [p, v, a, yaw]
    Vec4 u0 = Vec4::Zero();        // [jerk, yaw rate] from HPIPM at tol 1e-10
  };
  std::vector<Row> rows;
};

// Reads a reference CSV; on failure returns false and sets a one-line reason.
bool load_mpc_reference(const std::string& path, MpcReference* out, std::string* err);

// The problem's constants (README of ../shared/bench).
struct MpcReferenceSpec {
  static constexpr double kDt = 0.1;
  static constexpr int kCorridorFaces = 16;
  static constexpr double kCorridorRadius = 0.6;
};

// Augmented = false (default) poses the problem as it is (x = [p, v, a] and [yaw]); true uses the
// flight MPC's models with the previous input in the state (zero increment cost here), the same
// optimum with a third more states.
template <int N, bool Augmented = false>
class MpcReferenceSolver {
 public:
  using TransModel = tasks::mpc::ChainIntegrator<3, 3, Augmented>;
  using YawModel = tasks::mpc::ChainIntegrator<1, 1, Augmented>;
  using TransQp = tasks::mpc::RiccatiIpm<TransModel, N, MpcReferenceSpec::kCorridorFaces>;
  using YawQp = tasks::mpc::RiccatiIpm<YawModel, N, 0>;
  static constexpr int kTx = TransModel::kNx;
  static constexpr int kYx = YawModel::kNx;

  explicit MpcReferenceSolver(const Mat<10, 10>& qf) {
    const TransModel tm(MpcReferenceSpec::kDt);
    const YawModel ym(MpcReferenceSpec::kDt);
    trans_.model = tm;
    yaw_.model = ym;
    // Cost (x - g)'Q(x - g) + u'Ru: Hessian 2Q, gradient -2Qg (the factor 2 does not move the optimum).
    Vec<kTx> qdiag = Vec<kTx>::Zero();
    qdiag.template head<9>() << 20, 20, 20, 1, 1, 1, 0.1, 0.1, 0.1;
    Vec<kTx> goal = Vec<kTx>::Zero();
    goal.template head<3>() << 4.0, 1.2, 0.8;
    Mat<kTx, kTx> qf_t = Mat<kTx, kTx>::Zero();
    qf_t.template topLeftCorner<9, 9>() = qf.topLeftCorner<9, 9>();
    for (int k = 0; k <= N; ++k) {
      const Mat<kTx, kTx> H = k < N ? Mat<kTx, kTx>(2.0 * qdiag.asDiagonal()) : Mat<kTx, kTx>(2.0 * qf_t);
      trans_.Q[k] = H;
      trans_.q[k] = -H * goal;
      Mat<kYx, kYx> Hy = Mat<kYx, kYx>::Zero();
      Hy(0, 0) = 2.0 * (k < N ? 5.0 : qf(9, 9));
      yaw_.Q[k] = Hy;
      yaw_.q[k].setZero();
      yaw_.q[k](0) = -Hy(0, 0) * 0.5;
      if (k < N) {
        trans_.R[k] = Mat3::Identity() * 2.0 * 0.05;
        trans_.S[k].setZero();
        trans_.r[k].setZero();
        yaw_.R[k] = Mat<1, 1>::Constant(2.0 * 0.5);
        yaw_.S[k].setZero();
        yaw_.r[k].setZero();
      }
      for (int i = 0; i < MpcReferenceSpec::kCorridorFaces; ++i) {
        const double th = 2.0 * kPi * i / MpcReferenceSpec::kCorridorFaces;
        trans_.G[k].row(i) << 0.0, std::cos(th), std::sin(th);
        trans_.g[k](i) = MpcReferenceSpec::kCorridorRadius;
      }
    }
    for (int j = 3; j < 9; ++j) {
      const double lim = j < 6 ? 3.0 : 5.0;
      trans_.lbx(j) = -lim;
      trans_.ubx(j) = lim;
    }
    trans_.lbu = Vec3::Constant(-20.0);
    trans_.ubu = Vec3::Constant(20.0);
    yaw_.lbu = Vec<1>::Constant(-1.0);
    yaw_.ubu = Vec<1>::Constant(1.0);
  }

  // Solves from x0 ([p, v, a, yaw]); returns u0 = [jerk, yaw rate].
  Vec4 solve(const Vec<10>& x0, bool corridor, const tasks::mpc::QpSettings& st, int* iters,
             tasks::mpc::QpStatus* status) {
    trans_.x0.setZero();
    trans_.x0.template head<9>() = x0.head<9>();
    yaw_.x0.setZero();
    yaw_.x0(0) = x0(9);
    for (int k = 0; k <= N; ++k) trans_.ng[k] = corridor ? MpcReferenceSpec::kCorridorFaces : 0;
    const auto s1 = tqp_.solve(trans_, st);
    const auto s2 = yqp_.solve(yaw_, st);
    if (iters != nullptr) *iters = std::max(tqp_.stats().iterations, yqp_.stats().iterations);
    if (status != nullptr) *status = s1 != tasks::mpc::QpStatus::kConverged ? s1 : s2;
    Vec4 u;
    u << tqp_.u(0), yqp_.u(0)(0);
    return u;
  }

  const TransQp& translation() const { return tqp_; }
  const YawQp& yaw() const { return yqp_; }

 private:
  typename TransQp::Problem trans_{};
  typename YawQp::Problem yaw_{};
  TransQp tqp_;
  YawQp yqp_;
};

// The reference solvers behind one interface, compiled once in this library for the horizons of
// the shared files, so that the bench and the tests do not each instantiate the IPM.
class ReferenceSolver {
 public:
  virtual ~ReferenceSolver() = default;
  virtual Vec4 solve(const Vec<10>& x0, bool corridor, const tasks::mpc::QpSettings& st, int* iters,
                     tasks::mpc::QpStatus* status) = 0;
};

inline constexpr int kReferenceHorizons[] = {10, 20, 30, 40};

// The solver for `horizon` (one of kReferenceHorizons) set up with the terminal cost qf, or nullptr
// for another horizon. Its storage is static, one per horizon and model: a second call sets up the
// same solver again.
ReferenceSolver* reference_solver(int horizon, bool augmented, const Mat<10, 10>& qf);

}  // namespace aware::tools
