// Observability task: scores every candidate yaw by the Fisher information of the points the
// sensor would see from it (paper, "Observability Analysis"), fits the convex quadratic the MPC
// uses, and reports the best heading and the c_obs samples for the policy.
//
// Per pixel with a normal n at point p (body frame) the point-to-plane residual has the Jacobian
// row J = [(p x n)' / L, n'] (paper's FIM Phi = sum J'J). A candidate yaw psi selects the pixels
// inside the sensor's field of view turned by psi; since yaw does not change a pixel's elevation,
// a rectangular field of view is a column window over the same rows, so the FIM of every candidate
// is a difference of column prefix sums (circular fields of view: one window per row). The trace
// of the inverse is unchanged by rotating the frame, so everything stays in the current body frame.
#pragma once

#include <array>
#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "models/messages.hpp"
#include "models/sensor.hpp"

namespace aware::tasks {

struct ObservabilityConfig {
  // L: the rotation rows (p x n) are in metres, the translation rows unitless. Dividing by L
  // measures rotation as arc length at distance L, so Tr(FIM^-1) adds m^2 to m^2.
  double rotation_scale_m = 10.0;
  // eps in Tr((FIM + eps I)^-1): a view that constrains nothing scores 6 / eps, large but finite,
  // instead of an infinite or NaN trace that would break the fit and the MPC.
  double regularisation = 1.0;
  // The LIO integrates the gyro between scans, so a scan's rotation is known far better than a
  // view alone fixes it: its rotation sigma (rad) adds 1 / (rotation_scale_m * sigma)^2 to the
  // rotation diagonal. The score then ranks views by the translation they fix, which is what
  // drifts. 0: the LiDAR's information alone (the paper's Phi).
  double rotation_prior_rad = 0.0;
  double fit_half_window_rad = 30.0 * kPi / 180.0;  // paper: samples around the current yaw
  double h_min = 1e-6;                              // the fitted curvature is clamped to this (convex)
  // An unknown pixel (the panorama's memory never covered it) is credited with this multiple of
  // the mean information per observed pixel of the field-of-view band this frame (surfaces and
  // open space alike): a heading the vehicle has not looked at scores like an average one of the
  // scene, neither forbidden (no information) nor preferred blindly. 0: unknown constrains nothing.
  double unknown_prior_scale = 1.0;
  double unknown_prior_isotropic = 0.0;
  // The fit sees +-fit_half_window only, and where the sensor sees one kind of surface the landscape
  // is flat there. When some heading beyond the window scores at most guide_ratio x J(current),
  // the MPC gets instead the quadratic through J(current) whose minimum is the nearest such basin
  // (paper: "guiding the UAV towards the global minimum of uncertainty"). 0 (default): the local
  // fit only; 0.5 flown in eight scenes did not lower APE (README, "How the predictor sees").
  double guide_ratio = 0.0;
  // Hold the heading (h = h_min, g = 0) unless some heading within the fit window lowers J by
  // at least this share of J(current): a nearly flat landscape's slope is noise, and under a
  // real sensor's errors every turn costs accuracy. 0 (default): the paper's fit as it comes.
  double flat_gain = 0.0;
  // Where the corridor holds a level push because no scan has shown that space, yaw turns toward
  // the push (MpcInput::look, at MpcConfig::look_yaw_rate_max_rad_s at most) instead of following
  // this score, so that a vehicle that looks back at what constrains it is not left held in front
  // of space it has not seen. Off by default: with the wall-push pilot it made the vehicle turn
  // toward the walls it was pushed at, and the turns cost the odometry and then contacts (README).
  bool look_at_unseen_push = false;
  // Score each heading by what the LIO's registration got when the sensor last looked that way
  // (ViewInformation: matched points and their map planes per world azimuth) instead of the
  // panorama's normals, which a 1-degree pixel grid cannot give to small surfaces (a tunnel's
  // lights); a direction not looked at within lio_view_memory_s is unknown (the prior above).
  // On by default (README, "How the predictor sees": the road tunnel's static flights went from
  // tens of metres to centimetres); false: the paper's panorama score.
  bool lio_view_information = true;
  double lio_view_memory_s = 10.0;
  // The MPC turns for this score at most this fast (rad/s; 0: the vehicle's limit, 8 rad/s).
  double yaw_rate_max_rad_s = 0.0;
};

using msg::kCobsSamples;
using msg::ObservabilityResult;
// Offsets of the c_obs samples from the current yaw (policy state).
inline constexpr std::array<double, kCobsSamples> kCobsOffsetsDeg{0, 30, 60, 90, 180, -90, -60, -30};

// Upper triangle of J J' (21 numbers), padded to 24 for vector width.
using InfoVec = Eigen::Matrix<double, 24, 1>;

inline InfoVec info_of(const Vec3& p, const Vec3& n, double inv_l, double weight) {
  Vec6 j;
  j.head<3>() = p.cross(n) * inv_l;
  j.tail<3>() = n;
  InfoVec v = InfoVec::Zero();
  int m = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = a; b < 6; ++b) v(m++) = weight * j(a) * j(b);
  return v;
}

inline Mat6 fim_of(const InfoVec& v) {
  Mat6 f;
  int m = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = a; b < 6; ++b) f(a, b) = f(b, a) = v(m++);
  return f;
}

// The upper triangle of a symmetric f (fim_of's inverse).
inline InfoVec info_vec_of(const Mat6& f) {
  InfoVec v = InfoVec::Zero();
  int m = 0;
  for (int a = 0; a < 6; ++a)
    for (int b = a; b < 6; ++b) v(m++) = f(a, b);
  return v;
}

// A-optimality (paper: J_obs = Tr(Phi^-1)), regularised: Tr((Phi + eps I + P)^-1) = |L^-1|_F^2,
// P = rotation_prior on the rotation diagonal (what the IMU already knows, ObservabilityConfig).
double a_optimality(const InfoVec& fim, double eps, double rotation_prior = 0.0);

// Per panorama column (body azimuth) what the LIO registered from that direction, and whether it
// was looked at within the memory (view_information.hpp).
template <int W>
struct ViewColumns {
  std::array<InfoVec, W> info{};
  std::array<std::uint8_t, W> known{};
  bool valid = false;  // at least one scan was added
};

template <int H, int W, int K>
class ObservabilitySweep {
 public:
  static constexpr int kCandidates = K;

  ObservabilitySweep() { configure(models::kAvia, ObservabilityConfig{}); }
  // R_body_lidar: the LiDAR's mount (models/mount.hpp). Each panorama row's window (azimuths, from
  // the heading, that the field of view covers at that elevation) follows from it; a level mount
  // gives the datasheet's band and symmetric windows.
  void configure(const models::LidarModel& sensor, const ObservabilityConfig& cfg,
                 const Mat3& R_body_lidar = Mat3::Identity());

  // Candidate k looks at body-frame yaw k * 2 pi / K (wrapped): candidate 0 is the current heading.
  static double candidate_yaw(int k) { return wrap_angle_rad(2.0 * kPi * k / K); }

  // view: the LIO's registered information per column, used instead of the panorama's normals
  // when ObservabilityConfig::lio_view_information is set (a rectangular field of view).
  template <class Pano>
  Status sweep(const Pano& pano, const ViewColumns<W>* view = nullptr);
  // Fits the quadratic (and best heading, c_obs) to a given landscape, e.g. a recorded one.
  Status fit_landscape(const std::array<double, K>& j) {
    j_ = j;
    res_ = ObservabilityResult{};
    fit();
    return res_.status;
  }

  double j(int k) const { return j_[static_cast<std::size_t>(k)]; }
  const std::array<double, K>& landscape() const { return j_; }
  Mat6 fim(int k) const { return fim_of(fim_[static_cast<std::size_t>(k)]); }
  const ObservabilityResult& result() const { return res_; }
  // Azimuth half-width of the field of view in row r (negative: the row is outside it).
  double half_width(int r) const { return half_width_[static_cast<std::size_t>(r)]; }
  // Azimuth of the window's centre in row r, from the heading (0 for a level mount).
  double window_centre(int r) const { return centre_[static_cast<std::size_t>(r)]; }
  // The widest row's half-width, and the solid-angle weight of one field of view (sum of
  // cos(elevation) over its pixels): what the view memory is sized and scaled by.
  double widest_half_width() const;
  double field_of_view_weight() const;
  // The elevation band the field of view covers in the body frame.
  double elevation_min_rad() const { return el_min_rad_; }
  double elevation_max_rad() const { return el_max_rad_; }
  const ObservabilityConfig& config() const { return cfg_; }

 private:
  template <class T, class Acc>
  static void window_sum(const std::array<T, W + 1>& prefix, double psi, double w, Acc* out);
  void fit();
  void guide();
  void flatten();
  InfoVec unknown_prior(const InfoVec& mean) const;
  void mounted_windows(const models::LidarModel& sensor, const Mat3& R_body_lidar);

  ObservabilityConfig cfg_{};
  std::array<double, H> half_width_{};
  std::array<double, H> centre_{};
  double el_min_rad_ = 0.0, el_max_rad_ = 0.0;
  bool uniform_ = true;  // every row in the band has the same window (rectangular FoV)
  std::array<InfoVec, W> colsum_{};
  std::array<double, W> unknown_w_{}, band_w_{};  // per column: solid-angle weight unknown, in the band
  std::array<double, W + 1> unknown_prefix_{}, band_prefix_{};
  std::array<InfoVec, W + 1> prefix_{};
  std::array<InfoVec, K> fim_{};
  std::array<double, K> j_{};
  ObservabilityResult res_{};
};

}  // namespace aware::tasks

#include "tasks/observability/observability_impl.hpp"
#include "tasks/observability/view_information.hpp"
