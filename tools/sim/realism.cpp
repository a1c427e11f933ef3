#include "tools/sim/realism.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace aware::sim {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Every key of a realism file: its field, the file unit's scale to SI, its bounds, and whether it
// is a magnitude (a non-zero magnitude makes the profile non-ideal; the others shape a process).
struct Key {
  const char* name;
  double Realism::*field;
  double scale, min, max;
  bool magnitude;
};
constexpr Key kKeys[] = {
    {"lidar_time_offset_ms", &Realism::lidar_time_offset_s, 1e-3, -100.0, 100.0, true},
    {"scan_stamp_jitter_ms", &Realism::scan_stamp_jitter_s, 1e-3, 0.0, 20.0, true},
    {"point_stamp_jitter_us", &Realism::point_stamp_jitter_s, 1e-6, 0.0, 1000.0, true},
    {"extrinsic_rotation_error_deg", &Realism::extrinsic_rotation_error_rad, kDeg, 0.0, 10.0, true},
    {"extrinsic_translation_error_mm", &Realism::extrinsic_translation_error_m, 1e-3, 0.0, 200.0, true},
    {"gyro_scale_error_pct", &Realism::gyro_scale_error, 1e-2, 0.0, 10.0, true},
    {"accel_scale_error_pct", &Realism::accel_scale_error, 1e-2, 0.0, 10.0, true},
    {"gyro_cross_axis_pct", &Realism::gyro_cross_axis, 1e-2, 0.0, 10.0, true},
    {"accel_cross_axis_pct", &Realism::accel_cross_axis, 1e-2, 0.0, 10.0, true},
    {"gyro_turn_on_bias_deg_s", &Realism::gyro_turn_on_bias_rps, kDeg, 0.0, 10.0, true},
    {"accel_turn_on_bias_mg", &Realism::accel_turn_on_bias_mps2, 1e-3 * kGravity_mps2, 0.0, 200.0, true},
    {"gyro_bias_instability_deg_h", &Realism::gyro_bias_instability_rps, kDeg / 3600.0, 0.0, 1000.0, true},
    {"accel_bias_instability_ug", &Realism::accel_bias_instability_mps2, 1e-6 * kGravity_mps2, 0.0, 10000.0, true},
    {"bias_correlation_s", &Realism::bias_correlation_s, 1.0, 1.0, 10000.0, false},
    {"warmup_K", &Realism::warmup_K, 1.0, 0.0, 60.0, true},
    {"warmup_tau_s", &Realism::warmup_tau_s, 1.0, 1.0, 10000.0, false},
    {"gyro_bias_tempco_deg_s_per_K", &Realism::gyro_tempco_rps_per_K, kDeg, 0.0, 1.0, false},
    {"accel_bias_tempco_mg_per_K", &Realism::accel_tempco_mps2_per_K, 1e-3 * kGravity_mps2, 0.0, 10.0, false},
    {"gyro_g_sensitivity_deg_s_per_g", &Realism::gyro_g_sensitivity_rps_per_mps2, kDeg / kGravity_mps2, 0.0, 10.0, true},
    {"range_bias_mm", &Realism::range_bias_m, 1e-3, 0.0, 200.0, true},
    {"point_dropout_pct", &Realism::point_dropout, 1e-2, 0.0, 90.0, true},
    {"reflectivity_min_pct", &Realism::reflectivity_min, 1e-2, 0.0, 100.0, true},
    {"reflectivity_max_pct", &Realism::reflectivity_max, 1e-2, 1.0, 100.0, false},
    {"dust_pct", &Realism::dust, 1e-2, 0.0, 50.0, true},
    {"dust_range_m", &Realism::dust_range_m, 1.0, 0.5, 50.0, false},
    {"mass_error_pct", &Realism::mass_error, 1e-2, 0.0, 50.0, true},
    {"drag_error_pct", &Realism::drag_error, 1e-2, 0.0, 90.0, true},
    {"motor_lag_error_pct", &Realism::motor_lag_error, 1e-2, 0.0, 80.0, true},
    {"wind_mps", &Realism::wind_mps, 1.0, 0.0, 20.0, true},
    {"gust_mps", &Realism::gust_mps, 1.0, 0.0, 20.0, true},
    {"gust_tau_s", &Realism::gust_tau_s, 1.0, 0.1, 100.0, false},
};

// The profiles, in the file format. Sources (README "Realism" lists them with the same words):
//  [BMI088] Bosch BMI088 data sheet BST-BMI088-DS001 rev 1.9: gyro zero-rate offset +-1 deg/s,
//           its temperature coefficient +-0.015 deg/s/K, g-sensitivity 0.1 deg/s/g; accelerometer
//           zero-g offset +-20 mg. Sensitivity tolerance (1 %) and cross-axis sensitivity (0.5 %)
//           and the accelerometer offset's temperature coefficient (0.2 mg/K) are the data sheet's
//           typical values as we know them, not re-read from the PDF here.
//  [BMI088 flyer] gyro bias instability < 2 deg/h.
//  [Livox] HAP user manual table 1.2.1: distance system error < +-3 cm at 20 m; false alarm ratio
//           0.01 % at 100 klx; detection ranges at 10 % reflectivity: Avia 190 m, Mid-70 90 m,
//           Mid-360 40 m (models/sensor.hpp), the detection limit scaled by the LiDAR equation.
//  Dust is off in both profiles: the false-alarm figure is for 100 klx of sunlight (underground is
//  dark), and the stack has no spurious-return filter yet (dust_pct = 0.01 already holds the
//  corridor); a FILE can set it.
//  Assumed (no datasheet figure exists; the README says so): stamp offset and jitters, extrinsic
//  errors, accelerometer bias instability, warm-up, dropout, surface reflectivity ranges, dust
//  density, airframe errors, wind and gusts.
// nominal: a well-calibrated vehicle (time sync and extrinsic calibrated, the IMU as shipped, a
// ventilated underground space). harsh: a quick field set-up (host-stamped LiDAR, extrinsic from a
// drawing, cold start, dark and dusty rock, an uncharacterised airframe in a draught).
constexpr const char* kNominal =
    "lidar_time_offset_ms = 1\nscan_stamp_jitter_ms = 0.1\npoint_stamp_jitter_us = 5\n"
    "extrinsic_rotation_error_deg = 0.33\nextrinsic_translation_error_mm = 1.7\n"
    "gyro_scale_error_pct = 1\naccel_scale_error_pct = 1\ngyro_cross_axis_pct = 0.5\naccel_cross_axis_pct = 0.5\n"
    "gyro_turn_on_bias_deg_s = 1\naccel_turn_on_bias_mg = 20\n"
    "gyro_bias_instability_deg_h = 2\naccel_bias_instability_ug = 100\nbias_correlation_s = 100\n"
    "warmup_K = 5\nwarmup_tau_s = 300\ngyro_bias_tempco_deg_s_per_K = 0.015\naccel_bias_tempco_mg_per_K = 0.2\n"
    "gyro_g_sensitivity_deg_s_per_g = 0.1\n"
    "range_bias_mm = 30\npoint_dropout_pct = 1\nreflectivity_min_pct = 10\nreflectivity_max_pct = 80\n"
    "dust_pct = 0\ndust_range_m = 5\n"
    "mass_error_pct = 5\ndrag_error_pct = 20\nmotor_lag_error_pct = 20\nwind_mps = 0.5\ngust_mps = 0.3\ngust_tau_s = 2\n";
constexpr const char* kHarsh =
    "lidar_time_offset_ms = 3\nscan_stamp_jitter_ms = 1\npoint_stamp_jitter_us = 20\n"
    "extrinsic_rotation_error_deg = 1\nextrinsic_translation_error_mm = 5\n"
    "gyro_scale_error_pct = 2\naccel_scale_error_pct = 2\ngyro_cross_axis_pct = 1\naccel_cross_axis_pct = 1\n"
    "gyro_turn_on_bias_deg_s = 2\naccel_turn_on_bias_mg = 40\n"
    "gyro_bias_instability_deg_h = 4\naccel_bias_instability_ug = 200\nbias_correlation_s = 100\n"
    "warmup_K = 20\nwarmup_tau_s = 300\ngyro_bias_tempco_deg_s_per_K = 0.015\naccel_bias_tempco_mg_per_K = 0.2\n"
    "gyro_g_sensitivity_deg_s_per_g = 0.1\n"
    "range_bias_mm = 50\npoint_dropout_pct = 5\nreflectivity_min_pct = 5\nreflectivity_max_pct = 40\n"
    "dust_pct = 0\ndust_range_m = 5\n"
    "mass_error_pct = 15\ndrag_error_pct = 50\nmotor_lag_error_pct = 50\nwind_mps = 2\ngust_mps = 1\ngust_tau_s = 2\n";

std::string trim(const std::string& x) {
  const auto b = x.find_first_not_of(" \t\r"), e = x.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : x.substr(b, e - b + 1);
}

bool set_key(Realism* r, const std::string& k, const std::string& v, std::string* why) {
  const Key* key = nullptr;
  for (const Key& c : kKeys) key = k == c.name ? &c : key;
  if (key == nullptr) {
    *why = "unknown realism key '" + k + "' (aware sim --help lists them)";
    return false;
  }
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x)) {
    *why = k + " needs a number, got '" + v + "'";
    return false;
  }
  if (x < key->min || x > key->max) {
    char b[160];
    std::snprintf(b, sizeof b, " must be within %g .. %g, got '", key->min, key->max);
    *why = k + b + v + "'";
    return false;
  }
  r->*key->field = x * key->scale;
  return true;
}

bool parse(std::istream& in, const std::string& where, Realism* r, std::string* error) {
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    line = line.substr(0, line.find('#'));
    if (trim(line).empty()) continue;
    const auto eq = line.find('=');
    std::string why;
    if (eq == std::string::npos) {
      why = "'" + trim(line) + "' is not key = value";
    } else if (set_key(r, trim(line.substr(0, eq)), trim(line.substr(eq + 1)), &why)) {
      continue;
    }
    *error = where + ":" + std::to_string(n) + ": " + why;
    return false;
  }
  if (r->reflectivity_min > r->reflectivity_max) {
    *error = where + ": reflectivity_min_pct exceeds reflectivity_max_pct";
    return false;
  }
  return true;
}

}  // namespace

bool Realism::is_ideal() const {
  for (const Key& k : kKeys)
    if (k.magnitude && this->*k.field != 0.0) return false;
  return true;
}

bool load_realism(const std::string& spec, Realism* out, std::string* error) {
  Realism r;
  r.name = spec;
  if (spec == "ideal") {
    *out = r;
    return true;
  }
  if (spec == "nominal" || spec == "harsh") {
    std::istringstream in(spec == "nominal" ? kNominal : kHarsh);
    if (!parse(in, spec, &r, error)) return false;
    *out = r;
    return true;
  }
  std::ifstream in(spec);
  if (!in) {
    *error = "--realism: '" + spec + "' is not ideal, nominal, harsh or a readable file";
    return false;
  }
  if (!parse(in, spec, &r, error)) return false;
  *out = r;
  return true;
}

std::string realism_text(const Realism& r) {
  std::string s;
  char b[128];
  for (const Key& k : kKeys) {
    std::snprintf(b, sizeof b, "%s = %.6g\n", k.name, r.*k.field / k.scale);
    s += b;
  }
  return s;
}

std::string realism_json(const Realism& r) {
  std::string s = "{\"profile\": \"" + r.name + "\"";
  char b[128];
  for (const Key& k : kKeys) {
    std::snprintf(b, sizeof b, ", \"%s\": %.6g", k.name, r.*k.field / k.scale);
    s += b;
  }
  return s + "}";
}

Realism randomized(const Realism& range, std::uint64_t seed) {
  Realism r = range;
  std::mt19937_64 rng(seed * 0x94D049BB133111EBull + 0xD0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const Key& k : kKeys) {
    if (k.magnitude && k.field != &Realism::reflectivity_min) r.*k.field = u(rng) * (range.*k.field);
  }
  if (range.reflectivity_min > 0.0) {  // a surface range inside [min, max] of the range profile
    const double a = range.reflectivity_min + u(rng) * (range.reflectivity_max - range.reflectivity_min);
    const double b = range.reflectivity_min + u(rng) * (range.reflectivity_max - range.reflectivity_min);
    r.reflectivity_min = std::min(a, b);
    r.reflectivity_max = std::max(a, b);
  }
  r.name = range.name + "~" + std::to_string(seed);
  return r;
}

models::SensorMount true_mount(const models::SensorMount& believed, const Realism& r, std::uint64_t seed) {
  models::SensorMount m = believed;
  m.lidar_time_offset_s += r.lidar_time_offset_s;
  if (r.extrinsic_rotation_error_rad == 0.0 && r.extrinsic_translation_error_m == 0.0) return m;
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x5EA1);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto direction = [&] {
    Eigen::Vector3d d(n01(rng), n01(rng), n01(rng));
    return d.norm() > 1e-9 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::UnitZ();
  };
  // R_true = R_believed * R_error: the error is a rotation of the LiDAR about its own axes.
  const Eigen::Matrix3d R_err = Eigen::AngleAxisd(r.extrinsic_rotation_error_rad, direction()).toRotationMatrix();
  const Eigen::Matrix3d R = models::R_body_lidar(believed) * R_err;
  const Eigen::Vector3d t = models::t_body_lidar_m(believed) + r.extrinsic_translation_error_m * direction();
  models::rpy_deg_from_rotation(R, m.lidar_rpy_deg);
  for (int i = 0; i < 3; ++i) m.lidar_xyz_m[i] = t[i];
  return m;
}

VehicleErrors draw_vehicle(const Realism& r, const models::LidarModel& sensor, std::uint64_t seed) {
  VehicleErrors v;
  if (r.is_ideal()) return v;
  std::mt19937_64 rng(seed * 0xC2B2AE3D27D4EB4Full + 0x1E);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u11(-1.0, 1.0);
  auto sign = [&] { return u11(rng) < 0.0 ? -1.0 : 1.0; };
  // Scale and cross-axis: M = I + diag(scale errors) + off-diagonal cross-axis terms.
  auto intrinsics = [&](double scale, double cross) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) M(i, j) += (i == j ? scale : cross) * n01(rng);
    return M;
  };
  ImuErrors& e = v.imu;
  e.gyro_M = intrinsics(r.gyro_scale_error, r.gyro_cross_axis);
  e.accel_M = intrinsics(r.accel_scale_error, r.accel_cross_axis);
  for (int i = 0; i < 3; ++i) e.gyro_g_sens(i, i) = sign() * r.gyro_g_sensitivity_rps_per_mps2;
  e.gyro_gm_sigma_rps = r.gyro_bias_instability_rps;
  e.accel_gm_sigma_mps2 = r.accel_bias_instability_mps2;
  e.gm_tau_s = r.bias_correlation_s;
  e.warmup_K = r.warmup_K;
  e.warmup_tau_s = r.warmup_tau_s;
  for (int i = 0; i < 3; ++i) e.gyro_tco_rps_per_K[i] = sign() * r.gyro_tempco_rps_per_K;
  for (int i = 0; i < 3; ++i) e.accel_tco_mps2_per_K[i] = sign() * r.accel_tempco_mps2_per_K;
  e.seed = seed;
  for (int i = 0; i < 3; ++i) v.gyro_bias0_rps[i] = r.gyro_turn_on_bias_rps * n01(rng);
  for (int i = 0; i < 3; ++i) v.accel_bias0_mps2[i] = r.accel_turn_on_bias_mps2 * n01(rng);
  ReturnErrors& re = v.returns;
  re.range_bias_m = r.range_bias_m * u11(rng);
  re.dropout = r.point_dropout;
  re.range_at_10pct_m = r.reflectivity_min > 0.0 ? sensor.range_10pct_m : 0.0;
  re.reflectivity_min = r.reflectivity_min;
  re.reflectivity_max = r.reflectivity_max;
  re.dust = r.dust;
  re.dust_range_max_m = r.dust_range_m;
  re.seed = seed;
  PlantErrors& p = v.plant;
  p.mass_scale = 1.0 + r.mass_error * u11(rng);
  p.drag_scale = 1.0 + r.drag_error * u11(rng);
  p.motor_tau_scale = 1.0 + r.motor_lag_error * u11(rng);
  const double wind_dir = 3.14159265358979323846 * u11(rng);
  p.wind_world_mps = r.wind_mps * Eigen::Vector3d(std::cos(wind_dir), std::sin(wind_dir), 0.0);
  p.gust_sigma_mps = r.gust_mps;
  p.gust_tau_s = r.gust_tau_s;
  p.seed = seed;
  return v;
}

std::string vehicle_json(const VehicleErrors& v) {
  char b[1024];
  const ImuErrors& e = v.imu;
  const PlantErrors& p = v.plant;
  auto pct = [](double x) { return (x - 1.0) * 100.0; };
  std::snprintf(b, sizeof b,
                "{\"gyro_scale_error_pct\": [%.4g, %.4g, %.4g], \"accel_scale_error_pct\": [%.4g, %.4g, %.4g], "
                "\"gyro_turn_on_bias_deg_s\": [%.4g, %.4g, %.4g], \"accel_turn_on_bias_mg\": [%.4g, %.4g, %.4g], "
                "\"range_bias_mm\": %.4g, \"mass_error_pct\": %.4g, \"drag_error_pct\": %.4g, "
                "\"motor_lag_error_pct\": %.4g, \"wind_world_mps\": [%.4g, %.4g, %.4g]}",
                pct(e.gyro_M(0, 0)), pct(e.gyro_M(1, 1)), pct(e.gyro_M(2, 2)), pct(e.accel_M(0, 0)), pct(e.accel_M(1, 1)),
                pct(e.accel_M(2, 2)), v.gyro_bias0_rps[0] / kDeg, v.gyro_bias0_rps[1] / kDeg, v.gyro_bias0_rps[2] / kDeg,
                v.accel_bias0_mps2[0] / (1e-3 * kGravity_mps2), v.accel_bias0_mps2[1] / (1e-3 * kGravity_mps2),
                v.accel_bias0_mps2[2] / (1e-3 * kGravity_mps2), v.returns.range_bias_m * 1e3, pct(p.mass_scale),
                pct(p.drag_scale), pct(p.motor_tau_scale), p.wind_world_mps[0], p.wind_world_mps[1], p.wind_world_mps[2]);
  return b;
}

}  // namespace aware::sim
