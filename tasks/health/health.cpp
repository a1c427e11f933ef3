#include "tasks/health/health.hpp"

namespace aware::tasks {
namespace {

bool stale(bool seen, TimeNs last, TimeNs start, TimeNs now, DurationNs timeout) {
  const TimeNs ref = seen ? last : start;
  return now - ref > timeout;
}

}  // namespace

Status health_step(const HealthConfig& cfg, const InputStamps& in, Mode exec_mode, TimeNs start, TimeNs now,
                   HealthTopic* out) {
  if (out == nullptr) return Status::kInvalidArgument;
  std::uint32_t flags = 0;
  if (stale(in.imu_seen, in.imu, start, now, cfg.imu_timeout)) flags |= kImuStale;
  if (stale(in.scan_seen, in.scan, start, now, cfg.scan_timeout)) flags |= kScanStale;
  if (stale(in.scan_seen, in.scan, start, now, cfg.scan_land_after)) flags |= kScanLostLong;
  if (stale(in.pilot_seen, in.pilot, start, now, cfg.pilot_timeout)) flags |= kPilotStale;
  if (in.odometry_recovering) flags |= kOdometryRecovering;
  if (exec_mode == Mode::kSafe) flags |= kExecSafeMode;
  if (exec_mode == Mode::kSkipOptional || exec_mode == Mode::kReuseOutputs) flags |= kExecDegraded;

  // Most severe condition wins. Without IMU or with LiDAR gone for long, the position estimate
  // cannot be trusted to hold, so the only safe choice is a slow descent.
  SafeAction action = SafeAction::kNone;
  if ((flags & (kScanStale | kPilotStale | kExecSafeMode | kOdometryRecovering)) != 0) action = SafeAction::kHoldPosition;
  if ((flags & (kImuStale | kScanLostLong)) != 0) action = SafeAction::kLand;

  if (action != out->action) ++out->action_changes;
  out->action = action;
  out->flags = flags;
  out->exec_mode = exec_mode;
  return action == SafeAction::kNone ? Status::kOk : Status::kDegraded;
}

}  // namespace aware::tasks
