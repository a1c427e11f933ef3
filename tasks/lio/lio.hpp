// LiDAR-inertial odometry as an onboard task: an iterated error-state Kalman filter in the style
// of FAST-LIO2. IMU propagation; deskew of each scan by the propagated poses to the scan end; a
// voxel-filtered scan registered point-to-plane against a fixed-capacity hashed voxel map (LRU
// eviction, Faster-LIO's iVox) in up to four iterations; static initialisation. All memory is
// sized by the template parameters; nothing allocates.
//
// Error state (18): rotation (right perturbation), position, velocity, gyro bias, accel bias,
// gravity. The pose and velocity come out with their covariance, and the eigenvalues of the
// point-to-plane information matrix go to the status, so degeneracy is visible.
#pragma once

#include <array>
#include <cstdint>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "core/status.hpp"
#include "core/time.hpp"
#include "models/messages.hpp"
#include "tasks/ingest/ingest.hpp"
#include "tasks/lio/imu_odometry.hpp"
#include "tasks/lio/voxel_map.hpp"

namespace aware::tasks {

using msg::PointXYZ;

struct LioConfig {
  // Registration points: one centroid per voxel of the scan. 0.4 m by measurement (`aware bench lio
  // --scan-voxel`, 30 s in building / forest): 0.25 m gave 0.022 / 0.021 m APE at 1.3x / 1.5x the time,
  // 0.4 m 0.015 / 0.021 m, 0.6 m 0.016 / 0.025 m at 0.7x / 0.9x.
  float scan_voxel_m = 0.4f;
  float map_voxel_m = 0.5f;        // map hash voxel
  float map_min_distance_m = 0.15f;  // map points closer than this to a stored one are not added
  int max_iterations = 4;
  int plane_points = 5;
  float plane_max_distance_m = 1.5f;  // farthest neighbour allowed in a plane fit
  float plane_thickness_m = 0.1f;     // every neighbour within this of the fitted plane
  double point_sigma_m = 0.03;        // point-to-plane measurement noise (FAST-LIO: 0.001 m^2)
  double gyro_noise_rad_s = 0.01;     // per IMU sample, inflated over the datasheet for robustness
  double accel_noise_m_s2 = 0.1;
  double gyro_bias_walk = 1e-4;       // per sqrt(s)
  double accel_bias_walk = 1e-3;
  double init_duration_s = 1.0;       // static initialisation: this much still IMU first
  double init_max_accel_std_m_s2 = 0.3;
  int min_correspondences = 30;       // fewer: the update is skipped, the status says degraded
  // Degeneracy (Zhang, Kaess and Singh 2016): a position direction whose point-to-plane information
  // sum(n n^T) has an eigenvalue below this (about "this many planes facing it") takes no update
  // from the scan; the state follows the IMU there. Weak constraints in a featureless tunnel are
  // mostly bias (plane fits on a curved wall, the map built from the drifting pose itself) and they
  // dragged the estimate along the axis faster than the IMU alone drifts. Measured: along the
  // featureless tunnel 10 to 36 with 2,000 to 4,600 planes; the tunnel with lights every 10 m has
  // 92 (10th percentile), subway 245. 0 disables.
  double degenerate_info_min = 40.0;
  // Divergence, from what the filter sees, and the in-flight re-initialisation that follows it.
  // Registration is lost when fewer than lost_match_frac of a scan's registration points find a
  // plane in a non-empty map (or too few for an update) for lost_scans scans in a row: the state
  // and the map disagree (after 3 such scans the iterations can lock onto a wrong alignment). They
  // also happen without a divergence, in a fast spin into space a young map has not covered yet,
  // so a map counts only after lost_min_map_scans scans went into it. A non-finite state, a speed,
  // bias or gravity no airframe or IMU has, or a position covariance that blew up, diverged at once.
  double lost_match_frac = 0.2;
  int lost_scans = 3;
  int lost_min_map_scans = 30;
  // A jump onto a wrong alignment: after 10 scans matching at least jump_steady_frac on average,
  // one scan matches fewer than lost_match_frac and the 3 after it all stay below jump_regain of
  // that average (the iterations re-converged onto a worse fit; a fast turn into unmapped
  // space regains it at once).
  double jump_steady_frac = 0.6;
  double jump_regain = 0.85;
  double max_speed_m_s = 30.0;
  double max_position_sigma_m = 10.0;
  // Bias bounds far beyond an IMU's offsets: at 8 rad/s of yaw the filter's biases also carry
  // scale-factor and misalignment errors (0.2 rad/s and 2.4 m/s^2 seen under nominal realism).
  double max_gyro_bias_rad_s = 0.5;
  double max_accel_bias_m_s2 = 5.0;
  double max_gravity_error_m_s2 = 1.0;  // |g| against the static initialisation's
  // After a divergence the filter re-initialises and flies on (off: it stops, as before, and the
  // health task lands after HealthConfig::scan_land_after): the pose is kept (re-anchored, so the
  // output does not jump), velocity, attitude and biases get the sigmas below (an implausible
  // value is zeroed first), the map is cleared and restarted from this scan. The phase is
  // kRecovering, and the stack holds position, until recovery_scans updates in a row matched; if
  // that takes more than recovery_timeout_scans, or the position sigma blew up (the scans have not
  // constrained the position for long: another anchor would not either), the filter stops.
  bool reset_on_divergence = true;
  int recovery_scans = 10;
  int recovery_timeout_scans = 50;
  double reset_velocity_sigma_m_s = 0.5;
  double reset_attitude_sigma_rad = 0.035;  // 2 deg, roll and pitch
  bool deskew = true;
  // The sensors' mount (models/mount.hpp, set by the board): scan points move into the body frame
  // with the LiDAR's extrinsic, IMU samples are rotated into it, scan stamps are shifted by the
  // time offset. The identity (the default) skips all three.
  Mat3 R_body_lidar = Mat3::Identity();
  Vec3 t_body_lidar_m = Vec3::Zero();
  double lidar_time_offset_s = 0.0;
  Mat3 R_body_imu = Mat3::Identity();
  // Online refinement of the LiDAR calibration (FAST-LIO's extrinsic_est_en, with the time offset
  // as LI-Init estimates it): seven more error states, corrections to the mount above (extrinsic
  // rotation, translation, time offset), each on by its flag, with these prior sigmas and random
  // walks. All off (the default): the 18-state filter.
  bool estimate_extrinsic_rotation = false;
  bool estimate_extrinsic_translation = false;
  bool estimate_time_offset = false;
  double extrinsic_rotation_sigma_rad = 0.035;  // 2 deg
  double extrinsic_translation_sigma_m = 0.02;
  double time_offset_sigma_s = 0.01;
  double extrinsic_rotation_walk = 1e-5;  // per sqrt(s)
  double extrinsic_translation_walk = 1e-5;
  double time_offset_walk = 1e-5;
  bool estimates_calibration() const {
    return estimate_extrinsic_rotation || estimate_extrinsic_translation || estimate_time_offset;
  }
};

// kDiverged: stopped for good (LioConfig::reset_on_divergence off); kRecovering: re-initialised
// in flight after a divergence, rebuilding its map (STATUS lio_phase 3).
enum class LioPhase : std::uint8_t { kInitialising, kRunning, kDiverged, kRecovering };

// What the last divergence was (LioStatus::last_divergence).
enum class LioDivergence : std::uint8_t {
  kNone,
  kLostRegistration,  // lost_scans scans in a row matched too few of their points
  kRegistrationJump,  // a collapse, then a persistently worse fit (a jump onto a wrong alignment)
  kNotFinite,         // a non-finite state or covariance (the last good state is kept)
  kSpeed,             // faster than max_speed_m_s
  kBias,              // a gyro or accelerometer bias beyond its bound
  kGravity,           // |g| moved from the initialisation's
  kCovariance,        // position sigma beyond max_position_sigma_m (the filter stops)
  kRecoveryTimeout,   // re-initialised, but no map within recovery_timeout_scans (the filter stops)
};
constexpr const char* to_string(LioDivergence d) {
  switch (d) {
    case LioDivergence::kNone: return "none";
    case LioDivergence::kLostRegistration: return "lost_registration";
    case LioDivergence::kRegistrationJump: return "registration_jump";
    case LioDivergence::kNotFinite: return "not_finite";
    case LioDivergence::kSpeed: return "speed";
    case LioDivergence::kBias: return "bias";
    case LioDivergence::kGravity: return "gravity";
    case LioDivergence::kCovariance: return "covariance";
    case LioDivergence::kRecoveryTimeout: return "recovery_timeout";
  }
  return "unknown";
}

struct LioStatus {
  LioPhase phase = LioPhase::kInitialising;
  Status last = Status::kOk;
  int correspondences = 0, iterations = 0, scan_points = 0, registration_points = 0;
  double mean_residual_m = 0.0;
  Vec6 info_eigenvalues = Vec6::Zero();   // of the point-to-plane information [rotation, position]
  Vec3 position_info_eigenvalues = Vec3::Zero();  // of its position block (axial degeneracy)
  int degenerate_directions = 0;                   // position directions the last update left to the IMU
  std::uint64_t degenerate_scans = 0;              // scans with at least one
  std::uint64_t scans = 0, degraded_scans = 0, divergences = 0, empty_scans = 0, imu_gaps = 0;
  std::uint64_t resets = 0;                          // in-flight re-initialisations (ODOMETRY/STATUS reset counter)
  LioDivergence first_divergence = LioDivergence::kNone, last_divergence = LioDivergence::kNone;
  double matched_frac = 0.0;                         // this scan's registration points with a plane
  int lost_streak = 0;                               // scans in a row with registration lost
  std::uint64_t imu_rejected = 0, points_rejected = 0, stale_imu = 0;
  std::size_t map_voxels = 0, map_points = 0;
  std::uint64_t map_evictions = 0;
  // The mount the filter flies with: the configured one, refined online when LioConfig::estimates_calibration().
  Mat3 R_body_lidar = Mat3::Identity();
  Vec3 t_body_lidar_m = Vec3::Zero();
  double lidar_time_offset_s = 0.0;
  // The filter's sigma of each refined quantity (rotation rad, translation m, time s); 0 if not refined.
  Vec<7> calibration_sigma = Vec<7>::Zero();
};

struct LioState {
  Mat3 R_world_body = Mat3::Identity();
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Vec3 gyro_bias = Vec3::Zero();
  Vec3 accel_bias = Vec3::Zero();
  Vec3 gravity_m_s2 = Vec3(0.0, 0.0, -9.81);
};

template <std::size_t MaxScan>
struct LioOutput {
  TimeNs stamp;                          // scan end
  LioState state{};
  Mat6 pose_covariance = Mat6::Identity();  // [rotation, position]
  FixedVector<PointXYZ, MaxScan> deskewed;  // body frame at the scan end
  Mat3 R_curr_prev = Mat3::Identity();      // previous body frame in the current one
  Vec3 t_curr_prev = Vec3::Zero();
  bool valid = false;
  bool recovering = false;         // LioPhase::kRecovering
  std::uint32_t reset_counter = 0;  // LioStatus::resets
};

// The messages of one output: the estimate, and the deskewed scan with its pose increment.
template <std::size_t MaxScan>
msg::Odometry odometry_of(const LioOutput<MaxScan>& o) {
  return msg::Odometry{o.stamp,   o.state.R_world_body, o.state.p_world_m, o.state.v_world_m_s, o.pose_covariance,
                       o.valid,   o.recovering,         o.reset_counter};
}
template <std::size_t MaxScan, std::size_t MaxOut>
void deskewed_scan_of(const LioOutput<MaxScan>& o, msg::DeskewedScan<MaxOut>* out) {
  out->points.clear();
  for (const auto& q : o.deskewed) (void)out->points.push_back(q);
  out->R_curr_prev = o.R_curr_prev;
  out->t_curr_prev = o.t_curr_prev;
  out->stamp = o.stamp;
}

template <std::size_t MaxScan, std::size_t MapVoxels, int PerVoxel, std::size_t MaxImu>
class LioTask {
 public:
  using Output = LioOutput<MaxScan>;
  static constexpr std::size_t kMapVoxels = MapVoxels;

  explicit LioTask(const LioConfig& cfg = {}) { configure(cfg); }
  void configure(const LioConfig& cfg);
  void reset();
  // Fault injection (`aware sim --fault lio-kick`): moves the state by dp / dv and turns it by dyaw
  // about the world z axis, as a divergence would, without telling the filter; what follows is up
  // to its divergence detection.
  void kick(const Vec3& dp_world_m, const Vec3& dv_world_m_s, double dyaw_rad = 0.0) {
    x_.p_world_m += dp_world_m;
    x_.v_world_m_s += dv_world_m_s;
    x_.R_world_body = Eigen::AngleAxisd(dyaw_rad, Vec3::UnitZ()).toRotationMatrix() * x_.R_world_body;
  }

  // IMU samples in time order (checked by ingest; rejected ones are counted and dropped).
  Status add_imu(const ImuSample& s);
  // A sample the ingest task has checked already (tasks/ingest); `gap`: it follows a gap.
  Status add_checked_imu(const ImuSample& s, bool gap);
  // One scan [scan_start, scan_start + duration] with per-point times; propagates with the IMU up to
  // the scan end, deskews, registers and updates the map. kEmpty / kDegraded / kNotFinite etc.
  // describe what happened; the output always holds the best state (never NaN).
  Status process_scan(TimeNs scan_start, DurationNs duration, const TimedPoint* points, std::size_t n, Output* out);

  const LioStatus& status() const { return status_; }
  // The odometry at IMU rate: the state of the last scan carried through every sample buffered
  // since (the same midpoint rule, without the filter's covariance products; that covariance grows
  // by the velocity's and the accelerometer noise's share over the time since).
  const msg::ImuOdometry& imu_odometry() const { return odo_.odometry(); }
  // Where imu_odometry() restarted at the last scan (a board may carry it on its own thread).
  const ImuOdometrySeed& imu_odometry_seed() const { return odo_.seed(); }
  std::uint64_t imu_odometry_restarts() const { return odo_restarts_; }
  const LioState& state() const { return x_; }
  const Mat<18, 18>& covariance() const { return P_; }
  const VoxelMap<MapVoxels, PerVoxel>& map() const { return map_; }
  // The last scan's registration points (body frame at its end) and their map planes, for the
  // observability task's view memory; valid until the next scan.
  msg::RegistrationPlanes registration_planes() const {
    msg::RegistrationPlanes r;
    r.p_body = reg_.data();
    r.n_world = plane_n_.data();
    r.ok = plane_ok_.data();
    r.n = planes_fresh_ ? reg_n_ : 0;  // no search this scan: the flags are an older scan's
    r.R_world_body = x_.R_world_body;
    return r;
  }

 private:
  struct Node {  // the propagated state at one IMU time (for deskew)
    double t_s;
    Mat3 R;
    Vec3 p, v, a_world, w_body;
  };
  void initialise_from_imu();
  void restart_imu_odometry();  // from x_ at t_state_s_, through the buffered samples
  void advance_imu_odometry();  // the samples buffered since the last call
  // The divergence this scan shows, if any (state, biases, covariance, registration streak).
  LioDivergence check_divergence() const;
  // Re-initialisation in flight: keeps the pose, resets velocity / attitude / bias confidence,
  // clears the map (this scan restarts it), phase kRecovering.
  void reinitialise_in_flight(LioDivergence why);
  bool note_registration_jump(double matched_frac);  // true: a jump onto a wrong alignment
  // P's [rotation, position] block, as the outputs carry it.
  Mat6 pose_covariance() const {
    Mat6 C;
    C << P_.template block<3, 3>(0, 0), P_.template block<3, 3>(0, 3), P_.template block<3, 3>(3, 0),
        P_.template block<3, 3>(3, 3);
    return C;
  }
  void propagate_to(double t_s);
  void predict(const Vec3& gyro, const Vec3& accel, double dt);
  // The iterated update; NC = 7 carries the extrinsic and time-offset states, NC = 0 does not.
  template <int NC>
  Status update();
  void apply_calibration(const Vec<7>& c);
  void search_correspondences(const Mat3f& Rf, const Vec3f& pf, int kp, float max_d2);
  std::size_t voxel_filter(const PointXYZ* deskewed, std::size_t n, float inv_voxel_m);  // -> reg_, its size
  void insert_into_map();
  void fit_plane(const Vec3f& pw, const typename VoxelMap<MapVoxels, PerVoxel>::Probe& probe, int kp, float max_d2,
                 std::size_t i);
  // Deskew (FAST-LIO2's motion compensation): a point taken at t in node k's interval lands in the
  // scan-end body frame at R1^T (R_k Exp(w_k dt) p + p_k + v_k dt + a_k dt^2 / 2 - p1). The node
  // terms are composed with (R1, p1) once per scan, so a point costs one small rotation.
  struct DeskewNode {
    double t_s;
    Mat3 R_end_node;  // R1^T R_k
    Vec3 p_end_m, v_end_m_s, half_a_end_m_s2, w_body_rad_s;  // in the scan-end frame (w: node body frame)
  };
  void prepare_deskew(const Mat3& R1, const Vec3& p1);
  Vec3 deskew(double t_s, const Vec3& p_body, std::size_t* cursor) const;

  LioConfig cfg_{};
  bool mounted_ = false;  // a LiDAR extrinsic other than the identity
  Ingest ingest_{};
  LioStatus status_{};
  LioState x_{};
  Mat<18, 18> P_ = Mat<18, 18>::Identity();
  // Online calibration: its covariance and the cross-covariance with the 18 states; the scan's
  // angular rate and body velocity at its end (the time offset's Jacobian).
  Mat<18, 7> Pac_ = Mat<18, 7>::Zero();
  Mat<7, 7> Pcc_ = Mat<7, 7>::Zero();
  Vec3 w_end_body_ = Vec3::Zero(), v_end_body_ = Vec3::Zero();
  VoxelMap<MapVoxels, PerVoxel> map_{};
  // IMU samples waiting to be integrated, and the last one integrated (held between samples).
  std::array<ImuSample, MaxImu> imu_{};
  std::size_t imu_n_ = 0;
  ImuSample last_imu_{};
  bool have_imu_ = false;
  double t_state_s_ = 0.0;  // time of x_
  // Initialisation accumulators.
  Vec3 acc_sum_ = Vec3::Zero(), acc_sq_ = Vec3::Zero(), gyro_sum_ = Vec3::Zero();
  int init_n_ = 0;
  double init_start_s_ = -1.0;
  double gravity0_m_s2_ = 9.81;  // |g| at the static initialisation
  int recovery_left_ = 0;        // matched updates still needed before kRecovering ends
  int recovery_scans_ = 0;       // scans since the re-initialisation
  int map_scans_ = 0;            // scans inserted since the map was (re)started
  // The matched fractions of the last 10 scans registered (a ring), and after a collapse its
  // steady level and how many scans since have stayed below regaining it (-1: no collapse).
  std::array<double, 10> matched_ring_{};
  // The velocity after each of the last scans (newest first) with the attitude then and the gyro's
  // own integral of it (never corrected by a scan): a reset starts from the velocity before the
  // divergence began, turned by whatever turned the state's frame since beyond what the gyro saw.
  struct Past {
    Vec3 v_world_m_s;
    Mat3 R_world_body, R_gyro;
  };
  std::array<Past, 8> past_{};
  int past_n_ = 0;
  Mat3 R_gyro_ = Mat3::Identity();
  int matched_n_ = 0;
  double jump_steady_ = 0.0;
  int jump_after_ = -1;
  bool map_empty_ = true;
  // Deskew nodes for the current scan.
  std::array<Node, MaxImu + 2> nodes_{};
  std::size_t nodes_n_ = 0;
  std::array<DeskewNode, MaxImu + 2> deskew_{};
  // Registration points (body frame at the scan end), after the voxel filter.
  std::array<Vec3f, MaxScan> reg_{};
  std::size_t reg_n_ = 0;
  // Voxel filter scratch: open-addressed keys and sums.
  static constexpr std::size_t filter_size() {
    std::size_t n = 1;
    while (n < 2 * MaxScan) n <<= 1;
    return n;
  }
  static constexpr std::size_t kFilter = filter_size();
  // A slot is in use when its generation is this scan's: nothing is cleared between scans, and a
  // probe reads one cache line.
  struct FilterSlot {
    std::int64_t key = 0;
    std::uint32_t gen = 0;
    std::uint32_t cell = 0;
  };
  std::array<FilterSlot, kFilter> ftab_{};
  std::uint32_t fgen_ = 0;
  std::array<Vec3f, MaxScan> fsum_{};
  std::array<int, MaxScan> fcount_{};
  // Per-point plane data of the last iteration.
  std::array<Vec3f, MaxScan> plane_n_{};
  std::array<float, MaxScan> plane_d_{};
  std::array<std::uint8_t, MaxScan> plane_ok_{};
  bool planes_fresh_ = false;  // plane_ok_ is this scan's (a correspondence search ran)
  Mat3 R_prev_ = Mat3::Identity();
  Vec3 p_prev_ = Vec3::Zero();
  // The IMU-rate odometry: its state, the last sample it used, and how many buffered samples it
  // has integrated.
  ImuOdometryPropagator odo_{};
  std::size_t odo_applied_ = 0;  // imu_ samples it has taken
  std::uint64_t odo_restarts_ = 0;
};

}  // namespace aware::tasks

#include "tasks/lio/lio_impl.hpp"
