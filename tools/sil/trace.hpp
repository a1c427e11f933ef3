// The per-frame flight files (trace.csv, landscape.csv) from the stack's state after a major frame,
// shared by `aware sim` and `aware replay` so that a replay writes them the same way.
#pragma once

#include <ostream>

#include "board/common/stack.hpp"

namespace aware::sil {

inline constexpr int kLandscapeStep = 5;  // landscape.csv: every 5th candidate (5 deg with 360 candidates)

void write_trace_headers(std::ostream& trace, std::ostream& landscape);
// One row of each: t_s and the truth (yaw, yaw rate, clearance) at the scan the stack just processed.
void write_trace_rows(std::ostream& trace, std::ostream& landscape, const board::Stack& s, double t_s,
                      double yaw_true_rad, double yaw_rate_true_rad_s, double clearance_m);

}  // namespace aware::sil
