#include "board/common/stack.hpp"

#include <algorithm>
#include <array>
#include <cstdio>

namespace aware::board {

void Stack::configure(const StackConfig& c) {
  cfg = c;
  block.configure(c.scanblock);
  tasks::PanoramaConfig pc;
  pc.normal_elev_min_rad = c.sensor.elev_min_rad;  // the sweep reads normals only in the band
  pc.normal_elev_max_rad = c.sensor.elev_max_rad;
  pano.configure(pc);
  sweep.configure(c.sensor, c.observability);
  mpc.configure(c.mpc);
  sfc.configure(c.sfc);
  weights = c.static_weights;
  lio.configure(c.lio);
}

Status ingest_task(Stack& s, const FrameInfo&) {
  // Drain the IMU ring into the LIO filter (it checks every sample and counts rejections).
  tasks::ImuSample m;
  while (s.imu_in.pop_front(&m) == Status::kOk) {
    if (s.cfg.onboard_lio) (void)s.lio.add_imu(m);
  }
  return Status::kOk;
}

Status lio_task(Stack& s, const FrameInfo&) {
  if (!s.cfg.onboard_lio || !s.raw_scan.fresh) return Status::kOk;
  s.raw_scan.fresh = false;
  const Status st = s.lio.process_scan(s.raw_scan.start, s.raw_scan.duration, s.raw_scan.points.data(),
                                       s.raw_scan.points.size(), &s.lio_out);
  if (!s.lio_out.valid) {
    // Initialising or diverged: no odometry, no fresh scan for perception; the health task sees
    // the status. Not an executive error.
    return st == Status::kSkipped ? Status::kOk : st;
  }
  const auto& o = s.lio_out;
  s.scan.points.clear();
  for (const auto& q : o.deskewed) (void)s.scan.points.push_back(q);
  s.scan.R_curr_prev = o.R_curr_prev;
  s.scan.t_curr_prev = o.t_curr_prev;
  s.scan.stamp = o.stamp;
  s.scan.fresh = true;
  s.R_world_body = o.state.R_world_body;
  s.state.p_world_m = o.state.p_world_m;
  s.state.v_world_m_s = o.state.v_world_m_s;
  const Vec3 x = o.state.R_world_body.col(0);
  s.state.yaw_rad = std::atan2(x.y(), x.x());
  // Acceleration and the last inputs from what is being flown (the setpoint stream).
  if (s.setpoint.valid) {
    s.state.a_world_m_s2 = s.setpoint.a_world_m_s2;
    s.state.jerk_prev_m_s3 = s.setpoint.jerk_world_m_s3;
    s.state.yaw_rate_prev_rad_s = s.setpoint.yaw_rate_rad_s;
  }
  s.inputs.scan = o.stamp;
  s.inputs.scan_seen = true;
  return st == Status::kEmpty || st == Status::kDegraded ? Status::kDegraded : Status::kOk;
}

Status output_task(Stack& s, const FrameInfo& f) {
  const Status st = tasks::sample_plan(s.plan, s.plan_stamp, f.due, &s.setpoint, &s.output_stats);
  return st == Status::kStale ? Status::kOk : st;  // no plan yet: the flight controller holds
}

Status health_task(Stack& s, const FrameInfo& f) {
  const Mode mode = s.exec_status != nullptr ? s.exec_status->mode : f.mode;
  return tasks::health_step(s.cfg.health, s.inputs, mode, s.start, f.start, &s.health);
}

Status perception_task(Stack& s, const FrameInfo&) {
  if (!s.scan.fresh) return Status::kOk;  // timer frame: no new scan, the panorama holds
  s.scan.fresh = false;
  const Status sb = s.block.update(s.scan.R_curr_prev, s.scan.t_curr_prev, s.scan.points.data(), s.scan.points.size());
  const Status pa =
      s.pano.build(s.block.x(), s.block.y(), s.block.z(), s.block.size(), s.block.R_body_block(), s.block.t_body_block());
  // Dropped or rejected points are counted in the task's stats; the frame goes on.
  return sb == Status::kNotFinite ? sb : (pa == Status::kInvalidArgument ? pa : Status::kOk);
}

Status observability_task(Stack& s, const FrameInfo&) {
  const Status st = s.sweep.sweep(s.pano);
  const auto& r = s.sweep.result();
  s.obs = tasks::ObsQuadratic{r.h, r.g, r.c, r.fit_valid && st != Status::kEmpty};
  return st == Status::kEmpty ? Status::kOk : st;  // nothing seen yet is not an error
}

Status policy_task(Stack& s, const FrameInfo&) {
  tasks::policy::PolicyObservation o;
  o.p_world_m = s.state.p_world_m;
  o.v_world_m_s = s.state.v_world_m_s;
  o.a_world_m_s2 = s.state.a_world_m_s2;
  o.yaw_rad = s.state.yaw_rad;
  o.yaw_rate_rad_s = s.state.yaw_rate_prev_rad_s;
  o.pilot_vel_world_m_s = s.pilot.vel_world_m_s;
  const auto& r = s.sweep.result();
  static_assert(tasks::kCobsSamples == tasks::policy::kCobsInputs, "c_obs layout");
  for (int i = 0; i < tasks::kCobsSamples; ++i) o.c_obs[static_cast<std::size_t>(i)] = r.c_obs[static_cast<std::size_t>(i)];
  o.c_obs_valid = s.obs.valid;
  o.pano_low_range_m = s.pano.low().data();
  const Status st = s.action_source.act != nullptr
                        ? s.policy.step_from(s.action_source, o, s.cfg.mpc.vehicle, s.cfg.static_weights, &s.weights)
                        : s.policy.step(o, s.cfg.mpc.vehicle, s.cfg.static_weights, &s.weights);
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
  const Status st = s.policy.load(buf.data(), n);
  *why = s.policy.stats().load_error;
  return st;
}

Status sfc_task(Stack& s, const FrameInfo&) {
  // The pilot's intent over the horizon: the reference at its end (paper's T_int).
  const double horizon_s = Capacity::kMpcHorizon * s.cfg.mpc.vehicle.dt_s;
  const Vec3 ref_end = s.state.p_world_m + s.pilot.vel_world_m_s * horizon_s;
  // Obstacles: the ScanBlock (recent, dense) ...
  std::size_t n = s.block.size();
  s.block.to_body(s.sfc_x.data(), s.sfc_y.data(), s.sfc_z.data());
  // ... the LIO map around the vehicle (walls seen before, body frame) ...
  if (s.cfg.onboard_lio && s.lio_out.valid) {
    const Mat3f Rt = s.R_world_body.transpose().cast<float>();
    const Vec3f p = s.state.p_world_m.cast<float>();
    const std::size_t cap = n + Capacity::kSfcMapPoints;
    const float half = static_cast<float>(s.cfg.sfc.local_range_m + s.cfg.sfc.vehicle_radius_m + s.cfg.sfc.margin_m +
                                          s.cfg.sfc_map_gap_m);
    const auto gap = static_cast<float>(s.cfg.sfc_map_gap_m);
    s.lio.map().for_each_near(p, half, [&](const Vec3f& q) {
      if (n >= cap) {
        ++s.sfc_map_points_dropped;
        return;
      }
      Vec3f b = Rt * (q - p);
      const float r = b.norm();
      b *= r > gap ? (r - gap) / r : 0.0f;  // at most onto the vehicle: the corridor then shrinks
      s.sfc_x[n] = b.x();
      s.sfc_y[n] = b.y();
      s.sfc_z[n] = b.z();
      ++n;
    });
  }
  // ... and unseen space in the direction the pilot wants to go: a virtual obstacle, kept in the
  // world frame (pushing on does not move it along) until its direction has been seen.
  auto seen_towards = [&](const Vec3& u_body) {
    const int c0 = Pano::Grid::col_of_azimuth(std::atan2(u_body.y(), u_body.x()));
    const int r0 = Pano::Grid::row_of_elevation(std::asin(std::clamp(u_body.z(), -1.0, 1.0)));
    // Observed if any pixel within about 8 deg has a return (the panorama cannot tell "nothing
    // within range" from "not looked at" for one pixel; a neighbourhood can).
    for (int dr = -8; dr <= 8; ++dr)
      for (int dc = -8; dc <= 8; ++dc) {
        const int r = std::clamp(r0 + dr, 0, Pano::Grid::kRows - 1);
        const int c = (c0 + dc + Pano::Grid::kCols) % Pano::Grid::kCols;
        if (s.pano.has_point(r, c)) return true;
      }
    return false;
  };
  const Mat3& R = s.R_world_body;
  const Vec3& p_now = s.state.p_world_m;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < s.unseen_anchors.size(); ++i) {  // drop walls now seen, passed or far away
    const UnseenWall& w = s.unseen_anchors[i];
    const Vec3 rel = w.point - p_now;
    if (rel.norm() > 2.0 * s.cfg.unseen_obstacle_m + s.cfg.sfc.local_range_m || w.normal.dot(rel) <= 0.0 ||
        seen_towards(R.transpose() * w.normal)) {
      continue;
    }
    s.unseen_anchors[kept++] = w;
  }
  (void)s.unseen_anchors.resize_down(kept);
  const Vec3 dir = R.transpose() * (ref_end - p_now);
  if (dir.norm() > 0.3 && s.cfg.unseen_obstacle_m > 0.0 && !seen_towards(dir.normalized())) {
    const Vec3 u_world = R * dir.normalized();
    bool covered = false;  // a virtual wall already stands across this direction
    for (const auto& w : s.unseen_anchors) covered = covered || w.normal.dot(u_world) > std::cos(0.6);
    if (!covered) {
      if (s.unseen_anchors.full()) (void)s.unseen_anchors.resize_down(s.unseen_anchors.size() - 1);
      (void)s.unseen_anchors.push_back(UnseenWall{p_now + u_world * s.cfg.unseen_obstacle_m, u_world});
      ++s.sfc_unseen;
    }
  }
  // Each virtual wall is a square patch of points across its direction, so the vehicle cannot
  // slide around it.
  for (const auto& w : s.unseen_anchors) {
    const Vec3 a = std::fabs(w.normal.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
    const Vec3 e1 = w.normal.cross(a).normalized(), e2 = w.normal.cross(e1);
    constexpr int kHalf = Capacity::kUnseenPatchHalf;
    for (int i = -kHalf; i <= kHalf; ++i)
      for (int j = -kHalf; j <= kHalf; ++j) {
        const Vec3 q = R.transpose() * (w.point + e1 * (0.4 * i) + e2 * (0.4 * j) - p_now);
        s.sfc_x[n] = static_cast<float>(q.x());
        s.sfc_y[n] = static_cast<float>(q.y());
        s.sfc_z[n] = static_cast<float>(q.z());
        ++n;
      }
  }
  const Status st = s.sfc.build(s.sfc_x.data(), s.sfc_y.data(), s.sfc_z.data(), n, s.R_world_body, s.state.p_world_m,
                                ref_end, &s.corridor);
  // The builder's backup vector is zero outside the margin and on rejected (non-finite) input.
  s.sfc_backup_world_m_s.setZero();
  const Vec3 backup = R * s.sfc.stats().backup_body_m;
  const double speed = std::min(s.cfg.sfc_backup_gain_1_s * backup.norm(), s.cfg.sfc_backup_speed_m_s);
  if (speed > 1e-3) {
    s.sfc_backup_world_m_s = backup.normalized() * speed;
    ++s.sfc_backup_frames;
  }
  return st == Status::kOverflow ? Status::kDegraded : st;  // shrunk but still safe
}

Status mpc_task(Stack& s, const FrameInfo& f) {
  tasks::MpcInput<Capacity::kCorridorHalfspaces> in;
  in.state = s.state;
  in.pilot = s.pilot;
  in.pilot.vel_world_m_s += s.sfc_backup_world_m_s;  // zero unless inside the corridor's margin
  in.weights = s.weights;
  in.obs = s.obs;
  in.corridor = s.corridor;
  in.yaw_mode = s.cfg.yaw_mode;
  in.fixed_yaw_rate_rad_s = s.cfg.fixed_yaw_rate_rad_s;
  in.hold = s.health.action != tasks::SafeAction::kNone || f.mode == Mode::kSafe;
  const Status st = s.mpc.step(in, &s.plan);
  s.plan_stamp = s.cfg.onboard_lio && s.lio_out.valid ? s.lio_out.stamp : f.due;
  return st;
}

Status mpc_shift(Stack& s, const FrameInfo&) { return s.mpc.shift(&s.plan); }

}  // namespace aware::board
