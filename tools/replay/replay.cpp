#include "tools/replay/replay.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>

#include "board/common/options.hpp"
#include "board/sil/sil_board.hpp"
#include "tools/eval/trajectory_eval.hpp"
#include "board/record/mcap.hpp"
#include "board/record/json.hpp"
#include "board/record/recorder.hpp"
#include "tools/sil/trace.hpp"
#include "tools/sim/world.hpp"

namespace aware::replay {
namespace {

using record::json::Value;

double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1))];
}

enum class Topic { kOther, kImu, kLidar, kPilot, kHeard, kTick, kFault, kTruth, kOutput };

class Replayer {
 public:
  explicit Replayer(const ReplayConfig& c) : cfg_(c), board_(false) {}
  bool on_message(const mcap::Message& m);
  void on_channel(const mcap::Channel& c);
  void on_metadata(const std::string& name, const mcap::KeyValues& kv) {
    if (name == "aware.config") {
      config_kv_ = kv;
      have_config_ = true;
    }
  }
  void on_attachment(const mcap::Attachment& a) { attachments_[a.name] = a.data; }
  int finish(const mcap::ReadReport& report, std::string* error);
  const std::string& fatal() const { return fatal_; }

 private:
  bool start();
  bool decode(const mcap::Message& m, Value* v);
  void tick(std::int64_t t_ns);
  void compare(int kind);
  void truth(const mcap::Message& m);

  const ReplayConfig& cfg_;
  board::SilBoard board_;
  std::map<std::uint16_t, std::pair<Topic, int>> channels_;  // id -> topic, output kind
  mcap::KeyValues config_kv_;
  bool have_config_ = false, started_ = false, method_changed_ = false, policy_changed_ = false;
  bool synth_ticks_ = false;
  std::int64_t next_tick_ns_ = 0;
  record::RecordConfig rc_;
  std::map<std::string, std::string> attachments_;
  std::string fatal_;
  // The comparison: each side's outputs in order, per kind.
  std::deque<std::string> replayed_[record::kOutputKinds], recorded_[record::kOutputKinds];
  record::OutputCursor cursor_{};
  std::uint64_t compared_ = 0, differ_ = 0;
  std::string first_difference_;
  std::uint64_t imu_ = 0, scans_ = 0, scans_rejected_ = 0, pilot_ = 0, ticks_ = 0, faults_ = 0, bad_messages_ = 0;
  std::int64_t first_ns_ = -1, last_ns_ = 0;
  std::vector<double> frame_ms_, wall_frame_ms_;
  eval::Trajectory gt_, est_;
  Eigen::Isometry3d T_WL_ = Eigen::Isometry3d::Identity();
  std::ofstream trace_, landscape_;
  double cpu0_ = cpu_s();
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

void Replayer::on_channel(const mcap::Channel& c) {
  Topic t = Topic::kOther;
  int kind = -1;
  if (c.topic == record::kImu) t = Topic::kImu;
  if (c.topic == record::kLidar) t = Topic::kLidar;
  if (c.topic == record::kPilotCommand) t = Topic::kPilot;
  if (c.topic == record::kPilotHeard) t = Topic::kHeard;
  if (c.topic == record::kTick) t = Topic::kTick;
  if (c.topic == record::kFault) t = Topic::kFault;
  if (c.topic == record::kTruth) t = Topic::kTruth;
  for (int k = 0; k < record::kOutputKinds; ++k) {
    if (c.topic == record::kOutputTopics[k]) {
      t = Topic::kOutput;
      kind = k;
    }
  }
  if (c.message_encoding != "json") t = Topic::kOther;
  channels_[c.id] = {t, kind};
}

bool Replayer::start() {
  std::string why;
  if (!have_config_) {
    fatal_ = "not an aware recording: no aware.config metadata before its first message";
    return false;
  }
  if (!record::decode_config(config_kv_, &rc_, &why)) {
    fatal_ = why;
    return false;
  }
  board::StackConfig sc;
  const models::LidarModel* sensor = models::sensor_by_name(rc_.sensor.c_str());
  if (sensor == nullptr) {
    fatal_ = "the recording's sensor '" + rc_.sensor + "' is not one this build knows";
    return false;
  }
  sc.sensor = *sensor;
  sc.mount = rc_.mount;
  sc.observability = rc_.observability;
  if (rc_.method.empty() && cfg_.method.empty()) {
    fatal_ = "the recording (board " + rc_.board + ") does not say which method the executive flew: pass --method METHOD";
    return false;
  }
  const std::string method = cfg_.method.empty() ? rc_.method : cfg_.method;
  method_changed_ = !rc_.method.empty() && method != rc_.method;
  char w[512] = "";
  if (!board::configure_method(method.c_str(), &sc, w, sizeof w)) {
    fatal_ = w;
    return false;
  }
  std::string policy;
  if (board::method_uses_policy(method.c_str())) {
    if (!cfg_.policy_file.empty()) {
      policy = cfg_.policy_file;
      policy_changed_ = true;
    } else {
      const auto it = attachments_.find(rc_.policy_name);
      if (rc_.policy_name.empty() && rc_.board == "rig" && std::filesystem::exists(board::kDefaultPolicyFile)) {
        policy = board::kDefaultPolicyFile;
        policy_changed_ = true;
      } else if (rc_.policy_name.empty() || it == attachments_.end()) {
        fatal_ = "method " + method + " needs a policy and the recording has none attached (pass --policy FILE)";
        return false;
      } else {
        policy = cfg_.out_dir + "/" + std::filesystem::path(rc_.policy_name).filename().string();
        std::ofstream f(policy, std::ios::binary);
        f << it->second;
        if (!f) {
          fatal_ = policy + ": cannot write the recorded policy";
          return false;
        }
      }
    }
  }
  board_.set_time(TimeNs(rc_.start_ns));  // the executive's minor frames count from the board's start
  if (!board_.init(sc, policy.empty() ? nullptr : policy.c_str(), nullptr, w, sizeof w)) {
    fatal_ = w;
    return false;
  }
  if (rc_.has_world_lio) {
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = rc_.world_lio[3 * r + c];
    T_WL_ = sim::iso(R, Eigen::Vector3d(rc_.world_lio[9], rc_.world_lio[10], rc_.world_lio[11]));
  }
  // The rig's recording has no board ticks: the board is ticked every minor frame of its log time.
  synth_ticks_ = rc_.board == "rig";
  next_tick_ns_ = rc_.start_ns;
  trace_.open(cfg_.out_dir + "/trace.csv");
  landscape_.open(cfg_.out_dir + "/landscape.csv");
  sil::write_trace_headers(trace_, landscape_);
  std::fprintf(stderr, "aware replay: %s board, %s, %s LiDAR, recorded with --clock %s%s\n", rc_.board.c_str(),
               method.c_str(), rc_.sensor.c_str(), rc_.clock.c_str(),
               method_changed_ || policy_changed_ ? " (replayed with another method or policy)" : "");
  started_ = true;
  return true;
}

bool Replayer::decode(const mcap::Message& m, Value* v) {
  std::string why;
  if (record::json::parse(reinterpret_cast<const char*>(m.data), m.size, v, &why)) return true;
  ++bad_messages_;
  return false;
}

void Replayer::compare(int k) {
  while (!replayed_[k].empty() && !recorded_[k].empty()) {
    ++compared_;
    if (replayed_[k].front() != recorded_[k].front()) {
      if (differ_ == 0) {
        char b[160];
        std::snprintf(b, sizeof b, "%s, message %llu of the replay", record::kOutputTopics[k],
                      static_cast<unsigned long long>(compared_));
        first_difference_ = b;
      }
      ++differ_;
    }
    replayed_[k].pop_front();
    recorded_[k].pop_front();
  }
}

void Replayer::tick(std::int64_t t_ns) {
  board_.set_time(TimeNs(t_ns));
  const board::SilBoard::MajorFrameMs ms = board_.poll_major_ms();
  ++ticks_;
  if (ms.ran) {
    frame_ms_.push_back(ms.clock_ms);
    wall_frame_ms_.push_back(ms.wall_ms);
  }
  record::collect_outputs(board_.stack(), board_.exec().status().major_frames, &cursor_,
                          [&](record::OutputKind k, const std::string& json) {
                            replayed_[static_cast<int>(k)].push_back(json);
                            compare(static_cast<int>(k));
                          });
}

void Replayer::truth(const mcap::Message& m) {
  record::TruthSample t;
  if (!record::decode_truth(reinterpret_cast<const char*>(m.data), m.size, &t)) {
    ++bad_messages_;
    return;
  }
  const auto& o = board_.stack().topics.odometry.get();
  // The estimate of the scan that ended then (a rig's recording may be a frame ahead of the stack).
  if (!o.valid || std::fabs(o.stamp.to_s() - t.t_s) > 0.005) return;
  const sim::StampedPose g{t.t_s, Eigen::Vector3d(t.p_world_m[0], t.p_world_m[1], t.p_world_m[2]),
                           Eigen::Quaterniond(t.q_world_body[3], t.q_world_body[0], t.q_world_body[1], t.q_world_body[2])};
  const Eigen::Isometry3d T_W_est = T_WL_ * sim::iso(o.R_world_body, o.p_world_m);
  gt_.push_back(g);
  est_.push_back({t.t_s, T_W_est.translation(), Eigen::Quaterniond(T_W_est.linear())});
  sil::write_trace_rows(trace_, landscape_, board_.stack(), t.t_s, sim::yaw_of(g.q_world_body.toRotationMatrix()),
                        t.yaw_rate_rad_s, t.clearance_m);
}

bool Replayer::on_message(const mcap::Message& m) {
  const auto it = channels_.find(m.channel_id);
  if (it == channels_.end()) return true;
  const Topic topic = it->second.first;
  if (topic == Topic::kOther) return true;
  if (!started_ && !start()) return false;
  if (first_ns_ < 0) first_ns_ = static_cast<std::int64_t>(m.log_time_ns);
  if (synth_ticks_) {
    for (; next_tick_ns_ <= static_cast<std::int64_t>(m.log_time_ns); next_tick_ns_ += board::kExecConfig.minor_period.ns) {
      tick(next_tick_ns_);
    }
  }
  last_ns_ = std::max<std::int64_t>(last_ns_, static_cast<std::int64_t>(m.log_time_ns));
  if (topic == Topic::kOutput) {
    const int k = it->second.second;
    recorded_[k].emplace_back(reinterpret_cast<const char*>(m.data), m.size);
    compare(k);
    return true;
  }
  if (topic == Topic::kTruth) {
    truth(m);
    return true;
  }
  Value v;
  if (!decode(m, &v)) return true;
  switch (topic) {
    case Topic::kImu: {
      msg::ImuSample x;
      double g[3], a[3];
      if (!v.vec3("gyro_rad_s", g) || !v.vec3("accel_m_s2", a)) {
        ++bad_messages_;
        return true;
      }
      x.stamp = TimeNs(v.int_or("stamp_ns", 0));
      x.gyro_rad_s = Vec3(g[0], g[1], g[2]);
      x.accel_m_s2 = Vec3(a[0], a[1], a[2]);
      board_.push_imu(x);
      ++imu_;
      return true;
    }
    case Topic::kPilot: {
      double p[3];
      if (!v.vec3("vel_world_m_s", p)) {
        ++bad_messages_;
        return true;
      }
      board_.set_pilot({Vec3(p[0], p[1], p[2]), v.number_or("yaw_rate_rad_s", 0.0)});
      ++pilot_;
      return true;
    }
    case Topic::kHeard:
      board_.pilot_heard();
      return true;
    case Topic::kTick:
      tick(v.int_or("t_ns", 0));
      return true;
    case Topic::kLidar: {
      const Value* data = v.get("data");
      std::string bytes;
      auto& raw = board_.scan_buffer();
      raw.points.clear();
      if (data == nullptr || data->kind != Value::Kind::kString || v.int_or("point_stride", 0) != 16 ||
          !record::json::unbase64(data->text, &bytes) || bytes.size() % 16 != 0 ||
          bytes.size() / 16 > raw.points.capacity()) {
        ++scans_rejected_;
        return true;
      }
      for (std::size_t i = 0; i < bytes.size(); i += 16) {
        tasks::TimedPoint q;
        std::memcpy(&q, bytes.data() + i, sizeof q);
        (void)raw.points.push_back(q);
      }
      board_.set_time(TimeNs(v.int_or("board_time_ns", 0)));
      board_.publish_scan(TimeNs(v.int_or("start_ns", 0)), DurationNs(v.int_or("duration_ns", 100000000)));
      ++scans_;
      return true;
    }
    case Topic::kFault: {
      const Value* kind = v.get("kind");
      const std::string k = kind != nullptr ? kind->text : "";
      ++faults_;
      if (k == "clock_jump") board_.clock().jump(DurationNs(v.int_or("duration_ns", 0)));
      if (k == "stall") board_.clock().stall_once(DurationNs(v.int_or("duration_ns", 0)));
      if (k == "lio_kick") {
        double dp[3], dv[3];
        if (v.vec3("dp_world_m", dp) && v.vec3("dv_world_m_s", dv))
          board_.kick_odometry(Vec3(dp[0], dp[1], dp[2]), Vec3(dv[0], dv[1], dv[2]), v.number_or("dyaw_rad", 0.0));
      }
      return true;
    }
    default:
      return true;
  }
}

int Replayer::finish(const mcap::ReadReport& report, std::string* error) {
  if (!started_) {
    *error = cfg_.file + ": " + (fatal_.empty() ? "the recording holds no inputs to replay" : fatal_);
    return 2;
  }
  trace_.close();
  landscape_.close();
  std::uint64_t missing = 0;
  for (int k = 0; k < record::kOutputKinds; ++k) missing += replayed_[k].size() + recorded_[k].size();
  const double cpu = cpu_s() - cpu0_;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  const double sim_s = first_ns_ >= 0 ? 1e-9 * static_cast<double>(last_ns_ - first_ns_) : 0.0;
  eval::ApeStats a;
  std::string why;
  const bool have_truth = !gt_.empty();
  const bool ape_ok = have_truth && eval::ape(est_, gt_, true, &a, &why);
  if (have_truth && (!sim::write_tum(cfg_.out_dir + "/gt.tum", gt_, error) ||
                     !sim::write_tum(cfg_.out_dir + "/est.tum", est_, error))) {
    return 2;
  }
  const auto& st = board_.stack();
  const auto& es = board_.exec().status();
  const bool same_stack = !method_changed_ && !policy_changed_;
  const bool must_match = same_stack && rc_.clock == "sim";
  std::ofstream m(cfg_.out_dir + "/metrics.json");
  std::string scene = "recording", seed = "0";  // as the flight had them, for aware plot
  for (const auto& [k, v] : rc_.extra) {
    if (k == "scene") scene = v;
    if (k == "seed" && !v.empty() && v.find_first_not_of("0123456789") == std::string::npos) seed = v;
  }
  m << "{\"recording\": " << record::json::quoted(cfg_.file) << ", \"scene\": " << record::json::quoted(scene)
    << ", \"seed\": " << seed << ", \"board\": " << record::json::quoted(rc_.board)
    << ", \"method\": " << record::json::quoted(cfg_.method.empty() ? rc_.method : cfg_.method)
    << ", \"recorded_clock\": " << record::json::quoted(rc_.clock)
    << ", \"recording_complete\": " << (report.complete ? "true" : "false")
    << ", \"recording_truncated\": " << (report.truncated ? "true" : "false")
    << ", \"recording_problem\": " << record::json::quoted(report.problem) << ", \"recording_bytes\": " << report.file_bytes
    << ", \"recording_chunks\": " << report.chunks << ", \"recording_messages\": " << report.messages
    << ", \"imu_samples\": " << imu_ << ", \"scans\": " << scans_ << ", \"scans_rejected\": " << scans_rejected_
    << ", \"pilot_commands\": " << pilot_ << ", \"ticks\": " << ticks_ << ", \"faults\": " << faults_
    << ", \"bad_messages\": " << bad_messages_ << ", \"replay_outputs_compared\": " << compared_
    << ", \"replay_outputs_differ\": " << differ_ << ", \"replay_outputs_unmatched\": " << missing
    << ", \"replay_first_difference\": " << record::json::quoted(first_difference_)
    << ", \"replay_expected_identical\": " << (must_match ? "true" : "false") << ", \"replayed_s\": " << jnum(sim_s)
    << ", \"replay_cpu_s\": " << jnum(cpu) << ", \"replay_wall_s\": " << jnum(wall)
    << ", \"replay_speed\": " << jnum(cpu > 0.0 ? sim_s / cpu : NAN)
    << ", \"ape_rmse_m\": " << jnum(ape_ok ? a.rmse_m : NAN) << ", \"ape_max_m\": " << jnum(ape_ok ? a.max_m : NAN)
    << ", \"path_length_m\": " << jnum(ape_ok ? a.path_length_m : NAN)
    << ", \"diverged\": " << (st.tasks.lio.status().phase == tasks::LioPhase::kDiverged ? "true" : "false")
    << ", \"lio_resets\": " << st.tasks.lio.status().resets << ", \"lio_divergences\": " << st.tasks.lio.status().divergences
    << ", \"imu_rejected\": " << tasks::imu_rejected(st.tasks.ingest.stats())
    << ", \"imu_spikes\": " << st.tasks.ingest.stats().imu_spikes
    << ", \"frames\": " << frame_ms_.size() << ", \"deadline_misses\": " << es.deadline_misses
    << ", \"wall_frame_ms_p50\": " << jnum(pct(wall_frame_ms_, 0.5))
    << ", \"wall_frame_ms_p99\": " << jnum(pct(wall_frame_ms_, 0.99)) << "}\n";
  std::fprintf(stderr,
               "aware replay: %.1f s replayed in %.1f s of CPU (%.1fx); %llu outputs compared, %llu differ, %llu "
               "unmatched%s%s\n",
               sim_s, cpu, cpu > 0.0 ? sim_s / cpu : 0.0, static_cast<unsigned long long>(compared_),
               static_cast<unsigned long long>(differ_), static_cast<unsigned long long>(missing),
               first_difference_.empty() ? "" : "; first at ", first_difference_.c_str());
  if (!report.complete) {
    std::fprintf(stderr, "aware replay: %s: %s; replayed what it holds up to byte %llu of %llu\n", cfg_.file.c_str(),
                 report.problem.c_str(), static_cast<unsigned long long>(report.read_bytes),
                 static_cast<unsigned long long>(report.file_bytes));
  }
  // A truncated recording ends in the middle of a tick's outputs: only what both sides have counts.
  if (must_match && (differ_ > 0 || (report.complete && missing > 0))) {
    *error = "the replay's outputs differ from the recording's (a --clock sim recording replays bit for bit)";
    return 1;
  }
  return 0;
}

}  // namespace

const char* replay_usage() {
  return "usage: aware replay FILE.mcap --out DIR [--method METHOD] [--policy FILE]\n"
         "  Feeds a recording's inputs (IMU, LiDAR, pilot, the board's ticks and faults) into the onboard\n"
         "  stack, configured as recorded (method, sensor, mount, the attached policy), as fast as the CPU\n"
         "  allows, and writes DIR/metrics.json, trace.csv, landscape.csv and, where the recording has the\n"
         "  simulator's truth, gt.tum and est.tum. Every output (setpoints, odometry, status) is compared\n"
         "  with the recorded one: a --clock sim recording replays bit for bit (exit status 1 if not).\n"
         "  A truncated recording replays up to its last complete chunk.\n"
         "  --method / --policy: replay the same inputs through another method or policy (open loop).\n";
}

bool parse_replay_args(const std::vector<std::string>& args, ReplayConfig* cfg, std::string* error, bool* help) {
  *help = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      *help = true;
      return true;
    }
    if (a.rfind("--", 0) != 0) {
      if (!cfg->file.empty()) {
        *error = "one recording at a time ('" + a + "' after '" + cfg->file + "')";
        return false;
      }
      cfg->file = a;
    } else if (i + 1 >= args.size()) {
      *error = "unknown or incomplete option '" + a + "'";
      return false;
    } else if (a == "--out") {
      cfg->out_dir = args[++i];
    } else if (a == "--method") {
      cfg->method = args[++i];
    } else if (a == "--policy") {
      cfg->policy_file = args[++i];
    } else {
      *error = "unknown option '" + a + "'";
      return false;
    }
  }
  if (cfg->file.empty()) return (*error = "a recording FILE.mcap is required", false);
  if (cfg->out_dir.empty()) return (*error = "--out DIR is required", false);
  return true;
}

int run_replay(const ReplayConfig& cfg, std::string* error) {
  std::error_code ec;
  std::filesystem::create_directories(cfg.out_dir, ec);
  if (ec || !std::filesystem::is_directory(cfg.out_dir)) {
    *error = cfg.out_dir + ": cannot create the output directory";
    return 2;
  }
  Replayer r(cfg);
  mcap::ReadHandlers h;
  h.channel = [&](const mcap::Channel& c) { r.on_channel(c); };
  h.metadata = [&](const std::string& n, const mcap::KeyValues& kv) { r.on_metadata(n, kv); };
  h.attachment = [&](const mcap::Attachment& a) { r.on_attachment(a); };
  h.message = [&](const mcap::Message& m) { return r.on_message(m); };
  mcap::ReadReport report;
  if (!mcap::read_file(cfg.file, h, &report, error)) return 2;
  if (!r.fatal().empty()) {
    *error = cfg.file + ": " + r.fatal();
    return 2;
  }
  return r.finish(report, error);
}

}  // namespace aware::replay
