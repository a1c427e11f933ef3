// Point-cloud map files: PCD (ascii, binary, binary_compressed/LZF) and PLY (ascii,
// binary_little_endian). Readers check everything they are given and fail with one line that names
// the file and the problem; writers exist for round trips and for exporting procedural scenes.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace aware::sim {

using Points = std::vector<Eigen::Vector3f>;

struct MapCloud {
  Points points;
  std::size_t dropped_nonfinite = 0;  // NaN/Inf points in the file (PCD "is_dense false"), not loaded
};

// Reads by extension (.pcd or .ply, case-insensitive). On failure returns false and sets *error to
// "PATH: what is wrong"; *out is left empty.
bool load_map(const std::string& path, MapCloud* out, std::string* error);
bool load_pcd(const std::string& path, MapCloud* out, std::string* error);
bool load_ply(const std::string& path, MapCloud* out, std::string* error);

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };
enum class PlyEncoding { kAscii, kBinaryLittleEndian };

bool write_pcd(const std::string& path, const Points& points, PcdEncoding encoding, std::string* error);
bool write_ply(const std::string& path, const Points& points, PlyEncoding encoding, std::string* error);

}  // namespace aware::sim
