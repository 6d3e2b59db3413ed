// The outer loop of Eqs. 10-12: virtual accelerations -> commanded attitude and thrust.
#pragma once

#include "model/params.hpp"

namespace quadbench {

struct OuterLoopConfig {
  double tilt_limit = 0.7853981633974483;  // rad (45 deg): |phi_d|, |theta_d| are clipped to it
  double thrust_floor = 0.981;             // m/s^2: uz + g is floored here (0.1 g), so the
                                           // vehicle is never asked to pull itself down
};

struct AttitudeCommand {
  double phi = 0.0;    // phi_d, rad (saturated)
  double theta = 0.0;  // theta_d, rad (saturated)
  double lift = 0.0;   // uz + g after the floor, m/s^2
};

// Eq. 10 and the singularity-free form of Eqs. 8/9 (SPEC.md):
//   theta_d = atan(A cos psi_d + B sin psi_d),
//   phi_d   = atan(cos theta_d (A sin psi_d - B cos psi_d)),  A = ux/(uz+g), B = uy/(uz+g).
AttitudeCommand attitude_command(double ux, double uy, double uz, double psi_d, const QuadParams& p,
                                 const OuterLoopConfig& cfg);

// Eq. 12: U1 = (uz + g) m / (cos phi cos theta) with the measured phi, theta.
double total_thrust(double lift, double phi, double theta, double mass);

}  // namespace quadbench
