// One simulated world: a map, the vehicle, its IMU and LiDAR, advanced one LiDAR period at a time
// in lockstep. The caller supplies the setpoint at every control step (the executive in SIL, a
// simple tracker in tests and benchmarks).
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/mount.hpp"
#include "tools/sim/lidar.hpp"
#include "tools/sim/pilot.hpp"
#include "tools/sim/realism.hpp"
#include "tools/sim/vehicle.hpp"

namespace aware::sim {

// Small pose helpers shared by the boards that fly the simulator (sil, the HIL rig).
inline Eigen::Isometry3d iso(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}
inline double yaw_of(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

struct WorldConfig {
  models::LidarModel sensor = models::kAvia;
  models::SensorMount mount{};  // how the LiDAR and IMU truly sit on the vehicle
  RenderConfig render{};
  QuadParams quad{};
  ImuNoise imu_noise{};
  ImuErrors imu_errors{};  // realism: scale, cross-axis, bias instability, warm-up, g-sensitivity
  double imu_rate_hz = 200.0;
  double pose_sample_s = 0.005;  // ground-truth and renderer pose samples
  std::uint64_t seed = 1;
};

struct StampedPose {
  double t_s;
  Eigen::Vector3d p_world_m;
  Eigen::Quaterniond q_world_body;
};

struct Frame {
  double t0_s = 0.0;                 // scan start
  std::vector<LidarPoint> scan;      // sensor frame, per-point time after t0
  std::vector<ImuSample> imu;        // samples inside [t0, t0 + period)
  std::vector<StampedPose> truth;    // ground truth every pose_sample_s, [t0, t0 + period]
  double render_us = 0.0, dynamics_us = 0.0;
};

using SetpointSource = std::function<Setpoint(const QuadState&)>;

class World {
 public:
  // `normals` may be empty (estimated from the map).
  World(const Points& map, const Points& normals, double map_spacing_m, const WorldConfig& config);
  void reset(const Eigen::Vector3d& p_world_m, double yaw_rad);
  // Flies one LiDAR period (dynamics and IMU at their rates), then renders the scan of that period.
  // on_imu, if given, sees every IMU sample the moment it is taken (as a driver would deliver it).
  void advance(const SetpointSource& setpoint, Frame* out, const std::function<void(const ImuSample&)>& on_imu = nullptr);
  // The same without the render: the frame's scan stays empty and its sensor poses go to *poses;
  // render(t0_s, poses, scan) makes it later, on another thread if the caller likes (a real-time
  // rig keeps flying the next frame meanwhile). Only one render may run at a time.
  void advance_dynamics(const SetpointSource& setpoint, Frame* out, const std::function<void(const ImuSample&)>& on_imu,
                        std::vector<Pose>* poses);
  void render(double t0_s, const std::vector<Pose>& poses, std::vector<LidarPoint>* scan) {  // appends to *scan
    renderer_.render(t0_s, poses, scan);
  }
  const Quadrotor& vehicle() const { return quad_; }
  const Imu& imu() const { return imu_; }
  const RenderStats& render_stats() const { return renderer_.stats(); }
  // The map point each return of the last scan came from (NaN for dust), in the scan's order.
  const std::vector<Eigen::Vector3f>& last_scan_sources() const { return renderer_.last_sources(); }
  double period_s() const { return 1.0 / cfg_.sensor.rate_hz; }

 private:
  WorldConfig cfg_;
  bool lidar_mounted_ = false, imu_mounted_ = false;
  Eigen::Quaterniond q_body_lidar_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_body_lidar_m_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_imu_body_ = Eigen::Matrix3d::Identity();
  LidarRenderer renderer_;
  Quadrotor quad_;
  Imu imu_;
  double next_imu_s_ = 0.0;
  std::vector<Pose> poses_;
};

// A scene ready to fly: its points and path, and a world with the vehicle at rest at the path's start,
// facing along it. length_m sizes procedural scenes (0: the paper's length).
struct Flight {
  Scene scene;
  std::unique_ptr<World> world;
  double yaw0_rad = 0.0;
};
// `mount` is how the sensors truly sit; `vehicle` the errors realism drew for this flight.
// start_along_m > 0: the flight starts that far along the expert path (the path before it is
// dropped); an error if the path is not at least 2 m longer.
bool open_flight(const std::string& spec, std::uint64_t seed, double length_m, const std::string& path_file,
                 const models::LidarModel& sensor, Flight* out, std::string* error,
                 const models::SensorMount& mount = {}, const VehicleErrors& vehicle = {}, double start_along_m = 0.0);
// The truth at t_s, interpolated in stamped samples (held at their ends).
StampedPose truth_at(const std::vector<StampedPose>& samples, double t_s);

// A stand-in for the executive in tests and benchmarks: integrates the pilot's sticks (read at
// 50 Hz) into a position reference and yaws at a constant rate.
class StickTracker {
 public:
  StickTracker(ExpertPilot* pilot, const Eigen::Vector3d& p0, double yaw0_rad, double yaw_rate_rps)
      : pilot_(pilot), p_ref_(p0), yaw_(yaw0_rad), yaw_rate_(yaw_rate_rps) {}
  Setpoint operator()(const QuadState& s);
  bool finished() const { return finished_; }

 private:
  ExpertPilot* pilot_;
  Eigen::Vector3d p_ref_, v_ref_ = Eigen::Vector3d::Zero();
  double yaw_, yaw_rate_, next_stick_s_ = 0.0, last_t_ = -1.0;
  bool finished_ = false;
};

// TUM trajectory files: "t x y z qx qy qz qw" per line.
bool write_tum(const std::string& file, const std::vector<StampedPose>& poses, std::string* error);
bool read_tum(const std::string& file, std::vector<StampedPose>* poses, std::string* error);

}  // namespace aware::sim
