// LioTask's IMU propagation (the error-state prediction, integrating the buffered samples up to a
// time) and the deskew it records nodes for. Included by lio_impl.hpp.
#pragma once

namespace aware::tasks {

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::predict(const Vec3& gyro, const Vec3& accel, double dt) {
  if (!(dt > 0.0)) return;
  const Vec3 w = gyro - x_.gyro_bias;
  const Vec3 a_body = accel - x_.accel_bias;
  const Mat3 R = x_.R_world_body;
  const Vec3 a_world = R * a_body + x_.gravity_m_s2;
  Mat<18, 18> F = Mat<18, 18>::Identity();
  F.template block<3, 3>(0, 0) = lio_detail::so3_exp(-w * dt);
  F.template block<3, 3>(0, 9) = -Mat3::Identity() * dt;
  F.template block<3, 3>(3, 6) = Mat3::Identity() * dt;
  F.template block<3, 3>(6, 0) = -R * lio_detail::skew(a_body) * dt;
  F.template block<3, 3>(6, 12) = -R * dt;
  F.template block<3, 3>(6, 15) = Mat3::Identity() * dt;
  x_.p_world_m += x_.v_world_m_s * dt + 0.5 * a_world * dt * dt;
  x_.v_world_m_s += a_world * dt;
  x_.R_world_body = R * lio_detail::so3_exp(w * dt);
  R_gyro_ = R_gyro_ * lio_detail::so3_exp(w * dt);
  // Coefficient-based products: Eigen's blocked GEMM for 18 x 18 would take its blocks with
  // alloca, a dynamically sized frame in the cycle path (tools/stack-usage).
  const Mat<18, 18> FP = F.lazyProduct(P_);
  P_ = FP.lazyProduct(F.transpose());
  const double qg = cfg_.gyro_noise_rad_s * dt, qa = cfg_.accel_noise_m_s2 * dt;
  P_.diagonal().template segment<3>(0).array() += qg * qg;
  P_.diagonal().template segment<3>(6).array() += qa * qa;
  P_.diagonal().template segment<3>(9).array() += cfg_.gyro_bias_walk * cfg_.gyro_bias_walk * dt;
  P_.diagonal().template segment<3>(12).array() += cfg_.accel_bias_walk * cfg_.accel_bias_walk * dt;
  if (cfg_.estimates_calibration()) {  // the calibration states are constant but for a slow walk
    Pac_ = F.lazyProduct(Pac_);
    Pcc_.diagonal().template head<3>().array() += cfg_.extrinsic_rotation_walk * cfg_.extrinsic_rotation_walk * dt;
    Pcc_.diagonal().template segment<3>(3).array() +=
        cfg_.extrinsic_translation_walk * cfg_.extrinsic_translation_walk * dt;
    Pcc_(6, 6) += cfg_.time_offset_walk * cfg_.time_offset_walk * dt;
  }
}

// Integrates the buffered IMU up to t_s, recording deskew nodes along the way. A sample is the
// rate at its stamp, so between two samples the mean of the line through them is used (the
// midpoint rule, as FAST-LIO averages consecutive samples); holding each sample until the next
// would lag the state by half an IMU period. Past the last sample, it is held.
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::propagate_to(double t_s) {
  auto step = [&](const Vec3& gyro, const Vec3& accel, double t_next_s) {
    if (nodes_n_ == nodes_.size()) {  // keep the latest ones
      for (std::size_t k = 1; k < nodes_.size(); ++k) nodes_[k - 1] = nodes_[k];
      --nodes_n_;
    }
    const Vec3 w = gyro - x_.gyro_bias;
    const Vec3 a = x_.R_world_body * (accel - x_.accel_bias) + x_.gravity_m_s2;
    nodes_[nodes_n_++] = Node{t_state_s_, x_.R_world_body, x_.p_world_m, x_.v_world_m_s, a, w};
    predict(gyro, accel, t_next_s - t_state_s_);
  };
  std::size_t used = 0;
  while (used < imu_n_ && imu_[used].stamp.to_s() <= t_s) {
    const ImuSample& next = imu_[used];
    const double t0 = last_imu_.stamp.to_s(), t1 = next.stamp.to_s();
    // The line through the two samples, at the middle of [t_state, t1].
    const double u = t1 > t0 ? std::clamp((0.5 * (t_state_s_ + t1) - t0) / (t1 - t0), 0.0, 1.0) : 1.0;
    step(last_imu_.gyro_rad_s + u * (next.gyro_rad_s - last_imu_.gyro_rad_s),
         last_imu_.accel_m_s2 + u * (next.accel_m_s2 - last_imu_.accel_m_s2), t1);
    t_state_s_ = std::max(t_state_s_, t1);
    last_imu_ = next;
    ++used;
  }
  for (std::size_t k = used; k < imu_n_; ++k) imu_[k - used] = imu_[k];
  imu_n_ -= used;
  if (t_s > t_state_s_) {
    step(last_imu_.gyro_rad_s, last_imu_.accel_m_s2, t_s);
    t_state_s_ = t_s;
  }
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::prepare_deskew(const Mat3& R1, const Vec3& p1) {
  const Mat3 R1t = R1.transpose();
  for (std::size_t k = 0; k < nodes_n_; ++k) {
    const Node& n = nodes_[k];
    deskew_[k] = DeskewNode{n.t_s, R1t * n.R, R1t * (n.p - p1), R1t * n.v, 0.5 * (R1t * n.a_world), n.w_body};
  }
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
Vec3 LioTask<S, V, K, I>::deskew(double t_s, const Vec3& p_body, std::size_t* cursor) const {
  std::size_t k = *cursor;
  if (k >= nodes_n_ || deskew_[k].t_s > t_s) k = 0;  // points out of time order: search again
  while (k + 1 < nodes_n_ && deskew_[k + 1].t_s <= t_s) ++k;
  *cursor = k;
  const DeskewNode& n = deskew_[k];
  const double dt = t_s - n.t_s;
  // Exp(phi) p by Rodrigues; within one IMU interval |phi| is small, where the series of
  // sin(th)/th and (1 - cos th)/th^2 to th^6 is exact to double precision (next term < 3e-14).
  const Vec3 phi = n.w_body_rad_s * dt;
  const double th2 = phi.squaredNorm();
  double s, c;
  if (th2 < 1e-2) {
    s = 1.0 - th2 / 6.0 * (1.0 - th2 / 20.0 * (1.0 - th2 / 42.0));
    c = 0.5 - th2 / 24.0 * (1.0 - th2 / 30.0 * (1.0 - th2 / 56.0));
  } else {
    const double th = std::sqrt(th2);
    s = std::sin(th) / th;
    c = (1.0 - std::cos(th)) / th2;
  }
  const Vec3 wxp = phi.cross(p_body);
  const Vec3 rotated = p_body + s * wxp + c * phi.cross(wxp);
  return n.R_end_node * rotated + n.p_end_m + n.v_end_m_s * dt + n.half_a_end_m_s2 * (dt * dt);
}

// The odometry at IMU rate (imu_odometry()).
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::restart_imu_odometry() {
  ImuOdometrySeed seed;
  seed.R_world_body = x_.R_world_body;
  seed.p_world_m = x_.p_world_m;
  seed.v_world_m_s = x_.v_world_m_s;
  seed.gyro_bias = x_.gyro_bias;
  seed.accel_bias = x_.accel_bias;
  seed.gravity_m_s2 = x_.gravity_m_s2;
  seed.pose_covariance = pose_covariance();
  seed.P_pv = P_.template block<6, 6>(3, 3);
  seed.t_s = t_state_s_;
  seed.last = last_imu_;
  seed.accel_noise_m_s2 = cfg_.accel_noise_m_s2;
  seed.gyro_noise_rad_s = cfg_.gyro_noise_rad_s;
  seed.reset_counter = static_cast<std::uint32_t>(status_.resets);
  seed.quality = status_.phase == LioPhase::kRecovering ? 25 : status_.degenerate_directions > 0 ? 50 : 100;
  seed.valid = status_.phase == LioPhase::kRunning || status_.phase == LioPhase::kRecovering;
  odo_.restart(seed);
  ++odo_restarts_;
  odo_applied_ = 0;
  advance_imu_odometry();
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::advance_imu_odometry() {
  for (; odo_applied_ < imu_n_; ++odo_applied_) (void)odo_.advance(imu_[odo_applied_]);
}

}  // namespace aware::tasks
