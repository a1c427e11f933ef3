// Quadrotor, controller, IMU and the pilot on simulated flights.
#include <catch2/catch.hpp>

#include <cmath>

#include "tools/sim/scenes.hpp"
#include "tools/sim/vehicle.hpp"
#include "tools/sim/world.hpp"

using namespace aware::sim;

TEST_CASE("hover is an equilibrium and the IMU reads +g up", "[sim][vehicle]") {
  Quadrotor q;
  q.reset(Eigen::Vector3d(1, 2, 3), 0.4);
  Setpoint sp;
  sp.p_world_m = Eigen::Vector3d(1, 2, 3);
  sp.yaw_rad = 0.4;
  for (int i = 0; i < 5000; ++i) q.step(sp);
  CHECK((q.state().p_world_m - sp.p_world_m).norm() < 1e-6);
  CHECK(q.state().w_body_rps.norm() < 1e-9);
  CHECK(q.yaw_rad() == Approx(0.4).margin(1e-9));
  ImuNoise quiet;
  quiet.gyro_noise = quiet.accel_noise = quiet.gyro_bias_walk = quiet.accel_bias_walk = 0.0;
  Imu imu(200.0, quiet, 1);
  const ImuSample s = imu.sample(q.state());
  CHECK(s.accel_mps2.z() == Approx(kGravity_mps2).margin(1e-6));
  CHECK(s.accel_mps2.head<2>().norm() < 1e-6);
  CHECK(s.gyro_rps.norm() < 1e-9);
}

TEST_CASE("a step shows the actuation delay and the motor lag", "[sim][vehicle]") {
  QuadParams p;
  p.delay_s = 0.02;
  p.motor_tau_s = 0.03;
  Quadrotor q(p);
  q.reset(Eigen::Vector3d::Zero(), 0.0);
  const double hover = p.mass_kg * kGravity_mps2 / 4;
  Setpoint sp;
  sp.p_world_m = Eigen::Vector3d(0, 0, 1.0);  // climb 1 m
  // For the delay the flight controller still holds the start: hover thrust, nothing moves.
  for (int i = 0; i < 20; ++i) {
    q.step(sp);
    CHECK(q.state().command_n[0] == Approx(hover).epsilon(1e-9));
    CHECK(q.state().motor_n[0] == Approx(hover).epsilon(1e-9));
  }
  // Then the command steps up and the thrust follows the first-order lag toward it.
  q.step(sp);
  const double cmd = q.state().command_n[0];
  REQUIRE(cmd > hover + 0.5);
  for (int i = 0; i < 14; ++i) q.step(sp);  // 15 ms after the command arrived
  const double expected = hover + (cmd - hover) * (1 - std::exp(-0.015 / p.motor_tau_s));
  CHECK(q.state().motor_n[0] == Approx(expected).epsilon(0.03));
  for (int i = 0; i < 4000; ++i) q.step(sp);
  CHECK(q.state().p_world_m.z() == Approx(1.0).margin(0.01));
}

TEST_CASE("the vehicle tracks a yaw rate of 8 rad/s", "[sim][vehicle]") {
  Quadrotor q;
  q.reset(Eigen::Vector3d::Zero(), 0.0);
  Setpoint sp;
  double yaw = 0.0;
  for (int i = 0; i < 3000; ++i) {
    yaw += 8.0 * 0.001;
    sp.yaw_rad = std::remainder(yaw, 2 * 3.14159265358979323846);
    sp.yaw_rate_rps = 8.0;
    q.step(sp);
  }
  CHECK(q.state().w_body_rps.z() == Approx(8.0).margin(0.2));
  CHECK(q.state().p_world_m.norm() < 0.05);
}

namespace {

// Overlapping Allan deviation at cluster time m samples.
double allan(const std::vector<double>& x, std::size_t m, double dt) {
  std::vector<double> theta(x.size() + 1, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) theta[i + 1] = theta[i] + x[i] * dt;
  const double tau = static_cast<double>(m) * dt;
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k + 2 * m < theta.size(); ++k) {
    const double d = theta[k + 2 * m] - 2 * theta[k + m] + theta[k];
    sum += d * d;
    ++n;
  }
  return std::sqrt(sum / (2.0 * tau * tau * static_cast<double>(n)));
}

}  // namespace

TEST_CASE("IMU noise matches the configured densities (Allan deviation at 1 s)", "[sim][vehicle]") {
  const ImuNoise noise;  // the documented defaults, bias random walk included
  Imu imu(200.0, noise, 11);
  QuadState still;  // at rest, level
  std::vector<double> gx, az;
  for (int i = 0; i < 200 * 1200; ++i) {
    still.t_s = i / 200.0;
    const ImuSample s = imu.sample(still);
    gx.push_back(s.gyro_rps.x());
    az.push_back(s.accel_mps2.z());
  }
  // White noise N gives ADEV(tau) = N / sqrt(tau); the bias walk K adds K^2 tau / 3 (small at 1 s).
  const double g_expect = std::sqrt(noise.gyro_noise * noise.gyro_noise + noise.gyro_bias_walk * noise.gyro_bias_walk / 3);
  const double a_expect = std::sqrt(noise.accel_noise * noise.accel_noise + noise.accel_bias_walk * noise.accel_bias_walk / 3);
  CHECK(allan(gx, 200, 0.005) == Approx(g_expect).epsilon(0.2));
  CHECK(allan(az, 200, 0.005) == Approx(a_expect).epsilon(0.2));
}

TEST_CASE("the expert pilot flies the expert path at the paper's speeds", "[sim][pilot]") {
  Scene scene;
  std::string error;
  SceneOptions o;
  o.length_m = 40;
  REQUIRE(make_scene("lava-tube", o, &scene, &error));
  ExpertPilot pilot(scene.path, PilotConfig{});
  Quadrotor q;
  const Eigen::Vector3d d = scene.path[1] - scene.path[0];
  q.reset(scene.path[0], std::atan2(d.y(), d.x()));
  StickTracker tracker(&pilot, scene.path[0], std::atan2(d.y(), d.x()), 1.0);
  double worst = 0.0, t = 0.0;
  while (!tracker.finished() && t < 200.0) {
    q.step(tracker(q.state()));
    t += q.params().dt_s;
    // Distance to the path polyline.
    double best = 1e9;
    for (std::size_t i = 0; i + 1 < scene.path.size(); ++i) {
      const Eigen::Vector3d a = scene.path[i], s = scene.path[i + 1] - a;
      const double u = std::clamp((q.state().p_world_m - a).dot(s) / s.squaredNorm(), 0.0, 1.0);
      best = std::min(best, (a + u * s - q.state().p_world_m).norm());
    }
    worst = std::max(worst, best);
  }
  INFO("flew " << pilot.progress_m() << " m in " << t << " s, worst distance to the path " << worst << " m");
  CHECK(tracker.finished());
  CHECK(worst < 0.6);
  const double speed = scene.path_length_m / t;
  CHECK(speed > 0.5);
  CHECK(speed < 1.5);
}

TEST_CASE("the wall-push pilot pushes toward the nearest wall", "[sim][pilot]") {
  Points wall;
  for (double y = -5; y <= 5; y += 0.1)
    for (double z = -1; z <= 3; z += 0.1) wall.emplace_back(3.0f, static_cast<float>(y), static_cast<float>(z));
  for (double x = -5; x <= 3; x += 0.1)
    for (double y = -5; y <= 5; y += 0.1) wall.emplace_back(static_cast<float>(x), static_cast<float>(y), -1.0f);  // floor
  const NearestIndex index(wall);
  WallPushPilot pilot(index, 1.0);
  StickCommand c;
  for (int i = 0; i < 100; ++i) c = pilot.command(Eigen::Vector3d(0, 0.5, 0.5), 0.02);
  CHECK(c.v_world_mps.x() == Approx(1.0).margin(0.02));  // toward the wall, not into the floor 1.5 m below
  CHECK(std::fabs(c.v_world_mps.z()) < 1e-9);
}

TEST_CASE("TUM trajectories round-trip and bad lines are rejected", "[sim][tum]") {
  std::vector<StampedPose> poses;
  for (int i = 0; i < 50; ++i) {
    poses.push_back({0.1 * i, Eigen::Vector3d(i, -0.5 * i, 2.0),
                     Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d(0.2, 0.3, 1).normalized()))});
  }
  std::string error;
  REQUIRE(write_tum("/tmp/aware_test.tum", poses, &error));
  std::vector<StampedPose> back;
  REQUIRE(read_tum("/tmp/aware_test.tum", &back, &error));
  REQUIRE(back.size() == poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    CHECK(back[i].t_s == Approx(poses[i].t_s).margin(1e-9));
    CHECK((back[i].p_world_m - poses[i].p_world_m).norm() < 1e-8);
    CHECK(back[i].q_world_body.angularDistance(poses[i].q_world_body) < 1e-8);
  }
  {
    std::FILE* f = std::fopen("/tmp/aware_bad.tum", "w");
    std::fprintf(f, "0 0 0 0 0 0 0 1\n0.1 1 2\n");
    std::fclose(f);
  }
  CHECK_FALSE(read_tum("/tmp/aware_bad.tum", &back, &error));
  CHECK(error.find("/tmp/aware_bad.tum:2") == 0);
}
