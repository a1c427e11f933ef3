// Implementation of ScanBlock and Panorama (templated on capacities and resolutions).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace aware::tasks {

template <std::size_t Capacity>
void ScanBlock<Capacity>::clear() {
  size_ = 0;
}

template <std::size_t Capacity>
bool ScanBlock<Capacity>::insert_voxel(float x, float y, float z) {
  const float inv = 1.0f / cfg_.voxel_m;
  constexpr std::int64_t kBias = 1 << 20;  // 21 bits per axis: +-1M voxels
  const auto q = [&](float v) {
    const std::int64_t i = static_cast<std::int64_t>(std::floor(v * inv)) + kBias;
    return static_cast<std::uint64_t>(std::clamp<std::int64_t>(i, 0, 2 * kBias - 1));
  };
  const std::uint64_t key = (q(x) << 42) | (q(y) << 21) | q(z);
  std::size_t slot = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 40) & (kSlots - 1);
  for (;;) {
    if (gen_[slot] != frame_gen_) {
      gen_[slot] = frame_gen_;
      keys_[slot] = key;
      return true;
    }
    if (keys_[slot] == key) return false;
    slot = (slot + 1) & (kSlots - 1);
  }
}

template <std::size_t Capacity>
Status ScanBlock<Capacity>::update(const Mat3& R_curr_prev, const Vec3& t_curr_prev, const PointXYZ* scan,
                                   std::size_t n) {
  ++stats_.frames;
  Status st = Status::kOk;
  const bool pose_ok = R_curr_prev.allFinite() && t_curr_prev.allFinite();
  if (!pose_ok) {
    size_ = 0;  // the old block cannot be moved into this frame
    st = Status::kNotFinite;
  }
  // A new generation makes every voxel slot free; wrap-around clears the generations once.
  if (++frame_gen_ == 0) {
    gen_.fill(0);
    frame_gen_ = 1;
  }
  const Buffer& src = buf_[cur_];
  Buffer& dst = buf_[1 - cur_];
  std::size_t out = 0;
  const float rmin2 = cfg_.min_range_m * cfg_.min_range_m;
  const float rmax2 = cfg_.max_range_m * cfg_.max_range_m;

  // Newest first: a voxel keeps its newest point, and at capacity the oldest are what is left out.
  for (std::size_t i = 0; i < n && scan != nullptr; ++i) {
    const PointXYZ& p = scan[i];
    const float r2 = p.x * p.x + p.y * p.y + p.z * p.z;
    if (!(r2 >= rmin2 && r2 <= rmax2)) {  // also false for NaN and Inf
      ++stats_.rejected_invalid;
      continue;
    }
    if (!insert_voxel(p.x, p.y, p.z)) {
      ++stats_.merged_in_voxel;
      continue;
    }
    if (out == Capacity) {
      ++stats_.dropped_overflow;
      st = Status::kOverflow;
      continue;
    }
    dst.x[out] = p.x;
    dst.y[out] = p.y;
    dst.z[out] = p.z;
    dst.age[out] = 0;
    ++out;
  }
  // The carried block, in age order, moved into the current frame.
  const Mat3f R = R_curr_prev.cast<float>();
  const Vec3f t = t_curr_prev.cast<float>();
  for (std::size_t i = 0; i < size_; ++i) {
    if (src.age[i] + 1 >= cfg_.max_scans) continue;  // leaves the window of the last N scans
    if (out == Capacity) {
      stats_.dropped_overflow += size_ - i;
      st = Status::kOverflow;
      break;
    }
    const float x = R(0, 0) * src.x[i] + R(0, 1) * src.y[i] + R(0, 2) * src.z[i] + t(0);
    const float y = R(1, 0) * src.x[i] + R(1, 1) * src.y[i] + R(1, 2) * src.z[i] + t(1);
    const float z = R(2, 0) * src.x[i] + R(2, 1) * src.y[i] + R(2, 2) * src.z[i] + t(2);
    const float r2 = x * x + y * y + z * z;
    if (!(r2 >= rmin2 && r2 <= rmax2)) continue;  // moved out of range
    if (!insert_voxel(x, y, z)) {
      ++stats_.merged_in_voxel;
      continue;
    }
    dst.x[out] = x;
    dst.y[out] = y;
    dst.z[out] = z;
    dst.age[out] = static_cast<std::uint8_t>(src.age[i] + 1);
    ++out;
  }
  cur_ = 1 - cur_;
  size_ = out;
  return st;
}

template <int H, int W, int HL, int WL>
Status Panorama<H, W, HL, WL>::build(const float* x, const float* y, const float* z, std::size_t n) {
  ++stats_.frames;
  range_.fill(kEmpty);
  has_normal_.fill(0);
  Status st = Status::kOk;
  if (n > 0 && (x == nullptr || y == nullptr || z == nullptr)) return Status::kInvalidArgument;
  constexpr float kColScale = static_cast<float>(W / (2.0 * kPi));
  constexpr float kRowScale = static_cast<float>(H / kPi);
  for (std::size_t i = 0; i < n; ++i) {
    const float px = x[i], py = y[i], pz = z[i];
    const float rxy2 = px * px + py * py;
    const float r2 = rxy2 + pz * pz;
    if (!(r2 > 1e-12f && r2 < 1e30f)) {  // NaN, Inf or zero range
      ++stats_.rejected_points;
      st = Status::kNotFinite;
      continue;
    }
    const float r = std::sqrt(r2);
    int c = static_cast<int>((fast_atan2f(py, px) + 3.14159274f) * kColScale);
    c = c >= W ? c - W : (c < 0 ? 0 : c);
    int row = static_cast<int>((1.57079637f - fast_atan2f(pz, std::sqrt(rxy2))) * kRowScale);
    row = row >= H ? H - 1 : (row < 0 ? 0 : row);
    const int k = idx(row, c);
    if (r < range_[k]) {  // paper: D(u, v) = min |p| over the points in the pixel
      range_[k] = r;
      px_[k] = px;
      py_[k] = py;
      pz_[k] = pz;
    }
  }
  compute_normals();
  // Low resolution: minimum range over the covered high-resolution pixels.
  low_.fill(kEmpty);
  for (int r = 0; r < H; ++r) {
    const int rl = r * HL / H;
    for (int c = 0; c < W; ++c) {
      const int cl = c * WL / W;
      float& v = low_[static_cast<std::size_t>(rl * WL + cl)];
      v = std::min(v, range_[idx(r, c)]);
    }
  }
  return st;
}

// Normals from neighbouring pixels: n = (p_right - p_left) x (p_down - p_up) over neighbours on
// the same surface (range continuity), kept only where the 8-neighbourhood is planar.
template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::compute_normals() {
  std::uint32_t valid = 0, with_normal = 0;
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) {
      const int k = idx(r, c);
      const float rk = range_[k];
      if (rk >= kEmpty) continue;
      ++valid;
      const float tol_cont = cfg_.continuity_abs_m + cfg_.continuity_rel * rk;
      auto same_surface = [&](int rr, int cc, int* out) {
        if (rr < 0 || rr >= H) return false;
        cc = cc < 0 ? cc + W : (cc >= W ? cc - W : cc);
        const int j = idx(rr, cc);
        if (range_[j] >= kEmpty || std::fabs(range_[j] - rk) > tol_cont) return false;
        *out = j;
        return true;
      };
      const Vec3f p(px_[k], py_[k], pz_[k]);
      auto at = [&](int j) { return Vec3f(px_[j], py_[j], pz_[j]); };
      int jl = -1, jr = -1, ju = -1, jd = -1;
      const bool hl = same_surface(r, c - 1, &jl), hr = same_surface(r, c + 1, &jr);
      const bool hu = same_surface(r - 1, c, &ju), hd = same_surface(r + 1, c, &jd);
      if (!(hl || hr) || !(hu || hd)) continue;
      const Vec3f du = (hr ? at(jr) : p) - (hl ? at(jl) : p);
      const Vec3f dv = (hd ? at(jd) : p) - (hu ? at(ju) : p);
      Vec3f n = du.cross(dv);
      const float nn = n.norm();
      if (!(nn > 1e-12f)) continue;
      n /= nn;
      if (n.dot(p) > 0.0f) n = -n;  // towards the sensor
      const float tol = cfg_.plane_tol_abs_m + cfg_.plane_tol_rel * rk;
      int consistent = 0;
      bool planar = true;
      for (int dr = -1; dr <= 1 && planar; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (dr == 0 && dc == 0) continue;
          int j = -1;
          if (!same_surface(r + dr, c + dc, &j)) continue;
          ++consistent;
          if (std::fabs(n.dot(at(j) - p)) > tol) {
            planar = false;
            break;
          }
        }
      }
      if (!planar || consistent < cfg_.min_plane_neighbours) continue;
      nx_[k] = n.x();
      ny_[k] = n.y();
      nz_[k] = n.z();
      has_normal_[k] = 1;
      ++with_normal;
    }
  }
  stats_.valid_pixels = valid;
  stats_.normal_pixels = with_normal;
}

}  // namespace aware::tasks
