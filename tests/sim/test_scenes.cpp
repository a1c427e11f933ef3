// Procedural scenes: deterministic from the seed, expert paths in free space, the planner on maps.
#include <catch2/catch.hpp>

#include <cstdio>

#include "tools/sim/lidar.hpp"
#include "tools/sim/pilot.hpp"
#include "tools/sim/planner.hpp"

using namespace aware::sim;

namespace {

std::uint64_t digest(const Scene& s) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  mix(s.points.data(), s.points.size() * sizeof(Eigen::Vector3f));
  mix(s.path.data(), s.path.size() * sizeof(Eigen::Vector3d));
  return h;
}

double min_clearance(const Scene& s) {
  const NearestIndex index(s.points, 0.5);
  double worst = 1e9;
  for (std::size_t i = 1; i < s.path.size(); ++i)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = s.path[i - 1] + (s.path[i] - s.path[i - 1]) * (k / 4.0);
      worst = std::min(worst, index.nearest(p, 5.0));
    }
  return worst;
}

}  // namespace

TEST_CASE("every scene family lists, describes and generates deterministically", "[sim][scenes]") {
  const std::vector<std::string> expected = {"spine", "subway", "building", "tunnel-long", "tunnel", "lava-tube",
                                             "forest", "karst-cave"};
  REQUIRE(scene_names() == expected);
  for (const auto& name : scene_names()) {
    INFO(name);
    CHECK(paper_length_m(name) > 200.0);
    CHECK(std::string(scene_description(name)).size() > 10);
    SceneOptions o;
    o.length_m = 60;
    o.seed = 3;
    Scene a, b, c;
    std::string error;
    REQUIRE(make_scene(name, o, &a, &error));
    REQUIRE(make_scene(name, o, &b, &error));
    o.seed = 4;
    REQUIRE(make_scene(name, o, &c, &error));
    CHECK(digest(a) == digest(b));
    CHECK(digest(a) != digest(c));
    CHECK(a.points.size() == a.normals.size());
    CHECK(a.path_length_m == Approx(60.0).epsilon(0.15));
    // Dense enough for the renderer: the map's own spacing is what it was asked for.
    CHECK(estimate_spacing_m(a.points) == Approx(o.spacing_m).epsilon(0.25));
    // The expert path keeps clear of everything.
    const double clearance = min_clearance(a);
    INFO("clearance " << clearance);
    CHECK(clearance > 1.0);
  }
}

TEST_CASE("the shaft climbs a narrow passage and comes back, vertical or steep by seed", "[sim][scenes]") {
  REQUIRE(extra_scene_names() == std::vector<std::string>{"shaft", "adit"});
  CHECK(paper_length_m("shaft") == 0.0);
  CHECK(is_scene_family("shaft"));
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    INFO("seed " << seed);
    Scene s;
    std::string error;
    SceneOptions o;
    o.seed = seed;
    REQUIRE(make_scene("shaft", o, &s, &error));
    CHECK(s.path_length_m == Approx(default_length_m("shaft")).epsilon(0.1));
    CHECK(estimate_spacing_m(s.points) == Approx(o.spacing_m).epsilon(0.25));
    // It climbs: the highest waypoint well above the start; the flight ends where it began.
    double top = -1e9;
    for (const auto& p : s.path) top = std::max(top, p.z());
    CHECK(top - s.path.front().z() > 20.0);
    CHECK((s.path.back() - s.path.front()).norm() < 1e-9);
    // The climb: steepest leg vertical on odd seeds, between 60 and 80 deg on even ones.
    const Eigen::Vector3d leg = s.path[s.path.size() / 2] - s.path[s.path.size() / 2 - 5];
    const double incl_deg = std::asin(std::fabs(leg.z()) / leg.norm()) * 180.0 / 3.14159265358979;
    if (seed % 2 == 1) CHECK(incl_deg > 84.0);
    else CHECK((incl_deg > 55.0 && incl_deg < 82.0));
    // 3 to 5 m across along the climb (the nearest wall 1.2 to 2.9 m from the axis), and the path clear.
    const NearestIndex index(s.points, 0.5);
    for (std::size_t i = 12; i + 12 < s.path.size() / 2; i += 3) {
      const double r = index.nearest(s.path[i], 6.0);
      INFO("waypoint " << i << " clearance " << r);
      CHECK((r > 1.0 && r < 2.9));
    }
    // Closed above: straight up from the top waypoint there is a surface within 5 m.
    const Eigen::Vector3d& high = s.path[s.path.size() / 2];
    bool capped = false;
    for (double h = 0.5; h < 5.0 && !capped; h += 0.25) capped = index.nearest(high + Eigen::Vector3d(0, 0, h), 6.0) < 0.15;
    CHECK(capped);
  }
}

TEST_CASE("the adit is closed behind the start and smooth and open ahead past the sensor's range", "[sim][scenes]") {
  CHECK(paper_length_m("adit") == 0.0);
  Scene s;
  std::string error;
  SceneOptions o;
  o.seed = 1;
  REQUIRE(make_scene("adit", o, &s, &error));
  CHECK(s.path_length_m == Approx(default_length_m("adit") - 4.0).epsilon(0.01));
  CHECK(s.path.front().x() == Approx(4.0));
  const NearestIndex index(s.points, 0.5);
  // The end wall 4 m behind the start; ahead, nothing across the axis within 120 m of the path's end.
  CHECK(index.nearest(Eigen::Vector3d(0.0, 0.0, 1.8), 1.0) < 0.1);
  CHECK(index.nearest(Eigen::Vector3d(default_length_m("adit") + 120.0, 0.0, 1.8), 2.0) > 1.0);
  // Every normal but the end wall's lies across the axis (walls and floor along it).
  int along = 0;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    if (s.points[i].x() > 0.5 && std::fabs(s.normals[i].x()) > 0.1f) ++along;
  }
  CHECK(along == 0);
  CHECK(min_clearance(s) > 1.0);
}

TEST_CASE("default scene lengths are the paper's", "[sim][scenes]") {
  Scene s;
  std::string error;
  REQUIRE(make_scene("lava-tube", SceneOptions{}, &s, &error));
  CHECK(s.path_length_m == Approx(292.0).epsilon(0.05));
  CHECK_FALSE(make_scene("moon", SceneOptions{}, &s, &error));
  CHECK(error.find("unknown scene 'moon'") != std::string::npos);
}

TEST_CASE("the free-space planner finds a long path through a map", "[sim][planner]") {
  Scene tunnel;
  std::string error;
  SceneOptions o;
  o.length_m = 80;
  REQUIRE(make_scene("tunnel", o, &tunnel, &error));
  Path path;
  PlanReport report;
  REQUIRE(plan_free_path(tunnel.points, PlannerConfig{}, &path, &report, &error));
  const Path report_path = path;
  REQUIRE(report_path.size() > 6);
  INFO("planned " << report.length_m << " m, clearance " << report.min_clearance_m);
  CHECK(report.length_m > 70.0);  // end to end through the tunnel
  CHECK(report.min_clearance_m > 0.4);
  // Path files.
  {
    std::FILE* f = std::fopen("/tmp/aware_path.txt", "w");
    std::fprintf(f, "# x y z\n0 0 1\n1,0,1\n2 0 1\n");
    std::fclose(f);
  }
  REQUIRE(load_path_file("/tmp/aware_path.txt", &path, &error));
  CHECK(path.size() == 3);
  {
    std::FILE* f = std::fopen("/tmp/aware_path_bad.txt", "w");
    std::fprintf(f, "0 0 1\n1 0\n");
    std::fclose(f);
  }
  CHECK_FALSE(load_path_file("/tmp/aware_path_bad.txt", &path, &error));
  CHECK(error == "/tmp/aware_path_bad.txt:2: expected three finite numbers 'x y z'");
  // A path file is checked against the map: the planned path passes, one through the wall or
  // under the floor is refused with the file's line.
  CHECK(check_path(tunnel.points, report_path, {}, "planned", &error));
  {
    // From a point of the planned path 6 m sideways: across the wall of the 4.5 m tunnel.
    const std::size_t mid = report_path.size() / 2;
    const Eigen::Vector3d a = report_path[mid], d = (report_path[mid + 1] - a).normalized();
    const Eigen::Vector3d b = a + 6.0 * Eigen::Vector3d(-d.y(), d.x(), 0.0).normalized();
    std::FILE* f = std::fopen("/tmp/aware_path_wall.txt", "w");
    std::fprintf(f, "# into the wall\n%g %g %g\n%g %g %g\n", a.x(), a.y(), a.z(), b.x(), b.y(), b.z());
    std::fclose(f);
  }
  std::vector<int> lines;
  REQUIRE(load_path_file("/tmp/aware_path_wall.txt", &path, &error, &lines));
  CHECK(lines == std::vector<int>{2, 3});
  CHECK_FALSE(check_path(tunnel.points, path, lines, "/tmp/aware_path_wall.txt", &error));
  INFO(error);
  CHECK(error.rfind("/tmp/aware_path_wall.txt:2-3: the path passes", 0) == 0);
  CHECK(error.find("through or against a surface") != std::string::npos);
  const Path under = {report_path[5] - Eigen::Vector3d(0, 0, 20), report_path[6] - Eigen::Vector3d(0, 0, 20)};
  CHECK_FALSE(check_path(tunnel.points, under, {7, 8}, "under.txt", &error));
  CHECK(error.rfind("under.txt:7: path point", 0) == 0);
  CHECK(error.find("is outside the map") != std::string::npos);
}

#ifdef AWARE_SHARED_DIR
TEST_CASE("expert paths are planned through the three real maps", "[sim][planner]") {
  struct Map {
    const char* file;
    double min_length_m;
  };
  // The mine's main drift is about 200 m; the SubT floor's corridors and the hall about 60-80 m.
  const Map maps[] = {{"mine_drift_jinchuan.pcd", 180.0}, {"subt_urban_lower_floor_5cm.pcd", 50.0},
                      {"livox_hall_corridor_surf.pcd", 50.0}};
  for (const auto& m : maps) {
    Scene s;
    std::string error;
    PlanReport report;
    const std::string spec = std::string("map:") + AWARE_SHARED_DIR + "/maps/" + m.file;
    const bool ok = open_scene(spec, SceneOptions{}, "", &s, &error, &report);
    INFO(spec << ": " << error);
    REQUIRE(ok);
    INFO("path " << report.length_m << " m, clearance " << report.min_clearance_m << " m");
    CHECK(report.length_m > m.min_length_m);
    CHECK(report.min_clearance_m > 0.3);
    CHECK(s.normals.size() == s.points.size());
    // What the planner flies passes the check a --path file must pass (aware bench accuracy hands
    // the planned path to every flight as one).
    CHECK(check_path(s.points, s.path, {}, m.file, &error));
    INFO(error);
  }
}
#endif
