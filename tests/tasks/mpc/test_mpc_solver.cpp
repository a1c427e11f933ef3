// The Riccati interior-point solver: KKT conditions checked independently (dense A and B), the
// shared reference problem, structured products against dense ones.
#include <catch2/catch.hpp>

#include <random>

#include "tasks/mpc/chain_integrator.hpp"
#include "tasks/mpc/riccati_ipm.hpp"

using namespace aware;
using namespace aware::tasks::mpc;

namespace {

constexpr int kN = 15;
constexpr int kNg = 8;
using Qp = RiccatiIpm<TranslationModel, kN, kNg>;

// A random QP of the translation structure: random diagonal-plus-terminal costs, a reference,
// random box bounds that hold at x0, and a random polytope around a random path.
void random_problem(std::mt19937_64& rng, Qp::Problem* pb) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_real_distribution<double> P(0.1, 10.0);
  pb->model = TranslationModel(0.1);
  pb->x0.setZero();
  pb->x0.segment<3>(3) = Vec3(U(rng), U(rng), U(rng));
  for (int k = 0; k <= kN; ++k) {
    Vec<12> d;
    for (int j = 0; j < 12; ++j) d(j) = P(rng);
    pb->Q[k] = d.asDiagonal();
    Vec<12> ref;
    for (int j = 0; j < 12; ++j) ref(j) = 3.0 * U(rng);
    pb->q[k] = -(pb->Q[k] * ref);
    if (k < kN) {
      pb->R[k] = Mat3::Identity() * P(rng) * 0.1;
      pb->S[k].setZero();
      pb->S[k].rightCols<3>() = -0.05 * Mat3::Identity();
      pb->r[k] = Vec3(U(rng), U(rng), U(rng));
    }
    pb->ng[k] = kNg;
    for (int i = 0; i < kNg; ++i) {
      Vec3 n(U(rng), U(rng), 0.3 * U(rng));
      n.normalize();
      pb->G[k].row(i) = n.transpose();
      pb->g[k](i) = 0.5 + std::abs(U(rng));  // contains a ball around the origin
    }
  }
  pb->lbx.setConstant(-Qp::kInf);
  pb->ubx.setConstant(Qp::kInf);
  for (int j = 3; j < 9; ++j) {
    pb->lbx(j) = -1.5 - std::abs(U(rng));
    pb->ubx(j) = 1.5 + std::abs(U(rng));
  }
  pb->lbu.setConstant(-8.0);
  pb->ubu.setConstant(8.0);
}

struct Kkt {
  double stat = 0, dyn = 0, primal = 0, dual = 0, comp = 0;
};

Kkt check_kkt(const Qp& qp, const Qp::Problem& pb) {
  const Mat<12, 12> A = pb.model.A_dense();
  const Mat<12, 3> B = pb.model.B_dense();
  Kkt r;
  // One box row sign * w[idx] <= bound with multiplier l: its stationarity term and KKT residuals.
  auto box_row = [&r](const Qp::BoxRow& b, double l, double value, double* grad) {
    const double slack = b.bound - b.sign * value;
    *grad += b.sign * l;
    r.primal = std::max(r.primal, -slack);
    r.dual = std::max(r.dual, -l);
    r.comp = std::max(r.comp, std::abs(l * slack));
  };
  for (int k = 0; k <= kN; ++k) {
    const Vec<12>& x = qp.x(k);
    if (k < kN) {
      const Vec3& u = qp.u(k);
      r.dyn = std::max(r.dyn, (qp.x(k + 1) - A * x - B * u).cwiseAbs().maxCoeff());
      Vec3 gu = pb.R[k] * u + pb.S[k] * x + pb.r[k] + B.transpose() * qp.costate(k + 1);
      for (int i = 0; i < qp.box_count_u(); ++i) {
        const auto b = qp.box_u(i);
        box_row(b, qp.lambda_box_u(k, i), u(b.idx), &gu(b.idx));
      }
      r.stat = std::max(r.stat, gu.cwiseAbs().maxCoeff());
    }
    if (k == 0) continue;
    Vec<12> gx = pb.Q[k] * x + pb.q[k] - qp.costate(k);
    if (k < kN) gx += pb.S[k].transpose() * qp.u(k) + A.transpose() * qp.costate(k + 1);
    for (int i = 0; i < qp.box_count_x(); ++i) {
      const auto b = qp.box_x(i);
      box_row(b, qp.lambda_box_x(k, i), x(b.idx), &gx(b.idx));
    }
    for (int i = 0; i < pb.ng[k]; ++i) {
      const double l = qp.lambda_general(k, i), sg = qp.sigma(k, i), ls = qp.lambda_sigma(k, i);
      const double slack = pb.g[k](i) + sg - pb.G[k].row(i).dot(x.head<3>());
      gx.head<3>() += pb.G[k].row(i).transpose() * l;
      r.stat = std::max(r.stat, std::abs(pb.soft_quadratic * sg + pb.soft_linear - l - ls));
      r.primal = std::max({r.primal, -slack, -sg});
      r.dual = std::max({r.dual, -l, -ls});
      r.comp = std::max({r.comp, std::abs(l * slack), std::abs(ls * sg)});
    }
    r.stat = std::max(r.stat, gx.cwiseAbs().maxCoeff());
  }
  return r;
}

}  // namespace

TEST_CASE("structured A and B products equal the dense ones", "[mpc]") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const TranslationModel m(0.07);
  const Mat<12, 12> A = m.A_dense();
  const Mat<12, 3> B = m.B_dense();
  Mat<12, 12> P;
  for (int i = 0; i < 144; ++i) P(i) = U(rng);
  Vec<12> x;
  for (int i = 0; i < 12; ++i) x(i) = U(rng);
  const Vec3 u(U(rng), U(rng), U(rng));
  CHECK((m.mul_A(P) - P * A).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((m.mul_B(P) - P * B).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((m.At_mul(P) - A.transpose() * P).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((m.Bt_mul(P) - B.transpose() * P).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((m.A_mul(x) - A * x).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((m.B_mul(u) - B * u).cwiseAbs().maxCoeff() < 1e-14);
  // The triple integrator itself: p+ = p + v dt + a dt^2/2 + j dt^3/6.
  CHECK(A(0, 6) == Approx(0.07 * 0.07 / 2));
  CHECK(B(0, 0) == Approx(0.07 * 0.07 * 0.07 / 6));
  CHECK(B(9, 0) == 1.0);  // the jerk just applied becomes jerk_prev
}

TEST_CASE("KKT conditions hold on random QPs of the MPC structure", "[mpc]") {
  std::mt19937_64 rng(11);
  static Qp qp;
  static Qp::Problem pb;
  QpSettings st;
  st.max_iters = 60;
  int converged = 0;
  for (int trial = 0; trial < 40; ++trial) {
    random_problem(rng, &pb);
    const QpStatus status = qp.solve(pb, st);
    if (status != QpStatus::kConverged) continue;
    ++converged;
    const Kkt k = check_kkt(qp, pb);
    INFO("trial " << trial << " stat " << k.stat << " dyn " << k.dyn << " primal " << k.primal << " dual " << k.dual
                  << " comp " << k.comp);
    CHECK(k.stat < 1e-6);
    CHECK(k.dyn < 1e-9);
    CHECK(k.primal < 1e-7);
    CHECK(k.dual <= 0.0);
    CHECK(k.comp < 1e-5);  // per pair; the solver stops on the mean (1e-8)
  }
  CHECK(converged == 40);
}

TEST_CASE("invalid problems are rejected, not solved", "[mpc]") {
  std::mt19937_64 rng(5);
  static Qp qp;
  static Qp::Problem pb;
  random_problem(rng, &pb);
  pb.x0(0) = std::nan("");
  CHECK(qp.solve(pb, QpSettings{}) == QpStatus::kInvalidInput);
  random_problem(rng, &pb);
  pb.lbu(0) = 5.0;
  pb.ubu(0) = -5.0;
  CHECK(qp.solve(pb, QpSettings{}) == QpStatus::kInvalidInput);
  random_problem(rng, &pb);
  pb.ng[3] = kNg + 1;
  CHECK(qp.solve(pb, QpSettings{}) == QpStatus::kInvalidInput);
}

