// Implementation of MpcTask (templated on the horizon and the corridor capacity).
#pragma once

#include <algorithm>
#include <cmath>

namespace aware::tasks {

template <int N, int NG>
void MpcTask<N, NG>::configure(const MpcConfig& cfg) {
  cfg_ = cfg;
  const double dt = cfg.vehicle.dt_s;
  const auto& lim = cfg.vehicle.limits;
  trans_.model = mpc::TranslationModel(dt);
  yaw_.model = mpc::YawModel(dt);
  trans_.lbx.setConstant(-TransQp::kInf);
  trans_.ubx.setConstant(TransQp::kInf);
  for (int j = 0; j < 3; ++j) {
    trans_.lbx(3 + j) = -lim.v_max_m_s;
    trans_.ubx(3 + j) = lim.v_max_m_s;
    trans_.lbx(6 + j) = -lim.a_max_m_s2;
    trans_.ubx(6 + j) = lim.a_max_m_s2;
  }
  trans_.lbu.setConstant(-lim.jerk_max_m_s3);
  trans_.ubu.setConstant(lim.jerk_max_m_s3);
  trans_.soft_linear = cfg.soft_linear;
  trans_.soft_quadratic = cfg.soft_quadratic;
  terminal_for_ = models::MpcWeights{-1, -1, -1, -1, -1};
  last_.valid = false;
  status_ = MpcStatus{};
}

template <int N, int NG>
bool MpcTask<N, NG>::valid_input(const MpcInput<NG>& in) const {
  const auto& s = in.state;
  const auto& w = in.weights;
  bool ok = s.p_world_m.allFinite() && s.v_world_m_s.allFinite() && s.a_world_m_s2.allFinite() &&
            std::isfinite(s.yaw_rad) && s.jerk_prev_m_s3.allFinite() && std::isfinite(s.yaw_rate_prev_rad_s) &&
            in.pilot.vel_world_m_s.allFinite() && std::isfinite(in.pilot.yaw_rate_rad_s) &&
            std::isfinite(in.fixed_yaw_rate_rad_s);
  // Weights: finite and non-negative; the tracking weights that make the QP strictly convex > 0.
  ok = ok && std::isfinite(w.lambda_p) && std::isfinite(w.lambda_v) && std::isfinite(w.lambda_a) &&
       std::isfinite(w.lambda_yaw_rate) && std::isfinite(w.lambda_obs) && w.lambda_p >= 0.0 && w.lambda_v >= 0.0 &&
       w.lambda_a >= 0.0 && w.lambda_yaw_rate > 0.0 && w.lambda_obs >= 0.0;
  if (in.obs.valid) ok = ok && std::isfinite(in.obs.h) && std::isfinite(in.obs.g);
  for (const auto& h : in.corridor) ok = ok && h.n.allFinite() && std::isfinite(h.d);
  return ok;
}

// Per-axis terminal cost: the discrete algebraic Riccati equation of the augmented axis model
// [p, v, a, jerk_prev] with the current stage weights, i.e. the infinite-horizon cost-to-go. This
// is the paper's lambda_F term with lambda_F chosen so that the finite horizon does not change the
// optimum of an unconstrained tail. Cached while the weights stay the same.
template <int N, int NG>
void MpcTask<N, NG>::terminal_cost(const models::MpcWeights& w) {
  if (w.lambda_p == terminal_for_.lambda_p && w.lambda_v == terminal_for_.lambda_v &&
      w.lambda_a == terminal_for_.lambda_a) {
    return;
  }
  const auto& fc = cfg_.vehicle.fixed_cost;
  const mpc::ChainIntegrator<1, 3> axis(cfg_.vehicle.dt_s);
  const Mat<4, 4> A = axis.A_dense();
  const Mat<4, 1> B = axis.B_dense();
  Mat<4, 4> Q = Mat<4, 4>::Zero();
  Q.diagonal() << w.lambda_p, w.lambda_v, w.lambda_a, fc.jerk_increment;
  const double R = fc.jerk + fc.jerk_increment;
  Mat<1, 4> S = Mat<1, 4>::Zero();
  S(0, 3) = -fc.jerk_increment;
  Mat<4, 4> P = Q;
  for (int it = 0; it < 500; ++it) {
    const Mat<1, 4> G = S + B.transpose() * P * A;
    const double ru = R + (B.transpose() * P * B)(0, 0);
    Mat<4, 4> Pn = Q + A.transpose() * P * A - G.transpose() * G / ru;
    Pn = 0.5 * (Pn + Pn.transpose()).eval();
    const double change = (Pn - P).cwiseAbs().maxCoeff();
    P = Pn;
    if (change <= 1e-10 * std::max(1.0, P.cwiseAbs().maxCoeff())) break;
  }
  terminal_axis_ = P;
  terminal_for_ = w;
}

template <int N, int NG>
void MpcTask<N, NG>::build_translation(const MpcInput<NG>& in) {
  const auto& s = in.state;
  const auto& w = in.weights;
  const auto& fc = cfg_.vehicle.fixed_cost;
  const double dt = cfg_.vehicle.dt_s;
  const double vmax = cfg_.vehicle.limits.v_max_m_s;

  // Reference (paper's T_int): the pilot's world-frame velocity integrated from the current
  // position; when holding, the position where the hold began.
  Vec3 v_cmd = in.pilot.vel_world_m_s.cwiseMax(-vmax).cwiseMin(vmax);
  Vec3 p_start = s.p_world_m;
  if (in.hold) {
    if (!holding_) hold_p_world_m_ = s.p_world_m;
    holding_ = true;
    v_cmd.setZero();
    p_start = hold_p_world_m_;
  } else {
    holding_ = false;
  }
  if (!in.hold && std::fabs(v_cmd.z()) < cfg_.alt_hold_deadband_m_s) {
    if (!alt_holding_) alt_hold_z_m_ = s.p_world_m.z();
    alt_holding_ = true;
    alt_hold_z_m_ = std::clamp(alt_hold_z_m_, s.p_world_m.z() - cfg_.alt_hold_leash_m,
                               s.p_world_m.z() + cfg_.alt_hold_leash_m);
    v_cmd.z() = 0.0;
    p_start.z() = alt_hold_z_m_;
  } else {
    alt_holding_ = false;
  }

  trans_.x0 << s.p_world_m, s.v_world_m_s, s.a_world_m_s2, s.jerk_prev_m_s3;
  // The velocity and acceleration bounds must admit a path from the current state: with a0 toward
  // the bound, v keeps growing by up to a0^2 / (2 jerk_max) (+ a0 dt in discrete time) before the
  // jerk limit can stop it, and a state already past a bound can only come back. Where the state
  // cannot stay inside, the bound is widened to what it can reach (counted); a hard bound it
  // cannot meet made the QP infeasible and the solver fail, frame after frame.
  const auto& lim = cfg_.vehicle.limits;
  bool widened = false;
  for (int j = 0; j < 3; ++j) {
    const double a0 = s.a_world_m_s2(j), v0 = s.v_world_m_s(j);
    const double toward = a0 * v0 >= 0.0 ? std::fabs(a0) : 0.0;
    const double v_reach = std::fabs(v0) + toward * toward / (2.0 * lim.jerk_max_m_s3) + toward * dt + 1e-3;
    const double a_reach = std::fabs(a0) + 1e-3;
    const double vb = std::max(lim.v_max_m_s, v_reach), ab = std::max(lim.a_max_m_s2, a_reach);
    widened = widened || vb > lim.v_max_m_s || ab > lim.a_max_m_s2;
    trans_.lbx(3 + j) = -vb;
    trans_.ubx(3 + j) = vb;
    trans_.lbx(6 + j) = -ab;
    trans_.ubx(6 + j) = ab;
  }
  if (widened) ++status_.bounds_widened;
  // Costs of the paper's objective written as 1/2 x'Hx + q'x: H = 2 * weight.
  Vec<12> hdiag;
  hdiag << Vec3::Constant(w.lambda_p), Vec3::Constant(w.lambda_v), Vec3::Constant(w.lambda_a),
      Vec3::Constant(fc.jerk_increment);
  hdiag *= 2.0;
  terminal_cost(w);
  Mat<12, 12> h_terminal = Mat<12, 12>::Zero();
  for (int bi = 0; bi < 4; ++bi)
    for (int bj = 0; bj < 4; ++bj)
      h_terminal.block<3, 3>(3 * bi, 3 * bj) = 2.0 * terminal_axis_(bi, bj) * Mat3::Identity();

  const int ng = static_cast<int>(in.corridor.size());
  for (int k = 0; k <= N; ++k) {
    Vec<12> xref = Vec<12>::Zero();
    xref.head<3>() = p_start + v_cmd * (k * dt);
    xref.segment<3>(3) = v_cmd;
    if (k < N) {
      trans_.Q[k] = hdiag.asDiagonal();
      trans_.q[k] = -hdiag.cwiseProduct(xref);
      trans_.R[k] = Mat3::Identity() * 2.0 * (fc.jerk + fc.jerk_increment);
      trans_.S[k].setZero();
      trans_.S[k].template rightCols<3>() = -2.0 * fc.jerk_increment * Mat3::Identity();
      trans_.r[k].setZero();
    } else {
      trans_.Q[k] = h_terminal;
      trans_.q[k] = -h_terminal * xref;
    }
    trans_.ng[k] = ng;
    for (int i = 0; i < ng; ++i) {
      trans_.G[k].row(i) = in.corridor[static_cast<std::size_t>(i)].n.transpose();
      trans_.g[k](i) = in.corridor[static_cast<std::size_t>(i)].d;
    }
  }
}

template <int N, int NG>
void MpcTask<N, NG>::build_yaw(const MpcInput<NG>& in) {
  const auto& w = in.weights;
  const auto& fc = cfg_.vehicle.fixed_cost;
  const double dt = cfg_.vehicle.dt_s;
  const double rmax = cfg_.vehicle.limits.yaw_rate_max_rad_s;

  // Yaw is planned relative to the current yaw (d = psi - psi_now): the observability quadratic
  // is fitted in that coordinate, so a target across +-180 deg is reached the short way.
  yaw_.x0 << 0.0, in.state.yaw_rate_prev_rad_s;
  const YawMode mode = in.hold ? YawMode::kFixedRate : in.yaw_mode;
  double rate_ref = 0.0;
  if (!in.hold && mode == YawMode::kFixedRate) rate_ref = std::clamp(in.fixed_yaw_rate_rad_s, -rmax, rmax);
  if (!in.hold && mode == YawMode::kManual) rate_ref = std::clamp(in.pilot.yaw_rate_rad_s, -rmax, rmax);

  double q_yaw = 0.0, g_yaw = 0.0, r_rate = 2.0 * w.lambda_yaw_rate, r_lin = 0.0;
  const bool look = mode == YawMode::kObservability && in.look && std::isfinite(in.look_yaw_body_rad);
  // A look turns at a bounded rate: a spin at the vehicle's limit costs the odometry more than it shows.
  double rate_bound = look ? std::min(rmax, cfg_.look_yaw_rate_max_rad_s) : rmax;
  if (mode == YawMode::kObservability && in.obs_yaw_rate_max_rad_s > 0.0)
    rate_bound = std::min(rate_bound, in.obs_yaw_rate_max_rad_s);
  yaw_.lbu.setConstant(-rate_bound);
  yaw_.ubu.setConstant(rate_bound);
  const bool track_angle = mode == YawMode::kFixedRate;
  if (mode == YawMode::kObservability) {
    // Paper: H' = H + lambda_obs h I_psi, g' = g + lambda_obs g e_psi (h clamped convex).
    if (look) {
      q_yaw = 2.0 * cfg_.look_weight;
      g_yaw = -2.0 * cfg_.look_weight * wrap_angle_rad(in.look_yaw_body_rad);
    } else if (in.obs.valid) {
      q_yaw = w.lambda_obs * std::max(in.obs.h, 0.0);
      g_yaw = w.lambda_obs * in.obs.g;
    }
  } else {
    r_rate = 2.0 * fc.yaw_track;
    r_lin = -2.0 * fc.yaw_track * rate_ref;
  }
  const double rcon = 2.0 * fc.yaw_rate_increment;
  for (int k = 0; k <= N; ++k) {
    Mat<2, 2> Q = Mat<2, 2>::Zero();
    Vec2 q = Vec2::Zero();
    Q(0, 0) = q_yaw;
    q(0) = g_yaw;
    if (track_angle) {
      Q(0, 0) += 2.0 * fc.yaw_track;
      q(0) += -2.0 * fc.yaw_track * rate_ref * (k * dt);
    }
    // (u_k - u_{k-1})^2 = u_k^2 - 2 u_k u_{k-1} + u_{k-1}^2: the last term sits on the state
    // u_prev of stage k, for k < N only (the terminal stage has no increment; a cost there pulled
    // the last yaw rate toward zero).
    Q(1, 1) = k < N ? rcon : 0.0;
    yaw_.Q[k] = Q;
    yaw_.q[k] = q;
    if (k < N) {
      yaw_.R[k] = Mat<1, 1>::Constant(r_rate + rcon);
      yaw_.S[k] << 0.0, -rcon;
      yaw_.r[k] = Vec<1>::Constant(r_lin);
    }
  }
}

template <int N, int NG>
void MpcTask<N, NG>::brake(const VehicleState& s, MpcPlan<N>* plan) const {
  // Stop on the jerk limit: jerk = -kv v - ka a, yaw held.
  const double dt = cfg_.vehicle.dt_s;
  const double jmax = cfg_.vehicle.limits.jerk_max_m_s3;
  const double amax = cfg_.vehicle.limits.a_max_m_s2;
  plan->dt_s = dt;
  plan->p[0] = s.p_world_m.allFinite() ? s.p_world_m : (last_.valid ? last_.p[0] : Vec3::Zero());
  plan->v[0] = s.v_world_m_s.allFinite() ? s.v_world_m_s : Vec3::Zero();
  plan->a[0] = s.a_world_m_s2.allFinite() ? s.a_world_m_s2 : Vec3::Zero();
  plan->yaw[0] = std::isfinite(s.yaw_rad) ? wrap_angle_rad(s.yaw_rad) : (last_.valid ? last_.yaw[0] : 0.0);
  for (int k = 0; k < N; ++k) {
    const Vec3 j =
        (-cfg_.brake_gain_v * plan->v[k] - cfg_.brake_gain_a * plan->a[k]).cwiseMax(-jmax).cwiseMin(jmax);
    plan->jerk[k] = j;
    plan->yaw_rate[k] = 0.0;
    plan->p[k + 1] = plan->p[k] + plan->v[k] * dt + plan->a[k] * (dt * dt / 2) + j * (dt * dt * dt / 6);
    plan->v[k + 1] = plan->v[k] + plan->a[k] * dt + j * (dt * dt / 2);
    plan->a[k + 1] = (plan->a[k] + j * dt).cwiseMax(-amax).cwiseMin(amax);
    plan->yaw[k + 1] = plan->yaw[k];
  }
  plan->source = PlanSource::kBraking;
  plan->valid = true;
}

template <int N, int NG>
Status MpcTask<N, NG>::shift(MpcPlan<N>* plan) {
  if (!last_.valid || status_.shifts >= N - 1) {
    VehicleState s;
    if (last_.valid) {
      s.p_world_m = last_.p[1];
      s.v_world_m_s = last_.v[1];
      s.a_world_m_s2 = last_.a[1];
      s.yaw_rad = last_.yaw[1];
    }
    brake(s, plan);
    ++status_.braking;
    status_.source = PlanSource::kBraking;
    last_ = *plan;
    return Status::kDegraded;
  }
  MpcPlan<N> next = last_;
  for (int k = 0; k < N; ++k) {
    next.p[k] = last_.p[k + 1];
    next.v[k] = last_.v[k + 1];
    next.a[k] = last_.a[k + 1];
    next.yaw[k] = last_.yaw[k + 1];
  }
  for (int k = 0; k + 1 < N; ++k) {
    next.jerk[k] = last_.jerk[k + 1];
    next.yaw_rate[k] = last_.yaw_rate[k + 1];
  }
  // The appended last step: no jerk, no yaw rate.
  const double dt = last_.dt_s;
  next.jerk[N - 1].setZero();
  next.yaw_rate[N - 1] = 0.0;
  next.p[N] = next.p[N - 1] + next.v[N - 1] * dt + next.a[N - 1] * (dt * dt / 2);
  next.v[N] = next.v[N - 1] + next.a[N - 1] * dt;
  next.a[N] = next.a[N - 1];
  next.yaw[N] = next.yaw[N - 1];
  next.source = PlanSource::kShifted;
  ++status_.shifts;
  ++status_.shifted;
  status_.source = PlanSource::kShifted;
  *plan = next;
  last_ = next;
  return Status::kDegraded;
}

template <int N, int NG>
Status MpcTask<N, NG>::step(const MpcInput<NG>& in, MpcPlan<N>* plan) {
  if (plan == nullptr) return Status::kInvalidArgument;
  ++status_.solves;
  if (!valid_input(in)) {
    ++status_.invalid_inputs;
    ++status_.failures;
    status_.status = Status::kNotFinite;
    (void)shift(plan);
    return Status::kNotFinite;
  }
  build_translation(in);
  build_yaw(in);
  status_.translation = tqp_.solve(trans_, cfg_.qp);
  status_.yaw = yqp_.solve(yaw_, cfg_.qp);
  status_.iterations = std::max(tqp_.stats().iterations, yqp_.stats().iterations);
  status_.corridor_violation_m = tqp_.stats().max_soft_violation;
  status_.corridor_violated = status_.corridor_violation_m > cfg_.report_violation_m;
  if (status_.corridor_violated) ++status_.violated_solves;

  auto usable = [&](mpc::QpStatus st, const mpc::QpStats& stats) {
    return st == mpc::QpStatus::kConverged ||
           (st == mpc::QpStatus::kIterationCap && stats.res_ineq <= cfg_.accept_violation_m);
  };
  if (!usable(status_.translation, tqp_.stats()) || !usable(status_.yaw, yqp_.stats())) {
    ++status_.failures;
    status_.status = Status::kNumericalFailure;
    (void)shift(plan);
    return Status::kNumericalFailure;
  }
  MpcPlan<N> out;
  out.dt_s = cfg_.vehicle.dt_s;
  double check = 0.0;
  for (int k = 0; k <= N; ++k) {
    const auto& x = tqp_.x(k);
    out.p[k] = x.template head<3>();
    out.v[k] = x.template segment<3>(3);
    out.a[k] = x.template segment<3>(6);
    out.yaw[k] = wrap_angle_rad(in.state.yaw_rad + yqp_.x(k)(0));
    check += x.sum() + out.yaw[k];
    if (k < N) {
      out.jerk[k] = tqp_.u(k);
      out.yaw_rate[k] = yqp_.u(k)(0);
      check += out.yaw_rate[k];
    }
  }
  if (!std::isfinite(check)) {  // never hand a NaN to the flight controller
    ++status_.failures;
    status_.status = Status::kNumericalFailure;
    (void)shift(plan);
    return Status::kNumericalFailure;
  }
  out.source = PlanSource::kSolved;
  out.valid = true;
  *plan = out;
  last_ = out;
  status_.shifts = 0;
  status_.source = PlanSource::kSolved;
  status_.status = status_.translation == mpc::QpStatus::kConverged ? Status::kOk : Status::kIterationCap;
  return status_.status == Status::kIterationCap ? Status::kDegraded : Status::kOk;
}

}  // namespace aware::tasks
