// Point-cloud map files: PCD (ascii, binary, binary_compressed/LZF) and PLY (ascii,
// binary_little_endian). Readers check everything they are given and fail with one line that names
// the file and the problem; writers exist for round trips and for exporting procedural scenes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace aware::sim {

using Points = std::vector<Eigen::Vector3f>;

// Coordinates beyond this are not a local map (a float has 0.06 m steps there): such points are
// counted and skipped. A georeferenced map must be shifted to a local origin first.
inline constexpr double kMapCoordMax_m = 1.0e6;
// LZF decodes at most 264 bytes from a 3-byte back reference: a compressed block that claims more
// than this multiple of its size is corrupt, refused before the buffer is made.
inline constexpr std::size_t kLzfMaxExpansion = 88;
// The largest map file read (about 100 million points as binary xyz).
inline constexpr std::uintmax_t kMapFileMaxBytes = std::uintmax_t{2} << 30;

struct MapCloud {
  Points points;
  std::size_t dropped_nonfinite = 0;  // NaN/Inf points in the file (PCD "is_dense false"), not loaded
  std::size_t dropped_far = 0;        // points with a coordinate beyond kMapCoordMax_m, not loaded
};

// Reads by extension (.pcd or .ply, case-insensitive). On failure returns false and sets *error to
// "PATH: what is wrong"; *out is left empty. A file with no usable point is an error.
bool load_map(const std::string& path, MapCloud* out, std::string* error);
bool load_pcd(const std::string& path, MapCloud* out, std::string* error);
bool load_ply(const std::string& path, MapCloud* out, std::string* error);
// The same from a file's bytes in memory (`path` names it in errors; the fuzz targets use these).
bool parse_pcd(const std::string& bytes, const std::string& path, MapCloud* out, std::string* error);
bool parse_ply(const std::string& bytes, const std::string& path, MapCloud* out, std::string* error);

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };
enum class PlyEncoding { kAscii, kBinaryLittleEndian };

bool write_pcd(const std::string& path, const Points& points, PcdEncoding encoding, std::string* error);
bool write_ply(const std::string& path, const Points& points, PlyEncoding encoding, std::string* error);

}  // namespace aware::sim
