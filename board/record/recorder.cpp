#include "board/record/recorder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "board/common/options.hpp"
#include "board/record/json.hpp"

namespace aware::record {
namespace {

// JSON Schema pieces (draft 2020-12 keywords Foxglove reads).
const std::string kNum = R"({"type":"number"})";
const std::string kInt = R"({"type":"integer"})";
const std::string kBool = R"({"type":"boolean"})";
const std::string kStr = R"({"type":"string"})";
const std::string kVec3 = R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})";
const std::string kQuat =
    R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}})";
const std::string kTime = R"({"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}})";

std::string object(const char* title, std::initializer_list<std::pair<const char*, std::string>> props) {
  std::string s = std::string(R"({"title":")") + title + R"(","type":"object","properties":{)";
  bool first = true;
  for (const auto& [k, v] : props) {
    s += (first ? "\"" : ",\"") + std::string(k) + "\":" + v;
    first = false;
  }
  return s + "}}";
}

const std::string kPoseSchema = object("pose", {{"position", kVec3}, {"orientation", kQuat}});
const std::string kPoseInFrame =
    object("foxglove.PoseInFrame", {{"timestamp", kTime}, {"frame_id", kStr}, {"pose", kPoseSchema}});

std::string point_cloud_schema() {
  const std::string field = object("foxglove.PackedElementField", {{"name", kStr}, {"offset", kInt}, {"type", kInt}});
  return object("foxglove.PointCloud",
                {{"timestamp", kTime},
                 {"frame_id", kStr},
                 {"pose", kPoseSchema},
                 {"point_stride", kInt},
                 {"fields", R"({"type":"array","items":)" + field + "}"},
                 {"data", R"({"type":"string","contentEncoding":"base64"})"},
                 {"start_ns", kInt},
                 {"duration_ns", kInt},
                 {"board_time_ns", kInt}});
}

std::string quat_json(const Mat3& R) {
  const Eigen::Quaterniond q(R);
  return "{\"x\":" + json::number(q.x()) + ",\"y\":" + json::number(q.y()) + ",\"z\":" + json::number(q.z()) +
         ",\"w\":" + json::number(q.w()) + "}";
}

// Row-major, as MAVLink and ROS carry covariances.
template <class M>
std::string matrix_json(const M& m) {
  std::string s = "[";
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      if (r + c > 0) s.push_back(',');
      s += json::number(m(r, c));
    }
  return s + "]";
}

std::string three(const double v[3]) {
  return json::number(v[0]) + "," + json::number(v[1]) + "," + json::number(v[2]);
}

bool parse_three(const std::string& s, double out[3]) {
  const char* p = s.c_str();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p || !std::isfinite(out[i])) return false;
    p = end;
    if (i < 2 && *p++ != ',') return false;
  }
  return *p == '\0';
}

}  // namespace

mcap::KeyValues encode_config(const RecordConfig& c) {
  mcap::KeyValues kv = {{"board", c.board},
                        {"method", c.method},
                        {"sensor", c.sensor},
                        {"mount.lidar_rpy_deg", three(c.mount.lidar_rpy_deg)},
                        {"mount.lidar_xyz_m", three(c.mount.lidar_xyz_m)},
                        {"mount.lidar_time_offset_s", json::number(c.mount.lidar_time_offset_s)},
                        {"mount.imu_rpy_deg", three(c.mount.imu_rpy_deg)},
                        {"mount.estimate_calibration", models::calibration_list(c.mount).c_str()},
                        {"obs_guide_ratio", json::number(c.observability.guide_ratio)},
                        {"clock", c.clock},
                        {"policy", c.policy_name},
                        {"start_ns", std::to_string(c.start_ns)}};
  auto at = std::find_if(kv.begin(), kv.end(), [](const auto& e) { return e.first == "obs_guide_ratio"; }) + 1;
  for (const auto& [key, value] : board::observability_items(c.observability)) {
    if (key != "guide_ratio") at = kv.emplace(at, "obs." + key, value) + 1;  // guide_ratio: obs_guide_ratio
  }
  if (c.has_world_lio) {
    std::string w;
    for (int i = 0; i < 12; ++i) {
      if (i > 0) w.push_back(',');
      w += json::number(c.world_lio[i]);
    }
    kv.emplace_back("world_from_lio", w);
  }
  kv.insert(kv.end(), c.extra.begin(), c.extra.end());
  return kv;
}

bool decode_config(const mcap::KeyValues& kv, RecordConfig* c, std::string* why) {
  *c = RecordConfig{};
  c->policy_name.clear();
  const auto get = [&](const char* k) -> const std::string* {
    for (const auto& [key, v] : kv)
      if (key == k) return &v;
    return nullptr;
  };
  const char* required[] = {"board", "method", "sensor", "mount.lidar_rpy_deg", "mount.lidar_xyz_m",
                            "mount.lidar_time_offset_s", "mount.imu_rpy_deg", "mount.estimate_calibration",
                            "obs_guide_ratio", "clock"};
  for (const char* k : required) {
    if (get(k) == nullptr) {
      *why = std::string("its aware.config metadata has no '") + k + "'";
      return false;
    }
  }
  c->board = *get("board");
  c->method = *get("method");
  c->sensor = *get("sensor");
  c->clock = *get("clock");
  if (const std::string* p = get("policy")) c->policy_name = *p;
  if (const std::string* p = get("start_ns")) c->start_ns = std::strtoll(p->c_str(), nullptr, 10);
  char w[256];
  if (!parse_three(*get("mount.lidar_rpy_deg"), c->mount.lidar_rpy_deg) ||
      !parse_three(*get("mount.lidar_xyz_m"), c->mount.lidar_xyz_m) ||
      !parse_three(*get("mount.imu_rpy_deg"), c->mount.imu_rpy_deg) ||
      !models::set_mount_key(&c->mount, "estimate_calibration", get("mount.estimate_calibration")->c_str(), w, sizeof w)) {
    *why = "its aware.config metadata has a malformed mount";
    return false;
  }
  char* end = nullptr;
  c->mount.lidar_time_offset_s = std::strtod(get("mount.lidar_time_offset_s")->c_str(), &end);
  c->observability.guide_ratio = std::strtod(get("obs_guide_ratio")->c_str(), &end);
  // The score's other options (recordings before them flew the defaults of their day: the
  // panorama's score before obs.lio_view_information was recorded).
  c->observability.lio_view_information = false;
  for (const auto& [key, v] : kv) {
    if (key.rfind("obs.", 0) != 0) continue;
    char w2[320];
    if (!board::parse_observability((key.substr(4) + "=" + v).c_str(), &c->observability, w2, sizeof w2)) {
      *why = std::string("its aware.config metadata: ") + w2;
      return false;
    }
  }
  for (const auto& [key, v] : kv) {  // what was recorded beside: scene, seed, realism, ...
    bool known = key == "world_from_lio" || key == "policy" || key == "start_ns" || key.rfind("obs.", 0) == 0;
    for (const char* k : required) known = known || key == k;
    if (!known) c->extra.emplace_back(key, v);
  }
  if (const std::string* wl = get("world_from_lio")) {
    const char* p = wl->c_str();
    for (int i = 0; i < 12; ++i) {
      c->world_lio[i] = std::strtod(p, &end);
      if (end == p) {
        *why = "its aware.config metadata has a malformed world_from_lio";
        return false;
      }
      p = *end == ',' ? end + 1 : end;
    }
    c->has_world_lio = true;
  }
  return true;
}

std::string encode_setpoint(const msg::Setpoint& s) {
  return json::Out()
      .stamp("timestamp", s.stamp.ns)
      .vec3("p_world_m", s.p_world_m.x(), s.p_world_m.y(), s.p_world_m.z())
      .vec3("v_world_m_s", s.v_world_m_s.x(), s.v_world_m_s.y(), s.v_world_m_s.z())
      .vec3("a_world_m_s2", s.a_world_m_s2.x(), s.a_world_m_s2.y(), s.a_world_m_s2.z())
      .vec3("jerk_world_m_s3", s.jerk_world_m_s3.x(), s.jerk_world_m_s3.y(), s.jerk_world_m_s3.z())
      .num("yaw_rad", s.yaw_rad)
      .num("yaw_rate_rad_s", s.yaw_rate_rad_s)
      .done();
}

std::string encode_odometry(const msg::Odometry& o) {
  return json::Out()
      .stamp("timestamp", o.stamp.ns)
      .vec3("p_world_m", o.p_world_m.x(), o.p_world_m.y(), o.p_world_m.z())
      .raw("q_world_body", quat_json(o.R_world_body))
      .vec3("v_world_m_s", o.v_world_m_s.x(), o.v_world_m_s.y(), o.v_world_m_s.z())
      .raw("pose_covariance", matrix_json(o.pose_covariance))
      .boolean("valid", o.valid)
      .boolean("recovering", o.recovering)
      .integer("reset_counter", o.reset_counter)
      .done();
}

std::string encode_pose(const msg::Odometry& o) {
  const std::string pose = "{\"position\":{\"x\":" + json::number(o.p_world_m.x()) + ",\"y\":" +
                           json::number(o.p_world_m.y()) + ",\"z\":" + json::number(o.p_world_m.z()) +
                           "},\"orientation\":" + quat_json(o.R_world_body) + "}";
  return json::Out().stamp("timestamp", o.stamp.ns).str("frame_id", "odom").raw("pose", pose).done();
}

std::string encode_imu_odometry(const msg::ImuOdometry& o) {
  return json::Out()
      .stamp("timestamp", o.stamp.ns)
      .stamp("scan_stamp", o.scan_stamp.ns)
      .vec3("p_world_m", o.p_world_m.x(), o.p_world_m.y(), o.p_world_m.z())
      .raw("q_world_body", quat_json(o.R_world_body))
      .vec3("v_world_m_s", o.v_world_m_s.x(), o.v_world_m_s.y(), o.v_world_m_s.z())
      .vec3("w_body_rad_s", o.w_body_rad_s.x(), o.w_body_rad_s.y(), o.w_body_rad_s.z())
      .raw("pose_covariance", matrix_json(o.pose_covariance))
      .raw("velocity_covariance", matrix_json(o.velocity_covariance))
      .integer("quality", o.quality)
      .integer("reset_counter", o.reset_counter)
      .done();
}

StatusSnapshot status_of(const board::Stack& s) {
  StatusSnapshot x;
  const auto& h = s.topics.health.get();
  const tasks::LioStatus& ls = s.tasks.lio.status();
  x.action = h.action;
  x.health_flags = h.flags;
  x.exec_mode = h.exec_mode;
  x.hold_reason = s.diag.hold_reason;
  x.push_refused = s.diag.push_refused;
  x.lio_phase = static_cast<std::uint8_t>(ls.phase);
  x.lio_matched_frac = ls.matched_frac;
  x.lio_degenerate_dirs = ls.degenerate_directions;
  x.lio_resets = ls.resets;
  x.lio_divergences = ls.divergences;
  x.lambda_obs = s.topics.weights.get().lambda_obs;
  if (const ExecStatus* es = s.diag.exec_status) {
    x.major_frames = es->major_frames;
    x.deadline_misses = es->deadline_misses;
    x.safe_mode_entries = es->safe_mode_entries;
  }
  return x;
}

std::string encode_status(const StatusSnapshot& s) {
  const auto i = [](std::uint64_t v) { return static_cast<std::int64_t>(v); };
  return json::Out()
      .str("safe_action", msg::to_string(s.action))
      .integer("health_flags", s.health_flags)
      .str("exec_mode", to_string(s.exec_mode))
      .str("hold_reason", msg::to_string(s.hold_reason))
      .boolean("push_refused", s.push_refused)
      .integer("lio_phase", s.lio_phase)
      .num("lio_matched_frac", s.lio_matched_frac)
      .integer("lio_degenerate_dirs", s.lio_degenerate_dirs)
      .integer("lio_resets", i(s.lio_resets))
      .integer("lio_divergences", i(s.lio_divergences))
      .num("lambda_obs", s.lambda_obs)
      .integer("major_frames", i(s.major_frames))
      .integer("deadline_misses", i(s.deadline_misses))
      .integer("safe_mode_entries", i(s.safe_mode_entries))
      .done();
}

std::string encode_truth(const TruthSample& t) {
  const std::int64_t ns = static_cast<std::int64_t>(std::llround(t.t_s * 1e9));
  const std::string pose = "{\"position\":{\"x\":" + json::number(t.p_world_m[0]) + ",\"y\":" +
                           json::number(t.p_world_m[1]) + ",\"z\":" + json::number(t.p_world_m[2]) +
                           "},\"orientation\":{\"x\":" + json::number(t.q_world_body[0]) + ",\"y\":" +
                           json::number(t.q_world_body[1]) + ",\"z\":" + json::number(t.q_world_body[2]) +
                           ",\"w\":" + json::number(t.q_world_body[3]) + "}}";
  return json::Out()
      .stamp("timestamp", ns)
      .str("frame_id", "world")
      .raw("pose", pose)
      .num("t_s", t.t_s)
      .num("yaw_rate_rad_s", t.yaw_rate_rad_s)
      .num("clearance_m", t.clearance_m)
      .done();
}

bool decode_truth(const char* text, std::size_t n, TruthSample* t) {
  json::Value v;
  std::string why;
  if (!json::parse(text, n, &v, &why)) return false;
  const json::Value* pose = v.get("pose");
  if (pose == nullptr || !pose->vec3("position", t->p_world_m)) return false;
  const json::Value* q = pose->get("orientation");
  if (q == nullptr) return false;
  const char* names[4] = {"x", "y", "z", "w"};
  for (int i = 0; i < 4; ++i) t->q_world_body[i] = q->number_or(names[i], NAN);
  t->t_s = v.number_or("t_s", NAN);
  t->yaw_rate_rad_s = v.number_or("yaw_rate_rad_s", NAN);
  t->clearance_m = v.number_or("clearance_m", NAN);
  return std::isfinite(t->t_s);
}

std::uint16_t Recorder::channel(const char* topic, const char* schema_name, const char* schema) {
  const std::uint16_t sid = w_.add_schema(schema_name, "jsonschema", schema);
  return w_.add_channel(sid, topic, "json");
}

bool Recorder::open(const std::string& path, const RecordConfig& cfg, const std::string* policy_bytes,
                    std::string* error) {
  if (!w_.open(path, mcap::Writer::Options{}, error)) return false;
  const std::string t_ns = kInt;
  imu_ = channel(kImu, "aware.ImuSample",
                 object("aware.ImuSample", {{"stamp_ns", t_ns}, {"gyro_rad_s", kVec3}, {"accel_m_s2", kVec3}}).c_str());
  lidar_ = channel(kLidar, "foxglove.PointCloud", point_cloud_schema().c_str());
  pilot_ = channel(kPilotCommand, "aware.PilotCommand",
                   object("aware.PilotCommand", {{"vel_world_m_s", kVec3}, {"yaw_rate_rad_s", kNum}}).c_str());
  heard_ = channel(kPilotHeard, "aware.PilotHeard", object("aware.PilotHeard", {{"t_ns", t_ns}}).c_str());
  tick_ = channel(kTick, "aware.Tick", object("aware.Tick", {{"t_ns", t_ns}}).c_str());
  fault_ = channel(kFault, "aware.Fault",
                   object("aware.Fault", {{"kind", kStr}, {"duration_ns", t_ns}, {"dp_world_m", kVec3},
                                          {"dv_world_m_s", kVec3}, {"dyaw_rad", kNum}})
                       .c_str());
  const std::string cov = R"({"type":"array","items":{"type":"number"}})";
  out_[0] = channel(kSetpoint, "aware.Setpoint",
                    object("aware.Setpoint", {{"timestamp", kTime}, {"p_world_m", kVec3}, {"v_world_m_s", kVec3},
                                              {"a_world_m_s2", kVec3}, {"jerk_world_m_s3", kVec3},
                                              {"yaw_rad", kNum}, {"yaw_rate_rad_s", kNum}})
                        .c_str());
  out_[1] = channel(kOdometry, "aware.Odometry",
                    object("aware.Odometry", {{"timestamp", kTime}, {"p_world_m", kVec3}, {"q_world_body", kQuat},
                                              {"v_world_m_s", kVec3}, {"pose_covariance", cov}, {"valid", kBool},
                                              {"recovering", kBool}, {"reset_counter", kInt}})
                        .c_str());
  out_[2] = channel(kPose, "foxglove.PoseInFrame", kPoseInFrame.c_str());
  out_[3] = channel(kImuOdometry, "aware.ImuOdometry",
                    object("aware.ImuOdometry",
                           {{"timestamp", kTime}, {"scan_stamp", kTime}, {"p_world_m", kVec3}, {"q_world_body", kQuat},
                            {"v_world_m_s", kVec3}, {"w_body_rad_s", kVec3}, {"pose_covariance", cov},
                            {"velocity_covariance", cov}, {"quality", kInt}, {"reset_counter", kInt}})
                        .c_str());
  out_[4] = channel(kStatus, "aware.Status",
                    object("aware.Status", {{"safe_action", kStr}, {"health_flags", kInt}, {"exec_mode", kStr},
                                            {"hold_reason", kStr}, {"push_refused", kBool}, {"lio_phase", kInt},
                                            {"lio_matched_frac", kNum}, {"lio_degenerate_dirs", kInt},
                                            {"lio_resets", kInt}, {"lio_divergences", kInt}, {"lambda_obs", kNum},
                                            {"major_frames", kInt}, {"deadline_misses", kInt},
                                            {"safe_mode_entries", kInt}})
                        .c_str());
  timing_ = channel(kTiming, "aware.Timing",
                    object("aware.Timing", {{"major_frame_ms", kNum}, {"major_frame_wall_ms", kNum}}).c_str());
  truth_ = channel(kTruth, "foxglove.PoseInFrame",
                   object("foxglove.PoseInFrame", {{"timestamp", kTime}, {"frame_id", kStr}, {"pose", kPoseSchema},
                                                   {"t_s", kNum}, {"yaw_rate_rad_s", kNum}, {"clearance_m", kNum}})
                       .c_str());
  bool ok = w_.add_metadata("aware.config", encode_config(cfg));
  if (ok && policy_bytes != nullptr) {
    ok = w_.add_attachment({0, 0, cfg.policy_name, "application/octet-stream", *policy_bytes});
  }
  if (!ok) {
    *error = w_.error();
    return false;
  }
  return true;
}

void Recorder::put(std::uint16_t ch, TimeNs t, const std::string& json) {
  if (!w_.is_open() || failed_) return;
  if (!w_.write(ch, static_cast<std::uint64_t>(std::max<std::int64_t>(0, t.ns)), json)) failed_ = true;
}

void Recorder::imu(const msg::ImuSample& m, TimeNs now) {
  put(imu_, now,
      json::Out()
          .integer("stamp_ns", m.stamp.ns)
          .vec3("gyro_rad_s", m.gyro_rad_s.x(), m.gyro_rad_s.y(), m.gyro_rad_s.z())
          .vec3("accel_m_s2", m.accel_m_s2.x(), m.accel_m_s2.y(), m.accel_m_s2.z())
          .done());
}

void Recorder::pilot_command(const msg::PilotCommand& p, TimeNs now) {
  put(pilot_, now,
      json::Out()
          .vec3("vel_world_m_s", p.vel_world_m_s.x(), p.vel_world_m_s.y(), p.vel_world_m_s.z())
          .num("yaw_rate_rad_s", p.yaw_rate_rad_s)
          .done());
}

void Recorder::pilot_heard(TimeNs now) { put(heard_, now, json::Out().integer("t_ns", now.ns).done()); }

void Recorder::tick(TimeNs t) { put(tick_, t, json::Out().integer("t_ns", t.ns).done()); }

void Recorder::scan(TimeNs start, DurationNs duration, const tasks::TimedPoint* points, std::size_t n, TimeNs now) {
  static_assert(sizeof(tasks::TimedPoint) == 16, "the point layout below is x, y, z, dt_s as float32");
  const std::string fields =
      R"([{"name":"x","offset":0,"type":7},{"name":"y","offset":4,"type":7},{"name":"z","offset":8,"type":7},)"
      R"({"name":"dt_s","offset":12,"type":7}])";
  put(lidar_, now,
      json::Out()
          .stamp("timestamp", start.ns)
          .str("frame_id", "lidar")
          .raw("pose", R"({"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}})")
          .integer("point_stride", 16)
          .raw("fields", fields)
          .str("data", json::base64(points, n * sizeof(tasks::TimedPoint)))
          .integer("start_ns", start.ns)
          .integer("duration_ns", duration.ns)
          .integer("board_time_ns", now.ns)
          .done());
}

void Recorder::clock_jump(TimeNs now, DurationNs d) {
  put(fault_, now, json::Out().str("kind", "clock_jump").integer("duration_ns", d.ns).done());
}

void Recorder::stall(TimeNs now, DurationNs d) {
  put(fault_, now, json::Out().str("kind", "stall").integer("duration_ns", d.ns).done());
}

void Recorder::lio_kick(TimeNs now, const Vec3& dp, const Vec3& dv, double dyaw) {
  put(fault_, now,
      json::Out()
          .str("kind", "lio_kick")
          .vec3("dp_world_m", dp.x(), dp.y(), dp.z())
          .vec3("dv_world_m_s", dv.x(), dv.y(), dv.z())
          .num("dyaw_rad", dyaw)
          .done());
}

void Recorder::outputs(const board::Stack& s, std::uint64_t major_frames, TimeNs now, bool major_ran, double clock_ms,
                       double wall_ms) {
  collect_outputs(s, major_frames, &cursor_,
                  [&](OutputKind k, const std::string& json) { put(out_[static_cast<int>(k)], now, json); });
  if (major_ran) timing(clock_ms, wall_ms, now);
}

void Recorder::timing(double clock_ms, double wall_ms, TimeNs now) {
  put(timing_, now, json::Out().num("major_frame_ms", clock_ms).num("major_frame_wall_ms", wall_ms).done());
}

void Recorder::truth(const TruthSample& t, TimeNs now) { put(truth_, now, encode_truth(t)); }

bool Recorder::close(std::string* error) {
  const bool ok = w_.close(error);
  if (ok && failed_) {
    *error = "the recording stopped early: " + w_.error();
    return false;
  }
  return ok;
}

}  // namespace aware::record
