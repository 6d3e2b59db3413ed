// Rotor mixing of SPEC.md ("+" configuration) and the rotor relative speed Wr.
#pragma once

#include <Eigen/Core>
#include <limits>

#include "params.hpp"
#include "plant.hpp"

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

// Rotor speeds for U: w_i^2 clipped to [0, max_speed^2], then Wr.
Rotors rotors_for(const QuadParams& p, const Inputs& U,
                  double max_speed = std::numeric_limits<double>::infinity());

}  // namespace quadbench
