// `aware hil-bridge`: flags for tools/hil/bridge.
#include <cstdio>
#include <string>
#include <vector>

#include "board/common/options.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/hil/bridge.hpp"

namespace aware::tools {

int cmd_hil_bridge(const std::vector<std::string>& args) {
  const char* usage =
      "usage: aware hil-bridge --out DIR [--can SPEC] [--scene NAME|map:PATH] [--seed K] [--duration SECONDS]\n"
      "                        [--pilot expert|wall-push] [--sensor avia|mid70|mid360] [--mount KEYS|FILE]\n"
      "                        [--realism ideal|nominal|harsh|FILE] [--lidar-points N]\n"
      "                        [--drop P] [--duplicate P] [--corrupt P] [--pilot-loss] [--progress]\n"
      "  The simulated rig for aware-hil over CAN (default udp): real-time IMU, pilot and LiDAR out,\n"
      "  setpoints in; writes DIR/metrics.json, gt.tum, est.tum like aware sim. --lidar-points: points per\n"
      "  scan on the bus (default 3500, about half of 5 Mbit/s; 1600 for 2 Mbit/s: aware can load).\n"
      "  Faults: drop / duplicate / corrupt a fraction P of outgoing frames; --pilot-loss withholds the\n"
      "  pilot for 2 s at mid-flight. Start aware-hil first; the bridge waits 5 s for its heartbeat.\n"
      "  --record FILE.mcap: what the rig sent (IMU, pilot, scans as aware-hil assembles them) and the\n"
      "  truth at every scan end; aware replay FILE.mcap --method M flies a stack on it (APE against the truth).\n";
  hil::BridgeConfig cfg;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool v = i + 1 < args.size();
    double x = 0;
    if (a == "--help" || a == "-h") {
      std::printf("%s", usage);
      return 0;
    } else if (a == "--progress") {
      cfg.progress = true;
    } else if (a == "--pilot-loss") {
      cfg.pilot_loss = true;
    } else if (v && a == "--out") {
      cfg.out_dir = args[++i];
    } else if (v && a == "--record") {
      cfg.record_file = args[++i];
    } else if (v && a == "--can") {
      cfg.can = args[++i];
    } else if (v && a == "--scene") {
      cfg.scene = args[++i];
    } else if (v && a == "--pilot") {
      cfg.pilot = args[++i];
      if (cfg.pilot != "expert" && cfg.pilot != "wall-push") {
        std::fprintf(stderr, "aware hil-bridge: --pilot must be expert or wall-push\n");
        return 2;
      }
    } else if (v && a == "--realism") {
      std::string error;
      if (!sim::load_realism(args[++i], &cfg.realism, &error)) {
        std::fprintf(stderr, "aware hil-bridge: %s\n", error.c_str());
        return 2;
      }
    } else if (v && a == "--mount") {
      char why[320];
      if (!board::parse_mount(args[++i].c_str(), &cfg.mount, why, sizeof why)) {
        std::fprintf(stderr, "aware hil-bridge: %s\n", why);
        return 2;
      }
    } else if (v && a == "--sensor") {
      const models::LidarModel* s = sensor_by_name(args[++i]);
      if (s == nullptr) {
        std::fprintf(stderr, "aware hil-bridge: unknown sensor '%s'\n", args[i].c_str());
        return 2;
      }
      cfg.sensor = *s;
    } else if (v && a == "--seed") {
      if (!parse_integer("aware hil-bridge", a, args[++i], 0, INT64_MAX, &cfg.seed)) return 2;
    } else if (v && a == "--duration") {
      if (!parse_number("aware hil-bridge", a, args[++i], 1, 1e5, &cfg.duration_s)) return 2;
    } else if (v && a == "--lidar-points") {
      if (!parse_integer("aware hil-bridge", a, args[++i], 100, 100000, &cfg.lidar_points)) return 2;
    } else if (v && (a == "--drop" || a == "--duplicate" || a == "--corrupt")) {
      if (!parse_number("aware hil-bridge", a, args[++i], 0, 0.5, &x)) return 2;
      (a == "--drop" ? cfg.drop : a == "--duplicate" ? cfg.duplicate : cfg.corrupt) = x;
    } else {
      std::fprintf(stderr, "aware hil-bridge: unknown or incomplete option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  std::string error;
  const int rc = hil::run_bridge(cfg, &error);
  if (rc != 0) std::fprintf(stderr, "aware hil-bridge: %s\n", error.c_str());
  return rc;
}

}  // namespace aware::tools
