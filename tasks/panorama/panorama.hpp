// Panorama task: the ScanBlock S_t (paper, "Unified Panoramic Representation") and the
// panoramic depth map D_t in the current body frame, with per-pixel normals, at two resolutions.
//
// The ScanBlock holds the last N (deskewed) scans, voxel-downsampled into fixed capacity: each
// frame the latest scan is added and scans older than max_scans drop out; when the capacity is
// reached the oldest points are dropped first (counted).
//
// Points are kept in the block's frame: the odometry frame of the pose increments composed since
// the block started, and T_body_block maps them into the current body (the panorama applies it as
// it projects). So a carried point is never moved and keeps its voxel: only the latest scan is
// hashed, and old points leave when a newer one takes their voxel, they age out, or the body comes
// too near or goes too far. (A block moved into each body frame and re-voxelised lost points to
// grid aliasing while turning, 50 of 1,000 wall points over eight 0.3 rad turns, and moving it
// cost a read and a write of every point per frame.)
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/math.hpp"
#include "core/status.hpp"
#include "models/messages.hpp"

namespace aware::tasks {

using msg::PointXYZ;

struct ScanBlockConfig {
  float voxel_m = 0.15f;    // one point per voxel (the newest)
  int max_scans = 10;       // paper: the last N scans
  float min_range_m = 0.3f;  // closer points are the airframe or noise
  float max_range_m = 200.0f;
  // The carried block's AVX-512 path, where the build targets it; false forces the scalar loop
  // (both give the same block: for tests and A/B timing).
  bool wide_carry = true;
};

struct ScanBlockStats {
  std::uint64_t frames = 0;
  std::uint64_t rejected_invalid = 0;   // NaN, Inf, or outside [min_range, max_range]
  std::uint64_t dropped_overflow = 0;   // oldest points dropped at capacity
  std::uint64_t merged_in_voxel = 0;    // removed by the voxel filter
};

// Capacity: points kept; MaxScan: points of one scan (more in one frame are dropped, counted).
template <std::size_t Capacity, std::size_t MaxScan = Capacity>
class ScanBlock {
 public:
  static constexpr std::size_t kCapacity = Capacity;
  static constexpr std::size_t kMaxScan = MaxScan;

  explicit ScanBlock(const ScanBlockConfig& cfg = {}) : cfg_(cfg) {}
  // Stored voxel keys depend on the voxel size, so reconfiguring empties the block.
  void configure(const ScanBlockConfig& cfg) {
    cfg_ = cfg;
    clear();
  }
  void clear();

  // T_curr_prev maps points of the previous body frame into the current one; `scan` is in the
  // current body frame. Returns kOverflow if points were dropped, kNotFinite if the transform is
  // not finite (the block is then cleared and rebuilt from this scan alone).
  Status update(const Mat3& R_curr_prev, const Vec3& t_curr_prev, const PointXYZ* scan, std::size_t n);

  std::size_t size() const { return size_; }
  // Coordinates in the block's frame (see above), newest scan first; p_body = R_body_block p + t_body_block.
  const float* x() const { return buf_[cur_].x.data(); }
  const float* y() const { return buf_[cur_].y.data(); }
  const float* z() const { return buf_[cur_].z.data(); }
  const std::uint8_t* age() const { return buf_[cur_].age.data(); }
  const Mat3f& R_body_block() const { return R_body_block_; }
  const Vec3f& t_body_block() const { return t_body_block_; }
  Vec3 body_point(std::size_t i) const;  // point i in the current body frame
  void to_body(float* x, float* y, float* z) const;  // all size() points, body frame (as the panorama sees them)
  const ScanBlockStats& stats() const { return stats_; }
  const ScanBlockConfig& config() const { return cfg_; }

 private:
  static constexpr int kBatch = 64;  // points keyed, prefetched and looked up together
  // Coordinates and ages are padded to whole batches: the carried block is moved a batch at a time.
  static constexpr std::size_t kPadded = (Capacity + kBatch - 1) / kBatch * kBatch;
  struct Buffer {
    std::array<float, kPadded> x{}, y{}, z{};  // block frame: a point's voxel follows from them
    std::array<std::uint8_t, kPadded> age{};
  };
  // Voxels of this frame's scan: open addressing over 64-bit keys (0 = empty; 21 bits per axis,
  // +-1M voxels, and a set top bit). Four slots per scan point keep probe chains short, and at
  // 1 MiB (32k-point scans) the table stays in cache for the carried block's lookups. Emptied
  // after each frame through the list of slots it used.
  static constexpr int kSlotBits = [] {
    int b = 0;
    while ((std::size_t{1} << b) < 4 * MaxScan) ++b;
    return b;
  }();
  static constexpr std::size_t kSlots = std::size_t{1} << kSlotBits;
  // Keys of a batch of block-frame points (kBatch of each coordinate).
  static void voxel_keys(const float* x, const float* y, const float* z, float inv_voxel, std::uint64_t* key);
  static std::size_t slot_of(std::uint64_t key) { return hash_slot(key, kSlotBits); }
  bool insert_key(std::uint64_t key, std::size_t slot);  // true if this scan had not taken the voxel yet
  bool contains(std::uint64_t key, std::size_t slot) const;
  bool taken(std::uint64_t key) const;  // did this frame's scan take the voxel?
  // The carried block's whole batches with AVX-512 (where the compiler targets it): returns where
  // the scalar loop goes on; advances out and merged. c: the body's origin in the block's frame.
  std::size_t carry_wide(const Buffer& src, Buffer& dst, const Vec3f& c, float rmin2, float rmax2, float inv_voxel,
                         std::size_t* out, std::size_t* merged) const;
  void carry_scalar(const Buffer& src, Buffer& dst, const Vec3f& c, float rmin2, float rmax2, float inv_voxel,
                    std::size_t begin, std::size_t* out, std::size_t* merged, std::size_t* dropped);

  ScanBlockConfig cfg_{};
  std::array<Buffer, 2> buf_{};
  int cur_ = 0;
  std::size_t size_ = 0;
  Mat3 R_odom_body_ = Mat3::Identity();  // pose of the current body in the block's frame
  Vec3 t_odom_body_ = Vec3::Zero();
  Mat3f R_body_block_ = Mat3f::Identity();  // its inverse, as the consumers apply it
  Vec3f t_body_block_ = Vec3f::Zero();
  std::array<std::uint64_t, kSlots> slots_{};
  std::array<std::uint32_t, MaxScan> used_{};  // slots written this frame
  std::size_t used_count_ = 0;
  ScanBlockStats stats_{};
};

struct PanoramaConfig {
  // Normals are computed only in this elevation band (the observability sweep reads no others);
  // the board sets it from the sensor's field of view.
  double normal_elev_min_rad = -0.5 * kPi;
  double normal_elev_max_rad = 0.5 * kPi;
  // A neighbour is on the same surface if its range differs by less than this (relative + absolute).
  float continuity_rel = 0.08f;
  float continuity_abs_m = 0.15f;
  // Planarity: every consistent neighbour within plane_tol_abs + plane_tol_rel * range of the plane.
  float plane_tol_abs_m = 0.03f;
  float plane_tol_rel = 0.006f;
  int min_plane_neighbours = 4;
  // Memory of the surroundings (paper: the predictor scores the full yaw space): each frame the
  // previous panorama's pixels, moved by the body's motion, fill the pixels this frame's points
  // left empty outside the sensor's field of view, for up to memory_frames frames (10 s at 10 Hz).
  // The same span decides what is unknown: a pixel the field of view has not covered in that
  // time and that holds no point. 0: no memory, no unknown pixels (the panorama of the ScanBlock
  // alone; the board flies StackConfig::panorama_memory_frames).
  int memory_frames = 0;
};

struct PanoramaStats {
  std::uint64_t frames = 0;
  std::uint32_t valid_pixels = 0;
  std::uint32_t normal_pixels = 0;
  std::uint32_t remembered_pixels = 0;  // this frame: filled from memory (included in the two above)
  std::uint32_t unknown_pixels = 0;     // this frame: no point and not covered within the memory
  std::uint64_t rejected_points = 0;  // NaN/Inf or zero range
};

// Pixel geometry (the paper's projection equation, with its normalisation written out):
//   col = floor((atan2(y, x) + pi) / (2 pi) * W)  (mod W, so +-180 deg wrap to one column)
//   row = floor((pi/2 - asin(z / |p|)) / pi * H)   (row 0 looks straight up)
template <int H, int W>
struct PanoramaGrid {
  static constexpr int kRows = H;
  static constexpr int kCols = W;
  static constexpr double kDAz = 2.0 * kPi / W;
  static constexpr double kDEl = kPi / H;
  static double azimuth_of_col(int c) { return -kPi + (c + 0.5) * kDAz; }
  static double elevation_of_row(int r) { return 0.5 * kPi - (r + 0.5) * kDEl; }
  static int col_of_azimuth(double az) {
    int c = static_cast<int>(std::floor((az + kPi) / (2.0 * kPi) * W));
    c %= W;
    return c < 0 ? c + W : c;
  }
  static int row_of_elevation(double el) {
    const int r = static_cast<int>(std::floor((0.5 * kPi - el) / kPi * H));
    return r < 0 ? 0 : (r >= H ? H - 1 : r);
  }
};

namespace panorama_detail {
// (row, column) offsets of a pixel's normal neighbours: 0-3 build the tangents, 0-7 are the
// 8-neighbourhood, 8-11 the axial pixels two away.
inline constexpr int kNormalNeighbours[12][2] = {{0, -1},  {0, 1},  {-1, 0}, {1, 0}, {-1, -1}, {-1, 1},
                                                 {1, -1},  {1, 1},  {0, -2}, {0, 2}, {-2, 0},  {2, 0}};
struct NormalParams {
  float continuity_abs_m, continuity_rel, plane_tol_abs_m, plane_tol_rel;
  int min_plane_neighbours;
};
// Normals of `count` consecutive pixels (pointers at the first) of a W-column image whose 12
// neighbours all lie inside at fixed offsets; the same tests as Panorama's per-pixel path, on
// every pixel and without branches, so that the loop vectorises. Returns the pixels with a normal.
template <int W>
int normals_inner(const float* __restrict range, const float* __restrict px, const float* __restrict py,
                  const float* __restrict pz, int count, const NormalParams& prm, float* __restrict nx,
                  float* __restrict ny, float* __restrict nz, std::int32_t* __restrict has_normal);
}  // namespace panorama_detail

template <int H, int W, int HL, int WL>
class Panorama {
 public:
  using Grid = PanoramaGrid<H, W>;
  using LowGrid = PanoramaGrid<HL, WL>;
  static constexpr int kPixels = H * W;
  static constexpr float kEmpty = 1e30f;  // range of a pixel no point fell into

  explicit Panorama(const PanoramaConfig& cfg = {}) : cfg_(cfg) {}
  void configure(const PanoramaConfig& cfg) { cfg_ = cfg; }

  // Projects n points (SoA, body frame): minimum range per pixel, then normals and the
  // low-resolution map.
  Status build(const float* x, const float* y, const float* z, std::size_t n) {
    return build_impl(x, y, z, n, nullptr, nullptr);
  }
  // The same for points in another frame: p_body = R_body_pts p + t_body_pts (a ScanBlock's).
  Status build(const float* x, const float* y, const float* z, std::size_t n, const Mat3f& R_body_pts,
               const Vec3f& t_body_pts) {
    return build_impl(x, y, z, n, &R_body_pts, &t_body_pts);
  }

  // The field of view in the body frame per row (the observability sweep's windows): half-width
  // (negative: the row is outside it) and centre azimuth, H values each. Until set, no pixel is in
  // it (nothing is covered, so with memory on every empty pixel is unknown).
  void set_field_of_view(const double* half_width_rad, const double* centre_rad);
  // The body's motion since the previous build (p_curr = R p_prev + t): moves the memory. Call it
  // before each build when memory is on; without it the memory stays where it was.
  void move_memory(const Mat3& R_curr_prev, const Vec3& t_curr_prev);
  // The odometry re-initialised: forget the memory and its coverage (every pixel left empty is unknown).
  void forget_memory() {
    mem_n_ = 0;
    seen_.fill(0);
  }
  // Never covered within the memory and empty: neither a surface nor open space (beyond range).
  bool unknown(int r, int c) const { return unknown_[idx(r, c)] != 0; }
  bool remembered(int r, int c) const { return remembered_[idx(r, c)] != 0; }

  float range(int r, int c) const { return range_[idx(r, c)]; }
  bool has_point(int r, int c) const { return range_[idx(r, c)] < kEmpty; }
  Vec3 point(int r, int c) const {
    const int i = idx(r, c);
    return Vec3(px_[i], py_[i], pz_[i]);
  }
  bool has_normal(int r, int c) const { return has_normal_[idx(r, c)] != 0; }
  Vec3 normal(int r, int c) const {
    const int i = idx(r, c);
    return Vec3(nx_[i], ny_[i], nz_[i]);
  }
  // Low resolution (policy input): minimum range over the high-resolution pixels it covers.
  float low_range(int r, int c) const { return low_[static_cast<std::size_t>(r * WL + c)]; }
  const std::array<float, HL * WL>& low() const { return low_; }
  const PanoramaStats& stats() const { return stats_; }

  static constexpr int idx(int r, int c) { return r * W + c; }

 private:
  Status build_impl(const float* x, const float* y, const float* z, std::size_t n, const Mat3f* R, const Vec3f* t);
  void compute_normals();
  bool normal_at(int r, int c);  // the per-pixel path near the border: true if (r, c) got a normal

  PanoramaConfig cfg_{};
  static constexpr int kBatch = 1024;  // projection runs in batches: compute (vectorised), then scatter
  using BatchF = Eigen::Array<float, kBatch, 1>;
  using BatchI = Eigen::Array<int, kBatch, 1>;
  BatchF bx_{}, by_{}, bz_{}, brange_{};
  BatchI bpixel_{};
  static constexpr std::uint64_t kNoPoint = ~std::uint64_t{0};
  static constexpr std::size_t kMaxPoints = 0xffffffffu;  // point indices in a winner are 32-bit
  std::array<std::uint64_t, kPixels> winner_{};  // per pixel: range bits << 32 | point index
  std::array<float, kPixels> range_{}, px_{}, py_{}, pz_{}, nx_{}, ny_{}, nz_{};
  std::array<std::uint8_t, kPixels> has_normal_{};
  std::array<std::int32_t, W> row_has_normal_{};  // one row's flags as the vectorised pass writes them
  std::array<float, HL * WL> low_{};
  PanoramaStats stats_{};

  // Memory: last frame's pixels with a point in the rows with normals (SoA, that frame's body frame, or this one's once
  // moved), their normals and ages in frames; where a moved one lands this frame (nearest wins).
  void project_batch(float min_r2);  // bx_, by_, bz_ -> bpixel_, brange_
  int band_first_row() const { return Grid::row_of_elevation(cfg_.normal_elev_max_rad); }
  int band_last_row() const { return Grid::row_of_elevation(cfg_.normal_elev_min_rad); }
  void merge_memory();
  void store_memory();
  int seen_col(int c) const {  // column c of the body frame in the coverage's yaw-fixed frame
    const int k = (c + seen_offset_cols_) % W;
    return k < 0 ? k + W : k;
  }
  bool in_fov(int r, int c) const {  // inside the row's arc of columns
    const std::size_t i = static_cast<std::size_t>(r);
    const int d = c - fov_first_col_[i];
    return (d < 0 ? d + W : d) < fov_cols_[i];
  }
  static constexpr std::size_t kMemPadded = (kPixels + kBatch - 1) / kBatch * kBatch;  // whole batches
  std::array<float, kMemPadded> mem_x_{}, mem_y_{}, mem_z_{};
  std::array<std::uint16_t, kPixels> mem_age_{};
  std::size_t mem_n_ = 0;
  std::array<std::uint64_t, kPixels> carried_{};  // per pixel: range bits << 32 | memory index
  std::array<std::uint8_t, kPixels> remembered_{};
  std::array<std::uint16_t, kPixels> pix_age_{};  // frames since the pixel's point was measured
  // Coverage: per row and yaw-fixed column, the frame (from 1) the field of view last covered it.
  std::array<std::uint32_t, kPixels> seen_{};
  std::uint32_t frame_ = 0;
  int seen_offset_cols_ = 0;
  double seen_yaw_rad_ = 0.0;  // the body's yaw in the coverage frame
  std::array<std::uint8_t, kPixels> unknown_{};
  // The field of view per row: the first column of its arc and how many (0: the row is outside).
  std::array<int, H> fov_first_col_{}, fov_cols_{};
};

// atan2 to about 1e-5 rad, branch-light so that projection loops vectorise (bins are 1e-2 rad).
inline float fast_atan2f(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = ax > ay ? ax : ay;
  const float mn = ax > ay ? ay : ax;
  const float a = mn / (mx > 1e-30f ? mx : 1e-30f);  // no guarded division: keeps the loop branch-free
  const float s = a * a;
  // Minimax polynomial for atan on [0, 1].
  float r = ((((0.0208351f * s - 0.0851330f) * s + 0.1801410f) * s - 0.3302995f) * s + 0.9998660f) * a;
  r = ay > ax ? 1.57079637f - r : r;
  r = x < 0.0f ? 3.14159274f - r : r;
  return y < 0.0f ? -r : r;
}

// The same approximation on a whole array (Eigen packets: vectorised selects, no branches).
template <class A>
A fast_atan2_array(const A& y, const A& x) {
  const A ax = x.abs(), ay = y.abs();
  const A mx = ax.max(ay), mn = ax.min(ay);
  const A a = mn / mx.max(1e-30f);
  const A s = a * a;
  A r = ((((0.0208351f * s - 0.0851330f) * s + 0.1801410f) * s - 0.3302995f) * s + 0.9998660f) * a;
  r = (ay > ax).select(1.57079637f - r, r);
  r = (x < 0.0f).select(3.14159274f - r, r);
  return (y < 0.0f).select(-r, r);
}

}  // namespace aware::tasks

#include "tasks/panorama/panorama_impl.hpp"
