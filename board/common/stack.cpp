#include "board/common/stack.hpp"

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
}

Status health_task(Stack& s, const FrameInfo& f) {
  const Mode mode = s.exec_status != nullptr ? s.exec_status->mode : f.mode;
  return tasks::health_step(s.cfg.health, s.inputs, mode, s.start, f.start, &s.health);
}

Status perception_task(Stack& s, const FrameInfo&) {
  if (!s.scan.fresh) return Status::kOk;  // timer frame: no new scan, the panorama holds
  s.scan.fresh = false;
  const Status sb = s.block.update(s.scan.R_curr_prev, s.scan.t_curr_prev, s.scan.points.data(), s.scan.points.size());
  const Status pa = s.pano.build(s.block.x(), s.block.y(), s.block.z(), s.block.size());
  // Dropped or rejected points are counted in the task's stats; the frame goes on.
  return sb == Status::kNotFinite ? sb : (pa == Status::kInvalidArgument ? pa : Status::kOk);
}

Status observability_task(Stack& s, const FrameInfo&) {
  const Status st = s.sweep.sweep(s.pano);
  const auto& r = s.sweep.result();
  s.obs = tasks::ObsQuadratic{r.h, r.g, r.c, r.fit_valid && st != Status::kEmpty};
  return st == Status::kEmpty ? Status::kOk : st;  // nothing seen yet is not an error
}

Status sfc_task(Stack& s, const FrameInfo&) {
  // The pilot's intent over the horizon: the reference at its end (paper's T_int).
  const double horizon_s = Capacity::kMpcHorizon * s.cfg.mpc.vehicle.dt_s;
  const Vec3 ref_end = s.state.p_world_m + s.pilot.vel_world_m_s * horizon_s;
  const Status st = s.sfc.build(s.block.x(), s.block.y(), s.block.z(), s.block.size(), s.R_world_body,
                                s.state.p_world_m, ref_end, &s.corridor);
  return st == Status::kOverflow ? Status::kDegraded : st;  // shrunk but still safe
}

Status mpc_task(Stack& s, const FrameInfo& f) {
  tasks::MpcInput<Capacity::kCorridorHalfspaces> in;
  in.state = s.state;
  in.pilot = s.pilot;
  in.weights = s.weights;
  in.obs = s.obs;
  in.corridor = s.corridor;
  in.yaw_mode = s.cfg.yaw_mode;
  in.fixed_yaw_rate_rad_s = s.cfg.fixed_yaw_rate_rad_s;
  in.hold = s.health.action != tasks::SafeAction::kNone || f.mode == Mode::kSafe;
  return s.mpc.step(in, &s.plan);
}

Status mpc_shift(Stack& s, const FrameInfo&) { return s.mpc.shift(&s.plan); }

}  // namespace aware::board
