// Implementation of ScanBlock and Panorama (templated on capacities and resolutions).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__AVX2__)
#include <immintrin.h>
#endif
#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512BW__) && defined(__AVX512VL__) && \
    defined(__AVX512VBMI2__)
#define AWARE_SCANBLOCK_AVX512 1
#endif

namespace aware::tasks {

namespace panorama_detail {
// a x + b y + c z with the fused operations in a fixed order, so that every path that computes a
// coordinate (the ScanBlock's scalar and AVX-512 loops, the panorama's transform) rounds alike;
// left to the compiler, the contraction may differ from loop to loop.
inline float row_dot(float a, float b, float c, float x, float y, float z) {
#if defined(__FMA__)
  return std::fma(c, z, std::fma(a, x, b * y));
#else
  return a * x + b * y + c * z;
#endif
}
// p' = R p + t with row_dot on each row: the one transform every path above uses.
inline void transform(const Mat3f& R, const Vec3f& t, float x, float y, float z, float* ox, float* oy, float* oz) {
  *ox = row_dot(R(0, 0), R(0, 1), R(0, 2), x, y, z) + t(0);
  *oy = row_dot(R(1, 0), R(1, 1), R(1, 2), x, y, z) + t(1);
  *oz = row_dot(R(2, 0), R(2, 1), R(2, 2), x, y, z) + t(2);
}
}  // namespace panorama_detail

template <std::size_t Capacity, std::size_t MaxScan>
void ScanBlock<Capacity, MaxScan>::clear() {
  size_ = 0;
  R_odom_body_.setIdentity();
  t_odom_body_.setZero();
  R_body_block_.setIdentity();
  t_body_block_.setZero();
}

template <std::size_t Capacity, std::size_t MaxScan>
void ScanBlock<Capacity, MaxScan>::voxel_keys(const float* __restrict x, const float* __restrict y,
                                              const float* __restrict z, float inv_voxel,
                                              std::uint64_t* __restrict key) {
  // floor(v / voxel), clamped to 21 bits per axis (+-1M voxels, 100 km at 0.1 m). With AVX2 in
  // explicit vectors: under GCC's default trapping math neither std::floor nor a float select
  // vectorises for AVX2, and the carried block keys every point every frame.
  alignas(64) std::int32_t ix[kBatch], iy[kBatch], iz[kBatch];
#if defined(__AVX2__)
  const __m256 inv = _mm256_set1_ps(inv_voxel), qmin = _mm256_set1_ps(-1048576.0f), qmax = _mm256_set1_ps(1048575.0f);
  const __m256i off = _mm256_set1_epi32(1048576);
  const auto q = [&](const float* v, std::int32_t* o) {
    const __m256 f = _mm256_floor_ps(_mm256_mul_ps(_mm256_loadu_ps(v), inv));
    _mm256_store_si256(reinterpret_cast<__m256i*>(o),
                       _mm256_add_epi32(_mm256_cvttps_epi32(_mm256_min_ps(_mm256_max_ps(f, qmin), qmax)), off));
  };
  for (int i = 0; i < kBatch; i += 8) {
    q(x + i, ix + i);
    q(y + i, iy + i);
    q(z + i, iz + i);
  }
#else
  const auto q = [inv_voxel](float v) {
    return static_cast<std::int32_t>(std::min(std::max(std::floor(v * inv_voxel), -1048576.0f), 1048575.0f)) + 1048576;
  };
  for (int i = 0; i < kBatch; ++i) {
    ix[i] = q(x[i]);
    iy[i] = q(y[i]);
    iz[i] = q(z[i]);
  }
#endif
  for (int i = 0; i < kBatch; ++i) {
    key[i] = (1ull << 63) | (static_cast<std::uint64_t>(ix[i]) << 42) | (static_cast<std::uint64_t>(iy[i]) << 21) |
             static_cast<std::uint64_t>(iz[i]);
  }
}

template <std::size_t Capacity, std::size_t MaxScan>
bool ScanBlock<Capacity, MaxScan>::insert_key(std::uint64_t key, std::size_t slot) {
  for (;;) {
    const std::uint64_t v = slots_[slot];
    if (v == 0) {
      slots_[slot] = key;
      used_[used_count_++] = static_cast<std::uint32_t>(slot);
      return true;
    }
    if (v == key) return false;
    slot = (slot + 1) & (kSlots - 1);
  }
}

template <std::size_t Capacity, std::size_t MaxScan>
bool ScanBlock<Capacity, MaxScan>::contains(std::uint64_t key, std::size_t slot) const {
  for (;;) {
    const std::uint64_t v = slots_[slot];
    if (v == key) return true;
    if (v == 0) return false;
    slot = (slot + 1) & (kSlots - 1);
  }
}

template <std::size_t Capacity, std::size_t MaxScan>
bool ScanBlock<Capacity, MaxScan>::taken(std::uint64_t key) const {
  // Tested without a branch on the first two probes: whether the scan took a voxel is close to a
  // coin flip where the block is revisited. A key never sits behind an empty slot (nothing is
  // deleted within a frame), and longer chains are rare at this load.
  const std::size_t s0 = slot_of(key);
  const std::uint64_t v0 = slots_[s0], v1 = slots_[(s0 + 1) & (kSlots - 1)];
  const bool hit = (v0 == key) | (v1 == key);
  if ((v0 != 0) & (v1 != 0) & !hit) return contains(key, (s0 + 2) & (kSlots - 1));
  return hit;
}

template <std::size_t Capacity, std::size_t MaxScan>
Vec3 ScanBlock<Capacity, MaxScan>::body_point(std::size_t i) const {
  const Buffer& b = buf_[cur_];
  float x, y, z;
  panorama_detail::transform(R_body_block_, t_body_block_, b.x[i], b.y[i], b.z[i], &x, &y, &z);
  return Vec3(x, y, z);
}

template <std::size_t Capacity, std::size_t MaxScan>
void ScanBlock<Capacity, MaxScan>::to_body(float* x, float* y, float* z) const {
  const Buffer& b = buf_[cur_];
  const Mat3f R = R_body_block_;
  const Vec3f t = t_body_block_;
  for (std::size_t i = 0; i < size_; ++i) panorama_detail::transform(R, t, b.x[i], b.y[i], b.z[i], x + i, y + i, z + i);
}

// The carried block's batches from `begin` on, scalar (the whole block where the wide path is not
// built): range-tested and keyed in vectorised passes, slots prefetched, compacted point by point.
template <std::size_t Capacity, std::size_t MaxScan>
void ScanBlock<Capacity, MaxScan>::carry_scalar(const Buffer& src, Buffer& dst, const Vec3f& c, float rmin2,
                                                float rmax2, float inv_voxel, std::size_t begin, std::size_t* out_io,
                                                std::size_t* merged_io, std::size_t* dropped_io) {
  using panorama_detail::row_dot;
  const int max_scans = cfg_.max_scans;
  std::size_t out = *out_io, merged = *merged_io, dropped = *dropped_io;
  std::uint64_t bkey[kBatch];
  alignas(64) std::uint8_t keep[kBatch];
  for (std::size_t base = begin; base < size_; base += kBatch) {
    // A batch may read past size_, into the padding at most.
    const float* sx = src.x.data() + base;
    const float* sy = src.y.data() + base;
    const float* sz = src.z.data() + base;
    const std::uint8_t* sa = src.age.data() + base;
    voxel_keys(sx, sy, sz, inv_voxel, bkey);
    for (int j = 0; j < kBatch; ++j) __builtin_prefetch(&slots_[slot_of(bkey[j])]);
    for (int j = 0; j < kBatch; ++j) {
      const float dx = sx[j] - c(0), dy = sy[j] - c(1), dz = sz[j] - c(2);
      const float r2 = row_dot(dx, dy, dz, dx, dy, dz);
      keep[j] = (sa[j] + 1 < max_scans) & (r2 >= rmin2) & (r2 <= rmax2);
    }
    const std::size_t m = std::min<std::size_t>(kBatch, size_ - base);
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = base + j;
      if (out == Capacity) {
        // Full: the rest (the oldest) are dropped without moving them; those still in the window
        // of the last N scans count as overflow, whether or not they would still be in range.
        for (std::size_t r = i; r < size_; ++r) dropped += src.age[r] + 1 < max_scans ? 1u : 0u;
        base = size_;  // ends the outer loop
        break;
      }
      dst.x[out] = sx[j];
      dst.y[out] = sy[j];
      dst.z[out] = sz[j];
      dst.age[out] = static_cast<std::uint8_t>(sa[j] + 1);
      const bool hit = taken(bkey[j]);
      out += keep[j] & static_cast<std::uint8_t>(!hit);
      merged += keep[j] & static_cast<std::uint8_t>(hit);
    }
  }
  *out_io = out;
  *merged_io = merged;
  *dropped_io = dropped;
}

template <std::size_t Capacity, std::size_t MaxScan>
Status ScanBlock<Capacity, MaxScan>::update(const Mat3& R_curr_prev, const Vec3& t_curr_prev, const PointXYZ* scan,
                                            std::size_t n) {
  using panorama_detail::row_dot;
  ++stats_.frames;
  Status st = Status::kOk;
  if (R_curr_prev.allFinite() && t_curr_prev.allFinite()) {
    // T_odom_curr = T_odom_prev * T_curr_prev^-1.
    const Mat3 R_prev_curr = R_curr_prev.transpose();
    t_odom_body_ -= R_odom_body_ * (R_prev_curr * t_curr_prev);
    R_odom_body_ = R_odom_body_ * R_prev_curr;
    R_body_block_ = R_odom_body_.transpose().cast<float>();
    t_body_block_ = (-(R_odom_body_.transpose() * t_odom_body_)).cast<float>();
  } else {
    clear();  // the old block cannot be carried into this frame: the block restarts here
    st = Status::kNotFinite;
  }
  const float inv_voxel = 1.0f / cfg_.voxel_m;
  const Buffer& src = buf_[cur_];
  Buffer& dst = buf_[1 - cur_];
  const float rmin2 = cfg_.min_range_m * cfg_.min_range_m;
  const float rmax2 = cfg_.max_range_m * cfg_.max_range_m;
  std::size_t out = 0;
  std::size_t dropped = 0;  // points that did not fit
  std::size_t merged = 0;

  // The latest scan, moved into the block's frame: its first point in a voxel claims it. Batches
  // are moved and keyed in vectorised passes and their slots prefetched before the inserts.
  const Mat3f R = R_odom_body_.cast<float>();
  const Vec3f t = t_odom_body_.cast<float>();
  alignas(64) float bx[kBatch] = {}, by[kBatch] = {}, bz[kBatch] = {};  // a short batch's tail is keyed, unused
  alignas(64) float ox[kBatch], oy[kBatch], oz[kBatch];
  std::uint64_t bkey[kBatch];
  std::size_t bslot[kBatch];
  int pending = 0;
  const auto flush_new = [&]() {
    for (int j = 0; j < kBatch; ++j) panorama_detail::transform(R, t, bx[j], by[j], bz[j], ox + j, oy + j, oz + j);
    voxel_keys(ox, oy, oz, inv_voxel, bkey);
    for (int j = 0; j < pending; ++j) {
      bslot[j] = slot_of(bkey[j]);
      __builtin_prefetch(&slots_[bslot[j]], 1);
    }
    for (int j = 0; j < pending; ++j) {
      if (out == Capacity || used_count_ == MaxScan) {
        dropped += static_cast<std::size_t>(pending - j);
        break;
      }
      // Written unconditionally and kept only if the voxel was free: whether a point merges is
      // data-dependent, and a branch on it mispredicts often.
      dst.x[out] = ox[j];
      dst.y[out] = oy[j];
      dst.z[out] = oz[j];
      dst.age[out] = 0;
      const bool fresh = insert_key(bkey[j], bslot[j]);
      out += fresh ? 1u : 0u;
      merged += fresh ? 0u : 1u;
    }
    pending = 0;
  };
  for (std::size_t i = 0; i < n && scan != nullptr; ++i) {
    const PointXYZ& p = scan[i];
    const float r2 = p.x * p.x + p.y * p.y + p.z * p.z;
    if (!(r2 >= rmin2 && r2 <= rmax2)) {  // also false for NaN and Inf
      ++stats_.rejected_invalid;
      continue;
    }
    bx[pending] = p.x;
    by[pending] = p.y;
    bz[pending] = p.z;
    if (++pending == kBatch) flush_new();
  }
  if (pending > 0) flush_new();

  // The carried block, in age order. It does not move (the block's frame is fixed) and its points
  // are unique in their voxels already: one goes if the latest scan took its voxel, it aged out of
  // the window, or the body came too near or went too far. Keys are recomputed from the stored
  // coordinates: the same operations on the same floats as when the point came in.
  const Vec3f c = t;  // the body's origin in the block's frame
  std::size_t begin = 0;  // whole batches the wide path did
#if defined(AWARE_SCANBLOCK_AVX512)
  if (cfg_.wide_carry) begin = carry_wide(src, dst, c, rmin2, rmax2, inv_voxel, &out, &merged);
#endif
  carry_scalar(src, dst, c, rmin2, rmax2, inv_voxel, begin, &out, &merged, &dropped);
  // Empty the scan's voxel set for the next frame.
  for (std::size_t i = 0; i < used_count_; ++i) slots_[used_[i]] = 0;
  used_count_ = 0;

  stats_.merged_in_voxel += merged;
  if (dropped > 0) {
    stats_.dropped_overflow += dropped;
    st = Status::kOverflow;
  }
  cur_ = 1 - cur_;
  size_ = out;
  return st;
}

// Pixel and range of the batch's points on whole arrays; -1 marks a point at a squared range
// outside (min_r2, 1e30) or not finite.
template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::project_batch(float min_r2) {
  constexpr float kColScale = static_cast<float>(W / (2.0 * kPi));
  constexpr float kRowScale = static_cast<float>(H / kPi);
  const BatchF rxy2 = bx_ * bx_ + by_ * by_;
  const BatchF r2 = rxy2 + bz_ * bz_;
  const auto good = (r2 > min_r2) && (r2 < 1e30f);  // false for NaN, Inf and zero range
  const BatchF colf = (fast_atan2_array(by_, bx_) + 3.14159274f) * kColScale;
  const BatchF rxy = rxy2.sqrt();
  const BatchF rowf = (1.57079637f - fast_atan2_array(bz_, rxy)) * kRowScale;
  const BatchI c0 = colf.max(0.0f).min(static_cast<float>(W)).template cast<int>();
  const BatchI c = (c0 >= W).select(c0 - W, c0);  // atan2 = +pi is the column of -pi
  const BatchI row = rowf.max(0.0f).min(static_cast<float>(H - 1)).template cast<int>();
  bpixel_ = good.select(row * W + c, BatchI::Constant(-1));
  brange_ = r2.sqrt();
}

template <int H, int W, int HL, int WL>
Status Panorama<H, W, HL, WL>::build_impl(const float* x, const float* y, const float* z, std::size_t n,
                                          const Mat3f* R_body_pts, const Vec3f* t_body_pts) {
  const bool moved = R_body_pts != nullptr && t_body_pts != nullptr;
  const Mat3f R = moved ? *R_body_pts : Mat3f::Identity();
  const Vec3f t = moved ? *t_body_pts : Vec3f::Zero();
  ++stats_.frames;
  has_normal_.fill(0);
  Status st = Status::kOk;
  if (n > 0 && (x == nullptr || y == nullptr || z == nullptr)) return Status::kInvalidArgument;
  if (n > kMaxPoints) {  // indices are packed in 32 bits
    stats_.rejected_points += n - kMaxPoints;
    n = kMaxPoints;
    st = Status::kOverflow;
  }
  // Each pixel keeps min(range, index) packed in one word (positive floats order as their bits):
  // the nearest point wins, the first of equals as with a strict `<`, and the scatter is a
  // branch-free min on one array instead of a mispredicted compare-and-copy of four.
  winner_.fill(kNoPoint);
  for (std::size_t base = 0; base < n; base += kBatch) {
    const int m = static_cast<int>(std::min<std::size_t>(kBatch, n - base));
    // Pixel and range of each point on whole arrays; -1 marks a rejected point. The tail of a
    // short batch is padded with a harmless point and ignored.
    bx_.head(m) = Eigen::Map<const BatchF>(x + base, kBatch).head(m);
    by_.head(m) = Eigen::Map<const BatchF>(y + base, kBatch).head(m);
    bz_.head(m) = Eigen::Map<const BatchF>(z + base, kBatch).head(m);
    if (moved) {  // into the body frame, in place (the same floats as the gather below)
      float* __restrict px = bx_.data();
      float* __restrict py = by_.data();
      float* __restrict pz = bz_.data();
      for (int j = 0; j < kBatch; ++j) panorama_detail::transform(R, t, px[j], py[j], pz[j], px + j, py + j, pz + j);
    }
    if (m < kBatch) {
      bx_.tail(kBatch - m).setOnes();
      by_.tail(kBatch - m).setZero();
      bz_.tail(kBatch - m).setZero();
    }
    project_batch(1e-12f);
    for (int j = 0; j < m; ++j) {
      const int k = bpixel_(j);
      if (k < 0) {
        ++stats_.rejected_points;
        st = Status::kNotFinite;
        continue;
      }
      std::uint32_t bits;
      std::memcpy(&bits, &brange_(j), sizeof bits);
      const std::uint64_t cand = (std::uint64_t{bits} << 32) | static_cast<std::uint32_t>(base + j);
      winner_[k] = std::min(winner_[k], cand);  // paper: D(u, v) = min |p| over the points in the pixel
    }
  }
  for (int k = 0; k < kPixels; ++k) {
    const std::uint64_t w = winner_[k];
    if (w == kNoPoint) {
      range_[k] = kEmpty;
      continue;
    }
    const auto bits = static_cast<std::uint32_t>(w >> 32);
    const std::size_t i = static_cast<std::uint32_t>(w);
    std::memcpy(&range_[k], &bits, sizeof bits);
    if (moved) {
      panorama_detail::transform(R, t, x[i], y[i], z[i], &px_[k], &py_[k], &pz_[k]);
    } else {
      px_[k] = x[i];
      py_[k] = y[i];
      pz_[k] = z[i];
    }
  }
  if (cfg_.memory_frames > 0) merge_memory();
  compute_normals();
  // Low resolution: minimum range over the covered high-resolution pixels (a low row or column
  // covers the high ones with r * HL / H equal to it): rows first on whole rows, then columns.
  constexpr auto kColBegin = [] {
    std::array<int, WL + 1> b{};
    for (int cl = 0; cl <= WL; ++cl) b[static_cast<std::size_t>(cl)] = (cl * W + WL - 1) / WL;
    return b;
  }();
  for (int rl = 0; rl < HL; ++rl) {
    const int r_begin = (rl * H + HL - 1) / HL, r_end = ((rl + 1) * H + HL - 1) / HL;
    std::array<float, W> rowmin;
    rowmin.fill(kEmpty);
    for (int r = r_begin; r < r_end; ++r) {
      const float* src = &range_[static_cast<std::size_t>(idx(r, 0))];
      for (int c = 0; c < W; ++c) rowmin[static_cast<std::size_t>(c)] = std::min(rowmin[static_cast<std::size_t>(c)], src[c]);
    }
    for (int cl = 0; cl < WL; ++cl) {
      float v = kEmpty;
      for (int c = kColBegin[static_cast<std::size_t>(cl)]; c < kColBegin[static_cast<std::size_t>(cl) + 1]; ++c) {
        v = std::min(v, rowmin[static_cast<std::size_t>(c)]);
      }
      low_[static_cast<std::size_t>(rl * WL + cl)] = v;
    }
  }
  if (cfg_.memory_frames > 0) store_memory();
  return st;
}

// Normals from neighbouring pixels: n = (p_right - p_left) x (p_down - p_up) over neighbours on
// the same surface (range continuity), kept only where the 8-neighbourhood and the axial pixels
// two away are planar. Pixels two or more away from the top, bottom and the +-180 deg seam take
// the neighbours at fixed offsets; the others wrap columns and clip rows.
template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::compute_normals() {
  std::uint32_t valid = 0, with_normal = 0;
  for (int k = 0; k < kPixels; ++k) valid += range_[k] < kEmpty ? 1u : 0u;
  for (int r = 0; r < H; ++r) {
    const double el = Grid::elevation_of_row(r);
    if (!(el >= cfg_.normal_elev_min_rad && el <= cfg_.normal_elev_max_rad)) continue;
    const bool inner_row = r >= 2 && r < H - 2;
    if (inner_row) {  // columns 2 to W - 3 in one vectorised pass
      const int k0 = idx(r, 2);
      const panorama_detail::NormalParams prm{cfg_.continuity_abs_m, cfg_.continuity_rel, cfg_.plane_tol_abs_m,
                                              cfg_.plane_tol_rel, cfg_.min_plane_neighbours};
      with_normal += static_cast<std::uint32_t>(panorama_detail::normals_inner<W>(
          &range_[k0], &px_[k0], &py_[k0], &pz_[k0], W - 4, prm, &nx_[k0], &ny_[k0], &nz_[k0], row_has_normal_.data()));
      for (int c = 0; c < W - 4; ++c) has_normal_[k0 + c] = static_cast<std::uint8_t>(row_has_normal_[c]);
    }
    for (int c = 0; c < W; ++c) {
      if (inner_row && c == 2) c = W - 2;  // done above
      const int k = idx(r, c);
      if (range_[k] >= kEmpty) continue;
      with_normal += normal_at(r, c) ? 1u : 0u;
    }
  }
  stats_.valid_pixels = valid;
  stats_.normal_pixels = with_normal;
}

template <int H, int W, int HL, int WL>
bool Panorama<H, W, HL, WL>::normal_at(int r, int c) {
  // Near the border (rows clip, columns wrap). Every test is evaluated and combined with selects:
  // whether a neighbour is on the same surface is data-dependent and a branch on it mispredicts.
  const int k = idx(r, c);
  const float rk = range_[k];
  const float tol_cont = cfg_.continuity_abs_m + cfg_.continuity_rel * rk;
  constexpr auto& kNb = panorama_detail::kNormalNeighbours;
  int j[12];
  bool same[12];
  for (int a = 0; a < 12; ++a) {
    const int rr = r + kNb[a][0];
    const bool inside = rr >= 0 && rr < H;
    int cc = c + kNb[a][1];
    cc = cc < 0 ? cc + W : (cc >= W ? cc - W : cc);  // columns wrap at +-180 deg
    j[a] = inside ? idx(rr, cc) : k;
    // An empty pixel's range (1e30) is never within the tolerance.
    same[a] = inside && !(std::fabs(range_[j[a]] - rk) > tol_cont);
  }
  const Vec3f p(px_[k], py_[k], pz_[k]);
  auto at_or_p = [&](int a) { return same[a] ? Vec3f(px_[j[a]], py_[j[a]], pz_[j[a]]) : p; };
  const Vec3f du = at_or_p(1) - at_or_p(0);
  const Vec3f dv = at_or_p(3) - at_or_p(2);
  Vec3f n = du.cross(dv);
  const float nn = n.norm();
  bool ok = (same[0] || same[1]) && (same[2] || same[3]) && nn > 1e-12f;
  n /= std::max(nn, 1e-12f);  // the same n where ok; no division by zero where not
  if (n.dot(p) > 0.0f) n = -n;  // towards the sensor
  const float tol = cfg_.plane_tol_abs_m + cfg_.plane_tol_rel * rk;
  // The 8-neighbourhood, and the axial pixels two away as well: next to a corner the
  // central-difference plane bends across both walls and the 8-neighbourhood still fits it within
  // the noise tolerance; two pixels out the corner is twice as far off the plane, while the noise
  // stays the same. Only the 8-neighbours count towards min_plane_neighbours.
  int consistent = 0;
  for (int a = 0; a < 12; ++a) {
    const Vec3f d = Vec3f(px_[j[a]], py_[j[a]], pz_[j[a]]) - p;
    ok &= !same[a] || !(std::fabs(n.dot(d)) > tol);
    consistent += a < 8 && same[a] ? 1 : 0;
  }
  ok &= consistent >= cfg_.min_plane_neighbours;
  if (!ok) return false;
  nx_[k] = n.x();
  ny_[k] = n.y();
  nz_[k] = n.z();
  has_normal_[k] = 1;
  return true;
}

namespace panorama_detail {
template <int W>
int normals_inner(const float* __restrict range, const float* __restrict px, const float* __restrict py,
                  const float* __restrict pz, int count, const NormalParams& prm, float* __restrict nx,
                  float* __restrict ny, float* __restrict nz, std::int32_t* __restrict has_normal) {
  constexpr auto kOff = [] {
    std::array<int, 12> o{};
    for (int a = 0; a < 12; ++a) o[a] = kNormalNeighbours[a][0] * W + kNormalNeighbours[a][1];
    return o;
  }();
  const float cont_abs = prm.continuity_abs_m, cont_rel = prm.continuity_rel;
  const float tol_abs = prm.plane_tol_abs_m, tol_rel = prm.plane_tol_rel;
  const int min_nb = prm.min_plane_neighbours;
  int with_normal = 0;
  // Integer masks, `<=` tests and unconditional loads: GCC vectorises the loop only in that form.
  for (int k = 0; k < count; ++k) {
    const float rk = range[k];
    const float tol_cont = cont_abs + cont_rel * rk;
    const float x = px[k], y = py[k], z = pz[k];
    int same[12];  // an empty pixel's range (1e30) is never within the tolerance
#pragma GCC unroll 12
    for (int a = 0; a < 12; ++a) same[a] = std::fabs(range[k + kOff[a]] - rk) <= tol_cont;
    float sx[4], sy[4], sz[4];  // a tangent end that is not on the surface is the pixel itself
#pragma GCC unroll 4
    for (int a = 0; a < 4; ++a) {
      const float vx = px[k + kOff[a]], vy = py[k + kOff[a]], vz = pz[k + kOff[a]];
      sx[a] = same[a] ? vx : x;
      sy[a] = same[a] ? vy : y;
      sz[a] = same[a] ? vz : z;
    }
    const float dux = sx[1] - sx[0], duy = sy[1] - sy[0], duz = sz[1] - sz[0];
    const float dvx = sx[3] - sx[2], dvy = sy[3] - sy[2], dvz = sz[3] - sz[2];
    float n0 = duy * dvz - duz * dvy, n1 = duz * dvx - dux * dvz, n2 = dux * dvy - duy * dvx;
    const float nn = std::sqrt(n0 * n0 + n1 * n1 + n2 * n2);
    int ok = (rk < 1e30f) & (same[0] | same[1]) & (same[2] | same[3]) & (nn > 1e-12f);
    const float div = nn > 1e-12f ? nn : 1e-12f;
    n0 /= div;
    n1 /= div;
    n2 /= div;
    const float flip = n0 * x + n1 * y + n2 * z > 0.0f ? -1.0f : 1.0f;  // towards the sensor
    n0 *= flip;
    n1 *= flip;
    n2 *= flip;
    const float tol = tol_abs + tol_rel * rk;
    int consistent = 0;
#pragma GCC unroll 12
    for (int a = 0; a < 12; ++a) {
      const int j = k + kOff[a];
      const float e = std::fabs(n0 * (px[j] - x) + n1 * (py[j] - y) + n2 * (pz[j] - z));
      ok &= (same[a] == 0) | (e <= tol);
      consistent += a < 8 ? same[a] : 0;  // only the 8-neighbours count towards min_plane_neighbours
    }
    ok &= consistent >= min_nb;
    nx[k] = ok ? n0 : 0.0f;  // written everywhere: a normal is read only where has_normal says so
    ny[k] = ok ? n1 : 0.0f;
    nz[k] = ok ? n2 : 0.0f;
    has_normal[k] = ok;
    with_normal += ok;
  }
  return with_normal;
}
}  // namespace panorama_detail

}  // namespace aware::tasks

#include "tasks/panorama/scanblock_wide_impl.hpp"

#include "tasks/panorama/panorama_memory_impl.hpp"
