#include "board/sil/sil_board.hpp"

#include <cstdio>

namespace aware::board {

TimeNs SilClock::now() const {
  const auto real = real_compute_ ? std::chrono::steady_clock::now() - mark_ : std::chrono::nanoseconds(0);
  TimeNs t = sim_ + DurationNs(std::chrono::duration_cast<std::chrono::nanoseconds>(real).count()) + offset_;
  if (stall_armed_) {
    stall_armed_ = false;
    offset_ = offset_ + stall_;
    t = t + stall_;
  }
  return t;
}

void SilClock::set(TimeNs sim) {
  sim_ = sim;
  mark_ = std::chrono::steady_clock::now();
}

bool SilBoard::init(const StackConfig& sc, const char* policy_file, const tasks::ActionSource* actions, char* why,
                    std::size_t why_len) {
  if (!stack_) {
    std::snprintf(why, why_len, "cannot map memory for the onboard stack");
    return false;
  }
  stack_->configure(sc);
  if (actions != nullptr) {
    stack_->tasks.action_source = *actions;
  } else if (policy_file != nullptr) {
    const char* reason = "";
    if (load_policy_file(*stack_, policy_file, &reason) != Status::kOk) {
      std::snprintf(why, why_len, "%s: %s", policy_file, reason);
      return false;
    }
  }
  exec_ = std::make_unique<StackExecutive>(kTaskTable, kExecConfig, clock_);
  stack_->diag.exec_status = &exec_->status();
  stack_->start = clock_.now();
  return true;
}

void SilBoard::push_imu(const msg::ImuSample& m) {
  auto& in = stack_->in;
  if (in.imu.push(m) != Status::kOk) ++in.imu_overflows;
  in.stamps.imu = m.stamp;
  in.stamps.imu_seen = true;
}

void SilBoard::set_pilot_velocity(const Vec3& v_world_m_s) {
  auto& p = stack_->in.pilot;
  p.edit().vel_world_m_s = v_world_m_s;
  p.publish(clock_.now());
}

void SilBoard::set_pilot(const msg::PilotCommand& c) { stack_->in.pilot.publish(c, clock_.now()); }

void SilBoard::pilot_heard() {
  stack_->in.stamps.pilot = clock_.now();
  stack_->in.stamps.pilot_seen = true;
}

void SilBoard::publish_scan(TimeNs start, DurationNs duration) {
  auto& raw = stack_->in.raw_scan;
  raw.edit().start = start;
  raw.edit().duration = duration;
  raw.publish(start);
  exec_->notify_scan();
}

SilBoard::MajorFrameMs SilBoard::poll_major_ms() {
  const std::uint64_t majors = exec_->status().major_frames;
  const auto t0 = std::chrono::steady_clock::now();
  const TimeNs c0 = clock_.now();
  exec_->poll(*stack_);
  MajorFrameMs out;
  if (exec_->status().major_frames == majors) return out;
  out.ran = true;
  out.clock_ms = (clock_.now() - c0).to_ms();
  out.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace aware::board
