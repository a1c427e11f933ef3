// The messages the onboard tasks exchange (the vocabulary of board/common/topics.hpp). They live
// below tasks/ so that a task includes what it reads and writes, never another task's folder:
// the data flow runs sensor -> lio -> panorama -> observability -> policy -> sfc -> mpc -> output,
// and so do the includes. Frames and units are in the names; the world frame is the odometry's
// (gravity aligned, z up), the body frame is the vehicle's (x forward, z up; the LiDAR at its origin).
#pragma once

#include <array>
#include <cstdint>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "core/overrun_ladder.hpp"
#include "core/status.hpp"
#include "core/time.hpp"

namespace aware::msg {

// --- Sensors -------------------------------------------------------------------------------

struct ImuSample {
  TimeNs stamp;
  Vec3 gyro_rad_s = Vec3::Zero();  // body angular rate
  Vec3 accel_m_s2 = Vec3::Zero();  // specific force, body frame (hover reads +g up)
};

// One LiDAR return in the body frame and its time after the scan start.
struct TimedPoint {
  float x_m = 0.0f, y_m = 0.0f, z_m = 0.0f;
  float dt_s = 0.0f;
};

// A point without a time (deskewed scans, the ScanBlock).
struct PointXYZ {
  float x = 0.0f, y = 0.0f, z = 0.0f;
};

// A raw scan as the LiDAR delivers it (board -> lio).
template <std::size_t MaxPoints>
struct RawScan {
  FixedVector<TimedPoint, MaxPoints> points;
  TimeNs start;
  DurationNs duration = DurationNs::from_ms(100);
};

// One deskewed scan in the body frame at its end time, and the pose increment since the previous
// one (lio -> panorama).
template <std::size_t MaxPoints>
struct DeskewedScan {
  FixedVector<PointXYZ, MaxPoints> points;
  Mat3 R_curr_prev = Mat3::Identity();
  Vec3 t_curr_prev = Vec3::Zero();
  TimeNs stamp;
};

// --- Observability --------------------------------------------------------------------------

// The sweep's result (observability -> policy, mpc via ObsQuadratic, board for the trace).
inline constexpr int kCobsSamples = 8;  // J_obs at 0, 30, 60, 90, 180, -90, -60, -30 deg from the heading
struct ObservabilityResult {
  double h = 0.0, g = 0.0, c = 0.0;  // J_obs(d) ~ 1/2 h d^2 + g d + c, d = yaw offset (rad)
  bool fit_valid = false;
  bool clamped = false;              // the landscape was concave here; h was clamped
  bool guided = false;               // h, g pull toward target_yaw_body_rad beyond the fit window
  bool flat = false;                 // no heading in the fit window gains enough: h, g hold the heading
  double target_yaw_body_rad = 0.0;  // the quadratic's minimum (guided) or the local fit's vertex
  double best_yaw_body_rad = 0.0;    // global minimum of the sweep, wrapped to [-pi, pi)
  double best_j = 0.0;
  double j_current = 0.0;            // at the current heading (offset 0)
  std::array<double, kCobsSamples> c_obs{};
  int informative_pixels = 0;        // pixels with a normal inside the sensor's elevation band
  // Fractions of unknown pixels (never covered within the panorama's memory) in the field of view
  // at the current heading, at the best one and at each c_obs offset.
  double unknown_current = 0.0, unknown_best = 0.0;
  std::array<double, kCobsSamples> unknown_cobs{};
  Status status = Status::kOk;
};

// --- Pilot and vehicle state ----------------------------------------------------------------

struct PilotCommand {
  Vec3 vel_world_m_s = Vec3::Zero();  // world frame
  double yaw_rate_rad_s = 0.0;        // used in manual yaw
};

// A registered scan's matched points and their map planes (lio -> observability): a view of the
// LIO's own arrays, valid until its next scan.
struct RegistrationPlanes {
  const Vec3f* p_body = nullptr;   // body frame at the scan end
  const Vec3f* n_world = nullptr;  // the plane's unit normal
  const std::uint8_t* ok = nullptr;  // point i found a plane
  std::size_t n = 0;
  Mat3 R_world_body = Mat3::Identity();
  double stamp_s = 0.0;
};

// The LIO's estimate at a scan's end (lio -> sfc, mpc, board). valid is false while the filter
// initialises or after it stopped on a divergence; the pose is then the last one it had.
// reset_counter counts in-flight re-initialisations (as MAVLink ODOMETRY's): what was kept in the
// odometry frame before one (maps, memories, a trail) no longer matches it.
struct Odometry {
  TimeNs stamp;
  Mat3 R_world_body = Mat3::Identity();
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Mat6 pose_covariance = Mat6::Identity();  // [rotation, position]
  bool valid = false;
  bool recovering = false;  // re-initialised, its map not rebuilt yet: hold
  std::uint32_t reset_counter = 0;
  // The smallest eigenvalue of the last update's position information (in planes; the LIO's
  // degeneracy measure), where the estimator reports one.
  bool information_known = false;
  double position_info_min = 0.0;
};

// The odometry at IMU rate (lio -> board, every minor frame): the filter's state carried through
// the IMU samples since the last scan, with its covariance grown over that time. quality (as
// MAVLink ODOMETRY's): 0 no estimate, 25 re-initialised and rebuilding its map, 50 some position
// direction left to the IMU (degenerate), 100 constrained in every direction.
struct ImuOdometry {
  TimeNs stamp;                    // the newest IMU sample it includes
  TimeNs scan_stamp;               // the scan end of the last update
  Mat3 R_world_body = Mat3::Identity();
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Vec3 w_body_rad_s = Vec3::Zero();  // bias-corrected angular rate
  Mat6 pose_covariance = Mat6::Identity();  // [rotation, position]
  Mat3 velocity_covariance = Mat3::Identity();
  std::uint8_t quality = 0;
  std::uint32_t reset_counter = 0;
  bool valid = false;
};

// The MPC's initial state: the odometry's pose and velocity, and what is being flown (the
// setpoint stream's acceleration and last inputs, for the increment cost).
struct VehicleState {
  Mat3 R_world_body = Mat3::Identity();  // attitude (the corridor's body frame); the MPC uses yaw_rad
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Vec3 a_world_m_s2 = Vec3::Zero();
  double yaw_rad = 0.0;
  Vec3 jerk_prev_m_s3 = Vec3::Zero();
  double yaw_rate_prev_rad_s = 0.0;
};

// --- Decision -------------------------------------------------------------------------------

// J_obs(psi) ~ 1/2 h d^2 + g d + c, d = psi - psi_now (paper's quadratic approximation).
struct ObsQuadratic {
  double h = 0.0;
  double g = 0.0;
  double c = 0.0;
  bool valid = false;
};

struct Halfspace {
  Vec3 n = Vec3::UnitX();  // n . p <= d, world frame
  double d = 0.0;
};

template <int NG>
using Corridor = FixedVector<Halfspace, NG>;

// The corridor and the velocity that backs the vehicle out of the margin (sfc -> mpc).
template <int NG>
struct SafeCorridor {
  Corridor<NG> faces;
  Vec3 backup_world_m_s = Vec3::Zero();  // zero outside the margin
};

// Why the corridor stopped the pilot's push this frame (STATUS hold_reason). Unseen space is
// split by the push's elevation: beyond 45 deg up or down the vehicle climbs or descends into it.
enum class HoldReason : std::uint8_t {
  kNone = 0,     // not held
  kObstacle,     // something the stack has seen
  kUnseenAhead,  // pushing into space no scan has shown, roughly level
  kUnseenAbove,  // climbing into unseen space
  kUnseenBelow,  // descending into unseen space
};
inline constexpr std::size_t kHoldReasons = 5;

constexpr const char* to_string(HoldReason r) {
  switch (r) {
    case HoldReason::kNone: return "none";
    case HoldReason::kObstacle: return "obstacle";
    case HoldReason::kUnseenAhead: return "pushing into unseen space";
    case HoldReason::kUnseenAbove: return "climbing into unseen space";
    case HoldReason::kUnseenBelow: return "descending into unseen space";
  }
  return "unknown";
}

enum class PlanSource : std::uint8_t { kSolved, kShifted, kBraking };

constexpr const char* to_string(PlanSource s) {
  switch (s) {
    case PlanSource::kSolved: return "solved";
    case PlanSource::kShifted: return "shifted";
    case PlanSource::kBraking: return "braking";
  }
  return "unknown";
}

// N steps of dt_s: states at the knots, constant jerk and yaw rate in between (mpc -> output).
template <int N>
struct MpcPlan {
  static constexpr int kSteps = N;
  double dt_s = 0.1;
  std::array<Vec3, N + 1> p{}, v{}, a{};
  std::array<double, N + 1> yaw{};
  std::array<Vec3, N> jerk{};
  std::array<double, N> yaw_rate{};
  PlanSource source = PlanSource::kBraking;
  bool valid = false;
};

// What goes to the flight controller every minor frame (output -> board).
struct Setpoint {
  TimeNs stamp;
  Vec3 p_world_m = Vec3::Zero();
  Vec3 v_world_m_s = Vec3::Zero();
  Vec3 a_world_m_s2 = Vec3::Zero();
  Vec3 jerk_world_m_s3 = Vec3::Zero();
  double yaw_rad = 0.0;
  double yaw_rate_rad_s = 0.0;
  bool valid = false;
};

// --- Health ---------------------------------------------------------------------------------

enum class SafeAction : std::uint8_t {
  kNone = 0,      // fly normally
  kHoldPosition,  // hold position, yaw rate zero (pilot link lost, LiDAR lost, executive in safe mode)
  kLand,          // descend slowly: no inertial data or no position estimate for too long
};

constexpr const char* to_string(SafeAction a) {
  switch (a) {
    case SafeAction::kNone: return "none";
    case SafeAction::kHoldPosition: return "hold-position";
    case SafeAction::kLand: return "land";
  }
  return "unknown";
}

// Input streams whose staleness the health task watches.
enum HealthFlag : std::uint32_t {
  kImuStale = 1u << 0,
  kScanStale = 1u << 1,
  kPilotStale = 1u << 2,
  kExecSafeMode = 1u << 3,
  kExecDegraded = 1u << 4,
  kScanLostLong = 1u << 5,
  kOdometryRecovering = 1u << 6,  // the odometry re-initialised after a divergence and rebuilds its map
};

// Last arrival time of each input stream (board -> health); a stream never seen is stale from start.
struct InputStamps {
  TimeNs imu;
  TimeNs scan;
  TimeNs pilot;
  bool imu_seen = false;
  bool scan_seen = false;
  bool pilot_seen = false;
  bool odometry_recovering = false;  // Odometry::recovering
};

// The safe action and why (health -> mpc, board).
struct HealthTopic {
  SafeAction action = SafeAction::kNone;
  std::uint32_t flags = 0;
  Mode exec_mode = Mode::kNominal;
  std::uint64_t action_changes = 0;  // transitions of `action`, for the log
};

}  // namespace aware::msg
