// Flight recordings in MCAP (board/record/mcap.hpp): what went into the onboard stack (IMU samples, LiDAR scans,
// pilot commands, the board's minor-frame ticks and injected faults, in the order the board saw
// them) and what came out (setpoints, odometry at scan and IMU rate, status, timing), as JSON
// channels with JSON schemas that Foxglove shows, plus the stack's configuration (metadata
// "aware.config") and the policy file it flew (attachment). `aware replay` feeds the inputs back.
#pragma once

#include <cstdint>
#include <string>

#include "board/common/stack.hpp"
#include "board/record/mcap.hpp"

namespace aware::record {

// The topics. Inputs first: a replay reads these and nothing else.
inline constexpr const char* kImu = "/imu";
inline constexpr const char* kLidar = "/lidar/points";
inline constexpr const char* kPilotCommand = "/pilot/command";
inline constexpr const char* kPilotHeard = "/pilot/heard";
inline constexpr const char* kTick = "/board/tick";
inline constexpr const char* kFault = "/board/fault";
inline constexpr const char* kSetpoint = "/aware/setpoint";
inline constexpr const char* kOdometry = "/aware/odometry";
inline constexpr const char* kPose = "/aware/pose";
inline constexpr const char* kImuOdometry = "/aware/imu_odometry";
inline constexpr const char* kStatus = "/aware/status";
inline constexpr const char* kTiming = "/aware/timing";
inline constexpr const char* kTruth = "/truth/pose";

// What a replay needs to build the same stack, and where the recording came from.
struct RecordConfig {
  std::string board = "sil";  // sil (aware sim), hil, fc
  std::string method = "static:500";
  std::string sensor = "avia";
  models::SensorMount mount{};
  tasks::ObservabilityConfig observability{};  // the score's tunables (aware sim --obs-guide, --obs)
  std::string clock = "sim";  // sim: the flight is a function of its inputs; a replay reproduces it bit for bit
  std::string policy_name;    // the attachment's name, "" without a policy
  std::int64_t start_ns = 0;  // the board's clock when its executive started (its minor frames count from it)
  // The simulator's world from the LIO's frame (sim only): est.tum is written in the world frame.
  bool has_world_lio = false;
  double world_lio[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};  // rotation row-major, then translation (m)
  mcap::KeyValues extra;      // scene, seed, realism, ...: recorded, not needed to replay
};
// The simulator's world frame from the LIO's (rotation and translation as RecordConfig::world_lio keeps them).
template <class Isometry>
void set_world_from_lio(RecordConfig* c, const Isometry& T_world_lio) {
  c->has_world_lio = true;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) c->world_lio[3 * r + k] = T_world_lio.linear()(r, k);
    c->world_lio[9 + r] = T_world_lio.translation()[r];
  }
}
mcap::KeyValues encode_config(const RecordConfig& c);
bool decode_config(const mcap::KeyValues& kv, RecordConfig* c, std::string* why);

// The outputs' messages, shared by the recorder and the replay's comparison.
std::string encode_setpoint(const msg::Setpoint& s);
std::string encode_odometry(const msg::Odometry& o);
std::string encode_pose(const msg::Odometry& o);  // foxglove.PoseInFrame
std::string encode_imu_odometry(const msg::ImuOdometry& o);
// The status as a plain copy: the boards' recorder queues it from the cycle and encodes it later.
struct StatusSnapshot {
  msg::SafeAction action = msg::SafeAction::kNone;
  std::uint32_t health_flags = 0;
  Mode exec_mode = Mode::kNominal;
  msg::HoldReason hold_reason = msg::HoldReason::kNone;
  bool push_refused = false;
  std::uint8_t lio_phase = 0;
  double lio_matched_frac = 0.0, lambda_obs = 0.0;
  int lio_degenerate_dirs = 0;
  std::uint64_t lio_resets = 0, lio_divergences = 0, major_frames = 0, deadline_misses = 0, safe_mode_entries = 0;
};
StatusSnapshot status_of(const board::Stack& s);
std::string encode_status(const StatusSnapshot& s);

// After each board poll: the outputs published since the last call, each once.
struct OutputCursor {
  std::uint64_t setpoint = 0, odometry = 0, imu_odometry = 0, majors = 0;
};
enum class OutputKind { kSetpointMsg, kOdometryMsg, kPoseMsg, kImuOdometryMsg, kStatusMsg };
inline constexpr int kOutputKinds = 5;
inline constexpr const char* kOutputTopics[kOutputKinds] = {kSetpoint, kOdometry, kPose, kImuOdometry, kStatus};
template <class Emit>
void collect_outputs(const board::Stack& s, std::uint64_t major_frames, OutputCursor* c, Emit&& emit) {
  const auto& t = s.topics;
  if (t.setpoint.seq() != c->setpoint && t.setpoint.get().valid) emit(OutputKind::kSetpointMsg, encode_setpoint(t.setpoint.get()));
  c->setpoint = t.setpoint.seq();
  if (t.odometry.seq() != c->odometry) {
    emit(OutputKind::kOdometryMsg, encode_odometry(t.odometry.get()));
    emit(OutputKind::kPoseMsg, encode_pose(t.odometry.get()));
  }
  c->odometry = t.odometry.seq();
  if (t.imu_odometry.seq() != c->imu_odometry && t.imu_odometry.get().valid)
    emit(OutputKind::kImuOdometryMsg, encode_imu_odometry(t.imu_odometry.get()));
  c->imu_odometry = t.imu_odometry.seq();
  if (major_frames != c->majors) emit(OutputKind::kStatusMsg, encode_status(status_of(s)));
  c->majors = major_frames;
}

// The ground truth a simulator knows at a scan's end (aware sim): the replay's gt.tum and trace.csv.
struct TruthSample {
  double t_s = 0.0;
  double p_world_m[3] = {0, 0, 0};
  double q_world_body[4] = {0, 0, 0, 1};  // x y z w
  double yaw_rate_rad_s = 0.0, clearance_m = 0.0;
};
std::string encode_truth(const TruthSample& t);
bool decode_truth(const char* json, std::size_t n, TruthSample* t);

class Recorder {
 public:
  // The policy file's bytes go in as an attachment (policy_bytes nullptr: none).
  bool open(const std::string& path, const RecordConfig& cfg, const std::string* policy_bytes, std::string* error);
  bool is_open() const { return w_.is_open(); }

  // Inputs, in the order the board sees them; log time = the board's clock.
  void imu(const msg::ImuSample& m, TimeNs board_now);
  void pilot_command(const msg::PilotCommand& p, TimeNs board_now);
  void pilot_heard(TimeNs board_now);
  void tick(TimeNs t);  // the board's clock set to t, then one executive poll
  // The board's clock set to board_now, then the scan published.
  void scan(TimeNs start, DurationNs duration, const tasks::TimedPoint* points, std::size_t n, TimeNs board_now);
  void scan(const board::RawScanMsg& raw, TimeNs board_now) {
    scan(raw.start, raw.duration, raw.points.begin(), raw.points.size(), board_now);
  }
  void clock_jump(TimeNs board_now, DurationNs d);
  void stall(TimeNs board_now, DurationNs d);
  void lio_kick(TimeNs board_now, const Vec3& dp_world_m, const Vec3& dv_world_m_s, double dyaw_rad);
  // Outputs after a poll; the major frame's length on the board's clock and the wall when one ran.
  void outputs(const board::Stack& s, std::uint64_t major_frames, TimeNs board_now, bool major_ran, double clock_ms,
               double wall_ms);
  // The same, one by one (the boards' queue, board/record/record_queue.hpp).
  void output(OutputKind k, const std::string& json, TimeNs board_now) { put(out_[static_cast<int>(k)], board_now, json); }
  void timing(double clock_ms, double wall_ms, TimeNs board_now);
  void truth(const TruthSample& t, TimeNs board_now);
  bool close(std::string* error);

  std::uint64_t bytes() const { return w_.bytes(); }
  std::uint64_t messages() const { return w_.messages(); }

 private:
  std::uint16_t channel(const char* topic, const char* schema_name, const char* schema);
  void put(std::uint16_t ch, TimeNs t, const std::string& json);
  mcap::Writer w_;
  std::uint16_t imu_ = 0, lidar_ = 0, pilot_ = 0, heard_ = 0, tick_ = 0, fault_ = 0, timing_ = 0, truth_ = 0;
  std::uint16_t out_[kOutputKinds] = {};
  OutputCursor cursor_{};
  bool failed_ = false;
};

}  // namespace aware::record
