// A closed-loop SIL flight: the simulated world (tools/sim) around the SIL board (board/sil). The
// simulator's IMU and LiDAR go in through the board's inputs, the output task's setpoints come
// back to the simulated flight controller, and the flight is evaluated against ground truth.
// `aware-sil` and `aware sim` both run this.
#pragma once

#include <string>
#include <vector>

#include "models/mount.hpp"
#include "models/sensor.hpp"
#include "tasks/observability/observability.hpp"
#include "tasks/policy/policy.hpp"
#include "tasks/sfc/sfc.hpp"
#include "tools/sim/realism.hpp"
#include "tools/sim/world.hpp"

namespace aware::sil {

// How the executive's clock advances inside a frame (see SilClock in sil.cpp).
enum class SilClockKind { kWall, kSim };

// One LiDAR frame as the trainer sees it (tools/train).
struct SilFrameSample {
  double t_s = 0.0;                 // end of the frame just simulated
  bool flying = false;              // after the initial hover
  bool have_estimate = false;       // the LIO gave a new estimate this frame: truth and est hold it
  sim::StampedPose truth{}, est{};  // at that scan's end, in the simulator's world
  double yaw_rate_rad_s = 0.0;      // true, now
  double clearance_m = 0.0;         // true vehicle to the map, now
  bool diverged = false;            // the LIO reports divergence
  const sim::Frame* frame = nullptr;  // the scan just rendered (sensor = body frame) and its truth
};

// Training hooks: with them the policy task takes its actions from act() (the trainer's float
// network) and on_frame() sees every frame; on_frame() returning false ends the flight early.
class SilHooks {
 public:
  virtual ~SilHooks() = default;
  virtual bool act(const tasks::policy::PolicyInput& in, std::array<double, tasks::policy::kActions>* actions) = 0;
  virtual bool on_frame(const SilFrameSample& s) = 0;
};

struct SilConfig {
  std::string scene = "tunnel";   // scene name or map:PATH
  std::string method = "static:500";
  std::uint64_t seed = 1;
  double duration_s = 60.0;       // flight after the initial hover (with whole_path: at most this)
  bool whole_path = false;        // the scene's whole path (a family at the paper's length); ends at its end
  bool duration_given = false;    // whole_path without --duration: the cap follows from the pilot's plan
  std::string out_dir;
  models::LidarModel sensor = models::kAvia;
  models::SensorMount mount{};    // the sensors' mount, as the stack believes it (the simulator's: with realism's errors)
  sim::Realism realism{};         // what the simulator does that the stack does not know (ideal: nothing)
  std::string pilot = "expert";   // expert | wall-push
  std::string fault;              // "" or lidar-dropout, imu-gap, nan-points, clock-jump, overrun, pilot-loss
  std::string policy_file;        // for method aware
  int lidar_points = 0;           // 0: every return; else about this many per scan (every k-th)
  std::string record_file;        // --record FILE.mcap: inputs and outputs (board/record/recorder.hpp)
  std::string record_states;      // write the policy's encoded state every major frame (tools/quantize)
  std::string path_file;          // expert path for a map (x y z per line) instead of planning one
  bool corridor_memory_on_reset = true;  // SfcConfig::keep_memory_on_reset (false: the ablation)
  tasks::SfcConfig::MarginFaces margin_faces = tasks::SfcConfig::MarginFaces::kKeep;  // --margin-faces
  double start_along_m = 0.0;     // start this far along the expert path (training draws it in the first half)
  SilClockKind clock = SilClockKind::kWall;  // kSim: compute takes no simulated time (deterministic)
  bool progress = false;          // a progress line on stderr
  tasks::ObservabilityConfig observability{};  // --obs-guide, --obs KEY=VALUE,...
  SilHooks* hooks = nullptr;      // training (tools/train); method aware then needs no policy file
  // Keep the cells every fed return came from (collisions_seen, min_clearance_seen_m, seen_cells):
  // a hash insert per return; training, which does not read them, turns it off (they are then null).
  bool track_seen = true;
};

// Parses the CONTRACT.md flags of `aware sim`; false with a one-line *error (exit status 2).
bool parse_sil_args(const std::vector<std::string>& args, SilConfig* cfg, std::string* error, bool* help);
const char* sil_usage();

// Flies it and writes DIR/metrics.json, gt.tum, est.tum, trace.csv, landscape.csv, timing.json. Returns the
// process exit status: 0, or 2 with *error for bad input (files, methods), 1 if the run failed.
int run_sil(const SilConfig& cfg, std::string* error);

}  // namespace aware::sil
