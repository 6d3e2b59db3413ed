// The ITSE of Eq. 68 and the tuner's cost of a failed run.
#pragma once

#include <array>

namespace quadbench {

// One control step's ITSE term: t (sum of the six squared errors) dt.
inline double itse_term(double t, const std::array<double, 6>& e, double dt) {
  double sq = 0.0;
  for (double v : e) sq += v * v;
  return t * sq * dt;
}

// An upper bound on the ITSE of any run that did not diverge: every counted
// step has |position error| <= pos_bound, |e_phi|, |e_theta| < pi/2 + tilt_limit
// and |e_psi| <= yaw_bound, and sum t_k dt <= T^2 / 2.
double stable_itse_bound(double duration, double pos_bound, double tilt_limit, double yaw_bound);

// The cost of a run that diverged at t_end: bound (2 - t_end / T), larger than
// any stable run's ITSE and smaller the longer the run survived.
double divergence_penalty(double t_end, double duration, double bound);

}  // namespace quadbench
