// `aware bench lio [--scene NAME|map:FILE] [--seconds T] [--yaw-rate R] [--no-deskew] [--json]`:
// LIO per-scan time and accuracy on an open-loop simulated flight (the vehicle flies the expert
// path at a constant yaw rate; the LIO task runs on the simulated IMU and scans).
#include <algorithm>
#include <cstdio>
#include <string>

#include "board/common/options.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/eval/lio_flight.hpp"

namespace aware::tools {

int bench_lio(const std::vector<std::string>& args) {
  eval::LioFlightConfig cfg;
  cfg.seconds = 60.0;
  bool json = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    double v = 0.0;
    if (a == "--help" || a == "-h") {
      std::printf("usage: aware bench lio [--scene NAME|map:FILE] [--seconds T] [--yaw-rate R] [--seed K]\n"
                  "                       [--sensor avia|mid70|mid360] [--scan-voxel M] [--no-deskew] [--json]\n"
                  "                       [--realism ideal|nominal|harsh|FILE] [--mount FILE|KEY=V,...]\n"
                  "                       [--estimate-calibration LIST] [--calibration-sigma R,T,D] [--excite R[,Y]]\n"
                  "                       [--in-place]\n"
                  "  Flies the scene's expert path for T s (default 60; scene default building) at a constant\n"
                  "  yaw rate R rad/s (default 0) with the LIO task on the simulated IMU and LiDAR; prints the\n"
                  "  per-scan LIO time (p50, p99, max), APE after SE(3) alignment, drift rate, the map's size\n"
                  "  and the task's static memory. --realism: the vehicle's timing, calibration, IMU, LiDAR-return\n"
                  "  and airframe errors (as aware sim; default ideal). --mount: what the LIO is told (as aware\n"
                  "  sim). --estimate-calibration LIST (rotation, translation, time, comma-separated; the mount\n"
                  "  key estimate_calibration): the LIO refines them online, from prior sigmas R deg, T mm, D ms\n"
                  "  (--calibration-sigma; default 2,20,10); the calibration error before and after is printed.\n"
                  "  --excite R[,Y]: a calibration manoeuvre on top of the path, a 0.7 Hz horizontal circle of\n"
                  "  radius R m (it tilts the vehicle) and a 0.4 Hz yaw swing of Y rad. --in-place: a calibration\n"
                  "  flight that stays over the path's start (turning at the --yaw-rate, the manoeuvre on top).\n");
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if ((a == "--mount" || a == "--estimate-calibration") && i + 1 < args.size()) {
      // --estimate-calibration LIST is the mount key estimate_calibration = LIST.
      const std::string text = a == "--mount" ? args[i + 1] : "estimate_calibration=" + args[i + 1];
      ++i;
      char why[256];
      if (!board::parse_mount(text.c_str(), &cfg.mount, why, sizeof why)) {
        std::fprintf(stderr, "aware bench lio: %s\n", why);
        return 2;
      }
    } else if (a == "--calibration-sigma" && i + 1 < args.size()) {
      double r = 0, t = 0, d = 0;
      char tail = 0;
      if (std::sscanf(args[++i].c_str(), "%lf,%lf,%lf%c", &r, &t, &d, &tail) != 3 || !(r > 0 && r <= 10) ||
          !(t > 0 && t <= 200) || !(d > 0 && d <= 100)) {
        std::fprintf(stderr,
                     "aware bench lio: --calibration-sigma must be ROT_DEG,TRANS_MM,TIME_MS (positive, at most "
                     "10 deg, 200 mm, 100 ms), got '%s'\n",
                     args[i].c_str());
        return 2;
      }
      cfg.lio.extrinsic_rotation_sigma_rad = r * kPi / 180.0;
      cfg.lio.extrinsic_translation_sigma_m = t * 1e-3;
      cfg.lio.time_offset_sigma_s = d * 1e-3;
    } else if (a == "--excite" && i + 1 < args.size()) {
      double r = 0, y = 0;
      char tail = 0;
      const int n = std::sscanf(args[++i].c_str(), "%lf,%lf%c", &r, &y, &tail);
      if (n < 1 || n > 2 || !(r >= 0 && r <= 1) || !(y >= 0 && y <= 3)) {
        std::fprintf(stderr,
                     "aware bench lio: --excite must be RADIUS_M[,YAW_RAD] (at most 1 m and 3 rad), got '%s'\n",
                     args[i].c_str());
        return 2;
      }
      cfg.excite_circle_m = r;
      cfg.excite_yaw_rad = n == 2 ? y : 0.0;
    } else if (a == "--in-place") {
      cfg.in_place = true;
    } else if (a == "--no-deskew") {
      cfg.lio.deskew = false;
    } else if (a == "--scene" && i + 1 < args.size()) {
      cfg.scene = args[++i];
    } else if (a == "--seconds" && i + 1 < args.size()) {
      if (!parse_number("aware bench lio", a, args[++i], 1, 3600, &cfg.seconds)) return 2;
    } else if (a == "--yaw-rate" && i + 1 < args.size()) {
      if (!parse_number("aware bench lio", a, args[++i], -10, 10, &cfg.yaw_rate_rad_s)) return 2;
    } else if (a == "--scan-voxel" && i + 1 < args.size()) {
      if (!parse_number("aware bench lio", a, args[++i], 0.05, 2.0, &v)) return 2;
      cfg.lio.scan_voxel_m = static_cast<float>(v);
    } else if (a == "--realism" && i + 1 < args.size()) {
      std::string why;
      if (!sim::load_realism(args[++i], &cfg.realism, &why)) {
        std::fprintf(stderr, "aware bench lio: %s\n", why.c_str());
        return 2;
      }
    } else if (a == "--seed" && i + 1 < args.size()) {
      if (!parse_integer("aware bench lio", a, args[++i], 0, INT64_MAX, &cfg.seed)) return 2;
    } else if (a == "--sensor" && i + 1 < args.size()) {
      const models::LidarModel* s = sensor_by_name(args[++i]);
      if (s == nullptr) {
        std::fprintf(stderr, "aware bench lio: unknown sensor '%s' (avia, mid70, mid360)\n", args[i].c_str());
        return 2;
      }
      cfg.sensor = *s;
    } else {
      std::fprintf(stderr, "aware bench lio: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  eval::LioFlightResult r;
  std::string error;
  if (!eval::fly_lio(cfg, &r, &error)) {
    std::fprintf(stderr, "aware bench lio: %s\n", error.c_str());
    return 2;
  }
  const auto& st = r.status;
  const double p50 = percentile(r.scan_us, 0.5), p99 = percentile(r.scan_us, 0.99), mx = percentile(r.scan_us, 1.0);
  if (json) {
    std::printf("{\"scene\": \"%s\", \"realism\": \"%s\", \"seconds\": %.1f, \"yaw_rate\": %.2f, \"deskew\": %s, \"scans\": %zu, "
                "\"scan_us_p50\": %.0f, \"scan_us_p99\": %.0f, \"scan_us_max\": %.0f, \"path_length_m\": %.1f, "
                "\"ape_rmse_m\": %.4f, \"ape_max_m\": %.4f, \"drift_rate_pct\": %.3f, \"rmse_over_length_pct\": %.3f, "
                "\"degraded_scans\": %llu, \"diverged\": %s, \"map_voxels\": %zu, \"map_points\": %zu, "
                "\"map_evictions\": %llu, \"static_bytes\": %zu, \"calibration\": \"%s\", "
                "\"extrinsic_rotation_error_deg\": [%.4f, %.4f], \"extrinsic_translation_error_mm\": [%.3f, %.3f], "
                "\"extrinsic_translation_error_body_mm\": [%.3f, %.3f, %.3f], \"time_offset_error_ms\": [%.4f, %.4f]}\n",
                cfg.scene.c_str(), cfg.realism.name.c_str(), cfg.seconds, cfg.yaw_rate_rad_s,
                cfg.lio.deskew ? "true" : "false", r.scan_us.size(), p50, p99, mx, r.ape.path_length_m, r.ape.rmse_m, r.ape.max_m, r.ape.drift_rate_pct,
                r.ape.path_length_m > 0 ? r.ape.rmse_m / r.ape.path_length_m * 100 : 0.0,
                static_cast<unsigned long long>(st.degraded_scans), st.phase == tasks::LioPhase::kDiverged ? "true" : "false",
                st.map_voxels, st.map_points, static_cast<unsigned long long>(st.map_evictions), sizeof(eval::Lio),
                models::calibration_list(cfg.mount).c_str(), r.extrinsic_rotation_error0_deg,
                r.extrinsic_rotation_error_deg, r.extrinsic_translation_error0_mm, r.extrinsic_translation_error_mm,
                r.extrinsic_translation_error_body_mm.x(), r.extrinsic_translation_error_body_mm.y(),
                r.extrinsic_translation_error_body_mm.z(), r.time_offset_error0_ms, r.time_offset_error_ms);
  } else {
    std::printf("%s, %.0f s at %.1f rad/s%s, realism %s: %zu scans, flown %.1f m\n", cfg.scene.c_str(), cfg.seconds,
                cfg.yaw_rate_rad_s, cfg.lio.deskew ? "" : " (no deskew)", cfg.realism.name.c_str(), r.scan_us.size(),
                r.ape.path_length_m);
    std::printf("  LIO per scan   p50 %6.0f us  p99 %6.0f us  max %6.0f us\n", p50, p99, mx);
    std::printf("  APE            rmse %.3f m  max %.3f m  (rmse %.3f%% of path, drift rate %.3f%%)\n", r.ape.rmse_m,
                r.ape.max_m, r.ape.path_length_m > 0 ? r.ape.rmse_m / r.ape.path_length_m * 100 : 0.0,
                r.ape.drift_rate_pct);
    double pmin = 1e300, pmax = 0.0;
    for (const auto& e : r.position_info) {
      if (e[2] <= 0.0) continue;  // scans without an update (the first one builds the map)
      pmin = std::min(pmin, e[0]);
      pmax = std::max(pmax, e[2]);
    }
    std::printf("  status         degraded %llu, divergences %llu, correspondences (last) %d\n",
                static_cast<unsigned long long>(st.degraded_scans), static_cast<unsigned long long>(st.divergences),
                st.correspondences);
    std::printf("  information    position eigenvalues over the flight: smallest %.3g, largest %.3g (1/m^2)\n", pmin,
                pmax);
    std::printf("  calibration    error: rotation %.3f -> %.3f deg, translation %.2f -> %.2f mm, time offset %.3f -> %.3f ms"
                " (estimate_calibration %s)\n",
                r.extrinsic_rotation_error0_deg, r.extrinsic_rotation_error_deg, r.extrinsic_translation_error0_mm,
                r.extrinsic_translation_error_mm, r.time_offset_error0_ms, r.time_offset_error_ms,
                models::calibration_list(cfg.mount).c_str());
    std::printf("  calibration    translation error at the end per body axis: x %.2f, y %.2f, z %.2f mm\n",
                r.extrinsic_translation_error_body_mm.x(), r.extrinsic_translation_error_body_mm.y(),
                r.extrinsic_translation_error_body_mm.z());
    if (cfg.mount.estimates_calibration()) {
      const auto& sg = st.calibration_sigma;
      std::printf("  calibration    the filter's sigma: rotation %.3f deg, translation %.2f mm, time offset %.3f ms\n",
                  sg.head<3>().maxCoeff() * 180.0 / kPi, sg.segment<3>(3).maxCoeff() * 1e3, sg[6] * 1e3);
    }
    std::printf("  map            %zu voxels, %zu points, %llu evictions; task static memory %.1f MiB\n", st.map_voxels,
                st.map_points, static_cast<unsigned long long>(st.map_evictions),
                static_cast<double>(sizeof(eval::Lio)) / 1048576.0);
  }
  return 0;
}

}  // namespace aware::tools
