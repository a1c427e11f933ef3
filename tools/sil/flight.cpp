#include "tools/sil/flight.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <deque>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <unordered_set>

#include "board/common/options.hpp"
#include "core/parse.hpp"
#include "models/can/typed.hpp"
#include "board/sil/sil_board.hpp"
#include "tools/eval/stats.hpp"
#include "tools/eval/trajectory_eval.hpp"
#include "tools/quantize/states_io.hpp"
#include "board/record/recorder.hpp"
#include "tools/sil/trace.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/world.hpp"

namespace aware::sil {
namespace {

// --margin-faces and metrics.json sfc_margin_faces (SfcConfig::MarginFaces).
struct MarginFacesName {
  const char* name;
  tasks::SfcConfig::MarginFaces value;
};
constexpr MarginFacesName kMarginFaces[] = {{"keep", tasks::SfcConfig::MarginFaces::kKeep},
                                            {"seen", tasks::SfcConfig::MarginFaces::kKeepWhereSeen},
                                            {"through", tasks::SfcConfig::MarginFaces::kThrough}};
const char* margin_faces_name(tasks::SfcConfig::MarginFaces v) {
  for (const auto& m : kMarginFaces)
    if (m.value == v) return m.name;
  return "keep";
}

constexpr double kVehicleRadius_m = 0.25;
constexpr double kHover_s = 1.5;  // the LIO's static initialisation
constexpr double kFairProgress = 0.8;  // below this share of the pilot's plan a flight stopped short

TimeNs to_ns(double t_s) { return TimeNs(static_cast<std::int64_t>(std::llround(t_s * 1e9))); }

using sim::iso;
using sim::yaw_of;

std::string jnum(double v) {  // JSON has no NaN or Inf
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

bool known_fault(const std::string& f) {
  return f.empty() || f == "lidar-dropout" || f == "imu-gap" || f == "nan-points" || f == "clock-jump" ||
         f == "overrun" || f == "pilot-loss" || f == "lio-kick";
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1))];
}

// One flight: set-up, a step per LiDAR frame, evaluation.
class Flight {
 public:
  explicit Flight(const SilConfig& cfg) : cfg_(cfg), board_(cfg.clock == SilClockKind::kWall) {}
  int setup(std::string* error);
  bool step(int frame_index);  // false: the hooks ended the flight
  int finish(std::string* error);
  int frames() const { return static_cast<int>(std::ceil((duration_cap_s_ + kHover_s) * cfg_.sensor.rate_hz)); }

 private:
  sim::Setpoint on_control_step(const sim::QuadState& s);
  void record_estimate();  // the scan the last major frame processed, against the truth at its end
  void record_safety();
  void feed_scan();
  bool call_hooks();
  void write_metrics(const eval::ApeStats& a, bool ape_ok) const;
  void write_progress(std::ostream& m) const;
  const char* stop_reason(double progress) const;
  double flown_m() const { return finished_at_s_ >= 0.0 ? expert_->path_length_m() : expert_->progress_m(); }
  void write_timing() const;
  bool in_fault(const char* name, double t, double len) const {
    return cfg_.fault == name && t >= fault_t_ && t < fault_t_ + len;
  }
  const board::Stack& stack() const { return board_.stack(); }
  // APE of the flight after the odometry recovered from its first reset, aligned on that part alone
  // (the new anchor's frame); NaN without a recovery or with too little flight after it.
  double ape_after_recovery() const {
    if (recovered_s_ < 0.0 || recovered_index_ + 3 > gt_.size()) return NAN;
    const eval::Trajectory g(gt_.begin() + static_cast<std::ptrdiff_t>(recovered_index_), gt_.end());
    const eval::Trajectory e(est_.begin() + static_cast<std::ptrdiff_t>(recovered_index_), est_.end());
    eval::ApeStats a;
    std::string why;
    return eval::ape(e, g, true, &a, &why) ? a.rmse_m : NAN;
  }

  const SilConfig& cfg_;
  double duration_cap_s_ = 0.0;  // the flight's length after the hover (whole path: up to this)
  sim::PilotPlan plan_;          // what the pilot plans to fly in that time
  double finished_at_s_ = -1.0;  // the pilot reached the path's end
  double flown_s_ = 0.0;         // flight time after the hover
  double stick_speed_m_s_ = 0.0;
  int held_frames_ = 0, pilot_stale_frames_ = 0;
  bool ever_diverged_ = false;
  board::SilBoard board_;
  models::SensorMount true_mount_;  // the simulator's: the believed mount with realism's errors
  sim::VehicleErrors vehicle_;      // this flight's IMU, LiDAR-return and airframe errors
  std::optional<sim::LidarStamps> stamps_;
  std::size_t returns_dropped_ = 0, returns_undetected_ = 0, returns_dust_ = 0;
  sim::Flight fl_;
  std::optional<sim::NearestIndex> index_;
  std::optional<sim::ExpertPilot> expert_;
  std::optional<sim::WallPushPilot> wall_;
  tools::quantize::StatesWriter states_;
  int lio_index_ = -1;
  double fault_t_ = 0.0;
  // Frames: the LIO's world L starts at the vehicle's pose when it initialised (still, level).
  Eigen::Isometry3d T_WL_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_map_ = Eigen::Isometry3d::Identity();  // L-frame setpoints -> true world, with the estimation error
  // The flight controller tracks velocity with the estimate too: the true velocity it reaches is
  // the setpoint minus the estimate's velocity error (world frame). Without this a velocity error
  // fed back on itself: each plan starts at the estimated velocity and the controller flew it as truth.
  // Its position estimate runs on with that velocity between scans.
  Eigen::Vector3d v_error_world_ = Eigen::Vector3d::Zero();
  double t_error_s_ = 0.0;  // when T_map and v_error_world were taken
  sim::Setpoint hold_, current_;
  double next_tick_ = 0.0, next_stick_ = 0.0;
  bool stalled_ = false, jumped_ = false, kicked_ = false;
  // In-flight re-initialisations of the odometry: when the first one began and ended (the phase
  // back to running), and from which estimate on the flight is in the new anchor's frame.
  double first_reset_s_ = -1.0, recovered_s_ = -1.0;
  std::size_t recovered_index_ = 0;
  std::vector<double> frame_ms_, decision_ms_, wall_frame_ms_;  // frame_ms_, decision_ms_ on the board's clock
  board::SilBoard::MajorFrameMs major_ms_this_frame_;
  eval::Trajectory gt_, est_;
  std::ofstream trace_;
  std::ofstream landscape_;  // J_obs per frame at every kLandscapeStep-th candidate heading
  double min_clearance_ = 1e9, yaw_rate_abs_ = 0.0, lambda_sum_ = 0.0, corridor_violation_max_ = 0.0;
  int collisions_ = 0, flying_frames_ = 0, samples_ = 0;
  // What the stack has seen: the 0.1 m cells of the map points its fed returns came from. A contact
  // counts as with a seen surface when the map point nearest the vehicle lies in such a cell (or a
  // neighbour): the corridor can only keep the vehicle off what the sensor returned from.
  std::unordered_set<std::int64_t> seen_cells_;
  double min_clearance_seen_ = 1e9;
  int collisions_seen_ = 0;
  bool in_seen_collision_ = false;
  void record_seen(std::size_t stride);
  bool open_recording(const std::string& policy_file, std::string* error);
  // What the boards' ODOMETRY thread computes for each IMU sample (board/hil/odometry_path), timed on
  // the wall in --clock wall flights (timing.json odometry_path_us_*): a new seed carried through the
  // recent samples, or one step, then the CAN frame encoded. The stack is not touched.
  void time_odometry_path(const msg::ImuSample& x);
  tasks::ImuOdometryPropagator shadow_;
  std::uint64_t shadow_restarts_ = 0;
  std::deque<msg::ImuSample> shadow_ring_;
  std::vector<double> odometry_path_us_;
  bool seen_near(const Eigen::Vector3d& p_world_m) const;
  std::vector<double> heading_gap_deg_, obs_gain_;  // per frame with a sweep
  bool in_collision_ = false, recorded_now_ = false, have_scan_ = false;
  double clearance_ = 0.0;
  sim::Frame frame_;
  sim::StampedPose truth_at_scan_{};
  std::vector<sim::StampedPose> truth_scan_;  // the last scan's truth samples (realism's timing errors)
  sim::StampedPose truth_at(double t_s) const;
  Eigen::Vector3d v_true_at_scan_ = Eigen::Vector3d::Zero();
  TimeNs last_recorded_{-1};
  // --record: every input the board takes and every output, in the board's order (board/record/recorder.hpp).
  std::optional<record::Recorder> rec_;
  TimeNs board_t_{};  // the board clock's last setting: the recording's log time
  void set_board_time(TimeNs t) {
    board_t_ = t;
    board_.set_time(t);
  }
  std::mt19937 nan_rng_;
};

int Flight::setup(std::string* error) {
  board::StackConfig sc;
  sc.sensor = cfg_.sensor;
  sc.mount = cfg_.mount;
  sc.observability = cfg_.observability;
  sc.sfc.keep_memory_on_reset = cfg_.corridor_memory_on_reset;
  sc.sfc.margin_faces = cfg_.margin_faces;
  char why[512] = "";
  if (!board::configure_method(cfg_.method.c_str(), &sc, why, sizeof why)) {
    *error = why;
    return 2;
  }
  if (!known_fault(cfg_.fault)) {
    *error = "unknown fault '" + cfg_.fault + "'";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(cfg_.out_dir, ec);
  if (ec || !std::filesystem::is_directory(cfg_.out_dir)) {
    *error = cfg_.out_dir + ": cannot create the output directory";
    return 2;
  }
  // The world. The pilot flies at most 1.5 m/s: the scene is made long enough for the whole flight
  // (whole path: the family at the paper's length, or the map's whole path).
  const double length_m = cfg_.whole_path ? 0.0 : cfg_.start_along_m + cfg_.duration_s * 1.6 + 20.0;
  true_mount_ = sim::true_mount(cfg_.mount, cfg_.realism, cfg_.seed);
  vehicle_ = sim::draw_vehicle(cfg_.realism, cfg_.sensor, cfg_.seed);
  stamps_.emplace(cfg_.realism, true_mount_, cfg_.seed);
  if (!sim::open_flight(cfg_.scene, cfg_.seed, length_m, cfg_.path_file, cfg_.sensor, &fl_, error, true_mount_,
                        vehicle_, cfg_.start_along_m)) {
    return 2;
  }
  const sim::Scene& scene = fl_.scene;
  index_.emplace(scene.points, 0.5);
  const sim::PilotConfig pilot{.seed = cfg_.seed};
  expert_.emplace(scene.path, pilot);
  // Whole path without a duration: up to 1.5x the pilot's own time to the end (held flights end).
  const double max_plan_s = scene.path_length_m / pilot.speed_min_mps * 2.0 + 60.0;
  plan_ = sim::ExpertPilot::plan(scene.path, pilot, cfg_.duration_s, max_plan_s);
  duration_cap_s_ = cfg_.duration_s;
  if (cfg_.whole_path && !cfg_.duration_given && plan_.time_to_end_s >= 0.0) {
    duration_cap_s_ = std::min(36000.0, 1.5 * plan_.time_to_end_s + 10.0);
    plan_ = sim::ExpertPilot::plan(scene.path, pilot, duration_cap_s_, max_plan_s);
  }
  wall_.emplace(*index_, 1.0);
  // The onboard stack: the trainer's actions, or a policy file for method aware.
  tasks::ActionSource actions;
  std::string file;
  if (cfg_.hooks != nullptr) {
    actions.ctx = cfg_.hooks;
    actions.act = [](void* ctx, const tasks::policy::PolicyInput& in, std::array<double, tasks::policy::kActions>* a) {
      return static_cast<SilHooks*>(ctx)->act(in, a);
    };
  } else if (board::method_uses_policy(cfg_.method.c_str())) {
    file = cfg_.policy_file.empty() ? std::string(board::kDefaultPolicyFile) : cfg_.policy_file;
    if (!std::filesystem::exists(file)) {
      *error = "method aware needs a trained int8 policy: " + file +
               " does not exist (train one with `aware train`, quantize it with `aware quantize`, or pass "
               "--policy FILE)";
      return 2;
    }
  }
  if (!board_.init(sc, file.empty() ? nullptr : file.c_str(), cfg_.hooks != nullptr ? &actions : nullptr, why,
                   sizeof why)) {
    *error = why;
    return 2;
  }
  if (!cfg_.record_states.empty() && !states_.open(cfg_.record_states, error)) return 2;
  lio_index_ = board_.exec().find("lio");
  T_WL_ = iso(Eigen::AngleAxisd(fl_.yaw0_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix(), scene.path[0]);
  T_map_ = T_WL_;
  fault_t_ = kHover_s + cfg_.duration_s / 2;
  if (!cfg_.record_file.empty() && !open_recording(file, error)) return 2;
  hold_.p_world_m = scene.path[0];
  hold_.yaw_rad = fl_.yaw0_rad;
  current_ = hold_;
  nan_rng_.seed(cfg_.seed);
  trace_.open(cfg_.out_dir + "/trace.csv");
  landscape_.open(cfg_.out_dir + "/landscape.csv");
  write_trace_headers(trace_, landscape_);
  return 0;
}

void Flight::time_odometry_path(const msg::ImuSample& x) {
  const auto t0 = std::chrono::steady_clock::now();
  shadow_ring_.push_back(x);
  if (shadow_ring_.size() > 64) shadow_ring_.pop_front();
  const auto& lio = stack().tasks.lio;
  if (lio.imu_odometry_restarts() != shadow_restarts_) {
    shadow_restarts_ = lio.imu_odometry_restarts();
    shadow_.restart(lio.imu_odometry_seed());
    for (const auto& s : shadow_ring_) (void)shadow_.advance(s);
  } else {
    (void)shadow_.advance(x);
  }
  const auto m = models::can::odometry_msg(shadow_.odometry(), static_cast<std::uint64_t>(x.stamp.ns / 1000), 0, 0);
  std::uint8_t d[64];
  const bool encoded = models::can::encode(m, d);
  if (encoded && shadow_.odometry().valid)
    odometry_path_us_.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
}

bool Flight::open_recording(const std::string& policy_file, std::string* error) {
  record::RecordConfig rc;
  rc.board = "sil";
  rc.method = cfg_.method;
  rc.sensor = cfg_.sensor.name;
  rc.mount = cfg_.mount;
  rc.observability = cfg_.observability;
  rc.clock = cfg_.clock == SilClockKind::kWall ? "wall" : "sim";
  record::set_world_from_lio(&rc, T_WL_);
  rc.extra = {{"scene", cfg_.scene},     {"seed", std::to_string(cfg_.seed)}, {"realism", cfg_.realism.name},
              {"pilot", cfg_.pilot},     {"fault", cfg_.fault},               {"duration_s", std::to_string(cfg_.duration_s)},
              {"lidar_points", std::to_string(cfg_.lidar_points)}};
  std::string policy;
  if (!policy_file.empty()) {
    std::ifstream f(policy_file, std::ios::binary);
    policy.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    rc.policy_name = std::filesystem::path(policy_file).filename().string();
  }
  rec_.emplace();
  return rec_->open(cfg_.record_file, rc, policy_file.empty() ? nullptr : &policy, error);
}

sim::Setpoint Flight::on_control_step(const sim::QuadState& s) {
  if (s.t_s + 1e-9 >= next_stick_) {  // the pilot's sticks at 50 Hz
    next_stick_ += 0.02;
    if (s.t_s >= kHover_s) {
      const sim::StickCommand c =
          cfg_.pilot == "wall-push" ? wall_->command(s.p_world_m, 0.02) : expert_->command(s.p_world_m, 0.02);
      if (c.finished && finished_at_s_ < 0.0 && cfg_.pilot != "wall-push") finished_at_s_ = s.t_s;
      stick_speed_m_s_ = c.v_world_mps.norm();
      const Vec3 v_odom = T_map_.linear().transpose() * c.v_world_mps;
      board_.set_pilot_velocity(v_odom);
      if (rec_) rec_->pilot_command({v_odom, 0.0}, board_t_);
    }
    if (!in_fault("pilot-loss", s.t_s, 2.0)) {
      board_.pilot_heard();
      if (rec_) rec_->pilot_heard(board_t_);
    }
  }
  if (s.t_s + 1e-9 >= next_tick_) {  // a minor frame: the executive runs (and its major frame)
    next_tick_ += 0.005;
    set_board_time(to_ns(s.t_s));
    if (cfg_.fault == "clock-jump" && !jumped_ && s.t_s >= fault_t_) {
      board_.clock().jump(DurationNs::from_ms(500));
      if (rec_) rec_->clock_jump(board_t_, DurationNs::from_ms(500));
      jumped_ = true;
    }
    if (rec_) rec_->tick(board_t_);
    const board::SilBoard::MajorFrameMs ms = board_.poll_major_ms();
    if (ms.ran) major_ms_this_frame_ = ms;
    if (rec_) rec_->outputs(stack(), board_.exec().status().major_frames, board_t_, ms.ran, ms.clock_ms, ms.wall_ms);
    const auto& sp = stack().topics.setpoint.get();
    if (sp.valid && s.t_s >= kHover_s) {
      current_.p_world_m = T_map_ * sp.p_world_m - v_error_world_ * (s.t_s - t_error_s_);
      current_.v_world_mps = T_map_.linear() * sp.v_world_m_s - v_error_world_;
      current_.a_world_mps2 = T_map_.linear() * sp.a_world_m_s2;
      current_.yaw_rad = std::remainder(sp.yaw_rad + yaw_of(T_map_.linear()), 2 * kPi);
      current_.yaw_rate_rps = sp.yaw_rate_rad_s;
    }
  }
  return s.t_s >= kHover_s ? current_ : hold_;
}

void Flight::record_estimate() {
  const auto& o = stack().topics.odometry.get();
  if (!have_scan_ || !o.valid || o.stamp <= last_recorded_) return;
  // The estimate is at the scan's end on the IMU clock as the stack reckons it; the truth is taken at
  // that time (the scan's true end, or a few ms off it with realism's timing errors).
  if (o.stamp != to_ns(truth_at_scan_.t_s)) {
    if (cfg_.realism.is_ideal()) return;  // not this scan's estimate
    truth_at_scan_ = truth_at(o.stamp.to_s());
  }
  last_recorded_ = o.stamp;
  recorded_now_ = true;
  const Eigen::Isometry3d T_W_est = T_WL_ * iso(o.R_world_body, o.p_world_m);
  const Eigen::Isometry3d T_W_true = iso(truth_at_scan_.q_world_body.toRotationMatrix(), truth_at_scan_.p_world_m);
  // The flight controller flies its estimate: map setpoints through the estimation error.
  T_map_ = T_W_true * T_W_est.inverse() * T_WL_;
  v_error_world_ = T_map_.linear() * o.v_world_m_s - v_true_at_scan_;
  t_error_s_ = truth_at_scan_.t_s;
  gt_.push_back(truth_at_scan_);
  est_.push_back({truth_at_scan_.t_s, T_W_est.translation(), Eigen::Quaterniond(T_W_est.linear())});
  if (major_ms_this_frame_.ran) {
    frame_ms_.push_back(major_ms_this_frame_.clock_ms);
    wall_frame_ms_.push_back(major_ms_this_frame_.wall_ms);
    if (lio_index_ >= 0) {
      decision_ms_.push_back(major_ms_this_frame_.clock_ms -
                             board_.exec().task_perf(static_cast<std::size_t>(lio_index_)).last().to_ms());
    }
  }
  const auto& r = stack().topics.observability.get();
  const auto& w = stack().topics.weights.get();
  const double yaw_true = yaw_of(truth_at_scan_.q_world_body.toRotationMatrix());
  const double yaw_rate_true = fl_.world->vehicle().state().w_body_rps.z();
  write_trace_rows(trace_, landscape_, stack(), truth_at_scan_.t_s, yaw_true, yaw_rate_true, clearance_);
  if (rec_) {
    record::TruthSample ts;
    ts.t_s = truth_at_scan_.t_s;
    for (int i = 0; i < 3; ++i) ts.p_world_m[i] = truth_at_scan_.p_world_m[i];
    const Eigen::Quaterniond& q = truth_at_scan_.q_world_body;
    ts.q_world_body[0] = q.x(), ts.q_world_body[1] = q.y(), ts.q_world_body[2] = q.z(), ts.q_world_body[3] = q.w();
    ts.yaw_rate_rad_s = yaw_rate_true;
    ts.clearance_m = clearance_;
    rec_->truth(ts, board_t_);
  }
  if (r.informative_pixels > 0 && r.best_j > 0.0) {  // the yaw behaviour: how far and how much better the best heading is
    heading_gap_deg_.push_back(std::fabs(r.best_yaw_body_rad) * 180.0 / kPi);
    obs_gain_.push_back(r.j_current / r.best_j);
  }
  lambda_sum_ += w.lambda_obs;
  ++samples_;
  if (states_.is_open()) (void)states_.append(stack().tasks.policy.last_input());
}

sim::StampedPose Flight::truth_at(double t_s) const {
  return truth_scan_.empty() ? truth_at_scan_ : sim::truth_at(truth_scan_, t_s);
}

namespace {
constexpr double kSeenCell_m = 0.1;
std::int64_t seen_key(const Eigen::Vector3d& p, int dx = 0, int dy = 0, int dz = 0) {
  const auto c = [](double v, int d) { return static_cast<int>(std::floor(v / kSeenCell_m)) + d; };
  return sim::cell_key(c(p.x(), dx), c(p.y(), dy), c(p.z(), dz));
}
}  // namespace

void Flight::record_seen(std::size_t stride) {
  // The map point each fed return came from (the renderer's record): what the sensor saw, exactly,
  // whatever the return's own position error.
  const auto& sources = fl_.world->last_scan_sources();
  for (std::size_t i = 0; i < sources.size(); i += stride) {
    if (sources[i].allFinite()) seen_cells_.insert(seen_key(sources[i].cast<double>()));
  }
}

bool Flight::seen_near(const Eigen::Vector3d& p_world_m) const {
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz)
        if (seen_cells_.count(seen_key(p_world_m, dx, dy, dz)) != 0) return true;
  return false;
}

void Flight::record_safety() {  // clearance of the true vehicle to the map
  const sim::QuadState& qs = fl_.world->vehicle().state();
  Eigen::Vector3d nearest = qs.p_world_m;
  clearance_ = index_->nearest(qs.p_world_m, 3.0, &nearest);
  const bool seen = clearance_ < 3.0 && seen_near(nearest);
  if (seen && clearance_ < kVehicleRadius_m && !in_seen_collision_) ++collisions_seen_;
  in_seen_collision_ = seen && clearance_ < kVehicleRadius_m;
  if (frame_.t0_s >= kHover_s) {
    min_clearance_ = std::min(min_clearance_, clearance_);
    if (seen) min_clearance_seen_ = std::min(min_clearance_seen_, clearance_);
    corridor_violation_max_ = std::max(corridor_violation_max_, stack().tasks.mpc.status().corridor_violation_m);
    yaw_rate_abs_ += std::fabs(qs.w_body_rps.z());
    ++flying_frames_;
    flown_s_ = frame_.t0_s + fl_.world->period_s() - kHover_s;
    // Held: the pilot asks to move and the vehicle does not (the corridor or a safe action holds it).
    if (stick_speed_m_s_ > 0.25 && qs.v_world_mps.norm() < 0.3 * stick_speed_m_s_) ++held_frames_;
    if ((stack().topics.health.get().flags & msg::kPilotStale) != 0u) ++pilot_stale_frames_;
    if (stack().tasks.lio.status().phase == tasks::LioPhase::kDiverged) ever_diverged_ = true;
    const tasks::LioStatus& ls = stack().tasks.lio.status();
    if (ls.resets > 0 && first_reset_s_ < 0.0) first_reset_s_ = frame_.t0_s;
    if (ls.resets > 0 && ls.phase == tasks::LioPhase::kRunning && recovered_s_ < 0.0) {
      recovered_s_ = frame_.t0_s;
      recovered_index_ = gt_.size();
    }
  }
  if (clearance_ < kVehicleRadius_m && !in_collision_) ++collisions_;
  in_collision_ = clearance_ < kVehicleRadius_m;
}

void Flight::feed_scan() {  // this frame's scan for the next major frame (faults may withhold it)
  if (in_fault("lidar-dropout", frame_.t0_s, 1.0)) return;
  auto& raw = board_.scan_buffer();
  raw.points.clear();
  const bool nan = in_fault("nan-points", frame_.t0_s, 2.0);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  // --lidar-points: keep every k-th return, as aware hil-bridge does to fit the CAN bus.
  const std::size_t stride =
      cfg_.lidar_points > 0 ? std::max<std::size_t>(1, (frame_.scan.size() + cfg_.lidar_points - 1) / cfg_.lidar_points) : 1;
  for (std::size_t i = 0; i < frame_.scan.size(); i += stride) {
    const auto& p = frame_.scan[i];
    tasks::TimedPoint q{p.x_m, p.y_m, p.z_m, stamps_->point_dt_s(p.dt_s)};
    if (nan && u(nan_rng_) < 0.1f) q.x_m = std::nanf("");
    if (raw.points.push_back(q) != Status::kOk) break;
  }
  if (cfg_.track_seen) record_seen(stride);
  const double t_end = frame_.t0_s + fl_.world->period_s();
  set_board_time(to_ns(t_end));
  // The LiDAR's clock runs the true time offset behind the IMU's (the stack knows the mount's), and
  // each scan's stamp jitters.
  board_.publish_scan(to_ns(stamps_->scan_stamp_s(frame_.t0_s)), DurationNs::from_s(fl_.world->period_s()));
  if (rec_) rec_->scan(raw, board_t_);
  const sim::RenderStats& rs = fl_.world->render_stats();
  returns_dropped_ += rs.dropped;
  returns_undetected_ += rs.undetected;
  returns_dust_ += rs.dust;
  if (cfg_.fault == "overrun" && !stalled_ && frame_.t0_s >= fault_t_) {
    board_.clock().stall_once(DurationNs::from_ms(150));  // the next frame takes 150 ms longer than it does
    if (rec_) rec_->stall(board_t_, DurationNs::from_ms(150));
    stalled_ = true;
  }
  truth_at_scan_ = frame_.truth.back();
  if (!cfg_.realism.is_ideal()) truth_scan_ = frame_.truth;
  v_true_at_scan_ = fl_.world->vehicle().state().v_world_mps;
  have_scan_ = true;
}

bool Flight::call_hooks() {
  SilFrameSample hs;
  hs.t_s = frame_.t0_s + fl_.world->period_s();
  hs.flying = frame_.t0_s >= kHover_s;
  hs.have_estimate = recorded_now_;
  if (recorded_now_) {
    hs.truth = gt_.back();
    hs.est = est_.back();
  }
  hs.yaw_rate_rad_s = fl_.world->vehicle().state().w_body_rps.z();
  hs.clearance_m = clearance_;
  hs.diverged = stack().tasks.lio.status().phase == tasks::LioPhase::kDiverged;
  hs.frame = &frame_;
  return cfg_.hooks->on_frame(hs);
}

bool Flight::step(int f) {
  major_ms_this_frame_ = {};
  recorded_now_ = false;
  // The IMU reaches the stack sample by sample (faults may withhold it).
  fl_.world->advance([this](const sim::QuadState& s) { return on_control_step(s); }, &frame_,
                     [&](const sim::ImuSample& m) {
                       if (in_fault("imu-gap", m.t_s, 0.3)) return;
                       const msg::ImuSample x{to_ns(m.t_s), m.gyro_rps, m.accel_mps2};
                       board_.push_imu(x);
                       if (rec_) rec_->imu(x, board_t_);
                       if (cfg_.clock == SilClockKind::kWall) time_odometry_path(x);  // a timing study
                     });
  record_estimate();
  record_safety();
  if (cfg_.fault == "lio-kick" && !kicked_ && frame_.t0_s >= fault_t_) {  // metres away, as a divergence would
    board_.kick_odometry(Eigen::Vector3d(2.0, 2.0, 1.0), Eigen::Vector3d(0.5, -0.5, 0.0), 0.5);
    if (rec_) rec_->lio_kick(board_t_, Eigen::Vector3d(2.0, 2.0, 1.0), Eigen::Vector3d(0.5, -0.5, 0.0), 0.5);
    kicked_ = true;
  }
  feed_scan();
  if (cfg_.hooks != nullptr && !call_hooks()) return false;
  // A whole-path flight ends 2 s after the pilot reached the end (the vehicle has stopped).
  if (cfg_.whole_path && finished_at_s_ >= 0.0 && frame_.t0_s > finished_at_s_ + 2.0) return false;
  if (cfg_.progress && f % 50 == 0) {
    std::fprintf(stderr, "\r%s %s seed %llu: %5.1f / %.0f s", cfg_.scene.c_str(), cfg_.method.c_str(),
                 static_cast<unsigned long long>(cfg_.seed), frame_.t0_s + fl_.world->period_s(),
                 cfg_.duration_s + kHover_s);
  }
  return true;
}

void Flight::write_metrics(const eval::ApeStats& a, bool ape_ok) const {
  const auto& es = board_.exec().status();
  const auto& st = stack();
  const bool diverged = st.tasks.lio.status().phase == tasks::LioPhase::kDiverged || !ape_ok;
  std::ofstream m(cfg_.out_dir + "/metrics.json");
  m << "{\"scene\": \"" << cfg_.scene << "\", \"method\": \"" << cfg_.method << "\", \"seed\": " << cfg_.seed
    << ", \"duration_s\": " << jnum(flown_s_) << ", \"path_length_m\": " << jnum(a.path_length_m)
    << ", \"ape_rmse_m\": " << jnum(ape_ok ? a.rmse_m : NAN) << ", \"ape_mean_m\": " << jnum(ape_ok ? a.mean_m : NAN)
    << ", \"ape_median_m\": " << jnum(ape_ok ? a.median_m : NAN) << ", \"ape_max_m\": " << jnum(ape_ok ? a.max_m : NAN)
    << ", \"drift_rate_pct\": " << jnum(ape_ok ? a.drift_rate_pct : NAN)
    << ", \"rte_10m_rmse_m\": " << jnum(eval::relative_translation_rmse(est_, gt_, 10.0))
    << ", \"min_clearance_m\": " << jnum(min_clearance_) << ", \"collisions\": " << collisions_
    << ", \"min_clearance_seen_m\": " << jnum(min_clearance_seen_ < 1e8 ? min_clearance_seen_ : NAN) << ", \"collisions_seen\": "
    << (cfg_.track_seen ? std::to_string(collisions_seen_) : "null")
    << ", \"seen_cells\": " << (cfg_.track_seen ? std::to_string(seen_cells_.size()) : "null")
    << ", \"corridor_violation_max_m\": " << jnum(corridor_violation_max_)
    << ", \"corridor_violated_solves\": " << st.tasks.mpc.status().violated_solves
    << ", \"corridor_backup_frames\": " << st.diag.backup_frames << ", \"corridor_gave_way_frames\": " << st.diag.gave_way_frames
    << ", \"sfc_margin_faces\": \"" << margin_faces_name(cfg_.margin_faces) << "\""
    << ", \"sfc_near_cells\": " << st.tasks.obstacles.near_field_cells()
    << ", \"sfc_near_dropped\": " << st.tasks.obstacles.near_field_dropped()
    << ", \"sfc_unseen_walls\": " << st.tasks.obstacles.stats().unseen_walls_added
    << ", \"push_refused_frames\": " << st.diag.push_refused_frames
    << ", \"push_unseen_frames\": " << st.diag.push_unseen_frames
    << ", \"push_unseen_above_frames\": " << st.diag.push_unseen_above_frames
    << ", \"push_unseen_below_frames\": " << st.diag.push_unseen_below_frames
    << ", \"trail_free_frames\": " << st.tasks.obstacles.stats().flown_frames
    << ", \"frames\": " << frame_ms_.size() << ", \"deadline_misses\": " << es.deadline_misses
    << ", \"frame_ms_p99\": " << jnum(pct(frame_ms_, 0.99)) << ", \"frame_ms_max\": " << jnum(pct(frame_ms_, 1.0))
    << ", \"yaw_rate_abs_mean\": " << jnum(flying_frames_ ? yaw_rate_abs_ / flying_frames_ : 0.0)
    << ", \"lambda_obs_mean\": " << jnum(samples_ ? lambda_sum_ / samples_ : 0.0)
    << ", \"heading_gap_deg_median\": " << jnum(heading_gap_deg_.empty() ? 0.0 : eval::median(heading_gap_deg_))
    << ", \"obs_gain_median\": " << jnum(obs_gain_.empty() ? 0.0 : eval::median(obs_gain_)) << ", \"obs_gain_over_2_frac\": "
    << jnum(obs_gain_.empty() ? 0.0
                              : static_cast<double>(std::count_if(obs_gain_.begin(), obs_gain_.end(),
                                                                  [](double g) { return g >= 2.0; })) /
                                    static_cast<double>(obs_gain_.size()))
    << ", \"diverged\": " << (diverged ? "true" : "false") << ", \"lio_resets\": " << st.tasks.lio.status().resets
    << ", \"lio_divergences\": " << st.tasks.lio.status().divergences << ", \"lio_last_divergence\": \""
    << tasks::to_string(st.tasks.lio.status().last_divergence) << "\", \"lio_first_divergence\": \""
    << tasks::to_string(st.tasks.lio.status().first_divergence) << "\", \"lio_first_reset_s\": "
    << jnum(first_reset_s_ >= 0.0 ? first_reset_s_ : NAN) << ", \"lio_recovered_s\": "
    << jnum(recovered_s_ >= 0.0 ? recovered_s_ : NAN) << ", \"ape_after_recovery_m\": " << jnum(ape_after_recovery())
    << ", \"sensor\": \"" << cfg_.sensor.name
    << "\", \"pilot\": \"" << cfg_.pilot << "\", \"fault\": \"" << cfg_.fault << "\", \"safe_mode_entries\": "
    << es.safe_mode_entries << ", \"lio_degraded_scans\": " << st.tasks.lio.status().degraded_scans
    << ", \"points_rejected\": " << st.tasks.lio.status().points_rejected
    << ", \"imu_rejected\": " << tasks::imu_rejected(st.tasks.ingest.stats())
    << ", \"imu_spikes\": " << st.tasks.ingest.stats().imu_spikes
    << ", \"setpoints_rejected\": " << st.diag.output.rejected
    << ", \"policy_load_status\": \"" << to_string(st.tasks.policy.stats().load_status) << '"'
    << ", \"policy_fallback_frames\": " << st.tasks.policy.stats().fallback_frames
    << ", \"policy_inferences\": " << st.tasks.policy.stats().inferences
    << ", \"policy_held_frames\": " << st.tasks.policy.stats().held_frames
    << ", \"policy_nonfinite_inputs\": " << st.tasks.policy.stats().nonfinite_inputs
    << ", \"states_recorded\": " << states_.written() << ", \"clock\": \""
    << (cfg_.clock == SilClockKind::kWall ? "wall" : "sim") << '"';
  const models::SensorMount& mt = cfg_.mount;
  m << ", \"mount\": {\"lidar_rpy_deg\": [" << mt.lidar_rpy_deg[0] << ", " << mt.lidar_rpy_deg[1] << ", "
    << mt.lidar_rpy_deg[2] << "], \"lidar_xyz_m\": [" << mt.lidar_xyz_m[0] << ", " << mt.lidar_xyz_m[1] << ", "
    << mt.lidar_xyz_m[2] << "], \"lidar_time_offset_ms\": " << mt.lidar_time_offset_s * 1e3 << ", \"imu_rpy_deg\": ["
    << mt.imu_rpy_deg[0] << ", " << mt.imu_rpy_deg[1] << ", " << mt.imu_rpy_deg[2] << "], \"estimate_calibration\": \""
    << models::calibration_list(mt).c_str() << "\"}";
  if (mt.estimates_calibration()) {
    // What the LIO refined the mount to, and its own sigmas.
    const tasks::LioStatus& ls = st.tasks.lio.status();
    double rpy[3];
    models::rpy_deg_from_rotation(ls.R_body_lidar, rpy);
    m << ", \"mount_estimated\": {\"lidar_rpy_deg\": [" << rpy[0] << ", " << rpy[1] << ", " << rpy[2]
      << "], \"lidar_xyz_m\": [" << ls.t_body_lidar_m[0] << ", " << ls.t_body_lidar_m[1] << ", " << ls.t_body_lidar_m[2]
      << "], \"lidar_time_offset_ms\": " << ls.lidar_time_offset_s * 1e3 << ", \"sigma_rotation_deg\": "
      << ls.calibration_sigma.head<3>().maxCoeff() * 180.0 / kPi << ", \"sigma_translation_mm\": "
      << ls.calibration_sigma.segment<3>(3).maxCoeff() * 1e3 << ", \"sigma_time_offset_ms\": "
      << ls.calibration_sigma[6] * 1e3 << "}";
  }
  m << ", \"realism\": " << sim::realism_json(cfg_.realism);
  m << ", \"observability\": " << board::observability_json(cfg_.observability);
  if (!cfg_.realism.is_ideal()) {
    const models::SensorMount& tm = true_mount_;
    m << ", \"mount_true\": {\"lidar_rpy_deg\": [" << tm.lidar_rpy_deg[0] << ", " << tm.lidar_rpy_deg[1] << ", "
      << tm.lidar_rpy_deg[2] << "], \"lidar_xyz_m\": [" << tm.lidar_xyz_m[0] << ", " << tm.lidar_xyz_m[1] << ", "
      << tm.lidar_xyz_m[2] << "], \"lidar_time_offset_ms\": " << tm.lidar_time_offset_s * 1e3 << "}";
    m << ", \"vehicle_true\": " << sim::vehicle_json(vehicle_) << ", \"returns_dropped\": " << returns_dropped_
      << ", \"returns_undetected\": " << returns_undetected_ << ", \"returns_dust\": " << returns_dust_;
  }
  write_progress(m);
  m << "}\n";
}

// Progress along the pilot's plan (what a flawless vehicle flies in the same time) and why short.
void Flight::write_progress(std::ostream& m) const {
  if (cfg_.pilot == "wall-push") {
    m << ", \"path_planned_m\": null, \"path_flown_m\": null, \"path_progress\": null, \"stop_reason\": \"wall-push\"";
    return;
  }
  const double planned = plan_.progress_m;
  const double flown = flown_m();
  const double progress = planned > 0.0 ? std::clamp(flown / planned, 0.0, 1.0) : 0.0;
  m << ", \"start_along_m\": " << jnum(cfg_.start_along_m) << ", \"path_planned_m\": " << jnum(planned)
    << ", \"path_flown_m\": " << jnum(flown)
    << ", \"path_progress\": " << jnum(progress) << ", \"path_completed\": " << (finished_at_s_ >= 0.0 ? "true" : "false")
    << ", \"held_frames\": " << held_frames_ << ", \"pilot_stale_frames\": " << pilot_stale_frames_
    << ", \"stop_reason\": \"" << stop_reason(progress) << '"';
}

const char* Flight::stop_reason(double progress) const {
  if (progress >= kFairProgress) return "none";
  if (ever_diverged_ || stack().tasks.lio.status().resets > 0) return "divergence";
  if (collisions_ > 0) return "collision";
  if (pilot_stale_frames_ >= 10) return "pilot_timeout";
  if (held_frames_ * 10 >= flying_frames_) {  // held: by what the stack has seen, or by space it has not
    const auto& d = stack().diag;
    if (d.push_unseen_frames == 0 || 2 * d.push_unseen_frames < d.push_refused_frames) return "corridor_held";
    if (2 * d.push_unseen_above_frames >= d.push_unseen_frames) return "unseen_above";  // climbing into unseen space
    if (2 * d.push_unseen_below_frames >= d.push_unseen_frames) return "unseen_below";
    return "unseen_space";
  }
  return "slow";
}

void Flight::write_timing() const {
  const auto& es = board_.exec().status();
  std::ofstream t(cfg_.out_dir + "/timing.json");
  t << "{\"frames\": " << frame_ms_.size() << ", \"frame_ms_p50\": " << jnum(pct(frame_ms_, 0.5))
    << ", \"frame_ms_p99\": " << jnum(pct(frame_ms_, 0.99)) << ", \"frame_ms_max\": " << jnum(pct(frame_ms_, 1.0))
    << ", \"wall_frame_ms_p50\": " << jnum(pct(wall_frame_ms_, 0.5))
    << ", \"wall_frame_ms_p99\": " << jnum(pct(wall_frame_ms_, 0.99))
    << ", \"wall_frame_ms_max\": " << jnum(pct(wall_frame_ms_, 1.0))
    << ", \"decision_ms_p99\": " << jnum(pct(decision_ms_, 0.99))
    << ", \"odometry_path_us_p50\": " << jnum(pct(odometry_path_us_, 0.5))
    << ", \"odometry_path_us_p99\": " << jnum(pct(odometry_path_us_, 0.99))
    << ", \"odometry_path_us_max\": " << jnum(pct(odometry_path_us_, 1.0)) << ", \"deadline_misses\": " << es.deadline_misses
    << ", \"frame_slips\": " << es.frame_slips << ", \"clock\": \""
    << (cfg_.clock == SilClockKind::kWall ? "wall" : "sim") << "\", \"tasks\": {";
  for (std::size_t i = 0; i < board::kTaskTable.size(); ++i) {
    const auto& p = board_.exec().task_perf(i);
    t << (i ? ", " : "") << "\"" << board::kTaskTable[i].name << "\": {\"budget_us\": " << board::kTaskTable[i].budget_us
      << ", \"p50_us\": " << jnum(p.p50().to_us()) << ", \"p99_us\": " << jnum(p.p99().to_us())
      << ", \"max_us\": " << jnum(p.max().to_us()) << ", \"overruns\": " << p.overruns() << "}";
  }
  t << "}}\n";
}

int Flight::finish(std::string* error) {
  if (cfg_.progress) std::fprintf(stderr, "\n");
  trace_.close();
  landscape_.close();
  if (rec_) {
    const std::uint64_t bytes = rec_->bytes(), messages = rec_->messages();
    if (!rec_->close(error)) return 2;
    std::fprintf(stderr, "aware sim: recorded %llu messages, %.1f MB (%.0f kB per flown second) to %s\n",
                 static_cast<unsigned long long>(messages), bytes / 1e6,
                 bytes / 1e3 / std::max(1e-9, flown_s_ + kHover_s), cfg_.record_file.c_str());
  }
  eval::ApeStats a;
  const bool ape_ok = eval::ape(est_, gt_, true, &a, error);
  if (!sim::write_tum(cfg_.out_dir + "/gt.tum", gt_, error) || !sim::write_tum(cfg_.out_dir + "/est.tum", est_, error)) {
    return 2;
  }
  write_metrics(a, ape_ok);
  write_timing();
  if (cfg_.pilot != "wall-push" && plan_.progress_m > 0.0) {  // a hold by unseen space: say why and what helps
    const std::string why = stop_reason(std::clamp(flown_m() / plan_.progress_m, 0.0, 1.0));
    if (why == "unseen_above" || why == "unseen_below" || why == "unseen_space") {
      using msg::HoldReason;
      const HoldReason r = why == "unseen_above"   ? HoldReason::kUnseenAbove
                           : why == "unseen_below" ? HoldReason::kUnseenBelow
                                                   : HoldReason::kUnseenAhead;
      std::fprintf(stderr, "aware sim: held after %.1f of %.1f m: %s (no LiDAR return within 3 deg of that direction; %s)\n",
                   flown_m(), plan_.progress_m, msg::to_string(r),
                   r == HoldReason::kUnseenAbove   ? "a mount that looks up, e.g. --mount lidar_rpy_deg=0,-45,0, lets it on"
                   : r == HoldReason::kUnseenBelow ? "a mount that looks down, e.g. --mount lidar_rpy_deg=0,45,0, lets it on"
                                                   : "a method that yaws toward it, or a wider field of view, lets it on");
    }
  }
  return ape_ok ? 0 : 1;
}

}  // namespace

const char* sil_usage() {
  return "usage: aware sim --scene NAME|map:PATH --method METHOD --seed K --duration SECONDS --out DIR\n"
         "                 [--sensor avia|mid70|mid360] [--pilot expert|wall-push] [--fault NAME]\n"
         "                 [--policy FILE] [--path FILE] [--record-states FILE] [--lidar-points N]\n"
         "                 [--clock wall|sim] [--whole-path] [--mount KEYS|FILE]\n"
         "                 [--realism ideal|nominal|harsh|FILE] [--obs-guide RATIO] [--obs KEY=V,...]\n"
         "                 [--record FILE.mcap] [--start-along M] [--margin-faces through|seen|keep] [--progress]\n"
         "  Flies the onboard stack (LIO, perception, observability, corridor, MPC, output) in lockstep\n"
         "  with the simulator and writes DIR/metrics.json, gt.tum, est.tum, trace.csv, landscape.csv, timing.json.\n"
         "  METHOD: fixed-slow (1 rad/s), fixed-fast (8 rad/s), static:LAMBDA (lambda_obs fixed, e.g.\n"
         "  static:500), rule (lambda_obs scheduled from the LIO's degeneracy, the sweep's gain and\n"
         "  coverage: the rule-based baseline), aware (the trained int8 policy; --policy FILE for another one).\n"
         "  --record-states FILE: the policy's encoded state every frame (any method), for aware quantize.\n"
         "  --lidar-points N: keep about N returns per scan (every k-th), as aware hil-bridge sends them.\n"
         "  --record FILE.mcap: record the stack's inputs and outputs (MCAP, JSON channels Foxglove shows);\n"
         "  aware replay FILE.mcap flies the stack on them again (bit for bit with --clock sim).\n"
         "  --clock: wall (default): compute takes real time, deadlines are real; sim: compute takes no\n"
         "  simulated time, so the flight is identical on any machine (task timings and metrics.json's\n"
         "  frame_ms then read zero; timing.json's wall_frame_ms_* is the compute on the wall).\n"
         "  --mount: the sensors' mount, as key=value pairs in one argument or a file of key = value\n"
         "  lines: lidar_rpy_deg=R,P,Y (pitch > 0 looks down), lidar_xyz_m=X,Y,Z, lidar_time_offset_ms=T,\n"
         "  imu_rpy_deg=R,P,Y, estimate_calibration=off|LIST (any of rotation, translation, time: the LIO\n"
         "  refines them online). The simulator mounts the sensors so and the stack is told the same.\n"
         "  --realism: what the vehicle does that the stack does not know: LiDAR time offset and stamp\n"
         "  jitter, extrinsic error, IMU scale/cross-axis/bias/warm-up/g-sensitivity errors, LiDAR range\n"
         "  bias, dropout, dark and grazing surfaces, dust, airframe mass/drag/motor-lag errors, wind and\n"
         "  gusts. ideal (default) adds nothing; nominal, harsh, or a FILE of key = value lines over ideal\n"
         "  (`aware sim --print-realism nominal` prints a profile as such a file, with every key).\n"
         "  --whole-path: the scene's whole path (a family at the paper's length, a map's whole planned\n"
         "  path); the flight ends 2 s after the pilot reaches its end, at the latest after --duration\n"
         "  (default: 1.5x the pilot's own time to the end, plus 10 s).\n"
         "  --start-along M: start M metres along the expert path (what lies before is not flown;\n"
         "  aware train draws its episodes' starts in the first half of each path, as the paper).\n"
         "  metrics.json path_progress: the share of the pilot's plan flown (what a flawless vehicle\n"
         "  flies in the same time); below 0.8, stop_reason says why (divergence, collision,\n"
         "  pilot_timeout, corridor_held, slow).\n"
         "  --obs-guide RATIO (default 0): where a heading beyond the +-30 deg fit window scores at most\n"
         "  RATIO x J_obs(current), the MPC's yaw term pulls toward it; 0: the paper's local fit only.\n"
         "  --obs KEY=V,...: the observability score's tunables (defaults: the LIO's view, below):\n"
         "  rotation_prior_rad (0; e.g. 0.002: the gyro fixes a scan's rotation to this, so views are\n"
         "  ranked by the translation they fix), flat_gain (0; e.g. 0.1: hold the heading unless a\n"
         "  heading within +-30 deg lowers J_obs by this share), guide_ratio (as --obs-guide),\n"
         "  unknown_prior_scale (1), unknown_prior_isotropic (0..1, 0; the unknown pixels' prior\n"
         "  spread over every direction), look_at_unseen_push (0|1, 0; 1: where the corridor holds a level\n"
         "  push at unseen space, turn toward the push at up to 2 rad/s), lio_view_information (0|1, 1;\n"
         "  1: score headings by what the LIO registered when it last looked that way; 0: by the\n"
         "  panorama's normals, the paper's score), lio_view_memory_s (10), yaw_rate_max_rad_s (0: the\n"
         "  vehicle's 8 rad/s; the fastest the MPC turns for the score). metrics.json \"observability\"\n"
         "  echoes them.\n"
         "  --margin-faces: where the vehicle is already within the corridor's margin of an obstacle, the\n"
         "  face keeps the margin and the plan backs out (keep, default), only where that way is seen\n"
         "  (seen), or the face passes through the vehicle (through: the corridor before 2026-12-24).\n"
         "  --fault: lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss, lio-kick (the\n"
         "  odometry's state pushed 3 m, 0.7 m/s and 29 deg of yaw away) at mid-flight.\n"
         "  Scenes: aware scenes. The flight starts with 1.5 s of hover for the LIO's static initialisation.\n";
}

bool parse_sil_args(const std::vector<std::string>& args, SilConfig* cfg, std::string* error, bool* help) {
  *help = false;
  bool have_out = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      *help = true;
      return true;
    }
    if (a == "--progress") {
      cfg->progress = true;
      continue;
    }
    if (a == "--whole-path") {
      cfg->whole_path = true;
      continue;
    }
    if (i + 1 >= args.size()) {
      *error = "unknown or incomplete option '" + a + "'";
      return false;
    }
    const std::string v = args[++i];
    char why[256] = "";
    std::int64_t n = 0;
    double x = 0.0;
    if (a == "--scene") {
      cfg->scene = v;
    } else if (a == "--method") {
      cfg->method = v;
    } else if (a == "--seed") {
      if (!parse_int("--seed", v.c_str(), 0, INT64_MAX, &n, why, sizeof why)) return (*error = why, false);
      cfg->seed = static_cast<std::uint64_t>(n);
    } else if (a == "--duration") {
      if (!parse_real("--duration (s)", v.c_str(), 1.0, 36000.0, &x, why, sizeof why)) return (*error = why, false);
      cfg->duration_s = x;
      cfg->duration_given = true;
    } else if (a == "--out") {
      cfg->out_dir = v;
      have_out = true;
    } else if (a == "--sensor") {
      const models::LidarModel* m = models::sensor_by_name(v.c_str());
      if (m == nullptr) {
        *error = "unknown sensor '" + v + "' (" + models::kSensorNames + ")";
        return false;
      }
      cfg->sensor = *m;
    } else if (a == "--pilot") {
      if (v != "expert" && v != "wall-push") {
        *error = "unknown pilot '" + v + "' (expert, wall-push)";
        return false;
      }
      cfg->pilot = v;
    } else if (a == "--fault") {
      if (!known_fault(v)) {
        *error = "unknown fault '" + v + "' (lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss, lio-kick)";
        return false;
      }
      cfg->fault = v;
    } else if (a == "--realism") {
      if (!sim::load_realism(v, &cfg->realism, error)) return false;
    } else if (a == "--mount") {
      char mount_why[320];
      if (!board::parse_mount(v.c_str(), &cfg->mount, mount_why, sizeof mount_why)) {
        *error = mount_why;
        return false;
      }
    } else if (a == "--policy") {
      cfg->policy_file = v;
    } else if (a == "--lidar-points") {
      if (!parse_int("--lidar-points", v.c_str(), 100, 1000000, &n, why, sizeof why)) return (*error = why, false);
      cfg->lidar_points = static_cast<int>(n);
    } else if (a == "--record") {
      cfg->record_file = v;
    } else if (a == "--record-states") {
      cfg->record_states = v;
    } else if (a == "--clock") {
      if (v != "wall" && v != "sim") {
        *error = "unknown clock '" + v + "' (wall, sim)";
        return false;
      }
      cfg->clock = v == "wall" ? SilClockKind::kWall : SilClockKind::kSim;
    } else if (a == "--path") {
      cfg->path_file = v;
    } else if (a == "--start-along") {
      if (!parse_real("--start-along", v.c_str(), 0.0, 1e5, &x, why, sizeof why)) return (*error = why, false);
      cfg->start_along_m = x;
    } else if (a == "--obs-guide") {
      if (!parse_real("--obs-guide", v.c_str(), 0.0, 0.95, &x, why, sizeof why)) return (*error = why, false);
      cfg->observability.guide_ratio = x;
    } else if (a == "--margin-faces") {
      const auto* it = std::find_if(std::begin(kMarginFaces), std::end(kMarginFaces),
                                    [&](const MarginFacesName& m) { return v == m.name; });
      if (it == std::end(kMarginFaces)) return (*error = "unknown --margin-faces '" + v + "' (keep, seen, through)", false);
      cfg->margin_faces = it->value;
    } else if (a == "--obs") {
      if (!board::parse_observability(v.c_str(), &cfg->observability, why, sizeof why)) return (*error = why, false);
    } else {
      *error = "unknown option '" + a + "'";
      return false;
    }
  }
  if (!have_out) {
    *error = "--out DIR is required";
    return false;
  }
  return true;
}

int run_sil(const SilConfig& cfg, std::string* error) {
  Flight flight(cfg);
  if (const int rc = flight.setup(error); rc != 0) return rc;
  if (cfg.hooks == nullptr) {  // the configuration this flight believes, first (the trainer's workers stay quiet)
    const models::SensorMount& m = cfg.mount;
    std::fprintf(stderr,
                 "aware sim: %s LiDAR at rpy %g,%g,%g deg, xyz %g,%g,%g m, time offset %g ms; IMU at rpy %g,%g,%g deg; "
                 "estimate_calibration %s; realism %s\n",
                 cfg.sensor.name, m.lidar_rpy_deg[0], m.lidar_rpy_deg[1], m.lidar_rpy_deg[2], m.lidar_xyz_m[0],
                 m.lidar_xyz_m[1], m.lidar_xyz_m[2], m.lidar_time_offset_s * 1e3, m.imu_rpy_deg[0], m.imu_rpy_deg[1],
                 m.imu_rpy_deg[2], models::calibration_list(m).c_str(), cfg.realism.name.c_str());
  }
  const int total = flight.frames();
  for (int f = 0; f < total; ++f)
    if (!flight.step(f)) break;
  return flight.finish(error);
}

}  // namespace aware::sil
