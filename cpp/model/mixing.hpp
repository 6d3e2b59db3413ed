// Rotor mixing of SPEC.md ("+" configuration) and the rotor relative speed Wr.
#pragma once

#include <Eigen/Core>
#include <limits>

#include "model/params.hpp"
#include "model/plant.hpp"

namespace quadbench {

// w_i^2 that produce U exactly under
//   U1 = kt sum w_i^2, U2 = l kt (w4^2 - w2^2), U3 = l kt (w3^2 - w1^2),
//   U4 = km (w2^2 + w4^2 - w1^2 - w3^2).
// May be negative: the caller decides what to do with an infeasible U.
Eigen::Vector4d rotor_speeds_squared(const QuadParams& p, const Inputs& U);

// U produced by the given squared rotor speeds (the forward mixing).
Inputs inputs_from_speeds_squared(const QuadParams& p, const Eigen::Vector4d& w2);

struct Rotors {
  Eigen::Vector4d w;  // rad/s, >= 0
  double wr;          // -w1 + w2 - w3 + w4, rad/s
};

// Rotor speeds for U. Without a limit (max_speed = inf): w_i^2 of U with a negative
// one clipped to 0, then Wr; the plant still receives U as commanded (SPEC: no
// actuator limits). With a finite limit: the rotors of allocate_speeds_squared().
Rotors rotors_for(const QuadParams& p, const Inputs& U,
                  double max_speed = std::numeric_limits<double>::infinity());

// Squared rotor speeds within [0, max_speed^2] that keep the torques of U when it
// is infeasible ("torque priority", as flight-control mixers desaturate): the
// collective part (U1 / 4 kt per rotor) moves as little as needed to fit the
// torque part between the limits; only when the torque part alone spans more than
// max_speed^2 is it scaled down, uniformly, to fit. A feasible U is unchanged.
Eigen::Vector4d allocate_speeds_squared(const QuadParams& p, const Inputs& U, double max_speed);

}  // namespace quadbench
