// aware-fc: the flight-computer board (Intel N305 class). The AWARE-RT executive with every input
// and output over CAN, in an absolute-time periodic loop (clock_nanosleep to each 5 ms minor
// frame), memory locked and prefaulted, pinned to a core, on SCHED_FIFO. Where the system does not
// permit a step it warns and flies on without it.
//
//   aware-fc [--config FILE] [key=value ...]     run the executive (keys as in the file)
//   aware-fc --jitter SECONDS [key=value ...]    cyclictest-style wake-up latency of the loop
//   aware-fc --print-config [--config FILE] [key=value ...]   the configuration in effect, as a file
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "board/common/options.hpp"
#include "board/fc-n305/rt_setup.hpp"
#include "board/hil/hil.hpp"
#include "core/parse.hpp"

namespace {

const char* kDefaults =
    "# aware-fc configuration (key = value; '#' starts a comment). Defaults shown.\n"
    "can = socketcan:can0      # or udp[:GROUP[:PORT[:TTL]]] for a bench without SocketCAN\n"
    "method = static:500       # static:LAMBDA, fixed-slow, fixed-fast, aware\n"
    "policy = models/policy/aware.int8   # for method = aware\n"
    "sensor = avia             # avia, mid70, mid360\n"
    "cpu = 1                   # pin the executive to this core (-1: no pinning)\n"
    "priority = 80             # SCHED_FIFO priority (0: normal scheduler)\n"
    "lock_memory = true        # mlockall\n"
    "duration = 0              # seconds; 0 = until the rig/FC heartbeat stops or SIGTERM\n"
    "rig_timeout = 3           # seconds without the other node's heartbeat before ending (0: never)\n"
    "lidar_rpy_deg = 0,0,0     # LiDAR mount: roll,pitch,yaw (deg; pitch > 0 looks down)\n"
    "lidar_xyz_m = 0,0,0       # LiDAR origin in the body frame (m; x forward, y left, z up)\n"
    "lidar_time_offset_ms = 0  # true scan time = its stamp + this\n"
    "imu_rpy_deg = 0,0,0       # IMU orientation in the body frame (deg)\n"
    "estimate_calibration = off  # or rotation,translation,time (any of them): refined online by the LIO\n";

// The keys in the order --print-config writes them.
const char* kKeyOrder[] = {"can", "method", "policy", "sensor", "cpu", "priority", "lock_memory", "duration",
                           "rig_timeout", "lidar_rpy_deg", "lidar_xyz_m", "lidar_time_offset_ms", "imu_rpy_deg",
                           "estimate_calibration"};

// Where each key's value came from ("FILE:LINE", "command line" or "default"), for the errors.
using Origins = std::map<std::string, std::string>;

bool parse_kv(const std::string& line, const std::string& origin, std::map<std::string, std::string>* kv,
              Origins* origins, std::string* error) {
  if (line.find('\0') != std::string::npos) {  // a NUL would cut the value short where it is read as a C string
    *error = "a NUL byte in the line";
    return false;
  }
  std::string s = line.substr(0, line.find('#'));
  const auto eq = s.find('=');
  const auto trim = [](std::string t) {
    const auto a = t.find_first_not_of(" \t\r"), b = t.find_last_not_of(" \t\r");
    return a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
  };
  if (trim(s).empty()) return true;
  if (eq == std::string::npos) {
    *error = "expected key = value, got '" + trim(s) + "'";
    return false;
  }
  const std::string k = trim(s.substr(0, eq)), v = trim(s.substr(eq + 1));
  bool known = false;
  for (const char* kk : kKeyOrder) known = known || k == kk;
  if (!known) {
    *error = "unknown key '" + k + "'";
    return false;
  }
  (*kv)[k] = v;
  (*origins)[k] = origin;
  return true;
}

// "ORIGIN: KEY must be ..., got 'VALUE'" (strict: the whole value is the number, in range).
bool number(const std::map<std::string, std::string>& kv, const Origins& origins, const char* key, double lo,
            double hi, bool integer, double* out, std::string* error) {
  const auto it = kv.find(key);
  if (it == kv.end()) return true;
  char why[256];
  std::int64_t n = 0;
  const bool ok = integer ? aware::parse_int(key, it->second.c_str(), static_cast<std::int64_t>(lo),
                                             static_cast<std::int64_t>(hi), &n, why, sizeof why)
                          : aware::parse_real(key, it->second.c_str(), lo, hi, out, why, sizeof why);
  if (!ok) {
    *error = origins.at(key) + ": " + why;
    return false;
  }
  if (integer) *out = static_cast<double>(n);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::map<std::string, std::string> kv;
  Origins origins;
  std::string error;
  {
    std::istringstream d(kDefaults);
    std::string line;
    while (std::getline(d, line)) (void)parse_kv(line, "default", &kv, &origins, &error);
  }
  double jitter_s = 0;
  bool print_config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("usage: aware-fc [--config FILE] [--jitter SECONDS] [--print-config] [key=value ...]\n"
                  "  The flight-computer board: the executive over CAN in an absolute-time periodic loop,\n"
                  "  memory locked, pinned, SCHED_FIFO (warns and continues where not permitted).\n"
                  "  --jitter S: measure the periodic loop's wake-up latency for S seconds (5 ms period) and exit.\n"
                  "  Configuration keys (file or command line):\n%s", kDefaults);
      return 0;
    } else if (a == "--print-config") {
      print_config = true;
    } else if (a == "--config" && i + 1 < argc) {
      std::ifstream f(argv[++i]);
      std::error_code ec;
      if (!f || std::filesystem::is_directory(argv[i], ec)) {
        std::fprintf(stderr, "aware-fc: %s: cannot open the configuration file\n", argv[i]);
        return 2;
      }
      std::string line;
      int n = 0;
      while (std::getline(f, line)) {
        ++n;
        if (!parse_kv(line, std::string(argv[i]) + ":" + std::to_string(n), &kv, &origins, &error)) {
          std::fprintf(stderr, "aware-fc: %s:%d: %s\n", argv[i], n, error.c_str());
          return 2;
        }
      }
    } else if (a == "--jitter" && i + 1 < argc) {
      char why[256];
      if (!aware::parse_real("--jitter (s)", argv[++i], 0.001, 3600, &jitter_s, why, sizeof why)) {
        std::fprintf(stderr, "aware-fc: %s\n", why);
        return 2;
      }
    } else if (a.find('=') != std::string::npos) {
      if (!parse_kv(a, "command line", &kv, &origins, &error)) {
        std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware-fc: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  double cpu = 1, priority = 80, duration = 0, rig_timeout = 3;
  // Everything is validated before --print-config answers: it is the preflight check.
  if (!number(kv, origins, "cpu", -1, 1023, true, &cpu, &error) ||
      !number(kv, origins, "priority", 0, 99, true, &priority, &error) ||
      !number(kv, origins, "duration", 0, 1e7, false, &duration, &error) ||
      !number(kv, origins, "rig_timeout", 0, 1e6, false, &rig_timeout, &error)) {
    std::fprintf(stderr, "aware-fc: %s\n", error.c_str());
    return 2;
  }
  if (kv["lock_memory"] != "true" && kv["lock_memory"] != "false") {
    std::fprintf(stderr, "aware-fc: %s: lock_memory must be true or false, got '%s'\n", origins["lock_memory"].c_str(),
                 kv["lock_memory"].c_str());
    return 2;
  }
  aware::models::SensorMount mount;
  for (const char* k : {"lidar_rpy_deg", "lidar_xyz_m", "lidar_time_offset_ms", "imu_rpy_deg", "estimate_calibration"}) {
    char why[256];
    if (!aware::models::set_mount_key(&mount, k, kv[k].c_str(), why, sizeof why)) {
      std::fprintf(stderr, "aware-fc: %s: %s\n", origins[k].c_str(), why);
      return 2;
    }
  }
  if (aware::models::sensor_by_name(kv["sensor"].c_str()) == nullptr) {
    std::fprintf(stderr, "aware-fc: %s: unknown sensor '%s' (%s)\n", origins["sensor"].c_str(), kv["sensor"].c_str(),
                 aware::models::kSensorNames);
    return 2;
  }
  {
    aware::board::StackConfig probe;
    char why[256];
    if (!aware::board::configure_method(kv["method"].c_str(), &probe, why, sizeof why)) {
      std::fprintf(stderr, "aware-fc: %s: %s\n", origins["method"].c_str(), why);
      return 2;
    }
  }
  // The configuration in effect: --print-config writes it (a file that parses back), and every run
  // starts by echoing it.
  std::string effective = "# aware-fc configuration in effect\n";
  for (const char* k : kKeyOrder) effective += std::string(k) + " = " + kv[k] + "\n";
  if (print_config) {
    std::printf("%s", effective.c_str());
    return 0;
  }
  std::fprintf(stderr, "%s", effective.c_str());
  aware::board::fc::RtConfig rt;
  rt.cpu = static_cast<int>(cpu);
  rt.priority = static_cast<int>(priority);
  rt.lock_memory = kv["lock_memory"] == "true";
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
  cfg.can = kv["can"].c_str();
  cfg.method = kv["method"].c_str();
  cfg.policy_file = kv["policy"].c_str();
  const aware::models::LidarModel* sensor = aware::models::sensor_by_name(kv["sensor"].c_str());
  if (sensor == nullptr) {
    std::fprintf(stderr, "aware-fc: unknown sensor '%s' (%s)\n", kv["sensor"].c_str(), aware::models::kSensorNames);
    return 2;
  }
  cfg.sensor = *sensor;
  cfg.mount = mount;
  cfg.duration_s = duration;
  cfg.rig_timeout_s = rig_timeout > 0 ? rig_timeout : 1e9;
  cfg.periodic = true;
  aware::board::HilReport rep;
  char why[256] = "";
  const int rc = aware::board::run_hil(cfg, &rep, why, sizeof(why));
  if (rc != 0) {
    std::fprintf(stderr, "aware-fc: %s\n", why);
    return rc;
  }
  std::printf("{\"major_frames\": %llu, \"deadline_misses\": %llu, \"scans\": %llu, \"setpoints_tx\": %llu, "
              "\"wakeups\": %llu, \"wakeup_late_us_mean\": %.1f, \"wakeup_late_us_max\": %.1f}\n",
              (unsigned long long)rep.major_frames, (unsigned long long)rep.deadline_misses,
              (unsigned long long)rep.scans, (unsigned long long)rep.setpoints_tx, (unsigned long long)rep.wakeups,
              rep.wakeups ? rep.wakeup_late_sum_ns * 1e-3 / rep.wakeups : 0.0, rep.wakeup_late_max_ns * 1e-3);
  return 0;
}
