// Safe flight corridor: a convex polytope around the pilot's intended path over the horizon,
// built from the ScanBlock's points, that keeps every obstacle point at least the vehicle radius
// plus a margin away (paper: the SFC "constrains pilot commands to a collision-free corridor").
//
// The seed is the segment from the vehicle to the reference at the end of the horizon. Obstacle
// points are taken nearest-first: each one not yet outside the polytope adds the half-space
// through it, pulled back by the inflation radius r, whose normal points from the closest seed
// point to it. Because that closest point's normal supports the whole segment, the segment stays
// inside, and the obstacle is at least r outside (the construction of Liu et al. 2017 with the
// ellipsoid replaced by the distance to the seed). A segment-aligned box bounds the region.
#pragma once

#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "models/messages.hpp"
#include "tasks/sfc/near_field.hpp"

namespace aware::tasks {

using msg::Corridor;
using msg::Halfspace;

struct SfcConfig {
  double vehicle_radius_m = 0.25;
  double margin_m = 0.3;          // safety margin on top of the radius
  double local_range_m = 4.0;     // half-size of the segment-aligned box around the seed
  double max_seed_length_m = 6.0;  // a reference that leaves the map is clipped to this
  // Obstacles (tasks/sfc/obstacles.hpp). Unseen space is not free: when the panorama has no return
  // within a few degrees of the pilot's intended direction, a virtual wall stands this far along it
  // (0.05 m beyond radius + margin: a wall may stand unseen inside a LiDAR's minimum range, 1 m for
  // the Avia, and a vehicle that starts 0.45 m from one must not be let 0.25 m toward it), plus the
  // stopping distance from the speed toward it (reaction, then braking).
  double unseen_obstacle_m = 0.6;
  double unseen_reaction_s = 0.3;  // a replan and the jerk-limited ramp before braking starts
  double unseen_brake_m_s2 = 2.0;
  // Space the vehicle has flown through is not unseen: a push along its own trail (every sample
  // of the way to where the virtual wall would stand within this of a trail position) raises no
  // virtual wall. 0 turns it off.
  double trail_tolerance_m = 0.2;
  // A push the other way drops the virtual wall behind it: walls on opposite sides box the vehicle
  // in. The price: each wall is raised from where the vehicle is, so a pilot pushing back and forth
  // between two unseen walls gets another one a little nearer at every reversal and creeps toward
  // them (README, Results). false keeps them.
  bool unseen_drop_opposite = true;
  NearFieldConfig near_field{};  // the near-field memory (tasks/sfc/near_field.hpp)
  // An odometry reset keeps the pose (the LIO re-anchors its map there), so what the corridor
  // remembers stays in the same frame, off by the estimate's error at the reset: the near-field
  // memory, the trail and the virtual walls are kept, or a wall seen just before a false divergence
  // is unknown beside the vehicle afterwards. false: forget them.
  bool keep_memory_on_reset = true;
  // The LIO map keeps a few points per 0.5 m voxel, so the surface can lie this much nearer than
  // its nearest sample (a trunk beside the path: 0.53 m to the nearest sample, 0.22 m to the
  // bark): map points are taken this much nearer to the vehicle.
  double map_gap_m = 0.3;
  // A vehicle already within r of an obstacle: how its face is placed.
  // kKeep: the face keeps r, cutting the vehicle off, so the MPC's soft rows move it back out;
  // faces that keep r on opposite walls of a passage narrower than 2 r both move to the plane
  // midway between them. kKeepWhereSeen: the same where the way back is seen (obstacles.hpp), else
  // through the vehicle. kThrough: through the vehicle; it may slide along or back off, but each
  // frame's tracking error toward the wall becomes the next face and it ratchets in (shrinking r
  // does the same). The README compares the three under a pushing pilot.
  enum class MarginFaces : std::uint8_t { kThrough, kKeepWhereSeen, kKeep };
  MarginFaces margin_faces = MarginFaces::kKeep;
  // Back away from obstacles inside the margin (as ArduPilot's AVOID_BACKUP_SPD): the pilot's
  // velocity gets the builder's backup vector times this gain, at most backup_speed_m_s. The
  // corridor alone only stops the vehicle going deeper. 0 turns it off.
  double backup_gain_1_s = 1.0;
  double backup_speed_m_s = 0.5;
  // Inside the margin on several sides the faces may keep no point near the one the backup vector
  // leads to (sfc_impl.hpp): farther than this, they give way to it (a face of one wall needs 0.02
  // m of the search, the midway plane of a passage narrower than 2 r about 0.1 m).
  double give_way_beyond_m = 0.15;
};

struct SfcStats {
  Status status = Status::kOk;
  int halfspaces = 0;
  int points_considered = 0;  // obstacle points near enough to matter
  bool seed_shortened = false;  // the reference ran into an obstacle: the seed stops before it
  bool inside_margin = false;   // the vehicle is already within r of an obstacle (SfcConfig::margin_faces)
  bool faces_gave_way = false;  // inside the margin the faces left no room near the backup point: they hold it
  bool capacity_reached = false;  // half-space capacity reached: the box was shrunk to stay safe
  double inflation_m = 0.0;       // the r actually used
  double seed_clearance_m = 0.0;  // distance from the seed to the nearest obstacle point
  // Within the margin: how far and which way the vehicle would have to move to get it back (body
  // frame): the mean outward direction of the points within r, weighted by how far inside r each
  // is, times the deepest one's depth. Walls on opposite sides cancel, so in a passage narrower
  // than the margin it points to the middle.
  Vec3 backup_body_m = Vec3::Zero();
  std::uint64_t builds = 0, rejected_inputs = 0;
};

constexpr int kSfcBatch = 256;  // points tested together in the candidate pass
constexpr int kRoomSweeps = 20;  // projection sweeps that look for room inside the margin (sfc_impl.hpp)

template <int MaxH, std::size_t MaxPoints>
class SfcBuilder {
 public:
  static_assert(MaxH >= 7, "six box faces and at least one obstacle face");

  explicit SfcBuilder(const SfcConfig& cfg = {}) : cfg_(cfg) {}
  void configure(const SfcConfig& cfg) { cfg_ = cfg; }

  // Points (SoA) in the body frame; the corridor comes out in the world frame. On non-finite
  // input the previous corridor is kept and kNotFinite returned.
  Status build(const float* x, const float* y, const float* z, std::size_t n, const Mat3& R_world_body,
               const Vec3& p_world_body, const Vec3& p_ref_end_world, Corridor<MaxH>* out);

  const SfcStats& stats() const { return stats_; }
  const SfcConfig& config() const { return cfg_; }

 private:
  struct Seed {  // the seed segment from the vehicle along u, and the box's axes across it (body frame)
    Vec3 u = Vec3::UnitX(), v = Vec3::UnitY(), w = Vec3::UnitZ();
    double len = 0.0;
  };
  std::size_t gather(const float* x, const float* y, const float* z, std::size_t n, const Seed& sd, double reach,
                     double side_m, float* nearest2f);
  void backup_inside_margin(std::size_t m, double r);
  void shorten_seed(std::size_t m, double r, Seed* sd);
  template <class Emit>
  std::size_t nearest_first_faces(std::size_t m, const Seed& sd, double r, Emit& emit);

  SfcConfig cfg_{};
  SfcStats stats_{};
  // Candidate points (body frame) and their distance to the seed.
  std::array<float, MaxPoints + 1> cx_{}, cy_{}, cz_{}, cd_{};  // +1: spare entry for branch-free writes
};

}  // namespace aware::tasks

#include "tasks/sfc/sfc_impl.hpp"
