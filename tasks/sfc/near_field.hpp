// Near-field obstacle memory for the corridor: the 0.1 m cells that scans have hit around the
// vehicle (odometry frame), kept while they stay within a radius, however long ago they were
// seen. A LiDAR returns nothing inside its minimum range (1 m for the Avia) and a narrow field of
// view sees a wall beside the vehicle only from afar, so the ScanBlock's last second and the LIO
// map's few points per 0.5 m voxel both lose a wall the vehicle is pressed against; this keeps
// it (as a local occupancy map keeps the surroundings of a vehicle, with no free-space carving: the
// world is taken as static, and a cell counts only after min_hits returns, against stray ones).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/fixed_vector.hpp"
#include "core/math.hpp"
#include "models/messages.hpp"

namespace aware::tasks {

struct NearFieldConfig {
  double cell_m = 0.1;
  double insert_radius_m = 3.0;  // returns nearer than this to the vehicle are remembered
  double keep_radius_m = 3.5;    // cells farther than this are forgotten
  int min_hits = 2;              // returns a cell needs before it counts as an obstacle
};

struct NearFieldStats {
  std::uint64_t full_dropped = 0;  // returns not remembered because the memory was full, so far
};

template <std::size_t MaxCells>
class NearFieldMemory {
 public:
  static_assert(MaxCells >= 16 && (MaxCells & (MaxCells - 1)) == 0, "a power of two of cells");
  static constexpr std::size_t kTable = 2 * MaxCells;  // open addressing at a load of at most 1/2

  void configure(const NearFieldConfig& cfg) { cfg_ = cfg; }
  const NearFieldConfig& config() const { return cfg_; }

  // One scan (body frame at the pose given): forget cells beyond keep_radius_m of the vehicle,
  // then count this scan's returns within insert_radius_m into their cells.
  void update(const msg::PointXYZ* pts, std::size_t n, const Mat3& R_world_body, const Vec3& p_world_m) {
    const double inv = 1.0 / cfg_.cell_m;
    const Vec3 c = p_world_m * inv;
    const double keep2 = cfg_.keep_radius_m * inv * cfg_.keep_radius_m * inv;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < cells_.size(); ++i) {
      const Cell& k = cells_[i];
      const Vec3 d(k.ix + 0.5 - c.x(), k.iy + 0.5 - c.y(), k.iz + 0.5 - c.z());
      if (d.squaredNorm() <= keep2) cells_[kept++] = k;
    }
    if (kept != cells_.size()) {  // the table indexes cells_: rebuilt only when cells moved
      (void)cells_.resize_down(kept);
      rebuild_table();
    }
    const auto r2 = static_cast<float>(cfg_.insert_radius_m * cfg_.insert_radius_m);
    const Mat3f R = R_world_body.cast<float>();
    const Vec3f p = p_world_m.cast<float>();
    const auto invf = static_cast<float>(inv);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3f b(pts[i].x, pts[i].y, pts[i].z);
      if (!(b.squaredNorm() <= r2)) continue;  // also skips non-finite points
      const Vec3f w = (R * b + p) * invf;
      add(static_cast<std::int32_t>(std::floor(w.x())), static_cast<std::int32_t>(std::floor(w.y())),
          static_cast<std::int32_t>(std::floor(w.z())));
    }
  }

  // Calls f(centre_world) for every cell with at least min_hits returns.
  template <class F>
  void for_each_obstacle(F&& f) const {
    for (const Cell& k : cells_) {
      if (k.hits < cfg_.min_hits) continue;
      f(Vec3((k.ix + 0.5) * cfg_.cell_m, (k.iy + 0.5) * cfg_.cell_m, (k.iz + 0.5) * cfg_.cell_m));
    }
  }

  std::size_t size() const { return cells_.size(); }
  const NearFieldStats& stats() const { return stats_; }
  void clear() {
    cells_.clear();
    table_.fill(0);
  }

 private:
  struct Cell {
    std::int32_t ix = 0, iy = 0, iz = 0;
    std::int32_t hits = 0;
  };
  static std::size_t hash(std::int32_t x, std::int32_t y, std::int32_t z) {
    std::uint64_t h = static_cast<std::uint32_t>(x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint32_t>(y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint32_t>(z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h ^ (h >> 29)) & (kTable - 1);
  }
  void rebuild_table() {
    table_.fill(0);
    for (std::size_t i = 0; i < cells_.size(); ++i) {
      std::size_t s = hash(cells_[i].ix, cells_[i].iy, cells_[i].iz);
      while (table_[s] != 0) s = (s + 1) & (kTable - 1);
      table_[s] = static_cast<std::uint32_t>(i + 1);
    }
  }
  void add(std::int32_t x, std::int32_t y, std::int32_t z) {
    std::size_t s = hash(x, y, z);
    while (table_[s] != 0) {
      Cell& k = cells_[table_[s] - 1];
      if (k.ix == x && k.iy == y && k.iz == z) {
        if (k.hits < 255) ++k.hits;
        return;
      }
      s = (s + 1) & (kTable - 1);
    }
    if (cells_.full()) {
      ++stats_.full_dropped;
      return;
    }
    (void)cells_.push_back(Cell{x, y, z, 1});
    table_[s] = static_cast<std::uint32_t>(cells_.size());
  }

  NearFieldConfig cfg_{};
  FixedVector<Cell, MaxCells> cells_;
  std::array<std::uint32_t, kTable> table_{};  // index + 1 into cells_, 0 = empty
  NearFieldStats stats_{};
};

}  // namespace aware::tasks
