// Implementation of SfcBuilder.
#pragma once

#include <algorithm>
#include <cmath>

namespace aware::tasks {

template <int MaxH, std::size_t MaxPoints>
Status SfcBuilder<MaxH, MaxPoints>::build(const float* x, const float* y, const float* z, std::size_t n,
                                          const Mat3& R_world_body, const Vec3& p_world_body,
                                          const Vec3& p_ref_end_world, Corridor<MaxH>* out) {
  const std::uint64_t builds = stats_.builds + 1, rejected = stats_.rejected_inputs;
  stats_ = SfcStats{};
  stats_.builds = builds;
  stats_.rejected_inputs = rejected;
  if (out == nullptr || (n > 0 && (x == nullptr || y == nullptr || z == nullptr))) return Status::kInvalidArgument;
  if (!R_world_body.allFinite() || !p_world_body.allFinite() || !p_ref_end_world.allFinite()) {
    ++stats_.rejected_inputs;
    stats_.status = Status::kNotFinite;
    return Status::kNotFinite;  // the previous corridor stays
  }
  // Seed segment in the body frame: from the vehicle (origin) towards the reference.
  Seed sd;
  const Vec3 p1 = R_world_body.transpose() * (p_ref_end_world - p_world_body);
  sd.len = p1.norm();
  sd.u = sd.len > 1e-9 ? Vec3(p1 / sd.len) : Vec3::UnitX();
  sd.len = std::min(sd.len, cfg_.max_seed_length_m);
  const double r = cfg_.vehicle_radius_m + cfg_.margin_m;
  double e = cfg_.local_range_m;
  const double reach = e * std::sqrt(3.0) + r;  // farther points cannot come within r of the box
  // Seed frame: u along the seed, v and w across it (the box's axes).
  const Vec3& u = sd.u;
  sd.v = std::abs(u.z()) < 0.9 ? Vec3(u.cross(Vec3::UnitZ()).normalized()) : Vec3(u.cross(Vec3::UnitX()).normalized());
  sd.w = u.cross(sd.v);

  float nearest2f = 1e30f;
  const std::size_t m = gather(x, y, z, n, sd, reach, e + r, &nearest2f);
  for (std::size_t i = 0; i < m; ++i) cd_[i] = std::sqrt(cd_[i]);
  const double nearest_to_vehicle = std::sqrt(static_cast<double>(nearest2f));
  stats_.points_considered = static_cast<int>(m);
  Status st = Status::kOk;
  // Already within r of an obstacle: keep r (SfcConfig::margin_faces).
  if (nearest_to_vehicle < r) {
    stats_.inside_margin = true;
    st = Status::kDegraded;
    backup_inside_margin(m, r);
  }
  shorten_seed(m, r, &sd);

  out->clear();
  const Mat3& R = R_world_body;
  auto emit = [&](const Vec3& nb, double db) {
    const Vec3 nw = R * nb;  // world frame: n_w . p <= d_b + n_w . p_world_body
    (void)out->push_back(Halfspace{nw, db + nw.dot(p_world_body)});
  };
  double clearance = 1e30;
  for (std::size_t i = 0; i < m; ++i) clearance = std::min<double>(clearance, cd_[i]);
  stats_.seed_clearance_m = m > 0 ? clearance : reach;
  const std::size_t alive = nearest_first_faces(m, sd, r, emit);
  if (cfg_.margin_faces != SfcConfig::MarginFaces::kThrough) {
    // Two faces that face each other and leave no room (a passage narrower than 2 r) become one
    // plane midway between them, both faces along their mean normal: the largest clearance the
    // passage has, and no wedge between slightly tilted faces for the plan to slide along (out of
    // the passage, up or down).
    const std::size_t faces = out->size();
    for (std::size_t i = 0; i < faces; ++i)
      for (std::size_t j = i + 1; j < faces; ++j) {
        Halfspace &a = (*out)[i], &b = (*out)[j];
        if (a.n.dot(b.n) > -0.9) continue;
        // Offsets from the vehicle (world offsets carry n . p).
        const double oa = a.d - a.n.dot(p_world_body), ob = b.d - b.n.dot(p_world_body);
        if (oa + ob >= 0.0) continue;
        const Vec3 n_mean = (a.n - b.n).normalized();
        const double mid = 0.5 * (oa - ob);
        a.n = n_mean;
        a.d = n_mean.dot(p_world_body) + mid;
        b.n = -n_mean;
        b.d = -n_mean.dot(p_world_body) - mid;
      }
    if (stats_.inside_margin) {
      // Faces that keep r around a vehicle already within it on several sides (walls, floor and
      // ceiling of a passage narrower than 2 r, not only two opposite walls) can leave no room near
      // it, and the plan then runs fast to wherever the faces' room or least violation lies (a
      // metre down, in a narrow real map). From the point the backup vector leads to, cyclic
      // projections onto the violated faces look for a point they keep; if none lies within
      // SfcConfig::give_way_beyond_m of it, each face gives way as far as the backup point, so the
      // corridor holds that point and the plan moves there.
      const Vec3 q_backup = p_world_body + R * stats_.backup_body_m;
      Vec3 q = q_backup;
      bool inside = false;
      for (int sweep = 0; sweep < kRoomSweeps && !inside; ++sweep) {
        inside = true;
        for (const auto& f : *out) {
          const double excess = f.n.dot(q) - f.d;
          if (excess > 0.0) {
            q -= excess * f.n;
            inside = false;
          }
        }
      }
      if (!inside || (q - q_backup).norm() > cfg_.give_way_beyond_m) {
        for (auto& f : *out) f.d = std::max(f.d, f.n.dot(q_backup));
        stats_.faces_gave_way = true;
      }
    }
  }
  if (alive > 0) {
    // Out of faces: shrink the box until every remaining point is at least r outside one of its
    // faces (in the seed frame a point (a, b, c) needs e <= max(-a, a - L, |b|, |c|) - r).
    for (std::size_t i = 0; i < alive; ++i) {
      const Vec3 q(cx_[i], cy_[i], cz_[i]);
      const double a = u.dot(q), b = std::abs(sd.v.dot(q)), c = std::abs(sd.w.dot(q));
      e = std::min(e, std::max({-a, a - sd.len, b, c}) - r);
    }
    e = std::max(e, 0.0);
    stats_.capacity_reached = true;
    st = Status::kOverflow;
  }
  // The segment-aligned box.
  emit(-u, e);
  emit(u, sd.len + e);
  emit(sd.v, e);
  emit(-sd.v, e);
  emit(sd.w, e);
  emit(-sd.w, e);
  stats_.halfspaces = static_cast<int>(out->size());
  stats_.inflation_m = r;
  stats_.status = st;
  return st;
}

// Candidates: finite points within r of the box (farther ones cannot come within r of anything
// the corridor keeps, which lies inside the box), in float; most points are far. cd_ holds the
// squared distance to the seed; *nearest2f the squared distance of the nearest one to the vehicle.
template <int MaxH, std::size_t MaxPoints>
std::size_t SfcBuilder<MaxH, MaxPoints>::gather(const float* x, const float* y, const float* z, std::size_t n,
                                                const Seed& sd, double reach, double side_m, float* nearest2f) {
  std::size_t m = 0;
  const Vec3 &u = sd.u, &v = sd.v, &w = sd.w;
  const float ux = static_cast<float>(u.x()), uy = static_cast<float>(u.y()), uz = static_cast<float>(u.z());
  const float vx = static_cast<float>(v.x()), vy = static_cast<float>(v.y()), vz = static_cast<float>(v.z());
  const float wx = static_cast<float>(w.x()), wy = static_cast<float>(w.y()), wz = static_cast<float>(w.z());
  const float flen = static_cast<float>(sd.len), reach2 = static_cast<float>(reach * reach);
  const float side = static_cast<float>(side_m);  // the box inflated by r (a superset of the r-neighbourhood)
  // The test runs on whole batches (Eigen packets; a scalar pass with its data-dependent
  // branches was most of the build's time), then the near points are compacted branch-free:
  // every point is written and kept only if near, into arrays with a spare entry at the end.
  using Batch = Eigen::Array<float, kSfcBatch, 1>;
  float nearest = *nearest2f;
  for (std::size_t base = 0; base < n && m < MaxPoints; base += kSfcBatch) {
    const int cnt = static_cast<int>(std::min<std::size_t>(kSfcBatch, n - base));
    Batch px = Batch::Zero(), py = Batch::Zero(), pz = Batch::Zero();  // a short batch's tail: unused
    px.head(cnt) = Eigen::Map<const Batch>(x + base, kSfcBatch).head(cnt);
    py.head(cnt) = Eigen::Map<const Batch>(y + base, kSfcBatch).head(cnt);
    pz.head(cnt) = Eigen::Map<const Batch>(z + base, kSfcBatch).head(cnt);
    const Batch a = ux * px + uy * py + uz * pz;
    const Batch sc = a.max(0.0f).min(flen);
    const Batch d2 = (px - sc * ux).square() + (py - sc * uy).square() + (pz - sc * uz).square();
    const Batch b = vx * px + vy * py + vz * pz, c = wx * px + wy * py + wz * pz;
    // How far outside the reach and the inflated box, <= 0 when near: float packets only (Eigen
    // does not vectorise boolean arrays). The last term is NaN for a non-finite point (p - p),
    // so such a point is never near whatever max() does with NaN.
    const Batch outside = (d2 - reach2).max(-side - a).max(a - (flen + side)).max(b.abs() - side).max(c.abs() - side) +
                          ((px - px) + (py - py) + (pz - pz));
    const Batch q2 = px.square() + py.square() + pz.square();
    for (int j = 0; j < cnt && m < MaxPoints; ++j) {
      const bool near = outside(j) <= 0.0f;
      cx_[m] = px(j);
      cy_[m] = py(j);
      cz_[m] = pz(j);
      cd_[m] = d2(j);
      nearest = near && q2(j) < nearest ? q2(j) : nearest;
      m += near ? 1u : 0u;
    }
  }
  *nearest2f = nearest;
  return m;
}

// Within the margin: the weighted outward direction of the points within r (SfcStats::backup_body_m).
template <int MaxH, std::size_t MaxPoints>
void SfcBuilder<MaxH, MaxPoints>::backup_inside_margin(std::size_t m, double r) {
  Vec3 push = Vec3::Zero();
  double weight = 0.0, deepest = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    const Vec3 q(cx_[i], cy_[i], cz_[i]);
    const double d = q.norm();
    if (!(d < r) || d < 1e-6) continue;
    push -= (r - d) / d * q;
    weight += r - d;
    deepest = std::max(deepest, r - d);
  }
  if (weight > 0.0) stats_.backup_body_m = push * (deepest / weight);
}

// The reference runs into an obstacle: stop the seed where it enters the first inflated point.
template <int MaxH, std::size_t MaxPoints>
void SfcBuilder<MaxH, MaxPoints>::shorten_seed(std::size_t m, double r, Seed* sd) {
  const Vec3& u = sd->u;
  double shortened = sd->len;
  for (std::size_t i = 0; i < m; ++i) {
    if (cd_[i] >= r) continue;
    const double uq = u.x() * cx_[i] + u.y() * cy_[i] + u.z() * cz_[i];
    const double qq = double(cx_[i]) * cx_[i] + double(cy_[i]) * cy_[i] + double(cz_[i]) * cz_[i];
    const double disc = std::max(0.0, uq * uq - qq + r * r);
    shortened = std::min(shortened, std::max(0.0, 0.999 * (uq - std::sqrt(disc))));
  }
  if (shortened < sd->len) {
    const double len = shortened;
    sd->len = len;
    stats_.seed_shortened = true;
    for (std::size_t i = 0; i < m; ++i) {
      const double qx = cx_[i], qy = cy_[i], qz = cz_[i];
      const double s = std::clamp(u.x() * qx + u.y() * qy + u.z() * qz, 0.0, len);
      const double dx = qx - s * u.x(), dy = qy - s * u.y(), dz = qz - s * u.z();
      cd_[i] = static_cast<float>(std::sqrt(dx * dx + dy * dy + dz * dz));
    }
  }
}

// Nearest-first half-spaces. One pass per face: drop the points the added face already keeps r
// away (n . q >= n . q_face), and find the nearest survivor for the next face. Returns how many
// points no face keeps away (the box must then shrink).
template <int MaxH, std::size_t MaxPoints>
template <class Emit>
std::size_t SfcBuilder<MaxH, MaxPoints>::nearest_first_faces(std::size_t m, const Seed& sd, double r, Emit& emit) {
  const Vec3& u = sd.u;
  const double len = sd.len;
  std::size_t alive = m;
  int faces = 0;
  std::size_t best = 0;  // nearest surviving point: found while filtering for the previous face
  for (std::size_t i = 1; i < alive; ++i) best = cd_[i] < cd_[best] ? i : best;
  while (alive > 0 && faces < MaxH - 6) {
    const Vec3 q(cx_[best], cy_[best], cz_[best]);
    const double s = std::clamp(u.dot(q), 0.0, len);
    const Vec3 off = q - s * u;
    if (off.norm() < 1e-9) {  // on the seed itself (a point at the vehicle's own position)
      --alive;
      std::swap(cx_[best], cx_[alive]);
      std::swap(cy_[best], cy_[alive]);
      std::swap(cz_[best], cz_[alive]);
      std::swap(cd_[best], cd_[alive]);
      best = 0;
      for (std::size_t i = 1; i < alive; ++i) best = cd_[i] < cd_[best] ? i : best;
      continue;
    }
    const Vec3 nrm = off.normalized();
    const double nq = nrm.dot(q);
    // Within r: the face keeps r and cuts the vehicle off, or passes through it (SfcConfig::margin_faces;
    // with kKeepWhereSeen sfc_frame puts faces back through the vehicle where the way back is unseen).
    emit(nrm, cfg_.margin_faces != SfcConfig::MarginFaces::kThrough ? nq - r : std::max(nq - r, 0.0));
    ++faces;
    // One pass: drop what this face keeps r away, compact the rest (branch-free, as above) and
    // find the nearest survivor for the next face.
    // In double, as nq: in float the face's own point could round to "stays" and come back.
    const double fx = nrm.x(), fy = nrm.y(), fz = nrm.z();
    const double limit = nq - 1e-9;
    std::size_t keep = 0;
    float best_d = 1e30f;
    best = 0;
    for (std::size_t i = 0; i < alive; ++i) {
      const float px = cx_[i], py = cy_[i], pz = cz_[i], d = cd_[i];
      const bool stays = fx * px + fy * py + fz * pz < limit;
      cx_[keep] = px;
      cy_[keep] = py;
      cz_[keep] = pz;
      cd_[keep] = d;
      const bool better = stays && d < best_d;
      best = better ? keep : best;
      best_d = better ? d : best_d;
      keep += stays ? 1u : 0u;
    }
    alive = keep;
  }
  return alive;
}

}  // namespace aware::tasks
