// The onboard stack every board runs: its topics, its task states and the task table. Boards
// (sil, hil, fc-n305) differ only in how they wire the topics to HAL backends: they write the
// input topics (scan, state, pilot, input stamps) and read the output ones (plan, health).
#pragma once

#include <array>
#include <type_traits>
#include <utility>

#include "board/common/config.hpp"
#include "board/common/topic.hpp"
#include "core/executive.hpp"
#include "core/fixed_vector.hpp"
#include "core/ring_buffer.hpp"
#include "models/messages.hpp"
#include "models/mount.hpp"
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
#include "tasks/sfc/obstacles.hpp"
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

using Obstacles = tasks::SfcObstacles<Capacity::kScanBlockPoints, Capacity::kSfcMapPoints, Capacity::kUnseenAnchors,
                                      Capacity::kUnseenPatchHalf, Capacity::kSfcNearCells, Capacity::kSfcTrailPoints>;
using LioMap = std::remove_cvref_t<decltype(std::declval<const Lio&>().map())>;
using RawScanMsg = msg::RawScan<Capacity::kScanPoints>;
using ScanMsg = msg::DeskewedScan<Capacity::kScanPoints>;
using CorridorMsg = msg::SafeCorridor<Capacity::kCorridorHalfspaces>;

struct StackConfig {
  models::LidarModel sensor = models::kAvia;
  models::SensorMount mount{};  // the LiDAR's extrinsic and time offset, the IMU's orientation
  tasks::LioConfig lio{};
  // Where odometry comes from: the onboard LIO task (raw scans and IMU in), or the board writes
  // the deskewed scan and state itself (tests, or an external estimator).
  bool onboard_lio = true;
  tasks::YawMode yaw_mode = tasks::YawMode::kObservability;
  double fixed_yaw_rate_rad_s = 0.0;
  models::MpcWeights static_weights{};  // used until (or without) a policy
  bool weight_rule = false;             // --method rule: lambda_obs scheduled by tasks::WeightRule
  tasks::WeightRuleConfig rule{};
  tasks::ScanBlockConfig scanblock{.voxel_m = 0.1f};
  int panorama_memory_frames = 100;  // the panorama remembers the surroundings 10 s (PanoramaConfig)
  tasks::ObservabilityConfig observability{};
  tasks::MpcConfig mpc{};
  tasks::SfcConfig sfc{};
  tasks::HealthConfig health{};
};

// Written by the board between frames.
struct StackInputs {
  RingBuffer<msg::ImuSample, Capacity::kImuRing> imu{};  // -> ingest
  std::uint64_t imu_overflows = 0;                       // samples dropped because the ring was full
  Topic<RawScanMsg> raw_scan;                            // -> lio
  Topic<msg::PilotCommand> pilot;                        // -> policy, sfc, mpc
  msg::InputStamps stamps{};                             // -> health (the scan's comes from topics.scan)
};

// Between the tasks (kTopicTable names every producer and consumer).
struct StackTopics {
  Topic<ScanMsg> scan;                                // lio (or the board without onboard LIO) -> panorama
  Topic<msg::Odometry> odometry;                      // lio -> sfc, mpc, panorama, health, board
  Topic<msg::ImuOdometry> imu_odometry;               // ingest (the LIO's state through each IMU sample) -> board
  Topic<msg::VehicleState> state;                     // lio -> policy, sfc, mpc
  Topic<View<LioMap>> lio_map;                        // lio -> sfc
  Topic<msg::RegistrationPlanes> lio_planes;          // lio -> observability (a view of the LIO's arrays)
  Topic<View<Block>> scan_block;                      // panorama -> sfc
  Topic<View<Pano>> panorama;                         // panorama -> observability, policy, sfc
  Topic<msg::ObservabilityResult> observability;      // observability -> policy, board
  Topic<msg::ObsQuadratic> obs;                       // observability -> policy, mpc
  Topic<models::MpcWeights> weights;                  // policy -> mpc
  Topic<CorridorMsg> corridor;                        // sfc -> mpc
  Topic<Plan> plan;                                   // mpc -> output (stamp: the state time it starts from)
  Topic<msg::Setpoint> setpoint;                      // output -> lio (the flown state), board
  Topic<msg::HealthTopic> health;                     // health -> mpc, board
};

// Task states: every byte is here, sized by the board configuration.
struct StackTasks {
  tasks::Ingest ingest{};
  Lio lio{};
  Lio::Output lio_out{};
  Reader lio_scans;  // raw_scan
  Block block{};
  Pano pano{};
  Reader panorama_scans;  // scan
  std::uint32_t panorama_resets = 0, sfc_resets = 0;  // the odometry's reset_counter each has followed
  Sweep sweep{};
  tasks::ViewInformation<Capacity::kPanoCols> view{};     // ObservabilityConfig::lio_view_information
  tasks::ViewColumns<Capacity::kPanoCols> view_columns{};
  Reader view_scans;  // lio_planes
  std::uint32_t view_resets = 0;
  tasks::PolicyTask policy{};
  tasks::ActionSource action_source{};  // training only: actions from the trainer (tools/train)
  tasks::WeightRule rule{};             // StackConfig::weight_rule
  TimeNs rule_last{};                   // the frame it last ran in
  Sfc sfc{};
  Obstacles obstacles{};
  Reader sfc_scans;  // scan: into the near-field memory
  Mpc mpc{};
};

struct StackDiagnostics {
  tasks::OutputStats output{};
  std::uint64_t backup_frames = 0;          // frames whose corridor backed away from an obstacle
  std::uint64_t gave_way_frames = 0;        // frames whose faces gave way to the backup point (SfcStats::faces_gave_way)
  std::uint64_t push_refused_frames = 0;    // frames whose corridor stopped the pilot's push short of an obstacle
  std::uint64_t push_unseen_frames = 0;     // ... of which the pilot pushed toward space no scan has shown
  std::uint64_t push_unseen_above_frames = 0, push_unseen_below_frames = 0;  // ... climbing, descending into it
  bool push_refused = false, push_unseen = false;  // the last frame's (STATUS bits 6 and 7)
  msg::HoldReason hold_reason = msg::HoldReason::kNone;  // the last frame's (STATUS hold_reason)
  const ExecStatus* exec_status = nullptr;  // wired by the board once the executive exists
};

struct Stack {
  StackConfig cfg{};
  StackInputs in{};
  StackTopics topics{};
  StackTasks tasks{};
  StackDiagnostics diag{};
  TimeNs start;

  void configure(const StackConfig& c);
};

// Every topic, its producer and its consumers by row name (a test checks them against kTaskTable).
inline constexpr std::array<TopicSpec, 20> kTopicTable{{
    {"imu", "board", "ingest"},
    {"imu_checked", "ingest", "lio"},  // accepted samples, into the LIO's own IMU buffer (add_checked_imu)
    {"raw_scan", "board", "lio"},
    {"pilot", "board", "policy,sfc,mpc"},
    {"stamps", "board", "health"},
    {"scan", "lio", "panorama,sfc,health"},
    {"odometry", "lio", "panorama,sfc,mpc,health,board"},
    {"imu_odometry", "ingest", "board"},  // every minor frame with new IMU samples (ODOMETRY on CAN)
    {"state", "lio", "policy,sfc,mpc"},
    {"lio_map", "lio", "sfc"},
    {"lio_planes", "lio", "observability"},
    {"scan_block", "panorama", "sfc"},
    {"panorama", "panorama", "observability,policy,sfc"},
    {"observability", "observability", "policy,board"},
    {"obs", "observability", "policy,mpc"},
    {"weights", "policy", "mpc"},
    {"corridor", "sfc", "mpc"},
    {"plan", "mpc", "output"},
    {"setpoint", "output", "lio,board"},
    {"health", "health", "mpc,board"},
}};

// Loads a policy file (models/policy/*.int8) into the stack's policy task. Reads into a static
// buffer (init time only). On failure the stack keeps the static weights and `why` says why.
Status load_policy_file(Stack& s, const char* path, const char** why);
// The LIO's configuration with the mount's extrinsic, time offset, IMU orientation and what it refines.
tasks::LioConfig lio_config_for(const tasks::LioConfig& base, const models::SensorMount& m);

// The rows: each reads its input topics, runs its task's step and publishes its outputs.
Status ingest_row(Stack& s, const FrameInfo& f);
Status lio_row(Stack& s, const FrameInfo& f);
Status output_row(Stack& s, const FrameInfo& f);
Status health_row(Stack& s, const FrameInfo& f);
Status panorama_row(Stack& s, const FrameInfo& f);
Status observability_row(Stack& s, const FrameInfo& f);
Status policy_row(Stack& s, const FrameInfo& f);
Status sfc_row(Stack& s, const FrameInfo& f);
Status mpc_row(Stack& s, const FrameInfo& f);
Status mpc_shift_row(Stack& s, const FrameInfo& f);

// The task table (ArduPilot-style rows): name, entry, group, rate divider, budget, priority,
// overrun policy and fallback. Budgets from the benchmarks, with margin: LIO p99 about 7 ms
// (`aware bench lio`), panorama p99 2.7 ms and the sweep 0.3 ms (`aware bench perception`), the
// corridor 1 ms and the MPC 0.85 ms max (`aware bench mpc`), the policy 0.1 ms (`aware bench
// policy`). A skipped corridor keeps the last one; a skipped policy keeps the last weights.
inline constexpr std::array<TaskSpec<Stack>, 9> kTaskTable{{
    {.name = "ingest", .entry = &ingest_row, .group = Group::kMinor, .budget_us = 100, .priority = 10},
    {.name = "output", .entry = &output_row, .group = Group::kMinor, .budget_us = 50, .priority = 20},
    {.name = "health", .entry = &health_row, .group = Group::kMinor, .divider = 2, .budget_us = 50, .priority = 50},
    {.name = "lio", .entry = &lio_row, .group = Group::kMajor, .budget_us = 12000, .priority = 10},
    {.name = "panorama", .entry = &panorama_row, .group = Group::kMajor, .budget_us = 4000, .priority = 20},
    {.name = "observability", .entry = &observability_row, .group = Group::kMajor, .budget_us = 600,
     .priority = 30, .policy = OverrunPolicy::kOptional},
    {.name = "policy", .entry = &policy_row, .group = Group::kMajor, .budget_us = 300, .priority = 35,
     .policy = OverrunPolicy::kOptional},
    {.name = "sfc", .entry = &sfc_row, .group = Group::kMajor, .budget_us = 1500, .priority = 40,
     .policy = OverrunPolicy::kOptional},
    {.name = "mpc", .entry = &mpc_row, .group = Group::kMajor, .budget_us = 1500, .priority = 50,
     .policy = OverrunPolicy::kReusable, .fallback = &mpc_shift_row},
}};
static_assert(validate_table(kTaskTable) == Status::kOk, "task table is malformed");
static_assert(group_budget_us(kTaskTable, Group::kMajor) < 100000, "major budgets exceed the LiDAR frame");
static_assert(topics_match_rows(kTopicTable, kTaskTable), "a topic names a producer or consumer that is not a row");

using StackExecutive = Executive<Stack, kTaskTable.size()>;

}  // namespace aware::board
