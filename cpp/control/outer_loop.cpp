#include "control/outer_loop.hpp"

#include <algorithm>
#include <cmath>

#include "model/kmath.hpp"

namespace quadbench {

AttitudeCommand attitude_command(double ux, double uy, double uz, double psi_d, const QuadParams& p,
                                 const OuterLoopConfig& cfg) {
  AttitudeCommand cmd;
  cmd.lift = std::max(uz + p.g, cfg.thrust_floor);
  const double A = ux / cmd.lift, B = uy / cmd.lift;
  // psi_d = 0 (the paper's reference) needs no trigonometry: sin 0 = 0, cos 0 = 1 exactly.
  const double sp = psi_d == 0.0 ? 0.0 : std::sin(psi_d);
  const double cp = psi_d == 0.0 ? 1.0 : std::cos(psi_d);
  const double tan_theta = A * cp + B * sp;
  const double theta = kmath::atan(tan_theta);
  // cos(atan(x)) = 1 / sqrt(1 + x^2): the unsaturated theta_d, as Eqs. 8/9 use it.
  const double phi = kmath::atan((A * sp - B * cp) / std::sqrt(1.0 + tan_theta * tan_theta));
  cmd.theta = std::clamp(theta, -cfg.tilt_limit, cfg.tilt_limit);
  cmd.phi = std::clamp(phi, -cfg.tilt_limit, cfg.tilt_limit);
  return cmd;
}

double total_thrust(double lift, double phi, double theta, double mass) {
  return lift * mass / (std::cos(phi) * std::cos(theta));
}

}  // namespace quadbench
