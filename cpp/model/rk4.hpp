// Classical fixed-step fourth-order Runge-Kutta.
#pragma once

#include <cmath>

#include "model/plant.hpp"

namespace quadbench {

// One step of size dt from s for ds/dt = f(s); the input is held by the caller
// (zero-order hold), so f does not depend on time.
template <class Vec, class F>
Vec rk4_step(F&& f, const Vec& s, double dt) {
  const Vec k1 = f(s);
  const Vec k2 = f(s + (0.5 * dt) * k1);
  const Vec k3 = f(s + (0.5 * dt) * k2);
  const Vec k4 = f(s + dt * k3);
  return s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

namespace detail {

// sin(a + d), cos(a + d) from sin a, cos a: for |d| < 0.05 by Taylor series
// (truncation below 1e-17, i.e. within rounding of std::sin), else directly.
inline void shift(double a, double d, double sa, double ca, double& s, double& c) {
  if (std::abs(d) < 0.05) {
    const double d2 = d * d;
    const double sd = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0))));
    const double cd =
        1.0 - d2 * 0.5 *
                  (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0) * (1.0 - d2 * (1.0 / 56.0))));
    s = sa * cd + ca * sd;
    c = ca * cd - sa * sd;
  } else {
    kmath::sincos(a + d, s, c);
  }
}

inline AngleTrig shifted(const State& s, const AngleTrig& t, const State& k, double h) {
  AngleTrig out;
  shift(s[3], h * k[3], t.sphi, t.cphi, out.sphi, out.cphi);
  shift(s[4], h * k[4], t.sth, t.cth, out.sth, out.cth);
  shift(s[5], h * k[5], t.spsi, t.cpsi, out.spsi, out.cpsi);
  return out;
}

}  // namespace detail

// rk4_step for the plant with its input held, reusing the trigonometry of s
// (tr = AngleTrig::of(s)): the stages' angles differ from s's by h k, whose sines
// follow from the angle-sum identities. Same result as rk4_step on
// plant_derivative to rounding, at a quarter of the sin/cos calls.
inline State rk4_plant_step(const QuadParams& p, double mass, const State& s, const AngleTrig& tr,
                            const PlantInput& in, double dt) {
  const double h = 0.5 * dt;
  const State k1 = plant_derivative(p, mass, s, tr, in);
  const State k2 = plant_derivative(p, mass, s + h * k1, detail::shifted(s, tr, k1, h), in);
  const State k3 = plant_derivative(p, mass, s + h * k2, detail::shifted(s, tr, k2, h), in);
  const State k4 = plant_derivative(p, mass, s + dt * k3, detail::shifted(s, tr, k3, dt), in);
  return s + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace quadbench
