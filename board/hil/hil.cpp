#include "board/hil/hil.hpp"

#include <poll.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "board/common/options.hpp"
#include "board/record/record_queue.hpp"
#include "board/hil/odometry_path.hpp"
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
  FixedVector<msg::TimedPoint, Capacity::kScanPoints> scan_points;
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
  std::uint64_t outliers = 0;     // stamps a second or more off the clock (a damaged frame): refused
  bool observe(TimeNs now, std::uint64_t rig_us) {
    const std::int64_t o = now.ns - static_cast<std::int64_t>(rig_us) * 1000;
    if (synced && (o < offset_ns - 1000000000 || o > offset_ns + 1000000000)) {
      ++outliers;
      return false;
    }
    if (!synced || o < offset_ns) {
      if (synced) ++corrections;
      offset_ns = o;
      synced = true;
    }
    return true;
  }
  TimeNs to_local(std::uint64_t rig_us) const { return TimeNs(static_cast<std::int64_t>(rig_us) * 1000 + offset_ns); }
};
RigClock g_rig;
AsyncRecorder g_recorder;  // --record: started before the first cycle, stopped after the last
OdometryPath g_odometry;   // ODOMETRY on its own thread (HilConfig::odometry_thread)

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
void close_scan(HilState& s, StackExecutive& exec, HilReport* rep, TimeNs now) {
  if (!s.scan_open) return;
  s.scan_open = false;
  auto& raw = s.stack.in.raw_scan;
  raw.edit().points.clear();
  for (const auto& p : s.scan_points) (void)raw.edit().points.push_back(p);
  raw.edit().start = g_rig.to_local(s.scan_start_us);
  raw.edit().duration = DurationNs::from_s(s.scan_duration_s);
  raw.publish(raw.get().start);
  if (g_recorder.running()) g_recorder.scan(raw.get(), now);
  s.scan_points.clear();
  ++rep->scans;
  exec.notify_scan();
}

// The board between its set-up and its end: CAN in, the executive, CAN out.
class HilBoard {
 public:
  HilBoard(const HilConfig& cfg, HilState& s, hal::CanBus* bus, HilReport* rep)
      : cfg_(cfg), s_(s), bus_(bus), rep_(rep), exec_(kTaskTable, kExecConfig, clock_) {
    s_.stack.diag.exec_status = &exec_.status();
    s_.stack.start = clock_.now();
    lio_index_ = exec_.find("lio");
    t_start_ = next_minor_ = last_rig_ = next_heartbeat_ = clock_.now();
  }
  void receive();      // drains the bus into the stack's inputs
  void send_outputs(); // setpoint every minor frame; estimate, status, timing after a major frame
  void run();          // until the duration, the rig's heartbeat stopping, or a signal
  void report();
  TimeNs start_time() const { return t_start_; }

 private:
  void on_imu(const hal::CanFrame& f, TimeNs now);
  void on_pilot(const hal::CanFrame& f, TimeNs now);
  void on_sector(const hal::CanFrame& f, TimeNs now);
  void send_setpoint();
  void send_odometry();  // ODOMETRY, once per new IMU sample the stack has taken in
  void send_frame_reports();
  void feed_odometry_path();  // the LIO's new seed and the rig's clock to the ODOMETRY thread
  void sleep_to_next_minor();

  const HilConfig& cfg_;
  HilState& s_;
  hal::CanBus* bus_;
  HilReport* rep_;
  hal::MonotonicClock clock_;
  StackExecutive exec_;
  int lio_index_ = -1;
  TimeNs t_start_, next_minor_, last_rig_, next_heartbeat_;
  bool rig_seen_ = false;
  std::uint8_t sp_seq_ = 0, hb_seq_ = 0, est_seq_ = 0, odo_seq_ = 0;
  Reader odometry_sent_;  // imu_odometry
  std::uint64_t seed_restarts_ = 0;
  bool seed_valid_ = false;
  std::uint16_t timing_seq_ = 0;
  std::uint64_t majors_seen_ = 0, inputs_rejected_ = 0;
  TimeNs last_est_stamp_{-1};
};

void HilBoard::on_imu(const hal::CanFrame& f, TimeNs now) {
  mc::ImuMsg m;
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++inputs_rejected_;
    return;
  }
  if (!g_rig.observe(now, m.stamp_us)) {  // a stamp far off the rig's clock: not a sample to integrate
    ++inputs_rejected_;
    return;
  }
  msg::ImuSample x{g_rig.to_local(m.stamp_us), Vec3(m.gyro_rad_s[0], m.gyro_rad_s[1], m.gyro_rad_s[2]),
                   Vec3(m.accel_m_s2[0], m.accel_m_s2[1], m.accel_m_s2[2])};
  auto& in = s_.stack.in;
  if (in.imu.push(x) != Status::kOk) ++in.imu_overflows;
  in.stamps.imu = now;  // staleness on our own clock, not the rig's stamps
  in.stamps.imu_seen = true;
  ++rep_->imu_rx;
  if (g_recorder.running()) g_recorder.imu(x, now);
}

void HilBoard::on_pilot(const hal::CanFrame& f, TimeNs now) {
  mc::PilotMsg m;
  if (mc::decode(f.data.data(), f.len, &m) != Status::kOk) {
    ++inputs_rejected_;
    return;
  }
  auto& in = s_.stack.in;
  const msg::PilotCommand cmd{Vec3(m.v_m_s[0], m.v_m_s[1], m.v_m_s[2]), m.yaw_rate_rad_s};
  in.pilot.publish(cmd, now);
  in.stamps.pilot = now;
  in.stamps.pilot_seen = true;
  if (g_recorder.running()) g_recorder.pilot(cmd, now);
  ++rep_->pilot_rx;
}

void HilBoard::on_sector(const hal::CanFrame& f, TimeNs now) {
  mc::SectorHeader h;
  const Status st = s_.sectors.push(f.data.data(), f.len, &h, s_.sector_points.data());
  if (st != Status::kOk || !g_rig.synced) return;  // no scan before the clocks are synced
  ++rep_->sectors_rx;
  if (s_.scan_open && h.scan_seq != s_.scan_seq) close_scan(s_, exec_, rep_, now);  // its last sector was lost
  if (!s_.scan_open) {
    s_.scan_open = true;
    s_.scan_seq = h.scan_seq;
    s_.scan_start_us = h.scan_start_us;
    s_.scan_duration_s = h.scan_duration_10us * 1e-5;
  }
  for (int i = 0; i < h.n_points; ++i) {
    const auto& p = s_.sector_points[static_cast<std::size_t>(i)];
    const float dt = static_cast<float>(h.sector_offset_us * 1e-6) + p.t_s;
    if (s_.scan_points.push_back(msg::TimedPoint{p.x, p.y, p.z, dt}) != Status::kOk) ++rep_->points_dropped;
  }
  if (h.flags & 1u) close_scan(s_, exec_, rep_, now);
}

void HilBoard::receive() {
  hal::CanFrame f;
  while (bus_->receive(&f) == Status::kOk) {
    const TimeNs now = clock_.now();
    if (f.id == mc::kImu.id) {
      on_imu(f, now);
    } else if (f.id == mc::kPilot.id) {
      on_pilot(f, now);
    } else if (f.id == mc::kLidarBlock.id) {
      on_sector(f, now);
    } else if (f.id == mc::kHeartbeat.id) {
      mc::HeartbeatMsg m;
      if (mc::decode(f.data.data(), f.len, &m) == Status::kOk && m.node_id == mc::kNodeHil) {
        last_rig_ = now;
        rig_seen_ = true;
      }
    }
  }
}

void HilBoard::send_setpoint() {
  const auto& sp = s_.stack.topics.setpoint.get();
  mc::SetpointMsg m;
  for (int i = 0; i < 3; ++i) {
    m.p[i] = sp.p_world_m[i];
    m.v[i] = sp.v_world_m_s[i];
    m.a[i] = sp.a_world_m_s2[i];
  }
  m.yaw_rad = sp.yaw_rad;
  m.yaw_rate_rad_s = sp.yaw_rate_rad_s;
  m.valid = sp.valid;
  m.hold = s_.stack.topics.health.get().action != msg::SafeAction::kNone;
  m.seq = sp_seq_++;
  std::uint8_t d[64];
  if (mc::encode(m, d)) {  // never a non-finite setpoint on the wire (output task checks too)
    send(bus_, mc::kSetpoint, d);
    ++rep_->setpoints_tx;
  }
}

void HilBoard::send_odometry() {
  const auto& topic = s_.stack.topics.imu_odometry;
  if (!odometry_sent_.take_new(topic)) return;
  const msg::ImuOdometry& o = topic.get();
  if (!o.valid) return;
  const std::int64_t latency_us = (clock_.now() - o.stamp).ns / 1000;
  const mc::OdometryMsg m =  // back on the rig's clock
      mc::odometry_msg(o, static_cast<std::uint64_t>((o.stamp.ns - g_rig.offset_ns) / 1000), latency_us, odo_seq_++);
  std::uint8_t d[64];
  if (mc::encode(m, d)) {
    send(bus_, mc::kOdometry, d);
    ++rep_->odometry_tx;
    rep_->note_odometry_latency(latency_us);
  }
}

void HilBoard::feed_odometry_path() {
  if (g_rig.synced) g_odometry.publish_rig_offset(g_rig.offset_ns);
  const auto& lio = s_.stack.tasks.lio;
  const bool valid = lio.imu_odometry().valid;
  if (lio.imu_odometry_restarts() != seed_restarts_ || valid != seed_valid_) {
    seed_restarts_ = lio.imu_odometry_restarts();
    seed_valid_ = valid;
    tasks::ImuOdometrySeed seed = lio.imu_odometry_seed();
    seed.valid = seed.valid && valid;  // the filter stopped since its last scan
    g_odometry.publish_seed(seed);
  }
}

void HilBoard::send_frame_reports() {
  std::uint8_t d[64];
  const Stack& st = s_.stack;
  const auto& o = st.topics.odometry.get();
  if (o.valid && o.stamp.ns != last_est_stamp_.ns) {
    last_est_stamp_ = o.stamp;
    mc::EstimateMsg e;
    e.stamp_us = static_cast<std::uint64_t>((o.stamp.ns - g_rig.offset_ns) / 1000);  // back on the rig's clock
    for (int i = 0; i < 3; ++i) e.p[i] = o.p_world_m[i];
    mc::quat_xyzw_of(o.R_world_body, e.q_xyzw);
    e.seq = est_seq_++;
    if (mc::encode(e, d)) send(bus_, mc::kEstimate, d);
  }
  mc::StatusMsg sm;
  const auto& es = exec_.status();
  sm.exec_mode = static_cast<std::uint8_t>(es.mode);
  sm.safe_action = static_cast<std::uint8_t>(st.topics.health.get().action);
  sm.lio_phase = static_cast<std::uint8_t>(st.tasks.lio.status().phase);
  const std::uint32_t hf = st.topics.health.get().flags;  // the health task's view of the input streams
  sm.flags = static_cast<std::uint8_t>((o.valid ? mc::kStatusOdometryValid : 0) |
                                       (st.tasks.policy.loaded() ? mc::kStatusPolicyLoaded : 0) |
                                       ((hf & msg::kPilotStale) ? mc::kStatusPilotStale : 0) |
                                       ((hf & msg::kImuStale) ? mc::kStatusImuStale : 0) |
                                       ((hf & msg::kScanStale) ? mc::kStatusLidarStale : 0) |
                                       (st.tasks.mpc.status().corridor_violated ? mc::kStatusCorridorViolated : 0) |
                                       (st.diag.push_refused ? mc::kStatusPushRefused : 0) |
                                       (st.diag.push_unseen ? mc::kStatusPushUnseen : 0));
  sm.deadline_misses = static_cast<std::uint32_t>(es.deadline_misses);
  sm.frames = static_cast<std::uint32_t>(es.major_frames);
  sm.inputs_rejected = static_cast<std::uint32_t>(inputs_rejected_);
  sm.hold_reason = static_cast<std::uint8_t>(st.diag.hold_reason);
  sm.lio_resets = static_cast<std::uint8_t>(st.tasks.lio.status().resets & 0xffu);
  if (mc::encode(sm, d)) send(bus_, mc::kStatus, d);
  mc::TimingMsg t;
  std::int64_t major_ns = 0;
  for (std::size_t i = 0; i < kTaskTable.size(); ++i)
    if (kTaskTable[i].group == Group::kMajor) major_ns += exec_.task_perf(i).last().ns;
  const std::int64_t lio_ns = lio_index_ >= 0 ? exec_.task_perf(static_cast<std::size_t>(lio_index_)).last().ns : 0;
  t.frame_us = static_cast<std::uint32_t>(major_ns / 1000);
  t.lio_us = static_cast<std::uint32_t>(lio_ns / 1000);
  t.decision_us = static_cast<std::uint32_t>((major_ns - lio_ns) / 1000);
  t.overruns = static_cast<std::uint16_t>(es.deadline_misses);
  t.seq = timing_seq_++;
  if (mc::encode(t, d)) send(bus_, mc::kTiming, d);
}

void HilBoard::send_outputs() {
  const TimeNs now = clock_.now();
  if (now >= next_minor_) {
    next_minor_ = next_minor_ + kExecConfig.minor_period;
    if (next_minor_ < now) next_minor_ = now + kExecConfig.minor_period;
    send_setpoint();
  }
  if (!g_odometry.running()) send_odometry();
  if (exec_.status().major_frames != majors_seen_) {
    majors_seen_ = exec_.status().major_frames;
    send_frame_reports();
  }
  if (now >= next_heartbeat_) {
    next_heartbeat_ = now + DurationNs::from_ms(100);
    mc::HeartbeatMsg hb{mc::kNodeFlightComputer, static_cast<std::uint8_t>(exec_.status().mode == Mode::kSafe ? 3 : 2),
                        hb_seq_++, static_cast<std::uint32_t>((now - t_start_).ns / 1000000)};
    std::uint8_t d[64];
    if (mc::encode(hb, d)) send(bus_, mc::kHeartbeat, d);
  }
}

// On the flight board an absolute-time periodic loop (clock_nanosleep to the next minor frame;
// inputs wait in the kernel's buffer), else until the next frame or input.
void HilBoard::sleep_to_next_minor() {
  if (cfg_.periodic) {
    const TimeNs wake = next_minor_;
    (void)clock_.sleep_until(wake);
    const std::int64_t late_ns = (clock_.now() - wake).ns;
    if (late_ns > rep_->wakeup_late_max_ns) rep_->wakeup_late_max_ns = late_ns;
    rep_->wakeup_late_sum_ns += late_ns;
    ++rep_->wakeups;
  } else {
    pollfd p{bus_->fd(), POLLIN, 0};
    const std::int64_t wait_ms = std::max<std::int64_t>(0, (next_minor_ - clock_.now()).ns / 1000000);
    (void)::poll(&p, 1, static_cast<int>(std::min<std::int64_t>(wait_ms, 5)));
  }
}

void HilBoard::run() {
  while (!g_stop) {
    receive();
    const std::uint64_t majors = exec_.status().major_frames, minors = exec_.status().minor_frames;
    const TimeNs t_poll = clock_.now();
    exec_.poll(s_.stack);
    send_outputs();
    if (g_odometry.running()) feed_odometry_path();
    // A recorded tick is a poll that ran a frame (the others change nothing); its outputs follow it.
    if (g_recorder.running() && (exec_.status().minor_frames != minors || exec_.status().major_frames != majors)) {
      const bool ran = exec_.status().major_frames != majors;
      g_recorder.tick(t_poll);
      g_recorder.outputs(s_.stack, exec_.status().major_frames, t_poll, ran,
                         ran ? (clock_.now() - t_poll).to_ms() : 0.0);
    }
    const TimeNs now = clock_.now();
    if (cfg_.duration_s > 0 && (now - t_start_).to_s() >= cfg_.duration_s) break;
    if (rig_seen_ && (now - last_rig_).to_s() > cfg_.rig_timeout_s) {
      if (!cfg_.quiet) std::fprintf(stderr, "aware-hil: the rig's heartbeat stopped; ending\n");
      break;
    }
    sleep_to_next_minor();
  }
}

void HilBoard::report() {
  rep_->major_frames = exec_.status().major_frames;
  rep_->deadline_misses = exec_.status().deadline_misses;
  rep_->frames_malformed = bus_->stats().rx_malformed + inputs_rejected_;
  rep_->sector_crc_failures = s_.sectors.stats().crc_failures;
  rep_->sectors_abandoned = s_.sectors.stats().abandoned;
  rep_->duplicates = s_.sectors.stats().duplicates;
}

bool start_recording(const HilConfig& cfg, TimeNs board_start, char* why, std::size_t why_len) {
  record::RecordConfig rc;
  rc.board = cfg.periodic ? "fc" : "hil";
  rc.method = cfg.method;
  rc.sensor = cfg.sensor.name;
  rc.mount = cfg.mount;
  rc.observability = cfg.observability;
  rc.clock = "wall";
  rc.start_ns = board_start.ns;
  rc.extra = {{"can", cfg.can}};
  std::string policy;
  if (method_uses_policy(cfg.method)) {
    const char* file = cfg.policy_file != nullptr ? cfg.policy_file : kDefaultPolicyFile;
    if (std::FILE* f = std::fopen(file, "rb")) {
      char buf[65536];
      for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) policy.append(buf, n);
      std::fclose(f);
    }
    const char* slash = std::strrchr(file, '/');
    rc.policy_name = slash != nullptr ? slash + 1 : file;
  }
  std::string error;
  if (!g_recorder.start(cfg.record_file, rc, rc.policy_name.empty() ? nullptr : &policy, Capacity::kRecordQueueBytes,
                        &error)) {
    std::snprintf(why, why_len, "%s", error.c_str());
    return false;
  }
  return true;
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
  sc.mount = cfg.mount;
  sc.observability = cfg.observability;
  if (!configure_method(cfg.method, &sc, why, why_len)) return 2;
  s.stack.configure(sc);
  if (method_uses_policy(cfg.method)) {
    const char* file = cfg.policy_file != nullptr ? cfg.policy_file : kDefaultPolicyFile;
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
  if (cfg.odometry_thread && !g_odometry.start(cfg.can, why, why_len)) return 2;
  HilBoard board(cfg, s, bus, rep);
  if (cfg.record_file != nullptr && !start_recording(cfg, board.start_time(), why, why_len)) return 2;
  if (!cfg.quiet) std::fprintf(stderr, "aware-hil: executive up on %s, method %s\n", cfg.can, cfg.method);
  board.run();
  board.report();
  if (g_odometry.running()) {
    g_odometry.stop();
    rep->odometry_tx = g_odometry.sent();
    rep->odometry_latency_hist = g_odometry.latency_hist();
    rep->odometry_latency_max_us = g_odometry.latency_max_us();
    rep->odometry_own_latency_hist = g_odometry.own_latency_hist();
    rep->odometry_own_latency_max_us = g_odometry.own_latency_max_us();
  }
  if (g_recorder.running()) {
    std::string error;
    const bool ok = g_recorder.stop(&error);
    const RecordQueueStats q = g_recorder.stats();
    rep->record_records = q.queued;
    rep->record_dropped = q.dropped;
    rep->record_dropped_scans = q.dropped_scans;
    rep->record_bytes = g_recorder.bytes_written();
    rep->record_queue_high_water = q.high_water_bytes;
    if (!ok) {
      std::snprintf(why, why_len, "%s", error.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace aware::board
