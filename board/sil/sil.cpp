#include "board/sil/sil.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "board/common/stack.hpp"
#include "hal/linux/static_memory.hpp"
#include "tools/quantize/states_io.hpp"
#include "tools/eval/trajectory_eval.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/world.hpp"

namespace aware::board {
namespace {

// Lockstep time. The simulator sets the time at every tick; with the wall clock (default), now()
// moves on with real time while the executive runs, so task timings and deadlines are real. With
// the simulated clock compute takes no time: the flight is the same on any machine and under a
// sanitizer (which runs the stack 10x slower and would miss every deadline). Faults shift the
// time (a clock jump) or stall it once (an overrun) in both.
class SilClock final : public Clock {
 public:
  explicit SilClock(bool real_compute) : real_compute_(real_compute) {}
  TimeNs now() const override {
    const auto real = real_compute_ ? std::chrono::steady_clock::now() - mark_ : std::chrono::nanoseconds(0);
    TimeNs t = sim_ + DurationNs(std::chrono::duration_cast<std::chrono::nanoseconds>(real).count()) + offset_;
    if (stall_armed_) {
      stall_armed_ = false;
      offset_ = offset_ + stall_;
      t = t + stall_;
    }
    return t;
  }
  Status sleep_until(TimeNs) override { return Status::kOk; }
  void set(TimeNs sim) {
    sim_ = sim;
    mark_ = std::chrono::steady_clock::now();
  }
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

constexpr double kVehicleRadius_m = 0.25;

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
         f == "overrun" || f == "pilot-loss";
}

}  // namespace

const char* sil_usage() {
  return "usage: aware sim --scene NAME|map:PATH --method METHOD --seed K --duration SECONDS --out DIR\n"
         "                 [--sensor avia|mid70|mid360] [--pilot expert|wall-push] [--fault NAME]\n"
         "                 [--policy FILE] [--path FILE] [--record-states FILE] [--lidar-points N]\n"
         "                 [--clock wall|sim] [--progress]\n"
         "  Flies the onboard stack (LIO, perception, observability, corridor, MPC, output) in lockstep\n"
         "  with the simulator and writes DIR/metrics.json, gt.tum, est.tum, trace.csv, timing.json.\n"
         "  METHOD: fixed-slow (1 rad/s), fixed-fast (8 rad/s), static:LAMBDA (lambda_obs fixed, e.g.\n"
         "  static:500), aware (the trained int8 policy; --policy FILE for another one).\n"
         "  --record-states FILE: the policy's encoded state every frame (any method), for aware quantize.\n"
         "  --lidar-points N: keep about N returns per scan (every k-th), as aware hil-bridge sends them.\n"
         "  --clock: wall (default): compute takes real time, deadlines are real; sim: compute takes no\n"
         "  simulated time, so the flight is identical on any machine (task timings then read zero).\n"
         "  --fault: lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss (at mid-flight).\n"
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
    if (i + 1 >= args.size()) {
      *error = "unknown or incomplete option '" + a + "'";
      return false;
    }
    const std::string v = args[++i];
    char* end = nullptr;
    if (a == "--scene") {
      cfg->scene = v;
    } else if (a == "--method") {
      cfg->method = v;
    } else if (a == "--seed") {
      const unsigned long long s = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0') {
        *error = "--seed must be a non-negative integer, got '" + v + "'";
        return false;
      }
      cfg->seed = s;
    } else if (a == "--duration") {
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(d >= 1.0 && d <= 36000.0)) {
        *error = "--duration must be in [1, 36000] s, got '" + v + "'";
        return false;
      }
      cfg->duration_s = d;
    } else if (a == "--out") {
      cfg->out_dir = v;
      have_out = true;
    } else if (a == "--sensor") {
      if (v == "avia") cfg->sensor = models::kAvia;
      else if (v == "mid70") cfg->sensor = models::kMid70;
      else if (v == "mid360") cfg->sensor = models::kMid360;
      else {
        *error = "unknown sensor '" + v + "' (avia, mid70, mid360)";
        return false;
      }
    } else if (a == "--pilot") {
      if (v != "expert" && v != "wall-push") {
        *error = "unknown pilot '" + v + "' (expert, wall-push)";
        return false;
      }
      cfg->pilot = v;
    } else if (a == "--fault") {
      if (!known_fault(v)) {
        *error = "unknown fault '" + v + "' (lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss)";
        return false;
      }
      cfg->fault = v;
    } else if (a == "--policy") {
      cfg->policy_file = v;
    } else if (a == "--lidar-points") {
      char* stop = nullptr;
      const long n = std::strtol(v.c_str(), &stop, 10);
      if (v.empty() || *stop != '\0' || n < 100 || n > 1000000) {
        *error = "--lidar-points must be an integer in [100, 1000000], got '" + v + "'";
        return false;
      }
      cfg->lidar_points = static_cast<int>(n);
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
  // Method -> the stack's configuration.
  StackConfig sc;
  sc.sensor = cfg.sensor;
  if (cfg.method == "fixed-slow" || cfg.method == "fixed-fast") {
    sc.yaw_mode = tasks::YawMode::kFixedRate;
    sc.fixed_yaw_rate_rad_s = cfg.method == "fixed-slow" ? 1.0 : 8.0;
  } else if (cfg.method.rfind("static:", 0) == 0) {
    char* end = nullptr;
    const std::string v = cfg.method.substr(7);
    const double lambda = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !(lambda >= 0.0 && lambda <= 1e5)) {
      *error = "static:LAMBDA needs a lambda_obs in [0, 100000], got '" + v + "'";
      return 2;
    }
    sc.yaw_mode = tasks::YawMode::kObservability;
    sc.static_weights.lambda_obs = lambda;
  } else if (cfg.method == "aware") {
    sc.yaw_mode = tasks::YawMode::kObservability;  // the policy sets the weights, lambda_obs included
    } else {
    *error = "unknown method '" + cfg.method + "' (fixed-slow, fixed-fast, static:LAMBDA, aware)";
    return 2;
  }
  if (!known_fault(cfg.fault)) {
    *error = "unknown fault '" + cfg.fault + "'";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(cfg.out_dir, ec);
  if (ec || !std::filesystem::is_directory(cfg.out_dir)) {
    *error = cfg.out_dir + ": cannot create the output directory";
    return 2;
  }

  // The world.
  constexpr double kHover_s = 1.5;
  sim::Flight fl;
  // The pilot flies at most 1.5 m/s: the scene is made long enough for the whole flight.
  if (!sim::open_flight(cfg.scene, cfg.seed, cfg.duration_s * 1.6 + 20.0, cfg.path_file, cfg.sensor, &fl, error)) return 2;
  const sim::Scene& scene = fl.scene;
  sim::World& world = *fl.world;
  const double yaw0 = fl.yaw0_rad;
  const sim::NearestIndex index(scene.points, 0.5);
  sim::ExpertPilot expert(scene.path, sim::PilotConfig{.seed = cfg.seed});
  sim::WallPushPilot wall(index, 1.0);

  // The onboard stack (large: mapped once here, in huge pages where the kernel has them; static on
  // a flight board).
  hal::StaticBox<Stack> stack;
  if (!stack) {
    *error = "cannot map memory for the onboard stack";
    return 2;
  }
  stack->configure(sc);
  if (cfg.hooks != nullptr) {
    stack->action_source.ctx = cfg.hooks;
    stack->action_source.act = [](void* ctx, const tasks::policy::PolicyInput& in,
                                  std::array<double, tasks::policy::kActions>* a) {
      return static_cast<SilHooks*>(ctx)->act(in, a);
    };
  } else if (cfg.method == "aware") {
    const std::string file = cfg.policy_file.empty() ? std::string("models/policy/aware.int8") : cfg.policy_file;
    if (!std::filesystem::exists(file)) {
      *error = "method aware needs a trained int8 policy: " + file +
               " does not exist (train one with `aware train`, quantize it with `aware quantize`, or pass "
               "--policy FILE)";
      return 2;
    }
    const char* why = "";
    if (load_policy_file(*stack, file.c_str(), &why) != Status::kOk) {
      *error = file + ": " + why;
      return 2;
    }
  }
  tools::quantize::StatesWriter states;
  if (!cfg.record_states.empty() && !states.open(cfg.record_states, error)) return 2;
  SilClock clock(cfg.clock == SilClockKind::kWall);
  auto exec = std::make_unique<StackExecutive>(kTaskTable, kExecConfig, clock);
  stack->exec_status = &exec->status();
  stack->start = clock.now();
  const int lio_index = exec->find("lio");

  // Frames: the LIO's world L starts at the vehicle's pose when it initialised (still, level).
  const Eigen::Isometry3d T_WL = iso(Eigen::AngleAxisd(yaw0, Eigen::Vector3d::UnitZ()).toRotationMatrix(), scene.path[0]);
  Eigen::Isometry3d T_map = T_WL;  // L-frame setpoints -> true world, including the estimation error
  // The flight controller tracks velocity with the estimate too: the true velocity it reaches is
  // the setpoint minus the estimate's velocity error (world frame). Without this a velocity error
  // fed back on itself: each plan starts at the estimated velocity and the controller flew it as truth.
  // Its position estimate runs on with that velocity between scans.
  Eigen::Vector3d v_error_world = Eigen::Vector3d::Zero();
  double t_error_s = 0.0;  // when T_map and v_error_world were taken
  const double fault_t = kHover_s + cfg.duration_s / 2;
  auto in_fault = [&](const char* name, double t, double len) {
    return cfg.fault == name && t >= fault_t && t < fault_t + len;
  };

  sim::Setpoint hold;
  hold.p_world_m = scene.path[0];
  hold.yaw_rad = yaw0;
  sim::Setpoint current = hold;
  double next_tick = 0.0, next_stick = 0.0;
  bool stalled = false, jumped = false;
  std::vector<double> frame_ms, decision_ms;
  double major_ms_this_frame = 0.0;
  auto on_step = [&](const sim::QuadState& s) -> sim::Setpoint {
    if (s.t_s + 1e-9 >= next_stick) {  // the pilot's sticks at 50 Hz
      next_stick += 0.02;
      if (s.t_s >= kHover_s) {
        const sim::StickCommand c =
            cfg.pilot == "wall-push" ? wall.command(s.p_world_m, 0.02) : expert.command(s.p_world_m, 0.02);
        stack->pilot.vel_world_m_s = T_map.linear().transpose() * c.v_world_mps;
      }
      if (!in_fault("pilot-loss", s.t_s, 2.0)) {
        stack->inputs.pilot = clock.now();
        stack->inputs.pilot_seen = true;
      }
    }
    if (s.t_s + 1e-9 >= next_tick) {  // a minor frame: the executive runs (and its major frame)
      next_tick += 0.005;
      clock.set(to_ns(s.t_s));
      if (cfg.fault == "clock-jump" && !jumped && s.t_s >= fault_t) {
        clock.jump(DurationNs::from_ms(500));
        jumped = true;
      }
      const std::uint64_t majors = exec->status().major_frames;
      const auto t0 = std::chrono::steady_clock::now();
      exec->poll(*stack);
      if (exec->status().major_frames != majors) {
        major_ms_this_frame = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      }
      if (stack->setpoint.valid && s.t_s >= kHover_s) {
        const auto& sp = stack->setpoint;
        current.p_world_m = T_map * sp.p_world_m - v_error_world * (s.t_s - t_error_s);
        current.v_world_mps = T_map.linear() * sp.v_world_m_s - v_error_world;
        current.a_world_mps2 = T_map.linear() * sp.a_world_m_s2;
        current.yaw_rad = std::remainder(sp.yaw_rad + yaw_of(T_map.linear()), 2 * kPi);
        current.yaw_rate_rps = sp.yaw_rate_rad_s;
      }
    }
    return s.t_s >= kHover_s ? current : hold;
  };

  eval::Trajectory gt, est;
  std::ofstream trace(cfg.out_dir + "/trace.csv");
  trace << "t_s,yaw_rad,yaw_rate_rad_s,lambda_p,lambda_v,lambda_a,lambda_yaw_rate,lambda_obs,j_obs_current,"
           "best_heading_rad\n";
  double min_clearance = 1e9, yaw_rate_abs = 0.0, lambda_sum = 0.0, corridor_violation_max = 0.0;
  int collisions = 0, frames = 0, samples = 0;
  bool in_collision = false;
  sim::Frame frame;
  sim::StampedPose truth_at_scan{};
  Eigen::Vector3d v_true_at_scan = Eigen::Vector3d::Zero();
  bool have_scan = false;
  TimeNs last_recorded{-1};
  const int total = static_cast<int>(std::ceil((cfg.duration_s + kHover_s) * cfg.sensor.rate_hz));
  std::mt19937 nan_rng(cfg.seed);
  for (int f = 0; f < total; ++f) {
    major_ms_this_frame = 0.0;
    bool recorded_now = false;
    // The IMU reaches the stack sample by sample (faults may withhold it).
    world.advance(on_step, &frame, [&](const sim::ImuSample& m) {
      if (in_fault("imu-gap", m.t_s, 0.3)) return;
      if (stack->imu_in.push({to_ns(m.t_s), m.gyro_rps, m.accel_mps2}) != Status::kOk) ++stack->imu_overflows;
      stack->inputs.imu = to_ns(m.t_s);
      stack->inputs.imu_seen = true;
    });
    const double t_end = frame.t0_s + world.period_s();
    // The scan that the last major frame processed: its estimate against the truth at its end.
    if (have_scan && stack->lio_out.valid && stack->lio_out.stamp == to_ns(truth_at_scan.t_s) &&
        stack->lio_out.stamp > last_recorded) {
      last_recorded = stack->lio_out.stamp;
      recorded_now = true;
      const auto& o = stack->lio_out;
      const Eigen::Isometry3d T_W_est = T_WL * iso(o.state.R_world_body, o.state.p_world_m);
      const Eigen::Isometry3d T_W_true = iso(truth_at_scan.q_world_body.toRotationMatrix(), truth_at_scan.p_world_m);
      // The flight controller flies its estimate: map setpoints through the estimation error.
      T_map = T_W_true * T_W_est.inverse() * T_WL;
      v_error_world = T_map.linear() * o.state.v_world_m_s - v_true_at_scan;
      t_error_s = truth_at_scan.t_s;
      gt.push_back(truth_at_scan);
      est.push_back({truth_at_scan.t_s, T_W_est.translation(), Eigen::Quaterniond(T_W_est.linear())});
      if (major_ms_this_frame > 0.0) {
        frame_ms.push_back(major_ms_this_frame);
        if (lio_index >= 0) {
          decision_ms.push_back(major_ms_this_frame -
                                exec->task_perf(static_cast<std::size_t>(lio_index)).last().to_ms());
        }
      }
      const auto& r = stack->sweep.result();
      const auto& w = stack->weights;
      const double yaw_true = yaw_of(truth_at_scan.q_world_body.toRotationMatrix());
      trace << truth_at_scan.t_s << ',' << yaw_true << ',' << world.vehicle().state().w_body_rps.z() << ','
            << w.lambda_p << ',' << w.lambda_v << ',' << w.lambda_a << ',' << w.lambda_yaw_rate << ',' << w.lambda_obs
            << ',' << jnum(r.j_current) << ',' << std::remainder(yaw_true + r.best_yaw_body_rad, 2 * kPi) << '\n';
      lambda_sum += w.lambda_obs;
      ++samples;
      if (states.is_open()) (void)states.append(stack->policy.last_input());
    }
    // Safety: clearance of the true vehicle to the map.
    const sim::QuadState& qs = world.vehicle().state();
    const double clearance = index.nearest(qs.p_world_m, 3.0);
    if (frame.t0_s >= kHover_s) {
      min_clearance = std::min(min_clearance, clearance);
      corridor_violation_max = std::max(corridor_violation_max, stack->mpc.status().corridor_violation_m);
      yaw_rate_abs += std::fabs(qs.w_body_rps.z());
      ++frames;
    }
    if (std::getenv("AWARE_SIL_DEBUG") != nullptr) {
      const auto& ss = stack->sfc.stats();
      double viol_plan = -1e9, viol_now = -1e9;
      for (const auto& h : stack->corridor) {
        viol_now = std::max(viol_now, h.n.dot(stack->state.p_world_m) - h.d);
        for (const auto& pp : stack->plan.p) viol_plan = std::max(viol_plan, h.n.dot(pp) - h.d);
      }
      std::fprintf(stderr, "viol now %.2f plan %.2f  ", viol_now, viol_plan);
      std::fprintf(stderr, "t %.1f clr %.2f hs %d short %d inside %d infl %.2f src %d pilot %.2f %.2f sp %.2f %.2f est %.2f %.2f true %.2f %.2f mode %d\n",
                   frame.t0_s, clearance, ss.halfspaces, ss.seed_shortened, ss.inside_margin, ss.inflation_m,
                   static_cast<int>(stack->plan.source), stack->pilot.vel_world_m_s.x(), stack->pilot.vel_world_m_s.y(),
                   stack->setpoint.p_world_m.x(), stack->setpoint.p_world_m.y(), stack->state.p_world_m.x(),
                   stack->state.p_world_m.y(), qs.p_world_m.x(), qs.p_world_m.y(), static_cast<int>(exec->status().mode));
      std::fprintf(stderr, "   anchors %zu unseen_total %llu ", stack->unseen_anchors.size(), static_cast<unsigned long long>(stack->sfc_unseen));
      std::fprintf(stderr, "   health %d flags %u plan_valid %d src %d mpc %s lio %d\n", static_cast<int>(stack->health.action),
                   stack->health.flags, stack->plan.valid, static_cast<int>(stack->plan.source),
                   to_string(stack->mpc.status().status), static_cast<int>(stack->lio.status().phase));
      const auto& ls = stack->lio.status();
      std::fprintf(stderr, "   lio info %.3g %.3g %.3g %.3g %.3g %.3g pos %.3g %.3g %.3g corr %d\n", ls.info_eigenvalues(0),
                   ls.info_eigenvalues(1), ls.info_eigenvalues(2), ls.info_eigenvalues(3), ls.info_eigenvalues(4),
                   ls.info_eigenvalues(5), ls.position_info_eigenvalues(0), ls.position_info_eigenvalues(1),
                   ls.position_info_eigenvalues(2), ls.correspondences);
      const auto& lx = stack->lio.state();
      std::fprintf(stderr, "   lio v %.2f %.2f %.2f ba %.3f %.3f %.3f g %.3f %.3f %.3f true v %.2f %.2f %.2f degen %d\n", lx.v_world_m_s.x(), lx.v_world_m_s.y(),
                   lx.v_world_m_s.z(), lx.accel_bias.x(), lx.accel_bias.y(), lx.accel_bias.z(), lx.gravity_m_s2.x(), lx.gravity_m_s2.y(),
                   lx.gravity_m_s2.z(), qs.v_world_mps.x(), qs.v_world_mps.y(), qs.v_world_mps.z(), ls.degenerate_directions);
    }
    if (clearance < kVehicleRadius_m && !in_collision) ++collisions;
    in_collision = clearance < kVehicleRadius_m;
    // Inputs for the next frame: the IMU of this one and its scan (faults may withhold them).
    if (!in_fault("lidar-dropout", frame.t0_s, 1.0)) {
      auto& raw = stack->raw_scan;
      raw.points.clear();
      const bool nan = in_fault("nan-points", frame.t0_s, 2.0);
      std::uniform_real_distribution<float> u(0.0f, 1.0f);
      // --lidar-points: keep every k-th return, as aware hil-bridge does to fit the CAN bus.
      const std::size_t stride =
          cfg.lidar_points > 0 ? std::max<std::size_t>(1, (frame.scan.size() + cfg.lidar_points - 1) / cfg.lidar_points) : 1;
      for (std::size_t i = 0; i < frame.scan.size(); i += stride) {
        const auto& p = frame.scan[i];
        tasks::TimedPoint q{p.x_m, p.y_m, p.z_m, p.dt_s};
        if (nan && u(nan_rng) < 0.1f) q.x_m = std::nanf("");
        if (raw.points.push_back(q) != Status::kOk) break;
      }
      raw.start = to_ns(frame.t0_s);
      raw.duration = DurationNs::from_s(world.period_s());
      raw.fresh = true;
      clock.set(to_ns(t_end));
      exec->notify_scan();
      if (cfg.fault == "overrun" && !stalled && frame.t0_s >= fault_t) {
        clock.stall_once(DurationNs::from_ms(150));  // the next frame takes 150 ms longer than it does
        stalled = true;
      }
      truth_at_scan = frame.truth.back();
      v_true_at_scan = world.vehicle().state().v_world_mps;
      have_scan = true;
    }
    if (cfg.hooks != nullptr) {
      SilFrameSample hs;
      hs.t_s = t_end;
      hs.flying = frame.t0_s >= kHover_s;
      hs.have_estimate = recorded_now;
      if (recorded_now) {
        hs.truth = gt.back();
        hs.est = est.back();
      }
      hs.yaw_rate_rad_s = qs.w_body_rps.z();
      hs.clearance_m = clearance;
      hs.diverged = stack->lio.status().phase == tasks::LioPhase::kDiverged;
      hs.frame = &frame;
      if (!cfg.hooks->on_frame(hs)) break;
    }
    if (cfg.progress && f % 50 == 0) {
      std::fprintf(stderr, "\r%s %s seed %llu: %5.1f / %.0f s", cfg.scene.c_str(), cfg.method.c_str(),
                   static_cast<unsigned long long>(cfg.seed), t_end, cfg.duration_s + kHover_s);
    }
  }
  if (cfg.progress) std::fprintf(stderr, "\n");
  trace.close();

  // Evaluation and files.
  eval::ApeStats a;
  const bool ape_ok = eval::ape(est, gt, true, &a, error);
  if (!sim::write_tum(cfg.out_dir + "/gt.tum", gt, error) || !sim::write_tum(cfg.out_dir + "/est.tum", est, error)) {
    return 2;
  }
  auto pct = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1))];
  };
  const auto& es = exec->status();
  const bool diverged = stack->lio.status().phase == tasks::LioPhase::kDiverged || !ape_ok;
  {
    std::ofstream m(cfg.out_dir + "/metrics.json");
    m << "{\"scene\": \"" << cfg.scene << "\", \"method\": \"" << cfg.method << "\", \"seed\": " << cfg.seed
      << ", \"duration_s\": " << jnum(cfg.duration_s) << ", \"path_length_m\": " << jnum(a.path_length_m)
      << ", \"ape_rmse_m\": " << jnum(ape_ok ? a.rmse_m : NAN) << ", \"ape_mean_m\": " << jnum(ape_ok ? a.mean_m : NAN)
      << ", \"ape_median_m\": " << jnum(ape_ok ? a.median_m : NAN) << ", \"ape_max_m\": " << jnum(ape_ok ? a.max_m : NAN)
      << ", \"drift_rate_pct\": " << jnum(ape_ok ? a.drift_rate_pct : NAN)
      << ", \"rte_10m_rmse_m\": " << jnum(eval::relative_translation_rmse(est, gt, 10.0))
      << ", \"min_clearance_m\": " << jnum(min_clearance) << ", \"collisions\": " << collisions
      << ", \"corridor_violation_max_m\": " << jnum(corridor_violation_max)
      << ", \"corridor_violated_solves\": " << stack->mpc.status().violated_solves
      << ", \"corridor_backup_frames\": " << stack->sfc_backup_frames
      << ", \"frames\": " << frame_ms.size() << ", \"deadline_misses\": " << es.deadline_misses
      << ", \"frame_ms_p99\": " << jnum(pct(frame_ms, 0.99)) << ", \"frame_ms_max\": " << jnum(pct(frame_ms, 1.0))
      << ", \"yaw_rate_abs_mean\": " << jnum(frames ? yaw_rate_abs / frames : 0.0)
      << ", \"lambda_obs_mean\": " << jnum(samples ? lambda_sum / samples : 0.0)
      << ", \"diverged\": " << (diverged ? "true" : "false") << ", \"sensor\": \"" << cfg.sensor.name
      << "\", \"pilot\": \"" << cfg.pilot << "\", \"fault\": \"" << cfg.fault << "\", \"safe_mode_entries\": "
      << es.safe_mode_entries << ", \"lio_degraded_scans\": " << stack->lio.status().degraded_scans
      << ", \"points_rejected\": " << stack->lio.status().points_rejected
      << ", \"setpoints_rejected\": " << stack->output_stats.rejected
      << ", \"policy_inferences\": " << stack->policy.stats().inferences
      << ", \"policy_nonfinite_inputs\": " << stack->policy.stats().nonfinite_inputs
      << ", \"states_recorded\": " << states.written() << "}\n";
  }
  {
    std::ofstream t(cfg.out_dir + "/timing.json");
    t << "{\"frames\": " << frame_ms.size() << ", \"frame_ms_p50\": " << jnum(pct(frame_ms, 0.5))
      << ", \"frame_ms_p99\": " << jnum(pct(frame_ms, 0.99)) << ", \"frame_ms_max\": " << jnum(pct(frame_ms, 1.0))
      << ", \"decision_ms_p99\": " << jnum(pct(decision_ms, 0.99)) << ", \"deadline_misses\": " << es.deadline_misses
      << ", \"frame_slips\": " << es.frame_slips << ", \"clock\": \""
      << (cfg.clock == SilClockKind::kWall ? "wall" : "sim") << "\", \"tasks\": {";
    for (std::size_t i = 0; i < kTaskTable.size(); ++i) {
      const auto& p = exec->task_perf(i);
      t << (i ? ", " : "") << "\"" << kTaskTable[i].name << "\": {\"budget_us\": " << kTaskTable[i].budget_us
        << ", \"p50_us\": " << jnum(p.p50().to_us()) << ", \"p99_us\": " << jnum(p.p99().to_us())
        << ", \"max_us\": " << jnum(p.max().to_us()) << ", \"overruns\": " << p.overruns() << "}";
    }
    t << "}}\n";
  }
  return ape_ok ? 0 : 1;
}

}  // namespace aware::board
