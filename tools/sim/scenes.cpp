#include "tools/sim/scenes.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

namespace aware::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
using V3 = Eigen::Vector3d;

struct Family {
  const char* name;
  const char* description;
  double length_m;  // default expert path length: the paper's (Table "scenarios") where it has one
  bool in_paper;
};

const Family kFamilies[] = {
    {"spine", "structured: linear corridor with repetitive vertical columns", 952.0, true},
    {"subway", "structured: large indoor hall, repetitive pillars and ribs", 344.0, true},
    {"building", "structured: two levels of rooms and partition walls, an atrium between them", 690.0, true},
    {"tunnel-long", "degraded: featureless horseshoe tunnel, kilometres long, rare features", 2314.0, true},
    {"tunnel", "degraded: shorter road tunnel, linear structure (cable trays, lights)", 378.0, true},
    {"lava-tube", "unstructured: irregular curving tube, constrictions and boulders", 292.0, true},
    {"forest", "unstructured: trunks, canopy and shrubs over uneven ground", 1153.0, true},
    {"karst-cave", "unstructured: branching passages, chambers, uneven floor", 607.0, true},
    // Not in the paper: the narrow vertical passages its level sensor cannot look along.
    {"shaft", "vertical: a steep or vertical shaft 3-5 m across, rough walls, side pockets; climb and descend", 70.0,
     false},
    {"adit", "test: a straight smooth adit closed behind the start, open ahead past the sensor's range", 200.0, false},
};

// Smooth seeded value noise in [-1, 1] (cosine-interpolated lattice values).
class Noise {
 public:
  explicit Noise(std::uint64_t seed) : seed_(seed) {}
  double at(double x) const {
    const double f = std::floor(x);
    const double t = 0.5 - 0.5 * std::cos((x - f) * kPi);
    const auto i = static_cast<std::int64_t>(f);
    return lattice(i, 0) * (1 - t) + lattice(i + 1, 0) * t;
  }
  double at(double x, double y) const {
    const double fx = std::floor(x), fy = std::floor(y);
    const double tx = 0.5 - 0.5 * std::cos((x - fx) * kPi), ty = 0.5 - 0.5 * std::cos((y - fy) * kPi);
    const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
    const double a = lattice(i, j) * (1 - tx) + lattice(i + 1, j) * tx;
    const double b = lattice(i, j + 1) * (1 - tx) + lattice(i + 1, j + 1) * tx;
    return a * (1 - ty) + b * ty;
  }

 private:
  double lattice(std::int64_t i, std::int64_t j) const {
    std::uint64_t h = seed_ ^ (static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull) ^
                      (static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full);
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= h >> 33;
    return static_cast<double>(h >> 11) / static_cast<double>(1ull << 53) * 2.0 - 1.0;
  }
  std::uint64_t seed_;
};

// Surface sampler: jittered grids so the renderer's z-buffer sees no aliasing pattern.
class Builder {
 public:
  Builder(std::uint64_t seed, double step, Points* out, Points* normals)
      : rng_(seed), step_(step), out_(out), normals_(normals) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  std::mt19937_64& rng() { return rng_; }
  double step() const { return step_; }

  // Every sample carries its surface normal (the renderer intersects rays with the local plane).
  void add(const V3& p, const V3& n) {
    out_->emplace_back(p.cast<float>());
    normals_->emplace_back(n.normalized().cast<float>());
  }
  void jittered(const V3& p, const V3& u, const V3& v) {
    add(p + u * uniform(-0.35, 0.35) * step_ + v * uniform(-0.35, 0.35) * step_, u.cross(v));
  }
  // Rectangle o + s a + t b, s, t in [0, 1]; `keep` may cut holes (doors).
  void rect(const V3& o, const V3& a, const V3& b, const std::function<bool(const V3&)>& keep = nullptr,
            double step_scale = 1.0) {
    const double st = step_ * step_scale;
    const int na = std::max(1, static_cast<int>(std::ceil(a.norm() / st)));
    const int nb = std::max(1, static_cast<int>(std::ceil(b.norm() / st)));
    const V3 ua = a.normalized(), ub = b.normalized();
    for (int i = 0; i <= na; ++i)
      for (int j = 0; j <= nb; ++j) {
        const V3 p = o + a * (static_cast<double>(i) / na) + b * (static_cast<double>(j) / nb);
        if (keep && !keep(p)) continue;
        jittered(p, ua, ub);
      }
  }
  void box(const V3& lo, const V3& hi) {
    const V3 d = hi - lo;
    const V3 ex(d.x(), 0, 0), ey(0, d.y(), 0), ez(0, 0, d.z());
    rect(lo, ex, ey);
    rect(lo + ez, ex, ey);
    rect(lo, ex, ez);
    rect(lo + ey, ex, ez);
    rect(lo, ey, ez);
    rect(lo + ex, ey, ez);
  }
  // Vertical cylinder (trunk, pillar), optionally leaning by (lean_x, lean_y) per metre of height.
  void cylinder(const V3& base, double height, double radius, double lean_x = 0.0, double lean_y = 0.0) {
    const int nth = std::max(6, static_cast<int>(std::ceil(2 * kPi * radius / step_)));
    const int nz = std::max(1, static_cast<int>(std::ceil(height / step_)));
    for (int k = 0; k <= nz; ++k) {
      const double h = height * k / nz;
      const V3 c = base + V3(lean_x * h, lean_y * h, h);
      for (int i = 0; i < nth; ++i) {
        const double th = 2 * kPi * (i + uniform(-0.3, 0.3)) / nth;
        add(c + V3(radius * std::cos(th), radius * std::sin(th), uniform(-0.3, 0.3) * step_), V3(std::cos(th), std::sin(th), 0.0));
      }
    }
  }
  // Ellipsoid surface; `density` < 1 thins it (foliage lets the beams through in places).
  void ellipsoid(const V3& c, const V3& r, double density = 1.0) {
    const double rmax = r.maxCoeff();
    const int nphi = std::max(4, static_cast<int>(std::ceil(kPi * rmax / step_)));
    for (int i = 0; i <= nphi; ++i) {
      const double phi = kPi * i / nphi - kPi / 2;
      const double ring = std::cos(phi) * rmax;
      const int nth = std::max(1, static_cast<int>(std::ceil(2 * kPi * ring / step_)));
      for (int j = 0; j < nth; ++j) {
        if (density < 1.0 && uniform(0, 1) > density) continue;
        const double th = 2 * kPi * (j + uniform(-0.3, 0.3)) / nth;
        const V3 e(std::cos(phi) * std::cos(th), std::cos(phi) * std::sin(th), std::sin(phi));
        add(c + V3(r.x() * e.x(), r.y() * e.y(), r.z() * e.z()), V3(e.x() / r.x(), e.y() / r.y(), e.z() / r.z()));
      }
    }
  }

 private:
  std::mt19937_64 rng_;
  double step_;
  Points* out_;
  Points* normals_;
};

// A tube around a centreline in the straight frame: radius(s, theta) and a flat(ish) floor at
// floor(s) below which the wall is projected onto the floor (horseshoe tunnels, cave floors).
struct Tube {
  Path centre;  // sampled every `step`
  std::function<double(std::size_t, double)> radius;
  std::function<double(std::size_t, const V3&)> floor_z;  // absolute floor height at ring i, point p
  std::function<bool(const V3&)> keep;                     // cuts holes (branch openings)
};

void add_tube(Builder* b, const Tube& tube) {
  const double step = b->step();
  for (std::size_t i = 0; i < tube.centre.size(); ++i) {
    const V3& c = tube.centre[i];
    const V3 t = (tube.centre[std::min(i + 1, tube.centre.size() - 1)] - tube.centre[i > 0 ? i - 1 : 0]).normalized();
    V3 n = V3::UnitZ().cross(t);
    if (n.norm() < 1e-6) n = V3::UnitY();
    n.normalize();
    const V3 up = t.cross(n);
    double th = b->uniform(0.0, 0.1);
    while (th < 2 * kPi) {
      const double r = tube.radius(i, th);
      const V3 dir = std::cos(th) * n + std::sin(th) * up;
      V3 p = c + r * dir;
      V3 normal = dir;
      double rho = r;
      if (tube.floor_z) {
        const double fz = tube.floor_z(i, p);
        if (p.z() < fz && dir.z() < -1e-3) {
          const double k = (fz - c.z()) / dir.z();
          p = c + k * dir;
          p.z() = tube.floor_z(i, p);
          rho = k;
          normal = V3::UnitZ();
        }
      }
      if (!tube.keep || tube.keep(p)) {
        const V3 u = normal.cross(t).normalized(), v = normal.cross(u);
        b->jittered(p, u, v);
      }
      th += step / std::max(rho, 0.3);
    }
  }
}

// Planar bend of the straight frame (x along the path, y left, z up): heading from a smooth random
// curvature, plus a vertical offset. Maps sections to sections, so walls stay walls.
class Warp {
 public:
  Warp(double length, double max_curvature, double curvature_scale_m, double z_amplitude, double z_scale_m,
       std::uint64_t seed) {
    const Noise kappa(seed * 7 + 1), zn(seed * 13 + 5);
    const int n = static_cast<int>(std::ceil((length + 200.0) / kDx)) + 2;
    table_.resize(static_cast<std::size_t>(n));
    double heading = 0.0, x = 0.0, y = 0.0;
    for (int i = 0; i < n; ++i) {
      const double s = (i - kPad) * kDx;
      table_[static_cast<std::size_t>(i)] = {x, y, heading, z_amplitude * zn.at(s / std::max(z_scale_m, 1.0))};
      heading += max_curvature * kappa.at(s / std::max(curvature_scale_m, 1.0)) * kDx;
      x += std::cos(heading) * kDx;
      y += std::sin(heading) * kDx;
    }
    // Re-centre so that straight-frame x = 0 maps to the origin.
    const Entry o = table_[kPad];
    for (auto& e : table_) {
      e.x -= o.x;
      e.y -= o.y;
    }
  }
  // Heading of the bent frame at straight-frame x (normals turn with it).
  double heading(double x) const {
    const double fi = std::clamp(x / kDx + kPad, 0.0, static_cast<double>(table_.size() - 2));
    const auto i = static_cast<std::size_t>(fi);
    const double t = fi - static_cast<double>(i);
    return table_[i].heading + (table_[i + 1].heading - table_[i].heading) * t;
  }
  V3 operator()(const V3& p) const {
    const double fi = std::clamp(p.x() / kDx + kPad, 0.0, static_cast<double>(table_.size() - 2));
    const auto i = static_cast<std::size_t>(fi);
    const double t = fi - static_cast<double>(i);
    const Entry& a = table_[i];
    const Entry& b = table_[i + 1];
    const double x = a.x + (b.x - a.x) * t, y = a.y + (b.y - a.y) * t;
    const double h = a.heading + (b.heading - a.heading) * t, z = a.z + (b.z - a.z) * t;
    return {x - std::sin(h) * p.y(), y + std::cos(h) * p.y(), p.z() + z};
  }

 private:
  struct Entry {
    double x, y, heading, z;
  };
  static constexpr double kDx = 0.5;
  static constexpr int kPad = 200;  // 100 m before x = 0
  std::vector<Entry> table_;
};

void warp_all(const Warp& w, Scene* s) {
  for (std::size_t i = 0; i < s->points.size(); ++i) {
    const double h = w.heading(s->points[i].x());
    const Eigen::Vector3f n = s->normals[i];
    s->normals[i] = Eigen::Vector3f(static_cast<float>(std::cos(h) * n.x() - std::sin(h) * n.y()),
                                    static_cast<float>(std::sin(h) * n.x() + std::cos(h) * n.y()), n.z());
    s->points[i] = w(s->points[i].cast<double>()).cast<float>();
  }
  for (auto& p : s->path) p = w(p);
}

// Straight-frame path helper: x from x0 to x1 every metre with lateral and vertical profiles.
Path straight_path(double x0, double x1, const std::function<double(double)>& y, const std::function<double(double)>& z) {
  Path p;
  const int n = std::max(1, static_cast<int>(std::ceil(std::fabs(x1 - x0))));
  for (int i = 0; i <= n; ++i) {
    const double x = x0 + (x1 - x0) * i / n;
    p.emplace_back(x, y(x), z(x));
  }
  return p;
}

// ---- the eight families (straight frame, then warped where the family bends) ----

void make_spine(Scene* s, Builder* b, double L, std::uint64_t seed) {
  const double w = 5.0, h = 3.5, x0 = -5.0, x1 = L + 5.0;
  b->rect({x0, -w / 2, 0}, {x1 - x0, 0, 0}, {0, w, 0});
  b->rect({x0, -w / 2, h}, {x1 - x0, 0, 0}, {0, w, 0});
  b->rect({x0, -w / 2, 0}, {x1 - x0, 0, 0}, {0, 0, h});
  b->rect({x0, w / 2, 0}, {x1 - x0, 0, 0}, {0, 0, h});
  b->rect({x0, -w / 2, 0}, {0, w, 0}, {0, 0, h});
  b->rect({x1, -w / 2, 0}, {0, w, 0}, {0, 0, h});
  for (double x = x0 + 2.5; x < x1; x += 5.0) {  // columns on both walls and a beam across: the repetition
    b->box({x - 0.25, -w / 2, 0}, {x + 0.25, -w / 2 + 0.4, h});
    b->box({x - 0.25, w / 2 - 0.4, 0}, {x + 0.25, w / 2, h});
    b->box({x - 0.2, -w / 2, h - 0.4}, {x + 0.2, w / 2, h});
  }
  s->path = straight_path(0, L, [](double) { return 0.0; }, [](double) { return 1.5; });
  warp_all(Warp(L, 1.0 / 80.0, 60.0, 0.0, 1.0, seed), s);
}

void make_subway(Scene* s, Builder* b, double L, std::uint64_t seed) {
  const double w = 22.0, h = 7.0, x0 = -8.0, x1 = L + 8.0;
  b->rect({x0, -w / 2, 0}, {x1 - x0, 0, 0}, {0, w, 0}, nullptr, 1.3);
  b->rect({x0, -w / 2, h}, {x1 - x0, 0, 0}, {0, w, 0}, nullptr, 1.3);
  b->rect({x0, -w / 2, 0}, {x1 - x0, 0, 0}, {0, 0, h}, nullptr, 1.3);
  b->rect({x0, w / 2, 0}, {x1 - x0, 0, 0}, {0, 0, h}, nullptr, 1.3);
  b->rect({x0, -w / 2, 0}, {0, w, 0}, {0, 0, h});
  b->rect({x1, -w / 2, 0}, {0, w, 0}, {0, 0, h});
  b->box({x0, 7.5, 0}, {x1, w / 2, 1.1});  // platform along one side
  for (double x = x0 + 4.0; x < x1; x += 8.0) {
    b->cylinder({x, -5.0, 0}, h, 0.4);
    b->cylinder({x, 5.0, 0}, h, 0.4);
  }
  for (double x = x0 + 2.0; x < x1; x += 4.0) b->box({x - 0.15, -w / 2, h - 0.6}, {x + 0.15, w / 2, h});
  s->path = straight_path(0, L, [](double x) { return 2.5 * std::sin(2 * kPi * x / 60.0); },
                          [](double) { return 2.0; });
  warp_all(Warp(L, 1.0 / 150.0, 80.0, 0.0, 1.0, seed), s);
}

void make_building(Scene* s, Builder* b, double L, std::uint64_t seed) {
  // Two storeys (floors at 0 and 4 m) along x; a corridor (|y| < 1.5) between rooms 6 m deep; the
  // path runs out on the lower floor, climbs in the atrium at the far end and comes back above.
  const double atrium = 8.0, storey = 4.0, slab = 0.3, cw = 1.5, room = 6.0, top = 2 * storey;
  const double len = std::max(10.0, (L - atrium - storey) / 2.0), x1 = len + atrium;  // out, up, back: L
  const Noise n(seed);
  b->rect({-3, -cw - room, 0}, {x1 + 3, 0, 0}, {0, 2 * (cw + room), 0}, nullptr, 1.2);
  b->rect({-3, -cw - room, top}, {x1 + 3, 0, 0}, {0, 2 * (cw + room), 0}, nullptr, 1.2);
  for (int side : {-1, 1}) b->rect({-3, side * (cw + room), 0}, {x1 + 3, 0, 0}, {0, 0, top}, nullptr, 1.2);
  b->rect({-3, -cw - room, 0}, {0, 2 * (cw + room), 0}, {0, 0, top});
  b->rect({x1, -cw - room, 0}, {0, 2 * (cw + room), 0}, {0, 0, top});
  // Intermediate slab (both faces) except over the atrium.
  for (double z : {storey, storey + slab}) b->rect({-3, -cw - room, z}, {len + 3, 0, 0}, {0, 2 * (cw + room), 0}, nullptr, 1.2);
  for (int level = 0; level < 2; ++level) {
    const double z0 = level == 0 ? 0.0 : storey + slab, zh = level == 0 ? storey : top;
    for (int side : {-1, 1}) {
      double x = 0.0;
      int k = 0;
      while (x < len) {
        const double wroom = 4.0 + 2.0 * (0.5 + 0.5 * n.at(k * 1.7 + level * 31.0 + side * 7.0));
        const double door = x + 0.8 + (wroom - 2.6) * (0.5 + 0.5 * n.at(k * 2.3 + level * 11.0 + side));
        const double xe = std::min(x + wroom, len);
        // Corridor wall with a 1 m door, and the partition wall at the room's far end.
        b->rect({x, side * cw, z0}, {xe - x, 0, 0}, {0, 0, zh - z0},
                [&](const V3& p) { return !(p.x() > door && p.x() < door + 1.0 && p.z() < z0 + 2.1); });
        b->rect({xe, side * cw, z0}, {0, side * room, 0}, {0, 0, zh - z0});
        if (n.at(k * 3.1 + level * 5.0 + side * 3.0) > 0.0) {  // furniture in some rooms
          const double fx = x + 1.0, fy = side * (cw + room - 1.5);
          b->box({fx, std::min(fy, fy + side * 1.0), z0}, {fx + 1.6, std::max(fy, fy + side * 1.0), z0 + 0.8});
        }
        x = xe;
        ++k;
      }
    }
  }
  Path p = straight_path(0, len + atrium / 2, [](double) { return 0.0; }, [](double) { return 1.5; });
  for (int i = 1; i <= 4; ++i) p.emplace_back(len + atrium / 2, 0.0, 1.5 + storey * i / 4.0);
  const Path back = straight_path(len + atrium / 2, 0, [](double) { return 0.0; }, [storey](double) { return 1.5 + storey; });
  p.insert(p.end(), back.begin() + 1, back.end());
  s->path = p;
}

// A straight, smooth horseshoe tube along x from x0 to x1 (radius r about z = zc, a flat floor at
// z = 0), closed by a wall at x0.
void add_horseshoe(Builder* b, double r, double zc, double x0, double x1) {
  Tube t;
  for (double x = x0; x <= x1; x += b->step()) t.centre.emplace_back(x, 0.0, zc);
  t.radius = [r](std::size_t, double) { return r; };
  t.floor_z = [](std::size_t, const V3&) { return 0.0; };
  add_tube(b, t);
  b->rect({x0, -r, 0}, {0, 2 * r, 0}, {0, 0, zc + r});
}

void make_tunnel(Scene* s, Builder* b, double L, std::uint64_t seed, bool long_tunnel) {
  // The tube runs on past both ends of the path beyond the renderer's range, so no end wall gives
  // away the position along the axis.
  const double r = long_tunnel ? 4.0 : 4.5, zc = 1.5, x0 = -130.0, x1 = L + 130.0;
  add_horseshoe(b, r, zc, x0, x1);
  b->rect({x1, -r, 0}, {0, 2 * r, 0}, {0, 0, zc + r});
  std::mt19937_64 rng(seed * 31 + 7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double wall_y = std::sqrt(r * r - zc * zc);
  if (long_tunnel) {
    // Rare features: a niche frame, a pipe run or a parked cart every 150 to 300 m.
    for (double x = 150.0 + 100.0 * u(rng); x < L; x += 150.0 + 150.0 * u(rng)) {
      const int kind = static_cast<int>(u(rng) * 3);
      const double side = u(rng) < 0.5 ? -1.0 : 1.0;
      if (kind == 0) b->box({x, side * (wall_y - 0.6) - 0.3, 0}, {x + 2.0, side * (wall_y - 0.6) + 0.3, 2.2});
      else if (kind == 1) b->box({x, side * (wall_y - 0.9) - 0.15, 1.8}, {x + 12.0, side * (wall_y - 0.9) + 0.15, 2.1});
      else b->box({x, side * 1.8 - 0.6, 0}, {x + 2.5, side * 1.8 + 0.6, 1.4});
    }
  } else {
    // Linear structure: cable trays along both walls, lights every 10 m, niches every ~40 m.
    for (double side : {-1.0, 1.0}) b->box({x0, side * (wall_y - 0.3) - 0.2, 2.3}, {x1, side * (wall_y - 0.3) + 0.2, 2.45});
    for (double x = 5.0; x < x1; x += 10.0) b->box({x, -0.3, zc + r - 0.35}, {x + 1.2, 0.3, zc + r - 0.15});
    for (double x = 20.0 + 20.0 * u(rng); x < L; x += 30.0 + 20.0 * u(rng)) {
      const double side = u(rng) < 0.5 ? -1.0 : 1.0;
      b->box({x, side * (wall_y - 0.5) - 0.4, 0}, {x + 1.5, side * (wall_y - 0.5) + 0.4, 2.0});
    }
  }
  s->path = straight_path(0, L, [](double) { return 0.0; }, [](double) { return 2.0; });
  // The long tunnel is nearly straight and level (its walls say nothing about the position along
  // it); the shorter one bends gently.
  warp_all(Warp(L, long_tunnel ? 1.0 / 4000.0 : 1.0 / 200.0, 300.0, long_tunnel ? 0.2 : 0.5, 400.0, seed), s);
}

// Irregular tube passage used by the lava tube and the cave: radius varies around and along.
Tube cave_tube(const Path& centre, double step, double r0, double variation, const Noise& n, double floor_drop,
               const Noise& floor_noise) {
  Tube t;
  t.centre = centre;
  t.radius = [step, r0, variation, n](std::size_t i, double th) {
    const double s = static_cast<double>(i) * step;
    const double constriction = 1.0 - 0.25 * std::max(0.0, n.at(s / 37.0 + 100.0));
    return r0 * constriction * (1.0 + variation * n.at(s / 6.0, th * 1.3) + 0.5 * variation * n.at(s / 2.0, th * 3.0));
  };
  t.floor_z = [centre, floor_drop, floor_noise](std::size_t i, const V3& p) {
    return centre[i].z() - floor_drop + 0.35 * floor_noise.at(p.x() / 3.0, p.y() / 3.0);
  };
  return t;
}

void make_lava_tube(Scene* s, Builder* b, double L, std::uint64_t seed) {
  const Noise n(seed * 3 + 1), fn(seed * 5 + 2);
  Path centre;
  for (double x = -6.0; x <= L + 6.0; x += b->step()) centre.emplace_back(x, 0.0, 0.0);
  const Tube t = cave_tube(centre, b->step(), 4.0, 0.22, n, 2.2, fn);
  add_tube(b, t);
  std::mt19937_64 rng(seed * 17 + 3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (double x = 3.0; x < L; x += 4.0 + 8.0 * u(rng)) {  // boulders on the floor, off the flight line
    const double side = u(rng) < 0.5 ? -1.0 : 1.0, y = side * (1.6 + 0.8 * u(rng)), r = 0.4 + 0.6 * u(rng);
    b->ellipsoid({x, y, -2.2 + r * 0.3}, {r * 1.3, r, r * 0.7});
  }
  s->path = straight_path(0, L, [](double) { return 0.0; }, [](double) { return -0.5; });
  warp_all(Warp(L, 1.0 / 25.0, 25.0, 3.0, 60.0, seed), s);
}

void make_karst(Scene* s, Builder* b, double L, std::uint64_t seed) {
  const Noise n(seed * 3 + 11), fn(seed * 5 + 12);
  std::mt19937_64 rng(seed * 19 + 5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Side branches leave the main passage at random stations and angles and end blind.
  struct Branch {
    V3 origin, dir;
    double length, radius;
  };
  std::vector<Branch> branches;
  for (double x = 15.0 + 20.0 * u(rng); x < L - 10.0; x += 30.0 + 40.0 * u(rng)) {
    const double side = u(rng) < 0.5 ? -1.0 : 1.0, ang = (40.0 + 40.0 * u(rng)) * kPi / 180.0;
    branches.push_back({V3(x, 0, 0), V3(std::cos(ang), side * std::sin(ang), 0.1 * (u(rng) - 0.5)).normalized(),
                        15.0 + 20.0 * u(rng), 1.8 + 1.2 * u(rng)});
  }
  const double r_main = 3.5;
  auto inside_branch = [&](const V3& p) {
    for (const auto& br : branches) {
      const double along = (p - br.origin).dot(br.dir);
      if (along < 0 || along > br.length) continue;
      if ((p - br.origin - along * br.dir).norm() < br.radius * 0.9) return true;
    }
    return false;
  };
  Path centre;
  for (double x = -6.0; x <= L + 6.0; x += b->step()) centre.emplace_back(x, 0.0, 0.0);
  Tube main = cave_tube(centre, b->step(), r_main, 0.25, n, 2.0, fn);
  const auto base_radius = main.radius;
  const double step = b->step();
  main.radius = [base_radius, step](std::size_t i, double th) {  // chambers: the passage opens up now and then
    const double arc = static_cast<double>(i) * step;
    return base_radius(i, th) * (1.0 + 0.9 * std::max(0.0, std::sin(2 * kPi * arc / 90.0) - 0.6) / 0.4);
  };
  main.keep = [&](const V3& p) { return !inside_branch(p); };
  add_tube(b, main);
  for (const auto& br : branches) {
    Tube t;
    for (double a = 0.0; a <= br.length; a += b->step()) t.centre.push_back(br.origin + a * br.dir);
    const Noise bn(seed + static_cast<std::uint64_t>(br.origin.x() * 10));
    const double rb = br.radius;
    t.radius = [bn, rb, step](std::size_t i, double th) { return rb * (1.0 + 0.2 * bn.at(i * step / 4.0, th * 1.5)); };
    t.keep = [r_main](const V3& p) { return std::hypot(p.y(), p.z()) > r_main * 0.9; };
    add_tube(b, t);
    b->ellipsoid(br.origin + br.length * br.dir, V3(0.5, br.radius, br.radius));  // blind end
  }
  s->path = straight_path(0, L, [](double) { return 0.0; }, [](double) { return -0.3; });
  warp_all(Warp(L, 1.0 / 35.0, 30.0, 2.0, 50.0, seed), s);
}

void make_forest(Scene* s, Builder* b, double L, std::uint64_t seed) {
  const Noise g1(seed * 3 + 21), g2(seed * 5 + 22), pathn(seed * 7 + 23);
  auto ground = [&](double x, double y) { return 1.2 * g1.at(x / 18.0, y / 18.0) + 0.25 * g2.at(x / 3.0, y / 3.0); };
  auto path_y = [&](double x) { return 5.0 * std::sin(2 * kPi * x / 90.0) + 2.0 * pathn.at(x / 25.0); };
  const double half = 20.0, x0 = -10.0, x1 = L + 10.0, st = b->step() * 1.3;
  for (double x = x0; x <= x1; x += st)
    for (double y = -half; y <= half; y += st) {
      const double jx = x + b->uniform(-0.35, 0.35) * st, jy = y + b->uniform(-0.35, 0.35) * st;
      const double gx = (ground(jx + 0.05, jy) - ground(jx - 0.05, jy)) / 0.1;
      const double gy = (ground(jx, jy + 0.05) - ground(jx, jy - 0.05)) / 0.1;
      b->add({jx, jy, ground(jx, jy)}, V3(-gx, -gy, 1.0));
    }
  std::mt19937_64 rng(seed * 29 + 9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double area = (x1 - x0) * 2 * half;
  const int trunks = static_cast<int>(area * 0.05);
  for (int k = 0; k < trunks; ++k) {
    const double x = x0 + (x1 - x0) * u(rng), y = -half + 2 * half * u(rng);
    const double r = 0.1 + 0.25 * u(rng), h = 8.0 + 7.0 * u(rng);
    if (std::fabs(y - path_y(x)) < 1.8 + r) continue;  // the trail stays clear
    const double lx = 0.05 * (u(rng) - 0.5), ly = 0.05 * (u(rng) - 0.5);
    b->cylinder({x, y, ground(x, y) - 0.2}, h, r, lx, ly);
    const double cr = 1.5 + 1.5 * u(rng);
    b->ellipsoid({x + lx * h, y + ly * h, ground(x, y) + h}, {cr, cr, cr * 0.6}, 0.35);
    if (u(rng) < 0.3) {  // shrub
      const double sx = x + 1.5 * (u(rng) - 0.5), sy = y + 1.5 * (u(rng) - 0.5);
      if (std::fabs(sy - path_y(sx)) > 2.0) b->ellipsoid({sx, sy, ground(sx, sy) + 0.3}, {0.6, 0.6, 0.5}, 0.6);
    }
  }
  s->path = straight_path(0, L, path_y, [&](double x) { return ground(x, path_y(x)) + 1.8; });
  warp_all(Warp(L, 1.0 / 120.0, 80.0, 0.0, 1.0, seed), s);
}

// A shaft climbing from the end of a short horizontal gallery: vertical on odd seeds, 60 to 80 deg
// steep on even ones, 3 to 5 m across with rough walls and blind side pockets, closed at the top.
// The path flies in along the gallery, climbs the shaft's axis, comes back down and out.
void make_shaft(Scene* s, Builder* b, double L, std::uint64_t seed, std::uint64_t user_seed) {
  std::mt19937_64 rng(seed * 37 + 11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Noise rough(seed * 3 + 31), meander(seed * 5 + 32), meander2(seed * 7 + 33);
  const double incl = (user_seed % 2 == 1 ? 90.0 : 60.0 + 20.0 * u(rng)) * kPi / 180.0;
  const double r0 = 1.5 + 1.0 * u(rng);
  const double gallery_m = 8.0, zc = 1.2, rg = 2.0, fly_z = 1.2;
  const double climb_m = std::max(5.0, L / 2.0 - gallery_m);
  const double s_top = fly_z / std::sin(incl) + climb_m + 3.0;  // the cap 3 m above the path's top
  const V3 d(std::cos(incl), 0.0, std::sin(incl));
  const V3 e_y = V3::UnitY(), e_p = d.cross(e_y);  // across the axis: sideways, and in the x-z plane
  auto axis = [&](double sa) {
    return V3(sa * d + 0.35 * meander.at(sa / 9.0) * e_y + 0.35 * meander2.at(sa / 9.0) * e_p);
  };
  auto radius = [&](double sa, double th) {
    return r0 * (1.0 + 0.10 * rough.at(sa / 5.0, th * 1.3) + 0.05 * rough.at(sa / 1.5 + 50.0, th * 3.0));
  };
  // Which side of the shaft's wall p lies on (the ring frame as add_tube builds it for the axis d).
  const V3 ring_n = V3::UnitZ().cross(d).norm() > 1e-6 ? V3(V3::UnitZ().cross(d).normalized()) : V3(V3::UnitY());
  const V3 ring_up = d.cross(ring_n);
  auto inside_shaft = [&](const V3& p, double scale) {
    const double sa = p.dot(d);
    if (sa < -r0 || sa > s_top) return false;
    const V3 q = p - axis(sa);
    const V3 across = q - q.dot(d) * d;
    const double th = std::atan2(across.dot(ring_up), across.dot(ring_n));
    return across.norm() < radius(sa, th < 0.0 ? th + 2 * kPi : th) * scale;
  };
  const double g0 = -gallery_m - 4.0, g1 = r0 + 1.0;
  auto inside_gallery = [&](const V3& p) {
    return p.x() > g0 && p.x() < g1 && p.z() > 0.02 && std::hypot(p.y(), p.z() - zc) < rg * 0.86;
  };
  struct Pocket {
    V3 origin, dir;
    double depth, radius;
  };
  std::vector<Pocket> pockets;
  for (double sa = 5.0 + 3.0 * u(rng); sa < s_top - 4.0; sa += 4.0 + 5.0 * u(rng)) {
    const double th = 2 * kPi * u(rng);
    pockets.push_back({axis(sa), (std::cos(th) * ring_n + std::sin(th) * ring_up).normalized(), 1.0 + 1.0 * u(rng),
                       0.6 + 0.4 * u(rng)});
  }
  auto inside_pocket = [&](const V3& p) {
    for (const auto& pk : pockets) {
      const double along = (p - pk.origin).dot(pk.dir);
      if (along > 0.0 && along < r0 * 1.3 + pk.depth && (p - pk.origin - along * pk.dir).norm() < pk.radius * 0.95)
        return true;
    }
    return false;
  };
  // The gallery: a flat-floored tube along x ending just past the shaft, closed at both ends.
  Tube gallery;  // rough rock like the shaft (a smooth tube would leave the LIO nothing along its axis)
  for (double x = g0; x <= g1; x += b->step()) gallery.centre.emplace_back(x, 0.0, zc);
  gallery.radius = [rg, &rough, g0, st = b->step()](std::size_t i, double th) {
    const double x = g0 + static_cast<double>(i) * st;
    return rg * (1.0 + 0.08 * rough.at(x / 2.0 + 200.0, th * 1.3) + 0.04 * rough.at(x / 0.7 + 300.0, th * 3.0));
  };
  gallery.floor_z = [](std::size_t, const V3&) { return 0.0; };
  gallery.keep = [&](const V3& p) { return !inside_shaft(p, 1.0); };
  add_tube(b, gallery);
  for (double x : {g0, g1})
    b->rect({x, -rg, 0}, {0, 2 * rg, 0}, {0, 0, zc + rg}, [&](const V3& p) { return !inside_shaft(p, 1.0); });
  // The shaft's wall, with the gallery's mouth and the pockets' mouths cut out.
  Tube shaft;
  const double step = b->step();
  for (double sa = 0.0; sa <= s_top; sa += step) shaft.centre.push_back(axis(sa));
  shaft.radius = [&, step](std::size_t i, double th) { return radius(static_cast<double>(i) * step, th); };
  shaft.keep = [&](const V3& p) { return p.z() > 0.0 && !inside_gallery(p) && !inside_pocket(p); };
  add_tube(b, shaft);
  // Its floor (the gallery's floor level) and its cap, each a disc a little wider than the wall.
  for (double x = -r0 * 2.0; x <= r0 * 2.0 + 3.0; x += step)
    for (double y = -r0 * 1.4; y <= r0 * 1.4; y += step) {
      const V3 p(x, y, 0.0);
      if (inside_shaft(p + V3(0, 0, 0.05), 1.1) && !inside_gallery(p + V3(0, 0, 0.05))) b->jittered(p, V3::UnitX(), V3::UnitY());
    }
  const V3 top = axis(s_top);
  for (double a = -r0 * 1.4; a <= r0 * 1.4; a += step)
    for (double c = -r0 * 1.4; c <= r0 * 1.4; c += step)
      if (std::hypot(a, c) < r0 * 1.4) b->jittered(top + a * ring_n + c * ring_up, ring_n, ring_up);
  // Each pocket: a short blind tube out of the wall (kept outside the shaft) and its end.
  for (const auto& pk : pockets) {
    Tube t;
    for (double a = 0.0; a <= r0 * 1.3 + pk.depth; a += step) t.centre.push_back(pk.origin + a * pk.dir);
    const double pr = pk.radius;
    t.radius = [pr](std::size_t, double) { return pr; };
    t.keep = [&](const V3& p) { return !inside_shaft(p, 1.0) && p.z() > 0.0; };
    add_tube(b, t);
    b->ellipsoid(pk.origin + (r0 * 1.3 + pk.depth) * pk.dir, V3(pr, pr, pr) * 0.9);
  }
  // The path: in along the gallery, up the axis, down again, out.
  const double s_base = fly_z / std::sin(incl);
  Path p = straight_path(-gallery_m, -1.0, [](double) { return 0.0; }, [fly_z](double) { return fly_z; });
  const V3 base = axis(s_base);
  const int n_in = std::max(1, static_cast<int>(std::ceil((base - p.back()).norm())));
  const V3 from = p.back();
  for (int i = 1; i <= n_in; ++i) p.push_back(from + (base - from) * (static_cast<double>(i) / n_in));
  const int n_up = static_cast<int>(std::ceil(climb_m));
  for (int i = 1; i <= n_up; ++i) p.push_back(axis(s_base + climb_m * i / n_up));
  const Path up(p.rbegin() + 1, p.rend());
  p.insert(p.end(), up.begin(), up.end());
  s->path = p;
}


// The active-yaw test scene (issue 23): a straight, smooth horseshoe adit whose only wall across the
// axis is the closed end behind the start; ahead it runs on past the renderer's range. Looking
// ahead the sensor sees walls along the axis only (the position along it unobservable); the end
// wall constrains it, so a heading that pays lies behind the direction of travel.
void make_adit(Scene* s, Builder* b, double L) {
  add_horseshoe(b, 3.0, 1.5, 0.0, L + 130.0);
  s->path = straight_path(4.0, L, [](double) { return 0.0; }, [](double) { return 1.8; });
}

}  // namespace

const std::vector<std::string>& scene_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : kFamilies)
      if (f.in_paper) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

const std::vector<std::string>& extra_scene_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : kFamilies)
      if (!f.in_paper) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

bool is_scene_family(const std::string& name) { return default_length_m(name) > 0.0; }

double default_length_m(const std::string& name) {
  for (const auto& f : kFamilies) {
    if (name == f.name) return f.length_m;
  }
  return 0.0;
}

const char* scene_description(const std::string& name) {
  for (const auto& f : kFamilies) {
    if (name == f.name) return f.description;
  }
  return "";
}

double paper_length_m(const std::string& name) {
  for (const auto& f : kFamilies) {
    if (name == f.name) return f.in_paper ? f.length_m : 0.0;
  }
  return 0.0;
}

double path_length(const Path& path) {
  double l = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

bool make_scene(const std::string& name, const SceneOptions& options, Scene* out, std::string* error) {
  const double family_length = default_length_m(name);
  if (family_length <= 0.0) {
    if (error) *error = "unknown scene '" + name + "' (aware scenes lists them)";
    return false;
  }
  if (!(options.spacing_m >= 0.02 && options.spacing_m <= 0.5)) {
    if (error) *error = "scene spacing must be in [0.02, 0.5] m";
    return false;
  }
  const double L = options.length_m > 0.0 ? std::max(options.length_m, 20.0) : family_length;
  if (L > 20000.0) {
    if (error) *error = "scene length above 20 km";
    return false;
  }
  *out = Scene{};
  out->name = name;
  out->point_spacing_m = options.spacing_m;
  std::uint64_t fam = 0xcbf29ce484222325ull;  // FNV-1a of the name: the same scene on every platform
  for (char c : name) fam = (fam ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  const std::uint64_t seed = options.seed * 0x9E3779B97F4A7C15ull ^ fam;
  Builder b(seed, options.spacing_m, &out->points, &out->normals);
  if (name == "spine") make_spine(out, &b, L, seed);
  else if (name == "subway") make_subway(out, &b, L, seed);
  else if (name == "building") make_building(out, &b, L, seed);
  else if (name == "tunnel-long") make_tunnel(out, &b, L, seed, true);
  else if (name == "tunnel") make_tunnel(out, &b, L, seed, false);
  else if (name == "lava-tube") make_lava_tube(out, &b, L, seed);
  else if (name == "forest") make_forest(out, &b, L, seed);
  else if (name == "shaft") make_shaft(out, &b, L, seed, options.seed);
  else if (name == "adit") make_adit(out, &b, L);
  else make_karst(out, &b, L, seed);
  out->path_length_m = path_length(out->path);
  return true;
}

}  // namespace aware::sim
