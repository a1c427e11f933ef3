// Zero heap allocations over 10,000 major frames of a representative task set: tasks that do
// real fixed-size Eigen work (covariance propagation, a 6x6 factorisation, a Riccati sweep),
// ring-buffer ingest at the minor rate, and the board's health task.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <vector>

#include "board/common/stack.hpp"
#include "core/math.hpp"
#include "core/ring_buffer.hpp"
#include "hal/sim/sim_clock.hpp"
#include "tools/alloc/alloc_counter.hpp"

using namespace aware;

namespace {

struct ImuSample {
  TimeNs stamp;
  Vec3 gyro_rad_s;
  Vec3 accel_m_s2;
};

struct Rep {
  hal::SimClock* clock = nullptr;
  RingBuffer<ImuSample, board::Capacity::kImuRing> imu;
  Quat q_world_body = Quat::Identity();
  Mat<15, 15> P = Mat<15, 15>::Identity();
  Mat6 info = Mat6::Identity();
  double trace_inv = 0.0;
  std::array<Mat<10, 10>, 31> riccati{};
  Vec<10> gains_sum = Vec<10>::Zero();
  board::Stack stack{};
  std::uint64_t checksum = 0;
};

Status ingest(Rep& r, const FrameInfo& f) {
  const double t = f.due.to_s();
  ImuSample s{f.due, Vec3(0.01 * std::sin(t), 0.02, 0.3), Vec3(0.0, 0.1 * std::cos(t), 9.81)};
  (void)r.imu.push_overwrite(s);
  r.stack.in.stamps.imu = f.due;
  r.stack.in.stamps.imu_seen = true;
  return Status::kOk;
}

Status propagate(Rep& r, const FrameInfo&) {
  Mat<15, 15> F = Mat<15, 15>::Identity();
  const double dt = 0.005;
  for (std::size_t i = 0; i < r.imu.size(); ++i) {
    const Vec3 w = r.imu[i].gyro_rad_s * dt;
    r.q_world_body = (r.q_world_body * Quat(Eigen::AngleAxisd(w.norm(), w.normalized()))).normalized();
  }
  F.block<3, 3>(0, 3) = Mat3::Identity() * dt * 20.0;
  F.block<3, 3>(3, 6) = -r.q_world_body.toRotationMatrix() * dt * 20.0;
  r.P = F * r.P * F.transpose() + Mat<15, 15>::Identity() * 1e-4;
  r.P = 0.5 * (r.P + r.P.transpose()).eval();
  r.P /= r.P.trace();
  r.imu.clear();
  return Status::kOk;
}

Status observability(Rep& r, const FrameInfo& f) {
  Vec6 j;
  j << std::sin(f.due.to_s()), 0.3, 1.0, 0.2, std::cos(f.due.to_s()), 0.5;
  r.info = 0.9 * r.info + j * j.transpose() + Mat6::Identity() * 1e-3;
  const Eigen::LDLT<Mat6> ldlt(r.info);
  r.trace_inv = ldlt.solve(Mat6::Identity()).trace();
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(r.info, Eigen::EigenvaluesOnly);
  r.checksum += static_cast<std::uint64_t>(eig.eigenvalues()(0) > 0.0);
  return Status::kOk;
}

Status plan(Rep& r, const FrameInfo&) {
  Mat<10, 10> A = Mat<10, 10>::Identity();
  A.block<5, 5>(0, 5) = Mat<5, 5>::Identity() * 0.1;
  Mat<10, 4> B = Mat<10, 4>::Zero();
  B.block<4, 4>(6, 0) = Eigen::Matrix4d::Identity() * 0.1;
  const Mat<10, 10> Q = Mat<10, 10>::Identity();
  const Eigen::Matrix4d R = Eigen::Matrix4d::Identity() * 0.1;
  r.riccati[30] = Q;
  for (int k = 29; k >= 0; --k) {
    const Mat<10, 10>& P = r.riccati[static_cast<std::size_t>(k + 1)];
    const Eigen::Matrix4d S = R + B.transpose() * P * B;
    const Mat<4, 10> K = S.llt().solve(B.transpose() * P * A);
    r.riccati[static_cast<std::size_t>(k)] = Q + A.transpose() * P * (A - B * K);
    r.gains_sum += K.transpose().rowwise().sum();
  }
  return Status::kOk;
}

Status health(Rep& r, const FrameInfo& f) { return board::health_row(r.stack, f); }

constexpr std::array<TaskSpec<Rep>, 5> kTable{{
    {.name = "ingest", .entry = &ingest, .group = Group::kMinor, .budget_us = 100, .priority = 0},
    {.name = "health", .entry = &health, .group = Group::kMinor, .divider = 2, .budget_us = 50, .priority = 1},
    {.name = "propagate", .entry = &propagate, .group = Group::kMajor, .budget_us = 2000, .priority = 10},
    {.name = "observability", .entry = &observability, .group = Group::kMajor, .budget_us = 500, .priority = 20,
     .policy = OverrunPolicy::kOptional},
    {.name = "plan", .entry = &plan, .group = Group::kMajor, .budget_us = 1000, .priority = 30},
}};

}  // namespace

TEST_CASE("zero heap allocations over 10,000 frames of a representative task set", "[nomalloc]") {
  static hal::SimClock clock;  // static: the whole stack lives in fixed memory from init on
  static Rep rep;
  rep.clock = &clock;
  static Executive<Rep, 5> exec(kTable, board::kExecConfig, clock);
  rep.stack.diag.exec_status = &exec.status();

  // The counter must see allocations at all, or a zero below would prove nothing.
  aware::test::reset_alloc_counts();
  {
    std::vector<int> probe(16, 1);
    REQUIRE(probe.size() == 16);
  }
  REQUIRE(aware::test::alloc_counts().total >= 1);
  {
    CycleGuard guard;  // ... and must attribute allocations inside a cycle to it
    void* volatile p = std::malloc(8);  // volatile: the pair must not be optimised away
    std::free(p);
  }
  REQUIRE(aware::test::alloc_counts().in_cycle == 1);

  aware::test::reset_alloc_counts();
  constexpr int kFrames = 10000;
  for (int frame = 0; frame < kFrames; ++frame) {
    for (int tick = 0; tick < 20; ++tick) {
      clock.advance(board::kExecConfig.minor_period);
      if (tick == 19) exec.notify_scan();
      exec.poll(rep);
    }
  }
  const auto counts = aware::test::alloc_counts();
  CHECK(counts.total == 0);
  CHECK(counts.in_cycle == 0);
  CHECK(exec.status().major_frames == kFrames);
  CHECK(exec.status().minor_frames == 20u * kFrames);
  CHECK(exec.task_perf(4).count() == kFrames);
  CHECK(std::isfinite(rep.trace_inv));
  CHECK(rep.checksum == kFrames);
  CHECK(rep.gains_sum.allFinite());
}

namespace {
Status allocating_task(Rep& r, const FrameInfo&) {
  std::vector<double> scratch(32, 1.0);  // what the rule forbids: heap use inside a cycle
  r.trace_inv = scratch[3];
  return Status::kOk;
}
constexpr std::array<TaskSpec<Rep>, 1> kBadTable{{
    {.name = "allocates", .entry = &allocating_task, .group = Group::kMajor, .budget_us = 100},
}};
}  // namespace

TEST_CASE("the check catches a task that allocates inside the cycle", "[nomalloc]") {
  static hal::SimClock clock;
  static Rep rep;
  static Executive<Rep, 1> exec(kBadTable, board::kExecConfig, clock);
  aware::test::reset_alloc_counts();
  for (int i = 0; i < 3; ++i) {
    clock.advance(board::kExecConfig.major_period);
    exec.notify_scan();
    exec.poll(rep);
  }
  CHECK(aware::test::alloc_counts().in_cycle == 3);
}

TEST_CASE("zero heap allocations in the board's real stack over 1,000 LiDAR frames", "[nomalloc]") {
  static hal::SimClock clock;
  static board::Stack stack;
  stack.configure(board::StackConfig{});
  static board::StackExecutive exec(board::kTaskTable, board::kExecConfig, clock);
  stack.diag.exec_status = &exec.status();
  // Scan points prepared before counting (tools may allocate; the cycle may not).
  std::vector<tasks::PointXYZ> scan;
  for (int i = 0; i < 20000; ++i) {
    const double a = 0.001 * i * 7.0, e = 0.3 * std::sin(0.01 * i);
    const double r = 4.0 + std::sin(3.0 * a);
    scan.push_back({static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)), static_cast<float>(r * e)});
  }
  stack.in.pilot.edit().vel_world_m_s = Vec3(0.5, 0.2, 0.0);
  aware::test::reset_alloc_counts();
  for (int frame = 0; frame < 1000; ++frame) {
    for (int tick = 0; tick < 20; ++tick) {
      clock.advance(board::kExecConfig.minor_period);
      stack.in.stamps.imu = stack.in.stamps.pilot = clock.now();
      stack.in.stamps.imu_seen = stack.in.stamps.pilot_seen = true;
      if (tick == 19) {
        auto& msg = stack.topics.scan.edit();
        msg.points.clear();
        for (const auto& p : scan) (void)msg.points.push_back(p);
        msg.R_curr_prev = Eigen::AngleAxisd(0.05, Vec3::UnitZ()).toRotationMatrix();
        stack.topics.scan.publish(clock.now());
        exec.notify_scan();
      }
      exec.poll(stack);
    }
    stack.topics.state.edit().p_world_m = stack.topics.plan.get().p[1];
    stack.topics.state.edit().v_world_m_s = stack.topics.plan.get().v[1];
  }
  const auto counts = aware::test::alloc_counts();
  CHECK(counts.in_cycle == 0);
  CHECK(counts.total == 0);
  CHECK(exec.status().scan_frames == 1000);
  CHECK(exec.status().task_errors == 0);
  CHECK(stack.topics.plan.get().valid);
}
