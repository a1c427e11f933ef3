// The panorama's memory of the surroundings and its coverage (which pixels are unknown).
// Included by panorama_impl.hpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

namespace aware::tasks {

template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::set_field_of_view(const double* half_width_rad, const double* centre_rad) {
  for (int r = 0; r < H; ++r) {
    const std::size_t i = static_cast<std::size_t>(r);
    fov_first_col_[i] = 0;
    fov_cols_[i] = 0;
    const double w = half_width_rad[r];
    if (w < 0.0) continue;
    if (w >= kPi) {
      fov_cols_[i] = W;
      continue;
    }
    // Columns whose centres lie within w of the centre (as the sweep's windows count them).
    const double lo = (centre_rad[r] - w + kPi) / Grid::kDAz - 0.5, hi = (centre_rad[r] + w + kPi) / Grid::kDAz - 0.5;
    const int first = static_cast<int>(std::ceil(lo)), last = static_cast<int>(std::floor(hi));
    fov_cols_[i] = std::clamp(last - first + 1, 0, W);
    fov_first_col_[i] = ((first % W) + W) % W;
  }
}

template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::move_memory(const Mat3& R_curr_prev, const Vec3& t_curr_prev) {
  if (!R_curr_prev.allFinite() || !t_curr_prev.allFinite()) {  // a broken increment: forget, do not guess
    mem_n_ = 0;
    return;
  }
  const Mat3f R = R_curr_prev.cast<float>();
  const Vec3f t = t_curr_prev.cast<float>();
  // Whole batches on the padded arrays (what lies past mem_n_ is never read back).
  for (std::size_t base = 0; base < mem_n_; base += kBatch) {
    Eigen::Map<BatchF> x(&mem_x_[base]), y(&mem_y_[base]), z(&mem_z_[base]);
    bx_ = R(0, 0) * x + R(0, 1) * y + R(0, 2) * z + t.x();
    by_ = R(1, 0) * x + R(1, 1) * y + R(1, 2) * z + t.y();
    z = R(2, 0) * x + R(2, 1) * y + R(2, 2) * z + t.z();
    x = bx_;
    y = by_;
  }
  // A direction at azimuth a before is at a + dpsi now: the coverage frame turns the other way.
  const double dpsi = std::atan2(R_curr_prev(1, 0), R_curr_prev(0, 0));
  seen_yaw_rad_ = std::remainder(seen_yaw_rad_ - dpsi, 2.0 * kPi);
  seen_offset_cols_ = static_cast<int>(std::lround(seen_yaw_rad_ / Grid::kDAz));
}

// Pixels this frame's points left empty take the memory's nearest point in them, unless the
// sensor looks there now (it would have seen the surface: what was there is gone or was a
// return it no longer gets, and the pixel is open). Marks what the field of view covers. Normals
// are computed afterwards on the merged panorama: a surface seen once sparsely (a fast turn) gets
// its normals from the memory's points around it, as the view ahead does from the ScanBlock's.
template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::merge_memory() {
  ++frame_;
  for (int r = 0; r < H; ++r) {
    const std::size_t i = static_cast<std::size_t>(r);
    for (int j = 0; j < fov_cols_[i]; ++j) {
      seen_[static_cast<std::size_t>(r * W + seen_col((fov_first_col_[i] + j) % W))] = frame_;
    }
  }
  std::fill(carried_.begin() + idx(band_first_row(), 0), carried_.begin() + idx(band_last_row(), 0) + W, kNoPoint);
  for (std::size_t base = 0; base < mem_n_; base += kBatch) {  // as build() projects points
    const int m = static_cast<int>(std::min<std::size_t>(kBatch, mem_n_ - base));
    bx_.head(m) = Eigen::Map<const BatchF>(&mem_x_[base], kBatch).head(m);
    by_.head(m) = Eigen::Map<const BatchF>(&mem_y_[base], kBatch).head(m);
    bz_.head(m) = Eigen::Map<const BatchF>(&mem_z_[base], kBatch).head(m);
    if (m < kBatch) {
      bx_.tail(kBatch - m).setOnes();
      by_.tail(kBatch - m).setZero();
      bz_.tail(kBatch - m).setZero();
    }
    project_batch(0.09f);  // within 0.3 m: passed through, or the airframe
    const int k_lo = idx(band_first_row(), 0), k_hi = idx(band_last_row(), 0) + W;
    for (int j = 0; j < m; ++j) {
      const int k = bpixel_(j);
      if (k < k_lo || k >= k_hi) continue;  // rejected, or moved out of the rows remembered
      std::uint32_t bits;
      std::memcpy(&bits, &brange_(j), sizeof bits);
      carried_[k] = std::min(carried_[k], (std::uint64_t{bits} << 32) | static_cast<std::uint32_t>(base + j));
    }
  }
  std::uint32_t remembered = 0, unknown_count = 0;
  // Outside the rows with normals nothing is remembered and nothing counts as unknown (the sweep
  // reads no other rows); those flags stay zero.
  for (int r = band_first_row(); r <= band_last_row(); ++r) {
    for (int c = 0; c < W; ++c) {
      const int k = idx(r, c);
      remembered_[k] = 0;
      unknown_[k] = 0;
      pix_age_[k] = 0;
      if (range_[k] < kEmpty) continue;
      const std::uint64_t w = carried_[k];
      if (w != kNoPoint && !in_fov(r, c)) {
        const std::size_t i = static_cast<std::uint32_t>(w);
        const auto bits = static_cast<std::uint32_t>(w >> 32);
        std::memcpy(&range_[k], &bits, sizeof bits);
        px_[k] = mem_x_[i];
        py_[k] = mem_y_[i];
        pz_[k] = mem_z_[i];
        remembered_[k] = 1;
        pix_age_[k] = static_cast<std::uint16_t>(mem_age_[i] + 1);
        ++remembered;
      } else {
        const std::uint32_t seen = seen_[static_cast<std::size_t>(r * W + seen_col(c))];  // 0: never
        unknown_[k] = seen == 0 || frame_ - seen > static_cast<std::uint32_t>(cfg_.memory_frames) ? 1 : 0;
        unknown_count += unknown_[k];
      }
    }
  }
  stats_.remembered_pixels = remembered;
  stats_.unknown_pixels = unknown_count;
}

// Every pixel with a point, measured or remembered, is the next frame's memory while it is young.
template <int H, int W, int HL, int WL>
void Panorama<H, W, HL, WL>::store_memory() {
  std::size_t n = 0;
  const int k_begin = idx(band_first_row(), 0), k_end = idx(band_last_row(), 0) + W;
  for (int k = k_begin; k < k_end; ++k) {  // the rows with normals: those the sweep reads
    if (range_[k] >= kEmpty || pix_age_[k] >= cfg_.memory_frames) continue;
    mem_x_[n] = px_[k];
    mem_y_[n] = py_[k];
    mem_z_[n] = pz_[k];
    mem_age_[n] = pix_age_[k];
    ++n;
  }
  mem_n_ = n;
}

}  // namespace aware::tasks
