#include "tools/sil/trace.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace aware::sil {
namespace {
std::string jnum(double v) {  // JSON has no NaN or Inf; trace.csv writes them as null too
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
}  // namespace

void write_trace_headers(std::ostream& trace, std::ostream& landscape) {
  landscape << "t_s,yaw_rad,best_heading_rad";
  for (int k = 0; k < board::Sweep::kCandidates; k += kLandscapeStep)
    landscape << ",j_body_deg_" << 360 * k / board::Sweep::kCandidates;
  landscape << '\n';
  trace << "t_s,yaw_rad,yaw_rate_rad_s,lambda_p,lambda_v,lambda_a,lambda_yaw_rate,lambda_obs,j_obs_current,"
           "best_heading_rad,j_obs_best,unknown_current,unknown_pano,guided,target_heading_rad,lio_matched_frac,"
           "lio_residual_m,lio_info_min,lio_degenerate_dirs,lio_speed_m_s,lio_pos_sigma_m,lio_gyro_bias_rad_s,"
           "lio_accel_bias_m_s2,lio_phase,lio_resets,clearance_m,sfc_faces,sfc_room_m,sfc_backup_m_s,hold_reason\n";
}

void write_trace_rows(std::ostream& trace, std::ostream& landscape, const board::Stack& s, double t_s,
                      double yaw_true, double yaw_rate_true, double clearance_m) {
  const auto& r = s.topics.observability.get();
  const auto& w = s.topics.weights.get();
  trace << t_s << ',' << yaw_true << ',' << yaw_rate_true << ',' << w.lambda_p << ',' << w.lambda_v << ','
        << w.lambda_a << ',' << w.lambda_yaw_rate << ',' << w.lambda_obs << ',' << jnum(r.j_current) << ','
        << std::remainder(yaw_true + r.best_yaw_body_rad, 2 * kPi) << ',' << jnum(r.best_j) << ','
        << r.unknown_current << ','
        << static_cast<double>(s.tasks.pano.stats().unknown_pixels) / board::Pano::kPixels << ','
        << (r.guided ? 1 : 0) << ',' << std::remainder(yaw_true + r.target_yaw_body_rad, 2 * kPi);
  {  // what the LIO saw in this scan: registration, degeneracy, and how plausible its state is
    const tasks::LioStatus& ls = s.tasks.lio.status();
    const tasks::LioState& x = s.tasks.lio.state();
    const auto& P = s.tasks.lio.covariance();
    trace << ',' << (ls.registration_points > 0 ? static_cast<double>(ls.correspondences) / ls.registration_points : 0.0)
          << ',' << ls.mean_residual_m << ',' << ls.position_info_eigenvalues.minCoeff() << ','
          << ls.degenerate_directions << ',' << x.v_world_m_s.norm() << ','
          << std::sqrt(std::max(0.0, P.block<3, 3>(3, 3).trace())) << ',' << x.gyro_bias.norm() << ','
          << x.accel_bias.norm() << ',' << static_cast<int>(ls.phase) << ',' << ls.resets << ',' << clearance_m;
  }
  {  // the corridor the plan had to keep: its faces, the estimate's room to the nearest, the backup speed
    const auto& c = s.topics.corridor.get();
    const Vec3 p = s.topics.state.get().p_world_m;
    double room = INFINITY;
    for (const auto& h : c.faces) room = std::min(room, h.d - h.n.dot(p));
    trace << ',' << c.faces.size() << ',' << jnum(c.faces.size() > 0 ? room : NAN) << ',' << c.backup_world_m_s.norm()
          << ',' << static_cast<int>(s.diag.hold_reason);
  }
  trace << '\n';
  landscape << t_s << ',' << yaw_true << ',' << std::remainder(yaw_true + r.best_yaw_body_rad, 2 * kPi);
  for (int k = 0; k < board::Sweep::kCandidates; k += kLandscapeStep) landscape << ',' << jnum(s.tasks.sweep.j(k));
  landscape << '\n';
}

}  // namespace aware::sil
