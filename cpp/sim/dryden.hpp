// Dryden turbulence (MIL-F-8785C, MIL-HDBK-1797): the gust velocity as coloured
// noise, sampled once per control step.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "sim/random.hpp"

namespace quadbench {

// Isotropic Dryden gusts with intensity sigma (m/s), length scale L (m) and the
// airspeed V (m/s) that carries the frozen turbulence field past the vehicle;
// tau = L / V. With unit white noise xi:
//   longitudinal (x): H_u(s) = sigma sqrt(2 tau) / (1 + tau s)
//   lateral (y) and vertical (z): H_v(s) = sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2
// i.e. the Dryden spectra Phi_u(w) = sigma^2 (2 tau / pi) / (1 + (tau w)^2) and
// Phi_v(w) = sigma^2 (tau / pi) (1 + 3 (tau w)^2) / (1 + (tau w)^2)^2 (one-sided, per
// rad/s), each with variance sigma^2. The filters are discretised exactly for white
// noise over a step dt (the transition matrix and the noise covariance of the linear
// SDE), so the sampled gust has exactly the Dryden variance and autocorrelation
//   R_u(t) = sigma^2 exp(-t / tau),  R_v(t) = sigma^2 exp(-t / tau) (1 - t / (2 tau))
// at every dt. It starts in its stationary distribution (no warm-up transient).
class DrydenGust {
 public:
  DrydenGust(double sigma, double length_scale, double airspeed, double dt, std::uint64_t seed);

  // The gust velocity (m/s) at the current step, then advance one step.
  Eigen::Vector3d sample();

  double tau() const { return tau_; }

 private:
  double sigma_, tau_;
  Stream noise_;
  // Longitudinal: one state, x' = (-x + xi) / tau scaled to variance 1.
  double phi_u_, q_u_;
  double u_ = 0.0;
  // Lateral and vertical: the cascade z1' = (-z1 + xi) / tau, z2' = (-z2 + z1) / tau,
  // output sqrt(tau) (sqrt(3) z1 + (1 - sqrt(3)) z2); F = exp(A dt), C = chol(Q).
  Eigen::Matrix2d f_, c_;
  Eigen::Vector2d z_[2];
};

}  // namespace quadbench
