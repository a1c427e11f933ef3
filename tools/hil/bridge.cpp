#include "tools/hil/bridge.hpp"

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <thread>
#include <vector>

#include "core/math.hpp"
#include "hal/can/open_bus.hpp"
#include "models/can/typed.hpp"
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

}  // namespace

int run_bridge(const BridgeConfig& cfg, std::string* error) {
  if (cfg.out_dir.empty()) {
    *error = "--out DIR is required";
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(cfg.out_dir, ec);
  if (ec) {
    *error = cfg.out_dir + ": cannot create the output directory";
    return 2;
  }
  static hal::CanBusStorage storage;
  hal::CanBus* raw_bus = nullptr;
  char why[256] = "";
  if (hal::open_can_bus(cfg.can.c_str(), &storage, &raw_bus, why, sizeof(why)) != Status::kOk) {
    *error = why;
    return 2;
  }
  FaultyBus bus{raw_bus, cfg, std::mt19937(static_cast<unsigned>(cfg.seed))};
  sim::Flight fl;
  if (!sim::open_flight(cfg.scene, cfg.seed, cfg.duration_s * 1.6 + 20.0, "", cfg.sensor, &fl, error)) return 2;
  const sim::Scene& scene = fl.scene;
  sim::World& world = *fl.world;
  const double yaw0 = fl.yaw0_rad;
  const sim::NearestIndex index(scene.points, 0.5);
  sim::ExpertPilot expert(scene.path, sim::PilotConfig{.seed = cfg.seed});
  sim::WallPushPilot wall(index, 1.0);
  const Eigen::Isometry3d T_WL = iso(Eigen::AngleAxisd(yaw0, Eigen::Vector3d::UnitZ()).toRotationMatrix(), scene.path[0]);
  Eigen::Isometry3d T_map = T_WL;

  // Wait for the executive's heartbeat.
  using clk = std::chrono::steady_clock;
  const auto wait0 = clk::now();
  bool fc_up = false;
  std::uint8_t hb_seq = 0;
  while (!fc_up && std::chrono::duration<double>(clk::now() - wait0).count() < cfg.fc_timeout_s) {
    std::uint8_t d[64];
    mc::HeartbeatMsg hb{mc::kNodeHil, 1, hb_seq++, 0};
    if (mc::encode(hb, d)) bus.send(mc::kHeartbeat, d);
    hal::CanFrame f;
    pollfd p{raw_bus->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 100);
    while (raw_bus->receive(&f) == Status::kOk)
      if (f.id == mc::kHeartbeat.id) {
        mc::HeartbeatMsg m;
        fc_up = mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.node_id == mc::kNodeFlightComputer;
      }
  }
  if (!fc_up) {
    *error = "no executive on " + cfg.can + " (no flight-computer heartbeat within " + jnum(cfg.fc_timeout_s) +
             " s; start aware-hil first)";
    return 1;
  }
  if (cfg.progress) std::fprintf(stderr, "aware hil-bridge: executive found on %s, flying %s\n", cfg.can.c_str(), cfg.scene.c_str());

  // The flight, paced to the wall clock.
  const auto t_wall0 = clk::now();
  sim::Setpoint hold;
  hold.p_world_m = scene.path[0];
  hold.yaw_rad = yaw0;
  sim::Setpoint current = hold;
  bool have_sp = false;
  mc::SetpointMsg last_sp;
  std::map<std::uint64_t, Eigen::Isometry3d> est_by_stamp;  // executive estimates (L frame)
  std::uint64_t setpoints_rx = 0, setpoints_hold = 0, estimates_rx = 0, status_rx = 0, malformed = 0, status_unsafe = 0,
                status_pilot_stale = 0;
  std::vector<double> frame_ms, decision_ms;
  mc::StatusMsg last_status;
  std::uint8_t imu_seq = 0, pilot_seq = 0;
  double next_stick = 0.0, next_hb = 0.0, fc_last_seen = 0.0;
  double lag_max_s = 0.0;  // how far the simulation fell behind the wall clock (real time kept?)
  const double fault_t = kHover_s + cfg.duration_s / 2;
  auto poll_bus = [&](double t_sim) {
    hal::CanFrame f;
    while (raw_bus->receive(&f) == Status::kOk) {
      if (f.id == mc::kSetpoint.id) {
        mc::SetpointMsg m;
        if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
          ++malformed;
          continue;
        }
        ++setpoints_rx;
        if (m.hold) ++setpoints_hold;
        if (m.valid) {
          last_sp = m;
          have_sp = true;
        }
      } else if (f.id == mc::kEstimate.id) {
        mc::EstimateMsg m;
        if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
          ++malformed;
          continue;
        }
        ++estimates_rx;
        Eigen::Quaterniond q(m.q_xyzw[3], m.q_xyzw[0], m.q_xyzw[1], m.q_xyzw[2]);
        est_by_stamp[m.stamp_us] = iso(q.normalized().toRotationMatrix(), Eigen::Vector3d(m.p[0], m.p[1], m.p[2]));
      } else if (f.id == mc::kStatus.id) {
        if (mc::decode(f.data.data(), f.len, &last_status) == Status::kOk) {
          ++status_rx;
          if (last_status.safe_action != 0 || last_status.exec_mode != 0) ++status_unsafe;
          if (last_status.flags & mc::kStatusPilotStale) ++status_pilot_stale;
        }
      } else if (f.id == mc::kTiming.id) {
        mc::TimingMsg m;
        if (mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.frame_us > 0) {
          frame_ms.push_back(m.frame_us * 1e-3);
          decision_ms.push_back(m.decision_us * 1e-3);
        }
      } else if (f.id == mc::kHeartbeat.id) {
        fc_last_seen = t_sim;
      }
    }
  };
  // The truth at every scan end, and the estimate the executive sent for it. The executive maps
  // our stamps through its clock sync and back, so a stamp may come back a little off: the
  // nearest scan end within 5 ms is the one.
  std::map<std::uint64_t, sim::StampedPose> truth_by_stamp;
  auto truth_near = [&](std::uint64_t us) {
    auto hi = truth_by_stamp.lower_bound(us);
    auto best = truth_by_stamp.end();
    std::uint64_t best_d = 5000;
    const auto consider = [&](std::map<std::uint64_t, sim::StampedPose>::iterator it) {
      if (it == truth_by_stamp.end()) return;
      const std::uint64_t d = it->first > us ? it->first - us : us - it->first;
      if (d <= best_d) {
        best_d = d;
        best = it;
      }
    };
    consider(hi);
    if (hi != truth_by_stamp.begin()) consider(std::prev(hi));
    return best;
  };
  auto apply_estimate = [&]() {
    // Fly the estimate: the newest estimate maps setpoints through its error (as aware sim).
    if (est_by_stamp.empty()) return;
    const auto& [stamp, T_L_est] = *est_by_stamp.rbegin();
    const auto it = truth_near(stamp);
    if (it == truth_by_stamp.end()) return;
    const Eigen::Isometry3d T_W_est = T_WL * T_L_est;
    const Eigen::Isometry3d T_W_true = iso(it->second.q_world_body.toRotationMatrix(), it->second.p_world_m);
    T_map = T_W_true * T_W_est.inverse() * T_WL;
  };
  auto on_step = [&](const sim::QuadState& s) -> sim::Setpoint {
    // Real time: wait for the wall clock to reach the simulated time.
    const auto due = t_wall0 + std::chrono::duration_cast<clk::duration>(std::chrono::duration<double>(s.t_s));
    const auto now_wall = clk::now();
    if (now_wall < due) {
      std::this_thread::sleep_until(due);
    } else {
      lag_max_s = std::max(lag_max_s, std::chrono::duration<double>(now_wall - due).count());
    }
    poll_bus(s.t_s);
    if (s.t_s + 1e-9 >= next_stick) {
      next_stick += 0.02;
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      if (s.t_s >= kHover_s) {
        const sim::StickCommand c =
            cfg.pilot == "wall-push" ? wall.command(s.p_world_m, 0.02) : expert.command(s.p_world_m, 0.02);
        v = T_map.linear().transpose() * c.v_world_mps;
      }
      const bool lost = cfg.pilot_loss && s.t_s >= fault_t && s.t_s < fault_t + 2.0;
      mc::PilotMsg m;
      for (int i = 0; i < 3; ++i) m.v_m_s[i] = v[i];
      m.seq = pilot_seq++;
      std::uint8_t d[64];
      if (!lost && mc::encode(m, d)) bus.send(mc::kPilot, d);
    }
    if (s.t_s + 1e-9 >= next_hb) {
      next_hb += 0.1;
      mc::HeartbeatMsg hb{mc::kNodeHil, 2, hb_seq++, static_cast<std::uint32_t>(s.t_s * 1000)};
      std::uint8_t d[64];
      if (mc::encode(hb, d)) bus.send(mc::kHeartbeat, d);
    }
    if (have_sp && s.t_s >= kHover_s) {
      current.p_world_m = T_map * Eigen::Vector3d(last_sp.p[0], last_sp.p[1], last_sp.p[2]);
      current.v_world_mps = T_map.linear() * Eigen::Vector3d(last_sp.v[0], last_sp.v[1], last_sp.v[2]);
      current.a_world_mps2 = T_map.linear() * Eigen::Vector3d(last_sp.a[0], last_sp.a[1], last_sp.a[2]);
      current.yaw_rad = std::remainder(last_sp.yaw_rad + yaw_of(T_map.linear()), 2 * aware::kPi);
      current.yaw_rate_rps = last_sp.yaw_rate_rad_s;
    }
    return s.t_s >= kHover_s ? current : hold;
  };

  eval::Trajectory gt, est;
  double min_clearance = 1e9, yaw_rate_abs = 0.0;
  int collisions = 0, frames = 0;
  bool in_collision = false;
  std::uint16_t scan_seq = 0;
  std::uint8_t transfer_id = 0;
  std::uint64_t sectors_tx = 0, lidar_frames_tx = 0, points_tx = 0;
  sim::Frame frame;
  const int total = static_cast<int>(std::ceil((cfg.duration_s + kHover_s) * cfg.sensor.rate_hz));
  std::vector<mc::SectorPoint> sector;
  std::array<std::array<std::uint8_t, 64>, mc::kMaxTransferFrames> frames_buf{};
  bool fc_lost = false;
  for (int k = 0; k < total && !fc_lost; ++k) {
    world.advance(on_step, &frame, [&](const sim::ImuSample& m) {
      mc::ImuMsg x;
      x.stamp_us = us_of(m.t_s);
      for (int i = 0; i < 3; ++i) {
        x.gyro_rad_s[i] = m.gyro_rps[i];
        x.accel_m_s2[i] = m.accel_mps2[i];
      }
      x.seq = imu_seq++;
      std::uint8_t d[64];
      if (mc::encode(x, d)) bus.send(mc::kImu, d);
    });
    const double t_end = frame.t0_s + world.period_s();
    truth_by_stamp[us_of(t_end)] = frame.truth.back();
    apply_estimate();
    const sim::QuadState& qs = world.vehicle().state();
    const double clearance = index.nearest(qs.p_world_m, 3.0);
    if (frame.t0_s >= kHover_s) {
      min_clearance = std::min(min_clearance, clearance);
      yaw_rate_abs += std::fabs(qs.w_body_rps.z());
      ++frames;
    }
    if (clearance < kVehicleRadius_m && !in_collision) ++collisions;
    in_collision = clearance < kVehicleRadius_m;
    // The scan: decimated to the bus budget, in 5 ms sectors.
    const std::size_t n = frame.scan.size();
    const std::size_t stride = std::max<std::size_t>(1, (n + cfg.lidar_points - 1) / std::max(1, cfg.lidar_points));
    constexpr int kSectors = 20;
    const double sector_s = world.period_s() / kSectors;
    for (int sct = 0; sct < kSectors; ++sct) {
      sector.clear();
      for (std::size_t i = 0; i < n; i += stride) {
        const auto& p = frame.scan[i];
        if (p.dt_s >= sct * sector_s && (p.dt_s < (sct + 1) * sector_s || sct == kSectors - 1))
          sector.push_back({p.x_m, p.y_m, p.z_m, static_cast<float>(p.dt_s - sct * sector_s)});
      }
      if (sector.size() > static_cast<std::size_t>(mc::kMaxSectorPoints)) sector.resize(mc::kMaxSectorPoints);
      mc::SectorHeader h;
      h.scan_seq = scan_seq;
      h.sector = static_cast<std::uint8_t>(sct);
      h.flags = sct == kSectors - 1 ? 1 : 0;
      h.scan_start_us = us_of(frame.t0_s);
      h.sector_offset_us = static_cast<std::uint32_t>(std::llround(sct * sector_s * 1e6));
      h.scan_duration_10us = static_cast<std::uint16_t>(std::llround(world.period_s() * 1e5));
      const int nf = mc::encode_sector(h, sector.data(), static_cast<int>(sector.size()), transfer_id++,
                                       frames_buf.data(), mc::kMaxTransferFrames, nullptr);
      for (int i = 0; i < nf; ++i) {
        hal::CanFrame f;
        f.id = mc::kLidarBlock.id;
        f.fd = f.brs = true;
        f.len = 64;
        f.data = frames_buf[static_cast<std::size_t>(i)];
        bus.send(f);
      }
      ++sectors_tx;
      lidar_frames_tx += static_cast<std::uint64_t>(nf);
      points_tx += sector.size();
    }
    ++scan_seq;
    if (t_end > 3.0 && t_end - fc_last_seen > 3.0) fc_lost = true;
    if (cfg.progress && k % 20 == 0) std::fprintf(stderr, "\r%s: %5.1f / %.0f s", cfg.scene.c_str(), t_end, cfg.duration_s + kHover_s);
  }
  if (cfg.progress) std::fprintf(stderr, "\n");
  // Let the last frames arrive.
  const auto drain_until = clk::now() + std::chrono::milliseconds(300);
  while (clk::now() < drain_until) {
    poll_bus(1e9);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Evaluation: the estimates the executive reported, against the truth at the same scan ends.
  for (const auto& [stamp, T_L] : est_by_stamp) {
    const auto it = truth_near(stamp);
    if (it == truth_by_stamp.end()) continue;
    const Eigen::Isometry3d T_W = T_WL * T_L;
    gt.push_back(it->second);
    est.push_back({t_of(it->first), T_W.translation(), Eigen::Quaterniond(T_W.linear())});
  }
  eval::ApeStats a;
  std::string ape_error;
  const bool ape_ok = eval::ape(est, gt, true, &a, &ape_error);
  if (!sim::write_tum(cfg.out_dir + "/gt.tum", gt, error) || !sim::write_tum(cfg.out_dir + "/est.tum", est, error)) return 2;
  auto pct = [](std::vector<double> v, double q) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())) - 1))];
  };
  const auto& bs = raw_bus->stats();
  std::ofstream m(cfg.out_dir + "/metrics.json");
  m << "{\"scene\": \"" << cfg.scene << "\", \"method\": \"hil\", \"seed\": " << cfg.seed
    << ", \"duration_s\": " << jnum(cfg.duration_s) << ", \"path_length_m\": " << jnum(a.path_length_m)
    << ", \"ape_rmse_m\": " << jnum(ape_ok ? a.rmse_m : NAN) << ", \"ape_mean_m\": " << jnum(ape_ok ? a.mean_m : NAN)
    << ", \"ape_median_m\": " << jnum(ape_ok ? a.median_m : NAN) << ", \"ape_max_m\": " << jnum(ape_ok ? a.max_m : NAN)
    << ", \"drift_rate_pct\": " << jnum(ape_ok ? a.drift_rate_pct : NAN) << ", \"min_clearance_m\": " << jnum(min_clearance)
    << ", \"collisions\": " << collisions << ", \"frames\": " << frame_ms.size()
    << ", \"deadline_misses\": " << last_status.deadline_misses << ", \"frame_ms_p99\": " << jnum(pct(frame_ms, 0.99))
    << ", \"frame_ms_max\": " << jnum(pct(frame_ms, 1.0)) << ", \"decision_ms_p99\": " << jnum(pct(decision_ms, 0.99))
    << ", \"yaw_rate_abs_mean\": " << jnum(frames ? yaw_rate_abs / frames : 0.0)
    << ", \"diverged\": " << (!ape_ok || last_status.lio_phase == 2 ? "true" : "false")
    << ", \"estimates_rx\": " << estimates_rx << ", \"setpoints_rx\": " << setpoints_rx
    << ", \"setpoints_hold\": " << setpoints_hold << ", \"status_not_nominal\": " << status_unsafe
    << ", \"status_pilot_stale\": " << status_pilot_stale << ", \"status_rx\": " << status_rx
    << ", \"malformed_rx\": " << malformed + bs.rx_malformed << ", \"sectors_tx\": " << sectors_tx
    << ", \"lidar_frames_tx\": " << lidar_frames_tx << ", \"lidar_points_tx\": " << points_tx
    << ", \"frames_dropped\": " << bus.dropped << ", \"frames_duplicated\": " << bus.duplicated
    << ", \"frames_corrupted\": " << bus.corrupted << ", \"tx_dropped\": " << bs.tx_dropped
    << ", \"rig_lag_max_ms\": " << jnum(lag_max_s * 1e3) << ", \"executive_lost\": " << (fc_lost ? "true" : "false") << ", \"last_safe_action\": "
    << static_cast<int>(last_status.safe_action) << "}\n";
  if (!ape_ok) {
    *error = "no usable estimates from the executive: " + ape_error;
    return 1;
  }
  return fc_lost ? 1 : 0;
}

}  // namespace aware::tools::hil
