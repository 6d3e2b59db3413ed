// Classical fixed-step fourth-order Runge-Kutta.
#pragma once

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

}  // namespace quadbench
