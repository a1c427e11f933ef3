// aware-fc: the flight-computer board (Intel N305 class). The AWARE-RT executive with every input
// and output over CAN, in an absolute-time periodic loop (clock_nanosleep to each 5 ms minor
// frame), memory locked and prefaulted, pinned to a core, on SCHED_FIFO. Where the system does not
// permit a step it warns and flies on without it.
//
//   aware-fc [--config FILE] [key=value ...]     run the executive (keys as in the file)
//   aware-fc --jitter SECONDS [key=value ...]    cyclictest-style wake-up latency of the loop
//   aware-fc --print-config [--config FILE] [key=value ...]   the configuration in effect, as a file
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "board/fc-n305/fc_config.hpp"
#include "board/fc-n305/rt_setup.hpp"
#include "board/hil/hil.hpp"
#include "core/parse.hpp"

namespace fc = aware::board::fc;

int main(int argc, char** argv) {
  fc::FcKeys keys = fc::default_keys();
  std::string error;
  double jitter_s = 0;
  bool print_config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("usage: aware-fc [--config FILE] [--jitter SECONDS] [--print-config] [key=value ...]\n"
                  "  The flight-computer board: the executive over CAN in an absolute-time periodic loop,\n"
                  "  memory locked, pinned, SCHED_FIFO (warns and continues where not permitted).\n"
                  "  --jitter S: measure the periodic loop's wake-up latency for S seconds (5 ms period) and exit.\n"
                  "  Configuration keys (file or command line):\n%s", fc::kDefaults);
      return 0;
    } else if (a == "--print-config") {
      print_config = true;
    } else if (a == "--config" && i + 1 < argc) {
      std::ifstream f(argv[++i], std::ios::binary);
      std::error_code ec;
      if (!f || !std::filesystem::is_regular_file(argv[i], ec)) {
        std::fprintf(stderr, "aware-fc: %s: cannot open the configuration file (a regular file)\n", argv[i]);
        return 2;
      }
      if (std::filesystem::file_size(argv[i], ec) > fc::kMaxFileBytes) {
        std::fprintf(stderr, "aware-fc: %s: larger than %zu bytes; not a configuration file\n", argv[i],
                     fc::kMaxFileBytes);
        return 2;
      }
      std::ostringstream text;
      text << f.rdbuf();
      if (!fc::parse_text(text.str(), argv[i], &keys, &error)) {
        std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
        return 2;
      }
    } else if (a == "--record" && i + 1 < argc) {  // the same as record=FILE
      if (!fc::parse_line(std::string("record = ") + argv[++i], "command line", &keys, &error)) {
        std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
        return 2;
      }
    } else if (a == "--jitter" && i + 1 < argc) {
      char why[256];
      if (!aware::parse_real("--jitter (s)", argv[++i], 0.001, 3600, &jitter_s, why, sizeof why)) {
        std::fprintf(stderr, "aware-fc: %s\n", why);
        return 2;
      }
    } else if (a.find('=') != std::string::npos) {
      if (!fc::parse_line(a, "command line", &keys, &error)) {
        std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware-fc: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  // Everything is validated before --print-config answers: it is the preflight check. The
  // configuration in effect is a file that parses back; every run starts by echoing it.
  fc::FcConfig c;
  if (!fc::resolve(keys, &c, &error)) {
    std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
    return 2;
  }
  if (print_config) {
    std::printf("%s", c.effective.c_str());
    return 0;
  }
  std::fprintf(stderr, "%s", c.effective.c_str());
  aware::board::fc::RtConfig rt;
  rt.cpu = c.cpu;
  rt.priority = c.priority;
  rt.lock_memory = c.lock_memory;
  const auto r = aware::board::fc::setup_realtime(rt);
  std::fprintf(stderr, "aware-fc: memory locked %s, pinned %s, SCHED_FIFO %s\n", r.memory_locked ? "yes" : "no",
               r.pinned ? "yes" : "no", r.realtime ? "yes" : "no");
  if (jitter_s > 0) {
    const auto j = aware::board::fc::measure_jitter(jitter_s, 5000);
    std::printf("{\"period_us\": 5000, \"samples\": %ld, \"latency_us_min\": %.1f, \"latency_us_mean\": %.1f, "
                "\"latency_us_p99\": %.1f, \"latency_us_max\": %.1f, \"realtime\": %s, \"pinned\": %s}\n",
                j.samples, j.min_us, j.mean_us, j.p99_us, j.max_us, r.realtime ? "true" : "false",
                r.pinned ? "true" : "false");
    return 0;
  }
  aware::board::HilConfig cfg;
  cfg.can = c.can.c_str();
  cfg.method = c.method.c_str();
  cfg.policy_file = c.policy.c_str();
  cfg.sensor = *c.sensor;
  cfg.mount = c.mount;
  cfg.observability = c.observability;
  cfg.duration_s = c.duration_s;
  cfg.rig_timeout_s = c.rig_timeout_s > 0 ? c.rig_timeout_s : 1e9;
  cfg.periodic = true;
  // A recording per flight: strftime's fields in the name take the start time (local).
  std::string record = c.record;
  if (record.find('%') != std::string::npos) {
    char name[1024];
    const std::time_t now = std::time(nullptr);
    std::tm local{};
    if (localtime_r(&now, &local) == nullptr || std::strftime(name, sizeof name, record.c_str(), &local) == 0) {
      std::fprintf(stderr, "aware-fc: record = %s: cannot expand the time fields\n", record.c_str());
      return 2;
    }
    record = name;
    std::fprintf(stderr, "aware-fc: recording to %s\n", record.c_str());
  }
  cfg.record_file = record.empty() ? nullptr : record.c_str();
  aware::board::HilReport rep;
  char why[256] = "";
  const int rc = aware::board::run_hil(cfg, &rep, why, sizeof(why));
  if (rc != 0) {
    std::fprintf(stderr, "aware-fc: %s\n", why);
    return rc;
  }
  std::printf("{\"major_frames\": %llu, \"deadline_misses\": %llu, \"scans\": %llu, \"setpoints_tx\": %llu, "
              "\"wakeups\": %llu, \"wakeup_late_us_mean\": %.1f, \"wakeup_late_us_max\": %.1f, \"odometry_tx\": %llu, "
              "\"odometry_latency_p99_us\": %.0f, \"odometry_own_latency_p99_us\": %.0f, \"odometry_own_latency_max_us\": %lld, "
              "\"record_bytes\": %llu, \"record_dropped\": %llu}\n",
              (unsigned long long)rep.major_frames, (unsigned long long)rep.deadline_misses,
              (unsigned long long)rep.scans, (unsigned long long)rep.setpoints_tx, (unsigned long long)rep.wakeups,
              rep.wakeups ? rep.wakeup_late_sum_ns * 1e-3 / rep.wakeups : 0.0, rep.wakeup_late_max_ns * 1e-3,
              (unsigned long long)rep.odometry_tx, rep.odometry_latency_p99_us(), rep.odometry_own_latency_p99_us(),
              (long long)rep.odometry_own_latency_max_us, (unsigned long long)rep.record_bytes,
              (unsigned long long)rep.record_dropped);
  return 0;
}
