// The cyclic executive: a constexpr task table, a major frame per LiDAR scan (with a timer
// fallback when scans stop), minor frames for high-rate work, a deadline monitor that times
// every task with the injected clock, frame-slip detection and the overrun ladder.
//
// Threading: one thread. poll() drives both rate groups (every board: SIL, HIL, the flight
// board); run_minor_frame() and run_major_frame() are public for tests. They must not run on two
// threads at once: both write the shared status (run_task's overrun and error fields, the mode),
// and the topics they exchange have no synchronisation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/clock.hpp"
#include "core/cycle_guard.hpp"
#include "core/overrun_ladder.hpp"
#include "core/perf_counter.hpp"
#include "core/status.hpp"
#include "core/time.hpp"

namespace aware {

enum class Group : std::uint8_t { kMajor, kMinor };
enum class OverrunPolicy : std::uint8_t {
  kMandatory,  // always runs its entry
  kOptional,   // skipped from Mode::kSkipOptional on (its `fallback` runs instead, if any)
  kReusable,   // runs its `fallback` instead of its entry from Mode::kReuseOutputs on
};
enum class Trigger : std::uint8_t { kScan, kTimer, kMinor };

struct FrameInfo {
  std::uint64_t major_index = 0;  // frames since start, per group
  std::uint64_t minor_index = 0;
  TimeNs due;    // nominal start of this frame (scan arrival, timer due time or minor tick)
  TimeNs start;  // when the executive began it
  Trigger trigger = Trigger::kMinor;
  Mode mode = Mode::kNominal;
};

template <class Ctx>
using TaskFn = Status (*)(Ctx&, const FrameInfo&);

// One row of the task table. Rows are constexpr; designated initialisers keep them readable.
template <class Ctx>
struct TaskSpec {
  const char* name = "";
  TaskFn<Ctx> entry = nullptr;
  Group group = Group::kMajor;
  std::uint16_t divider = 1;  // runs every `divider` frames of its group
  std::uint32_t budget_us = 0;
  std::uint8_t priority = 0;  // lower runs first within its group
  OverrunPolicy policy = OverrunPolicy::kMandatory;
  TaskFn<Ctx> fallback = nullptr;  // cheap replacement used by the ladder (hold or shift last output)
};

struct ExecConfig {
  DurationNs major_period = DurationNs::from_ms(100);    // one LiDAR scan
  DurationNs major_deadline = DurationNs::from_ms(100);  // a frame that ends later than due + this is a miss
  DurationNs minor_period = DurationNs::from_ms(5);
  DurationNs scan_timeout = DurationNs::from_ms(120);  // no scan for this long after the last frame: timer frame
  LadderConfig ladder{};
};

// The executive's status topic.
struct ExecStatus {
  Mode mode = Mode::kNominal;
  std::uint64_t major_frames = 0;
  std::uint64_t minor_frames = 0;
  std::uint64_t scan_frames = 0;
  std::uint64_t timer_frames = 0;
  std::uint64_t deadline_misses = 0;  // major frames that ended after due + major_deadline
  std::uint64_t frame_slips = 0;      // major frames still running when the next one was due
  std::uint64_t minor_overruns = 0;   // minor frames longer than minor_period
  std::uint64_t minor_slips = 0;      // minor ticks lost because the executive was late
  std::uint64_t scans_dropped = 0;    // a scan arrived while the previous one was still pending
  std::uint64_t task_overruns = 0;
  std::uint64_t task_errors = 0;
  std::uint64_t safe_mode_entries = 0;
  std::uint64_t recoveries = 0;
  std::uint32_t consecutive_misses = 0;
  std::uint32_t consecutive_clean = 0;
  std::int16_t last_overrun_task = -1;  // table index of the last task over its budget
  std::int16_t last_error_task = -1;
  Status last_error = Status::kOk;
  DurationNs last_major_duration;
};

// Checks a table at compile time: static_assert(validate_table(kTasks) == Status::kOk).
template <class Ctx, std::size_t N>
constexpr Status validate_table(const std::array<TaskSpec<Ctx>, N>& table) {
  for (std::size_t i = 0; i < N; ++i) {
    const auto& t = table[i];
    if (t.name == nullptr || t.name[0] == '\0') return Status::kInvalidArgument;
    if (t.divider == 0 || t.budget_us == 0) return Status::kInvalidArgument;
#ifndef AWARE_SANITIZE
    // UBSan builds cannot fold a function-address comparison at compile time (GCC); run_task()
    // still rejects a null entry at run time there.
    if (t.entry == nullptr) return Status::kInvalidArgument;
    if (t.policy == OverrunPolicy::kReusable && t.fallback == nullptr) return Status::kInvalidArgument;
#endif
    for (std::size_t j = 0; j < i; ++j) {
      const char* a = t.name;
      const char* b = table[j].name;
      while (*a != '\0' && *a == *b) ++a, ++b;
      if (*a == *b) return Status::kInvalidArgument;  // duplicate name
    }
  }
  return Status::kOk;
}

// Sum of budgets of one group: a board can static_assert it fits its frame.
template <class Ctx, std::size_t N>
constexpr std::uint64_t group_budget_us(const std::array<TaskSpec<Ctx>, N>& table, Group g) {
  std::uint64_t sum = 0;
  for (const auto& t : table) sum += t.group == g ? t.budget_us : 0;
  return sum;
}

template <class Ctx, std::size_t N>
class Executive {
 public:
  using Table = std::array<TaskSpec<Ctx>, N>;

  Executive(const Table& table, const ExecConfig& cfg, Clock& clock)
      : table_(table), cfg_(cfg), clock_(clock), ladder_(cfg.ladder) {
    sort_by_priority();
    const TimeNs t0 = clock_.now();
    next_minor_due_ = t0 + cfg_.minor_period;
    next_timer_due_ = t0 + cfg_.scan_timeout;
  }

  // Called by the LiDAR source when a scan is complete. The frame's due time is the executive's
  // clock at this call, not the sensor stamp, so a bad sensor clock cannot bend the deadline.
  void notify_scan() {
    if (scan_pending_) ++status_.scans_dropped;
    scan_pending_ = true;
    scan_due_ = clock_.now();
  }

  // Single-thread driver: runs the minor frame if due, then the major frame if a scan is pending
  // or the timer fallback is due. Returns the number of frames run.
  int poll(Ctx& ctx) {
    int frames = 0;
    const TimeNs now = clock_.now();
    if (now >= next_minor_due_) {
      const std::int64_t late_ticks = (now - next_minor_due_) / cfg_.minor_period;
      status_.minor_slips += static_cast<std::uint64_t>(late_ticks);
      const TimeNs due = next_minor_due_ + cfg_.minor_period * late_ticks;
      next_minor_due_ = due + cfg_.minor_period;
      run_minor_frame(ctx, due);
      ++frames;
    }
    if (scan_pending_) {
      scan_pending_ = false;
      run_major_frame(ctx, scan_due_, Trigger::kScan);
      ++frames;
    } else if (clock_.now() >= next_timer_due_) {
      // Scans stopped: keep the major frame alive on the timer, aligned to the latest due slot.
      const TimeNs now2 = clock_.now();
      const std::int64_t late = (now2 - next_timer_due_) / cfg_.major_period;
      run_major_frame(ctx, next_timer_due_ + cfg_.major_period * late, Trigger::kTimer);
      ++frames;
    }
    return frames;
  }

  void run_minor_frame(Ctx& ctx, TimeNs due) {
    CycleGuard guard;
    const FrameInfo info = begin_frame(due, Trigger::kMinor);
    for (std::size_t k = 0; k < minor_count_; ++k) run_task(ctx, info, minor_order_[k], minor_index_);
    const DurationNs took = clock_.now() - info.start;
    minor_perf_.record(took);
    if (took > cfg_.minor_period) ++status_.minor_overruns;
    ++minor_index_;
    ++status_.minor_frames;
  }

  void run_major_frame(Ctx& ctx, TimeNs due, Trigger trigger) {
    CycleGuard guard;
    const FrameInfo info = begin_frame(due, trigger);
    for (std::size_t k = 0; k < major_count_; ++k) run_task(ctx, info, major_order_[k], major_index_);
    const TimeNs end = clock_.now();
    const DurationNs took = end - info.start;
    major_perf_.record(took);
    status_.last_major_duration = took;

    const bool missed = end > due + cfg_.major_deadline;
    if (missed) ++status_.deadline_misses;
    if (end > due + cfg_.major_period) ++status_.frame_slips;  // frame k+1 was due while k still ran
    status_.mode = ladder_.on_frame(missed);
    status_.consecutive_misses = ladder_.consecutive_misses();
    status_.consecutive_clean = ladder_.consecutive_clean();
    status_.safe_mode_entries = ladder_.safe_entries();
    status_.recoveries = ladder_.recoveries();

    ++major_index_;
    ++status_.major_frames;
    if (trigger == Trigger::kScan) {
      ++status_.scan_frames;
      next_timer_due_ = due + cfg_.scan_timeout;
    } else {
      ++status_.timer_frames;
      next_timer_due_ = due + cfg_.major_period;
    }
  }

  const ExecStatus& status() const { return status_; }
  const PerfCounter& task_perf(std::size_t i) const { return task_perf_[i]; }
  const PerfCounter& major_perf() const { return major_perf_; }
  const PerfCounter& minor_perf() const { return minor_perf_; }
  const Table& table() const { return table_; }
  const ExecConfig& config() const { return cfg_; }
  static constexpr std::size_t task_count() { return N; }
  // Table index of a task by name, or -1.
  int find(const char* name) const {
    for (std::size_t i = 0; i < N; ++i) {
      const char* a = table_[i].name;
      const char* b = name;
      while (*a != '\0' && *a == *b) ++a, ++b;
      if (*a == *b) return static_cast<int>(i);
    }
    return -1;
  }

 private:
  enum class Action : std::uint8_t { kRun, kFallback, kSkip };

  FrameInfo begin_frame(TimeNs due, Trigger trigger) const {
    FrameInfo info;
    info.minor_index = minor_index_;
    info.major_index = major_index_;
    info.due = due;
    info.start = clock_.now();
    info.trigger = trigger;
    info.mode = status_.mode;
    return info;
  }

  static Action action_for(OverrunPolicy p, Mode m) {
    switch (p) {
      case OverrunPolicy::kMandatory: return Action::kRun;
      case OverrunPolicy::kOptional: return m >= Mode::kSkipOptional ? Action::kSkip : Action::kRun;
      case OverrunPolicy::kReusable: return m >= Mode::kReuseOutputs ? Action::kFallback : Action::kRun;
    }
    return Action::kRun;
  }

  void run_task(Ctx& ctx, const FrameInfo& info, std::uint8_t idx, std::uint64_t frame_index) {
    const TaskSpec<Ctx>& t = table_[idx];
    if (frame_index % t.divider != 0) return;
    PerfCounter& perf = task_perf_[idx];
    const Action a = action_for(t.policy, info.mode);
    if (a == Action::kSkip) {
      perf.count_skip();
      if (t.fallback != nullptr) (void)t.fallback(ctx, info);
      return;
    }
    const TaskFn<Ctx> fn = a == Action::kFallback ? t.fallback : t.entry;
    if (a == Action::kFallback) perf.count_skip();
    const TimeNs t0 = clock_.now();
    const Status st = fn != nullptr ? fn(ctx, info) : Status::kInvalidArgument;
    const DurationNs took = clock_.now() - t0;
    perf.record(took);
    if (took > DurationNs::from_us(t.budget_us)) {
      perf.count_overrun();
      ++status_.task_overruns;
      status_.last_overrun_task = static_cast<std::int16_t>(idx);
    }
    if (st != Status::kOk && st != Status::kDegraded) {
      perf.count_error();
      ++status_.task_errors;
      status_.last_error_task = static_cast<std::int16_t>(idx);
      status_.last_error = st;
    }
  }

  void sort_by_priority() {
    // Stable insertion sort by (group, priority): small N, done once at init.
    for (std::size_t i = 0; i < N; ++i) {
      const auto idx = static_cast<std::uint8_t>(i);
      if (table_[i].group == Group::kMajor) {
        insert_sorted(major_order_, major_count_, idx);
      } else {
        insert_sorted(minor_order_, minor_count_, idx);
      }
    }
  }

  void insert_sorted(std::array<std::uint8_t, N>& order, std::size_t& count, std::uint8_t idx) {
    std::size_t pos = count;
    while (pos > 0 && table_[order[pos - 1]].priority > table_[idx].priority) {
      order[pos] = order[pos - 1];
      --pos;
    }
    order[pos] = idx;
    ++count;
  }

  static_assert(N <= 255, "task indices are stored in 8 bits");

  Table table_;
  ExecConfig cfg_;
  Clock& clock_;
  OverrunLadder ladder_;
  ExecStatus status_{};
  std::array<PerfCounter, N> task_perf_{};
  PerfCounter major_perf_{};
  PerfCounter minor_perf_{};
  std::array<std::uint8_t, N> major_order_{};
  std::array<std::uint8_t, N> minor_order_{};
  std::size_t major_count_ = 0;
  std::size_t minor_count_ = 0;
  std::uint64_t major_index_ = 0;
  std::uint64_t minor_index_ = 0;
  TimeNs next_minor_due_;
  TimeNs next_timer_due_;
  TimeNs scan_due_;
  bool scan_pending_ = false;
};

}  // namespace aware
