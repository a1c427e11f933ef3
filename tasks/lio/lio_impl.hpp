// LioTask implementation (included by lio.hpp).
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "tasks/lio/so3.hpp"

namespace aware::tasks {
namespace lio_detail {

inline std::int64_t voxel_key(const Vec3f& p, float inv) {
  const auto ix = static_cast<std::int64_t>(std::floor(p.x() * inv)), iy = static_cast<std::int64_t>(std::floor(p.y() * inv)),
             iz = static_cast<std::int64_t>(std::floor(p.z() * inv));
  return (ix & 0x1FFFFF) | ((iy & 0x1FFFFF) << 21) | ((iz & 0x1FFFFF) << 42);
}

// A^-1 from its factorisation, one unit column at a time: vector solves, where a matrix
// right-hand side would go through Eigen's blocked triangular solver and its alloca'd blocks.
// The solve goes into a plain vector: with a column block as the destination Eigen's vector
// solver keeps an alloca for strided right-hand sides.
template <typename Factor, int N>
void inverse_by_columns(const Factor& f, Mat<N, N>* inv) {
  for (int c = 0; c < N; ++c) {
    const Vec<N> x = f.solve(Vec<N>::Unit(c));
    inv->col(c) = x;
  }
}

// Eigenvalues of a symmetric matrix, ascending, by cyclic Jacobi rotations (fixed size, no
// temporaries; Eigen's tridiagonalisation uses alloca'd work vectors).
template <int N>
Vec<N> symmetric_eigenvalues(Mat<N, N> a) {
  for (int sweep = 0; sweep < 30; ++sweep) {
    double off = 0.0;
    for (int p = 0; p < N; ++p)
      for (int q = p + 1; q < N; ++q) off += a(p, q) * a(p, q);
    if (off <= 1e-30 * (a.diagonal().squaredNorm() + 1e-300)) break;
    for (int p = 0; p < N; ++p)
      for (int q = p + 1; q < N; ++q) {
        if (a(p, q) == 0.0) continue;
        const double theta = (a(q, q) - a(p, p)) / (2.0 * a(p, q));
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double cs = 1.0 / std::sqrt(t * t + 1.0), sn = t * cs;
        for (int k = 0; k < N; ++k) {  // A <- J' A J, rows then columns p and q
          const double akp = a(k, p), akq = a(k, q);
          a(k, p) = cs * akp - sn * akq;
          a(k, q) = sn * akp + cs * akq;
        }
        for (int k = 0; k < N; ++k) {
          const double apk = a(p, k), aqk = a(q, k);
          a(p, k) = cs * apk - sn * aqk;
          a(q, k) = sn * apk + cs * aqk;
        }
      }
  }
  Vec<N> ev = a.diagonal();
  std::sort(ev.data(), ev.data() + N);
  return ev;
}

}  // namespace lio_detail

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::configure(const LioConfig& cfg) {
  cfg_ = cfg;
  mounted_ = !cfg.R_body_lidar.isIdentity(0.0) || !cfg.t_body_lidar_m.isZero(0.0) || cfg.estimates_calibration();
  map_.configure(cfg.map_voxel_m, cfg.map_min_distance_m);
  reset();
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::reset() {
  status_ = LioStatus{};
  status_.R_body_lidar = cfg_.R_body_lidar;
  status_.t_body_lidar_m = cfg_.t_body_lidar_m;
  status_.lidar_time_offset_s = cfg_.lidar_time_offset_s;
  x_ = LioState{};
  P_.setIdentity();
  P_ *= 1e-4;
  Pac_.setZero();
  Pcc_.setZero();
  Pcc_.diagonal() << Vec3::Constant(cfg_.extrinsic_rotation_sigma_rad * cfg_.extrinsic_rotation_sigma_rad),
      Vec3::Constant(cfg_.extrinsic_translation_sigma_m * cfg_.extrinsic_translation_sigma_m),
      cfg_.time_offset_sigma_s * cfg_.time_offset_sigma_s;
  map_.clear();
  ingest_.reset_clock();
  imu_n_ = 0;
  have_imu_ = false;
  t_state_s_ = 0.0;
  acc_sum_.setZero();
  acc_sq_.setZero();
  gyro_sum_.setZero();
  init_n_ = 0;
  init_start_s_ = -1.0;
  gravity0_m_s2_ = 9.81;
  odo_ = ImuOdometryPropagator{};
  odo_applied_ = 0;
  recovery_left_ = 0;
  recovery_scans_ = 0;
  map_scans_ = 0;
  matched_n_ = 0;
  jump_after_ = -1;
  past_n_ = 0;
  R_gyro_.setIdentity();
  map_empty_ = true;
  R_prev_.setIdentity();
  p_prev_.setZero();
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::initialise_from_imu() {
  // Static initialisation: gravity from the mean specific force (the world z axis points against
  // it, yaw starts at zero), the gyro bias from the mean rate.
  const Vec3 a = acc_sum_ / init_n_;
  x_ = LioState{};
  x_.R_world_body = Quat::FromTwoVectors(a.normalized(), Vec3::UnitZ()).toRotationMatrix();
  x_.gyro_bias = gyro_sum_ / init_n_;
  x_.gravity_m_s2 = Vec3(0.0, 0.0, -a.norm());
  gravity0_m_s2_ = a.norm();
  P_.setZero();
  P_.diagonal() << Vec3(1e-4, 1e-4, 1e-6), Vec3::Constant(1e-6), Vec3::Constant(1e-4), Vec3::Constant(1e-5),
      Vec3::Constant(1e-2), Vec3::Constant(1e-4);
  Pac_.setZero();
  R_prev_ = x_.R_world_body;
  p_prev_ = x_.p_world_m;
  status_.phase = LioPhase::kRunning;
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
Status LioTask<S, V, K, I>::add_imu(const ImuSample& s) {
  const Status st = ingest_.check_imu(s);
  if (st != Status::kOk && st != Status::kTimeout) {
    ++status_.imu_rejected;
    return st;
  }
  return add_checked_imu(s, st == Status::kTimeout);
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
Status LioTask<S, V, K, I>::add_checked_imu(const ImuSample& s_imu, bool gap) {
  ImuSample s = s_imu;
  if (!cfg_.R_body_imu.isIdentity(0.0)) {  // into the body frame
    s.gyro_rad_s = cfg_.R_body_imu * s_imu.gyro_rad_s;
    s.accel_m_s2 = cfg_.R_body_imu * s_imu.accel_m_s2;
  }
  const Status st = gap ? Status::kTimeout : Status::kOk;
  if (gap) ++status_.imu_gaps;
  const double t = s.stamp.to_s();
  if (status_.phase == LioPhase::kInitialising) {
    if (init_start_s_ < 0.0 || st == Status::kTimeout) {
      init_start_s_ = t;
      acc_sum_.setZero();
      acc_sq_.setZero();
      gyro_sum_.setZero();
      init_n_ = 0;
    }
    acc_sum_ += s.accel_m_s2;
    acc_sq_ += s.accel_m_s2.cwiseProduct(s.accel_m_s2);
    gyro_sum_ += s.gyro_rad_s;
    ++init_n_;
    const Vec3 mean = acc_sum_ / init_n_;
    const Vec3 var = (acc_sq_ / init_n_ - mean.cwiseProduct(mean)).cwiseMax(0.0);
    if (std::sqrt(var.maxCoeff()) > cfg_.init_max_accel_std_m_s2) {  // moving: start again
      init_start_s_ = -1.0;
      return Status::kDegraded;
    }
    if (t - init_start_s_ >= cfg_.init_duration_s && init_n_ >= 20) {
      initialise_from_imu();
      t_state_s_ = t;
      last_imu_ = s;
      have_imu_ = true;
    }
    return st;
  }
  if (status_.phase == LioPhase::kDiverged) {
    odo_.invalidate();
    return Status::kDegraded;
  }
  if (imu_n_ == I) {  // no scan for a while: integrate the oldest sample to make room
    propagate_to(imu_[0].stamp.to_s());
    restart_imu_odometry();
  }
  imu_[imu_n_++] = s;
  advance_imu_odometry();
  return st;
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
template <int NC>
Status LioTask<S, V, K, I>::update() {
  // N error states: the 18 of the filter, then (NC = 7) corrections to the LiDAR extrinsic's
  // rotation (right perturbation) and translation and to its time offset, which move a body-frame
  // registration point p = R_bl p_l + t_bl by -R_bl [p_l]x dth + dt + dtd (w x p + v_body).
  constexpr int N = 18 + NC, M = 6 + NC;
  const LioState x_prop = x_;
  Mat<N, N> P;
  if constexpr (NC == 0) {
    P = P_;
  } else {
    P.template topLeftCorner<18, 18>() = P_;
    P.template topRightCorner<18, NC>() = Pac_;
    P.template bottomLeftCorner<NC, 18>() = Pac_.transpose();
    P.template bottomRightCorner<NC, NC>() = Pcc_;
  }
  Mat<N, N> P_inv;
  {
    const Eigen::LDLT<Mat<N, N>> ldlt(P);
    lio_detail::inverse_by_columns(ldlt, &P_inv);
  }
  if (!P_inv.allFinite()) return Status::kNumericalFailure;
  const double w = 1.0 / (cfg_.point_sigma_m * cfg_.point_sigma_m);
  const float max_d2 = cfg_.plane_max_distance_m * cfg_.plane_max_distance_m;
  const int kp = std::min(cfg_.plane_points, 8);
  Mat<M, M> HTH = Mat<M, M>::Zero(), HTH_raw = Mat<M, M>::Zero();
  int degenerate = 0;
  Mat<N, N> hess;
  Vec<NC> c = Vec<NC>::Zero();  // this update's calibration correction
  const Mat3 R_bl = status_.R_body_lidar, R_lb = R_bl.transpose();
  const Vec3 t_bl = status_.t_body_lidar_m;
  int it = 0;
  double last_step = 1.0;
  for (; it < cfg_.max_iterations; ++it) {
    HTH.setZero();
    Vec<M> HTr = Vec<M>::Zero();
    int count = 0;
    double sum_abs = 0.0;
    const Mat3f Rf = x_.R_world_body.cast<float>();
    const Vec3f pf = x_.p_world_m.cast<float>();
    // Correspondences (k nearest map points and their plane) are searched in the first iteration
    // and again only after a large step; small steps reuse them (as FAST-LIO2 does).
    const bool search = it == 0 || last_step > 0.02;
    if (search) search_correspondences(Rf, pf, kp, max_d2);
    for (std::size_t i = 0; i < reg_n_; ++i) {
      if (!plane_ok_[i]) continue;
      const Vec3f nf = plane_n_[i];
      const Vec3 n = nf.cast<double>();
      const Vec3f rb = reg_[i];
      Vec3 pb = rb.cast<double>();
      Vec<M> J;
      const Vec3 n_body = x_.R_world_body.transpose() * n;
      if constexpr (NC > 0) {
        const Vec3 p_l = R_lb * (pb - t_bl);
        const Vec3 motion = w_end_body_.cross(pb) + v_end_body_;
        // A quantity not refined has no Jacobian: its correction stays exactly zero.
        J.template segment<3>(6) = cfg_.estimate_extrinsic_rotation
                                       ? Vec3(-(R_bl * lio_detail::skew(p_l)).transpose() * n_body)
                                       : Vec3::Zero();
        J.template segment<3>(9) = cfg_.estimate_extrinsic_translation ? n_body : Vec3::Zero();
        J(12) = cfg_.estimate_time_offset ? n_body.dot(motion) : 0.0;
        pb += R_bl * c.template head<3>().cross(p_l) + c.template segment<3>(3) + c(6) * motion;
      }
      if constexpr (NC == 0) {
        // The 18-state filter's residual in single precision, as it always was.
        const Vec3f pw = Rf * rb + pf;
        const double r0 = n.dot(pw.cast<double>()) + plane_d_[i];
        if (1.0 - 0.9 * std::fabs(r0) / std::sqrt(std::max(pb.norm(), 1e-3)) <= 0.9) continue;  // FAST-LIO's gate
        J.template head<3>() = pb.cross(n_body);
        J.template tail<3>() = n;
        HTH += w * J * J.transpose();
        HTr += w * J * r0;
        sum_abs += std::fabs(r0);
      } else {
        const double r = n.dot(x_.R_world_body * pb + x_.p_world_m) + plane_d_[i];
        if (1.0 - 0.9 * std::fabs(r) / std::sqrt(std::max(pb.norm(), 1e-3)) <= 0.9) continue;
        J.template head<3>() = pb.cross(n_body);
        J.template segment<3>(3) = n;
        HTH += w * J * J.transpose();
        HTr += w * J * r;
        sum_abs += std::fabs(r);
      }
      ++count;
    }
    status_.correspondences = count;
    status_.mean_residual_m = count > 0 ? sum_abs / count : 0.0;
    if (count < cfg_.min_correspondences) return Status::kDegraded;
    HTH_raw = HTH;
    degenerate = 0;
    if (cfg_.degenerate_info_min > 0.0) {
      // Solution remapping on the position block: drop the scan's information (and gradient) along
      // eigen-directions of sum(n n^T) that are too weak, so the step there comes from the prior alone.
      const Eigen::SelfAdjointEigenSolver<Mat3> es(HTH.template block<3, 3>(3, 3) / w);
      Mat<M, M> T = Mat<M, M>::Identity();
      for (int k = 0; k < 3; ++k) {
        if (!(es.eigenvalues()(k) < cfg_.degenerate_info_min)) continue;
        const Vec3 u = es.eigenvectors().col(k);
        T.template block<3, 3>(3, 3) -= u * u.transpose();
        ++degenerate;
      }
      if (degenerate > 0) {
        HTH = T * HTH * T;
        HTr = T * HTr;
      }
    }
    // Gauss-Newton on the MAP cost: prior (x boxminus x_prop) weighted by P^-1 plus the planes.
    Vec<N> dx;
    dx.template segment<3>(0) = lio_detail::so3_log(x_prop.R_world_body.transpose() * x_.R_world_body);
    dx.template segment<3>(3) = x_.p_world_m - x_prop.p_world_m;
    dx.template segment<3>(6) = x_.v_world_m_s - x_prop.v_world_m_s;
    dx.template segment<3>(9) = x_.gyro_bias - x_prop.gyro_bias;
    dx.template segment<3>(12) = x_.accel_bias - x_prop.accel_bias;
    dx.template segment<3>(15) = x_.gravity_m_s2 - x_prop.gravity_m_s2;
    if constexpr (NC > 0) dx.template tail<NC>() = c;
    hess = P_inv;
    hess.template topLeftCorner<6, 6>() += HTH.template topLeftCorner<6, 6>();
    Vec<N> grad = P_inv * dx;
    grad.template head<6>() += HTr.template head<6>();
    if constexpr (NC > 0) {
      hess.template bottomRightCorner<NC, NC>() += HTH.template bottomRightCorner<NC, NC>();
      hess.template block<6, NC>(0, 18) += HTH.template topRightCorner<6, NC>();
      hess.template block<NC, 6>(18, 0) += HTH.template bottomLeftCorner<NC, 6>();
      grad.template tail<NC>() += HTr.template tail<NC>();
    }
    const Vec<N> step = -hess.ldlt().solve(grad);
    if (!step.allFinite()) return Status::kNumericalFailure;
    x_.R_world_body = x_.R_world_body * lio_detail::so3_exp(step.template segment<3>(0));
    x_.p_world_m += step.template segment<3>(3);
    x_.v_world_m_s += step.template segment<3>(6);
    x_.gyro_bias += step.template segment<3>(9);
    x_.accel_bias += step.template segment<3>(12);
    x_.gravity_m_s2 += step.template segment<3>(15);
    if constexpr (NC > 0) c += step.template tail<NC>();
    last_step = step.template head<6>().norm();
    if (last_step < 1e-4) {
      ++it;
      break;
    }
  }
  status_.iterations = it;
  Mat<N, N> P_new;
  lio_detail::inverse_by_columns(hess.ldlt(), &P_new);
  if constexpr (NC == 0) {
    P_ = 0.5 * (P_new + P_new.transpose());
  } else {
    const Mat<N, N> Ps = 0.5 * (P_new + P_new.transpose());
    P_ = Ps.template topLeftCorner<18, 18>();
    Pac_ = Ps.template topRightCorner<18, NC>();
    Pcc_ = Ps.template bottomRightCorner<NC, NC>();
    apply_calibration(c);
  }
  status_.info_eigenvalues = lio_detail::symmetric_eigenvalues<6>(HTH_raw.template topLeftCorner<6, 6>() / w);
  status_.position_info_eigenvalues = lio_detail::symmetric_eigenvalues<3>(HTH_raw.template block<3, 3>(3, 3) / w);
  status_.degenerate_directions = degenerate;
  if (degenerate > 0) ++status_.degenerate_scans;
  return Status::kOk;
}

// Folds an update's calibration correction into the mount the filter flies with, and moves this
// scan's registration points (about to enter the map) by it.
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::apply_calibration(const Vec<7>& c) {
  const Mat3 R_bl = status_.R_body_lidar;
  const Vec3 t_bl = status_.t_body_lidar_m;
  for (std::size_t i = 0; i < reg_n_; ++i) {
    const Vec3 pb = reg_[i].template cast<double>();
    const Vec3 p_l = R_bl.transpose() * (pb - t_bl);
    const Vec3 moved = pb + R_bl * c.template head<3>().cross(p_l) + c.template segment<3>(3) +
                       c(6) * (w_end_body_.cross(pb) + v_end_body_);
    reg_[i] = moved.cast<float>();
  }
  status_.R_body_lidar = R_bl * lio_detail::so3_exp(c.template head<3>());
  status_.t_body_lidar_m = t_bl + c.template segment<3>(3);
  status_.lidar_time_offset_s += c(6);
  const Vec<7> on = (Vec<7>() << Vec3::Constant(cfg_.estimate_extrinsic_rotation ? 1.0 : 0.0),
                     Vec3::Constant(cfg_.estimate_extrinsic_translation ? 1.0 : 0.0),
                     cfg_.estimate_time_offset ? 1.0 : 0.0)
                        .finished();
  status_.calibration_sigma = Pcc_.diagonal().cwiseSqrt().cwiseProduct(on);
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
std::size_t LioTask<S, V, K, I>::voxel_filter(const PointXYZ* dp, std::size_t nd, float inv) {
  // The voxel filter, a second pass so that the table slot of the point kAhead on is prefetched
  // (the table is 1 MiB, read at random).
  constexpr std::size_t kAhead = 16;
  constexpr int kBits = std::countr_zero(kFilter);
  const auto key_of = [&](const PointXYZ& p) { return lio_detail::voxel_key(Vec3f(p.x, p.y, p.z), inv); };
  std::size_t cells = 0;
  for (std::size_t i = 0; i < nd; ++i) {
    if (i + kAhead < nd) {
      const void* line = &ftab_[hash_slot(static_cast<std::uint64_t>(key_of(dp[i + kAhead])), kBits)];
      __builtin_prefetch(line);
    }
    const Vec3f q(dp[i].x, dp[i].y, dp[i].z);
    const std::int64_t key = key_of(dp[i]);
    std::size_t s = hash_slot(static_cast<std::uint64_t>(key), kBits);
    while (ftab_[s].gen == fgen_ && ftab_[s].key != key) s = (s + 1) & (kFilter - 1);
    if (ftab_[s].gen != fgen_) {
      ftab_[s] = FilterSlot{key, fgen_, static_cast<std::uint32_t>(cells)};
      fsum_[cells] = Vec3f::Zero();
      fcount_[cells] = 0;
      ++cells;
    }
    fsum_[ftab_[s].cell] += q;
    ++fcount_[ftab_[s].cell];
  }
  return cells;
}

// Inserts the registration points at the updated pose. Pipelined as the search (kAhead as the
// filter's); an insertion may move table slots, so the look-ahead only prefetches and each
// insertion finds its voxel again.
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::insert_into_map() {
  constexpr std::size_t kAhead = 16;
  const Mat3f Rf = x_.R_world_body.cast<float>();
  const Vec3f pf = x_.p_world_m.cast<float>();
  for (std::size_t i = 0; i < reg_n_; ++i) {
    if (i + kAhead < reg_n_) map_.prefetch_slot(Rf * reg_[i + kAhead] + pf);
    if (i + kAhead / 2 < reg_n_) map_.prefetch_voxel(Rf * reg_[i + kAhead / 2] + pf);
    map_.insert(Rf * reg_[i] + pf);
  }
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
Status LioTask<S, V, K, I>::process_scan(TimeNs scan_start, DurationNs duration, const TimedPoint* points, std::size_t n,
                                         Output* out) {
  out->valid = false;
  out->deskewed.clear();
  ++status_.scans;
  if (status_.phase == LioPhase::kInitialising) return status_.last = Status::kSkipped;
  if (status_.phase == LioPhase::kDiverged) return status_.last = Status::kNumericalFailure;
  const double t0 = scan_start.to_s() + status_.lidar_time_offset_s, t1 = t0 + duration.to_s();
  if (!(t1 > t_state_s_)) {  // the state already moved past this scan (IMU overflow or late scan)
    ++status_.stale_imu;
    return status_.last = Status::kStale;
  }
  const LioState before = x_;
  const Mat<18, 18> P_before = P_;
  nodes_n_ = 0;
  propagate_to(t1);
  const Mat3 R1 = x_.R_world_body;
  const Vec3 p1 = x_.p_world_m;
  // Deskew every valid point into the body frame at the scan end; filter for registration.
  const float inv = 1.0f / cfg_.scan_voxel_m;
  if (++fgen_ == 0) {  // the generation wrapped (after 2^32 scans): clear once
    ftab_.fill(FilterSlot{});
    fgen_ = 1;
  }
  std::size_t cursor = 0;
  if (cfg_.deskew) prepare_deskew(R1, p1);
  for (std::size_t i = 0; i < n; ++i) {
    const TimedPoint& tp = points[i];
    if (!ingest_.check_point(tp)) {
      ++status_.points_rejected;
      continue;
    }
    Vec3 pb(tp.x_m, tp.y_m, tp.z_m);
    if (mounted_) pb = status_.R_body_lidar * pb + status_.t_body_lidar_m;  // LiDAR -> body
    if (cfg_.deskew) pb = deskew(t0 + tp.dt_s, pb, &cursor);
    const Vec3f q = pb.cast<float>();
    if (out->deskewed.push_back(PointXYZ{q.x(), q.y(), q.z()}) != Status::kOk) continue;
  }
  const std::size_t cells = voxel_filter(out->deskewed.begin(), out->deskewed.size(), inv);
  status_.scan_points = static_cast<int>(out->deskewed.size());
  reg_n_ = cells;
  for (std::size_t c = 0; c < cells; ++c) reg_[c] = fsum_[c] / static_cast<float>(fcount_[c]);
  status_.registration_points = static_cast<int>(reg_n_);
  Status st = Status::kOk;
  status_.correspondences = 0;
  planes_fresh_ = false;
  if (reg_n_ == 0) {
    ++status_.empty_scans;
    st = Status::kEmpty;
  } else if (!map_empty_) {
    if (cfg_.estimates_calibration()) {  // the time offset's Jacobian: the body's motion at the scan end
      w_end_body_ = last_imu_.gyro_rad_s - x_.gyro_bias;
      v_end_body_ = x_.R_world_body.transpose() * x_.v_world_m_s;
    }
    st = cfg_.estimates_calibration() ? update<7>() : update<0>();
    // A failed update returns before it touches the covariance or the calibration: only the
    // iterated state needs restoring.
    if (st == Status::kNumericalFailure) {  // keep the prediction, not a broken update
      x_ = before;
      P_ = P_before;
      nodes_n_ = 0;
      propagate_to(t1);
    }
    if (st != Status::kOk) ++status_.degraded_scans;
  }
  // Registration lost: the scan had points enough but few found a plane in the map.
  const bool tried = !map_empty_ && map_scans_ >= cfg_.lost_min_map_scans &&
                     reg_n_ >= static_cast<std::size_t>(cfg_.min_correspondences);
  status_.matched_frac =
      !map_empty_ && reg_n_ > 0 ? static_cast<double>(status_.correspondences) / static_cast<double>(reg_n_) : 0.0;
  const bool lost = tried && (st != Status::kOk || status_.matched_frac < cfg_.lost_match_frac);
  status_.lost_streak = lost ? status_.lost_streak + 1 : 0;
  const bool jumped = tried && note_registration_jump(st == Status::kOk ? status_.matched_frac : 0.0);
  LioDivergence why = check_divergence();
  if (why == LioDivergence::kNone && jumped) why = LioDivergence::kRegistrationJump;
  if (why != LioDivergence::kNone) {
    if (status_.divergences++ == 0) status_.first_divergence = why;
    status_.last_divergence = why;
    if (why == LioDivergence::kNotFinite) {  // nothing of this scan can be kept: its points went through that state
      x_ = before;
      P_ = P_before;
      out->deskewed.clear();
      reg_n_ = 0;
    }
    if (!cfg_.reset_on_divergence || why == LioDivergence::kCovariance || why == LioDivergence::kRecoveryTimeout) {
      status_.phase = LioPhase::kDiverged;
      x_ = before;  // report the last good state
      P_ = P_before;
      out->state = x_;
      out->stamp = scan_start + duration + DurationNs::from_s(status_.lidar_time_offset_s);
      return status_.last = Status::kNumericalFailure;
    }
    reinitialise_in_flight(why);
    st = Status::kDegraded;
  } else if (status_.phase == LioPhase::kRecovering) {
    ++recovery_scans_;
    recovery_left_ = st == Status::kOk && !lost ? recovery_left_ - 1 : cfg_.recovery_scans;
    if (recovery_left_ <= 0) status_.phase = LioPhase::kRunning;
  }
  if ((st == Status::kOk || map_empty_) && reg_n_ > 0) {  // an empty (or just cleared) map starts from this scan
    insert_into_map();
    map_empty_ = false;
    ++map_scans_;
  }
  status_.map_voxels = map_.voxels();
  status_.map_points = map_.points();
  status_.map_evictions = map_.evictions();
  // Outputs: the updated state; the deskewed points stay in the propagated scan-end frame, which
  // the update moved by a small correction: re-express them in the updated body frame.
  const Mat3 dR = x_.R_world_body.transpose() * R1;
  const Vec3 dt = x_.R_world_body.transpose() * (p1 - x_.p_world_m);
  if (!out->deskewed.empty() && (!dR.isIdentity(1e-9) || dt.norm() > 1e-9)) {
    const Mat3f dRf = dR.cast<float>();
    const Vec3f dtf = dt.cast<float>();
    for (auto& q : out->deskewed) {
      const Vec3f v = dRf * Vec3f(q.x, q.y, q.z) + dtf;
      q = PointXYZ{v.x(), v.y(), v.z()};
    }
  }
  out->stamp = scan_start + duration + DurationNs::from_s(status_.lidar_time_offset_s);
  out->state = x_;
  out->recovering = status_.phase == LioPhase::kRecovering;
  out->reset_counter = static_cast<std::uint32_t>(status_.resets);
  out->pose_covariance = pose_covariance();
  out->R_curr_prev = x_.R_world_body.transpose() * R_prev_;
  out->t_curr_prev = x_.R_world_body.transpose() * (p_prev_ - x_.p_world_m);
  R_prev_ = x_.R_world_body;
  p_prev_ = x_.p_world_m;
  out->valid = true;
  for (std::size_t k = past_.size() - 1; k > 0; --k) past_[k] = past_[k - 1];
  past_[0] = Past{x_.v_world_m_s, x_.R_world_body, R_gyro_};
  past_n_ = std::min(past_n_ + 1, static_cast<int>(past_.size()));
  restart_imu_odometry();
  return status_.last = st;
}

}  // namespace aware::tasks

#include "tasks/lio/lio_correspondences_impl.hpp"
#include "tasks/lio/lio_divergence_impl.hpp"
#include "tasks/lio/lio_propagation_impl.hpp"
