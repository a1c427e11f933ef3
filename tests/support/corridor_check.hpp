// How far a point is outside a corridor: > 0 when it violates some face (shared by the sfc tests).
#pragma once

#include <algorithm>

#include "models/messages.hpp"

namespace aware::test {

template <class Corridor>  // msg::Corridor<NG>
double worst_inside(const Corridor& c, const Vec3& p) {
  double w = -1e30;
  for (const auto& h : c) w = std::max(w, h.n.dot(p) - h.d);
  return w;
}

}  // namespace aware::test
