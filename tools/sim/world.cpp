#include "tools/sim/world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include "tools/sim/planner.hpp"

namespace aware::sim {
namespace {

double us_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

World::World(const Points& map, const Points& normals, double map_spacing_m, const WorldConfig& config)
    : cfg_(config),
      renderer_(map, normals, map_spacing_m, config.sensor, [&] {
        RenderConfig r = config.render;
        r.seed = config.seed * 2 + 1;
        return r;
      }()),
      quad_(config.quad),
      imu_(config.imu_rate_hz, config.imu_noise, config.seed * 2 + 2, config.imu_errors) {
  const models::SensorMount& m = config.mount;
  lidar_mounted_ = m.lidar_rpy_deg[0] != 0.0 || m.lidar_rpy_deg[1] != 0.0 || m.lidar_rpy_deg[2] != 0.0 ||
                   m.lidar_xyz_m[0] != 0.0 || m.lidar_xyz_m[1] != 0.0 || m.lidar_xyz_m[2] != 0.0;
  imu_mounted_ = m.imu_rpy_deg[0] != 0.0 || m.imu_rpy_deg[1] != 0.0 || m.imu_rpy_deg[2] != 0.0;
  q_body_lidar_ = Eigen::Quaterniond(models::R_body_lidar(m));
  t_body_lidar_m_ = models::t_body_lidar_m(m);
  R_imu_body_ = models::R_body_imu(m).transpose();
}

void World::reset(const Eigen::Vector3d& p_world_m, double yaw_rad) {
  quad_.reset(p_world_m, yaw_rad);
  next_imu_s_ = 0.0;
}

void World::advance(const SetpointSource& setpoint, Frame* out, const std::function<void(const ImuSample&)>& on_imu) {
  advance_dynamics(setpoint, out, on_imu, &poses_);
  const auto t_render = std::chrono::steady_clock::now();
  renderer_.render(out->t0_s, poses_, &out->scan);
  out->render_us = us_since(t_render);
}

void World::advance_dynamics(const SetpointSource& setpoint, Frame* out,
                             const std::function<void(const ImuSample&)>& on_imu, std::vector<Pose>* poses) {
  const double period = period_s(), dt = cfg_.quad.dt_s;
  out->t0_s = quad_.state().t_s;
  out->scan.clear();
  out->imu.clear();
  out->truth.clear();
  poses->clear();
  const auto t_dyn = std::chrono::steady_clock::now();
  const int steps = static_cast<int>(std::lround(period / dt));
  const int pose_every = std::max(1, static_cast<int>(std::lround(cfg_.pose_sample_s / dt)));
  for (int k = 0; k <= steps; ++k) {
    const QuadState& s = quad_.state();
    if (k % pose_every == 0 || k == steps) {
      out->truth.push_back({s.t_s, s.p_world_m, s.q_world_body});
      if (lidar_mounted_) {  // the sensor's own pose: the scan is in its frame
        poses->push_back({s.q_world_body * q_body_lidar_, s.p_world_m + s.q_world_body * t_body_lidar_m_});
      } else {
        poses->push_back({s.q_world_body, s.p_world_m});
      }
    }
    if (k == steps) break;  // the end pose belongs to this scan; the next frame steps from here
    if (s.t_s + 1e-9 >= next_imu_s_) {
      out->imu.push_back(imu_.sample(s));
      if (imu_mounted_) {  // measured in the IMU's axes
        out->imu.back().gyro_rps = R_imu_body_ * out->imu.back().gyro_rps;
        out->imu.back().accel_mps2 = R_imu_body_ * out->imu.back().accel_mps2;
      }
      if (on_imu) on_imu(out->imu.back());
      next_imu_s_ += 1.0 / cfg_.imu_rate_hz;
    }
    quad_.step(setpoint(s));
  }
  out->dynamics_us = us_since(t_dyn);
}

bool open_flight(const std::string& spec, std::uint64_t seed, double length_m, const std::string& path_file,
                 const models::LidarModel& sensor, Flight* out, std::string* error, const models::SensorMount& mount,
                 const VehicleErrors& vehicle, double start_along_m) {
  SceneOptions so;
  so.seed = seed;
  so.length_m = length_m;
  if (!open_scene(spec, so, path_file, &out->scene, error)) return false;
  if (start_along_m > 0.0) {
    Path& p = out->scene.path;
    if (!(start_along_m + 2.0 <= out->scene.path_length_m)) {
      *error = spec + ": a start " + std::to_string(start_along_m) + " m along a path of " +
               std::to_string(out->scene.path_length_m) + " m leaves less than 2 m to fly";
      return false;
    }
    double along = 0.0;
    std::size_t k = 1;
    while (k < p.size() && along + (p[k] - p[k - 1]).norm() < start_along_m) along += (p[k] - p[k - 1]).norm(), ++k;
    const double seg = (p[k] - p[k - 1]).norm();
    const Eigen::Vector3d start = p[k - 1] + (p[k] - p[k - 1]) * ((start_along_m - along) / std::max(seg, 1e-9));
    Path cut{start};
    cut.insert(cut.end(), p.begin() + static_cast<std::ptrdiff_t>(k), p.end());
    if (cut.size() > 2 && (cut[1] - cut[0]).norm() < 0.05) cut.erase(cut.begin() + 1);  // a heading needs a step
    p = std::move(cut);
    out->scene.path_length_m -= start_along_m;
  }
  WorldConfig wc;
  wc.sensor = sensor;
  wc.mount = mount;
  wc.seed = seed;
  wc.imu_errors = vehicle.imu;
  wc.imu_noise.gyro_bias0 = vehicle.gyro_bias0_rps;
  wc.imu_noise.accel_bias0 = vehicle.accel_bias0_mps2;
  wc.render.returns = vehicle.returns;
  wc.quad.plant = vehicle.plant;
  const Scene& sc = out->scene;
  out->world = std::make_unique<World>(sc.points, sc.normals, sc.point_spacing_m, wc);
  const Eigen::Vector3d d = sc.path[1] - sc.path[0];
  out->yaw0_rad = std::atan2(d.y(), d.x());
  out->world->reset(sc.path[0], out->yaw0_rad);
  return true;
}

StampedPose truth_at(const std::vector<StampedPose>& samples, double t_s) {
  if (samples.empty()) return {t_s, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()};
  if (samples.size() == 1) return {t_s, samples[0].p_world_m, samples[0].q_world_body};
  // The bracketing pair, or the first or last pair beyond the ends (extrapolated at their rates:
  // a stamp a few ms off the scan can fall outside it).
  std::size_t i = 1;
  while (i + 1 < samples.size() && t_s > samples[i].t_s) ++i;
  const StampedPose &a = samples[i - 1], &b = samples[i];
  const double u = (t_s - a.t_s) / std::max(1e-12, b.t_s - a.t_s);
  const Eigen::AngleAxisd d(a.q_world_body.conjugate() * b.q_world_body);
  const Eigen::Quaterniond q = a.q_world_body * Eigen::Quaterniond(Eigen::AngleAxisd(u * d.angle(), d.axis()));
  return {t_s, a.p_world_m + u * (b.p_world_m - a.p_world_m), q.normalized()};
}

Setpoint StickTracker::operator()(const QuadState& s) {
  const double dt = last_t_ < 0.0 ? 0.0 : s.t_s - last_t_;
  last_t_ = s.t_s;
  if (s.t_s + 1e-9 >= next_stick_s_) {
    const StickCommand c = pilot_->command(s.p_world_m, 0.02);
    v_ref_ = c.v_world_mps;
    finished_ = c.finished;
    next_stick_s_ += 0.02;
  }
  p_ref_ += v_ref_ * dt;
  yaw_ += yaw_rate_ * dt;
  Setpoint sp;
  sp.p_world_m = p_ref_;
  sp.v_world_mps = v_ref_;
  sp.yaw_rad = std::remainder(yaw_, 2.0 * 3.14159265358979323846);
  sp.yaw_rate_rps = yaw_rate_;
  return sp;
}

bool write_tum(const std::string& file, const std::vector<StampedPose>& poses, std::string* error) {
  std::ofstream f(file);
  if (!f) {
    if (error) *error = file + ": cannot create file";
    return false;
  }
  f.precision(9);
  for (const auto& p : poses) {
    const Eigen::Quaterniond q = p.q_world_body.normalized();
    f << std::fixed << p.t_s << ' ' << p.p_world_m.x() << ' ' << p.p_world_m.y() << ' ' << p.p_world_m.z() << ' '
      << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  if (!f) {
    if (error) *error = file + ": write failed";
    return false;
  }
  return true;
}

bool read_tum(const std::string& file, std::vector<StampedPose>* poses, std::string* error) {
  poses->clear();
  std::ifstream f(file);
  if (!f) {
    if (error) *error = file + ": cannot open file";
    return false;
  }
  std::string line;
  int n = 0;
  double last_t = -1e300;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double v[8];
    for (double& x : v) {
      if (!(ls >> x) || !std::isfinite(x)) {
        if (error) *error = file + ":" + std::to_string(n) + ": expected 't x y z qx qy qz qw'";
        poses->clear();
        return false;
      }
    }
    if (v[0] <= last_t) {
      if (error) *error = file + ":" + std::to_string(n) + ": timestamps must increase";
      poses->clear();
      return false;
    }
    last_t = v[0];
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::fabs(q.norm() - 1.0) > 1e-3) {
      if (error) *error = file + ":" + std::to_string(n) + ": quaternion is not unit length";
      poses->clear();
      return false;
    }
    poses->push_back({v[0], Eigen::Vector3d(v[1], v[2], v[3]), q.normalized()});
  }
  return true;
}

}  // namespace aware::sim
