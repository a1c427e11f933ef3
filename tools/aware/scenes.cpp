// `aware scenes`: list the simulator's scenes, or export one (map and expert path) for a viewer.
// `aware render`: fly a scene's expert path and write what the simulated LiDAR saw.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/world.hpp"

namespace aware::tools {
namespace {

bool ends_with(const std::string& s, const char* suffix) {
  const std::string x(suffix);
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}

bool write_cloud(const std::string& out, const sim::Points& pts, std::string* error) {
  if (ends_with(out, ".ply")) return sim::write_ply(out, pts, sim::PlyEncoding::kBinaryLittleEndian, error);
  if (ends_with(out, ".pcd")) return sim::write_pcd(out, pts, sim::PcdEncoding::kBinaryCompressed, error);
  if (error) *error = out + ": output must end in .pcd or .ply";
  return false;
}

bool write_path(const std::string& file, const sim::Path& path, std::string* error) {
  std::FILE* f = std::fopen(file.c_str(), "w");
  if (f == nullptr) {
    if (error) *error = file + ": cannot create file";
    return false;
  }
  std::fprintf(f, "# expert path: x y z (m, world frame), one waypoint per line\n");
  for (const auto& p : path) std::fprintf(f, "%.4f %.4f %.4f\n", p.x(), p.y(), p.z());
  std::fclose(f);
  return true;
}

// Options common to export and render: scene, seed, length, spacing.
struct SceneArgs {
  std::string scene, out, path_file;
  sim::SceneOptions options;
};

bool scene_option(const char* cmd, const std::vector<std::string>& args, std::size_t* i, SceneArgs* s) {
  const std::string& a = args[*i];
  if (*i + 1 >= args.size()) return false;
  double v = 0.0;
  if (a == "--scene" || a == "--export") s->scene = args[++*i];
  else if (a == "--out") s->out = args[++*i];
  else if (a == "--path") s->path_file = args[++*i];
  else if (a == "--seed") {
    if (!parse_integer(cmd, a, args[++*i], 0, INT64_MAX, &s->options.seed)) return false;
  } else if (a == "--length") {
    if (!parse_number(cmd, a, args[++*i], 20, 20000, &v)) return false;
    s->options.length_m = v;
  } else if (a == "--spacing") {
    if (!parse_number(cmd, a, args[++*i], 0.02, 0.5, &v)) return false;
    s->options.spacing_m = v;
  } else {
    return false;
  }
  return true;
}

}  // namespace

int cmd_scenes(const std::vector<std::string>& args) {
  bool describe = false;
  SceneArgs s;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware scenes [--describe]\n"
          "       aware scenes --export NAME|map:FILE --out FILE.pcd|FILE.ply [--seed K] [--length M] [--spacing S]\n"
          "  Lists the procedural scenes (one name per line), with --describe their paper length and\n"
          "  character. --export writes the scene's points (PCD binary_compressed or binary PLY) and its\n"
          "  expert path to FILE.path.txt (x y z per line; aware sim --path reads it back).\n");
      return 0;
    }
    if (a == "--describe") {
      describe = true;
      continue;
    }
    if (!scene_option("aware scenes", args, &i, &s)) {
      std::fprintf(stderr, "aware scenes: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  if (s.scene.empty()) {
    for (const auto* names : {&sim::scene_names(), &sim::extra_scene_names()})
      for (const auto& n : *names) {
        if (describe)
          std::printf("%-12s %6.0f m  %s%s\n", n.c_str(), sim::default_length_m(n), sim::scene_description(n),
                      sim::paper_length_m(n) > 0.0 ? "" : " (not in the paper)");
        else std::printf("%s\n", n.c_str());
      }
    return 0;
  }
  if (s.out.empty()) {
    std::fprintf(stderr, "aware scenes: --export needs --out FILE.pcd|FILE.ply\n");
    return 2;
  }
  sim::Scene scene;
  std::string error;
  sim::PlanReport plan;
  if (!sim::open_scene(s.scene, s.options, s.path_file, &scene, &error, &plan) || !write_cloud(s.out, scene.points, &error) ||
      !write_path(s.out + ".path.txt", scene.path, &error)) {
    std::fprintf(stderr, "aware scenes: %s\n", error.c_str());
    return 2;
  }
  std::printf("%s: %zu points (spacing %.3f m), expert path %.1f m -> %s, %s.path.txt\n", scene.name.c_str(),
              scene.points.size(), scene.point_spacing_m, scene.path_length_m, s.out.c_str(), s.out.c_str());
  if (plan.free_voxels > 0) {
    std::printf("planned in free space: %.2f m voxels, %zu free, largest region %zu, path clearance >= %.2f m\n",
                plan.voxel_m, plan.free_voxels, plan.region_voxels, plan.min_clearance_m);
  }
  return 0;
}

int cmd_render(const std::vector<std::string>& args) {
  SceneArgs s;
  s.options.length_m = 60.0;
  const models::LidarModel* sensor = &models::kAvia;
  double yaw_rate = 1.0, seconds = 2.0;
  bool sensor_frame = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware render --scene NAME|map:FILE --out FILE.pcd|FILE.ply [--sensor avia|mid70|mid360]\n"
          "                    [--seconds T] [--yaw-rate R] [--seed K] [--length M] [--path FILE] [--sensor-frame]\n"
          "  Flies the expert path for T seconds (default 2) yawing at R rad/s (default 1) and writes every\n"
          "  rendered point placed in the world with the true pose at its own time (a check of the renderer:\n"
          "  the result should look like the map). --sensor-frame writes the last scan as the sensor saw it,\n"
          "  motion distortion included. Prints points per scan and render time.\n");
      return 0;
    }
    if (a == "--sensor-frame") {
      sensor_frame = true;
      continue;
    }
    if (i + 1 < args.size() && a == "--sensor") {
      sensor = sensor_by_name(args[++i]);
      if (sensor == nullptr) {
        std::fprintf(stderr, "aware render: unknown sensor '%s' (avia, mid70, mid360)\n", args[i].c_str());
        return 2;
      }
      continue;
    }
    if (i + 1 < args.size() && a == "--yaw-rate") {
      if (!parse_number("aware render", a, args[++i], -20, 20, &yaw_rate)) return 2;
      continue;
    }
    if (i + 1 < args.size() && a == "--seconds") {
      if (!parse_number("aware render", a, args[++i], 0.1, 600, &seconds)) return 2;
      continue;
    }
    if (!scene_option("aware render", args, &i, &s)) {
      std::fprintf(stderr, "aware render: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  if (s.scene.empty() || s.out.empty()) {
    std::fprintf(stderr, "aware render: needs --scene and --out (aware render --help)\n");
    return 2;
  }
  sim::Scene scene;
  std::string error;
  if (!sim::open_scene(s.scene, s.options, s.path_file, &scene, &error)) {
    std::fprintf(stderr, "aware render: %s\n", error.c_str());
    return 2;
  }
  sim::WorldConfig wc;
  wc.sensor = *sensor;
  wc.seed = s.options.seed;
  sim::World world(scene.points, scene.normals, scene.point_spacing_m, wc);
  const Eigen::Vector3d d = scene.path[1] - scene.path[0];
  world.reset(scene.path[0], std::atan2(d.y(), d.x()));
  sim::ExpertPilot pilot(scene.path, sim::PilotConfig{.seed = s.options.seed});
  sim::StickTracker tracker(&pilot, scene.path[0], std::atan2(d.y(), d.x()), yaw_rate);
  sim::Points out;
  sim::Frame frame;
  std::vector<double> render_us, scan_pts;
  const int frames = static_cast<int>(std::ceil(seconds * sensor->rate_hz));
  for (int f = 0; f < frames; ++f) {
    world.advance([&](const sim::QuadState& st) { return tracker(st); }, &frame);
    render_us.push_back(frame.render_us);
    if (std::getenv("AWARE_RENDER_STATS") != nullptr) {
      const auto& rs = world.render_stats();
      std::fprintf(stderr, "buckets %zu iterated %zu occluded %zu points %zu writes %zu rays %zu returns %zu | clear %.0f splat %.0f rays %.0f us\n",
                   rs.buckets_visited, rs.points_iterated, rs.points_occluded, rs.points_projected, rs.pixel_writes, rs.rays, rs.returns, rs.clear_us,
                   rs.splat_us, rs.rays_us);
    }
    scan_pts.push_back(static_cast<double>(frame.scan.size()));
    if (sensor_frame) out.clear();
    std::vector<sim::Pose> poses;
    for (const auto& t : frame.truth) poses.push_back({t.q_world_body, t.p_world_m});
    for (const auto& p : frame.scan) {
      const Eigen::Vector3d ps(p.x_m, p.y_m, p.z_m);
      if (sensor_frame) {
        out.emplace_back(ps.cast<float>());
      } else {
        const sim::Pose T = sim::interpolate(poses, p.dt_s / world.period_s());
        out.emplace_back((T.q_world_sensor * ps + T.p_world_m).cast<float>());
      }
    }
  }
  if (!write_cloud(s.out, out, &error)) {
    std::fprintf(stderr, "aware render: %s\n", error.c_str());
    return 2;
  }
  std::printf("%s, %s: %d scans, %.0f points per scan (p50), render p50 %.0f us p99 %.0f us; %zu points -> %s\n",
              scene.name.c_str(), sensor->name, frames, percentile(scan_pts, 0.5), percentile(render_us, 0.5),
              percentile(render_us, 0.99), out.size(), s.out.c_str());
  return 0;
}

}  // namespace aware::tools
