// Simulated Livox LiDAR in the style of MARSIM: the map lives in hash buckets, the buckets near the
// sensor's swept field of view are splatted into a spherical z-buffer (splat size from range and map
// spacing), and the sensor's own scan pattern samples that buffer. Each point is rendered from the
// pose at its own time, so fast yaw gives real motion distortion.
#pragma once

#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "models/sensor.hpp"
#include "tools/sim/map_io.hpp"

namespace aware::sim {

struct Pose {
  Eigen::Quaterniond q_world_sensor = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world_m = Eigen::Vector3d::Zero();
};

// Linear position and slerped rotation between uniformly spaced samples over [0, 1].
Pose interpolate(const std::vector<Pose>& samples, double u);

struct LidarPoint {
  float x_m, y_m, z_m;  // sensor frame at the point's own time
  float dt_s;           // time after the scan start
};

// The scan pattern: unit directions in the sensor frame (x forward) with their times. The pattern
// runs on one continuous clock, so consecutive scans do not repeat (Livox non-repetitive scanning).
class ScanPattern {
 public:
  explicit ScanPattern(const models::LidarModel& sensor);
  // Rays for the scan that starts at global time t0_s and lasts 1 / rate_hz.
  void generate(double t0_s, std::vector<Eigen::Vector3f>* dirs, std::vector<float>* dt_s) const;
  const models::LidarModel& sensor() const { return sensor_; }

 private:
  struct Laser {
    double el_offset_rad, phase1, phase2;
  };
  models::LidarModel sensor_;
  std::vector<Laser> lasers_;
  double w1_ = 0.0, w2_ = 0.0, radius_rad_ = 0.0;
};

// What a real LiDAR returns beyond Gaussian range noise (the realism profiles set these; the
// defaults change nothing). The detection limit follows the LiDAR equation: received power goes
// as reflectivity * cos(incidence) / range^2, so a surface of reflectivity rho seen at incidence
// theta is detected out to range_at_10pct_m * sqrt(rho * cos(theta) / 0.1).
struct ReturnErrors {
  double range_bias_m = 0.0;        // added to every range (the unit's systematic error)
  double dropout = 0.0;             // fraction of returns lost at random
  double range_at_10pct_m = 0.0;    // > 0: the detection limit on dark and grazing surfaces
  double reflectivity_min = 0.1;    // surfaces' reflectivity, uniform per map point in [min, max]
  double reflectivity_max = 0.8;
  double dust = 0.0;                // fraction of rays answered by airborne particles
  double dust_range_max_m = 5.0;    // dust returns lie uniformly between the minimum range and this
  std::uint64_t seed = 1;

  bool any() const { return range_bias_m != 0.0 || dropout > 0.0 || range_at_10pct_m > 0.0 || dust > 0.0; }
};

struct RenderConfig {
  double zbuffer_res_deg = 0.3;   // z-buffer resolution (rays meet the local plane, so this sets occlusion detail)
  double range_max_m = 120.0;     // simulator cut (beyond this real returns are sparse); <= sensor range
  double splat_scale = 1.5;       // splat width as a multiple of the map's point spacing
  int max_splat_px = 24;          // half-width cap; closer than spacing*scale/(2*cap*res) leaves holes
  double bucket_m = 2.0;          // hash bucket edge
  bool noise = true;              // range noise from the sensor model
  std::uint64_t seed = 1;
  ReturnErrors returns{};
};

struct RenderStats {
  std::size_t buckets_visited = 0, points_projected = 0, points_occluded = 0, points_iterated = 0, buckets_occluded = 0, pixel_writes = 0, rays = 0, returns = 0;
  std::size_t dropped = 0, undetected = 0, dust = 0;  // return errors (ReturnErrors) in the last scan
  double clear_us = 0.0, splat_us = 0.0, rays_us = 0.0;
};

class LidarRenderer {
 public:
  // `normals` (unit, one per map point) may be empty: they are then estimated from the map.
  LidarRenderer(const Points& map, const Points& normals, double map_spacing_m, const models::LidarModel& sensor,
                const RenderConfig& config);

  // Renders one scan starting at t0_s; `poses` are T_world_sensor sampled uniformly over the scan
  // (first at t0, last at t0 + period; at least two). Appends nothing on failure; returns point count.
  std::size_t render(double t0_s, const std::vector<Pose>& poses, std::vector<LidarPoint>* out);

  const RenderStats& stats() const { return stats_; }
  const ScanPattern& pattern() const { return pattern_; }
  // The map point each return of the last render came from, in order (NaN for a dust return).
  const std::vector<Eigen::Vector3f>& last_sources() const { return sources_; }

 private:
  struct Bucket {
    Eigen::Vector3f centre;  // mean of its points
    float radius;            // farthest point from the centre
    std::uint32_t begin, end;
  };
  struct Visible {  // a bucket in view: its distance and pixel box in the window
    float dist;
    std::uint32_t bucket;
    int row0, row1, col0, col1;
    bool whole;  // box unknown (inside the bucket, or wrapping): never skipped
  };
  static constexpr int kTile = 16;
  // The z-buffer's window for one scan: the mid-scan sensor frame, elevation from el_top down,
  // azimuth from az0 (wrapping when it spans the full circle).
  struct View {
    Eigen::Matrix3f R_buf_world;
    Eigen::Vector3f centre;
    float res = 0.0f, az0 = 0.0f, el_top = 0.0f;
    int rows = 0, cols = 0;
    bool wrap = false;
  };
  void splat(const View& v);
  void project(const View& v, std::uint32_t begin, std::uint32_t end);
  void refresh_tiles(const View& v, int tile_rows, int tile_cols);
  models::LidarModel sensor_;
  RenderConfig config_;
  ScanPattern pattern_;
  double spacing_m_;
  struct Surfel {  // a map point with its normal: what a ray needs, in one cache line
    Eigen::Vector3f p, n;
    float reflectivity;  // used by ReturnErrors' detection limit
    float pad;
  };
  // Uniform in [0, 1) from the return errors' own generator (the ideal noise stream is untouched).
  float uniform01() {
    err_state_ ^= err_state_ << 13;
    err_state_ ^= err_state_ >> 7;
    err_state_ ^= err_state_ << 17;
    return static_cast<float>(err_state_ >> 40) * (1.0f / 16777216.0f);
  }
  // A z-buffer pixel: the range's float bits above the nearest map point's (sorted) index. Ranges
  // are positive, so their bits order as the floats do, and the depth test is an integer minimum
  // (eight pixels per instruction where the build has AVX-512).
  using Pixel = std::uint64_t;
  static Pixel make_pixel(float range_m, std::uint32_t point) {
    std::uint32_t bits;
    std::memcpy(&bits, &range_m, sizeof bits);
    return (static_cast<Pixel>(bits) << 32) | point;
  }
  static float pixel_range_m(Pixel p) {
    const auto bits = static_cast<std::uint32_t>(p >> 32);
    float r;
    std::memcpy(&r, &bits, sizeof r);
    return r;
  }
  static std::uint32_t pixel_point(Pixel p) { return static_cast<std::uint32_t>(p); }
  std::vector<float> xs_, ys_, zs_;      // map points by bucket, by coordinate (the splat projects them in batches)
  std::vector<float> proj_r_, proj_col_, proj_row_, proj_rxy_;  // one bucket's projection
  std::vector<Surfel> surfels_;          // the same points with their normals (the rays read them at random)
  std::vector<Bucket> buckets_;
  std::vector<Pixel> zbuf_;
  std::vector<std::uint32_t> ray_pix_;   // pixel of each ray (kNoPixel: outside the window)
  std::vector<Eigen::Vector3f> ray_dir_; // each ray's direction in the buffer frame
  std::vector<Visible> visible_;
  std::vector<float> tile_max_;  // farthest depth per kTile x kTile tile (inf where a pixel is empty)
  std::vector<Eigen::Vector3f> dirs_;
  std::vector<float> dts_;
  std::vector<Eigen::Matrix3f> block_M_;
  std::vector<Eigen::Vector3f> block_o_;
  std::mt19937_64 rng_;
  static constexpr std::size_t kGaussTable = 1 << 16;
  std::vector<float> gauss_;
  std::uint64_t noise_state_ = 1;
  std::uint64_t err_state_ = 1;
  bool errors_ = false;
  RenderStats stats_;
  std::vector<Eigen::Vector3f> sources_;
};

// The hash key of grid cell (ix, iy, iz): 21 bits per axis (cells within +-2^20 of the origin).
inline std::int64_t cell_key(int ix, int iy, int iz) {
  return (static_cast<std::int64_t>(ix) & 0x1FFFFF) | ((static_cast<std::int64_t>(iy) & 0x1FFFFF) << 21) |
         ((static_cast<std::int64_t>(iz) & 0x1FFFFF) << 42);
}

// Typical spacing of a map's surface samples, from the median nearest-neighbour distance of a
// sample of points (scaled as on a jittered grid); used for real maps whose spacing is not known.
double estimate_spacing_m(const Points& map, double* median_nn_m = nullptr);
// Unit normals by PCA of the neighbours within radius_m (sign arbitrary).
Points estimate_normals(const Points& map, double radius_m);

}  // namespace aware::sim
