// Out-of-class members of RiccatiIpm (riccati_ipm.hpp): the start point, the residuals and the
// Newton step's expansion. solve() is flattened, so all of them are inlined into it.
#pragma once

namespace aware::tasks::mpc {

template <class Model, int N, int NG>
inline void RiccatiIpm<Model, N, NG>::initialise(const Problem& pb, const QpSettings& st) {
  const double s0 = st.init_slack;
  const double mu0 = s0 * s0;
  x_[0] = pb.x0;
  for (int k = 0; k < N; ++k) {
    u_[k].setZero();
    x_[k + 1] = pb.model.A_mul(x_[k]);
  }
  for (int k = 0; k <= N; ++k) {
    pi_[k].setZero();
    bus_[k].reset(k < N ? nbu_ : 0);
    bxs_[k].reset(k > 0 ? nbx_ : 0);
    gs_[k].reset(ng_[k]);
    if (k < N) {
      for (int i = 0; i < nbu_; ++i) {
        bus_[k].s(i) = std::max(bu_[i].bound - bu_[i].sign * u_[k](bu_[i].idx), s0);
        bus_[k].l(i) = mu0 / bus_[k].s(i);
      }
    }
    if (k > 0) {
      for (int i = 0; i < nbx_; ++i) {
        bxs_[k].s(i) = std::max(bx_[i].bound - bx_[i].sign * x_[k](bx_[i].idx), s0);
        bxs_[k].l(i) = mu0 / bxs_[k].s(i);
      }
      SoftRows& g = gs_[k];
      for (int i = 0; i < ng_[k]; ++i) {
        const double ap = pb.G[k].row(i).dot(x_[k].template head<kPd>());
        // sigma starts just above its bound (or at the violation) so that sigma * lambda_sigma,
        // with lambda_sigma near rho_l, starts near mu0 instead of dwarfing it.
        g.sig(i) = std::max(ap - pb.g[k](i), 0.0) + mu0 / std::max(pb.soft_linear, 1.0);
        g.s(i) = std::max(pb.g[k](i) + g.sig(i) - ap, s0);
        g.l(i) = mu0 / g.s(i);
        // sigma's stationarity: rho_q sigma + rho_l = lambda_row + lambda_sigma.
        g.ls(i) = std::max(pb.soft_linear + pb.soft_quadratic * g.sig(i) - g.l(i), mu0 / g.sig(i));
      }
    }
  }
}

template <class Model, int N, int NG>
inline void RiccatiIpm<Model, N, NG>::solve_newton(const Problem& pb, bool costates) {
  for (int k = N; k >= 0; --k) {
    if (k > 0) {
      auto& b = bxs_[k];
      const typename Rows<kMaxBoxX>::A e = (b.l * b.r - b.rc) * b.is;
      VecX qt = gradx_[k];
      for (int i = 0; i < nbx_; ++i) qt(bx_[i].idx) += bx_[i].sign * (b.l(i) + e(i));
      if (ng_[k] > 0) {
        SoftRows& g = gs_[k];
        const typename SoftRows::A e1 = (g.l * g.r - g.rc) * g.is;
        const typename SoftRows::A e2 = -g.rcs * g.isig;
        const typename SoftRows::A eeff = e1 - g.d1 * (e1 + e2 - g.rsig) * g.idsig;
        qt.template head<kPd>().noalias() += pb.G[k].transpose().lazyProduct((g.mask * (g.l + eeff)).matrix());
      }
      qx_[k] = qt;
    }
    if (k < N) {
      auto& b = bus_[k];
      const typename Rows<kMaxBoxU>::A e = (b.l * b.r - b.rc) * b.is;
      VecU rt = gradu_[k];
      for (int i = 0; i < nbu_; ++i) rt(bu_[i].idx) += bu_[i].sign * (b.l(i) + e(i));
      ru_[k] = rt;
    }
  }
  // Backward vector pass.
  p_[N] = qx_[N];
  for (int k = N - 1; k >= 0; --k) {
    const VecU gu = ru_[k] + pb.model.Bt_mul(p_[k + 1]);
    kff_[k].noalias() = -Linv_[k].transpose().lazyProduct(Linv_[k].lazyProduct(gu));
    if (k > 0) p_[k] = qx_[k] + pb.model.At_mul(p_[k + 1]) + K_[k].transpose().lazyProduct(gu);
  }
  // Forward pass: dx_0 = 0 since x_0 is fixed.
  dx_[0].setZero();
  for (int k = 0; k < N; ++k) {
    du_[k] = K_[k].lazyProduct(dx_[k]) + kff_[k];
    dx_[k + 1] = pb.model.A_mul(dx_[k]) + pb.model.B_mul(du_[k]);
    if (costates) dpi_[k + 1] = P_[k + 1].lazyProduct(dx_[k + 1]) + p_[k + 1] - pi_[k + 1];
  }
  // Slacks and multipliers.
  for (int k = 0; k <= N; ++k) {
    if (k < N) {
      auto& b = bus_[k];
      for (int i = 0; i < nbu_; ++i) b.ds(i) = -b.r(i) - bu_[i].sign * du_[k](bu_[i].idx);
      b.dl = (-b.rc - b.l * b.ds) * b.is;
    }
    if (k > 0) {
      auto& b = bxs_[k];
      for (int i = 0; i < nbx_; ++i) b.ds(i) = -b.r(i) - bx_[i].sign * dx_[k](bx_[i].idx);
      b.dl = (-b.rc - b.l * b.ds) * b.is;
      if (ng_[k] > 0) {
        SoftRows& g = gs_[k];
        const typename SoftRows::A e1 = (g.l * g.r - g.rc) * g.is;
        const typename SoftRows::A e2 = -g.rcs * g.isig;
        const typename SoftRows::A adp = pb.G[k].lazyProduct(dx_[k].template head<kPd>()).array();
        g.dsig = g.mask * (g.d1 * adp + e1 + e2 - g.rsig) * g.idsig;
        g.ds = g.mask * (-g.r - adp + g.dsig);
        g.dl = (-g.rc - g.l * g.ds) * g.is;
        g.dls = (-g.rcs - g.ls * g.dsig) * g.isig;
      }
    }
  }
}

template <class Model, int N, int NG>
inline void RiccatiIpm<Model, N, NG>::compute_residuals(const Problem& pb) {
  double rs = 0.0, ri = 0.0, comp = 0.0, scale = 0.0;
  for (int k = 0; k <= N; ++k) {
    scale = std::max(scale, pi_[k].cwiseAbs().maxCoeff());
    if (k < N) {
      auto& b = bus_[k];
      gradu_[k].noalias() = pb.R[k].lazyProduct(u_[k]) + pb.S[k].lazyProduct(x_[k]) + pb.r[k];
      scale = std::max(scale, gradu_[k].cwiseAbs().maxCoeff());
      VecU gu = gradu_[k] + pb.model.Bt_mul(pi_[k + 1]);
      for (int i = 0; i < nbu_; ++i) {
        gu(bu_[i].idx) += bu_[i].sign * b.l(i);
        b.r(i) = bu_[i].sign * u_[k](bu_[i].idx) - bu_[i].bound + b.s(i);
      }
      ri = std::max(ri, b.r.abs().maxCoeff());
      comp += (b.s * b.l).sum();
      rs = std::max(rs, gu.cwiseAbs().maxCoeff());
    }
    if (k > 0) {
      auto& b = bxs_[k];
      gradx_[k].noalias() = pb.Q[k].lazyProduct(x_[k]) + pb.q[k];
      if (k < N) gradx_[k].noalias() += pb.S[k].transpose().lazyProduct(u_[k]);
      scale = std::max(scale, gradx_[k].cwiseAbs().maxCoeff());
      VecX gx = gradx_[k] - pi_[k];
      if (k < N) gx += pb.model.At_mul(pi_[k + 1]);
      for (int i = 0; i < nbx_; ++i) {
        gx(bx_[i].idx) += bx_[i].sign * b.l(i);
        b.r(i) = bx_[i].sign * x_[k](bx_[i].idx) - bx_[i].bound + b.s(i);
      }
      ri = std::max(ri, b.r.abs().maxCoeff());
      comp += (b.s * b.l).sum();
      if (ng_[k] > 0) {
        SoftRows& g = gs_[k];
        gx.template head<kPd>().noalias() += pb.G[k].transpose().lazyProduct(g.l.matrix());
        g.r = (pb.G[k].lazyProduct(x_[k].template head<kPd>()) - pb.g[k]).array() - g.sig + g.s;
        g.r *= g.mask;
        g.rsig = g.mask * (pb.soft_quadratic * g.sig + pb.soft_linear - g.l - g.ls);
        ri = std::max(ri, g.r.abs().maxCoeff());
        rs = std::max(rs, g.rsig.abs().maxCoeff());
        comp += (g.s * g.l).sum() + (g.mask * g.sig * g.ls).sum();
      }
      rs = std::max(rs, gx.cwiseAbs().maxCoeff());
    }
  }
  stats_.res_stat = rs;
  stat_scale_ = scale;
  stats_.res_ineq = ri;
  stats_.mu = m_ > 0 ? comp / m_ : 0.0;
}

}  // namespace aware::tasks::mpc
