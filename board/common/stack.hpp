// The onboard stack every board runs: its topics, its task states and the task table. Boards
// (sil, hil, fc-n305) differ only in how they wire the topics to HAL backends: they write the
// input topics (scan, state, pilot, input stamps) and read the output ones (plan, health).
#pragma once

#include <array>

#include "board/common/config.hpp"
#include "core/executive.hpp"
#include "core/fixed_vector.hpp"
#include "models/sensor.hpp"
#include "models/vehicle.hpp"
#include "tasks/health/health.hpp"
#include "tasks/mpc/mpc.hpp"
#include "tasks/observability/observability.hpp"
#include "tasks/panorama/panorama.hpp"
#include "tasks/sfc/sfc.hpp"

namespace aware::board {

using Block = tasks::ScanBlock<Capacity::kScanBlockPoints>;
using Pano = tasks::Panorama<Capacity::kPanoRows, Capacity::kPanoCols, Capacity::kPolicyRows, Capacity::kPolicyCols>;
using Sweep = tasks::ObservabilitySweep<Capacity::kPanoRows, Capacity::kPanoCols, Capacity::kYawCandidates>;
using Mpc = tasks::MpcTask<Capacity::kMpcHorizon, Capacity::kCorridorHalfspaces>;
using Plan = tasks::MpcPlan<Capacity::kMpcHorizon>;
using Sfc = tasks::SfcBuilder<Capacity::kCorridorHalfspaces, Capacity::kScanBlockPoints>;

// One deskewed scan in the body frame at its end time, and the pose increment since the last one.
struct ScanTopic {
  FixedVector<tasks::PointXYZ, Capacity::kScanPoints> points;
  Mat3 R_curr_prev = Mat3::Identity();
  Vec3 t_curr_prev = Vec3::Zero();
  TimeNs stamp;
  bool fresh = false;  // set by the board, cleared by the perception task
};

struct StackConfig {
  models::LidarModel sensor = models::kAvia;
  tasks::YawMode yaw_mode = tasks::YawMode::kObservability;
  double fixed_yaw_rate_rad_s = 0.0;
  models::MpcWeights static_weights{};  // used until (or without) a policy
  tasks::ScanBlockConfig scanblock{.voxel_m = 0.1f};
  tasks::ObservabilityConfig observability{};
  tasks::MpcConfig mpc{};
  tasks::SfcConfig sfc{};
  tasks::HealthConfig health{};
};

struct Stack {
  // Inputs (written by the board).
  ScanTopic scan{};
  tasks::VehicleState state{};
  Mat3 R_world_body = Mat3::Identity();  // attitude from the odometry (the ScanBlock is in the body frame)
  tasks::PilotCommand pilot{};
  tasks::InputStamps inputs{};
  // Outputs and topics between tasks.
  tasks::HealthTopic health{};
  models::MpcWeights weights{};
  tasks::ObsQuadratic obs{};
  tasks::Corridor<Capacity::kCorridorHalfspaces> corridor{};
  Plan plan{};
  // Task states: every byte is here, sized by the board configuration.
  Block block{};
  Pano pano{};
  Sweep sweep{};
  Sfc sfc{};
  Mpc mpc{};
  StackConfig cfg{};
  const ExecStatus* exec_status = nullptr;  // wired by the board once the executive exists
  TimeNs start;

  void configure(const StackConfig& c);
};

Status health_task(Stack& s, const FrameInfo& f);
Status perception_task(Stack& s, const FrameInfo& f);
Status observability_task(Stack& s, const FrameInfo& f);
Status sfc_task(Stack& s, const FrameInfo& f);
Status mpc_task(Stack& s, const FrameInfo& f);
Status mpc_shift(Stack& s, const FrameInfo& f);

// The task table (ArduPilot-style rows): name, entry, group, rate divider, budget, priority,
// overrun policy and fallback. Budgets: perception p99 measured 2.7 ms and the sweep 0.3 ms
// (`aware bench perception`), the corridor (`aware bench sfc`) and the MPC 0.85 ms max
// (`aware bench mpc`), each with margin. A skipped corridor keeps the last one.
inline constexpr std::array<TaskSpec<Stack>, 5> kTaskTable{{
    {.name = "health", .entry = &health_task, .group = Group::kMinor, .divider = 2, .budget_us = 50, .priority = 50},
    {.name = "perception", .entry = &perception_task, .group = Group::kMajor, .budget_us = 4000, .priority = 20},
    {.name = "observability", .entry = &observability_task, .group = Group::kMajor, .budget_us = 600,
     .priority = 30, .policy = OverrunPolicy::kOptional},
    {.name = "sfc", .entry = &sfc_task, .group = Group::kMajor, .budget_us = 1500, .priority = 40,
     .policy = OverrunPolicy::kOptional},
    {.name = "mpc", .entry = &mpc_task, .group = Group::kMajor, .budget_us = 1500, .priority = 50,
     .policy = OverrunPolicy::kReusable, .fallback = &mpc_shift},
}};
static_assert(validate_table(kTaskTable) == Status::kOk, "task table is malformed");
static_assert(group_budget_us(kTaskTable, Group::kMajor) < 100000, "major budgets exceed the LiDAR frame");

using StackExecutive = Executive<Stack, kTaskTable.size()>;

}  // namespace aware::board
