#include "tools/sim/planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <queue>
#include <sstream>

#include "tools/sim/lidar.hpp"
#include "tools/sim/pilot.hpp"

namespace aware::sim {
namespace {

struct Grid {
  int nx = 0, ny = 0, nz = 0;
  double voxel = 0.3;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::size_t size() const { return static_cast<std::size_t>(nx) * ny * nz; }
  std::size_t idx(int x, int y, int z) const { return (static_cast<std::size_t>(z) * ny + y) * nx + x; }
  bool in(int x, int y, int z) const { return x >= 0 && y >= 0 && z >= 0 && x < nx && y < ny && z < nz; }
  Eigen::Vector3d centre(std::size_t i) const {
    const int x = static_cast<int>(i % nx), y = static_cast<int>((i / nx) % ny), z = static_cast<int>(i / (static_cast<std::size_t>(nx) * ny));
    return origin + voxel * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
  }
  void coords(std::size_t i, int* x, int* y, int* z) const {
    *x = static_cast<int>(i % nx);
    *y = static_cast<int>((i / nx) % ny);
    *z = static_cast<int>(i / (static_cast<std::size_t>(nx) * ny));
  }
};

// Visits the 26 neighbours of voxel i.
template <class F>
void neighbours(const Grid& g, std::size_t i, F&& f) {
  int x, y, z;
  g.coords(i, &x, &y, &z);
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx | dy | dz) == 0 || !g.in(x + dx, y + dy, z + dz)) continue;
        f(g.idx(x + dx, y + dy, z + dz), std::sqrt(static_cast<double>(dx * dx + dy * dy + dz * dz)));
      }
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

bool plan_free_path(const Points& map, const PlannerConfig& cfg, Path* out, PlanReport* report, std::string* error) {
  out->clear();
  if (map.size() < 100) {
    if (error) *error = "map has too few points to plan a path";
    return false;
  }
  // Bounds from robust percentiles: stray points far outside the survey do not blow up the grid.
  Eigen::Vector3d lo, hi;
  for (int a = 0; a < 3; ++a) {
    std::vector<float> c(map.size());
    for (std::size_t i = 0; i < map.size(); ++i) c[i] = map[i][a];
    lo[a] = percentile(c, 0.001) - 1.0;
    hi[a] = percentile(c, 0.999) + 1.0;
  }
  Grid g;
  g.voxel = cfg.voxel_m;
  while (true) {
    const Eigen::Vector3d n = ((hi - lo) / g.voxel).array().ceil();
    if (n.prod() <= cfg.max_voxels) {
      g.nx = static_cast<int>(n.x());
      g.ny = static_cast<int>(n.y());
      g.nz = static_cast<int>(n.z());
      break;
    }
    g.voxel *= 1.25;
  }
  g.origin = lo;
  std::vector<std::uint8_t> occ(g.size(), 0);
  for (const auto& p : map) {
    const Eigen::Vector3d q = (p.cast<double>() - lo) / g.voxel;
    const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y()), z = static_cast<int>(q.z());
    if (g.in(x, y, z)) occ[g.idx(x, y, z)] = 1;
  }
  // An occupied voxel with no occupied neighbour is a stray return, not a wall.
  std::vector<std::uint8_t> wall(g.size(), 0);
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!occ[i]) continue;
    int n = 0;
    neighbours(g, i, [&](std::size_t j, double) { n += occ[j]; });
    wall[i] = n >= 2;
  }
  // Clearance in voxels: each voxel inherits the nearest wall voxel ("seed") of its neighbours,
  // propagated in waves (a vector distance transform, within a voxel of the exact Euclidean one).
  constexpr std::uint32_t kNone = 0xFFFFFFFFu;
  constexpr int kMaxDist = 40;  // voxels; farther than this counts as open
  std::vector<std::uint32_t> seed(g.size(), kNone);
  std::vector<std::size_t> frontier, next;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (wall[i]) {
      seed[i] = static_cast<std::uint32_t>(i);
      frontier.push_back(i);
    }
  }
  auto d2 = [&](std::size_t a, std::size_t b) {
    int ax, ay, az, bx, by, bz;
    g.coords(a, &ax, &ay, &az);
    g.coords(b, &bx, &by, &bz);
    return (ax - bx) * (ax - bx) + (ay - by) * (ay - by) + (az - bz) * (az - bz);
  };
  for (int wave = 0; wave < kMaxDist && !frontier.empty(); ++wave) {
    next.clear();
    for (std::size_t i : frontier)
      neighbours(g, i, [&](std::size_t j, double) {
        if (wall[j]) return;
        const std::uint32_t si = seed[i];
        if (seed[j] == kNone || d2(j, si) < d2(j, seed[j])) {
          if (seed[j] == kNone || next.empty() || next.back() != j) next.push_back(j);
          seed[j] = si;
        }
      });
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    frontier.swap(next);
  }
  std::vector<std::uint8_t> dist(g.size(), 255);
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (seed[i] != kNone) dist[i] = static_cast<std::uint8_t>(std::min(254.0, std::sqrt(static_cast<double>(d2(i, seed[i])))));
  }
  std::vector<std::uint32_t>().swap(seed);
  // Free voxels worth flying: enough clearance, a floor below within max_height, and something above
  // (a ceiling or canopy) so the path stays inside the surveyed space.
  const int need = static_cast<int>(std::ceil(cfg.clearance_m / g.voxel));
  const int floor_span = static_cast<int>(std::ceil(cfg.max_height_m / g.voxel));
  std::vector<std::uint8_t> cand(g.size(), 0);
  std::vector<float> height(g.size(), 0.0f);
  std::size_t free_count = 0;
  for (int y = 0; y < g.ny; ++y)
    for (int x = 0; x < g.nx; ++x) {
      int last_floor = -1, top = -1;
      for (int z = 0; z < g.nz; ++z) {
        if (wall[g.idx(x, y, z)]) top = z;
      }
      for (int z = 0; z < top; ++z) {
        const std::size_t i = g.idx(x, y, z);
        if (wall[i]) {
          last_floor = z;
          continue;
        }
        if (last_floor < 0 || z - last_floor > floor_span || dist[i] < need) continue;
        cand[i] = 1;
        height[i] = static_cast<float>((z - last_floor) * g.voxel);
        ++free_count;
      }
    }
  if (const char* dump = std::getenv("AWARE_PLANNER_DUMP")) {  // debugging aid: free voxels as x y z
    if (std::FILE* f = std::fopen(dump, "w")) {
      for (std::size_t i = 0; i < g.size(); ++i) {
        if (!cand[i]) continue;
        const Eigen::Vector3d c = g.centre(i);
        std::fprintf(f, "%.2f %.2f %.2f %d\n", c.x(), c.y(), c.z(), dist[i]);
      }
      std::fclose(f);
    }
  }
  if (free_count == 0) {
    if (error) *error = "no free space with " + std::to_string(cfg.clearance_m) + " m clearance between floor and ceiling";
    return false;
  }
  // Largest connected free region.
  std::vector<int> label(g.size(), -1);
  int best_label = -1;
  std::size_t best_size = 0, best_seed = 0;
  int labels = 0;
  for (std::size_t s = 0; s < g.size(); ++s) {
    if (!cand[s] || label[s] >= 0) continue;
    std::size_t count = 0;
    frontier.assign(1, s);
    label[s] = labels;
    while (!frontier.empty()) {
      const std::size_t i = frontier.back();
      frontier.pop_back();
      ++count;
      neighbours(g, i, [&](std::size_t j, double) {
        if (cand[j] && label[j] < 0) {
          label[j] = labels;
          frontier.push_back(j);
        }
      });
    }
    if (count > best_size) {
      best_size = count;
      best_label = labels;
      best_seed = s;
    }
    ++labels;
  }
  // Edge cost: length, more near walls and away from the preferred height.
  auto cost = [&](std::size_t j, double len) {
    const double c = std::max(1.0, static_cast<double>(dist[j]) * g.voxel);
    return len * (1.0 + 1.5 / c + 0.5 * std::fabs(height[j] - cfg.fly_height_m));
  };
  std::vector<float> d(g.size());
  std::vector<std::uint32_t> parent(g.size());
  auto dijkstra = [&](std::size_t src, bool weighted) {
    std::fill(d.begin(), d.end(), std::numeric_limits<float>::infinity());
    using Item = std::pair<float, std::size_t>;  // float like d[], so a popped item compares equal
    std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
    d[src] = 0.0f;
    parent[src] = static_cast<std::uint32_t>(src);
    q.push({0.0f, src});
    std::size_t far = src;
    while (!q.empty()) {
      const auto [top_d, top_i] = q.top();  // copied: clang 14 cannot capture structured bindings
      const auto di = top_d;
      const auto i = top_i;
      q.pop();
      if (di > d[i]) continue;
      if (!weighted && di > d[far]) far = i;
      neighbours(g, i, [&](std::size_t j, double len) {
        if (label[j] != best_label) return;
        const auto nd = static_cast<float>(di + (weighted ? cost(j, len) : len));
        if (nd < d[j]) {
          d[j] = nd;
          parent[j] = static_cast<std::uint32_t>(i);
          q.push({nd, j});
        }
      });
    }
    return far;
  };
  const std::size_t a = dijkstra(best_seed, false);
  const std::size_t b = dijkstra(a, false);
  dijkstra(a, true);
  std::vector<Eigen::Vector3d> raw;
  for (std::size_t i = b;; i = parent[i]) {
    raw.push_back(g.centre(i));
    if (i == a) break;
  }
  std::reverse(raw.begin(), raw.end());
  // Smooth (moving average over about 2 m) and resample every metre.
  const int w = std::max(1, static_cast<int>(1.0 / g.voxel));
  std::vector<Eigen::Vector3d> smooth(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    int n = 0;
    for (int k = -w; k <= w; ++k) {
      const auto j = static_cast<std::ptrdiff_t>(i) + k;
      if (j < 0 || j >= static_cast<std::ptrdiff_t>(raw.size())) continue;
      acc += raw[static_cast<std::size_t>(j)];
      ++n;
    }
    smooth[i] = acc / n;
  }
  // Smoothing must not cut corners into the walls: where it loses clearance, keep the grid path.
  const NearestIndex index(map, 0.5);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const double keep = std::min(cfg.clearance_m, index.nearest(raw[i], 3.0));
    if (index.nearest(smooth[i], 3.0) < keep) smooth[i] = raw[i];
  }
  // The grid ignores stray returns (an occupied voxel without occupied neighbours) but a path file
  // must clear every map point (check_path): step each point away from any closer than that.
  const double clear_m = kPathClearance_m + 0.07;
  for (auto& p : smooth) {
    for (int it = 0; it < 10; ++it) {
      Eigen::Vector3d q;
      const double c = index.nearest(p, clear_m, &q);
      if (c >= clear_m) break;
      const Eigen::Vector3d away = p - q;
      if (away.norm() < 1e-6) break;
      p += away.normalized() * (clear_m - c + 0.01);
    }
  }
  // Resample about every metre; a chord that would pass closer to the map than a path file may
  // (check_path) keeps the dense point before it as a waypoint instead.
  auto chord_clear = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const Eigen::Vector3d d = b - a;
    const int steps = std::max(1, static_cast<int>(std::ceil(d.norm() / 0.05)));
    for (int k = 0; k <= steps; ++k) {
      if (index.nearest(a + d * (static_cast<double>(k) / steps), kPathClearance_m + 0.05) < kPathClearance_m + 0.05) return false;
    }
    return true;
  };
  out->push_back(smooth.front());
  double carry = 0.0;
  for (std::size_t i = 1; i < smooth.size(); ++i) {
    if (!chord_clear(out->back(), smooth[i]) && (out->back() - smooth[i - 1]).norm() > 1e-9) {
      out->push_back(smooth[i - 1]);
      carry = (smooth[i] - smooth[i - 1]).norm();
    } else {
      carry += (smooth[i] - smooth[i - 1]).norm();
    }
    if (carry >= 1.0) {
      out->push_back(smooth[i]);
      carry = 0.0;
    }
  }
  if ((out->back() - smooth.back()).norm() > 1e-9) out->push_back(smooth.back());
  if (report) {
    report->length_m = path_length(*out);
    report->free_voxels = free_count;
    report->region_voxels = best_size;
    report->voxel_m = g.voxel;
    double mc = 1e9;
    for (const auto& p : *out) mc = std::min(mc, index.nearest(p, 5.0));
    report->min_clearance_m = mc;
  }
  if (path_length(*out) < 5.0) {
    if (error) *error = "the largest free region is too small for a path (" + std::to_string(path_length(*out)) + " m)";
    out->clear();
    return false;
  }
  return true;
}

bool load_path_file(const std::string& file, Path* out, std::string* error, std::vector<int>* lines) {
  out->clear();
  if (lines) lines->clear();
  std::ifstream in(file);
  if (!in) {
    if (error) *error = file + ": cannot open path file";
    return false;
  }
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    for (char& c : line) {
      if (c == ',') c = ' ';
    }
    std::istringstream ls(line);
    std::string first;
    if (!(ls >> first) || first[0] == '#') continue;
    std::istringstream all(line);
    double x, y, z;
    std::string extra;
    if (!(all >> x >> y >> z) || (all >> extra) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      if (error) *error = file + ":" + std::to_string(n) + ": expected three finite numbers 'x y z'";
      out->clear();
      return false;
    }
    out->emplace_back(x, y, z);
    if (lines) lines->push_back(n);
  }
  if (out->size() < 2) {
    if (error) *error = file + ": a path needs at least two points";
    out->clear();
    return false;
  }
  return true;
}

bool check_path(const Points& map, const Path& path, const std::vector<int>& lines, const std::string& file,
                std::string* error) {
  if (map.empty() || path.empty()) return true;
  Eigen::Vector3f lo = map[0], hi = map[0];
  for (const auto& p : map) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const auto line = [&](std::size_t i) { return i < lines.size() ? lines[i] : static_cast<int>(i) + 1; };
  const Eigen::Vector3d m(kPathBoundsMargin_m, kPathBoundsMargin_m, kPathBoundsMargin_m);
  const Eigen::Vector3d lo_d = lo.cast<double>() - m, hi_d = hi.cast<double>() + m;
  char b[320];
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector3d& p = path[i];
    if ((p.array() < lo_d.array()).any() || (p.array() > hi_d.array()).any()) {
      std::snprintf(b, sizeof b, "%s:%d: path point (%.2f, %.2f, %.2f) is outside the map (%.1f..%.1f, %.1f..%.1f, %.1f..%.1f m)",
                    file.c_str(), line(i), p.x(), p.y(), p.z(), lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z());
      if (error) *error = b;
      return false;
    }
  }
  const NearestIndex index(map, 0.5);
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const Eigen::Vector3d a = path[i], d = path[i + 1] - a;
    const int steps = std::max(1, static_cast<int>(std::ceil(d.norm() / 0.1)));
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector3d p = a + d * (static_cast<double>(k) / steps);
      const double c = index.nearest(p, kPathClearance_m);
      if (c < kPathClearance_m) {
        std::snprintf(b, sizeof b,
                      "%s:%d-%d: the path passes %.2f m from the map at (%.2f, %.2f, %.2f), through or against a "
                      "surface (the vehicle needs %.2f m)",
                      file.c_str(), line(i), line(i + 1), c, p.x(), p.y(), p.z(), kPathClearance_m);
        if (error) *error = b;
        return false;
      }
    }
  }
  return true;
}

bool open_scene(const std::string& spec, const SceneOptions& options, const std::string& path_file, Scene* out,
                std::string* error, PlanReport* report) {
  std::vector<int> lines;
  if (spec.rfind("map:", 0) != 0) {
    if (!make_scene(spec, options, out, error)) return false;
    if (!path_file.empty() && (!load_path_file(path_file, &out->path, error, &lines) ||
                               !check_path(out->points, out->path, lines, path_file, error))) {
      return false;
    }
    out->path_length_m = path_length(out->path);
    return true;
  }
  *out = Scene{};
  out->name = spec;
  MapCloud cloud;
  if (!load_map(spec.substr(4), &cloud, error)) return false;
  if (cloud.dropped_nonfinite + cloud.dropped_far > 0) {  // reported, never dropped silently
    std::fprintf(stderr, "%s: %zu points loaded; skipped %zu non-finite and %zu beyond 1e6 m\n", spec.c_str() + 4,
                 cloud.points.size(), cloud.dropped_nonfinite, cloud.dropped_far);
  }
  out->points = std::move(cloud.points);
  out->point_spacing_m = estimate_spacing_m(out->points);
  out->normals = estimate_normals(out->points, 3.0 * out->point_spacing_m);
  if (!path_file.empty()) {
    if (!load_path_file(path_file, &out->path, error, &lines)) return false;
    if (!check_path(out->points, out->path, lines, path_file, error)) return false;
  } else {
    std::string why;
    if (!plan_free_path(out->points, PlannerConfig{}, &out->path, report, &why)) {
      if (error) *error = spec.substr(4) + ": " + why;
      return false;
    }
  }
  if (options.length_m > 0.0) {  // keep the first length_m metres
    Path trimmed{out->path.front()};
    double acc = 0.0;
    for (std::size_t i = 1; i < out->path.size() && acc < options.length_m; ++i) {
      acc += (out->path[i] - out->path[i - 1]).norm();
      trimmed.push_back(out->path[i]);
    }
    out->path = trimmed;
  }
  out->path_length_m = path_length(out->path);
  return true;
}

}  // namespace aware::sim
