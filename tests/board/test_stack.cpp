// The board's stack end to end on the simulated clock: scans in, plan out, through the real
// task table (panorama, observability, MPC, health).
#include <catch2/catch.hpp>

#include <string>

#include "board/common/stack.hpp"
#include "hal/sim/sim_clock.hpp"
#include "tools/bench/synthetic_scenes.hpp"

using namespace aware;

namespace {
// A corridor-like room: walls at y = +-3, floor, and a side box; points in the body frame.
const aware::tools::Points& room() {
  static const aware::tools::Points pts = [] {
    aware::tools::Points p;
    aware::tools::add_rect(&p, Vec3(-20, -3, -1.5), Vec3(40, 0, 0), Vec3(0, 0, 4), 0.1);
    aware::tools::add_rect(&p, Vec3(-20, 3, -1.5), Vec3(40, 0, 0), Vec3(0, 0, 4), 0.1);
    aware::tools::add_rect(&p, Vec3(-20, -3, -1.5), Vec3(40, 0, 0), Vec3(0, 6, 0), 0.1);
    aware::tools::add_box(&p, Vec3(3, 2, -1.5), Vec3(4, 3, 0.5), 0.05);
    return p;
  }();
  return pts;
}

void load_scan(board::Stack* s, TimeNs t);

// Runs the executive for `ticks` minor frames with a scan every 100 ms; the pilot link is fresh
// only if `pilot_link`.
void fly(board::StackExecutive* exec, hal::SimClock* clock, board::Stack* stack, int ticks, bool pilot_link) {
  for (int i = 0; i < ticks; ++i) {
    clock->advance(board::kExecConfig.minor_period);
    stack->in.stamps.imu = clock->now();
    stack->in.stamps.imu_seen = true;
    if (pilot_link) {
      stack->in.stamps.pilot = clock->now();
      stack->in.stamps.pilot_seen = true;
    }
    if ((i + 1) % 20 == 0) {
      load_scan(stack, clock->now());
      exec->notify_scan();
    }
    exec->poll(*stack);
  }
}

void load_scan(board::Stack* s, TimeNs t) {  // as an external estimator would publish it
  auto& scan = s->topics.scan.edit();
  scan.points.clear();
  const auto& pts = room();
  for (std::size_t i = 0; i < pts.size() && !scan.points.full(); i += 3) (void)scan.points.push_back(pts[i]);
  scan.R_curr_prev.setIdentity();
  scan.t_curr_prev.setZero();
  scan.stamp = t;
  s->topics.scan.publish(t);
}
// A board in miniature: clock, stack and executive wired as a board wires them. Large: static.
struct Rig {
  hal::SimClock clock;
  board::Stack stack;
  board::StackExecutive exec{board::kTaskTable, board::kExecConfig, clock};
  Rig() {
    board::StackConfig cfg;
    cfg.onboard_lio = false;  // the test writes the deskewed scan itself
    stack.configure(cfg);
    stack.diag.exec_status = &exec.status();
    stack.start = clock.now();
  }
};
}  // namespace

TEST_CASE("the board's stack turns scans into a plan through its task table", "[unit]") {
  static Rig rig;
  auto& [clock, stack, exec] = rig;
  stack.in.pilot.edit().vel_world_m_s = Vec3(1.0, 0, 0);
  fly(&exec, &clock, &stack, 200, true);  // 1 s: 10 scans
  CHECK(exec.status().scan_frames == 10);
  CHECK(exec.status().task_errors == 0);
  CHECK(exec.task_perf(static_cast<std::size_t>(exec.find("panorama"))).count() == 10);
  CHECK(stack.tasks.block.size() > 1000);
  CHECK(stack.tasks.pano.stats().normal_pixels > 500);
  CHECK(stack.topics.obs.get().valid);
  REQUIRE(stack.topics.plan.get().valid);
  CHECK(stack.topics.plan.get().source == tasks::PlanSource::kSolved);
  CHECK(stack.topics.plan.get().v[board::Capacity::kMpcHorizon].x() > 0.5);  // follows the pilot
  CHECK(stack.topics.health.get().action == tasks::SafeAction::kNone);
}

TEST_CASE("the stack holds position when the pilot link is lost", "[unit][fault]") {
  static Rig rig;
  auto& [clock, stack, exec] = rig;
  stack.in.pilot.edit().vel_world_m_s = Vec3(2.0, 0, 0);
  stack.topics.state.edit().p_world_m = Vec3(1, 2, 3);
  fly(&exec, &clock, &stack, 200, false);  // pilot never heard from: after 0.5 s the health task holds
  CHECK(stack.topics.health.get().action == tasks::SafeAction::kHoldPosition);
  CHECK((stack.topics.plan.get().p[board::Capacity::kMpcHorizon] - Vec3(1, 2, 3)).norm() < 0.05);
}

TEST_CASE("a topic tells each reader once about every new publication", "[unit]") {
  board::Topic<int> t;
  board::Reader a, b;
  CHECK_FALSE(t.published());
  CHECK_FALSE(a.take_new(t));
  t.edit() = 3;
  t.publish(TimeNs(10));
  CHECK(a.take_new(t));
  CHECK_FALSE(a.take_new(t));  // seen
  t.publish(4, TimeNs(20));
  t.publish(5, TimeNs(30));  // two publications before b looks: one "new" for it
  CHECK(b.take_new(t));
  CHECK_FALSE(b.take_new(t));
  CHECK(a.take_new(t));
  CHECK(t.get() == 5);
  CHECK(t.stamp() == TimeNs(30));
  CHECK(t.seq() == 3);
}

TEST_CASE("the topic table names only rows of the task table (checked at compile time too)", "[unit]") {
  STATIC_REQUIRE(board::topics_match_rows(board::kTopicTable, board::kTaskTable));
  constexpr std::array<board::TopicSpec, 1> bad_consumer{{{"plan", "mpc", "output,perception"}}};
  constexpr std::array<board::TopicSpec, 1> bad_producer{{{"plan", "planner", "output"}}};
  constexpr std::array<board::TopicSpec, 1> empty_name{{{"plan", "mpc", "output,"}}};
  STATIC_REQUIRE_FALSE(board::topics_match_rows(bad_consumer, board::kTaskTable));
  STATIC_REQUIRE_FALSE(board::topics_match_rows(bad_producer, board::kTaskTable));
  STATIC_REQUIRE_FALSE(board::topics_match_rows(empty_name, board::kTaskTable));
  // Every row produces something, and every topic has a consumer.
  for (const auto& row : board::kTaskTable) {
    bool produces = false;
    for (const auto& t : board::kTopicTable) produces = produces || std::string(t.producer) == row.name;
    CHECK(produces);
  }
  for (const auto& t : board::kTopicTable) CHECK(std::string(t.consumers).size() > 0);
}

TEST_CASE("an overrunning executive stops automatic yaw, and the pilot keeps the yaw stick", "[unit][fault]") {
  static board::Stack stack;
  board::StackConfig cfg;
  cfg.onboard_lio = false;
  cfg.yaw_mode = tasks::YawMode::kFixedRate;  // the fixed-fast baseline: the fastest automatic yaw
  cfg.fixed_yaw_rate_rad_s = 8.0;
  stack.configure(cfg);
  stack.topics.state.edit().yaw_rate_prev_rad_s = 8.0;
  const auto end_rate = [&](Mode mode) {
    FrameInfo f;
    f.mode = mode;
    REQUIRE(board::mpc_row(stack, f) == Status::kOk);
    REQUIRE(stack.topics.plan.get().valid);
    return stack.topics.plan.get().yaw_rate[board::Capacity::kMpcHorizon - 1];
  };
  CHECK(end_rate(Mode::kNominal) > 7.0);
  CHECK(std::fabs(end_rate(Mode::kSkipOptional)) < 0.5);
  CHECK(std::fabs(end_rate(Mode::kReuseOutputs)) < 0.5);
  stack.cfg.yaw_mode = tasks::YawMode::kManual;
  stack.in.pilot.edit().yaw_rate_rad_s = 1.0;
  CHECK(end_rate(Mode::kSkipOptional) == Approx(1.0).margin(0.2));
}
