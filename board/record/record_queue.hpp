// The boards' recorder (aware-hil --record, aware-fc record = FILE): the cycle copies each input and
// output into a fixed byte ring, sized at start-up, and a writer thread (normal priority, off the
// real-time CPU) encodes and writes them to MCAP (board/record/recorder.hpp). The cycle never
// blocks, allocates or touches the disk; when the ring is full the record is dropped and counted.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "board/record/recorder.hpp"

namespace aware::board {

struct RecordQueueStats {
  std::uint64_t queued = 0, dropped = 0;  // records
  std::uint64_t dropped_scans = 0;
  std::size_t high_water_bytes = 0;       // the most the ring held
};

class AsyncRecorder {
 public:
  AsyncRecorder() = default;
  AsyncRecorder(const AsyncRecorder&) = delete;
  AsyncRecorder& operator=(const AsyncRecorder&) = delete;
  ~AsyncRecorder() { std::string ignored; (void)stop(&ignored); }

  // Init time: maps and touches the ring, opens the file, starts the writer thread.
  bool start(const std::string& path, const record::RecordConfig& cfg, const std::string* policy_bytes,
             std::size_t ring_bytes, std::string* error);
  bool running() const { return ring_ != nullptr; }

  // The cycle: copies, never blocks.
  void imu(const msg::ImuSample& m, TimeNs now);
  void pilot(const msg::PilotCommand& p, TimeNs now);  // a command, then the link heard (one record each)
  void tick(TimeNs now);
  void scan(const RawScanMsg& raw, TimeNs now);
  // After the executive's poll and the board's sends: what the stack published since the last call.
  void outputs(const Stack& s, std::uint64_t major_frames, TimeNs now, bool major_ran, double major_ms);

  // Drains the ring, closes the file. False with *error if the file could not be written.
  bool stop(std::string* error);
  RecordQueueStats stats() const;
  std::uint64_t bytes_written() const { return bytes_written_.load(std::memory_order_relaxed); }

 private:
  enum Kind : std::uint8_t { kImu = 1, kPilot, kHeard, kTick, kScan, kSetpoint, kOdometry, kImuOdometry, kStatus, kTiming };
  struct Head {
    std::uint32_t kind, bytes;  // bytes of payload after the head
    std::int64_t t_ns;
  };
  bool push(Kind k, TimeNs t, const void* a, std::size_t na, const void* b = nullptr, std::size_t nb = 0);
  void copy_in(std::size_t at, const void* p, std::size_t n);
  void copy_out(std::size_t at, void* p, std::size_t n) const;
  void writer_main();
  void write_one(const Head& h, const std::uint8_t* payload);

  std::unique_ptr<std::uint8_t[]> ring_;
  std::size_t cap_ = 0;
  std::atomic<std::size_t> head_{0}, tail_{0};  // bytes ever written, read (head - tail = held)
  std::atomic<bool> stopping_{false};
  std::thread writer_;
  record::Recorder rec_;
  record::OutputCursor cursor_{};
  RecordQueueStats stats_{};
  std::atomic<std::uint64_t> bytes_written_{0};
  std::string error_;
};

}  // namespace aware::board
