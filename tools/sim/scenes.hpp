// Procedural scenes: the paper's eight scenario families (paper Table "scenarios") and a shaft, generated
// deterministically from a seed: dense surface samples (about 7 cm apart, jittered) plus an expert
// path through the free space, all in a z-up world frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "tools/sim/map_io.hpp"

namespace aware::sim {

using Path = std::vector<Eigen::Vector3d>;  // waypoints about 1 m apart, world frame

struct Scene {
  std::string name;
  Points points;
  Points normals;  // unit surface normal of each point (sign arbitrary)
  Path path;
  double path_length_m = 0.0;
  double point_spacing_m = 0.07;  // typical distance between neighbouring surface samples
};

struct SceneOptions {
  std::uint64_t seed = 1;
  double length_m = 0.0;     // expert path length; <= 0 takes the paper's length for the family
  double spacing_m = 0.07;   // surface sample spacing
};

// The eight names, in the paper's order: spine subway building tunnel-long tunnel lava-tube forest karst-cave.
const std::vector<std::string>& scene_names();
// Families that are not in the paper's table (shaft); the suites fly them only when named.
const std::vector<std::string>& extra_scene_names();
// A family of either list.
bool is_scene_family(const std::string& name);
// Its default expert path length, metres (the paper's for the eight); 0 for an unknown name.
double default_length_m(const std::string& name);
// One line per family: what it is and the geometric challenge the paper names.
const char* scene_description(const std::string& name);
// The paper's path length for the family (Table "scenarios"), metres; 0 for an unknown name or a
// family not in the paper.
double paper_length_m(const std::string& name);

// Builds scene `name`; false with a one-line *error for an unknown name or bad options.
bool make_scene(const std::string& name, const SceneOptions& options, Scene* out, std::string* error);

// Arc length of a polyline.
double path_length(const Path& path);

}  // namespace aware::sim
