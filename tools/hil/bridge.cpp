#include "tools/hil/bridge.hpp"

#include <poll.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "board/record/recorder.hpp"
#include "core/math.hpp"
#include "hal/can/open_bus.hpp"
#include "models/can/typed.hpp"
#include "models/messages.hpp"
#include "tools/eval/trajectory_eval.hpp"
#include "tools/sim/pilot.hpp"
#include "tools/sim/world.hpp"

namespace aware::tools::hil {
namespace {

namespace mc = models::can;
constexpr double kHover_s = 1.5;
constexpr double kVehicleRadius_m = 0.25;
constexpr std::uint64_t kEpochUs = 1000000;  // sensor time starts at 1 s, so no stamp is zero

using sim::iso;
using sim::yaw_of;
std::uint64_t us_of(double t_s) { return kEpochUs + static_cast<std::uint64_t>(std::llround(t_s * 1e6)); }

// The entry whose stamp is nearest to us, within tol_us (end() if none): stamps come back through
// the executive's clock sync a little off.
template <class T>
typename std::map<std::uint64_t, T>::iterator nearest_within(std::map<std::uint64_t, T>& m, std::uint64_t us,
                                                             std::uint64_t tol_us) {
  auto best = m.end();
  std::uint64_t best_d = tol_us;
  const auto consider = [&](typename std::map<std::uint64_t, T>::iterator it) {
    if (it == m.end()) return;
    const std::uint64_t d = it->first > us ? it->first - us : us - it->first;
    if (d <= best_d) {
      best_d = d;
      best = it;
    }
  };
  const auto hi = m.lower_bound(us);
  consider(hi);
  if (hi != m.begin()) consider(std::prev(hi));
  return best;
}
double t_of(std::uint64_t us) { return (static_cast<double>(us) - kEpochUs) * 1e-6; }
std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}

// The bus with fault injection on the way out.
struct FaultyBus {
  hal::CanBus* bus;
  const BridgeConfig& cfg;
  std::mt19937 rng;
  std::uint64_t dropped = 0, duplicated = 0, corrupted = 0;
  void send(hal::CanFrame f) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (cfg.drop > 0 && u(rng) < cfg.drop) {
      ++dropped;
      return;
    }
    if (cfg.corrupt > 0 && u(rng) < cfg.corrupt && f.len > 0) {
      f.data[rng() % f.len] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      ++corrupted;
    }
    (void)bus->send(f);
    if (cfg.duplicate > 0 && u(rng) < cfg.duplicate) {
      (void)bus->send(f);
      ++duplicated;
    }
  }
  void send(const mc::MessageDef& def, const std::uint8_t* d) {
    hal::CanFrame f;
    f.id = def.id;
    f.fd = def.id != mc::kHeartbeat.id;
    f.brs = f.fd;
    f.len = def.len;
    std::memcpy(f.data.data(), d, def.len);
    send(f);
  }
};

using Clock = std::chrono::steady_clock;

// The rig: set-up (bus, world), the wait for the executive, the flight paced to the wall clock
// (sensors out, setpoints in), the evaluation.
class Rig {
 public:
  explicit Rig(const BridgeConfig& cfg) : cfg_(cfg) {}
  int open(std::string* error);
  int wait_for_executive(std::string* error);
  void fly();
  int evaluate(std::string* error);

 private:
  void poll_bus(double t_sim);
  void on_setpoint(const hal::CanFrame& f);
  void on_estimate(const hal::CanFrame& f);
  std::map<std::uint64_t, sim::StampedPose>::iterator truth_near(std::uint64_t us);
  void apply_estimate();
  sim::Setpoint on_step(const sim::QuadState& s);
  void send_pilot_and_heartbeat(const sim::QuadState& s);
  void send_imu(const sim::ImuSample& m);
  void send_scan();
  void record_safety();
  void write_metrics(const eval::ApeStats& a, bool ape_ok) const;
  bool write_fc_log(std::string* error) const;

  const BridgeConfig& cfg_;
  hal::CanBusStorage storage_;
  hal::CanBus* raw_bus_ = nullptr;
  // The LiDAR's own handle on the bus: its scans are rendered and sent by a worker while the main
  // thread flies the next frame in real time (IMU and pilot never wait behind a render).
  hal::CanBusStorage lidar_storage_;
  hal::CanBus* lidar_raw_bus_ = nullptr;
  std::optional<FaultyBus> lidar_bus_;
  std::thread render_job_;
  std::vector<sim::Pose> poses_, scan_poses_;
  std::vector<sim::LidarPoint> scan_;
  double scan_t0_s_ = 0.0;
  std::mutex rec_mutex_;  // the recorder: main thread (IMU, pilot, truth) and the worker (scans)
  std::optional<FaultyBus> bus_;
  sim::Flight fl_;
  std::optional<sim::NearestIndex> index_;
  std::optional<sim::ExpertPilot> expert_;
  std::optional<sim::WallPushPilot> wall_;
  Eigen::Isometry3d T_WL_ = Eigen::Isometry3d::Identity(), T_map_ = Eigen::Isometry3d::Identity();
  std::uint8_t hb_seq_ = 0, imu_seq_ = 0, pilot_seq_ = 0;
  Clock::time_point t_wall0_;
  sim::Setpoint hold_, current_;
  bool have_sp_ = false;
  mc::SetpointMsg last_sp_;
  std::map<std::uint64_t, Eigen::Isometry3d> est_by_stamp_;  // executive estimates (L frame)
  // The true body-frame velocity at each IMU stamp sent (the last 2 s), against which ODOMETRY's is
  // compared (in the body frame: independent of the estimate's drift in position and yaw).
  std::map<std::uint64_t, Eigen::Vector3d> v_body_by_imu_us_;
  std::uint64_t odometry_rx_ = 0, odometry_matched_ = 0, odometry_resets_seen_ = 0;
  std::uint8_t last_odometry_reset_ = 0;
  double odometry_v_err_sq_ = 0.0;
  std::vector<double> odometry_latency_us_;
  // Each ODOMETRY frame's age on arrival here from the moment its IMU frame was sent, both on this
  // process's monotonic clock (no clock sync in between): what a flight controller on the bus sees.
  std::map<std::uint64_t, std::int64_t> imu_sent_ns_by_us_;
  std::vector<double> odometry_age_us_;
  void on_odometry(const hal::CanFrame& f);
  // The truth at every scan end. The executive maps our stamps through its clock sync and back, so
  // a stamp may come back a little off: the nearest scan end within 5 ms is the one.
  std::map<std::uint64_t, sim::StampedPose> truth_by_stamp_;
  models::SensorMount true_mount_;  // the rig's: the told mount with realism's errors
  std::optional<sim::LidarStamps> stamps_;
  std::uint64_t setpoints_rx_ = 0, setpoints_hold_ = 0, estimates_rx_ = 0, status_rx_ = 0, malformed_ = 0,
                status_unsafe_ = 0, status_pilot_stale_ = 0;
  std::vector<double> frame_ms_, decision_ms_;
  mc::StatusMsg last_status_;
  std::array<std::uint64_t, aware::msg::kHoldReasons> status_hold_{};  // STATUS frames by hold_reason (msg::HoldReason)
  double next_stick_ = 0.0, next_hb_ = 0.0, fc_last_seen_ = 0.0;
  double lag_max_s_ = 0.0;  // how far the simulation fell behind the wall clock (real time kept?)
  double fault_t_ = 0.0;
  double min_clearance_ = 1e9, yaw_rate_abs_ = 0.0;
  int collisions_ = 0, flying_frames_ = 0;
  bool in_collision_ = false, fc_lost_ = false;
  std::uint16_t scan_seq_ = 0;
  std::uint8_t transfer_id_ = 0;
  std::uint64_t sectors_tx_ = 0, lidar_frames_tx_ = 0, points_tx_ = 0;
  sim::Frame frame_;
  // What the simulated flight controller flew on, at 100 Hz: written as fc_log.csv.
  struct FcRow {
    double t_s;
    Eigen::Vector3d p_world_m, v_world_m_s, sp_p_world_m, sp_v_world_m_s, sp_a_world_m_s2;
    double yaw_rad, sp_yaw_rad;
    bool hold;
  };
  std::vector<FcRow> fc_log_;
  double next_fc_log_s_ = 0.0;
  std::vector<mc::SectorPoint> sector_;
  std::array<std::array<std::uint8_t, 64>, mc::kMaxTransferFrames> frames_buf_{};
  // --record: what the rig sent (before the bus's quantisation) and the truth, on the rig's clock.
  std::optional<record::Recorder> rec_;
  std::vector<tasks::TimedPoint> rec_points_;
  bool have_pending_truth_ = false;
  record::TruthSample pending_truth_{};  // the last scan's end: written once its estimate can be out
  static TimeNs rig_ns(double t_s) { return TimeNs(static_cast<std::int64_t>(us_of(t_s)) * 1000); }
  bool open_recording(std::string* error);
};

bool Rig::open_recording(std::string* error) {
  record::RecordConfig rc;
  rc.board = "rig";
  rc.method.clear();  // the rig does not know what the executive flies: aware replay --method says
  rc.sensor = cfg_.sensor.name;
  rc.mount = cfg_.mount;
  rc.observability = tasks::ObservabilityConfig{};
  rc.clock = "wall";
  rc.start_ns = rig_ns(0.0).ns;
  record::set_world_from_lio(&rc, T_WL_);
  rc.extra = {{"scene", cfg_.scene}, {"seed", std::to_string(cfg_.seed)}, {"realism", cfg_.realism.name},
              {"can", cfg_.can}, {"lidar_points", std::to_string(cfg_.lidar_points)}};
  rec_.emplace();
  return rec_->open(cfg_.record_file, rc, nullptr, error);
}

int Rig::open(std::string* error) {
  if (cfg_.out_dir.empty()) {
    *error = "--out DIR is required";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(cfg_.out_dir, ec);
  if (ec) {
    *error = cfg_.out_dir + ": cannot create the output directory";
    return 2;
  }
  char why[256] = "";
  if (hal::open_can_bus(cfg_.can.c_str(), &storage_, &raw_bus_, why, sizeof(why)) != Status::kOk) {
    *error = why;
    return 2;
  }
  bus_.emplace(FaultyBus{raw_bus_, cfg_, std::mt19937(static_cast<unsigned>(cfg_.seed))});
  if (hal::open_can_bus(cfg_.can.c_str(), &lidar_storage_, &lidar_raw_bus_, why, sizeof(why)) != Status::kOk) {
    *error = why;
    return 2;
  }
  lidar_bus_.emplace(FaultyBus{lidar_raw_bus_, cfg_, std::mt19937(static_cast<unsigned>(cfg_.seed) + 1u)});
  true_mount_ = sim::true_mount(cfg_.mount, cfg_.realism, cfg_.seed);
  stamps_.emplace(cfg_.realism, true_mount_, cfg_.seed);
  if (!sim::open_flight(cfg_.scene, cfg_.seed, cfg_.duration_s * 1.6 + 20.0, "", cfg_.sensor, &fl_, error,
                        true_mount_, sim::draw_vehicle(cfg_.realism, cfg_.sensor, cfg_.seed))) {
    return 2;
  }
  const sim::Scene& scene = fl_.scene;
  index_.emplace(scene.points, 0.5);
  expert_.emplace(scene.path, sim::PilotConfig{.seed = cfg_.seed});
  wall_.emplace(*index_, 1.0);
  T_WL_ = iso(Eigen::AngleAxisd(fl_.yaw0_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix(), scene.path[0]);
  T_map_ = T_WL_;
  hold_.p_world_m = scene.path[0];
  hold_.yaw_rad = fl_.yaw0_rad;
  current_ = hold_;
  fault_t_ = kHover_s + cfg_.duration_s / 2;
  if (!cfg_.record_file.empty() && !open_recording(error)) return 2;
  return 0;
}

int Rig::wait_for_executive(std::string* error) {
  const auto wait0 = Clock::now();
  bool fc_up = false;
  while (!fc_up && std::chrono::duration<double>(Clock::now() - wait0).count() < cfg_.fc_timeout_s) {
    std::uint8_t d[64];
    mc::HeartbeatMsg hb{mc::kNodeHil, 1, hb_seq_++, 0};
    if (mc::encode(hb, d)) bus_->send(mc::kHeartbeat, d);
    hal::CanFrame f;
    pollfd p{raw_bus_->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 100);
    while (raw_bus_->receive(&f) == Status::kOk)
      if (f.id == mc::kHeartbeat.id) {
        mc::HeartbeatMsg m;
        fc_up = mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.node_id == mc::kNodeFlightComputer;
      }
  }
  if (!fc_up) {
    *error = "no executive on " + cfg_.can + " (no flight-computer heartbeat within " + jnum(cfg_.fc_timeout_s) +
             " s; start aware-hil first)";
    return 1;
  }
  if (cfg_.progress) {
    std::fprintf(stderr, "aware hil-bridge: executive found on %s, flying %s\n", cfg_.can.c_str(), cfg_.scene.c_str());
  }
  return 0;
}

void Rig::on_setpoint(const hal::CanFrame& f) {
  mc::SetpointMsg m;
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++malformed_;
    return;
  }
  ++setpoints_rx_;
  if (m.hold) ++setpoints_hold_;
  if (m.valid) {
    last_sp_ = m;
    have_sp_ = true;
  }
}

void Rig::on_estimate(const hal::CanFrame& f) {
  mc::EstimateMsg m;
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++malformed_;
    return;
  }
  ++estimates_rx_;
  Eigen::Quaterniond q(m.q_xyzw[3], m.q_xyzw[0], m.q_xyzw[1], m.q_xyzw[2]);
  est_by_stamp_[m.stamp_us] = iso(q.normalized().toRotationMatrix(), Eigen::Vector3d(m.p[0], m.p[1], m.p[2]));
}

void Rig::poll_bus(double t_sim) {
  hal::CanFrame f;
  while (raw_bus_->receive(&f) == Status::kOk) {
    if (f.id == mc::kSetpoint.id) {
      on_setpoint(f);
    } else if (f.id == mc::kEstimate.id) {
      on_estimate(f);
    } else if (f.id == mc::kOdometry.id) {
      on_odometry(f);
    } else if (f.id == mc::kStatus.id) {
      if (mc::decode(f.data.data(), f.len, &last_status_) == Status::kOk) {
        ++status_rx_;
        if (last_status_.safe_action != 0 || last_status_.exec_mode != 0) ++status_unsafe_;
        if (last_status_.flags & mc::kStatusPilotStale) ++status_pilot_stale_;
        if (last_status_.hold_reason < status_hold_.size()) ++status_hold_[last_status_.hold_reason];
      }
    } else if (f.id == mc::kTiming.id) {
      mc::TimingMsg m;
      if (mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.frame_us > 0) {
        frame_ms_.push_back(m.frame_us * 1e-3);
        decision_ms_.push_back(m.decision_us * 1e-3);
      }
    } else if (f.id == mc::kHeartbeat.id) {
      fc_last_seen_ = t_sim;
    }
  }
}

std::map<std::uint64_t, sim::StampedPose>::iterator Rig::truth_near(std::uint64_t us) {
  return nearest_within(truth_by_stamp_, us, 5000);
}

void Rig::apply_estimate() {  // fly the estimate: the newest one maps setpoints through its error (as aware sim)
  if (est_by_stamp_.empty()) return;
  const auto& [stamp, T_L_est] = *est_by_stamp_.rbegin();
  const auto it = truth_near(stamp);
  if (it == truth_by_stamp_.end()) return;
  const Eigen::Isometry3d T_W_est = T_WL_ * T_L_est;
  const Eigen::Isometry3d T_W_true = iso(it->second.q_world_body.toRotationMatrix(), it->second.p_world_m);
  T_map_ = T_W_true * T_W_est.inverse() * T_WL_;
}

void Rig::send_pilot_and_heartbeat(const sim::QuadState& s) {
  if (s.t_s + 1e-9 >= next_stick_) {
    next_stick_ += 0.02;
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    if (s.t_s >= kHover_s) {
      const sim::StickCommand c =
          cfg_.pilot == "wall-push" ? wall_->command(s.p_world_m, 0.02) : expert_->command(s.p_world_m, 0.02);
      v = T_map_.linear().transpose() * c.v_world_mps;
    }
    const bool lost = cfg_.pilot_loss && s.t_s >= fault_t_ && s.t_s < fault_t_ + 2.0;
    mc::PilotMsg m;
    for (int i = 0; i < 3; ++i) m.v_m_s[i] = v[i];
    m.seq = pilot_seq_++;
    std::uint8_t d[64];
    if (!lost && mc::encode(m, d)) {
      bus_->send(mc::kPilot, d);
      if (rec_) {
        const std::lock_guard<std::mutex> lock(rec_mutex_);
        rec_->pilot_command({v, 0.0}, rig_ns(s.t_s));
        rec_->pilot_heard(rig_ns(s.t_s));
      }
    }
  }
  if (s.t_s + 1e-9 >= next_hb_) {
    next_hb_ += 0.1;
    mc::HeartbeatMsg hb{mc::kNodeHil, 2, hb_seq_++, static_cast<std::uint32_t>(s.t_s * 1000)};
    std::uint8_t d[64];
    if (mc::encode(hb, d)) bus_->send(mc::kHeartbeat, d);
  }
}

sim::Setpoint Rig::on_step(const sim::QuadState& s) {
  // Real time: wait for the wall clock to reach the simulated time.
  const auto due = t_wall0_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.t_s));
  const auto now_wall = Clock::now();
  if (now_wall < due) {
    std::this_thread::sleep_until(due);
  } else {
    lag_max_s_ = std::max(lag_max_s_, std::chrono::duration<double>(now_wall - due).count());
  }
  poll_bus(s.t_s);
  send_pilot_and_heartbeat(s);
  if (have_sp_ && s.t_s >= kHover_s) {
    const auto& sp = last_sp_;
    current_.p_world_m = T_map_ * Eigen::Vector3d(sp.p[0], sp.p[1], sp.p[2]);
    current_.v_world_mps = T_map_.linear() * Eigen::Vector3d(sp.v[0], sp.v[1], sp.v[2]);
    current_.a_world_mps2 = T_map_.linear() * Eigen::Vector3d(sp.a[0], sp.a[1], sp.a[2]);
    current_.yaw_rad = std::remainder(sp.yaw_rad + yaw_of(T_map_.linear()), 2 * aware::kPi);
    current_.yaw_rate_rps = sp.yaw_rate_rad_s;
  }
  const sim::Setpoint& out = s.t_s >= kHover_s ? current_ : hold_;
  if (s.t_s >= next_fc_log_s_) {
    next_fc_log_s_ = s.t_s + 0.01;
    fc_log_.push_back({s.t_s, s.p_world_m, s.v_world_mps, out.p_world_m, out.v_world_mps, out.a_world_mps2,
                       yaw_of(s.q_world_body.toRotationMatrix()), out.yaw_rad, have_sp_ && last_sp_.hold});
  }
  return out;
}

void Rig::send_imu(const sim::ImuSample& m) {
  mc::ImuMsg x;
  x.stamp_us = us_of(m.t_s);
  for (int i = 0; i < 3; ++i) {
    x.gyro_rad_s[i] = m.gyro_rps[i];
    x.accel_m_s2[i] = m.accel_mps2[i];
  }
  x.seq = imu_seq_++;
  std::uint8_t d[64];
  if (mc::encode(x, d)) {
    // Read before the send: a real-time board on this CPU may preempt us inside it and answer at once.
    imu_sent_ns_by_us_[x.stamp_us] =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    bus_->send(mc::kImu, d);
    while (imu_sent_ns_by_us_.begin()->first + 2000000 < x.stamp_us) imu_sent_ns_by_us_.erase(imu_sent_ns_by_us_.begin());
  }
  if (rec_) {
    const std::lock_guard<std::mutex> lock(rec_mutex_);
    rec_->imu({TimeNs(static_cast<std::int64_t>(x.stamp_us) * 1000), m.gyro_rps, m.accel_mps2}, rig_ns(m.t_s));
  }
  const sim::QuadState& s = fl_.world->vehicle().state();
  v_body_by_imu_us_[x.stamp_us] = s.q_world_body.conjugate() * s.v_world_mps;
  while (!v_body_by_imu_us_.empty() && v_body_by_imu_us_.begin()->first + 2000000 < x.stamp_us) {
    v_body_by_imu_us_.erase(v_body_by_imu_us_.begin());
  }
}

void Rig::on_odometry(const hal::CanFrame& f) {
  mc::OdometryMsg m;
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++malformed_;
    return;
  }
  ++odometry_rx_;
  odometry_latency_us_.push_back(m.latency_us);
  const auto sent = imu_sent_ns_by_us_.find(m.stamp_us);
  if (sent != imu_sent_ns_by_us_.end()) {
    const std::int64_t arrived_ns =
        f.rx_time.ns > 0 ? f.rx_time.ns
                         : std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    odometry_age_us_.push_back(static_cast<double>(arrived_ns - sent->second) * 1e-3);
  }
  if (odometry_rx_ > 1 && m.reset_counter != last_odometry_reset_) ++odometry_resets_seen_;
  last_odometry_reset_ = m.reset_counter;
  const auto it = nearest_within(v_body_by_imu_us_, m.stamp_us, 2500);  // IMU stamps are 5 ms apart
  if (it == v_body_by_imu_us_.end()) return;
  const Eigen::Quaterniond q(m.q_xyzw[3], m.q_xyzw[0], m.q_xyzw[1], m.q_xyzw[2]);
  const Eigen::Vector3d v_body = q.normalized().conjugate() * Eigen::Vector3d(m.v[0], m.v[1], m.v[2]);
  odometry_v_err_sq_ += (v_body - it->second).squaredNorm();
  ++odometry_matched_;
}

void Rig::send_scan() {  // decimated to the bus budget, in 5 ms sectors
  const double period_s = fl_.world->period_s();
  const std::size_t n = scan_.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + cfg_.lidar_points - 1) / std::max(1, cfg_.lidar_points));
  // The LiDAR's clock: the true time offset behind the IMU's (aware-hil knows the mount's), and jitter.
  const double stamp_s = stamps_->scan_stamp_s(scan_t0_s_);
  constexpr int kSectors = 20;
  const double sector_s = period_s / kSectors;
  rec_points_.clear();
  for (int sct = 0; sct < kSectors; ++sct) {
    sector_.clear();
    for (std::size_t i = 0; i < n; i += stride) {
      const auto& p = scan_[i];
      if (p.dt_s >= sct * sector_s && (p.dt_s < (sct + 1) * sector_s || sct == kSectors - 1))
        sector_.push_back({p.x_m, p.y_m, p.z_m, stamps_->point_dt_s(p.dt_s - sct * sector_s)});
    }
    if (sector_.size() > static_cast<std::size_t>(mc::kMaxSectorPoints)) sector_.resize(mc::kMaxSectorPoints);
    mc::SectorHeader h;
    h.scan_seq = scan_seq_;
    h.sector = static_cast<std::uint8_t>(sct);
    h.flags = sct == kSectors - 1 ? 1 : 0;
    h.scan_start_us = us_of(stamp_s);
    h.sector_offset_us = static_cast<std::uint32_t>(std::llround(sct * sector_s * 1e6));
    h.scan_duration_10us = static_cast<std::uint16_t>(std::llround(period_s * 1e5));
    const int nf = mc::encode_sector(h, sector_.data(), static_cast<int>(sector_.size()), transfer_id_++,
                                     frames_buf_.data(), mc::kMaxTransferFrames, nullptr);
    for (int i = 0; i < nf; ++i) {
      hal::CanFrame f;
      f.id = mc::kLidarBlock.id;
      f.fd = f.brs = true;
      f.len = 64;
      f.data = frames_buf_[static_cast<std::size_t>(i)];
      lidar_bus_->send(f);
    }
    ++sectors_tx_;
    lidar_frames_tx_ += static_cast<std::uint64_t>(nf);
    points_tx_ += sector_.size();
    if (rec_) {  // as aware-hil puts the scan together: the sector's offset plus the point's time in it
      for (const auto& p : sector_)
        rec_points_.push_back({p.x, p.y, p.z, static_cast<float>(h.sector_offset_us * 1e-6) + p.t_s});
    }
  }
  ++scan_seq_;
  if (rec_) {
    const std::lock_guard<std::mutex> lock(rec_mutex_);
    rec_->scan(TimeNs(static_cast<std::int64_t>(us_of(stamp_s)) * 1000), DurationNs::from_s(period_s),
               rec_points_.data(), rec_points_.size(), rig_ns(scan_t0_s_ + period_s));
  }
}

void Rig::record_safety() {
  const sim::QuadState& qs = fl_.world->vehicle().state();
  const double clearance = index_->nearest(qs.p_world_m, 3.0);
  if (frame_.t0_s >= kHover_s) {
    min_clearance_ = std::min(min_clearance_, clearance);
    yaw_rate_abs_ += std::fabs(qs.w_body_rps.z());
    ++flying_frames_;
  }
  if (clearance < kVehicleRadius_m && !in_collision_) ++collisions_;
  in_collision_ = clearance < kVehicleRadius_m;
}

void Rig::fly() {
  t_wall0_ = Clock::now();
  sim::World& world = *fl_.world;
  const int total = static_cast<int>(std::ceil((cfg_.duration_s + kHover_s) * cfg_.sensor.rate_hz));
  for (int k = 0; k < total && !fc_lost_; ++k) {
    world.advance_dynamics([this](const sim::QuadState& s) { return on_step(s); }, &frame_,
                           [this](const sim::ImuSample& m) { send_imu(m); }, &poses_);
    const double t_end = frame_.t0_s + world.period_s();
    truth_by_stamp_[us_of(t_end)] = frame_.truth.back();
    apply_estimate();
    record_safety();
    if (rec_) {  // the previous scan's truth, now that the executive has had a frame for it
      const std::lock_guard<std::mutex> lock(rec_mutex_);
      if (have_pending_truth_) rec_->truth(pending_truth_, rig_ns(t_end));
      const sim::StampedPose& tr = frame_.truth.back();
      pending_truth_.t_s = static_cast<double>(us_of(tr.t_s)) * 1e-6;  // on the rig's clock, as the estimates
      for (int i = 0; i < 3; ++i) pending_truth_.p_world_m[i] = tr.p_world_m[i];
      const Eigen::Quaterniond& q = tr.q_world_body;
      pending_truth_.q_world_body[0] = q.x(), pending_truth_.q_world_body[1] = q.y();
      pending_truth_.q_world_body[2] = q.z(), pending_truth_.q_world_body[3] = q.w();
      pending_truth_.yaw_rate_rad_s = world.vehicle().state().w_body_rps.z();
      pending_truth_.clearance_m = index_->nearest(world.vehicle().state().p_world_m, 3.0);
      have_pending_truth_ = true;
    }
    if (render_job_.joinable()) render_job_.join();  // the last scan is out (a render takes a tenth of a frame)
    scan_poses_.swap(poses_);
    scan_t0_s_ = frame_.t0_s;
    render_job_ = std::thread([this] {
      // Below the thread that keeps real time: a render that shares its core yields to the IMU.
      (void)setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
      scan_.clear();  // render() appends
      fl_.world->render(scan_t0_s_, scan_poses_, &scan_);
      send_scan();
    });
    if (t_end > 3.0 && t_end - fc_last_seen_ > 3.0) fc_lost_ = true;
    if (cfg_.progress && k % 20 == 0) {
      std::fprintf(stderr, "\r%s: %5.1f / %.0f s", cfg_.scene.c_str(), t_end, cfg_.duration_s + kHover_s);
    }
  }
  if (render_job_.joinable()) render_job_.join();
  if (cfg_.progress) std::fprintf(stderr, "\n");
  const auto drain_until = Clock::now() + std::chrono::milliseconds(300);  // let the last frames arrive
  while (Clock::now() < drain_until) {
    poll_bus(1e9);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

double pct(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1))];
}

void Rig::write_metrics(const eval::ApeStats& a, bool ape_ok) const {
  const auto& bs = raw_bus_->stats();
  std::ofstream m(cfg_.out_dir + "/metrics.json");
  m << "{\"scene\": \"" << cfg_.scene << "\", \"method\": \"hil\", \"seed\": " << cfg_.seed
    << ", \"duration_s\": " << jnum(cfg_.duration_s) << ", \"path_length_m\": " << jnum(a.path_length_m)
    << ", \"ape_rmse_m\": " << jnum(ape_ok ? a.rmse_m : NAN) << ", \"ape_mean_m\": " << jnum(ape_ok ? a.mean_m : NAN)
    << ", \"ape_median_m\": " << jnum(ape_ok ? a.median_m : NAN) << ", \"ape_max_m\": " << jnum(ape_ok ? a.max_m : NAN)
    << ", \"drift_rate_pct\": " << jnum(ape_ok ? a.drift_rate_pct : NAN) << ", \"min_clearance_m\": " << jnum(min_clearance_)
    << ", \"collisions\": " << collisions_ << ", \"frames\": " << frame_ms_.size()
    << ", \"deadline_misses\": " << last_status_.deadline_misses << ", \"frame_ms_p99\": " << jnum(pct(frame_ms_, 0.99))
    << ", \"frame_ms_max\": " << jnum(pct(frame_ms_, 1.0)) << ", \"decision_ms_p99\": " << jnum(pct(decision_ms_, 0.99))
    << ", \"yaw_rate_abs_mean\": " << jnum(flying_frames_ ? yaw_rate_abs_ / flying_frames_ : 0.0)
    << ", \"diverged\": " << (!ape_ok || last_status_.lio_phase == 2 ? "true" : "false")
    << ", \"odometry_rx\": " << odometry_rx_ << ", \"odometry_matched\": " << odometry_matched_
    << ", \"odometry_vel_rmse_m_s\": "
    << jnum(odometry_matched_ > 0 ? std::sqrt(odometry_v_err_sq_ / static_cast<double>(odometry_matched_)) : NAN)
    << ", \"odometry_latency_us_p50\": " << jnum(pct(odometry_latency_us_, 0.5))
    << ", \"odometry_latency_us_p99\": " << jnum(pct(odometry_latency_us_, 0.99))
    << ", \"odometry_age_us_p50\": " << jnum(pct(odometry_age_us_, 0.5))
    << ", \"odometry_age_us_p99\": " << jnum(pct(odometry_age_us_, 0.99))
    << ", \"odometry_age_us_max\": " << jnum(pct(odometry_age_us_, 1.0))
    << ", \"odometry_resets_seen\": " << odometry_resets_seen_
    << ", \"estimates_rx\": " << estimates_rx_ << ", \"setpoints_rx\": " << setpoints_rx_
    << ", \"setpoints_hold\": " << setpoints_hold_ << ", \"status_not_nominal\": " << status_unsafe_
    << ", \"status_pilot_stale\": " << status_pilot_stale_ << ", \"status_rx\": " << status_rx_
    << ", \"status_hold_obstacle\": " << status_hold_[1] << ", \"status_hold_unseen\": "
    << status_hold_[2] + status_hold_[3] + status_hold_[4] << ", \"status_hold_unseen_above\": " << status_hold_[3]
    << ", \"status_hold_unseen_below\": " << status_hold_[4] << ", \"lio_resets\": " << static_cast<int>(last_status_.lio_resets)
    << ", \"malformed_rx\": " << malformed_ + bs.rx_malformed << ", \"sectors_tx\": " << sectors_tx_
    << ", \"lidar_frames_tx\": " << lidar_frames_tx_ << ", \"lidar_points_tx\": " << points_tx_
    << ", \"frames_dropped\": " << bus_->dropped + lidar_bus_->dropped
    << ", \"frames_duplicated\": " << bus_->duplicated + lidar_bus_->duplicated
    << ", \"frames_corrupted\": " << bus_->corrupted + lidar_bus_->corrupted
    << ", \"tx_dropped\": " << bs.tx_dropped + lidar_raw_bus_->stats().tx_dropped
    << ", \"rig_lag_max_ms\": " << jnum(lag_max_s_ * 1e3) << ", \"executive_lost\": " << (fc_lost_ ? "true" : "false")
    << ", \"last_safe_action\": " << static_cast<int>(last_status_.safe_action) << "}\n";
}

bool Rig::write_fc_log(std::string* error) const {
  const std::string path = cfg_.out_dir + "/fc_log.csv";
  std::ofstream f(path);
  f << "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,yaw_rad,sp_x_m,sp_y_m,sp_z_m,sp_vx_m_s,sp_vy_m_s,sp_vz_m_s,"
       "sp_ax_m_s2,sp_ay_m_s2,sp_az_m_s2,sp_yaw_rad,hold\n";
  char line[512];
  for (const FcRow& r : fc_log_) {
    std::snprintf(line, sizeof line,
                  "%.3f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d\n",
                  r.t_s, r.p_world_m.x(), r.p_world_m.y(), r.p_world_m.z(), r.v_world_m_s.x(), r.v_world_m_s.y(),
                  r.v_world_m_s.z(), r.yaw_rad, r.sp_p_world_m.x(), r.sp_p_world_m.y(), r.sp_p_world_m.z(),
                  r.sp_v_world_m_s.x(), r.sp_v_world_m_s.y(), r.sp_v_world_m_s.z(), r.sp_a_world_m_s2.x(),
                  r.sp_a_world_m_s2.y(), r.sp_a_world_m_s2.z(), r.sp_yaw_rad, r.hold ? 1 : 0);
    f << line;
  }
  if (!f) *error = "cannot write " + path;
  return static_cast<bool>(f);
}

int Rig::evaluate(std::string* error) {
  if (rec_) {
    const std::uint64_t bytes = rec_->bytes();
    if (!rec_->close(error)) return 2;
    std::fprintf(stderr, "aware hil-bridge: recorded %.1f MB to %s\n", bytes / 1e6, cfg_.record_file.c_str());
  }
  // The estimates the executive reported, against the truth at the same scan ends.
  eval::Trajectory gt, est;
  for (const auto& [stamp, T_L] : est_by_stamp_) {
    const auto it = truth_near(stamp);
    if (it == truth_by_stamp_.end()) continue;
    const Eigen::Isometry3d T_W = T_WL_ * T_L;
    gt.push_back(it->second);
    est.push_back({t_of(it->first), T_W.translation(), Eigen::Quaterniond(T_W.linear())});
  }
  eval::ApeStats a;
  std::string ape_error;
  const bool ape_ok = eval::ape(est, gt, true, &a, &ape_error);
  if (!sim::write_tum(cfg_.out_dir + "/gt.tum", gt, error) || !sim::write_tum(cfg_.out_dir + "/est.tum", est, error)) {
    return 2;
  }
  if (!write_fc_log(error)) return 2;
  write_metrics(a, ape_ok);
  if (!ape_ok) {
    *error = "no usable estimates from the executive: " + ape_error;
    return 1;
  }
  return fc_lost_ ? 1 : 0;
}

}  // namespace

int run_bridge(const BridgeConfig& cfg, std::string* error) {
  const auto rig = std::make_unique<Rig>(cfg);  // large: the bus storage, the world
  if (const int rc = rig->open(error); rc != 0) return rc;
  if (const int rc = rig->wait_for_executive(error); rc != 0) return rc;
  rig->fly();
  return rig->evaluate(error);
}

}  // namespace aware::tools::hil
