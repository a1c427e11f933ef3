// LioTask's correspondence search: the plane through each registration point's nearest map points.
// Included by lio_impl.hpp.
#pragma once

#include <algorithm>
#include <cmath>

namespace aware::tasks {

// The plane through the k nearest map points of registration point i (at pw in the world), as
// n.x + d = 0 with a unit normal; plane_ok_[i] says whether there is one.
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::fit_plane(const Vec3f& pw, const typename VoxelMap<V, K>::Probe& probe, int kp, float max_d2,
                                    std::size_t i) {
  plane_ok_[i] = 0;
  Vec3f nb[8];
  float d2[8];
  if (map_.knn(pw, probe, kp, max_d2, nb, d2) < kp) return;
  // Plane n.x + 1 = 0 through the neighbours (least squares, 3x3 normal equations by the
  // adjugate), then unit normal and offset.
  Mat3 AtA = Mat3::Zero();
  Vec3 Atb = Vec3::Zero();
  for (int j = 0; j < kp; ++j) {
    const Vec3 q = nb[j].cast<double>();
    AtA += q * q.transpose();
    Atb -= q;
  }
  const double det = AtA.determinant();
  if (!(std::fabs(det) > 1e-12)) return;
  const Vec3 nraw = AtA.inverse() * Atb;
  const double norm = nraw.norm();
  if (!std::isfinite(norm) || norm < 1e-9) return;
  const Vec3 n = nraw / norm;
  const double d = 1.0 / norm;
  for (int j = 0; j < kp; ++j)
    if (std::fabs(n.dot(nb[j].cast<double>()) + d) > cfg_.plane_thickness_m) return;
  plane_n_[i] = n.cast<float>();
  plane_d_[i] = static_cast<float>(d);
  plane_ok_[i] = 1;
}

// Correspondences: the k nearest map points of every registration point and their plane.
// Software-pipelined so that the cache misses of many points overlap instead of following one
// another: point i + kAhead's table slots are prefetched, point i + kAhead / 2 finds its voxels
// (and prefetches them) while point i is searched and fitted.
template <std::size_t S, std::size_t V, int K, std::size_t I>
void LioTask<S, V, K, I>::search_correspondences(const Mat3f& Rf, const Vec3f& pf, int kp, float max_d2) {
  constexpr std::size_t kAhead = 16, kRing = 32;  // kRing: a power of two > kAhead
  typename VoxelMap<V, K>::Probe probes[kRing];
  Vec3f pws[kRing];
  const std::size_t n = reg_n_;
  planes_fresh_ = true;
  for (std::size_t j = 0; j < std::min(kAhead, n); ++j) {
    pws[j] = Rf * reg_[j] + pf;
    map_.prefetch(pws[j]);
  }
  for (std::size_t j = 0; j < std::min(kAhead / 2, n); ++j) map_.resolve(pws[j], &probes[j]);
  for (std::size_t i = 0; i < n; ++i) {
    if (const std::size_t j = i + kAhead; j < n) {
      pws[j % kRing] = Rf * reg_[j] + pf;
      map_.prefetch(pws[j % kRing]);
    }
    if (const std::size_t j = i + kAhead / 2; j < n) map_.resolve(pws[j % kRing], &probes[j % kRing]);
    fit_plane(pws[i % kRing], probes[i % kRing], kp, max_d2, i);
  }
}

}  // namespace aware::tasks
