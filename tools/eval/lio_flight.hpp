// Open-loop LIO flights: the simulator flies a scene's expert path (pilot sticks integrated into
// the setpoint, constant yaw rate) while the onboard LIO task runs on its IMU and scans. For the
// LIO tests and `aware bench lio`; the closed loop (executive deciding the yaw) is board/sil.
#pragma once

#include <memory>
#include <string>

#include "board/common/config.hpp"
#include "tasks/lio/lio.hpp"
#include "tools/eval/trajectory_eval.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/realism.hpp"

namespace aware::eval {

using Lio = tasks::LioTask<board::Capacity::kScanPoints, board::Capacity::kLioMapVoxels,
                           board::Capacity::kLioPointsPerVoxel, board::Capacity::kImuRing>;

struct LioFlightConfig {
  std::string scene = "building";  // or map:PATH
  std::uint64_t seed = 1;
  double seconds = 60.0;
  double yaw_rate_rad_s = 0.0;     // 0: the vehicle keeps its initial heading
  double hover_s = 1.5;            // still at the start (static initialisation)
  models::LidarModel sensor = models::kAvia;
  tasks::LioConfig lio{};
  // What the LIO is told about the mount (and which parts it refines online); the vehicle flies
  // sim::true_mount of it under the realism profile.
  models::SensorMount mount{};
  sim::Realism realism{};  // what the vehicle does that the LIO is not told (ideal: nothing)
  // A calibration manoeuvre on top of the path: a 0.7 Hz horizontal circle of this radius (the
  // tilt sweeps round, exciting roll and pitch) and a 0.4 Hz yaw swing of this amplitude (the yaw
  // rate varies, so a time offset and a yaw misalignment differ).
  double excite_circle_m = 0.0, excite_yaw_rad = 0.0;
  // A calibration flight in place: the vehicle stays over the path's start (turning at the yaw
  // rate, with the manoeuvre on top) instead of flying the path, so every scan sees the same scene.
  bool in_place = false;
};

struct LioFlightResult {
  Trajectory gt, est;
  ApeStats ape;
  std::vector<double> scan_us;  // LIO time per scan
  tasks::LioStatus status{};
  double flown_m = 0.0;
  // Position information eigenvalues per scan (min, max) for degeneracy reports.
  std::vector<Eigen::Vector3d> position_info;
  // The LiDAR calibration the LIO flew with against the truth, at the start and at the end (the
  // same unless the mount refines them online): rotation angle, translation, time offset.
  double extrinsic_rotation_error0_deg = 0.0, extrinsic_rotation_error_deg = 0.0;
  double extrinsic_translation_error0_mm = 0.0, extrinsic_translation_error_mm = 0.0;
  double time_offset_error0_ms = 0.0, time_offset_error_ms = 0.0;
  Eigen::Vector3d extrinsic_translation_error_body_mm = Eigen::Vector3d::Zero();  // at the end, per body axis
};

bool fly_lio(const LioFlightConfig& cfg, LioFlightResult* out, std::string* error);

}  // namespace aware::eval
