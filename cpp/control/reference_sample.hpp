// One sample of a reference trajectory: what every law is asked to track at t.
#pragma once

#include <Eigen/Core>

namespace quadbench {

struct ReferenceSample {
  Eigen::Vector3d pos, vel, acc;  // xd, yd, zd and their analytic derivatives
  double psi = 0.0, dpsi = 0.0, ddpsi = 0.0;
};

}  // namespace quadbench
