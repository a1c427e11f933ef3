#include "board/record/record_queue.hpp"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <vector>

namespace aware::board {
namespace {

// The writer thread leaves the cycle's CPU and real-time priority behind: a pinned SCHED_FIFO
// parent would otherwise hand both to it.
void leave_realtime() {
  sched_param p{};
  (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);
  cpu_set_t mine;
  CPU_ZERO(&mine);
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  if (pthread_getaffinity_np(pthread_self(), sizeof mine, &mine) != 0 || CPU_COUNT(&mine) != 1 || cpus < 2) return;
  cpu_set_t others;
  CPU_ZERO(&others);
  for (int c = 0; c < cpus && c < CPU_SETSIZE; ++c)
    if (!CPU_ISSET(c, &mine)) CPU_SET(c, &others);
  (void)pthread_setaffinity_np(pthread_self(), sizeof others, &others);
}

// The queued messages are plain data (Eigen's fixed-size matrices are arrays of doubles).
template <class T>
T read_as(const std::uint8_t* p) {
  T x;
  std::memcpy(static_cast<void*>(&x), p, sizeof x);
  return x;
}

}  // namespace

bool AsyncRecorder::start(const std::string& path, const record::RecordConfig& cfg, const std::string* policy_bytes,
                          std::size_t ring_bytes, std::string* error) {
  if (!rec_.open(path, cfg, policy_bytes, error)) return false;
  cap_ = ring_bytes;
  ring_.reset(new std::uint8_t[cap_]);
  std::memset(ring_.get(), 0, cap_);  // every page touched before the first cycle
  writer_ = std::thread([this] { writer_main(); });
  return true;
}

void AsyncRecorder::copy_in(std::size_t at, const void* p, std::size_t n) {
  if (n == 0) return;
  const std::size_t o = at % cap_, first = std::min(n, cap_ - o);
  std::memcpy(ring_.get() + o, p, first);
  std::memcpy(ring_.get(), static_cast<const std::uint8_t*>(p) + first, n - first);
}

void AsyncRecorder::copy_out(std::size_t at, void* p, std::size_t n) const {
  if (n == 0) return;
  const std::size_t o = at % cap_, first = std::min(n, cap_ - o);
  std::memcpy(p, ring_.get() + o, first);
  std::memcpy(static_cast<std::uint8_t*>(p) + first, ring_.get(), n - first);
}

bool AsyncRecorder::push(Kind k, TimeNs t, const void* a, std::size_t na, const void* b, std::size_t nb) {
  if (!ring_) return false;
  const std::size_t need = sizeof(Head) + na + nb;
  const std::size_t head = head_.load(std::memory_order_relaxed);
  const std::size_t held = head - tail_.load(std::memory_order_acquire);
  if (held + need > cap_) {
    ++stats_.dropped;
    if (k == kScan) ++stats_.dropped_scans;
    return false;
  }
  const Head h{k, static_cast<std::uint32_t>(na + nb), t.ns};
  copy_in(head, &h, sizeof h);
  if (na > 0) copy_in(head + sizeof h, a, na);
  if (nb > 0) copy_in(head + sizeof h + na, b, nb);
  head_.store(head + need, std::memory_order_release);
  ++stats_.queued;
  stats_.high_water_bytes = std::max(stats_.high_water_bytes, held + need);
  return true;
}

void AsyncRecorder::imu(const msg::ImuSample& m, TimeNs now) { (void)push(kImu, now, &m, sizeof m); }

void AsyncRecorder::pilot(const msg::PilotCommand& p, TimeNs now) {
  (void)push(kPilot, now, &p, sizeof p);
  (void)push(kHeard, now, nullptr, 0);
}

void AsyncRecorder::tick(TimeNs now) { (void)push(kTick, now, nullptr, 0); }

void AsyncRecorder::scan(const RawScanMsg& raw, TimeNs now) {
  const std::int64_t times[2] = {raw.start.ns, raw.duration.ns};
  (void)push(kScan, now, times, sizeof times, raw.points.begin(), raw.points.size() * sizeof(tasks::TimedPoint));
}

void AsyncRecorder::outputs(const Stack& s, std::uint64_t major_frames, TimeNs now, bool major_ran, double major_ms) {
  const auto& t = s.topics;
  if (t.setpoint.seq() != cursor_.setpoint && t.setpoint.get().valid) (void)push(kSetpoint, now, &t.setpoint.get(), sizeof(msg::Setpoint));
  cursor_.setpoint = t.setpoint.seq();
  if (t.odometry.seq() != cursor_.odometry) (void)push(kOdometry, now, &t.odometry.get(), sizeof(msg::Odometry));
  cursor_.odometry = t.odometry.seq();
  if (t.imu_odometry.seq() != cursor_.imu_odometry && t.imu_odometry.get().valid)
    (void)push(kImuOdometry, now, &t.imu_odometry.get(), sizeof(msg::ImuOdometry));
  cursor_.imu_odometry = t.imu_odometry.seq();
  if (major_frames != cursor_.majors) {
    const record::StatusSnapshot st = record::status_of(s);
    (void)push(kStatus, now, &st, sizeof st);
  }
  cursor_.majors = major_frames;
  if (major_ran) (void)push(kTiming, now, &major_ms, sizeof major_ms);
}

void AsyncRecorder::write_one(const Head& h, const std::uint8_t* p) {
  const TimeNs t(h.t_ns);
  using record::OutputKind;
  switch (h.kind) {
    case kImu: rec_.imu(read_as<msg::ImuSample>(p), t); break;
    case kPilot: rec_.pilot_command(read_as<msg::PilotCommand>(p), t); break;
    case kHeard: rec_.pilot_heard(t); break;
    case kTick: rec_.tick(t); break;
    case kScan: {
      const auto start = read_as<std::int64_t>(p), duration = read_as<std::int64_t>(p + 8);
      const std::size_t n = (h.bytes - 16) / sizeof(tasks::TimedPoint);
      std::vector<tasks::TimedPoint> pts(n);
      std::memcpy(pts.data(), p + 16, n * sizeof(tasks::TimedPoint));
      rec_.scan(TimeNs(start), DurationNs(duration), pts.data(), n, t);
      break;
    }
    case kSetpoint: rec_.output(OutputKind::kSetpointMsg, record::encode_setpoint(read_as<msg::Setpoint>(p)), t); break;
    case kOdometry: {
      const auto o = read_as<msg::Odometry>(p);
      rec_.output(OutputKind::kOdometryMsg, record::encode_odometry(o), t);
      rec_.output(OutputKind::kPoseMsg, record::encode_pose(o), t);
      break;
    }
    case kImuOdometry:
      rec_.output(OutputKind::kImuOdometryMsg, record::encode_imu_odometry(read_as<msg::ImuOdometry>(p)), t);
      break;
    case kStatus: rec_.output(OutputKind::kStatusMsg, record::encode_status(read_as<record::StatusSnapshot>(p)), t); break;
    case kTiming: rec_.timing(read_as<double>(p), read_as<double>(p), t); break;
    default: break;
  }
}

void AsyncRecorder::writer_main() {
  leave_realtime();
  std::vector<std::uint8_t> payload;
  while (true) {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t head = head_.load(std::memory_order_acquire);
    if (tail == head) {
      if (stopping_.load(std::memory_order_acquire) && head_.load(std::memory_order_acquire) == tail) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      continue;
    }
    Head h;
    copy_out(tail, &h, sizeof h);
    payload.resize(h.bytes);
    copy_out(tail + sizeof h, payload.data(), h.bytes);
    tail_.store(tail + sizeof h + h.bytes, std::memory_order_release);  // the slot is free before the encoding
    write_one(h, payload.data());
    bytes_written_.store(rec_.bytes(), std::memory_order_relaxed);
  }
}

bool AsyncRecorder::stop(std::string* error) {
  if (!ring_) return true;
  stopping_.store(true, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  const bool ok = rec_.close(error);
  bytes_written_.store(rec_.bytes(), std::memory_order_relaxed);
  ring_.reset();
  return ok;
}

RecordQueueStats AsyncRecorder::stats() const { return stats_; }

}  // namespace aware::board
