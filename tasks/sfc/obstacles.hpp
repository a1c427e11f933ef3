// The corridor's obstacles, gathered every frame in the body frame (SoA): the ScanBlock (recent,
// dense), the near-field memory (every 0.1 m cell scans have hit around the vehicle, however long
// ago), the LIO map's points around the vehicle (walls seen earlier that left the ScanBlock) and
// virtual walls where the pilot pushes into space no scan has shown. The ScanBlock, the map and the
// panorama are template parameters: the sfc task reads them through the board's topics and never
// includes their folders.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "tasks/sfc/near_field.hpp"
#include "tasks/sfc/sfc.hpp"

namespace aware::tasks {

// A virtual wall: a point and the direction it blocks (world frame).
struct UnseenWall {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitX();
};

struct ObstacleStats {
  std::size_t points = 0;                 // this frame: block + map + virtual
  std::uint64_t unseen_walls_added = 0;   // virtual walls raised so far
  std::uint64_t map_points_dropped = 0;   // map points beyond the capacity, so far
  std::uint64_t flown_frames = 0;         // frames whose push into unseen space retraced the vehicle's own trail
  bool push_unseen = false;  // this frame: the pilot pushes toward space no scan has shown (a virtual wall stands there)
};

// BlockPoints: the ScanBlock's capacity; MapPoints: at most this many map points a frame;
// MaxWalls virtual walls of (2 PatchHalf + 1)^2 points each, PatchSpacing apart; NearCells cells
// of near-field memory; TrailPoints positions of the vehicle's own trail, kTrailStep_m apart.
template <std::size_t BlockPoints, std::size_t MapPoints, std::size_t MaxWalls, int PatchHalf,
          std::size_t NearCells = 16, std::size_t TrailPoints = 256>
class SfcObstacles {
 public:
  static constexpr std::size_t kWallPoints = (2 * PatchHalf + 1) * (2 * PatchHalf + 1);
  static constexpr std::size_t kCapacity = BlockPoints + NearCells + MapPoints + MaxWalls * kWallPoints;
  static constexpr double kPatchSpacing_m = 0.4;
  static constexpr int kSeenHalf_px = 3;
  static constexpr double kTrailStep_m = 0.25;
  static_assert(TrailPoints >= 2, "a trail of at least two positions");

  // The vehicle's own trail (odometry frame): where its centre has been, so free of anything its
  // body would have touched (the world is taken as static). Called once a frame with a valid estimate.
  void note_position(const Vec3& p_world_m) {
    if (trail_count_ > 0 && (p_world_m - trail_[(trail_head_ + TrailPoints - 1) % TrailPoints]).norm() < kTrailStep_m)
      return;
    trail_[trail_head_] = p_world_m;
    trail_head_ = (trail_head_ + 1) % TrailPoints;
    trail_count_ = std::min(trail_count_ + 1, TrailPoints);
  }

  // The odometry re-initialised (its frame no longer matches what was kept in it): forget the
  // near-field memory, the trail and the virtual walls.
  void forget() {
    near_.clear();
    trail_count_ = 0;
    trail_head_ = 0;
    walls_.clear();
  }

  // True when the vehicle has been all along p + u s for s up to reach_m (samples a quarter of
  // the reach apart, each within SfcConfig::trail_tolerance_m of a trail position): space it flew
  // through needs no virtual wall even where no scan has shown it (a descent after a climb with a
  // sensor that cannot look down).
  bool flown_towards(const Vec3& p_world_m, const Vec3& u_world, double reach_m) const {
    if (cfg_.trail_tolerance_m <= 0.0 || trail_count_ == 0) return false;
    const double tol2 = cfg_.trail_tolerance_m * cfg_.trail_tolerance_m;
    for (int k = 1; k <= 4; ++k) {
      const Vec3 q = p_world_m + u_world * (reach_m * k / 4.0);
      bool near = false;
      for (std::size_t i = 0; i < trail_count_ && !near; ++i) near = (trail_[i] - q).squaredNorm() <= tol2;
      if (!near) return false;
    }
    return true;
  }

  void configure(const SfcConfig& cfg) {
    cfg_ = cfg;
    near_.configure(cfg.near_field);
  }

  // This frame's scan (body frame, at the estimate's pose) into the near-field memory.
  void remember_scan(const msg::PointXYZ* pts, std::size_t n, const Mat3& R_world_body, const Vec3& p_world_m) {
    near_.update(pts, n, R_world_body, p_world_m);
  }

  // The near-field memory's cells within reach of the corridor (as add_map_points' cube).
  void add_near_field(const Mat3& R_world_body, const Vec3& p_world_m) {
    const Mat3 Rt = R_world_body.transpose();
    const double half = cfg_.local_range_m + cfg_.vehicle_radius_m + cfg_.margin_m;
    near_.for_each_obstacle([&](const Vec3& q) {
      const Vec3 d = q - p_world_m;
      if (d.cwiseAbs().maxCoeff() > half) return;
      const Vec3 b = Rt * d;
      push(static_cast<float>(b.x()), static_cast<float>(b.y()), static_cast<float>(b.z()));
    });
  }

  // Starts a frame with the ScanBlock's points (its to_body() writes the SoA arrays).
  template <class Block>
  void begin(const Block& block) {
    n_ = block.size();
    block.to_body(x_.data(), y_.data(), z_.data());
  }

  // The map's points within reach of the corridor, pulled SfcConfig::map_gap_m toward the vehicle
  // (the map keeps a few points per voxel: the surface may lie that much nearer).
  template <class Map>
  void add_map_points(const Map& map, const Mat3& R_world_body, const Vec3& p_world_m) {
    const Mat3f Rt = R_world_body.transpose().cast<float>();
    const Vec3f p = p_world_m.cast<float>();
    const std::size_t cap = n_ + MapPoints;
    const float half =
        static_cast<float>(cfg_.local_range_m + cfg_.vehicle_radius_m + cfg_.margin_m + cfg_.map_gap_m);
    const auto gap = static_cast<float>(cfg_.map_gap_m);
    map.for_each_near(p, half, [&](const Vec3f& q) {
      if (n_ >= cap) {
        ++stats_.map_points_dropped;
        return;
      }
      Vec3f b = Rt * (q - p);
      const float r = b.norm();
      b *= r > gap ? (r - gap) / r : 0.0f;  // at most onto the vehicle: the corridor then shrinks
      push(b.x(), b.y(), b.z());
    });
  }

  // Unseen space in the direction the pilot wants to go gets a virtual wall SfcConfig::
  // unseen_obstacle_m ahead, kept in the world frame (pushing on does not move it along) until its
  // direction has been seen, passed or left far behind. Then every wall goes in as a square patch
  // across its direction, so the vehicle cannot slide around it.
  template <class Pano>
  void add_unseen_walls(const Pano& pano, const Mat3& R_world_body, const Vec3& p_world_m, const Vec3& v_world_m_s,
                        const Vec3& ref_end_world) {
    const Mat3& R = R_world_body;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < walls_.size(); ++i) {
      const UnseenWall& w = walls_[i];
      const Vec3 rel = w.point - p_world_m;
      if (rel.norm() > 2.0 * cfg_.unseen_obstacle_m + cfg_.local_range_m || w.normal.dot(rel) <= 0.0 ||
          seen_towards(pano, R.transpose() * w.normal) ||
          flown_towards(p_world_m, rel.normalized(), rel.norm() + cfg_.vehicle_radius_m)) {
        continue;
      }
      walls_[kept++] = w;
    }
    (void)walls_.resize_down(kept);
    const Vec3 dir = R.transpose() * (ref_end_world - p_world_m);
    stats_.push_unseen = dir.norm() > 0.3 && raise_wall(pano, R, p_world_m, v_world_m_s, R * dir.normalized());
    for (const auto& w : walls_) {
      const Vec3 a = std::fabs(w.normal.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
      const Vec3 e1 = w.normal.cross(a).normalized(), e2 = w.normal.cross(e1);
      for (int i = -PatchHalf; i <= PatchHalf; ++i)
        for (int j = -PatchHalf; j <= PatchHalf; ++j) {
          const Vec3 q = R.transpose() * (w.point + e1 * (kPatchSpacing_m * i) + e2 * (kPatchSpacing_m * j) - p_world_m);
          push(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
        }
    }
    stats_.points = n_;
  }

  // A virtual wall across u_world unless that direction is seen or retraces the trail, or a wall
  // already stands across it; true when the direction is unseen (walled).
  template <class Pano>
  bool raise_wall(const Pano& pano, const Mat3& R, const Vec3& p_world_m, const Vec3& v_world_m_s, const Vec3& u_world) {
    if (cfg_.unseen_obstacle_m <= 0.0 || seen_towards(pano, R.transpose() * u_world)) return false;
    const double closing_m_s = std::max(0.0, v_world_m_s.dot(u_world));
    const double stop_m = closing_m_s * cfg_.unseen_reaction_s +
                          (cfg_.unseen_brake_m_s2 > 0.0 ? closing_m_s * closing_m_s / (2.0 * cfg_.unseen_brake_m_s2) : 0.0);
    const double wall_m = cfg_.unseen_obstacle_m + stop_m;
    if (flown_towards(p_world_m, u_world, wall_m + cfg_.vehicle_radius_m)) {
      ++stats_.flown_frames;
      return false;
    }
    bool covered = false;
    for (const auto& w : walls_) covered = covered || w.normal.dot(u_world) > std::cos(0.6);
    if (!covered) {
      // SfcConfig::unseen_drop_opposite: a wall behind the push goes.
      std::size_t kept = 0;
      for (std::size_t i = 0; i < walls_.size(); ++i)
        if (!cfg_.unseen_drop_opposite || walls_[i].normal.dot(u_world) > -0.5) walls_[kept++] = walls_[i];
      (void)walls_.resize_down(kept);
      if (walls_.full()) (void)walls_.resize_down(walls_.size() - 1);
      (void)walls_.push_back(UnseenWall{p_world_m + u_world * wall_m, u_world});
      ++stats_.unseen_walls_added;
    }
    return true;
  }

  // Observed if a pixel within kSeenHalf_px of u_body has a return. An empty pixel is no evidence
  // of free space: a surface inside the LiDAR's minimum range returns nothing either. The window
  // is narrow because a return a few degrees off the direction, through a gap or remembered from
  // elsewhere, says nothing about a wall straight ahead. A pixel the panorama's memory filled counts
  // only beyond where the virtual wall would stand: a remembered surface nearer than that is in
  // neither the ScanBlock nor (at that density) the LIO map, so the corridor would not see it.
  template <class Pano>
  bool seen_towards(const Pano& pano, const Vec3& u_body) const {
    const auto near = static_cast<float>(cfg_.unseen_obstacle_m + cfg_.vehicle_radius_m + cfg_.margin_m);
    using Grid = typename Pano::Grid;
    const int c0 = Grid::col_of_azimuth(std::atan2(u_body.y(), u_body.x()));
    const int r0 = Grid::row_of_elevation(std::asin(std::clamp(u_body.z(), -1.0, 1.0)));
    for (int dr = -kSeenHalf_px; dr <= kSeenHalf_px; ++dr)
      for (int dc = -kSeenHalf_px; dc <= kSeenHalf_px; ++dc) {
        const int r = std::clamp(r0 + dr, 0, Grid::kRows - 1);
        const int c = (c0 + dc + Grid::kCols) % Grid::kCols;
        if (pano.has_point(r, c) && (!pano.remembered(r, c) || pano.range(r, c) > near)) return true;
      }
    return false;
  }

  const float* x() const { return x_.data(); }
  const float* y() const { return y_.data(); }
  const float* z() const { return z_.data(); }
  std::size_t size() const { return n_; }
  const FixedVector<UnseenWall, MaxWalls>& walls() const { return walls_; }
  const ObstacleStats& stats() const { return stats_; }
  // The near-field memory: cells held now, and returns it could not remember because it was full.
  std::size_t near_field_cells() const { return near_.size(); }
  std::uint64_t near_field_dropped() const { return near_.stats().full_dropped; }

 private:
  void push(float x, float y, float z) {
    x_[n_] = x;
    y_[n_] = y;
    z_[n_] = z;
    ++n_;
  }

  SfcConfig cfg_{};
  std::array<float, kCapacity> x_{}, y_{}, z_{};
  std::size_t n_ = 0;
  FixedVector<UnseenWall, MaxWalls> walls_;
  NearFieldMemory<NearCells> near_;
  std::array<Vec3, TrailPoints> trail_{};  // a ring: trail_head_ is the next slot written
  std::size_t trail_head_ = 0, trail_count_ = 0;
  ObstacleStats stats_{};
};

// The velocity that backs the vehicle out of the margin (as ArduPilot's AVOID_BACKUP_SPD): the
// builder's backup vector (body frame) times SfcConfig::backup_gain_1_s, at most backup_speed_m_s,
// in the world frame; zero outside the margin.
inline Vec3 backup_velocity_world(const SfcConfig& cfg, const Mat3& R_world_body, const Vec3& backup_body_m) {
  const Vec3 backup = R_world_body * backup_body_m;
  const double speed = std::min(cfg.backup_gain_1_s * backup.norm(), cfg.backup_speed_m_s);
  return speed > 1e-3 ? Vec3(backup.normalized() * speed) : Vec3::Zero();
}

// The sfc task's frame: the obstacles gathered (the map only where there is a valid estimate:
// map == nullptr otherwise), the corridor built around the seed toward the pilot's reference at
// the horizon's end (paper's T_int), and the backup velocity. The vehicle's trail grows only with a
// valid estimate too.
template <int MaxH, std::size_t MaxPoints, std::size_t B, std::size_t M, std::size_t W, int P, std::size_t NC,
          std::size_t T, class Block, class Map, class Pano>
Status sfc_frame(SfcBuilder<MaxH, MaxPoints>& builder, SfcObstacles<B, M, W, P, NC, T>& obstacles, const Block& block,
                 const Map* map, const Pano& pano, const Mat3& R_world_body, const Vec3& p_world_m,
                 const Vec3& v_world_m_s, const Vec3& ref_end_world, msg::SafeCorridor<MaxH>* out) {
  static_assert(SfcObstacles<B, M, W, P, NC, T>::kCapacity <= MaxPoints, "the builder must take every obstacle point");
  obstacles.begin(block);
  if (map != nullptr) {
    obstacles.note_position(p_world_m);
    obstacles.add_near_field(R_world_body, p_world_m);
    obstacles.add_map_points(*map, R_world_body, p_world_m);
  }
  obstacles.add_unseen_walls(pano, R_world_body, p_world_m, v_world_m_s, ref_end_world);
  const Status st = builder.build(obstacles.x(), obstacles.y(), obstacles.z(), obstacles.size(), R_world_body,
                                  p_world_m, ref_end_world, &out->faces);
  if (builder.config().margin_faces == SfcConfig::MarginFaces::kKeepWhereSeen) {
    // A face that cuts the vehicle off moves it along -n: only where that way is seen.
    for (auto& f : out->faces) {
      const double offset_m = f.d - f.n.dot(p_world_m);
      if (offset_m < 0.0 && !obstacles.seen_towards(pano, R_world_body.transpose() * -f.n)) f.d = f.n.dot(p_world_m);
    }
  }
  // The builder's backup vector is zero outside the margin and on rejected (non-finite) input. It
  // never backs the vehicle toward space no scan has shown (away from one wall, onto another unseen).
  const Vec3& backup_body = builder.stats().backup_body_m;
  const bool backup_unseen = backup_body.norm() > 1e-6 && !obstacles.seen_towards(pano, backup_body.normalized());
  out->backup_world_m_s =
      backup_unseen ? Vec3::Zero() : backup_velocity_world(builder.config(), R_world_body, backup_body);
  return st == Status::kOverflow ? Status::kDegraded : st;  // shrunk but still safe
}

}  // namespace aware::tasks
