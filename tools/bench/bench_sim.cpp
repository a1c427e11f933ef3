// `aware bench sim [--map FILE] [--frames N] [--sensor S] [--yaw-rate R] [--json]`: the simulator's
// speed on a real map. The vehicle flies the map's planned expert path with the expert pilot while
// yawing; each frame times the LiDAR render and the whole 100 ms step (dynamics at 1 kHz, IMU,
// render).
#include <chrono>
#include <cstdio>
#include <string>

#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/sim/planner.hpp"
#include "tools/sim/world.hpp"

#ifndef AWARE_SHARED_DIR
#define AWARE_SHARED_DIR "../shared"
#endif

namespace aware::tools {

int bench_sim(const std::vector<std::string>& args) {
  std::string map = std::string(AWARE_SHARED_DIR) + "/maps/mine_drift_jinchuan.pcd";
  int frames = 300;
  bool json = false;
  double yaw_rate = 1.0;
  const models::LidarModel* sensor = &models::kAvia;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf("usage: aware bench sim [--map FILE] [--frames N] [--sensor avia|mid70|mid360] [--yaw-rate R] [--json]\n"
                  "  Loads the map (default: the shared mine drift), plans its expert path, then flies N frames\n"
                  "  (default 300, after 10 warm-up frames) yawing at R rad/s (default 1) and reports the render\n"
                  "  time per scan and the whole 100 ms step (render, dynamics, IMU): p50, p99, max.\n");
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--map" && i + 1 < args.size()) {
      map = args[++i];
    } else if (a == "--frames" && i + 1 < args.size()) {
      if (!parse_integer("aware bench sim", a, args[++i], 1, 100000, &frames)) return 2;
    } else if (a == "--yaw-rate" && i + 1 < args.size()) {
      if (!parse_number("aware bench sim", a, args[++i], -20, 20, &yaw_rate)) return 2;
    } else if (a == "--sensor" && i + 1 < args.size()) {
      sensor = sensor_by_name(args[++i]);
      if (sensor == nullptr) {
        std::fprintf(stderr, "aware bench sim: unknown sensor '%s' (avia, mid70, mid360)\n", args[i].c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware bench sim: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  using clock = std::chrono::steady_clock;
  const auto t_load = clock::now();
  sim::Scene scene;
  std::string error;
  sim::PlanReport plan;
  if (!sim::open_scene("map:" + map, sim::SceneOptions{}, "", &scene, &error, &plan)) {
    std::fprintf(stderr, "aware bench sim: %s\n", error.c_str());
    return 2;
  }
  const double load_plan_s = std::chrono::duration<double>(clock::now() - t_load).count();
  sim::WorldConfig wc;
  wc.sensor = *sensor;
  sim::World world(scene.points, scene.normals, scene.point_spacing_m, wc);
  const Eigen::Vector3d d = scene.path[1] - scene.path[0];
  const double yaw0 = std::atan2(d.y(), d.x());
  world.reset(scene.path[0], yaw0);
  sim::ExpertPilot pilot(scene.path, sim::PilotConfig{});
  sim::StickTracker tracker(&pilot, scene.path[0], yaw0, yaw_rate);
  std::vector<double> render, step, dyn, pts;
  sim::Frame frame;
  for (int f = 0; f < frames + 10; ++f) {
    const auto t0 = clock::now();
    world.advance([&](const sim::QuadState& s) { return tracker(s); }, &frame);
    const double us = std::chrono::duration<double, std::micro>(clock::now() - t0).count();
    if (f < 10) continue;
    render.push_back(frame.render_us);
    dyn.push_back(frame.dynamics_us);
    step.push_back(us);
    pts.push_back(static_cast<double>(frame.scan.size()));
  }
  const double flown = pilot.progress_m();
  if (json) {
    std::printf("{\"map\": \"%s\", \"map_points\": %zu, \"map_spacing_m\": %.4f, \"path_length_m\": %.1f, "
                "\"path_min_clearance_m\": %.2f, \"load_plan_s\": %.2f, \"sensor\": \"%s\", \"frames\": %d, "
                "\"scan_points_p50\": %.0f, \"render_us_p50\": %.0f, \"render_us_p99\": %.0f, \"render_us_max\": %.0f, "
                "\"dynamics_us_p99\": %.0f, \"step_us_p50\": %.0f, \"step_us_p99\": %.0f, \"step_us_max\": %.0f, "
                "\"flown_m\": %.1f}\n",
                map.c_str(), scene.points.size(), scene.point_spacing_m, scene.path_length_m, plan.min_clearance_m,
                load_plan_s, sensor->name, frames, percentile(pts, 0.5), percentile(render, 0.5),
                percentile(render, 0.99), percentile(render, 1.0), percentile(dyn, 0.99), percentile(step, 0.5),
                percentile(step, 0.99), percentile(step, 1.0), flown);
  } else {
    std::printf("map %s: %zu points, spacing %.3f m; planned path %.1f m (min clearance %.2f m) in %.2f s\n",
                map.c_str(), scene.points.size(), scene.point_spacing_m, scene.path_length_m, plan.min_clearance_m,
                load_plan_s);
    std::printf("%s, %d frames, %.0f points per scan (p50), flown %.1f m:\n", sensor->name, frames,
                percentile(pts, 0.5), flown);
    std::printf("  render        p50 %7.0f us  p99 %7.0f us  max %7.0f us\n", percentile(render, 0.5),
                percentile(render, 0.99), percentile(render, 1.0));
    std::printf("  dynamics+imu  p50 %7.0f us  p99 %7.0f us\n", percentile(dyn, 0.5), percentile(dyn, 0.99));
    std::printf("  whole step    p50 %7.0f us  p99 %7.0f us  max %7.0f us\n", percentile(step, 0.5),
                percentile(step, 0.99), percentile(step, 1.0));
  }
  return 0;
}

}  // namespace aware::tools
