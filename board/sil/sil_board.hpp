// The SIL board: the onboard stack and its executive on a lockstep clock that a simulator sets.
// It is the board's whole surface toward the simulated world: IMU samples, pilot commands and
// raw scans go in through the stack's input topics, setpoints and the estimate come out, and the
// world (tools/sil, tools/sim) drives it. board/ never includes tools/: the dependency runs from
// tools to board only.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>

#include "board/common/stack.hpp"
#include "hal/linux/static_memory.hpp"

namespace aware::board {

// Lockstep time. The simulator sets the time at every tick; with real compute, now() moves on with
// real time while the executive runs, so task timings and deadlines are real. Without it compute
// takes no time: the flight is the same on any machine and under a sanitizer (which runs the stack
// 10x slower and would miss every deadline). Faults shift the time (a jump) or stall it once (an
// overrun) in both.
class SilClock final : public Clock {
 public:
  explicit SilClock(bool real_compute) : real_compute_(real_compute) {}
  TimeNs now() const override;
  Status sleep_until(TimeNs) override { return Status::kOk; }
  void set(TimeNs sim);
  void jump(DurationNs d) { offset_ = offset_ + d; }
  void stall_once(DurationNs d) {
    stall_ = d;
    stall_armed_ = true;
  }

 private:
  bool real_compute_;
  TimeNs sim_{};
  std::chrono::steady_clock::time_point mark_ = std::chrono::steady_clock::now();
  mutable DurationNs offset_{};
  mutable bool stall_armed_ = false;
  DurationNs stall_{};
};

class SilBoard {
 public:
  explicit SilBoard(bool real_compute) : clock_(real_compute) {}

  // Maps the stack (huge pages where the kernel has them), configures it, loads the policy file
  // (nullptr: none) or wires the trainer's actions, and starts the executive. False with *why.
  bool init(const StackConfig& sc, const char* policy_file, const tasks::ActionSource* actions, char* why,
            std::size_t why_len);

  SilClock& clock() { return clock_; }
  void set_time(TimeNs t) { clock_.set(t); }

  // Inputs.
  void push_imu(const msg::ImuSample& m);
  void set_pilot_velocity(const Vec3& v_world_m_s);
  void set_pilot(const msg::PilotCommand& c);  // velocity and yaw rate (a replay of a CAN pilot)
  void pilot_heard();  // the pilot's link delivered a command now
  RawScanMsg& scan_buffer() { return stack_->in.raw_scan.edit(); }
  void publish_scan(TimeNs start, DurationNs duration);  // the buffer's points; triggers a major frame

  // One executive poll and the length of the major frame it ran (ran false when none did): on the
  // board's clock (with the simulated clock only what it adds, stalls) and on the wall.
  struct MajorFrameMs {
    bool ran = false;
    double clock_ms = 0.0, wall_ms = 0.0;
  };
  MajorFrameMs poll_major_ms();

  const Stack& stack() const { return *stack_; }
  // Fault injection (aware sim --fault lio-kick): pushes the odometry's state away.
  void kick_odometry(const Vec3& dp_world_m, const Vec3& dv_world_m_s, double dyaw_rad) {
    stack_->tasks.lio.kick(dp_world_m, dv_world_m_s, dyaw_rad);
  }
  const StackExecutive& exec() const { return *exec_; }

 private:
  SilClock clock_;
  hal::StaticBox<Stack> stack_;
  std::unique_ptr<StackExecutive> exec_;  // made once in init()
};

}  // namespace aware::board
