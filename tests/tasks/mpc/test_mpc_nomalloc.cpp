// Zero heap allocations per MPC solve (counting malloc and operator new).
#include <catch2/catch.hpp>

#include "core/cycle_guard.hpp"
#include "tasks/mpc/mpc.hpp"
#include "tools/alloc/alloc_counter.hpp"

using namespace aware;
using namespace aware::tasks;

TEST_CASE("zero heap allocations per MPC solve, corridor active, weights changing", "[mpc][nomalloc]") {
  static MpcTask<30, 16> task;
  static MpcPlan<30> plan;
  static MpcInput<16> in;
  for (int i = 0; i < 16; ++i) {
    const double th = 2.0 * kPi * i / 16;
    REQUIRE(in.corridor.push_back(Halfspace{Vec3(0, std::cos(th), std::sin(th)), 0.6}) == Status::kOk);
  }
  in.pilot.vel_world_m_s = Vec3(1.0, 0.8, 0.5);  // pushes out of the tube: the corridor is active
  in.obs = ObsQuadratic{0.02, -0.01, 0.0, true};
  aware::test::reset_alloc_counts();
  for (int frame = 0; frame < 200; ++frame) {
    CycleGuard guard;
    in.weights.lambda_obs = 100.0 + 10.0 * frame;
    in.weights.lambda_p = 5.0 + 0.1 * frame;
    (void)task.step(in, &plan);
    in.state.p_world_m = plan.p[1];
    in.state.v_world_m_s = plan.v[1];
    in.state.a_world_m_s2 = plan.a[1];
    in.state.yaw_rad = plan.yaw[1];
  }
  CHECK(aware::test::alloc_counts().total == 0);
  CHECK(task.status().solves == 200);
  CHECK(task.status().failures == 0);
}
