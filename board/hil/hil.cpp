#include "board/hil/hil.hpp"

#include <poll.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "board/common/stack.hpp"
#include "hal/can/open_bus.hpp"
#include "hal/linux/monotonic_clock.hpp"
#include "hal/linux/static_memory.hpp"
#include "models/can/typed.hpp"

namespace aware::board {
namespace {

namespace mc = models::can;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

// Everything large lives here, in one region mapped before the first cycle (huge pages where the
// kernel has them: the LIO map is read at random) and never freed while the board runs.
struct HilState {
  Stack stack;
  hal::CanBusStorage bus_storage;
  mc::SectorReassembler<8> sectors;
  std::array<mc::SectorPoint, mc::kMaxSectorPoints> sector_points{};
  // The scan being assembled from sectors.
  FixedVector<tasks::TimedPoint, Capacity::kScanPoints> scan_points;
  std::uint16_t scan_seq = 0;
  bool scan_open = false;
  std::uint64_t scan_start_us = 0;
  double scan_duration_s = 0.1;
};

// The rig stamps IMU samples and scans on its own clock. Its time is mapped onto ours by an
// offset: the smallest (our clock - stamp) seen over the IMU samples so far, i.e. the stamp plus
// the quickest transfer (one-way sync, a minimum filter: a sample that waited in the socket
// while a major frame ran cannot make the rig's time look late). Both clocks are monotonic and
// drift by ppm, far below what the staleness limits or the LIO notice over a flight.
struct RigClock {
  bool synced = false;
  std::int64_t offset_ns = 0;
  std::uint64_t corrections = 0;  // the minimum moved after the first sample
  void observe(TimeNs now, std::uint64_t rig_us) {
    const std::int64_t o = now.ns - static_cast<std::int64_t>(rig_us) * 1000;
    if (!synced || o < offset_ns) {
      if (synced) ++corrections;
      offset_ns = o;
      synced = true;
    }
  }
  TimeNs to_local(std::uint64_t rig_us) const { return TimeNs(static_cast<std::int64_t>(rig_us) * 1000 + offset_ns); }
};
RigClock g_rig;

bool configure_method(const HilConfig& cfg, StackConfig* sc, char* why, std::size_t n) {
  const char* m = cfg.method;
  if (std::strcmp(m, "fixed-slow") == 0 || std::strcmp(m, "fixed-fast") == 0) {
    sc->yaw_mode = tasks::YawMode::kFixedRate;
    sc->fixed_yaw_rate_rad_s = m[6] == 's' ? 1.0 : 8.0;
    return true;
  }
  if (std::strncmp(m, "static:", 7) == 0) {
    char* end = nullptr;
    const double lambda = std::strtod(m + 7, &end);
    if (m[7] == '\0' || *end != '\0' || !(lambda >= 0 && lambda <= 1e5)) {
      std::snprintf(why, n, "static:LAMBDA needs a lambda_obs in [0, 100000], got '%s'", m + 7);
      return false;
    }
    sc->static_weights.lambda_obs = lambda;
    return true;
  }
  if (std::strcmp(m, "aware") == 0) return true;
  std::snprintf(why, n, "unknown method '%s' (fixed-slow, fixed-fast, static:LAMBDA, aware)", m);
  return false;
}

void send(hal::CanBus* bus, const mc::MessageDef& def, const std::uint8_t* data) {
  hal::CanFrame f;
  f.id = def.id;
  f.fd = def.id != mc::kHeartbeat.id;
  f.brs = f.fd;
  f.len = def.len;
  std::memcpy(f.data.data(), data, def.len);
  (void)bus->send(f);  // a full buffer is counted by the bus; the next period sends again
}

// Closes the scan being assembled: the stack gets it as a raw scan and the executive a trigger.
void close_scan(HilState& s, StackExecutive& exec, HilReport* rep) {
  if (!s.scan_open) return;
  s.scan_open = false;
  auto& raw = s.stack.raw_scan;
  raw.points.clear();
  for (const auto& p : s.scan_points) (void)raw.points.push_back(p);
  raw.start = g_rig.to_local(s.scan_start_us);
  raw.duration = DurationNs::from_s(s.scan_duration_s);
  raw.fresh = true;
  s.scan_points.clear();
  ++rep->scans;
  exec.notify_scan();
}

}  // namespace

int run_hil(const HilConfig& cfg, HilReport* rep, char* why, std::size_t why_len) {
  *rep = HilReport{};
  static hal::StaticBox<HilState> state;
  if (!state) {
    std::snprintf(why, why_len, "cannot map %zu bytes for the onboard state", sizeof(HilState));
    return 2;
  }
  HilState& s = *state;
  StackConfig sc;
  sc.sensor = cfg.sensor;
  if (!configure_method(cfg, &sc, why, why_len)) return 2;
  s.stack.configure(sc);
  if (std::strcmp(cfg.method, "aware") == 0) {
    const char* file = cfg.policy_file != nullptr ? cfg.policy_file : "models/policy/aware.int8";
    const char* reason = "";
    if (load_policy_file(s.stack, file, &reason) != Status::kOk) {
      std::snprintf(why, why_len, "%s: %s", file, reason);
      return 2;
    }
  }
  hal::CanBus* bus = nullptr;
  if (hal::open_can_bus(cfg.can, &s.bus_storage, &bus, why, why_len) != Status::kOk) return 2;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  hal::MonotonicClock clock;
  static StackExecutive exec(kTaskTable, kExecConfig, clock);
  s.stack.exec_status = &exec.status();
  s.stack.start = clock.now();
  const int lio_index = exec.find("lio");
  const TimeNs t_start = clock.now();
  TimeNs next_minor = t_start, last_rig = t_start, next_heartbeat = t_start;
  bool rig_seen = false;
  std::uint8_t sp_seq = 0, hb_seq = 0, est_seq = 0;
  std::uint16_t timing_seq = 0;
  std::uint64_t majors_seen = 0;
  TimeNs last_est_stamp{-1};
  std::uint64_t inputs_rejected = 0;
  if (!cfg.quiet) std::fprintf(stderr, "aware-hil: executive up on %s, method %s\n", cfg.can, cfg.method);

  while (!g_stop) {
    // 1. Inputs: drain the bus.
    hal::CanFrame f;
    while (bus->receive(&f) == Status::kOk) {
      const TimeNs now = clock.now();
      if (f.id == mc::kImu.id) {
        mc::ImuMsg m;
        if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
          ++inputs_rejected;
          continue;
        }
        g_rig.observe(now, m.stamp_us);
        tasks::ImuSample x{g_rig.to_local(m.stamp_us), Vec3(m.gyro_rad_s[0], m.gyro_rad_s[1], m.gyro_rad_s[2]),
                           Vec3(m.accel_m_s2[0], m.accel_m_s2[1], m.accel_m_s2[2])};
        if (s.stack.imu_in.push(x) != Status::kOk) ++s.stack.imu_overflows;
        s.stack.inputs.imu = now;  // staleness on our own clock, not the rig's stamps
        s.stack.inputs.imu_seen = true;
        ++rep->imu_rx;
      } else if (f.id == mc::kPilot.id) {
        mc::PilotMsg m;
        if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
          ++inputs_rejected;
          continue;
        }
        s.stack.pilot.vel_world_m_s = Vec3(m.v_m_s[0], m.v_m_s[1], m.v_m_s[2]);
        s.stack.pilot.yaw_rate_rad_s = m.yaw_rate_rad_s;
        s.stack.inputs.pilot = now;
        s.stack.inputs.pilot_seen = true;
        ++rep->pilot_rx;
      } else if (f.id == mc::kLidarBlock.id) {
        mc::SectorHeader h;
        const Status st = s.sectors.push(f.data.data(), f.len, &h, s.sector_points.data());
        if (st != Status::kOk || !g_rig.synced) continue;  // no scan before the clocks are synced
        ++rep->sectors_rx;
        if (s.scan_open && h.scan_seq != s.scan_seq) close_scan(s, exec, rep);  // its last sector was lost
        if (!s.scan_open) {
          s.scan_open = true;
          s.scan_seq = h.scan_seq;
          s.scan_start_us = h.scan_start_us;
          s.scan_duration_s = h.scan_duration_10us * 1e-5;
        }
        for (int i = 0; i < h.n_points; ++i) {
          const auto& p = s.sector_points[static_cast<std::size_t>(i)];
          const float dt = static_cast<float>(h.sector_offset_us * 1e-6) + p.t_s;
          if (s.scan_points.push_back(tasks::TimedPoint{p.x, p.y, p.z, dt}) != Status::kOk) ++rep->points_dropped;
        }
        if (h.flags & 1u) close_scan(s, exec, rep);
      } else if (f.id == mc::kHeartbeat.id) {
        mc::HeartbeatMsg m;
        if (mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.node_id == mc::kNodeHil) {
          last_rig = now;
          rig_seen = true;
        }
      }
    }
    // 2. The executive.
    exec.poll(s.stack);
    const TimeNs now = clock.now();
    // 3. Outputs: the setpoint of every minor frame.
    if (now >= next_minor) {
      next_minor = next_minor + kExecConfig.minor_period;
      if (next_minor < now) next_minor = now + kExecConfig.minor_period;
      const auto& sp = s.stack.setpoint;
      mc::SetpointMsg m;
      for (int i = 0; i < 3; ++i) {
        m.p[i] = sp.p_world_m[i];
        m.v[i] = sp.v_world_m_s[i];
        m.a[i] = sp.a_world_m_s2[i];
      }
      m.yaw_rad = sp.yaw_rad;
      m.yaw_rate_rad_s = sp.yaw_rate_rad_s;
      m.valid = sp.valid;
      m.hold = s.stack.health.action != tasks::SafeAction::kNone;
      m.seq = sp_seq++;
      std::uint8_t d[64];
      if (mc::encode(m, d)) {  // never a non-finite setpoint on the wire (output task checks too)
        send(bus, mc::kSetpoint, d);
        ++rep->setpoints_tx;
      }
    }
    // After a major frame: estimate, status, timing.
    if (exec.status().major_frames != majors_seen) {
      majors_seen = exec.status().major_frames;
      std::uint8_t d[64];
      const auto& o = s.stack.lio_out;
      if (o.valid && o.stamp.ns != last_est_stamp.ns) {
        last_est_stamp = o.stamp;
        mc::EstimateMsg e;
        e.stamp_us = static_cast<std::uint64_t>((o.stamp.ns - g_rig.offset_ns) / 1000);  // back on the rig's clock
        for (int i = 0; i < 3; ++i) e.p[i] = o.state.p_world_m[i];
        const Eigen::Quaterniond q(o.state.R_world_body);
        const double sgn = q.w() < 0 ? -1.0 : 1.0;
        e.q_xyzw[0] = sgn * q.x();
        e.q_xyzw[1] = sgn * q.y();
        e.q_xyzw[2] = sgn * q.z();
        e.q_xyzw[3] = sgn * q.w();
        e.seq = est_seq++;
        if (mc::encode(e, d)) send(bus, mc::kEstimate, d);
      }
      mc::StatusMsg st;
      st.exec_mode = static_cast<std::uint8_t>(exec.status().mode);
      st.safe_action = static_cast<std::uint8_t>(s.stack.health.action);
      st.lio_phase = static_cast<std::uint8_t>(s.stack.lio.status().phase);
      const std::uint32_t hf = s.stack.health.flags;  // the health task's view of the input streams
      st.flags = static_cast<std::uint8_t>((o.valid ? mc::kStatusOdometryValid : 0) |
                                           (s.stack.policy.loaded() ? mc::kStatusPolicyLoaded : 0) |
                                           ((hf & tasks::kPilotStale) ? mc::kStatusPilotStale : 0) |
                                           ((hf & tasks::kImuStale) ? mc::kStatusImuStale : 0) |
                                           ((hf & tasks::kScanStale) ? mc::kStatusLidarStale : 0) |
                                           (s.stack.mpc.status().corridor_violated ? mc::kStatusCorridorViolated : 0));
      st.deadline_misses = static_cast<std::uint32_t>(exec.status().deadline_misses);
      st.frames = static_cast<std::uint32_t>(exec.status().major_frames);
      st.inputs_rejected = static_cast<std::uint32_t>(inputs_rejected);
      if (mc::encode(st, d)) send(bus, mc::kStatus, d);
      mc::TimingMsg t;
      std::int64_t major_ns = 0;
      for (std::size_t i = 0; i < kTaskTable.size(); ++i)
        if (kTaskTable[i].group == Group::kMajor) major_ns += exec.task_perf(i).last().ns;
      const std::int64_t lio_ns = lio_index >= 0 ? exec.task_perf(static_cast<std::size_t>(lio_index)).last().ns : 0;
      t.frame_us = static_cast<std::uint32_t>(major_ns / 1000);
      t.lio_us = static_cast<std::uint32_t>(lio_ns / 1000);
      t.decision_us = static_cast<std::uint32_t>((major_ns - lio_ns) / 1000);
      t.overruns = static_cast<std::uint16_t>(exec.status().deadline_misses);
      t.seq = timing_seq++;
      if (mc::encode(t, d)) send(bus, mc::kTiming, d);
    }
    if (now >= next_heartbeat) {
      next_heartbeat = now + DurationNs::from_ms(100);
      mc::HeartbeatMsg hb{mc::kNodeFlightComputer, static_cast<std::uint8_t>(exec.status().mode == Mode::kSafe ? 3 : 2),
                          hb_seq++, static_cast<std::uint32_t>((now - t_start).ns / 1000000)};
      std::uint8_t d[64];
      if (mc::encode(hb, d)) send(bus, mc::kHeartbeat, d);
    }
    // 4. Stop conditions.
    if (cfg.duration_s > 0 && (now - t_start).to_s() >= cfg.duration_s) break;
    if (rig_seen && (now - last_rig).to_s() > cfg.rig_timeout_s) {
      if (!cfg.quiet) std::fprintf(stderr, "aware-hil: the rig's heartbeat stopped; ending\n");
      break;
    }
    // 5. Sleep: on the flight board an absolute-time periodic loop (clock_nanosleep to the next
    // minor frame; inputs wait in the kernel's buffer), else until the next frame or input.
    if (cfg.periodic) {
      const TimeNs wake = next_minor;
      (void)clock.sleep_until(wake);
      const std::int64_t late_ns = (clock.now() - wake).ns;
      if (late_ns > rep->wakeup_late_max_ns) rep->wakeup_late_max_ns = late_ns;
      rep->wakeup_late_sum_ns += late_ns;
      ++rep->wakeups;
    } else {
      pollfd p{bus->fd(), POLLIN, 0};
      const std::int64_t wait_ms = std::max<std::int64_t>(0, (next_minor - clock.now()).ns / 1000000);
      (void)::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(wait_ms, 5)));
    }
  }
  rep->major_frames = exec.status().major_frames;
  rep->deadline_misses = exec.status().deadline_misses;
  rep->frames_malformed = bus->stats().rx_malformed + inputs_rejected;
  rep->sector_crc_failures = s.sectors.stats().crc_failures;
  rep->sectors_abandoned = s.sectors.stats().abandoned;
  rep->duplicates = s.sectors.stats().duplicates;
  return 0;
}

}  // namespace aware::board
