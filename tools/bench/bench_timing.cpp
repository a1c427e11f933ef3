// `aware bench timing [--frames N] [--scene S] [--method M] [--sensor S] [--policy F] [--json]`:
// the whole executive (LIO, panorama, observability, policy, corridor, MPC, output, health) on
// simulated inputs, one core, in lockstep with the simulator: per-task p50/p99/max against the
// task table's budgets, frame and decision-loop figures, heap allocations inside cycles and
// deadline misses. The simulator's own time is not counted (it runs between frames).
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include "board/common/options.hpp"
#include "tools/sil/flight.hpp"
#include "tools/alloc/alloc_counter.hpp"
#include "tools/bench/odometry_bus.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"

namespace aware::tools {

int bench_timing(const std::vector<std::string>& args) {
  double frames = 600;
  bool json = false;
  sil::SilConfig cfg;
  cfg.scene = "tunnel";
  cfg.method = "static:500";
  // A group and port of this process's own, so that two benchmarks on one host do not meet.
  std::string odometry_bus = "udp:239.74.163.41:" + std::to_string(40000 + ::getpid() % 20000);
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool v = i + 1 < args.size();
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: aware bench timing [--frames N] [--scene NAME|map:PATH] [--method METHOD] [--sensor S]\n"
          "                          [--policy FILE] [--seed K] [--obs KEY=V,...] [--odometry-bus SPEC|off]\n"
          "                          [--json]\n"
          "  Runs the whole executive for N LiDAR frames (default 600, after the 1.5 s hover) on simulated\n"
          "  inputs (default: tunnel, static:500, Avia) and reports per-task p50/p99/max against budget,\n"
          "  the frame (all major tasks) and the decision loop (everything but LIO), heap allocations\n"
          "  made inside cycles and deadline misses. Targets: decision p99 <= 3 ms, frame p99 <= 15 ms,\n"
          "  max <= 25 ms, no allocations, no misses. --obs: the observability score's options (aware sim --obs).\n"
          "  Meanwhile the boards' ODOMETRY thread runs on a CAN bus (default a private UDP multicast group on\n"
          "  this host): a rig thread sends IMU frames at 200 Hz, a listener takes the ODOMETRY frames;\n"
          "  odometry_bus_latency_us_* is their age from the IMU stamp (target p99 <= 1 ms), _own_us_p99 the\n"
          "  thread's part. Where the bus cannot open, odometry_bus_skipped says why.\n");
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (v && a == "--frames") {
      if (!parse_integer("aware bench timing", a, args[++i], 10, 1000000, &frames)) return 2;
    } else if (v && a == "--scene") {
      cfg.scene = args[++i];
    } else if (v && a == "--method") {
      cfg.method = args[++i];
    } else if (v && a == "--policy") {
      cfg.policy_file = args[++i];
    } else if (v && a == "--seed") {
      if (!parse_integer("aware bench timing", a, args[++i], 0, INT64_MAX, &cfg.seed)) return 2;
    } else if (v && a == "--obs") {
      char why[256] = "";
      if (!board::parse_observability(args[++i].c_str(), &cfg.observability, why, sizeof why)) {
        std::fprintf(stderr, "aware bench timing: %s\n", why);
        return 2;
      }
    } else if (v && a == "--odometry-bus") {
      odometry_bus = args[++i];
    } else if (v && a == "--sensor") {
      const models::LidarModel* s = sensor_by_name(args[++i]);
      if (s == nullptr) {
        std::fprintf(stderr, "aware bench timing: unknown sensor '%s' (avia, mid70, mid360)\n", args[i].c_str());
        return 2;
      }
      cfg.sensor = *s;
    } else {
      std::fprintf(stderr, "aware bench timing: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  cfg.duration_s = frames * 0.1;
  OdometryBusProbe probe;
  std::string bus_why;
  const bool bus_on = odometry_bus != "off" && probe.start(odometry_bus, &bus_why);
  cfg.out_dir = "/tmp/aware_bench_timing_" + std::to_string(::getpid());
  std::string error;
  test::reset_alloc_counts();
  const int rc = sil::run_sil(cfg, &error);
  const test::AllocCounts allocs = test::alloc_counts();
  probe.stop();
  if (rc == 2) {
    std::fprintf(stderr, "aware bench timing: %s\n", error.c_str());
    return 2;
  }
  std::ifstream f(cfg.out_dir + "/timing.json");
  std::stringstream ss;
  ss << f.rdbuf();
  std::string t = ss.str();
  const auto close = t.rfind('}');
  if (t.empty() || close == std::string::npos) {
    std::fprintf(stderr, "aware bench timing: the flight wrote no timing.json\n");
    return 1;
  }
  std::ostringstream extra;
  extra << ", \"heap_allocations\": ";
  if (test::alloc_counting()) {
    extra << allocs.in_cycle;
  } else {
    extra << "null";
  }
  extra << ", \"scene\": \"" << cfg.scene << "\", \"method\": \"" << cfg.method << "\", \"sensor\": \""
        << cfg.sensor.name << "\", \"out_dir\": \"" << cfg.out_dir << "\"";
  if (bus_on) {
    extra << probe.json_fields();
  } else {
    extra << ", \"odometry_bus_skipped\": \"" << (odometry_bus == "off" ? "--odometry-bus off" : bus_why) << "\"";
  }
  t.insert(close, extra.str());
  if (json) {
    std::printf("%s", t.c_str());
  } else {
    std::printf("%s\n(the flight's files are in %s)\n", t.c_str(), cfg.out_dir.c_str());
  }
  return rc;
}

}  // namespace aware::tools
