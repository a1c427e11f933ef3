// Board configuration: every capacity and every executive constant, at compile time. Tasks take
// their capacities as template parameters so they never include board/ (dependency rule).
#pragma once

#include <cstddef>

#include "core/executive.hpp"

namespace aware::board {

struct Capacity {
  static constexpr std::size_t kImuRing = 64;  // 200 Hz IMU: 320 ms of samples between major frames
  // Perception: a ScanBlock of the last 10 Avia scans (24k points each) voxel-filtered to 65,536
  // points; a 1-degree panorama; 40 x 80 = 3200 pixels for the policy (paper); 1-degree yaw sweep.
  static constexpr std::size_t kScanPoints = 32768;  // one Avia scan is 24,000 points
  static constexpr std::size_t kScanBlockPoints = 65536;
  static constexpr int kPanoRows = 180;
  static constexpr int kPanoCols = 360;
  static constexpr int kPolicyRows = 40;
  static constexpr int kPolicyCols = 80;
  static constexpr int kYawCandidates = 360;
  // MPC: 30 steps of 0.1 s (3 s), up to 32 corridor half-spaces.
  static constexpr int kMpcHorizon = 30;
  static constexpr int kCorridorHalfspaces = 32;
  // LIO map: 0.5 m voxels of up to 8 points (about 15 MB); LRU eviction beyond 131,072 voxels,
  // about 33,000 m^2 of surface, so a kilometre of tunnel is in memory at once.
  static constexpr std::size_t kLioMapVoxels = 131072;
  static constexpr int kLioPointsPerVoxel = 8;
  // The corridor sees the ScanBlock plus up to this many LIO map points around the vehicle (walls
  // seen earlier that left the ScanBlock), plus virtual points for unseen space.
  static constexpr std::size_t kSfcMapPoints = 16384;
  static constexpr std::size_t kUnseenAnchors = 8;
  static constexpr int kUnseenPatchHalf = 7;  // a 15 x 15 patch, 0.4 m apart: 5.6 m square
  static constexpr std::size_t kSfcTrailPoints = 256;  // the vehicle's own trail, 0.25 m apart: 64 m
  // Near-field memory: 0.1 m cells hit within 3 m of the vehicle (two 3 m walls of a 2 m passage,
  // floor and ceiling take about 6,000).
  static constexpr std::size_t kSfcNearCells = 8192;
  // The boards' recorder (--record): 64 MiB between the cycle and the writer thread, about 8 s of
  // full Avia scans if the disk stalls.
  static constexpr std::size_t kRecordQueueBytes = std::size_t{64} << 20;
  static constexpr std::size_t kSfcPoints =
      kScanBlockPoints + kSfcNearCells + kSfcMapPoints + kUnseenAnchors * (2 * kUnseenPatchHalf + 1) * (2 * kUnseenPatchHalf + 1);
};

// The executive: a major frame per 100 ms LiDAR scan, 5 ms minor frames, a timer frame when no
// scan came for 120 ms, safe mode after K = 3 consecutive misses, recovery after M = 10 clean frames.
inline constexpr ExecConfig kExecConfig{
    .major_period = DurationNs::from_ms(100),
    .major_deadline = DurationNs::from_ms(100),
    .minor_period = DurationNs::from_ms(5),
    .scan_timeout = DurationNs::from_ms(120),
    .ladder = {.skip_after_misses = 1, .reuse_after_misses = 2, .safe_after_misses = 3, .recover_after_clean = 10},
};

}  // namespace aware::board
