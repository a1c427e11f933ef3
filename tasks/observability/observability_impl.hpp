// Implementation of ObservabilitySweep (templated on the panorama size and candidate count).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "tasks/panorama/panorama.hpp"

namespace aware::tasks {

template <int H, int W, int K>
void ObservabilitySweep<H, W, K>::configure(const models::LidarModel& sensor, const ObservabilityConfig& cfg,
                                            const Mat3& R_body_lidar) {
  cfg_ = cfg;
  using Grid = PanoramaGrid<H, W>;
  centre_.fill(0.0);
  if (R_body_lidar.isIdentity(0.0)) {
    el_min_rad_ = sensor.shape == models::FovShape::kRectangular ? sensor.elev_min_rad : -0.5 * sensor.fov_h_rad;
    el_max_rad_ = sensor.shape == models::FovShape::kRectangular ? sensor.elev_max_rad : 0.5 * sensor.fov_h_rad;
    for (int r = 0; r < H; ++r) {
      const double el = Grid::elevation_of_row(r);
      double w = -1.0;
      if (sensor.shape == models::FovShape::kRectangular) {
        if (el >= sensor.elev_min_rad && el <= sensor.elev_max_rad) w = 0.5 * sensor.fov_h_rad;
      } else {
        // Inside a cone of half-angle a around the boresight: cos(el) cos(d) >= cos(a).
        const double a = 0.5 * sensor.fov_h_rad;
        const double ratio = std::cos(a) / std::cos(el);
        if (ratio <= 1.0) w = std::acos(ratio);
      }
      half_width_[static_cast<std::size_t>(r)] = w;
    }
  } else {
    mounted_windows(sensor, R_body_lidar);
  }
  double first = -2.0;
  uniform_ = true;
  for (int r = 0; r < H; ++r) {
    const double w = half_width_[static_cast<std::size_t>(r)];
    if (w < 0.0) continue;
    if (first < -1.5) first = w;
    if (w != first || centre_[static_cast<std::size_t>(r)] != 0.0) uniform_ = false;
  }
}

// A tilted or rolled mount: per row, the azimuths (from the heading) whose body direction the
// sensor sees, found on a 0.1 deg grid, as one window (centre, half-width). The field of view is
// convex, so what it covers of a row is one arc.
template <int H, int W, int K>
void ObservabilitySweep<H, W, K>::mounted_windows(const models::LidarModel& sensor, const Mat3& R_body_lidar) {
  using Grid = PanoramaGrid<H, W>;
  const Mat3 R_lidar_body = R_body_lidar.transpose();
  auto sees = [&](double az, double el) {
    const Vec3 d = R_lidar_body * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    if (sensor.shape == models::FovShape::kCircular) return d.x() >= std::cos(0.5 * sensor.fov_h_rad);
    const double a = std::atan2(d.y(), d.x()), e = std::asin(std::clamp(d.z(), -1.0, 1.0));
    return std::fabs(a) <= 0.5 * sensor.fov_h_rad && e >= sensor.elev_min_rad && e <= sensor.elev_max_rad;
  };
  constexpr int kSteps = 3600;
  const double step = 2.0 * kPi / kSteps;
  el_min_rad_ = kPi;
  el_max_rad_ = -kPi;
  for (int r = 0; r < H; ++r) {
    const double el = Grid::elevation_of_row(r);
    int inside = 0, start = -1;
    for (int i = 0; i < kSteps; ++i) {
      if (!sees(-kPi + i * step, el)) continue;
      ++inside;
      if (start < 0 && !sees(-kPi + ((i + kSteps - 1) % kSteps) * step, el)) start = i;  // the arc's first sample
    }
    double w = -1.0, c = 0.0;
    if (inside == kSteps) {
      w = kPi;
    } else if (inside > 0) {
      w = 0.5 * (inside - 1) * step;
      c = wrap_angle_rad(-kPi + start * step + w);
    }
    half_width_[static_cast<std::size_t>(r)] = w;
    centre_[static_cast<std::size_t>(r)] = c;
    if (w >= 0.0) {
      el_min_rad_ = std::min(el_min_rad_, el - 0.5 * Grid::kDEl);
      el_max_rad_ = std::max(el_max_rad_, el + 0.5 * Grid::kDEl);
    }
  }
}

template <int H, int W, int K>
double ObservabilitySweep<H, W, K>::widest_half_width() const {
  return *std::max_element(half_width_.begin(), half_width_.end());
}

template <int H, int W, int K>
double ObservabilitySweep<H, W, K>::field_of_view_weight() const {
  using Grid = PanoramaGrid<H, W>;
  double weight = 0.0;
  for (int r = 0; r < H; ++r) {
    const double w = half_width_[static_cast<std::size_t>(r)];
    if (w >= 0.0) weight += std::cos(Grid::elevation_of_row(r)) * (2.0 * w / Grid::kDAz);
  }
  return weight;
}

// Sum of prefix-summed columns whose centres lie within w of azimuth psi (wrapping at +-pi).
template <int H, int W, int K>
template <class T, class Acc>
void ObservabilitySweep<H, W, K>::window_sum(const std::array<T, W + 1>& prefix, double psi, double w,
                                             Acc* out) {
  if (w >= kPi) {
    *out += prefix[W];
    return;
  }
  const double d = 2.0 * kPi / W;
  // Column c has its centre at -pi + (c + 1/2) d.
  int lo = static_cast<int>(std::ceil((psi - w + kPi) / d - 0.5));
  const int hi = static_cast<int>(std::floor((psi + w + kPi) / d - 0.5));
  const int n = std::min(hi - lo + 1, W);
  if (n <= 0) return;
  lo %= W;
  if (lo < 0) lo += W;
  const int end = lo + n;
  if (end <= W) {
    *out += prefix[end] - prefix[lo];
  } else {
    *out += (prefix[W] - prefix[lo]) + prefix[end - W];
  }
}

template <int H, int W, int K>
template <class Pano>
Status ObservabilitySweep<H, W, K>::sweep(const Pano& pano, const ViewColumns<W>* view) {
  using Grid = PanoramaGrid<H, W>;
  static_assert(Pano::Grid::kRows == H && Pano::Grid::kCols == W, "panorama size must match the sweep");
  const double inv_l = 1.0 / cfg_.rotation_scale_m;
  for (auto& f : fim_) f.setZero();
  int informative = 0;

  // Per-pixel information, weighted by the pixel's solid angle (cos elevation) so that a sensor
  // sampling its field of view evenly is modelled evenly. Rectangular FoV: sum the rows of the band
  // per column, then one prefix sum serves every candidate. Otherwise one prefix per row.
  // Unknown pixels: their solid angle per column, credited with the prior below.
  unknown_w_.fill(0.0);
  band_w_.fill(0.0);
  double observed_w = 0.0, widest = -1.0;
  InfoVec observed_info = InfoVec::Zero();
  for (int r = 0; r < H; ++r) {
    const double w = half_width_[static_cast<std::size_t>(r)];
    if (w < 0.0) continue;
    widest = std::max(widest, w);
    const double weight = std::cos(Grid::elevation_of_row(r));
    for (int c = 0; c < W; ++c) {
      band_w_[static_cast<std::size_t>(c)] += weight;
      if (pano.unknown(r, c)) {
        unknown_w_[static_cast<std::size_t>(c)] += weight;
      } else {
        observed_w += weight;
        if (!uniform_ && pano.has_normal(r, c)) observed_info += info_of(pano.point(r, c), pano.normal(r, c), inv_l, weight);
      }
    }
  }
  if (uniform_) {
    for (auto& v : colsum_) v.setZero();
  }
  // The prior per unit solid angle. With a rectangular FoV the observed information is the column
  // sums' total, known after the loop; otherwise the pass above summed it.
  auto unknown_to_credit = [&] {
    return cfg_.unknown_prior_scale > 0.0 && observed_w > 0.0 &&
           std::any_of(unknown_w_.begin(), unknown_w_.end(), [](double u) { return u > 0.0; });
  };
  bool any_unknown = unknown_to_credit();
  InfoVec prior = any_unknown && !uniform_ ? unknown_prior(observed_info / observed_w) : InfoVec(InfoVec::Zero());
  // What the LIO registered per direction replaces the panorama's normals (a rectangular field
  // of view: the columns' sums are all the sweep needs); unknown is then a column not looked at
  // within the view memory.
  const bool use_view = uniform_ && view != nullptr && view->valid && cfg_.lio_view_information;
  double w_uniform = -1.0;
  for (int r = 0; r < H; ++r) {
    const double w = half_width_[static_cast<std::size_t>(r)];
    if (w < 0.0) continue;
    w_uniform = w;
    if (use_view) continue;
    const double weight = std::cos(Grid::elevation_of_row(r));
    if (!uniform_) {
      for (auto& v : colsum_) v.setZero();
    }
    for (int c = 0; c < W; ++c) {
      if (!pano.has_normal(r, c)) {
        if (!uniform_ && any_unknown && pano.unknown(r, c)) colsum_[static_cast<std::size_t>(c)] += weight * prior;
        continue;
      }
      colsum_[static_cast<std::size_t>(c)] += info_of(pano.point(r, c), pano.normal(r, c), inv_l, weight);
      ++informative;
    }
    if (!uniform_) {
      prefix_[0].setZero();
      for (int c = 0; c < W; ++c) prefix_[c + 1] = prefix_[c] + colsum_[static_cast<std::size_t>(c)];
      const double c = centre_[static_cast<std::size_t>(r)];
      for (int k = 0; k < K; ++k) window_sum(prefix_, wrap_angle_rad(candidate_yaw(k) + c), w, &fim_[static_cast<std::size_t>(k)]);
    }
  }
  if (use_view && w_uniform >= 0.0) {
    observed_w = 0.0;
    informative = 0;
    for (int c = 0; c < W; ++c) {
      const auto i = static_cast<std::size_t>(c);
      colsum_[i] = view->info[i];
      if (view->known[i]) {
        observed_w += band_w_[i];
        unknown_w_[i] = 0.0;
        if (fim_of(colsum_[i]).trace() > 0.0) ++informative;
      } else {
        unknown_w_[i] = band_w_[i];
      }
    }
    any_unknown = unknown_to_credit();
  }
  if (uniform_ && w_uniform >= 0.0) {
    if (any_unknown) {
      InfoVec total = InfoVec::Zero();
      for (const auto& v : colsum_) total += v;
      prior = unknown_prior(total / observed_w);
      for (int c = 0; c < W; ++c) colsum_[static_cast<std::size_t>(c)] += unknown_w_[static_cast<std::size_t>(c)] * prior;
    }
    prefix_[0].setZero();
    for (int c = 0; c < W; ++c) prefix_[c + 1] = prefix_[c] + colsum_[static_cast<std::size_t>(c)];
    for (int k = 0; k < K; ++k) window_sum(prefix_, candidate_yaw(k), w_uniform, &fim_[static_cast<std::size_t>(k)]);
  }
  // Unknown fractions per heading over the band's rows and the widest window (exact for a
  // rectangular field of view).
  unknown_prefix_[0] = band_prefix_[0] = 0.0;
  for (int c = 0; c < W; ++c) {
    unknown_prefix_[c + 1] = unknown_prefix_[c] + unknown_w_[static_cast<std::size_t>(c)];
    band_prefix_[c + 1] = band_prefix_[c] + band_w_[static_cast<std::size_t>(c)];
  }
  auto unknown_at = [&](double psi) {
    if (widest < 0.0) return 0.0;
    double u = 0.0, b = 0.0;
    window_sum(unknown_prefix_, psi, widest, &u);
    window_sum(band_prefix_, psi, widest, &b);
    return b > 0.0 ? u / b : 0.0;
  };
  const double arc = cfg_.rotation_scale_m * cfg_.rotation_prior_rad;
  const double rotation_prior = arc > 0.0 ? 1.0 / (arc * arc) : 0.0;
  for (int k = 0; k < K; ++k) {
    j_[static_cast<std::size_t>(k)] = a_optimality(fim_[static_cast<std::size_t>(k)], cfg_.regularisation, rotation_prior);
  }
  res_ = ObservabilityResult{};
  res_.informative_pixels = informative;
  fit();
  res_.unknown_current = unknown_at(0.0);
  res_.unknown_best = unknown_at(res_.best_yaw_body_rad);
  for (int i = 0; i < kCobsSamples; ++i) {
    res_.unknown_cobs[static_cast<std::size_t>(i)] = unknown_at(kCobsOffsetsDeg[static_cast<std::size_t>(i)] * kPi / 180.0);
  }
  if (informative == 0) res_.status = Status::kEmpty;  // every heading scores 6/eps: nothing to prefer
  return res_.status;
}

// The information credited to an unknown pixel per unit solid angle, from the band's mean per
// observed pixel: its rotation and translation blocks spread evenly over their three axes by the
// share unknown_prior_isotropic (what an average surface of the scene would give facing any way).
template <int H, int W, int K>
InfoVec ObservabilitySweep<H, W, K>::unknown_prior(const InfoVec& mean) const {
  const double b = std::clamp(cfg_.unknown_prior_isotropic, 0.0, 1.0);
  const Mat6 m = fim_of(mean);
  Mat6 f = m * (1.0 - b);
  f.diagonal().head<3>().array() += b * (m.topLeftCorner<3, 3>().trace() / 3.0);
  f.diagonal().tail<3>().array() += b * (m.bottomRightCorner<3, 3>().trace() / 3.0);
  return info_vec_of(f * cfg_.unknown_prior_scale);
}

// Least squares J(d) ~ 1/2 h d^2 + g d + c over the candidates within the fit window; h is
// clamped to h_min (refitting g and c) so the MPC's QP stays convex.
template <int H, int W, int K>
void ObservabilitySweep<H, W, K>::fit() {
  Mat3 ata = Mat3::Zero();
  Vec3 atb = Vec3::Zero();
  int samples = 0;
  int best = 0;
  for (int k = 0; k < K; ++k) {
    const double jk = j_[static_cast<std::size_t>(k)];
    if (jk < j_[static_cast<std::size_t>(best)]) best = k;
    const double d = candidate_yaw(k);
    if (std::abs(d) > cfg_.fit_half_window_rad + 1e-9) continue;  // +-window inclusive, symmetric
    const Vec3 a(0.5 * d * d, d, 1.0);
    ata += a * a.transpose();
    atb += a * jk;
    ++samples;
  }
  res_.best_yaw_body_rad = candidate_yaw(best);
  res_.best_j = j_[static_cast<std::size_t>(best)];
  res_.j_current = j_[0];
  for (int i = 0; i < kCobsSamples; ++i) {
    const double off = kCobsOffsetsDeg[static_cast<std::size_t>(i)] * kPi / 180.0;
    int k = static_cast<int>(std::lround(off / (2.0 * kPi) * K)) % K;
    if (k < 0) k += K;
    res_.c_obs[static_cast<std::size_t>(i)] = j_[static_cast<std::size_t>(k)];
  }
  if (samples < 3) {
    res_.status = Status::kInvalidArgument;  // fit window narrower than the candidate spacing
    return;
  }
  const Vec3 x = ata.ldlt().solve(atb);
  res_.h = x(0);
  res_.g = x(1);
  res_.c = x(2);
  if (!(res_.h >= cfg_.h_min)) {
    // Concave (or flat): fix h and refit the line g d + c to J - 1/2 h d^2.
    res_.h = cfg_.h_min;
    res_.clamped = true;
    const Vec2 rhs(atb(1) - res_.h * ata(0, 1), atb(2) - res_.h * ata(0, 2));
    const Mat2 m = ata.bottomRightCorner<2, 2>();
    const Vec2 gc = m.ldlt().solve(rhs);
    res_.g = gc(0);
    res_.c = gc(1);
  }
  res_.target_yaw_body_rad = std::clamp(-res_.g / res_.h, -kPi, kPi);
  flatten();
  guide();
  res_.fit_valid = std::isfinite(res_.h) && std::isfinite(res_.g) && std::isfinite(res_.c);
  res_.status = res_.fit_valid ? Status::kOk : Status::kNumericalFailure;
}

template <int H, int W, int K>
void ObservabilitySweep<H, W, K>::flatten() {
  const double j0 = j_[0];
  if (!(cfg_.flat_gain > 0.0) || !(j0 > 0.0)) return;
  double best = j0;
  for (int k = 0; k < K; ++k) {
    if (std::abs(candidate_yaw(k)) <= cfg_.fit_half_window_rad + 1e-9) best = std::min(best, j_[static_cast<std::size_t>(k)]);
  }
  if (j0 - best > cfg_.flat_gain * j0) return;
  res_.h = cfg_.h_min;
  res_.g = 0.0;
  res_.c = j0;
  res_.clamped = false;
  res_.flat = true;
  res_.target_yaw_body_rad = 0.0;
}

template <int H, int W, int K>
void ObservabilitySweep<H, W, K>::guide() {
  const double j0 = j_[0];
  if (!(cfg_.guide_ratio > 0.0) || !(j0 > 0.0) || std::abs(res_.best_yaw_body_rad) <= cfg_.fit_half_window_rad) return;
  const double good = cfg_.guide_ratio * j0;
  auto at = [this](int k) { return j_[static_cast<std::size_t>(((k % K) + K) % K)]; };
  // The nearest heading on either side that is good enough, then down its basin: the least turn to
  // a heading that pays, and a target that stays put while the vehicle turns toward it.
  int side = 0, k = 0;
  for (int off = 1; off <= K / 2 && side == 0; ++off) {
    const bool left = at(off) <= good, right = at(-off) <= good;
    if (left && right) side = at(off) <= at(-off) ? 1 : -1;
    else if (left) side = 1;
    else if (right) side = -1;
    k = off;
  }
  if (side == 0) return;
  k *= side;
  for (int n = 0; n < K / 2 && at(k + side) < at(k); ++n) k += side;
  const double d = candidate_yaw(((k % K) + K) % K);
  if (std::abs(d) <= cfg_.fit_half_window_rad) return;  // the local fit already sees it
  const double jt = at(k);
  res_.h = std::max(2.0 * (j0 - jt) / (d * d), cfg_.h_min);  // 1/2 h d^2 + g d = jt - j0 at the target
  res_.g = -res_.h * d;
  res_.c = j0;
  res_.clamped = false;
  res_.guided = true;
  res_.flat = false;
  res_.target_yaw_body_rad = d;
}

}  // namespace aware::tasks
