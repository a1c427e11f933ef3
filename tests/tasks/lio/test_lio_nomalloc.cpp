// Zero heap allocations per scan once the LIO task is initialised.
#include <catch2/catch.hpp>

#include "core/cycle_guard.hpp"
#include "tools/alloc/alloc_counter.hpp"
#include "tools/eval/lio_flight.hpp"

using namespace aware;

TEST_CASE("zero heap allocations per LIO scan after initialisation", "[lio][nomalloc]") {
  // Record a short flight's inputs first (the simulator allocates), then replay them.
  sim::Scene scene;
  std::string error;
  sim::SceneOptions so;
  so.length_m = 40;
  REQUIRE(sim::make_scene("building", so, &scene, &error));
  sim::World world(scene.points, scene.normals, scene.point_spacing_m, sim::WorldConfig{});
  world.reset(scene.path[0], 0.0);
  sim::ExpertPilot pilot(scene.path, sim::PilotConfig{});
  sim::StickTracker tracker(&pilot, scene.path[0], 0.0, 1.0);
  sim::Setpoint hold;
  hold.p_world_m = scene.path[0];
  std::vector<sim::Frame> frames(40);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const bool still = f < 15;
    world.advance([&](const sim::QuadState& s) { return still ? hold : tracker(s); }, &frames[f]);
  }
  std::vector<std::vector<tasks::TimedPoint>> scans;
  for (const auto& fr : frames) {
    scans.emplace_back();
    for (const auto& p : fr.scan) scans.back().push_back({p.x_m, p.y_m, p.z_m, p.dt_s});
  }
  auto lio = std::make_unique<eval::Lio>();
  auto out = std::make_unique<eval::Lio::Output>();
  std::uint64_t scans_ok = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    if (f == 20) aware::test::reset_alloc_counts();  // initialised and mapping by now
    CycleGuard guard;
    for (const auto& s : frames[f].imu) {
      (void)lio->add_imu({TimeNs(static_cast<std::int64_t>(std::llround(s.t_s * 1e9))), s.gyro_rps, s.accel_mps2});
    }
    const Status st = lio->process_scan(TimeNs(static_cast<std::int64_t>(std::llround(frames[f].t0_s * 1e9))),
                                        DurationNs::from_ms(100), scans[f].data(), scans[f].size(), out.get());
    if (f >= 20 && st == Status::kOk) ++scans_ok;
  }
  CHECK(scans_ok == 20);
  CHECK(aware::test::alloc_counts().total == 0);
}
