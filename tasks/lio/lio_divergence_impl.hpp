// LioTask's divergence detection and in-flight re-initialisation (LioConfig, README "Odometry
// resets"). Included by lio_impl.hpp.
#pragma once

#include <algorithm>
#include <cmath>

namespace aware::tasks {

template <std::size_t S, std::size_t V, int K, std::size_t I>
LioDivergence LioTask<S, V, K, I>::check_divergence() const {
  if (!x_.p_world_m.allFinite() || !x_.R_world_body.allFinite() || !x_.v_world_m_s.allFinite() ||
      !x_.gyro_bias.allFinite() || !x_.accel_bias.allFinite() || !x_.gravity_m_s2.allFinite() || !P_.allFinite()) {
    return LioDivergence::kNotFinite;
  }
  if (x_.v_world_m_s.norm() > cfg_.max_speed_m_s) return LioDivergence::kSpeed;
  if (x_.gyro_bias.norm() > cfg_.max_gyro_bias_rad_s || x_.accel_bias.norm() > cfg_.max_accel_bias_m_s2) {
    return LioDivergence::kBias;
  }
  if (std::fabs(x_.gravity_m_s2.norm() - gravity0_m_s2_) > cfg_.max_gravity_error_m_s2) return LioDivergence::kGravity;
  if (std::sqrt(std::max(0.0, P_.template block<3, 3>(3, 3).trace())) > cfg_.max_position_sigma_m) {
    return LioDivergence::kCovariance;
  }
  if (status_.phase == LioPhase::kRecovering && recovery_scans_ > cfg_.recovery_timeout_scans) {
    return LioDivergence::kRecoveryTimeout;
  }
  if (cfg_.lost_scans > 0 && status_.lost_streak >= cfg_.lost_scans) return LioDivergence::kLostRegistration;
  return LioDivergence::kNone;
}

template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::reinitialise_in_flight(LioDivergence why) {
  ++status_.resets;
  status_.phase = LioPhase::kRecovering;
  status_.lost_streak = 0;
  recovery_left_ = cfg_.recovery_scans;
  recovery_scans_ = 0;
  // The pose stays (the restarted map is anchored there); the velocity is the last one before
  // the divergence began; what cannot be right is made neutral.
  const int back = why == LioDivergence::kLostRegistration ? cfg_.lost_scans : why == LioDivergence::kRegistrationJump ? 4 : 0;
  if (back > 0 && back < past_n_) {
    const Past& then = past_[static_cast<std::size_t>(back)];
    const Mat3 dR_gyro = then.R_gyro.transpose() * R_gyro_;  // body then -> body now, by the gyro alone
    x_.v_world_m_s = x_.R_world_body * dR_gyro.transpose() * then.R_world_body.transpose() * then.v_world_m_s;
  }
  if (why == LioDivergence::kSpeed || x_.v_world_m_s.norm() > cfg_.max_speed_m_s) x_.v_world_m_s.setZero();
  if (x_.gyro_bias.norm() > cfg_.max_gyro_bias_rad_s) x_.gyro_bias.setZero();
  if (x_.accel_bias.norm() > cfg_.max_accel_bias_m_s2) x_.accel_bias.setZero();
  const double g = x_.gravity_m_s2.norm();
  x_.gravity_m_s2 = g > 1.0 && std::fabs(g - gravity0_m_s2_) <= cfg_.max_gravity_error_m_s2
                        ? x_.gravity_m_s2
                        : Vec3(0.0, 0.0, -gravity0_m_s2_);
  // Covariance as at the static initialisation but for velocity and tilt: the vehicle is moving
  // and its attitude has seen a bad update. Yaw and position define the restarted map's frame.
  const double va = cfg_.reset_velocity_sigma_m_s * cfg_.reset_velocity_sigma_m_s;
  const double ra = cfg_.reset_attitude_sigma_rad * cfg_.reset_attitude_sigma_rad;
  P_.setZero();
  P_.diagonal() << Vec3(ra, ra, 1e-6), Vec3::Constant(1e-6), Vec3::Constant(va), Vec3::Constant(1e-5),
      Vec3::Constant(1e-2), Vec3::Constant(1e-4);
  Pac_.setZero();
  map_.clear();
  map_empty_ = true;
  map_scans_ = 0;
  matched_n_ = 0;
  jump_after_ = -1;
}

// The registration-jump watch (LioConfig::jump_steady_frac): this scan's matched share f; true when a
// collapse after a steady stretch was followed by 3 scans that did not regain it.
template <std::size_t S, std::size_t V, int K, std::size_t I>
bool LioTask<S, V, K, I>::note_registration_jump(double f) {
  if (jump_after_ >= 0) {
    jump_after_ = f < cfg_.jump_regain * jump_steady_ ? jump_after_ + 1 : -1;
    if (jump_after_ >= 3) {
      jump_after_ = -1;
      return true;
    }
  } else if (matched_n_ == static_cast<int>(matched_ring_.size()) && f < cfg_.lost_match_frac) {
    double mean = 0.0;
    for (const double v : matched_ring_) mean += v;
    mean /= static_cast<double>(matched_ring_.size());
    if (mean >= cfg_.jump_steady_frac) {
      jump_steady_ = mean;
      jump_after_ = 0;
    }
  }
  if (jump_after_ < 0) {  // the steady stretch holds only scans outside a collapse
    for (std::size_t k = matched_ring_.size() - 1; k > 0; --k) matched_ring_[k] = matched_ring_[k - 1];
    matched_ring_[0] = f;
    matched_n_ = std::min(matched_n_ + 1, static_cast<int>(matched_ring_.size()));
  }
  return false;
}

}  // namespace aware::tasks
