#include "board/common/stack.hpp"

#include <algorithm>
#include <array>
#include <cstdio>

namespace aware::board {

tasks::LioConfig lio_config_for(const tasks::LioConfig& base, const models::SensorMount& m) {
  tasks::LioConfig lc = base;
  lc.R_body_lidar = models::R_body_lidar(m);
  lc.t_body_lidar_m = models::t_body_lidar_m(m);
  lc.lidar_time_offset_s = m.lidar_time_offset_s;
  lc.R_body_imu = models::R_body_imu(m);
  lc.estimate_extrinsic_rotation = m.estimate_rotation;
  lc.estimate_extrinsic_translation = m.estimate_translation;
  lc.estimate_time_offset = m.estimate_time_offset;
  return lc;
}

void Stack::configure(const StackConfig& c) {
  cfg = c;
  tasks.block.configure(c.scanblock);
  tasks.sweep.configure(c.sensor, c.observability, models::R_body_lidar(c.mount));
  tasks::PanoramaConfig pc;
  pc.normal_elev_min_rad = tasks.sweep.elevation_min_rad();  // the sweep reads normals only in its band
  pc.normal_elev_max_rad = tasks.sweep.elevation_max_rad();
  pc.memory_frames = c.panorama_memory_frames;
  tasks.pano.configure(pc);
  {  // the panorama's coverage follows the sweep's field of view
    std::array<double, Capacity::kPanoRows> half{}, centre{};
    for (int r = 0; r < Capacity::kPanoRows; ++r) {
      half[static_cast<std::size_t>(r)] = tasks.sweep.half_width(r);
      centre[static_cast<std::size_t>(r)] = tasks.sweep.window_centre(r);
    }
    tasks.pano.set_field_of_view(half.data(), centre.data());
  }
  tasks.view.configure(tasks.sweep.widest_half_width(), tasks.sweep.field_of_view_weight(),
                       c.observability.rotation_scale_m, c.observability.lio_view_memory_s);
  tasks.mpc.configure(c.mpc);
  tasks.sfc.configure(c.sfc);
  tasks.obstacles.configure(c.sfc);
  topics.weights.edit() = c.static_weights;
  tasks.lio.configure(lio_config_for(c.lio, c.mount));
  // The views of large products never move: the tasks' states are fixed in the stack.
  topics.lio_map.edit().of = &tasks.lio.map();
  topics.scan_block.edit().of = &tasks.block;
  topics.panorama.edit().of = &tasks.pano;
}

Status ingest_row(Stack& s, const FrameInfo&) {
  const bool lio = s.cfg.onboard_lio;
  bool fed = false;
  tasks::ingest_imu(s.in.imu, s.tasks.ingest, [&](const msg::ImuSample& m, bool gap) {
    if (lio) (void)s.tasks.lio.add_checked_imu(m, gap);
    fed = true;
  });
  if (lio && fed) s.topics.imu_odometry.publish(s.tasks.lio.imu_odometry(), s.tasks.lio.imu_odometry().stamp);
  return Status::kOk;
}

Status lio_row(Stack& s, const FrameInfo&) {
  if (!s.cfg.onboard_lio || !s.tasks.lio_scans.take_new(s.in.raw_scan)) return Status::kOk;
  const RawScanMsg& raw = s.in.raw_scan.get();
  auto& o = s.tasks.lio_out;
  const Status st = s.tasks.lio.process_scan(raw.start, raw.duration, raw.points.data(), raw.points.size(), &o);
  auto& t = s.topics;
  msg::Odometry odom = tasks::odometry_of(o);
  odom.information_known = true;
  odom.position_info_min = s.tasks.lio.status().position_info_eigenvalues.minCoeff();
  t.odometry.publish(odom, o.stamp);
  // Initialising or diverged: no new scan for the panorama; the health task sees the status.
  // Not an executive error.
  if (!o.valid) return st == Status::kSkipped ? Status::kOk : st;
  tasks::deskewed_scan_of(o, &t.scan.edit());
  t.scan.publish(o.stamp);
  tasks::update_vehicle_state(t.odometry.get(), t.setpoint.get(), &t.state.edit());
  t.state.publish(o.stamp);
  t.lio_map.publish(o.stamp);
  msg::RegistrationPlanes& planes = t.lio_planes.edit();
  planes = s.tasks.lio.registration_planes();
  planes.stamp_s = o.stamp.to_s();
  t.lio_planes.publish(o.stamp);
  return st == Status::kEmpty || st == Status::kDegraded ? Status::kDegraded : Status::kOk;
}

Status output_row(Stack& s, const FrameInfo& f) {
  auto& sp = s.topics.setpoint;
  const Status st = tasks::sample_plan(s.topics.plan.get(), s.topics.plan.stamp(), f.due, &sp.edit(), &s.diag.output);
  if (st == Status::kOk) sp.publish(f.due);
  return st == Status::kStale ? Status::kOk : st;  // no plan yet: the flight controller holds
}

Status health_row(Stack& s, const FrameInfo& f) {
  const Mode mode = s.diag.exec_status != nullptr ? s.diag.exec_status->mode : f.mode;
  msg::InputStamps in = s.in.stamps;
  in.scan = s.topics.scan.stamp();  // scans count when the odometry turned them into a deskewed scan
  in.scan_seen = s.topics.scan.published();
  in.odometry_recovering = s.topics.odometry.get().recovering;
  auto& h = s.topics.health;
  const Status st = tasks::health_step(s.cfg.health, in, mode, s.start, f.start, &h.edit());
  h.publish(f.start);
  return st;
}

Status panorama_row(Stack& s, const FrameInfo&) {
  if (!s.tasks.panorama_scans.take_new(s.topics.scan)) return Status::kOk;  // timer frame: the panorama holds
  const ScanMsg& scan = s.topics.scan.get();
  auto& b = s.tasks.block;
  if (const std::uint32_t r = s.topics.odometry.get().reset_counter; r != s.tasks.panorama_resets) {
    b.clear();  // the odometry re-initialised: what the block and the memory hold is in the old frame
    s.tasks.pano.forget_memory();
    s.tasks.panorama_resets = r;
  }
  const Status sb = b.update(scan.R_curr_prev, scan.t_curr_prev, scan.points.data(), scan.points.size());
  s.tasks.pano.move_memory(scan.R_curr_prev, scan.t_curr_prev);
  const Status pa = s.tasks.pano.build(b.x(), b.y(), b.z(), b.size(), b.R_body_block(), b.t_body_block());
  s.topics.scan_block.publish(scan.stamp);
  s.topics.panorama.publish(scan.stamp);
  // Dropped or rejected points are counted in the task's stats; the frame goes on.
  return sb == Status::kNotFinite ? sb : (pa == Status::kInvalidArgument ? pa : Status::kOk);
}

Status observability_row(Stack& s, const FrameInfo& f) {
  auto& t = s.topics;
  const tasks::ViewColumns<Capacity::kPanoCols>* view = nullptr;
  if (s.cfg.observability.lio_view_information) {
    auto& vi = s.tasks.view;
    if (const std::uint32_t n = t.odometry.get().reset_counter; n != s.tasks.view_resets) {
      vi.forget();  // what it holds is in the old odometry frame
      s.tasks.view_resets = n;
    }
    if (s.tasks.view_scans.take_new(t.lio_planes)) vi.add_scan(t.lio_planes.get());
    vi.body_columns(t.odometry.get().R_world_body, t.odometry.stamp().to_s(), &s.tasks.view_columns);
    view = &s.tasks.view_columns;
  }
  const Status st = s.tasks.sweep.sweep(*t.panorama.get(), view);
  const auto& r = s.tasks.sweep.result();
  t.observability.publish(r, f.start);
  t.obs.publish(msg::ObsQuadratic{r.h, r.g, r.c, r.fit_valid && st != Status::kEmpty}, f.start);
  return st == Status::kEmpty ? Status::kOk : st;  // nothing seen yet is not an error
}

Status policy_row(Stack& s, const FrameInfo& f) {
  const auto& t = s.topics;
  const msg::VehicleState& x = t.state.get();
  tasks::policy::PolicyObservation o;
  o.p_world_m = x.p_world_m;
  o.v_world_m_s = x.v_world_m_s;
  o.a_world_m_s2 = x.a_world_m_s2;
  o.yaw_rad = x.yaw_rad;
  o.yaw_rate_rad_s = x.yaw_rate_prev_rad_s;
  o.pilot_vel_world_m_s = s.in.pilot.get().vel_world_m_s;
  static_assert(msg::kCobsSamples == tasks::policy::kCobsInputs, "c_obs layout");
  const msg::ObservabilityResult& sweep = t.observability.get();
  o.c_obs = sweep.c_obs;
  o.c_obs_valid = t.obs.get().valid;
  o.unknown_cobs = sweep.unknown_cobs;
  o.best_yaw_body_rad = sweep.best_yaw_body_rad;
  o.j_best = sweep.best_j;
  o.information_known = t.odometry.get().valid && t.odometry.get().information_known;
  o.position_info_min = t.odometry.get().position_info_min;
  o.pano_low_range_m = t.panorama.get()->low().data();
  auto* w = &s.topics.weights.edit();
  if (s.cfg.weight_rule) {  // --method rule: lambda_obs from the LIO's degeneracy, the sweep's gain and coverage
    const msg::Odometry& odom = t.odometry.get();
    const msg::ObservabilityResult& r = t.observability.get();
    tasks::WeightRuleInput in;
    in.information_known = odom.valid && odom.information_known;
    in.position_info_min = odom.position_info_min;
    in.sweep_valid = t.obs.get().valid;
    in.j_current = r.j_current;
    in.j_best = r.best_j;
    in.unknown_current = r.unknown_current;
    const double dt_s = s.tasks.rule_last.ns > 0 ? (f.start - s.tasks.rule_last).to_s() : 0.1;
    s.tasks.rule_last = f.start;
    *w = s.tasks.rule.step(s.cfg.rule, in, s.cfg.static_weights, dt_s);
    s.topics.weights.publish(f.start);
    return Status::kOk;
  }
  auto& p = s.tasks.policy;
  const Status st = s.tasks.action_source.act != nullptr
                        ? p.step_from(s.tasks.action_source, o, s.cfg.mpc.vehicle, s.cfg.static_weights, w)
                        : p.step(o, s.cfg.mpc.vehicle, s.cfg.static_weights, w);
  s.topics.weights.publish(f.start);
  return st == Status::kSkipped ? Status::kOk : st;  // no policy loaded: static weights, by design
}

Status load_policy_file(Stack& s, const char* path, const char** why) {
  static std::array<std::uint8_t, tasks::policy::kQuantFileBytes + 1> buf;  // +1 detects a longer file
  std::FILE* f = std::fopen(path, "rb");
  if (f == nullptr) {
    *why = "cannot open the policy file";
    return Status::kIoError;
  }
  const std::size_t n = std::fread(buf.data(), 1, buf.size(), f);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) {
    *why = "read error on the policy file";
    return Status::kIoError;
  }
  const Status st = s.tasks.policy.load(buf.data(), n);
  *why = s.tasks.policy.stats().load_error;
  return st;
}

Status sfc_row(Stack& s, const FrameInfo& f) {
  const auto& t = s.topics;
  const msg::VehicleState& x = t.state.get();
  const msg::Odometry& odom = t.odometry.get();
  // The pilot's intent over the horizon: the reference at its end (paper's T_int).
  const double horizon_s = Capacity::kMpcHorizon * s.cfg.mpc.vehicle.dt_s;
  const Vec3 ref_end = x.p_world_m + s.in.pilot.get().vel_world_m_s * horizon_s;
  const LioMap* map = odom.valid ? t.lio_map.get().of : nullptr;
  if (odom.reset_counter != s.tasks.sfc_resets) {  // the odometry re-initialised (SfcConfig::keep_memory_on_reset)
    if (!s.cfg.sfc.keep_memory_on_reset) s.tasks.obstacles.forget();
    s.tasks.sfc_resets = odom.reset_counter;
  }
  if (s.tasks.sfc_scans.take_new(t.scan) && odom.valid) {  // this frame's scan, at the pose lio just estimated
    const ScanMsg& scan = t.scan.get();
    s.tasks.obstacles.remember_scan(scan.points.data(), scan.points.size(), odom.R_world_body, odom.p_world_m);
  }
  const Status st = tasks::sfc_frame(s.tasks.sfc, s.tasks.obstacles, *t.scan_block.get(), map, *t.panorama.get(),
                                     x.R_world_body, x.p_world_m, x.v_world_m_s, ref_end,
                                     &s.topics.corridor.edit());
  s.topics.corridor.publish(f.start);
  if (!s.topics.corridor.get().backup_world_m_s.isZero(0.0)) ++s.diag.backup_frames;
  if (s.tasks.sfc.stats().faces_gave_way) ++s.diag.gave_way_frames;
  const bool refused = s.tasks.sfc.stats().seed_shortened;
  const bool unseen = s.tasks.obstacles.stats().push_unseen;
  s.diag.push_refused = refused;
  s.diag.push_unseen = refused && unseen;
  s.diag.push_refused_frames += refused ? 1u : 0u;
  s.diag.push_unseen_frames += refused && unseen ? 1u : 0u;
  const Vec3 push = ref_end - x.p_world_m;
  const double sin_elevation = push.norm() > 1e-6 ? push.z() / push.norm() : 0.0;
  constexpr double kSin45 = 0.70710678118654752;
  using msg::HoldReason;
  s.diag.hold_reason = !refused ? HoldReason::kNone
                       : !unseen ? HoldReason::kObstacle
                       : sin_elevation > kSin45 ? HoldReason::kUnseenAbove
                       : sin_elevation < -kSin45 ? HoldReason::kUnseenBelow
                                                 : HoldReason::kUnseenAhead;
  s.diag.push_unseen_above_frames += s.diag.hold_reason == HoldReason::kUnseenAbove ? 1u : 0u;
  s.diag.push_unseen_below_frames += s.diag.hold_reason == HoldReason::kUnseenBelow ? 1u : 0u;
  return st;
}

Status mpc_row(Stack& s, const FrameInfo& f) {
  const auto& t = s.topics;
  tasks::MpcInput<Capacity::kCorridorHalfspaces> in;
  in.state = t.state.get();
  in.pilot = s.in.pilot.get();
  in.pilot.vel_world_m_s += t.corridor.get().backup_world_m_s;  // zero unless inside the corridor's margin
  in.weights = t.weights.get();
  in.obs = t.obs.get();
  in.corridor = t.corridor.get().faces;
  in.yaw_mode = s.cfg.yaw_mode;
  in.fixed_yaw_rate_rad_s = s.cfg.fixed_yaw_rate_rad_s;
  in.obs_yaw_rate_max_rad_s = s.cfg.observability.yaw_rate_max_rad_s;
  if (f.mode != Mode::kNominal && in.yaw_mode != tasks::YawMode::kManual) {
    // Overrunning: the plan reaches the vehicle a frame late or more, and at a fast automatic
    // yaw rate the vehicle is then far from the yaw it is told to hold; stop turning until
    // the executive keeps its deadline again (the pilot's own yaw stick still works).
    in.yaw_mode = tasks::YawMode::kFixedRate;
    in.fixed_yaw_rate_rad_s = 0.0;
  }
  in.hold = t.health.get().action != msg::SafeAction::kNone || f.mode == Mode::kSafe;
  const Vec3& push = s.in.pilot.get().vel_world_m_s;
  if (s.cfg.observability.look_at_unseen_push && s.diag.hold_reason == msg::HoldReason::kUnseenAhead &&
      push.head<2>().norm() > 0.05) {
    in.look = true;  // a level push held at unseen space: turn to see it
    in.look_yaw_body_rad = wrap_angle_rad(std::atan2(push.y(), push.x()) - in.state.yaw_rad);
  }
  const Status st = s.tasks.mpc.step(in, &s.topics.plan.edit());
  s.topics.plan.publish(t.odometry.get().valid ? t.odometry.get().stamp : f.due);
  return st;
}

Status mpc_shift_row(Stack& s, const FrameInfo&) {
  const Status st = s.tasks.mpc.shift(&s.topics.plan.edit());
  s.topics.plan.publish(s.topics.plan.stamp());  // the same plan, one step on: its start does not move
  return st;
}

}  // namespace aware::board
