// The filtered differentiator N s / (s + N) of Eq. 13, discretised by Tustin.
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

}  // namespace quadbench
