#include "model/mixing.hpp"

#include <algorithm>
#include <cmath>

namespace quadbench {

Eigen::Vector4d rotor_speeds_squared(const QuadParams& p, const Inputs& U) {
  const double S = U[0] / p.kt;          // sum of w_i^2
  const double a = U[1] / (p.l * p.kt);  // w4^2 - w2^2
  const double b = U[2] / (p.l * p.kt);  // w3^2 - w1^2
  const double c = U[3] / p.km;          // (w2^2 + w4^2) - (w1^2 + w3^2)
  return {0.25 * (S - c) - 0.5 * b, 0.25 * (S + c) - 0.5 * a, 0.25 * (S - c) + 0.5 * b,
          0.25 * (S + c) + 0.5 * a};
}

Inputs inputs_from_speeds_squared(const QuadParams& p, const Eigen::Vector4d& w2) {
  return {p.kt * w2.sum(), p.l * p.kt * (w2[3] - w2[1]), p.l * p.kt * (w2[2] - w2[0]),
          p.km * (w2[1] + w2[3] - w2[0] - w2[2])};
}

Eigen::Vector4d allocate_speeds_squared(const QuadParams& p, const Inputs& U, double max_speed) {
  const double cap = max_speed * max_speed;
  const double collective = 0.25 * U[0] / p.kt;
  // The torque part sums to zero over the rotors, so lo <= 0 <= hi.
  Eigen::Vector4d torque = rotor_speeds_squared(p, U).array() - collective;
  double lo = torque.minCoeff(), hi = torque.maxCoeff();
  if (hi - lo > cap) {
    const double k = cap / (hi - lo);
    torque *= k;
    lo *= k;
    hi *= k;
  }
  // As the batched kernel clamps: v < lo ? lo : hi < v ? hi : v. Not std::clamp, which
  // libstdc++ computes as min(max(v, lo), hi): the two differ when rounding leaves the
  // scaled torque part a last bit wider than cap (-lo > cap - hi).
  const double base_lo = -lo, base_hi = cap - hi;
  const double base =
      collective < base_lo ? base_lo : (base_hi < collective ? base_hi : collective);
  return (torque.array() + base).cwiseMax(0.0).cwiseMin(cap);  // the last guard is rounding
}

Rotors rotors_for(const QuadParams& p, const Inputs& U, double max_speed) {
  Eigen::Vector4d w2 = std::isfinite(max_speed) ? allocate_speeds_squared(p, U, max_speed)
                                                : rotor_speeds_squared(p, U).cwiseMax(0.0);
  Rotors r;
  r.w = w2.cwiseSqrt();
  r.wr = -r.w[0] + r.w[1] - r.w[2] + r.w[3];
  return r;
}

}  // namespace quadbench
