// The LIO map: a hashed voxel grid in the style of Faster-LIO's iVox with a compile-time capacity.
// Each voxel keeps up to PerVoxel points; when every voxel is in use the least recently used one
// is evicted (the map follows the vehicle). Open addressing with linear probing and
// backward-shift deletion: no allocation, no tombstones. The table holds each voxel's key beside
// its index, so a probe reads consecutive slots and only a hit touches the voxel itself (the
// registration looks up about five voxels per point, most of them in other cache lines).
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>

#include "core/math.hpp"

namespace aware::tasks {

template <std::size_t MaxVoxels, int PerVoxel>
class VoxelMap {
  static constexpr std::size_t table_size() {
    std::size_t n = 1;
    while (n < 2 * MaxVoxels) n <<= 1;
    return n;
  }
  static constexpr std::size_t kTable = table_size();
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;

 public:
  static constexpr std::size_t kCapacityVoxels = MaxVoxels;

  explicit VoxelMap(float voxel_m = 0.5f) { configure(voxel_m, 0.1f); }
  void configure(float voxel_m, float min_point_distance_m) {
    voxel_m_ = voxel_m;
    inv_ = 1.0f / voxel_m;
    min_d2_ = min_point_distance_m * min_point_distance_m;
    clear();
  }
  void clear() {
    slots_.fill(Slot{});
    used_ = 0;
    head_ = tail_ = kNone;
    evictions_ = 0;
    replacements_ = 0;
    points_ = 0;
  }

  // Adds a world point unless its voxel already has one within the minimum distance. A full
  // voxel keeps its points spread out: an incoming point replaces the most crowded stored point when
  // it lies farther from all stored points than that one lies from its nearest neighbour. (First
  // come, first kept filled a voxel from the side seen first: a thin trunk seen from one side never
  // got its other side, and the corridor let the vehicle into it.) Returns true if stored.
  bool insert(const Vec3f& p) {
    const std::int64_t key = key_of(p);
    std::uint32_t v = find(key);
    if (v == kNone) v = create(key);
    touch(v);
    Voxel& vox = voxels_[v];
    float incoming_d2 = 1e30f;
    for (int i = 0; i < vox.n; ++i) {
      const float d2 = (vox.pts[static_cast<std::size_t>(i)] - p).squaredNorm();
      if (d2 < min_d2_) return false;
      incoming_d2 = std::min(incoming_d2, d2);
    }
    if (vox.n < PerVoxel) {
      vox.pts[static_cast<std::size_t>(vox.n++)] = p;
      ++points_;
      return true;
    }
    float crowded_d2 = 1e30f;
    int crowded = -1;
    for (int i = 0; i < PerVoxel; ++i)
      for (int j = i + 1; j < PerVoxel; ++j) {
        const float d2 = (vox.pts[static_cast<std::size_t>(i)] - vox.pts[static_cast<std::size_t>(j)]).squaredNorm();
        if (d2 < crowded_d2) {
          crowded_d2 = d2;
          crowded = j;
        }
      }
    if (crowded < 0 || incoming_d2 <= crowded_d2) return false;
    vox.pts[static_cast<std::size_t>(crowded)] = p;
    ++replacements_;
    return true;
  }

  // The voxels a k-nearest query may read: the query's voxel and its six face neighbours, with
  // the distance from the query to each face (a neighbour's points are at least that far).
  struct Probe {
    std::uint32_t voxel[7];
    float face[7];
  };
  // Batched queries hide the memory latency (the map is tens of MiB, read at random): prefetch()
  // the table slots of a batch of queries, then resolve() each (finds the voxels and prefetches
  // them), then knn() each. A single query may call them back to back.
  void prefetch(const Vec3f& p) const {
    int ix, iy, iz;
    index_of(p, &ix, &iy, &iz);
    const auto slot = [&](int dx, int dy, int dz) { return &slots_[home(pack(ix + dx, iy + dy, iz + dz))]; };
    prefetch_line(slot(0, 0, 0));
    prefetch_line(slot(1, 0, 0));
    prefetch_line(slot(-1, 0, 0));
    prefetch_line(slot(0, 1, 0));
    prefetch_line(slot(0, -1, 0));
    prefetch_line(slot(0, 0, 1));
    prefetch_line(slot(0, 0, -1));
  }
  void resolve(const Vec3f& p, Probe* probe) const {
    int ix, iy, iz;
    index_of(p, &ix, &iy, &iz);
    const float lo_x = p.x() - static_cast<float>(ix) * voxel_m_, lo_y = p.y() - static_cast<float>(iy) * voxel_m_,
                lo_z = p.z() - static_cast<float>(iz) * voxel_m_;
    const float face[7] = {0.0f, voxel_m_ - lo_x, lo_x, voxel_m_ - lo_y, lo_y, voxel_m_ - lo_z, lo_z};
    for (int o = 0; o < 7; ++o) {
      const std::uint32_t v = find(pack(ix + kFaceOffsets[o][0], iy + kFaceOffsets[o][1], iz + kFaceOffsets[o][2]));
      probe->voxel[o] = v;
      probe->face[o] = face[o];
      if (v != kNone) prefetch_voxel_lines(v);
    }
  }

  // The same for a batch of insertions: the slot of p's voxel, then (once that is in) the voxel.
  void prefetch_slot(const Vec3f& p) const { prefetch_line(&slots_[home(key_of(p))]); }
  void prefetch_voxel(const Vec3f& p) const {
    const std::uint32_t v = find(key_of(p));
    if (v != kNone) prefetch_voxel_lines(v);
  }

  // Up to k nearest points within sqrt(max_d2) among the probe's voxels, nearest first. Returns how
  // many were found. A query does not count as use (as in Faster-LIO's iVox): the scan's points are
  // inserted after it, which refreshes the same voxels.
  int knn(const Vec3f& p, const Probe& probe, int k, float max_d2, Vec3f* out, float* out_d2) const {
    int n = 0;
    for (int o = 0; o < 7; ++o) {
      // Once k points are nearer than a face, its neighbour cannot change the result and is not
      // read. The margin covers the rounding of the voxel index.
      if (n == k) {
        const float f = probe.face[o] - 1e-3f;
        if (f > 0.0f && f * f > out_d2[k - 1]) continue;
      }
      const std::uint32_t v = probe.voxel[o];
      if (v == kNone) continue;
      const Voxel& vox = voxels_[v];
      for (int i = 0; i < vox.n; ++i) {
        const Vec3f& q = vox.pts[static_cast<std::size_t>(i)];
        const float d2 = (q - p).squaredNorm();
        if (d2 > max_d2 || (n == k && d2 >= out_d2[k - 1])) continue;
        int j = n < k ? n++ : k - 1;  // insertion into the sorted list
        while (j > 0 && out_d2[j - 1] > d2) {
          out_d2[j] = out_d2[j - 1];
          out[j] = out[j - 1];
          --j;
        }
        out_d2[j] = d2;
        out[j] = q;
      }
    }
    return n;
  }
  int knn(const Vec3f& p, int k, float max_d2, Vec3f* out, float* out_d2) const {
    Probe probe;
    resolve(p, &probe);
    return knn(p, probe, k, max_d2, out, out_d2);
  }

  // Calls f(point) for every stored point in the voxels that overlap the cube centre +- half_m.
  template <class F>
  void for_each_near(const Vec3f& centre, float half_m, F&& f) const {
    const int x0 = static_cast<int>(std::floor((centre.x() - half_m) * inv_)), x1 = static_cast<int>(std::floor((centre.x() + half_m) * inv_));
    const int y0 = static_cast<int>(std::floor((centre.y() - half_m) * inv_)), y1 = static_cast<int>(std::floor((centre.y() + half_m) * inv_));
    const int z0 = static_cast<int>(std::floor((centre.z() - half_m) * inv_)), z1 = static_cast<int>(std::floor((centre.z() + half_m) * inv_));
    for (int ix = x0; ix <= x1; ++ix)
      for (int iy = y0; iy <= y1; ++iy)
        for (int iz = z0; iz <= z1; ++iz) {
          const std::uint32_t v = find(pack(ix, iy, iz));
          if (v == kNone) continue;
          const Voxel& vox = voxels_[v];
          for (int i = 0; i < vox.n; ++i) f(vox.pts[static_cast<std::size_t>(i)]);
        }
  }

  std::size_t voxels() const { return used_; }
  std::size_t points() const { return points_; }
  std::uint64_t evictions() const { return evictions_; }
  std::uint64_t replacements() const { return replacements_; }  // points given up for spread
  float voxel_m() const { return voxel_m_; }

 private:
  // Count and points first and the voxel on a cache-line boundary: a query reads the fewest lines.
  struct alignas(64) Voxel {
    int n = 0;
    std::array<Vec3f, PerVoxel> pts{};
    std::uint32_t prev = kNone, next = kNone;  // LRU list: head is the most recently used
    std::uint32_t slot = kNone;
  };
  struct Slot {
    std::int64_t key = 0;
    std::uint32_t voxel = kNone;
  };
  static constexpr int kFaceOffsets[7][3] = {{0, 0, 0}, {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};

  static std::int64_t pack(int x, int y, int z) {
    return (static_cast<std::int64_t>(x) & 0x1FFFFF) | ((static_cast<std::int64_t>(y) & 0x1FFFFF) << 21) |
           ((static_cast<std::int64_t>(z) & 0x1FFFFF) << 42);
  }
  // GCC 12 takes a function whose only effect is __builtin_prefetch for a pure one and deletes the
  // calls to it (prefetch() vanished from the LIO update): the empty volatile asm says it has an effect.
  static void prefetch_line(const void* p) {
    __builtin_prefetch(p);
    asm volatile("" : : "r"(p));
  }
  void prefetch_voxel_lines(std::uint32_t v) const {  // a voxel spans two cache lines
    const char* line = reinterpret_cast<const char*>(&voxels_[v]);
    prefetch_line(line);
    prefetch_line(line + 64);
  }
  void index_of(const Vec3f& p, int* ix, int* iy, int* iz) const {
    *ix = static_cast<int>(std::floor(p.x() * inv_));
    *iy = static_cast<int>(std::floor(p.y() * inv_));
    *iz = static_cast<int>(std::floor(p.z() * inv_));
  }
  std::int64_t key_of(const Vec3f& p) const {
    int ix, iy, iz;
    index_of(p, &ix, &iy, &iz);
    return pack(ix, iy, iz);
  }
  static std::size_t home(std::int64_t key) { return hash_slot(static_cast<std::uint64_t>(key), std::countr_zero(kTable)); }
  std::uint32_t find(std::int64_t key) const {
    for (std::size_t s = home(key);; s = (s + 1) & (kTable - 1)) {
      const Slot& slot = slots_[s];
      if (slot.voxel == kNone) return kNone;
      if (slot.key == key) return slot.voxel;
    }
  }
  std::uint32_t create(std::int64_t key) {
    std::uint32_t v;
    if (used_ < MaxVoxels) {
      v = static_cast<std::uint32_t>(used_++);
    } else {
      v = tail_;  // evict the least recently used voxel and reuse its storage
      unlink(v);
      erase_slot(voxels_[v].slot);
      points_ -= static_cast<std::size_t>(voxels_[v].n);
      ++evictions_;
    }
    Voxel& vox = voxels_[v];
    vox.n = 0;
    vox.prev = vox.next = kNone;
    std::size_t s = home(key);
    while (slots_[s].voxel != kNone) s = (s + 1) & (kTable - 1);
    slots_[s] = Slot{key, v};
    vox.slot = static_cast<std::uint32_t>(s);
    push_front(v);
    return v;
  }
  // Backward-shift deletion keeps every probe sequence unbroken.
  void erase_slot(std::uint32_t slot) {
    std::size_t hole = slot;
    slots_[hole] = Slot{};
    for (std::size_t s = (hole + 1) & (kTable - 1); slots_[s].voxel != kNone; s = (s + 1) & (kTable - 1)) {
      const std::size_t h = home(slots_[s].key);
      // Move the entry into the hole if its home is not cyclically in (hole, s].
      const bool between = hole <= s ? (h > hole && h <= s) : (h > hole || h <= s);
      if (!between) {
        slots_[hole] = slots_[s];
        voxels_[slots_[s].voxel].slot = static_cast<std::uint32_t>(hole);
        slots_[s] = Slot{};
        hole = s;
      }
    }
  }
  void unlink(std::uint32_t v) {
    Voxel& x = voxels_[v];
    if (x.prev != kNone) voxels_[x.prev].next = x.next; else head_ = x.next;
    if (x.next != kNone) voxels_[x.next].prev = x.prev; else tail_ = x.prev;
    x.prev = x.next = kNone;
  }
  void push_front(std::uint32_t v) {
    voxels_[v].next = head_;
    voxels_[v].prev = kNone;
    if (head_ != kNone) voxels_[head_].prev = v;
    head_ = v;
    if (tail_ == kNone) tail_ = v;
  }
  void touch(std::uint32_t v) {
    if (head_ == v) return;
    unlink(v);
    push_front(v);
  }

  float voxel_m_ = 0.5f, inv_ = 2.0f, min_d2_ = 0.01f;
  std::array<Slot, kTable> slots_{};
  std::array<Voxel, MaxVoxels> voxels_{};
  std::size_t used_ = 0, points_ = 0;
  std::uint32_t head_ = kNone, tail_ = kNone;
  std::uint64_t evictions_ = 0;
  std::uint64_t replacements_ = 0;
};

}  // namespace aware::tasks
