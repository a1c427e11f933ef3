// Expert paths for real maps: a coarse occupancy grid, its clearance (distance transform), the free
// voxels between floor and ceiling, the two far ends of the largest free region (a double sweep of
// geodesic distance), a clearance-weighted shortest path between them, then smoothing. Or a path
// read from a file (one "x y z" per line, '#' comments).
#pragma once

#include <string>
#include <vector>

#include "tools/sim/scenes.hpp"

namespace aware::sim {

struct PlannerConfig {
  double voxel_m = 0.3;
  double clearance_m = 0.6;    // free voxels closer than this to the map are not flown through
  double max_height_m = 3.5;   // above the floor (stay in the passage, not above the survey)
  double fly_height_m = 1.5;   // preferred height above the floor
  double max_voxels = 4.0e7;   // the voxel grows when a map would need more
};

struct PlanReport {
  double length_m = 0.0, min_clearance_m = 0.0;
  std::size_t free_voxels = 0, region_voxels = 0;
  double voxel_m = 0.0;
};

bool plan_free_path(const Points& map, const PlannerConfig& config, Path* out, PlanReport* report, std::string* error);
// lines (optional): the file's line number of each point, for errors.
bool load_path_file(const std::string& file, Path* out, std::string* error, std::vector<int>* lines = nullptr);

// A path file is flown only if it stays inside the map's bounds (plus the margin) and keeps the
// clearance from every map point along each segment (sampled every 0.1 m); otherwise false and
// "FILE:LINE: ..." naming where it runs outside or through a surface.
inline constexpr double kPathClearance_m = 0.25;  // the vehicle's radius
inline constexpr double kPathBoundsMargin_m = 1.0;
bool check_path(const Points& map, const Path& path, const std::vector<int>& lines, const std::string& file,
                std::string* error);

// A scene by name ("tunnel") or a map file ("map:PATH", .pcd or .ply) with its expert path: the
// procedural path, `path_file` when given, or one planned through the map's free space. For a map,
// options.length_m > 0 trims the path to that length. A path file must pass check_path.
bool open_scene(const std::string& spec, const SceneOptions& options, const std::string& path_file, Scene* out,
                std::string* error, PlanReport* report = nullptr);

}  // namespace aware::sim
