// The filtered differentiator N s / (s + N) of Eq. 13, discretised by Tustin, and the
// second-order Butterworth low-pass of indi's incremental loop.
#pragma once

namespace quadbench {

// Tustin (bilinear) discretisation at step dt:
//   y[k] = c1 (u[k] - u[k-1]) + c2 y[k-1],  c1 = 2N/(2 + N dt), c2 = (2 - N dt)/(2 + N dt).
// Chosen because it differentiates a ramp without steady-state gain error
// (a step-invariant discretisation over-reads slopes by N dt / 2, 5 % at N = 100)
// and is stable for every N dt > 0. The first sample starts the filter at rest
// (u[-1] = u[0], y = 0): no derivative kick from a non-zero initial error.
class FilteredDerivative {
 public:
  FilteredDerivative() = default;
  FilteredDerivative(double corner, double dt)
      : c1_(2.0 * corner / (2.0 + corner * dt)), c2_((2.0 - corner * dt) / (2.0 + corner * dt)) {}

  double update(double u) {
    if (started_) {
      y_ = c1_ * (u - u_prev_) + c2_ * y_;
    } else {
      started_ = true;
      y_ = 0.0;
    }
    u_prev_ = u;
    return y_;
  }

  double value() const { return y_; }

 private:
  double c1_ = 0.0, c2_ = 0.0;
  double u_prev_ = 0.0, y_ = 0.0;
  bool started_ = false;
};

// The second-order Butterworth low-pass N^2 / (s^2 + sqrt(2) N s + N^2), discretised by
// Tustin (s = (2/dt) (z - 1)/(z + 1), no prewarping: the digital corner is
// (2/dt) atan(N dt/2), 0.08 % below N at N = 100 rad/s, dt = 1 ms), as a direct form I:
//   y[k] = b0 (u[k] + 2 u[k-1] + u[k-2]) - a1 y[k-1] - a2 y[k-2],
//   b0 = N^2/a0, a1 = 2 (N^2 - c^2)/a0, a2 = (c^2 - sqrt(2) N c + N^2)/a0,
//   a0 = c^2 + sqrt(2) N c + N^2, c = 2/dt.
// Unit gain at DC and stable for every N dt > 0. The first sample starts it at rest at
// that sample (u[-1] = u[-2] = y[-1] = y[-2] = u[0], y[0] = u[0]), so a signal that
// starts constant passes unchanged. Two signals through two filters built alike stay
// synchronised: the filter is linear and time-invariant, so it commutes with any linear
// map applied before or after it (indi filters the rates' increments and the rotors'
// torque alike for that reason).
class LowPass2 {
 public:
  LowPass2() = default;
  LowPass2(double corner, double dt) {
    const double c = 2.0 / dt, n2 = corner * corner, c2 = c * c;
    const double cs = 1.4142135623730951 * corner * c;
    const double a0 = c2 + cs + n2;
    b0_ = n2 / a0;
    a1_ = 2.0 * (n2 - c2) / a0;
    a2_ = (c2 - cs + n2) / a0;
  }

  double update(double u) {
    if (!started_) {
      started_ = true;
      u1_ = u2_ = y1_ = y2_ = u;
      return u;
    }
    const double y = b0_ * (u + 2.0 * u1_ + u2_) - a1_ * y1_ - a2_ * y2_;
    u2_ = u1_;
    u1_ = u;
    y2_ = y1_;
    y1_ = y;
    return y;
  }

  double value() const { return y1_; }

 private:
  double b0_ = 0.0, a1_ = 0.0, a2_ = 0.0;
  double u1_ = 0.0, u2_ = 0.0, y1_ = 0.0, y2_ = 0.0;
  bool started_ = false;
};

}  // namespace quadbench
