#include "board/fc-n305/fc_config.hpp"

#include <cstdint>
#include <sstream>

#include "board/common/options.hpp"
#include "core/parse.hpp"

namespace aware::board::fc {

const char* const kDefaults =
    "# aware-fc configuration (key = value; '#' starts a comment). Defaults shown.\n"
    "can = socketcan:can0      # or udp[:GROUP[:PORT[:TTL]]] for a bench without SocketCAN\n"
    "method = static:500       # static:LAMBDA, fixed-slow, fixed-fast, rule, aware\n"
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
    "estimate_calibration = off  # or rotation,translation,time (any of them): refined online by the LIO\n"
    "observability = default   # or KEY=V,... as aware sim --obs (rotation_prior_rad=0.002,...): the score's options\n"
    "record = off              # or FILE.mcap (strftime fields: /var/log/aware/%Y%m%d-%H%M%S.mcap): inputs and outputs\n";

namespace {

// The keys in the order the effective configuration lists them.
const char* const kKeyOrder[] = {"can",         "method",        "policy",        "sensor",
                                 "cpu",         "priority",      "lock_memory",   "duration",
                                 "rig_timeout", "lidar_rpy_deg", "lidar_xyz_m",   "lidar_time_offset_ms",
                                 "imu_rpy_deg", "estimate_calibration", "observability", "record"};

std::string trim(const std::string& t) {
  const auto a = t.find_first_not_of(" \t\r"), b = t.find_last_not_of(" \t\r");
  return a == std::string::npos ? std::string() : t.substr(a, b - a + 1);
}

const std::string& value_of(const FcKeys& k, const char* key) {
  static const std::string kNone;
  const auto it = k.value.find(key);
  return it == k.value.end() ? kNone : it->second;
}

std::string origin_of(const FcKeys& k, const char* key) {
  const auto it = k.origin.find(key);
  return it == k.origin.end() ? std::string("default") : it->second;
}

// "ORIGIN: KEY must be ..., got 'VALUE'" (strict: the whole value is the number, in range).
bool number(const FcKeys& k, const char* key, double lo, double hi, bool integer, double* out, std::string* error) {
  const std::string& v = value_of(k, key);
  char why[256];
  std::int64_t n = 0;
  const bool ok = integer ? parse_int(key, v.c_str(), static_cast<std::int64_t>(lo), static_cast<std::int64_t>(hi),
                                      &n, why, sizeof why)
                          : parse_real(key, v.c_str(), lo, hi, out, why, sizeof why);
  if (!ok) {
    *error = origin_of(k, key) + ": " + why;
    return false;
  }
  if (integer) *out = static_cast<double>(n);
  return true;
}

}  // namespace

FcKeys default_keys() {
  FcKeys k;
  std::istringstream in(kDefaults);
  std::string line, error;
  while (std::getline(in, line)) (void)parse_line(line, "default", &k, &error);
  return k;
}

bool parse_line(const std::string& line, const std::string& origin, FcKeys* keys, std::string* error) {
  if (line.find('\0') != std::string::npos) {  // a NUL would cut the value short where it is read as a C string
    *error = "a NUL byte in the line";
    return false;
  }
  const std::string s = line.substr(0, line.find('#'));
  if (trim(s).empty()) return true;
  const auto eq = s.find('=');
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
  keys->value[k] = v;
  keys->origin[k] = origin;
  return true;
}

bool parse_text(const std::string& text, const std::string& name, FcKeys* keys, std::string* error) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::string where = name + ":" + std::to_string(n);
    if (!parse_line(line, where, keys, error)) {
      *error = where + ": " + *error;
      return false;
    }
  }
  return true;
}

bool resolve(const FcKeys& keys, FcConfig* out, std::string* error) {
  FcConfig c;
  double cpu = 0, priority = 0;
  if (!number(keys, "cpu", -1, 1023, true, &cpu, error) || !number(keys, "priority", 0, 99, true, &priority, error) ||
      !number(keys, "duration", 0, 1e7, false, &c.duration_s, error) ||
      !number(keys, "rig_timeout", 0, 1e6, false, &c.rig_timeout_s, error)) {
    return false;
  }
  c.cpu = static_cast<int>(cpu);
  c.priority = static_cast<int>(priority);
  const std::string& lock = value_of(keys, "lock_memory");
  if (lock != "true" && lock != "false") {
    *error = origin_of(keys, "lock_memory") + ": lock_memory must be true or false, got '" + lock + "'";
    return false;
  }
  c.lock_memory = lock == "true";
  for (const char* k : {"lidar_rpy_deg", "lidar_xyz_m", "lidar_time_offset_ms", "imu_rpy_deg", "estimate_calibration"}) {
    char why[256];
    if (!models::set_mount_key(&c.mount, k, value_of(keys, k).c_str(), why, sizeof why)) {
      *error = origin_of(keys, k) + ": " + why;
      return false;
    }
  }
  c.sensor = models::sensor_by_name(value_of(keys, "sensor").c_str());
  if (c.sensor == nullptr) {
    *error = origin_of(keys, "sensor") + ": unknown sensor '" + value_of(keys, "sensor") + "' (" +
             models::kSensorNames + ")";
    return false;
  }
  c.method = value_of(keys, "method");
  {
    StackConfig probe;
    char why[256];
    if (!configure_method(c.method.c_str(), &probe, why, sizeof why)) {
      *error = origin_of(keys, "method") + ": " + why;
      return false;
    }
  }
  if (const std::string& o = value_of(keys, "observability"); o != "default") {
    char why[320];
    if (!parse_observability(o.c_str(), &c.observability, why, sizeof why)) {
      *error = origin_of(keys, "observability") + ": " + why;
      return false;
    }
  }
  c.can = value_of(keys, "can");
  c.policy = value_of(keys, "policy");
  c.record = value_of(keys, "record") == "off" ? std::string() : value_of(keys, "record");
  c.effective = "# aware-fc configuration in effect\n";
  for (const char* k : kKeyOrder) c.effective += std::string(k) + " = " + value_of(keys, k) + "\n";
  *out = c;
  return true;
}

}  // namespace aware::board::fc
