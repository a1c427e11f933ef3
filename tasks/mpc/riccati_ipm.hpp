// A primal-dual interior-point QP solver (Mehrotra predictor-corrector) whose Newton systems are
// solved by a Riccati recursion over the horizon, in the spirit of HPIPM, on fixed-size Eigen.
//
// Problem (stage k = 0..N, w_k = [u_k; x_k], x_0 fixed):
//   min  sum_k 1/2 x'Q x + x'S'u + 1/2 u'R u + q'x + r'u   +   sum soft penalties
//   s.t. x_{k+1} = A x_k + B u_k                     (Model: structured A, B)
//        lbu <= u_k <= ubu           k = 0..N-1     (box; +-inf entries are ignored)
//        lbx <= x_k <= ubx           k = 1..N
//        G_k p_k <= g_k + sigma_k    k = 1..N, sigma_k >= 0, cost rho_l sigma + 1/2 rho_q sigma^2
// p_k are the first 3 state entries (position). The soft rows make a corridor that excludes the
// current position a penalised violation instead of an infeasible QP. With rho_l above the
// constraint's multiplier the penalty is exact: sigma = 0 whenever the hard problem is feasible.
//
// All memory is inside the object; sizes are template parameters (HPIPM-style discipline).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>

#include "core/math.hpp"
#include "core/small_linalg.hpp"

#if defined(AWARE_SANITIZE)
#define AWARE_MPC_FLATTEN
#else
#define AWARE_MPC_FLATTEN __attribute__((flatten))
#endif

namespace aware::tasks::mpc {

enum class QpStatus : std::uint8_t { kConverged, kIterationCap, kNumericalFailure, kInvalidInput };

constexpr const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kConverged: return "converged";
    case QpStatus::kIterationCap: return "iteration-cap";
    case QpStatus::kNumericalFailure: return "numerical-failure";
    case QpStatus::kInvalidInput: return "invalid-input";
  }
  return "unknown";
}

struct QpSettings {
  int max_iters = 30;
  double tol_stat = 1e-8;  // inf-norm of the Lagrangian gradient, relative to its largest term
  double tol_ineq = 1e-8;  // inf-norm of the inequality residual
  double tol_comp = 1e-8;  // mean complementarity
  double tau = 0.995;      // fraction to the boundary
  double init_slack = 30.0;  // chosen by measurement on the reference problem (fewest iterations)
  bool separate_steps = false;  // separate primal and dual step lengths (off: fewer iterations here)
};

struct QpStats {
  int iterations = 0;
  double res_stat = 0.0;
  double res_ineq = 0.0;
  double mu = 0.0;
  double max_soft_violation = 0.0;  // largest sigma: how far the soft corridor was left
  double max_general_multiplier = 0.0;  // the penalty is exact while this stays below soft_linear
};

template <class Model, int N, int NG>
class RiccatiIpm {
 public:
  static constexpr int NX = Model::kNx;
  static constexpr int NU = Model::kNu;
  static constexpr int kHorizon = N;
  static constexpr int kMaxGeneral = NG;
  static constexpr int kMaxBoxX = 2 * NX;
  static constexpr int kMaxBoxU = 2 * NU;
  using VecX = Vec<NX>;
  using VecU = Vec<NU>;
  using MatXX = Mat<NX, NX>;
  using MatUU = Mat<NU, NU>;
  using MatUX = Mat<NU, NX>;
  using MatXU = Mat<NX, NU>;
  static constexpr int kNgStore = NG > 0 ? NG : 1;
  static constexpr int kPd = NX >= 3 ? 3 : NX;  // position: the first three state entries
  static_assert(NG == 0 || NX >= 3, "general constraints act on a 3-D position");
  using MatG = Mat<kNgStore, kPd>;
  using VecG = Vec<kNgStore>;

  struct Problem {
    Model model{};
    VecX x0 = VecX::Zero();
    std::array<MatXX, N + 1> Q{};
    std::array<VecX, N + 1> q{};
    std::array<MatUU, N> R{};
    std::array<MatUX, N> S{};
    std::array<VecU, N> r{};
    VecX lbx = VecX::Constant(-kInf), ubx = VecX::Constant(kInf);
    VecU lbu = VecU::Constant(-kInf), ubu = VecU::Constant(kInf);
    std::array<MatG, N + 1> G{};
    std::array<VecG, N + 1> g{};
    std::array<int, N + 1> ng{};  // rows of G used at stage k (stage 0 ignored: x0 is fixed)
    double soft_linear = 1e5;
    double soft_quadratic = 1e2;
  };

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  // flatten: every small fixed-size Eigen kernel inlined into one body (measured: the calls cost
  // more than the arithmetic at these sizes). Not in sanitizer builds, where the instrumented
  // flattened body takes many minutes to compile per instantiation.
  AWARE_MPC_FLATTEN QpStatus solve(const Problem& pb, const QpSettings& st) {
    stats_ = QpStats{};
    if (!setup(pb)) return QpStatus::kInvalidInput;
    initialise(pb, st);
    for (int it = 0; it < st.max_iters; ++it) {
      compute_residuals(pb);
      if (converged(st)) {
        stats_.iterations = it;
        finish();
        return QpStatus::kConverged;
      }
      if (!factorize(pb)) {
        stats_.iterations = it;
        return QpStatus::kNumericalFailure;
      }
      // Predictor (affine scaling): complementarity target 0.
      set_comp_rhs(false, 0.0);
      solve_newton(pb, false);  // the predictor's costates are never used
      const Steps alpha_aff = max_step(1.0, st.separate_steps);
      const double mu_aff = mu_after(alpha_aff);
      const double mu = stats_.mu;
      const double centring = mu > 0.0 ? std::pow(std::min(mu_aff / mu, 1.0), 3) : 0.0;
      // Corrector: second-order term and centring, same factorisation.
      set_comp_rhs(true, centring * mu);
      solve_newton(pb, true);
      const Steps alpha = max_step(st.tau, st.separate_steps);
      if (!step(alpha)) {
        stats_.iterations = it + 1;
        return QpStatus::kNumericalFailure;
      }
    }
    compute_residuals(pb);
    stats_.iterations = st.max_iters;
    finish();
    return converged(st) ? QpStatus::kConverged : QpStatus::kIterationCap;
  }

  const VecX& x(int k) const { return x_[k]; }
  const VecU& u(int k) const { return u_[k]; }
  const VecX& costate(int k) const { return pi_[k]; }  // multiplier of x_k = A x_{k-1} + B u_{k-1}
  double sigma(int k, int i) const { return gs_[k].sig(i); }
  double lambda_general(int k, int i) const { return gs_[k].l(i); }
  double lambda_sigma(int k, int i) const { return gs_[k].ls(i); }
  // Box rows (sign * w[idx] <= bound) in the order setup() found finite bounds, and their
  // multipliers at stage k.
  struct BoxRow {
    int idx;
    double sign;
    double bound;
  };
  int box_count_x() const { return nbx_; }
  int box_count_u() const { return nbu_; }
  BoxRow box_x(int i) const { return {bx_[i].idx, bx_[i].sign, bx_[i].bound}; }
  BoxRow box_u(int i) const { return {bu_[i].idx, bu_[i].sign, bu_[i].bound}; }
  double lambda_box_x(int k, int i) const { return bxs_[k].l(i); }
  double lambda_box_u(int k, int i) const { return bus_[k].l(i); }
  const QpStats& stats() const { return stats_; }

 private:
  struct Box {
    int idx = 0;        // component of x or u
    double sign = 0.0;  // constraint sign * w[idx] <= bound; 0 for unused rows
    double bound = 0.0;
  };

  // One set of inequality rows with their slacks and multipliers. Unused rows are neutral
  // (s = 1, l = 0, mask = 0), so every update can run on the whole fixed-size array.
  template <int M>
  struct Rows {
    using A = Eigen::Array<double, M, 1>;
    A s, l, r, rc, ds, dl, is, il, mask;  // is = 1/s, il = 1/l (0 on unused rows)
    void reset(int used) {
      s.setOnes();
      l.setZero();
      r.setZero();
      rc.setZero();
      ds.setZero();
      dl.setZero();
      is.setOnes();
      il.setZero();
      mask.setZero();
      mask.head(used).setOnes();
    }
    // 1/v on used rows, 0 on unused ones (whose v may be 0: v + 1 - mask = 1 there).
    static A masked_inverse(const A& v, const A& mask) { return mask * (v + (1.0 - mask)).inverse(); }
    // Reciprocals for this iteration's factorisation and step lengths.
    void invert() {
      is = s.inverse();
      il = masked_inverse(l, mask);
    }
  };
  // Soft general rows: row slack (in Rows) plus sigma >= 0 with its multiplier.
  struct SoftRows : Rows<kNgStore> {
    using A = typename Rows<kNgStore>::A;
    A sig, ls, rsig, rcs, dsig, dls, isig, ils, d1, idsig;
    void reset(int used) {
      Rows<kNgStore>::reset(used);
      sig.setOnes();
      ls.setZero();
      rsig.setZero();
      rcs.setZero();
      dsig.setZero();
      dls.setZero();
      isig.setOnes();
      ils.setZero();
      d1.setZero();
      idsig.setOnes();
    }
  };

  // Collects the finite bounds once per solve; they hold at every stage.
  bool setup(const Problem& pb) {
    nbx_ = 0;
    nbu_ = 0;
    for (auto& b : bx_) b = Box{};
    for (auto& b : bu_) b = Box{};
    for (int j = 0; j < NX; ++j) {
      if (std::isnan(pb.lbx(j)) || std::isnan(pb.ubx(j)) || pb.lbx(j) > pb.ubx(j)) return false;
      if (std::isfinite(pb.ubx(j))) bx_[nbx_++] = Box{j, 1.0, pb.ubx(j)};
      if (std::isfinite(pb.lbx(j))) bx_[nbx_++] = Box{j, -1.0, -pb.lbx(j)};
    }
    for (int j = 0; j < NU; ++j) {
      if (std::isnan(pb.lbu(j)) || std::isnan(pb.ubu(j)) || pb.lbu(j) > pb.ubu(j)) return false;
      if (std::isfinite(pb.ubu(j))) bu_[nbu_++] = Box{j, 1.0, pb.ubu(j)};
      if (std::isfinite(pb.lbu(j))) bu_[nbu_++] = Box{j, -1.0, -pb.lbu(j)};
    }
    if (!pb.x0.allFinite()) return false;
    if (!(pb.soft_linear >= 0.0) || !(pb.soft_quadratic > 0.0)) return false;
    m_ = 0;
    for (int k = 0; k <= N; ++k) {
      ng_[k] = k == 0 ? 0 : pb.ng[k];
      if (ng_[k] < 0 || ng_[k] > NG) return false;
      if (ng_[k] > 0 && (!pb.G[k].topRows(ng_[k]).allFinite() || !pb.g[k].head(ng_[k]).allFinite())) return false;
      m_ += (k < N ? nbu_ : 0) + (k > 0 ? nbx_ + 2 * ng_[k] : 0);
    }
    return true;
  }

  // Primal start: zero inputs rolled out from x0 (dynamics hold exactly from here on). Slacks are
  // at least init_slack and multipliers put every pair on the central path at mu0 = init_slack^2,
  // except sigma's multiplier, which starts where sigma's stationarity puts it (near rho_l).
  void initialise(const Problem& pb, const QpSettings& st);

  // Stationarity is relative to the size of the terms that cancel in it (cost gradient and
  // costates): with a large corridor penalty the multipliers reach 1e4 and more, and an absolute
  // 1e-7 would then sit below rounding.
  bool converged(const QpSettings& st) const {
    return stats_.res_stat <= st.tol_stat * std::max(1.0, stat_scale_) && stats_.res_ineq <= st.tol_ineq &&
           stats_.mu <= st.tol_comp;
  }

  // Residuals at the current point: the cost gradient (kept for the Newton steps), the Lagrangian
  // gradient with the costates, the inequality residuals and the mean complementarity.
  void compute_residuals(const Problem& pb);

  // Riccati factorisation of the Newton system's Hessian (barrier terms added to Q and R). Also
  // computes the reciprocals the two Newton solves of this iteration share.
  bool factorize(const Problem& pb) {
    ok_ = true;
    for (int k = N; k >= 0; --k) {
      if (k < N) bus_[k].invert();
      if (k == 0) break;
      auto& b = bxs_[k];
      b.invert();
      MatXX Qt = pb.Q[k];
      for (int i = 0; i < nbx_; ++i) Qt(bx_[i].idx, bx_[i].idx) += b.l(i) * b.is(i);
      if (ng_[k] > 0) {
        SoftRows& g = gs_[k];
        g.invert();
        g.isig = g.sig.inverse();
        g.ils = SoftRows::masked_inverse(g.ls, g.mask);
        g.d1 = g.l * g.is;
        const typename SoftRows::A d2 = g.ls * g.isig;
        g.idsig = (pb.soft_quadratic + g.d1 + d2).inverse();
        // sigma eliminated: effective curvature of a soft row (see solve_newton).
        const typename SoftRows::A deff = g.mask * g.d1 * (pb.soft_quadratic + d2) * g.idsig;
        Qt.template topLeftCorner<kPd, kPd>().noalias() +=
            pb.G[k].transpose().lazyProduct(deff.matrix().asDiagonal() * pb.G[k]);
      }
      if (k == N) {
        P_[N] = Qt;
        continue;
      }
      riccati_step(pb, k, Qt);
    }
    riccati_step(pb, 0, MatXX::Zero());
    return ok_ && std::isfinite(K_[0].sum() + P_[1].sum());  // a NaN anywhere reaches stage 0
  }

  // One backward Riccati step. With Ru = L L', Y = L^-1 Sx: K = -L'^-1 Y, P = Qt + A'PA - Y'Y.
  void riccati_step(const Problem& pb, int k, const MatXX& Qt) {
    const MatXX& P = P_[k + 1];
    const MatXU PB = pb.model.mul_B(P);
    MatUU Ru = pb.R[k] + pb.model.Bt_mul(PB);
    for (int i = 0; i < nbu_; ++i) Ru(bu_[i].idx, bu_[i].idx) += bus_[k].l(i) * bus_[k].is(i);
    const MatUX Sx = pb.S[k] + pb.model.At_mul(PB).transpose();
    if (!cholesky_inverse_factor<NU>(Ru, &Linv_[k])) {
      ok_ = false;
      return;
    }
    // Small fixed sizes: coefficient-based (lazy) products unroll and vectorise; Eigen's
    // triangular and rank-update kernels are built for large matrices.
    const MatUX Y = Linv_[k].lazyProduct(Sx);
    K_[k].noalias() = -Linv_[k].transpose().lazyProduct(Y);
    if (k > 0) {
      MatXX Pk = Qt + pb.model.At_mul(pb.model.mul_A(P));
      Pk.noalias() -= Y.transpose().lazyProduct(Y);
      P_[k] = 0.5 * (Pk + Pk.transpose());
    }
  }

  // Right-hand sides of the complementarity equations: predictor (s*l) or corrector
  // (s*l + ds_aff*dl_aff - centring*mu).
  template <class R>
  static void comp_rhs(R& b, bool corrector, double target) {
    b.rc = b.s * b.l;
    if (corrector) b.rc += b.ds * b.dl - target * b.mask;
  }
  void set_comp_rhs(bool corrector, double target) {
    for (int k = 0; k <= N; ++k) {
      if (k < N) comp_rhs(bus_[k], corrector, target);
      if (k > 0) {
        comp_rhs(bxs_[k], corrector, target);
        if (ng_[k] > 0) {
          SoftRows& g = gs_[k];
          comp_rhs(static_cast<Rows<kNgStore>&>(g), corrector, target);
          g.rcs = g.sig * g.ls;
          if (corrector) g.rcs += g.dsig * g.dls - target * g.mask;
        }
      }
    }
  }

  // Solves the Newton system with the stored factorisation and expands the step to all variables.
  // Each row's dl = d * a'dw + e is substituted into the stationarity equation (hence Qt, qt);
  // for soft rows sigma is eliminated first.
  void solve_newton(const Problem& pb, bool costates);

  // Largest steps in (0, 1] keeping every slack (primal) and multiplier (dual) at least (1 - tau)
  // of its value. Separate primal and dual lengths (settings.separate_steps) let a pair that
  // nears its boundary on one side not stall the other.
  struct Steps {
    double primal = 1.0;
    double dual = 1.0;
  };
  // With the reciprocals of the factorisation (v is unchanged since): the largest fractional
  // decrease -dv/v by multiplications; the divisions of the plain ratio test were a sixth of the
  // solve time.
  template <class A>
  static double limit(const A& inv_v, const A& dv, double tau, double alpha) {
    const double worst = (-dv * inv_v).maxCoeff();
    return worst > 0.0 ? std::min(alpha, tau / worst) : alpha;
  }
  Steps max_step(double tau, bool separate) const {
    Steps a;
    for (int k = 0; k <= N; ++k) {
      if (k < N) {
        a.primal = limit(bus_[k].is, bus_[k].ds, tau, a.primal);
        a.dual = limit(bus_[k].il, bus_[k].dl, tau, a.dual);
      }
      if (k > 0) {
        a.primal = limit(bxs_[k].is, bxs_[k].ds, tau, a.primal);
        a.dual = limit(bxs_[k].il, bxs_[k].dl, tau, a.dual);
        if (ng_[k] > 0) {
          const SoftRows& g = gs_[k];
          a.primal = limit(g.is, g.ds, tau, a.primal);
          a.primal = limit(g.isig, g.dsig, tau, a.primal);
          a.dual = limit(g.il, g.dl, tau, a.dual);
          a.dual = limit(g.ils, g.dls, tau, a.dual);
        }
      }
    }
    if (!separate) a.primal = a.dual = std::min(a.primal, a.dual);
    return a;
  }

  double mu_after(Steps a) const {
    if (m_ == 0) return 0.0;
    const double ap = a.primal, ad = a.dual;
    double comp = 0.0;
    for (int k = 0; k <= N; ++k) {
      if (k < N) comp += ((bus_[k].s + ap * bus_[k].ds) * (bus_[k].l + ad * bus_[k].dl)).sum();
      if (k > 0) {
        comp += ((bxs_[k].s + ap * bxs_[k].ds) * (bxs_[k].l + ad * bxs_[k].dl)).sum();
        if (ng_[k] > 0) {
          const SoftRows& g = gs_[k];
          comp += ((g.s + ap * g.ds) * (g.l + ad * g.dl)).sum();
          comp += (g.mask * (g.sig + ap * g.dsig) * (g.ls + ad * g.dls)).sum();
        }
      }
    }
    return comp / m_;
  }

  template <class R>
  static void advance(R& b, Steps a) {
    b.s += a.primal * b.ds;
    b.l += a.dual * b.dl;
  }
  bool step(Steps a) {
    double check = 0.0;  // NaN or Inf anywhere shows up in this sum
    for (int k = 0; k <= N; ++k) {
      if (k < N) {
        u_[k] += a.primal * du_[k];
        check += u_[k].sum();
        advance(bus_[k], a);
      }
      if (k > 0) {
        x_[k] += a.primal * dx_[k];
        pi_[k] += a.dual * dpi_[k];
        check += x_[k].sum() + pi_[k].sum();
        advance(bxs_[k], a);
        if (ng_[k] > 0) {
          SoftRows& g = gs_[k];
          advance(static_cast<Rows<kNgStore>&>(g), a);
          g.sig += a.primal * g.dsig;
          g.ls += a.dual * g.dls;
        }
      }
    }
    return std::isfinite(check);
  }

  void finish() {
    double v = 0.0, l = 0.0;
    for (int k = 1; k <= N; ++k) {
      if (ng_[k] == 0) continue;
      v = std::max(v, (gs_[k].mask * gs_[k].sig).maxCoeff());
      l = std::max(l, gs_[k].l.maxCoeff());
    }
    stats_.max_soft_violation = v;
    stats_.max_general_multiplier = l;
  }

  // Constraint sets.
  std::array<Box, kMaxBoxX> bx_{};
  std::array<Box, kMaxBoxU> bu_{};
  int nbx_ = 0;
  int nbu_ = 0;
  std::array<int, N + 1> ng_{};
  int m_ = 0;
  bool ok_ = true;
  double stat_scale_ = 1.0;

  // Primal, dual and costate iterates; inequality rows per stage.
  std::array<VecX, N + 1> x_{};
  std::array<VecU, N> u_{};
  std::array<VecX, N + 1> pi_{};
  std::array<Rows<kMaxBoxU>, N> bus_{};
  std::array<Rows<kMaxBoxX>, N + 1> bxs_{};
  std::array<SoftRows, N + 1> gs_{};

  // Riccati factorisation, gradients and the step.
  std::array<MatXX, N + 1> P_{};
  std::array<MatUX, N> K_{};
  std::array<MatUU, N> Linv_{};  // inverse Cholesky factors of the input Hessians
  std::array<VecX, N + 1> gradx_{}, p_{}, qx_{}, dx_{}, dpi_{};
  std::array<VecU, N> gradu_{}, ru_{}, kff_{}, du_{};

  QpStats stats_{};
};

}  // namespace aware::tasks::mpc

#include "tasks/mpc/riccati_ipm_impl.hpp"
