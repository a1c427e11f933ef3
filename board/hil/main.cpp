// aware-hil: the executive with all I/O over CAN (see board/hil/hil.hpp).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "board/common/options.hpp"
#include "board/hil/hil.hpp"
#include "core/parse.hpp"

namespace {
const char* kUsage =
    "usage: aware-hil [--can udp[:GROUP[:PORT[:TTL]]]|socketcan:IFACE] [--method METHOD] [--policy FILE]\n"
    "                 [--sensor avia|mid70|mid360] [--mount KEYS|FILE] [--obs KEY=V,...] [--duration SECONDS]\n"
    "                 [--rig-timeout SECONDS] [--record FILE.mcap] [--odometry-thread on|off] [--quiet]\n"
    "  --odometry-thread: ODOMETRY from its own thread as each IMU frame arrives (on, default), or from\n"
    "  the executive's loop after the minor frame that took the sample in (off).\n"
    "  --record FILE.mcap: every input and output of the stack (MCAP, JSON channels Foxglove shows),\n"
    "  written by a thread off the cycle; aware replay FILE.mcap flies the stack on it again.\n"
    "  --mount: the sensors' mount (lidar_rpy_deg=R,P,Y lidar_xyz_m=X,Y,Z lidar_time_offset_ms=T\n"
    "  imu_rpy_deg=R,P,Y estimate_calibration=LIST, or a file of key = value lines), as in aware sim\n"
    "  and aware-fc; LIST: off or any of rotation, translation, time, refined online by the LIO.\n"
    "  --obs KEY=V,...: the observability score's options, as in aware sim.\n"
    "  Runs the AWARE-RT executive on the monotonic clock with every input and output over CAN\n"
    "  (models/can/aware.dbc): IMU, pilot and LiDAR sectors in; setpoints, status, estimate, timing\n"
    "  and a heartbeat out. Pair it with `aware hil-bridge` (the simulated rig) or real hardware.\n"
    "  Ends after --duration, when the rig's heartbeat stops for --rig-timeout (default 3 s), or on\n"
    "  SIGINT/SIGTERM, and prints a summary. METHOD as in aware sim (default static:500).\n";
}

int main(int argc, char** argv) {
  aware::board::HilConfig cfg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--quiet") {
      cfg.quiet = true;
    } else if (v && a == "--can") {
      cfg.can = argv[++i];
    } else if (v && a == "--method") {
      cfg.method = argv[++i];
    } else if (v && a == "--odometry-thread") {
      const std::string o = argv[++i];
      if (o != "on" && o != "off") {
        std::fprintf(stderr, "aware-hil: --odometry-thread must be on or off\n");
        return 2;
      }
      cfg.odometry_thread = o == "on";
    } else if (v && a == "--record") {
      cfg.record_file = argv[++i];
    } else if (v && a == "--policy") {
      cfg.policy_file = argv[++i];
    } else if (v && a == "--mount") {
      char why[320];
      if (!aware::board::parse_mount(argv[++i], &cfg.mount, why, sizeof why)) {
        std::fprintf(stderr, "aware-hil: %s\n", why);
        return 2;
      }
    } else if (v && a == "--obs") {
      char why[320];
      if (!aware::board::parse_observability(argv[++i], &cfg.observability, why, sizeof why)) {
        std::fprintf(stderr, "aware-hil: %s\n", why);
        return 2;
      }
    } else if (v && a == "--sensor") {
      const aware::models::LidarModel* s = aware::models::sensor_by_name(argv[++i]);
      if (s == nullptr) {
        std::fprintf(stderr, "aware-hil: unknown sensor '%s' (%s)\n", argv[i], aware::models::kSensorNames);
        return 2;
      }
      cfg.sensor = *s;
    } else if (v && (a == "--duration" || a == "--rig-timeout")) {
      double x = 0.0;
      char why[256];
      if (!aware::parse_real((a + " (s)").c_str(), argv[++i], 0, 1e7, &x, why, sizeof why)) {
        std::fprintf(stderr, "aware-hil: %s\n", why);
        return 2;
      }
      (a == "--duration" ? cfg.duration_s : cfg.rig_timeout_s) = x;
    } else {
      std::fprintf(stderr, "aware-hil: unknown or incomplete option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  aware::board::HilReport r;
  char why[256] = "";
  const int rc = aware::board::run_hil(cfg, &r, why, sizeof(why));
  if (rc != 0) {
    std::fprintf(stderr, "aware-hil: %s\n", why);
    return rc;
  }
  std::printf("{\"major_frames\": %llu, \"deadline_misses\": %llu, \"scans\": %llu, \"imu_rx\": %llu, \"pilot_rx\": %llu, "
              "\"sectors_rx\": %llu, \"setpoints_tx\": %llu, \"frames_malformed\": %llu, \"sector_crc_failures\": %llu, "
              "\"sectors_abandoned\": %llu, \"duplicates\": %llu, \"points_dropped\": %llu, \"odometry_tx\": %llu, "
              "\"odometry_latency_p99_us\": %.0f, \"odometry_latency_max_us\": %lld, \"odometry_own_latency_p99_us\": %.0f, "
              "\"odometry_own_latency_max_us\": %lld, \"record_records\": %llu, "
              "\"record_dropped\": %llu, \"record_bytes\": %llu, \"record_queue_high_water\": %zu}\n",
              (unsigned long long)r.major_frames, (unsigned long long)r.deadline_misses, (unsigned long long)r.scans,
              (unsigned long long)r.imu_rx, (unsigned long long)r.pilot_rx, (unsigned long long)r.sectors_rx,
              (unsigned long long)r.setpoints_tx, (unsigned long long)r.frames_malformed,
              (unsigned long long)r.sector_crc_failures, (unsigned long long)r.sectors_abandoned,
              (unsigned long long)r.duplicates, (unsigned long long)r.points_dropped, (unsigned long long)r.odometry_tx,
              r.odometry_latency_p99_us(), (long long)r.odometry_latency_max_us, r.odometry_own_latency_p99_us(),
              (long long)r.odometry_own_latency_max_us, (unsigned long long)r.record_records,
              (unsigned long long)r.record_dropped, (unsigned long long)r.record_bytes, r.record_queue_high_water);
  return 0;
}
