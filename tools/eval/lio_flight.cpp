#include "tools/eval/lio_flight.hpp"

#include <chrono>
#include <cmath>

#include "board/common/stack.hpp"

namespace aware::eval {

bool fly_lio(const LioFlightConfig& cfg, LioFlightResult* out, std::string* error) {
  *out = LioFlightResult{};
  sim::Flight fl;
  // The LIO is told cfg.mount; the vehicle carries this flight's errors.
  const models::SensorMount mount = sim::true_mount(cfg.mount, cfg.realism, cfg.seed);
  sim::LidarStamps stamps(cfg.realism, mount, cfg.seed);
  if (!sim::open_flight(cfg.scene, cfg.seed, std::max(30.0, cfg.seconds * 1.6 + 10.0), "", cfg.sensor, &fl, error,
                        mount, sim::draw_vehicle(cfg.realism, cfg.sensor, cfg.seed))) {
    return false;
  }
  const sim::Scene& scene = fl.scene;
  sim::World& world = *fl.world;
  const double yaw0 = fl.yaw0_rad;
  sim::ExpertPilot pilot(scene.path, sim::PilotConfig{.seed = cfg.seed});
  sim::StickTracker tracker(&pilot, scene.path[0], yaw0, cfg.yaw_rate_rad_s);
  const tasks::LioConfig lc = board::lio_config_for(cfg.lio, cfg.mount);
  auto lio = std::make_unique<Lio>(lc);
  std::vector<tasks::TimedPoint> pts;
  sim::Frame frame;
  sim::Setpoint hold;
  hold.p_world_m = scene.path[0];
  hold.yaw_rad = yaw0;
  const int frames = static_cast<int>(std::ceil((cfg.seconds + cfg.hover_s) * cfg.sensor.rate_hz));
  Lio::Output o;
  for (int f = 0; f < frames; ++f) {
    const bool hovering = frame.t0_s < cfg.hover_s;
    world.advance(
        [&](const sim::QuadState& s) {
          if (hovering) return hold;
          sim::Setpoint sp = hold;
          if (cfg.in_place) {
            sp.yaw_rad = yaw0 + cfg.yaw_rate_rad_s * (s.t_s - cfg.hover_s);
            sp.yaw_rate_rps = cfg.yaw_rate_rad_s;
          } else {
            sp = tracker(s);
          }
          if (cfg.excite_circle_m > 0.0 || cfg.excite_yaw_rad > 0.0) {
            const double w = 2.0 * kPi * 0.7, wy = 2.0 * kPi * 0.4, t = s.t_s - cfg.hover_s, r = cfg.excite_circle_m;
            sp.p_world_m += r * Eigen::Vector3d(std::cos(w * t) - 1.0, std::sin(w * t), 0.0);
            sp.v_world_mps += r * w * Eigen::Vector3d(-std::sin(w * t), std::cos(w * t), 0.0);
            sp.a_world_mps2 += -r * w * w * Eigen::Vector3d(std::cos(w * t), std::sin(w * t), 0.0);
            sp.yaw_rad += cfg.excite_yaw_rad * std::sin(wy * t);
            sp.yaw_rate_rps += cfg.excite_yaw_rad * wy * std::cos(wy * t);
          }
          return sp;
        },
        &frame);
    for (const auto& s : frame.imu) {
      lio->add_imu({TimeNs(static_cast<std::int64_t>(std::llround(s.t_s * 1e9))), s.gyro_rps, s.accel_mps2});
    }
    pts.resize(frame.scan.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      pts[i] = {frame.scan[i].x_m, frame.scan[i].y_m, frame.scan[i].z_m, stamps.point_dt_s(frame.scan[i].dt_s)};
    }
    const double stamp_s = stamps.scan_stamp_s(frame.t0_s);
    const auto t0 = std::chrono::steady_clock::now();
    lio->process_scan(TimeNs(static_cast<std::int64_t>(std::llround(stamp_s * 1e9))),
                      DurationNs::from_s(world.period_s()), pts.data(), pts.size(), &o);
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (!o.valid) continue;
    out->scan_us.push_back(us);
    // The estimate is at the scan's end as the LIO reckons it (its stamp plus the period).
    const sim::StampedPose gt = cfg.realism.is_ideal() ? frame.truth.back()
                                                       : sim::truth_at(frame.truth, stamp_s + world.period_s());
    out->gt.push_back(gt);
    out->est.push_back({gt.t_s, o.state.p_world_m, Eigen::Quaterniond(o.state.R_world_body)});
    out->position_info.push_back(lio->status().position_info_eigenvalues);
  }
  out->status = lio->status();
  const auto calibration_errors = [&](const Mat3& R, const Vec3& t, double td, double* rot_deg, double* trans_mm,
                                      double* time_ms) {
    *rot_deg = Eigen::AngleAxisd(models::R_body_lidar(mount).transpose() * R).angle() * 180.0 / 3.14159265358979323846;
    *trans_mm = (t - models::t_body_lidar_m(mount)).norm() * 1e3;
    *time_ms = std::fabs(td - mount.lidar_time_offset_s) * 1e3;
  };
  calibration_errors(lc.R_body_lidar, lc.t_body_lidar_m, lc.lidar_time_offset_s,
                     &out->extrinsic_rotation_error0_deg, &out->extrinsic_translation_error0_mm, &out->time_offset_error0_ms);
  calibration_errors(out->status.R_body_lidar, out->status.t_body_lidar_m, out->status.lidar_time_offset_s,
                     &out->extrinsic_rotation_error_deg, &out->extrinsic_translation_error_mm, &out->time_offset_error_ms);
  out->extrinsic_translation_error_body_mm = (out->status.t_body_lidar_m - models::t_body_lidar_m(mount)) * 1e3;
  out->flown_m = pilot.progress_m();
  if (!ape(out->est, out->gt, true, &out->ape, error)) return false;
  return true;
}

}  // namespace aware::eval
