#include "tools/sim/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <complex>
#include <limits>
#include <unordered_map>

#include <Eigen/Eigenvalues>

#include "tasks/panorama/panorama.hpp"

namespace aware::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNoReturn = std::numeric_limits<float>::infinity();

}  // namespace

Pose interpolate(const std::vector<Pose>& samples, double u) {
  if (samples.size() == 1) return samples[0];
  const double f = std::clamp(u, 0.0, 1.0) * static_cast<double>(samples.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(f), samples.size() - 2);
  const double t = f - static_cast<double>(i);
  Pose p;
  p.q_world_sensor = samples[i].q_world_sensor.slerp(t, samples[i + 1].q_world_sensor);
  p.p_world_m = samples[i].p_world_m * (1 - t) + samples[i + 1].p_world_m * t;
  return p;
}

// Rosette sensors (Avia, Mid-70): two counter-rotating prisms trace q(t) = R/2 (e^{i w1 t} + e^{i w2 t})
// in the azimuth/elevation plane; the Avia's six lasers are stacked in elevation, which makes its
// field 70.4 deg wide and 77.2 deg tall. The Mid-360 spins in azimuth while its lasers sweep elevation.
ScanPattern::ScanPattern(const models::LidarModel& sensor) : sensor_(sensor) {
  const bool spinning = sensor.fov_h_rad >= 2 * kPi - 1e-6;
  if (spinning) {
    for (int l = 0; l < 4; ++l) lasers_.push_back({0.0, l * kPi / 2, l * 1.1});
    w1_ = 2 * kPi * 10.0;     // azimuth turns once per scan
    w2_ = 2 * kPi * 1487.3;   // elevation sweep, incommensurate with the spin
    radius_rad_ = 0.0;
    return;
  }
  radius_rad_ = sensor.fov_h_rad / 2;
  w1_ = 2 * kPi * 97.31;
  w2_ = -2 * kPi * 61.73;
  if (sensor.shape == models::FovShape::kRectangular) {
    // Elevation offsets (as angles whose tangents shift the rosette) that stretch the field to its height.
    const double extra = std::max(0.0, std::tan(std::max(-sensor.elev_min_rad, sensor.elev_max_rad)) - std::tan(radius_rad_));
    for (int l = 0; l < 6; ++l) lasers_.push_back({std::atan(-extra + 2 * extra * l / 5.0), 0.61 * l, 1.37 * l});
  } else {
    lasers_.push_back({0.0, 0.0, 0.0});
  }
}

void ScanPattern::generate(double t0_s, std::vector<Eigen::Vector3f>* dirs, std::vector<float>* dt_s) const {
  const auto n = static_cast<std::size_t>(std::llround(sensor_.points_per_scan()));
  const std::size_t nl = lasers_.size();
  const double dt = 1.0 / sensor_.points_per_s;
  dirs->resize(n);
  dt_s->resize(n);
  const bool spinning = radius_rad_ == 0.0;
  // Patterns live in the tangent plane x = 1 (y = tan az, z = tan el at the axes), which keeps
  // every ray inside the field of view without trigonometry per point.
  const double rho = std::tan(radius_rad_);
  const double v_lo = std::tan(sensor_.elev_min_rad), v_hi = std::tan(sensor_.elev_max_rad);
  for (std::size_t l = 0; l < nl; ++l) {
    // Lasers fire in turn; each advances by nl * dt, so its prism phases advance by a fixed
    // rotation (exact at the scan start, then complex multiplication).
    const double t_first = t0_s + static_cast<double>(l) * dt;
    std::complex<double> a = std::polar(1.0, w1_ * t_first + lasers_[l].phase1);
    std::complex<double> b = std::polar(1.0, w2_ * t_first + lasers_[l].phase2);
    const std::complex<double> da = std::polar(1.0, w1_ * dt * static_cast<double>(nl));
    const std::complex<double> db = std::polar(1.0, w2_ * dt * static_cast<double>(nl));
    const double v_off = std::tan(lasers_[l].el_offset_rad);
    for (std::size_t k = l; k < n; k += nl) {
      double x, y, z;
      if (spinning) {
        x = a.real();
        y = a.imag();
        z = v_lo + (v_hi - v_lo) * (0.5 + 0.5 * b.imag());
      } else {
        const std::complex<double> q = 0.5 * rho * (a + b);
        x = 1.0;
        y = q.real();
        z = q.imag() + v_off;
      }
      const double inv = 1.0 / std::sqrt(x * x + y * y + z * z);
      (*dirs)[k] = Eigen::Vector3f(static_cast<float>(x * inv), static_cast<float>(y * inv), static_cast<float>(z * inv));
      (*dt_s)[k] = static_cast<float>(static_cast<double>(k) * dt);
      a *= da;
      b *= db;
    }
  }
}

double estimate_spacing_m(const Points& map, double* median_nn_m) {
  if (map.size() < 2) return 0.1;
  // Median nearest-neighbour distance over a sample, in a 0.5 m hash grid.
  constexpr float kCell = 0.5f;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
  grid.reserve(map.size() / 16 + 16);
  auto cell = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    return cell_key(static_cast<int>(std::floor(p.x() / kCell)) + dx, static_cast<int>(std::floor(p.y() / kCell)) + dy,
                      static_cast<int>(std::floor(p.z() / kCell)) + dz);
  };
  for (std::uint32_t i = 0; i < map.size(); ++i) grid[cell(map[i], 0, 0, 0)].push_back(i);
  std::vector<double> nn;
  const std::size_t stride = std::max<std::size_t>(1, map.size() / 3000);
  for (std::size_t i = 0; i < map.size(); i += stride) {
    float best = kCell * kCell;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(cell(map[i], dx, dy, dz));
          if (it == grid.end()) continue;
          for (std::uint32_t j : it->second) {
            const float d2 = (map[j] - map[i]).squaredNorm();
            if (j != i && d2 > 1e-12f && d2 < best) best = d2;
          }
        }
    nn.push_back(std::sqrt(static_cast<double>(best)));
  }
  std::nth_element(nn.begin(), nn.begin() + static_cast<std::ptrdiff_t>(nn.size() / 2), nn.end());
  const double median = nn[nn.size() / 2];
  if (median_nn_m) *median_nn_m = median;
  // On a jittered grid of spacing s the median nearest neighbour is about kNnPerSpacing * s.
  constexpr double kNnPerSpacing = 0.80;
  return std::clamp(median / kNnPerSpacing, 0.01, 1.0);
}

Points estimate_normals(const Points& map, double radius_m) {
  // Smallest-eigenvalue direction of the neighbourhood covariance (PCA), in a hash grid.
  const float cell = static_cast<float>(std::max(radius_m, 0.05));
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
  grid.reserve(map.size() / 8 + 16);
  auto key = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    return cell_key(static_cast<int>(std::floor(p.x() / cell)) + dx, static_cast<int>(std::floor(p.y() / cell)) + dy,
                      static_cast<int>(std::floor(p.z() / cell)) + dz);
  };
  for (std::uint32_t i = 0; i < map.size(); ++i) grid[key(map[i], 0, 0, 0)].push_back(i);
  Points normals(map.size(), Eigen::Vector3f::UnitZ());
  const float r2 = cell * cell;
  for (std::size_t i = 0; i < map.size(); ++i) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    int n = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(key(map[i], dx, dy, dz));
          if (it == grid.end()) continue;
          for (std::uint32_t j : it->second) {
            if ((map[j] - map[i]).squaredNorm() > r2) continue;
            const Eigen::Vector3d p = map[j].cast<double>();
            mean += p;
            cov += p * p.transpose();
            ++n;
          }
        }
    if (n < 3) continue;
    mean /= n;
    cov = cov / n - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    normals[i] = es.eigenvectors().col(0).cast<float>();
  }
  return normals;
}

LidarRenderer::LidarRenderer(const Points& map, const Points& normals, double map_spacing_m,
                             const models::LidarModel& sensor, const RenderConfig& config)
    : sensor_(sensor), config_(config), pattern_(sensor), spacing_m_(map_spacing_m), rng_(config.seed) {
  config_.range_max_m = std::min(config_.range_max_m, sensor.range_max_m);
  // Sort the map by bucket once; each bucket is then a contiguous range.
  std::unordered_map<std::int64_t, std::uint32_t> index;
  std::vector<std::uint32_t> bucket_of(map.size());
  std::vector<std::uint32_t> counts;
  const float inv = static_cast<float>(1.0 / config_.bucket_m);
  for (std::size_t i = 0; i < map.size(); ++i) {
    const auto& p = map[i];
    const std::int64_t key = cell_key(static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
                                        static_cast<int>(std::floor(p.z() * inv)));
    auto [it, inserted] = index.try_emplace(key, static_cast<std::uint32_t>(counts.size()));
    if (inserted) counts.push_back(0);
    ++counts[it->second];
    bucket_of[i] = it->second;
  }
  buckets_.resize(counts.size());
  std::uint32_t acc = 0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    buckets_[b] = {Eigen::Vector3f::Zero(), 0.0f, acc, acc};
    acc += counts[b];
  }
  Points sorted(map.size()), sorted_normals(map.size());
  const bool have_normals = normals.size() == map.size();
  const Points computed = have_normals ? Points{} : estimate_normals(map, 3.0 * map_spacing_m);
  const Points& nsrc = have_normals ? normals : computed;
  for (std::size_t i = 0; i < map.size(); ++i) {
    Bucket& b = buckets_[bucket_of[i]];
    sorted[b.end] = map[i];
    sorted_normals[b.end++] = nsrc[i];
    b.centre += map[i];
  }
  // Shuffled buckets: any prefix is a uniform random subsample, which the renderer uses as the
  // level of detail for far buckets (a bucket costs about its pixel footprint, not its point count).
  std::mt19937_64 shuffle_rng(12345);
  for (auto& b : buckets_) {
    b.centre /= static_cast<float>(std::max<std::uint32_t>(1, b.end - b.begin));
    for (std::uint32_t i = b.begin; i < b.end; ++i) b.radius = std::max(b.radius, (sorted[i] - b.centre).norm());
    for (std::uint32_t i = b.end; i > b.begin + 1; --i) {  // Fisher-Yates on points and normals together
      const auto j = b.begin + static_cast<std::uint32_t>(shuffle_rng() % (i - b.begin));
      std::swap(sorted[i - 1], sorted[j]);
      std::swap(sorted_normals[i - 1], sorted_normals[j]);
    }
  }
  surfels_.resize(map.size());
  xs_.resize(map.size());
  ys_.resize(map.size());
  zs_.resize(map.size());
  for (std::size_t i = 0; i < map.size(); ++i) {
    surfels_[i] = {sorted[i], sorted_normals[i], 0.0f, 0.0f};
    xs_[i] = sorted[i].x();
    ys_[i] = sorted[i].y();
    zs_[i] = sorted[i].z();
  }
  const double res = config_.zbuffer_res_deg * kPi / 180.0;
  const auto full = static_cast<std::size_t>(std::ceil(2 * kPi / res) * (std::ceil(kPi / res) + 1));
  zbuf_.assign(full, make_pixel(kNoReturn, 0));  // the largest window any scan can use
  std::normal_distribution<float> n01(0.0f, 1.0f);
  gauss_.resize(kGaussTable);
  for (float& g : gauss_) g = n01(rng_);
  noise_state_ = config.seed * 0x9E3779B97F4A7C15ull | 1u;
  const ReturnErrors& re = config_.returns;
  errors_ = re.any();
  err_state_ = re.seed * 0xD6E8FEB86659FD93ull | 1u;
  if (re.range_at_10pct_m > 0.0) {  // each surface sample's reflectivity: a property of the scene
    std::uint64_t h = 0x5851F42D4C957F2Dull;
    for (Surfel& sf : surfels_) {
      h ^= h << 13;
      h ^= h >> 7;
      h ^= h << 17;
      const double u = static_cast<double>(h >> 11) * 0x1.0p-53;
      sf.reflectivity = static_cast<float>(re.reflectivity_min + u * (re.reflectivity_max - re.reflectivity_min));
    }
  }
}

void LidarRenderer::refresh_tiles(const View& v, int tile_rows, int tile_cols) {
  for (int ty = 0; ty < tile_rows; ++ty)
    for (int tx = 0; tx < tile_cols; ++tx) {
      Pixel m = 0;
      const int r1 = std::min(v.rows, (ty + 1) * kTile), c1 = std::min(v.cols, (tx + 1) * kTile);
      for (int r = ty * kTile; r < r1; ++r) {
        const Pixel* z = zbuf_.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(v.cols);
        for (int cc = tx * kTile; cc < c1; ++cc) m = std::max(m, z[cc]);
      }
      tile_max_[static_cast<std::size_t>(ty) * static_cast<std::size_t>(tile_cols) + static_cast<std::size_t>(tx)] = pixel_range_m(m);
    }
}

namespace {

// Range, horizontal range and fractional pixel of m points in the buffer frame (R, c): one
// branch-free loop over plain arrays, which the compiler vectorises (most points end up hidden).
void project_points(const float* __restrict xs, const float* __restrict ys, const float* __restrict zs, std::size_t m,
                    const Eigen::Matrix3f& R, const Eigen::Vector3f& c, float az0, float el_top, float inv_res,
                    float* __restrict range, float* __restrict range_xy, float* __restrict col, float* __restrict row) {
  const float r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2), r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2), r20 = R(2, 0),
              r21 = R(2, 1), r22 = R(2, 2);
  const float cx = c.x(), cy = c.y(), cz = c.z();
  for (std::size_t j = 0; j < m; ++j) {
    const float px = xs[j] - cx, py = ys[j] - cy, pz = zs[j] - cz;
    const float x = r00 * px + r01 * py + r02 * pz;
    const float y = r10 * px + r11 * py + r12 * pz;
    const float z = r20 * px + r21 * py + r22 * pz;
    const float rxy = std::sqrt(x * x + y * y);
    range[j] = std::sqrt(x * x + y * y + z * z);
    range_xy[j] = rxy;
    col[j] = (tasks::fast_atan2f(y, x) - az0) * inv_res;
    row[j] = (el_top - tasks::fast_atan2f(z, rxy)) * inv_res;
  }
}

}  // namespace

void LidarRenderer::project(const View& v, std::uint32_t begin, std::uint32_t end) {
  const std::size_t m = end - begin;
  if (proj_r_.size() < m) {
    proj_r_.resize(m);
    proj_col_.resize(m);
    proj_row_.resize(m);
    proj_rxy_.resize(m);
  }
  project_points(xs_.data() + begin, ys_.data() + begin, zs_.data() + begin, m, v.R_buf_world, v.centre, v.az0, v.el_top,
                 1.0f / v.res, proj_r_.data(), proj_rxy_.data(), proj_col_.data(), proj_row_.data());
}

void LidarRenderer::splat(const View& v) {
  const float res = v.res;
  const float inv_res = 1.0f / res;
  const Eigen::Matrix3f Rt = v.R_buf_world;
  const Eigen::Vector3f c = v.centre;
  const float rmax = static_cast<float>(config_.range_max_m) + 1.0f;
  const float spacing = static_cast<float>(spacing_m_);
  const float half_scale = static_cast<float>(config_.splat_scale * 0.5);
  const int cap = config_.max_splat_px;
  const int rows = v.rows, cols = v.cols;
  const float az_span = static_cast<float>(cols) * res, el_span = static_cast<float>(rows) * res;
  constexpr float kPointsPerPixel = 0.5f;  // with 3x3 splats: each pixel covered 4.5 times on average
  visible_.clear();
  for (std::uint32_t bi = 0; bi < buckets_.size(); ++bi) {
    const Bucket& b = buckets_[bi];
    const Eigen::Vector3f d = Rt * (b.centre - c);
    const float dist = d.norm();
    const float br = b.radius + 0.05f;
    if (dist - br > rmax) continue;
    Visible vis{dist, bi, 0, rows - 1, 0, cols - 1, true};
    if (dist > br) {
      // The bucket's angular disc against the buffer's window (the azimuth wraps when it is full).
      const float ang = std::asin(std::min(1.0f, br / dist));
      const float el = tasks::fast_atan2f(d.z(), std::sqrt(d.x() * d.x() + d.y() * d.y()));
      const float du = v.el_top - el;
      if (du + ang < 0.0f || du - ang > el_span) continue;
      const float cos_el = std::max(std::cos(std::min(std::fabs(el) + ang, 1.5f)), 0.05f);
      const float angw = std::min(ang / cos_el, 3.2f);
      const float da = tasks::fast_atan2f(d.y(), d.x()) - v.az0;
      if (!v.wrap && (da + angw < 0.0f || da - angw > az_span)) continue;
      vis.row0 = std::max(0, static_cast<int>((du - ang) * inv_res));
      vis.row1 = std::min(rows - 1, static_cast<int>((du + ang) * inv_res));
      const int c0 = static_cast<int>(std::floor((da - angw) * inv_res)), c1 = static_cast<int>((da + angw) * inv_res);
      vis.whole = v.wrap && (c0 < 0 || c1 >= cols);
      if (!vis.whole) {
        vis.col0 = std::max(0, c0);
        vis.col1 = std::min(cols - 1, c1);
      }
    }
    visible_.push_back(vis);
  }
  // Front to back, so that points hidden behind nearer surfaces are found with one read, and
  // whole buckets hidden behind nearer surfaces with a look at the tiles' farthest depths
  // (refreshed each time the distance doubles).
  std::sort(visible_.begin(), visible_.end(), [](const Visible& a, const Visible& b) { return a.dist < b.dist; });
  const int tr = (rows + kTile - 1) / kTile, tc = (cols + kTile - 1) / kTile;
  tile_max_.assign(static_cast<std::size_t>(tr) * static_cast<std::size_t>(tc), kNoReturn);
  float band = 4.0f;
  for (const Visible& vis : visible_) {
    const Bucket& b = buckets_[vis.bucket];
    const float dist = vis.dist;
    const float near = dist - b.radius - 0.05f;
    if (near > band) {
      refresh_tiles(v, tr, tc);
      while (near > band) band *= 2.0f;
    }
    if (!vis.whole && near > 4.0f) {
      bool hidden = true;
      for (int ty = vis.row0 / kTile; hidden && ty <= vis.row1 / kTile; ++ty)
        for (int tx = vis.col0 / kTile; tx <= vis.col1 / kTile; ++tx) {
          if (tile_max_[static_cast<std::size_t>(ty) * static_cast<std::size_t>(tc) + static_cast<std::size_t>(tx)] >= near * 0.97f - 0.05f) {
            hidden = false;
            break;
          }
        }
      if (hidden) {
        ++stats_.buckets_occluded;
        continue;
      }
    }
    ++stats_.buckets_visited;
    // Level of detail: about kPointsPerPixel points per pixel of the bucket's surface at its
    // nearest distance; the splat grows with the thinned spacing so the surface stays closed.
    const auto n = static_cast<float>(b.end - b.begin);
    const float px_m = std::max(dist - b.radius, 0.3f) * res;
    const float want = kPointsPerPixel * n * spacing * spacing / (px_m * px_m);
    std::uint32_t end = b.end;
    float splat_m = spacing * half_scale;
    if (want < n) {
      const auto m = static_cast<std::uint32_t>(std::max(1.0f, std::ceil(want)));
      end = b.begin + m;
      splat_m = spacing * std::sqrt(n / static_cast<float>(m)) * half_scale;
    }
    stats_.points_iterated += end - b.begin;
    project(v, b.begin, end);
    for (std::uint32_t i = b.begin; i < end; ++i) {
      const std::uint32_t j = i - b.begin;
      const float r = proj_r_[j], rxy = proj_rxy_[j], fcol = proj_col_[j], frow = proj_row_[j];
      if (r > rmax || r < 1e-3f) continue;
      if (frow < 0.0f || frow >= static_cast<float>(rows)) continue;
      int col = static_cast<int>(fcol);
      if (v.wrap) {
        col = col < 0 ? col + cols : (col >= cols ? col - cols : col);
      } else if (fcol < 0.0f || col >= cols) {
        continue;
      }
      const int row = static_cast<int>(frow);
      const float hidden = pixel_range_m(zbuf_[static_cast<std::size_t>(row) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(col)]);
      if (hidden < r * 0.97f - 0.05f) {  // behind a nearer surface: skip its splat
        ++stats_.points_occluded;
        continue;
      }
      const float half = splat_m / (r * res);
      const int kr = std::min(cap, static_cast<int>(half + 0.5f));  // (2k+1) pixels span the splat width
      const int kc = std::min(cols / 2 - 1, std::min(cap * 4, static_cast<int>(half * r / std::max(rxy, 1e-3f) + 0.5f)));
      ++stats_.points_projected;
      stats_.pixel_writes += static_cast<std::size_t>((2 * kr + 1) * (2 * kc + 1));
      // Columns as at most two contiguous runs (the azimuth wraps only in a full-circle window);
      // the per-pixel update is an integer minimum, which vectorises.
      const Pixel key = make_pixel(r, i);
      int runs[2][2] = {{col - kc, col + kc}, {0, -1}};
      if (v.wrap) {
        if (runs[0][0] < 0) {
          runs[1][0] = runs[0][0] + cols;
          runs[1][1] = cols - 1;
          runs[0][0] = 0;
        } else if (runs[0][1] >= cols) {
          runs[1][0] = 0;
          runs[1][1] = runs[0][1] - cols;
          runs[0][1] = cols - 1;
        }
      } else {
        runs[0][0] = std::max(0, runs[0][0]);
        runs[0][1] = std::min(cols - 1, runs[0][1]);
      }
      for (int rr = std::max(0, row - kr); rr <= std::min(rows - 1, row + kr); ++rr) {
        const std::size_t base = static_cast<std::size_t>(rr) * static_cast<std::size_t>(cols);
        Pixel* z = zbuf_.data() + base;
        for (const auto& run : runs) {
          for (int cc = run[0]; cc <= run[1]; ++cc) z[cc] = std::min(z[cc], key);
        }
      }
    }
  }
}

std::size_t LidarRenderer::render(double t0_s, const std::vector<Pose>& poses, std::vector<LidarPoint>* out) {
  sources_.clear();
  if (poses.size() < 2) return 0;
  stats_ = RenderStats{};
  using clock = std::chrono::steady_clock;
  auto us = [](clock::time_point a) { return std::chrono::duration<double, std::micro>(clock::now() - a).count(); };
  auto t_phase = clock::now();
  stats_.clear_us = 0.0;
  // The z-buffer lives in the mid-scan sensor frame, centred on the mid-scan position, and spans
  // the field of view widened by how far the sensor turns during the scan.
  const Pose mid = interpolate(poses, 0.5);
  double sweep = 0.0;
  for (const auto& p : poses) sweep = std::max(sweep, mid.q_world_sensor.angularDistance(p.q_world_sensor));
  const double margin = sweep + 2.0 * kPi / 180.0;
  const double res = config_.zbuffer_res_deg * kPi / 180.0;
  View v;
  v.res = static_cast<float>(res);
  v.R_buf_world = mid.q_world_sensor.toRotationMatrix().transpose().cast<float>();
  v.centre = mid.p_world_m.cast<float>();
  double el_lo = sensor_.elev_min_rad, el_hi = sensor_.elev_max_rad, az_half = sensor_.fov_h_rad / 2;
  if (sensor_.shape == models::FovShape::kCircular) el_lo = -az_half, el_hi = az_half;
  el_lo = std::max(el_lo - margin, -kPi / 2);
  el_hi = std::min(el_hi + margin, kPi / 2);
  v.wrap = az_half + margin >= kPi;
  v.el_top = static_cast<float>(el_hi);
  v.rows = static_cast<int>(std::ceil((el_hi - el_lo) / res));
  if (v.wrap) {
    v.cols = static_cast<int>(std::ceil(2 * kPi / res));
    v.az0 = static_cast<float>(-kPi);
  } else {
    v.cols = static_cast<int>(std::ceil(2 * (az_half + margin) / res));
    v.az0 = static_cast<float>(-(az_half + margin));
  }
  t_phase = clock::now();
  std::fill_n(zbuf_.begin(), static_cast<std::ptrdiff_t>(v.rows) * v.cols, make_pixel(kNoReturn, 0));
  stats_.clear_us = us(t_phase);
  t_phase = clock::now();
  splat(v);
  stats_.splat_us = us(t_phase);
  t_phase = clock::now();

  pattern_.generate(t0_s, &dirs_, &dts_);
  const double period = 1.0 / sensor_.rate_hz;
  // Pose of the sensor at the ray times, in the buffer frame, tabulated every 0.1 ms (0.05 deg at
  // 8 rad/s): M maps sensor directions to buffer directions, o is the sensor position.
  constexpr double kBlock_s = 1e-4;
  const auto blocks = static_cast<std::size_t>(std::ceil(period / kBlock_s)) + 1;
  block_M_.resize(blocks);
  block_o_.resize(blocks);
  for (std::size_t b = 0; b < blocks; ++b) {
    const Pose p = interpolate(poses, (static_cast<double>(b) + 0.5) * kBlock_s / period);
    block_M_[b] = v.R_buf_world * p.q_world_sensor.toRotationMatrix().cast<float>();
    block_o_[b] = v.R_buf_world * (p.p_world_m.cast<float>() - v.centre);
  }
  const float sigma = config_.noise ? static_cast<float>(sensor_.range_noise_m) : 0.0f;
  const ReturnErrors& re = config_.returns;
  stats_.dropped = stats_.undetected = stats_.dust = 0;
  const float inv_res = 1.0f / v.res;
  const std::size_t n = dirs_.size();
  // First every ray's pixel, then the intersections: the pixels and their surface samples are
  // scattered over memory, so the second pass fetches them a few rays ahead.
  constexpr std::uint32_t kNoPixel = 0xFFFFFFFFu;
  ray_pix_.resize(n);
  ray_dir_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t b = std::min(blocks - 1, static_cast<std::size_t>(static_cast<double>(dts_[k]) / kBlock_s));
    const Eigen::Vector3f db = block_M_[b] * dirs_[k];
    ray_dir_[k] = db;
    ray_pix_[k] = kNoPixel;
    const float rxy = std::sqrt(db.x() * db.x() + db.y() * db.y());
    const float frow = (v.el_top - tasks::fast_atan2f(db.z(), rxy)) * inv_res;
    float fcol = (tasks::fast_atan2f(db.y(), db.x()) - v.az0) * inv_res;
    if (frow < 0.0f || frow >= static_cast<float>(v.rows)) continue;
    if (v.wrap) fcol = fcol < 0.0f ? fcol + static_cast<float>(v.cols) : fcol;
    if (fcol < 0.0f || fcol >= static_cast<float>(v.cols)) continue;
    ray_pix_[k] = static_cast<std::uint32_t>(static_cast<std::size_t>(frow) * static_cast<std::size_t>(v.cols) + static_cast<std::size_t>(fcol));
  }
  stats_.rays = n;
  const std::size_t first = out->size();
  out->resize(first + n);
  sources_.resize(n);
  std::size_t added = 0;
  constexpr std::size_t kAheadPixel = 16, kAheadSurfel = 8;
  for (std::size_t k = 0; k < n; ++k) {
    if (k + kAheadPixel < n && ray_pix_[k + kAheadPixel] != kNoPixel) __builtin_prefetch(&zbuf_[ray_pix_[k + kAheadPixel]]);
    if (k + kAheadSurfel < n && ray_pix_[k + kAheadSurfel] != kNoPixel) __builtin_prefetch(&surfels_[pixel_point(zbuf_[ray_pix_[k + kAheadSurfel]])]);
    const std::uint32_t pix = ray_pix_[k];
    if (errors_ && re.dust > 0.0 && uniform01() < static_cast<float>(re.dust)) {  // airborne particles answer first
      const float t = dts_[k];
      const std::size_t b = std::min(blocks - 1, static_cast<std::size_t>(static_cast<double>(t) / kBlock_s));
      const float r = static_cast<float>(sensor_.range_min_m + uniform01() * (re.dust_range_max_m - sensor_.range_min_m));
      const float hit = pix == kNoPixel ? kNoReturn : pixel_range_m(zbuf_[pix]);
      if (r < hit) {
        const Eigen::Vector3f ps = block_M_[b].transpose() * (r * ray_dir_[k]);
        (*out)[first + added] = {ps.x(), ps.y(), ps.z(), t};
        sources_[added] = Eigen::Vector3f::Constant(std::nanf(""));
        ++added;
        ++stats_.dust;
        continue;
      }
    }
    if (pix == kNoPixel || pixel_range_m(zbuf_[pix]) == kNoReturn) continue;
    const float t = dts_[k];
    const std::size_t b = std::min(blocks - 1, static_cast<std::size_t>(static_cast<double>(t) / kBlock_s));
    const Eigen::Matrix3f& M = block_M_[b];
    const Eigen::Vector3f& db = ray_dir_[k];
    // Intersect the ray from the sensor's position at the ray's own time with the plane of the
    // nearest surface sample in that pixel. The plane stands for the surface only near its
    // sample: where the hit slides farther along the ray than two sample spacings (or 5 % of the
    // range, for thinned far buckets) the ray grazes an edge or a curve, and the sample itself is
    // the return (on the surface, a little off the ray), not a point in the air beyond it.
    const Eigen::Vector3f& o = block_o_[b];
    const Surfel& sf = surfels_[pixel_point(zbuf_[pix])];
    const Eigen::Vector3f q = v.R_buf_world * (sf.p - v.centre);
    const Eigen::Vector3f nq = v.R_buf_world * sf.n;
    const float denom = nq.dot(db);
    Eigen::Vector3f ps;
    const float along = db.dot(q - o);
    const float tp = std::fabs(denom) > 0.03f ? nq.dot(q - o) / denom : -1.0f;
    const float slide_m = std::max(2.0f * static_cast<float>(spacing_m_), 0.05f * along);
    if (tp > 0.0f && std::fabs(tp - along) <= slide_m) {
      ps = M.transpose() * (tp * db);
    } else {
      ps = M.transpose() * (q - o);  // grazing: the sample itself (on the surface, a little off the ray)
    }
    float range = ps.norm();
    if (sigma > 0.0f) {
      // Gaussian range noise from a table of unit normals, indexed by a xorshift generator.
      noise_state_ ^= noise_state_ << 13;
      noise_state_ ^= noise_state_ >> 7;
      noise_state_ ^= noise_state_ << 17;
      const float noisy = range + sigma * gauss_[noise_state_ & (kGaussTable - 1)];
      ps *= noisy / range;
      range = noisy;
    }
    if (errors_) {
      if (re.dropout > 0.0 && uniform01() < static_cast<float>(re.dropout)) {
        ++stats_.dropped;
        continue;
      }
      if (re.range_at_10pct_m > 0.0) {  // too dark or too grazing for this range
        const float cos_inc = std::min(1.0f, std::fabs(denom));
        const float limit = static_cast<float>(re.range_at_10pct_m) * std::sqrt(sf.reflectivity * cos_inc / 0.1f);
        if (range > limit) {
          ++stats_.undetected;
          continue;
        }
      }
      if (re.range_bias_m != 0.0) {
        const float biased = range + static_cast<float>(re.range_bias_m);
        ps *= biased / range;
        range = biased;
      }
    }
    if (range < sensor_.range_min_m || range > config_.range_max_m) continue;
    (*out)[first + added] = {ps.x(), ps.y(), ps.z(), t};
    sources_[added] = sf.p;
    ++added;
  }
  out->resize(first + added);
  sources_.resize(added);
  stats_.returns = added;
  stats_.rays_us = us(t_phase);
  return added;
}

}  // namespace aware::sim
