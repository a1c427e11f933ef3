// `aware bench perception [--json] [--frames N] [--sensor avia|mid70|mid360] [--scalar]`: ScanBlock update,
// panorama with normals, and the observability sweep on a full ScanBlock, against the brute-force
// virtual-scan sweep. The scans are drawn from a synthetic hall (pillars, boxes) as the vehicle
// moves at 1 m/s and turns at 1 rad/s; points are sampled inside the sensor's field of view
// without occlusion, which exercises the same code and data sizes as rendered scans.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "board/common/config.hpp"
#include "board/common/stack.hpp"
#include "models/sensor.hpp"
#include "tasks/observability/observability.hpp"
#include "tasks/panorama/panorama.hpp"
#include "tasks/sfc/sfc.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"
#include "tools/bench/observability_reference.hpp"
#include "tools/bench/synthetic_scenes.hpp"

namespace aware::tools {
namespace {

using Cap = board::Capacity;
using Block = tasks::ScanBlock<Cap::kScanBlockPoints, Cap::kScanPoints>;
using Pano = tasks::Panorama<Cap::kPanoRows, Cap::kPanoCols, Cap::kPolicyRows, Cap::kPolicyCols>;
using Sweep = tasks::ObservabilitySweep<Cap::kPanoRows, Cap::kPanoCols, Cap::kYawCandidates>;
using Sfc = tasks::SfcBuilder<Cap::kCorridorHalfspaces, Cap::kScanBlockPoints>;

Points hall() {
  Points pts;
  const double s = 0.05;
  add_rect(&pts, Vec3(-30, -12, -1.5), Vec3(60, 0, 0), Vec3(0, 24, 0), s);   // floor
  add_rect(&pts, Vec3(-30, -12, 5.5), Vec3(60, 0, 0), Vec3(0, 24, 0), s);    // ceiling
  add_rect(&pts, Vec3(-30, -12, -1.5), Vec3(60, 0, 0), Vec3(0, 0, 7), s);    // walls
  add_rect(&pts, Vec3(-30, 12, -1.5), Vec3(60, 0, 0), Vec3(0, 0, 7), s);
  add_rect(&pts, Vec3(-30, -12, -1.5), Vec3(0, 24, 0), Vec3(0, 0, 7), s);
  add_rect(&pts, Vec3(30, -12, -1.5), Vec3(0, 24, 0), Vec3(0, 0, 7), s);
  for (int i = -5; i <= 5; ++i) {  // two rows of pillars and some boxes
    add_box(&pts, Vec3(5.0 * i, -6.3, -1.5), Vec3(5.0 * i + 0.6, -5.7, 5.5), s);
    add_box(&pts, Vec3(5.0 * i, 5.7, -1.5), Vec3(5.0 * i + 0.6, 6.3, 5.5), s);
    add_box(&pts, Vec3(5.0 * i + 2.0, 9.0, -1.5), Vec3(5.0 * i + 3.2, 10.5, -0.3 + 0.2 * (i + 5)), s);
  }
  return pts;
}


}  // namespace

int bench_perception(const std::vector<std::string>& args) {
  bool json = false;
  bool scalar = false, memory = true;  // the ScanBlock's scalar carry even where the AVX-512 path is built (A/B)
  int frames = 200;
  const models::LidarModel* sensor = &models::kAvia;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf("usage: aware bench perception [--json] [--frames N] [--sensor avia|mid70|mid360] [--scalar]\n"
                  "  Times ScanBlock update, panorama with normals and the observability sweep per frame\n"
                  "  (p99 over N frames after 20 warm-up frames; default 200) on a full %zu-point ScanBlock,\n"
                  "  and the brute-force virtual-scan sweep (p50 of 3) for the speed-up and the largest\n"
                  "  relative difference of J_obs over all candidates. Also times the safe flight corridor built\n"
                  "  from the same ScanBlock with the pilot pushing 2 m/s in a random direction. --scalar times\n"
                  "  the ScanBlock's scalar carry where the build has the AVX-512 one (same block; for A/B).\n"
                  "  --no-memory: the panorama of the ScanBlock alone, without its memory of the\n"
                  "  surroundings (for A/B).\n",
                  Cap::kScanBlockPoints);
      return 0;
    } else if (a == "--scalar") {
      scalar = true;
    } else if (a == "--no-memory") {
      memory = false;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--frames" && i + 1 < args.size()) {
      if (!parse_integer("aware bench perception", a, args[++i], 1, 100000, &frames)) return 2;
    } else if (a == "--sensor" && i + 1 < args.size()) {
      const std::string s = args[++i];
      sensor = sensor_by_name(s);
      if (sensor == nullptr) {
        std::fprintf(stderr, "aware bench perception: unknown sensor '%s' (avia, mid70, mid360)\n", s.c_str());
        return 2;
      }
    } else {
      std::fprintf(stderr, "aware bench perception: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  const auto block = std::make_unique<Block>(tasks::ScanBlockConfig{.voxel_m = 0.1f, .wide_carry = !scalar});
  tasks::PanoramaConfig pano_cfg;
  pano_cfg.normal_elev_min_rad = sensor->elev_min_rad;  // the sweep reads normals only in the band
  pano_cfg.normal_elev_max_rad = sensor->elev_max_rad;
  pano_cfg.memory_frames = memory ? board::StackConfig{}.panorama_memory_frames : 0;  // as the board flies it
  const auto pano = std::make_unique<Pano>(pano_cfg);
  const auto sweep = std::make_unique<Sweep>();
  const auto sfc = std::make_unique<Sfc>();
  const auto corridor = std::make_unique<tasks::Corridor<Cap::kCorridorHalfspaces>>();
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<double> t_sfc, faces;
  std::vector<float> bxs(Cap::kScanBlockPoints), bys(Cap::kScanBlockPoints), bzs(Cap::kScanBlockPoints);
  sweep->configure(*sensor, tasks::ObservabilityConfig{});
  {
    std::array<double, Cap::kPanoRows> half{}, centre{};
    for (int r = 0; r < Cap::kPanoRows; ++r) {
      half[static_cast<std::size_t>(r)] = sweep->half_width(r);
      centre[static_cast<std::size_t>(r)] = sweep->window_centre(r);
    }
    pano->set_field_of_view(half.data(), centre.data());
  }
  const Points world = hall();
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<std::size_t> pick(0, world.size() - 1);
  const auto per_scan = static_cast<std::size_t>(sensor->points_per_scan());
  std::vector<tasks::PointXYZ> scan;
  scan.reserve(per_scan);

  std::vector<double> t_block, t_pano, t_sweep;
  Iso3 T_world_body = Iso3::Identity();
  Iso3 T_world_prev = T_world_body;
  const double dt = 1.0 / sensor->rate_hz;
  using clock = std::chrono::steady_clock;
  auto us = [](clock::time_point a, clock::time_point b) { return std::chrono::duration<double, std::micro>(b - a).count(); };
  for (int f = 0; f < frames + 20; ++f) {
    // Move: 1 m/s along x (bouncing between the hall's ends), 1 rad/s yaw.
    T_world_body.translation() = Vec3(-20.0 + std::fmod(f * dt * 1.0, 40.0), 0.0, 1.0);
    T_world_body.linear() = Eigen::AngleAxisd(f * dt * 1.0, Vec3::UnitZ()).toRotationMatrix();
    const Iso3 T_body_world = T_world_body.inverse();
    scan.clear();
    while (scan.size() < per_scan) {
      const tasks::PointXYZ& w = world[pick(rng)];
      const Vec3 p = T_body_world * Vec3(w.x, w.y, w.z);
      const double r = p.norm();
      if (r < sensor->range_min_m || r > sensor->range_max_m) continue;
      const double az = std::atan2(p.y(), p.x()), el = std::asin(p.z() / r);
      bool in = false;
      if (sensor->shape == models::FovShape::kRectangular) {
        in = std::abs(az) <= 0.5 * sensor->fov_h_rad && el >= sensor->elev_min_rad && el <= sensor->elev_max_rad;
      } else {
        in = std::acos(std::clamp(p.x() / r, -1.0, 1.0)) <= 0.5 * sensor->fov_h_rad;
      }
      if (in) scan.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
    }
    const Iso3 T_curr_prev = T_body_world * T_world_prev;
    T_world_prev = T_world_body;
    const auto t0 = clock::now();
    (void)block->update(T_curr_prev.linear(), T_curr_prev.translation(), scan.data(), scan.size());
    const auto t1 = clock::now();
    pano->move_memory(T_curr_prev.linear(), T_curr_prev.translation());
    (void)pano->build(block->x(), block->y(), block->z(), block->size(), block->R_body_block(), block->t_body_block());
    const auto t2 = clock::now();
    (void)sweep->sweep(*pano);
    const auto t3 = clock::now();
    // Corridor: the pilot commands 2 m/s in a random direction (often into a wall or pillar).
    const Vec3 cmd = 2.0 * Vec3(U(rng), U(rng), 0.3 * U(rng)).normalized();
    const Vec3 ref_end = T_world_body.translation() + cmd * 3.0;
    const auto t4 = clock::now();
    block->to_body(bxs.data(), bys.data(), bzs.data());  // as the executive's corridor task does
    (void)sfc->build(bxs.data(), bys.data(), bzs.data(), block->size(), T_world_body.linear(),
                     T_world_body.translation(), ref_end, corridor.get());
    const auto t5 = clock::now();
    if (f >= 20) {
      t_sfc.push_back(us(t4, t5));
      faces.push_back(sfc->stats().halfspaces);
      t_block.push_back(us(t0, t1));
      t_pano.push_back(us(t1, t2));
      t_sweep.push_back(us(t2, t3));
    }
  }
  std::array<double, Cap::kYawCandidates> ref{};
  std::vector<double> t_brute;
  for (int i = 0; i < 3; ++i) {
    const auto t0 = clock::now();
    bruteforce_sweep(*pano, *sweep, &ref);
    t_brute.push_back(us(t0, clock::now()));
  }
  // The reference scores surfaces only: compare a sweep without the unknown pixels' prior.
  const auto plain = std::make_unique<Sweep>();
  tasks::ObservabilityConfig plain_cfg;
  plain_cfg.unknown_prior_scale = 0.0;
  plain->configure(*sensor, plain_cfg);
  (void)plain->sweep(*pano);
  double max_rel = 0.0;
  for (int k = 0; k < Cap::kYawCandidates; ++k) max_rel = std::max(max_rel, std::abs(plain->j(k) - ref[k]) / ref[k]);
  const double brute_p50 = percentile(t_brute, 0.5);
  const double sweep_p50 = percentile(t_sweep, 0.5);
  const double speedup = sweep_p50 > 0 ? brute_p50 / sweep_p50 : 0.0;
#if defined(AWARE_SCANBLOCK_AVX512)
  const char* carry = scalar ? "scalar" : "avx512";
#else
  const char* carry = "scalar";
#endif
  if (json) {
    std::printf("{\"points\": %zu, \"pano_h\": %d, \"pano_w\": %d, \"candidates\": %d, \"sensor\": \"%s\", \"frames\": %d, "
                "\"scanblock_us_p99\": %.1f, \"panorama_us_p99\": %.1f, \"sweep_us_p99\": %.1f, "
                "\"scanblock_us_p50\": %.1f, \"panorama_us_p50\": %.1f, \"sweep_us_p50\": %.1f, "
                "\"bruteforce_sweep_us_p50\": %.1f, \"speedup_vs_bruteforce\": %.1f, "
                "\"max_rel_diff_vs_bruteforce\": %.3g, \"normal_pixels\": %u, \"dropped_overflow\": %llu, "
                "\"sfc_us_p50\": %.1f, \"sfc_us_p99\": %.1f, \"sfc_halfspaces_p50\": %.0f, \"scanblock_carry\": \"%s\"}\n",
                block->size(), Cap::kPanoRows, Cap::kPanoCols, Cap::kYawCandidates, sensor->name, frames,
                percentile(t_block, 0.99), percentile(t_pano, 0.99), percentile(t_sweep, 0.99), percentile(t_block, 0.5),
                percentile(t_pano, 0.5), sweep_p50, brute_p50, speedup, max_rel, pano->stats().normal_pixels,
                static_cast<unsigned long long>(block->stats().dropped_overflow), percentile(t_sfc, 0.5),
                percentile(t_sfc, 0.99), percentile(faces, 0.5), carry);
  } else {
    std::printf("ScanBlock %zu points (%s), panorama %dx%d, %d candidates, %d frames\n", block->size(), sensor->name,
                Cap::kPanoRows, Cap::kPanoCols, Cap::kYawCandidates, frames);
    std::printf("  scanblock update  p50 %8.1f us  p99 %8.1f us  (%s carry)\n", percentile(t_block, 0.5),
                percentile(t_block, 0.99), carry);
    std::printf("  panorama+normals  p50 %8.1f us  p99 %8.1f us\n", percentile(t_pano, 0.5), percentile(t_pano, 0.99));
    std::printf("  sweep             p50 %8.1f us  p99 %8.1f us\n", sweep_p50, percentile(t_sweep, 0.99));
    std::printf("  brute force       p50 %8.1f us  (speed-up %.0fx, max rel diff %.2g)\n", brute_p50, speedup, max_rel);
    std::printf("  corridor (sfc)    p50 %8.1f us  p99 %8.1f us  (%.0f half-spaces p50)\n", percentile(t_sfc, 0.5),
                percentile(t_sfc, 0.99), percentile(faces, 0.5));
  }
  return 0;
}

}  // namespace aware::tools
