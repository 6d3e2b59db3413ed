// Dryden turbulence (MIL-F-8785C, MIL-HDBK-1797): the gust velocity as coloured
// noise, sampled once per control step.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "sim/random.hpp"

namespace quadbench {

// Dryden gusts in the wind axes (u longitudinal, v lateral, w vertical) with intensities
// sigma (m/s) and length scales L (m) per axis, carried past the vehicle at the airspeed V
// (m/s) given at each step; tau_i = L_i / V. With unit white noise xi:
//   longitudinal (u): H_u(s) = sigma_u sqrt(2 tau_u) / (1 + tau_u s)
//   lateral (v) and vertical (w): H(s) = sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2
// i.e. the Dryden spectra Phi_u(w) = sigma^2 (2 tau / pi) / (1 + (tau w)^2) and
// Phi_v(w) = sigma^2 (tau / pi) (1 + 3 (tau w)^2) / (1 + (tau w)^2)^2 (one-sided, per
// rad/s), each with variance sigma^2. The filters are discretised exactly for white
// noise over a step dt (the transition matrix and the noise covariance of the linear
// SDE), so at a steady airspeed the sampled gust has exactly the Dryden variance and
// autocorrelation
//   R_u(t) = sigma^2 exp(-t / tau),  R_v(t) = sigma^2 exp(-t / tau) (1 - t / (2 tau))
// at every dt. The states are kept in units of their stationary spread, which is the same
// for every tau, so a changing airspeed changes the gusts' time scale but never their
// variance. It starts in its stationary distribution (no warm-up transient).
class DrydenGust {
 public:
  DrydenGust(const Eigen::Vector3d& sigma, const Eigen::Vector3d& length_scale, double dt,
             std::uint64_t seed);

  // The gust velocity (m/s, wind axes) at the current step, then advance one step with the
  // filters' time constants at airspeed V (m/s, > 0).
  Eigen::Vector3d sample(double airspeed);

 private:
  void set_airspeed(double airspeed);

  Eigen::Vector3d sigma_, length_;
  double dt_;
  double airspeed_ = 0.0;  // the one the step matrices below are for
  Stream noise_;
  // Longitudinal: x' = (-x + xi) / tau, scaled to unit variance: x <- phi x + q n.
  double phi_u_ = 0.0, q_u_ = 0.0;
  double u_ = 0.0;
  // Lateral and vertical: the cascade z1' = (-z1 + xi) / tau, z2' = (-z2 + z1) / tau, kept
  // as y = sqrt(2 tau) z (stationary covariance [[1, 1/2], [1/2, 1/2]] whatever tau), output
  // sigma (sqrt(3) y1 + (1 - sqrt(3)) y2) / sqrt(2); y <- F y + C n, F = exp(A dt),
  // C = chol(2 tau Q).
  Eigen::Matrix2d f_[2], c_[2];
  Eigen::Vector2d y_[2];
};

}  // namespace quadbench
