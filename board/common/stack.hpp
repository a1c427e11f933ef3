// The onboard stack every board runs: its topics, its task states and the task table. Boards
// (sil, hil, fc-n305) differ only in how they wire the topics to HAL backends: they write the
// input topics (scan, state, pilot, input stamps) and read the output ones (plan, health).
#pragma once

#include <array>

#include "board/common/config.hpp"
#include "core/executive.hpp"
#include "core/fixed_vector.hpp"
#include "core/ring_buffer.hpp"
#include "models/sensor.hpp"
#include "models/vehicle.hpp"
#include "tasks/health/health.hpp"
#include "tasks/ingest/ingest.hpp"
#include "tasks/lio/lio.hpp"
#include "tasks/mpc/mpc.hpp"
#include "tasks/observability/observability.hpp"
#include "tasks/output/output.hpp"
#include "tasks/panorama/panorama.hpp"
#include "tasks/policy/policy.hpp"
#include "tasks/sfc/sfc.hpp"

namespace aware::board {

using Block = tasks::ScanBlock<Capacity::kScanBlockPoints, Capacity::kScanPoints>;
using Pano = tasks::Panorama<Capacity::kPanoRows, Capacity::kPanoCols, Capacity::kPolicyRows, Capacity::kPolicyCols>;
using Sweep = tasks::ObservabilitySweep<Capacity::kPanoRows, Capacity::kPanoCols, Capacity::kYawCandidates>;
using Mpc = tasks::MpcTask<Capacity::kMpcHorizon, Capacity::kCorridorHalfspaces>;
using Plan = tasks::MpcPlan<Capacity::kMpcHorizon>;
using Sfc = tasks::SfcBuilder<Capacity::kCorridorHalfspaces, Capacity::kSfcPoints>;
using Lio = tasks::LioTask<Capacity::kScanPoints, Capacity::kLioMapVoxels, Capacity::kLioPointsPerVoxel,
                           Capacity::kImuRing>;

// A raw scan as the LiDAR delivers it: body-frame points with their times after the scan start.
struct RawScanTopic {
  FixedVector<tasks::TimedPoint, Capacity::kScanPoints> points;
  TimeNs start;
  DurationNs duration = DurationNs::from_ms(100);
  bool fresh = false;  // set by the board, cleared by the LIO task
};

// One deskewed scan in the body frame at its end time, and the pose increment since the last one.
struct ScanTopic {
  FixedVector<tasks::PointXYZ, Capacity::kScanPoints> points;
  Mat3 R_curr_prev = Mat3::Identity();
  Vec3 t_curr_prev = Vec3::Zero();
  TimeNs stamp;
  bool fresh = false;  // set by the board, cleared by the perception task
};

// A virtual wall where the pilot pushes into space no scan has shown: a point and the direction
// it blocks (world frame).
struct UnseenWall {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitX();
};

struct StackConfig {
  models::LidarModel sensor = models::kAvia;
  tasks::LioConfig lio{};
  // Where odometry comes from: the onboard LIO task (raw scans and IMU in), or the board writes
  // the deskewed scan and state itself (tests, or an external estimator).
  bool onboard_lio = true;
  tasks::YawMode yaw_mode = tasks::YawMode::kObservability;
  double fixed_yaw_rate_rad_s = 0.0;
  models::MpcWeights static_weights{};  // used until (or without) a policy
  tasks::ScanBlockConfig scanblock{.voxel_m = 0.1f};
  tasks::ObservabilityConfig observability{};
  tasks::MpcConfig mpc{};
  tasks::SfcConfig sfc{};
  // Unseen space is not free: when the panorama has no return within a few degrees of the pilot's
  // intended direction, the corridor gets a virtual obstacle this far along it.
  double unseen_obstacle_m = 1.2;
  // The LIO map keeps a few points per 0.5 m voxel, so the surface can lie this much nearer than
  // its nearest sample (a trunk beside the path: 0.53 m to the nearest sample, 0.22 m to the
  // bark): the corridor takes map points this much nearer to the vehicle.
  double sfc_map_gap_m = 0.3;
  // Back away from obstacles inside the margin (as ArduPilot's AVOID_BACKUP_SPD): the pilot's
  // velocity gets the corridor's backup vector times this gain, at most backup_speed. The corridor
  // alone only stops the vehicle going deeper; without this it stayed wherever the pilot's line
  // had taken it (0.45 m from the walls of a narrow map instead of 0.55 m). 0 turns it off.
  double sfc_backup_gain_1_s = 1.0;
  double sfc_backup_speed_m_s = 0.5;
  tasks::HealthConfig health{};
};

struct Stack {
  // Inputs (written by the board).
  RingBuffer<tasks::ImuSample, Capacity::kImuRing> imu_in{};
  RawScanTopic raw_scan{};
  ScanTopic scan{};  // deskewed scan: from the LIO task (or the board when onboard_lio is off)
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
  TimeNs plan_stamp;          // the state time the plan starts from
  tasks::Setpoint setpoint{};  // what goes to the flight controller (output task, minor frames)
  tasks::OutputStats output_stats{};
  std::uint64_t imu_overflows = 0;  // IMU samples dropped because the ring was full
  // Task states: every byte is here, sized by the board configuration.
  Lio lio{};
  Lio::Output lio_out{};
  // Corridor input (body frame, SoA): the ScanBlock, map points near the vehicle, a virtual point.
  std::array<float, Capacity::kSfcPoints> sfc_x{}, sfc_y{}, sfc_z{};
  std::uint64_t sfc_unseen = 0, sfc_map_points_dropped = 0;
  Vec3 sfc_backup_world_m_s = Vec3::Zero();  // added to the pilot's velocity for the MPC
  std::uint64_t sfc_backup_frames = 0;       // frames that backed away from an obstacle
  FixedVector<UnseenWall, Capacity::kUnseenAnchors> unseen_anchors;  // virtual walls for unseen space
  Block block{};
  Pano pano{};
  Sweep sweep{};
  Sfc sfc{};
  tasks::PolicyTask policy{};
  tasks::ActionSource action_source{};  // training only: actions from the trainer (tools/train)
  Mpc mpc{};
  StackConfig cfg{};
  const ExecStatus* exec_status = nullptr;  // wired by the board once the executive exists
  TimeNs start;

  void configure(const StackConfig& c);
};

// Loads a policy file (models/policy/*.int8) into the stack's policy task. Reads into a static
// buffer (init time only). On failure the stack keeps the static weights and `why` says why.
Status load_policy_file(Stack& s, const char* path, const char** why);

Status ingest_task(Stack& s, const FrameInfo& f);
Status lio_task(Stack& s, const FrameInfo& f);
Status output_task(Stack& s, const FrameInfo& f);
Status health_task(Stack& s, const FrameInfo& f);
Status perception_task(Stack& s, const FrameInfo& f);
Status observability_task(Stack& s, const FrameInfo& f);
Status policy_task(Stack& s, const FrameInfo& f);
Status sfc_task(Stack& s, const FrameInfo& f);
Status mpc_task(Stack& s, const FrameInfo& f);
Status mpc_shift(Stack& s, const FrameInfo& f);

// The task table (ArduPilot-style rows): name, entry, group, rate divider, budget, priority,
// overrun policy and fallback. Budgets from the benchmarks, with margin: LIO p99 about 7 ms
// (`aware bench lio`), perception p99 2.7 ms and the sweep 0.3 ms (`aware bench perception`), the
// corridor 1 ms and the MPC 0.85 ms max (`aware bench mpc`), the policy 0.1 ms (`aware bench
// policy`). A skipped corridor keeps the last one; a skipped policy keeps the last weights.
inline constexpr std::array<TaskSpec<Stack>, 9> kTaskTable{{
    {.name = "ingest", .entry = &ingest_task, .group = Group::kMinor, .budget_us = 100, .priority = 10},
    {.name = "output", .entry = &output_task, .group = Group::kMinor, .budget_us = 50, .priority = 20},
    {.name = "health", .entry = &health_task, .group = Group::kMinor, .divider = 2, .budget_us = 50, .priority = 50},
    {.name = "lio", .entry = &lio_task, .group = Group::kMajor, .budget_us = 12000, .priority = 10},
    {.name = "perception", .entry = &perception_task, .group = Group::kMajor, .budget_us = 4000, .priority = 20},
    {.name = "observability", .entry = &observability_task, .group = Group::kMajor, .budget_us = 600,
     .priority = 30, .policy = OverrunPolicy::kOptional},
    {.name = "policy", .entry = &policy_task, .group = Group::kMajor, .budget_us = 300, .priority = 35,
     .policy = OverrunPolicy::kOptional},
    {.name = "sfc", .entry = &sfc_task, .group = Group::kMajor, .budget_us = 1500, .priority = 40,
     .policy = OverrunPolicy::kOptional},
    {.name = "mpc", .entry = &mpc_task, .group = Group::kMajor, .budget_us = 1500, .priority = 50,
     .policy = OverrunPolicy::kReusable, .fallback = &mpc_shift},
}};
static_assert(validate_table(kTaskTable) == Status::kOk, "task table is malformed");
static_assert(group_budget_us(kTaskTable, Group::kMajor) < 100000, "major budgets exceed the LiDAR frame");

using StackExecutive = Executive<Stack, kTaskTable.size()>;

}  // namespace aware::board
