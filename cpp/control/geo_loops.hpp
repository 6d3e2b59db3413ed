// The loops geo and indi share (docs/model.md, "geo" and "indi"): the flatness outer loop
// with the desired attitude of the reference's heading, and the attitude loop's desired
// angular acceleration. Their lanes (batch/lanes/geo_loops.hpp) compute the same,
// operation for operation.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "control/controller.hpp"
#include "control/so3.hpp"
#include "model/kmath.hpp"

namespace quadbench::geo_loops {

using Eigen::Matrix3d;
using Eigen::Vector3d;

struct Outer {
  Vector3d a;              // the desired acceleration, floored and tilt-limited
  double thrust;           // m a . R e3
  double phi_c, theta_c;   // the desired attitude (the reference's heading)
  AngleTrig td;            // its sines and cosines
  Matrix3d R, Rd;          // the attitude and the desired one
};

// Position: a = -kx e_x - kv e_v + acc_d + g e3, a_z floored, the tilt limited; the thrust
// along the body's axis; the attitude with heading psi_d (ZYX yaw, as the ITSE measures
// it) whose thrust axis is a / |a|: with h = Rz(-psi_d) b3d = Ry(theta) Rx(phi) e3,
// phi_c = atan2(-h_y, |(h_x, h_z)|), theta_c = atan2(h_x, h_z).
inline Outer outer(const ControlInput& in, const Vector3d& kx, const Vector3d& kv,
                   const QuadParams& p, const OuterLoopConfig& limits) {
  using namespace so3;
  const State& s = in.state;
  const ReferenceSample& r = in.ref;
  Outer o;
  const Vector3d e_x = s.head<3>() - r.pos;
  const Vector3d e_v = s.segment<3>(6) - r.vel;
  Vector3d& a = o.a;
  a = -kx.cwiseProduct(e_x) - kv.cwiseProduct(e_v) + r.acc;
  a[2] += p.g;
  a[2] = std::max(a[2], limits.thrust_floor);
  const double a_xy = std::sqrt(a[0] * a[0] + a[1] * a[1]);
  if (kmath::atan2(a_xy, a[2]) > limits.tilt_limit) {
    const double f = a[2] * std::tan(limits.tilt_limit) / a_xy;
    a[0] *= f;
    a[1] *= f;
  }
  const Vector3d b3d = a / std::sqrt(dot(a, a));
  o.R = rotation(in.trig);
  o.thrust = p.m * dot(a, o.R.col(2));
  const double cps = std::cos(r.psi), sps = std::sin(r.psi);
  const Vector3d h(cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]);
  o.phi_c = kmath::atan2(-h[1], std::sqrt(h[0] * h[0] + h[2] * h[2]));
  o.theta_c = kmath::atan2(h[0], h[2]);
  o.td = AngleTrig{0.0, 0.0, 0.0, 0.0, sps, cps};
  kmath::sincos2(o.phi_c, o.theta_c, o.td.sphi, o.td.cphi, o.td.sth, o.td.cth);
  o.Rd = rotation(o.td);
  return o;
}

// nu = -kR e_R - kOmega e_Omega - Omega x Omega_ref + R^T Rd dOmega_d, with
// e_R = vee(Rd^T R - R^T Rd) / 2, Omega_ref = R^T Rd Omega_d, e_Omega = Omega - Omega_ref.
inline Vector3d attitude_accel(const Matrix3d& R, const Matrix3d& Rd, const Vector3d& Omega,
                               const Vector3d& Omega_d, const Vector3d& dOmega_d,
                               const Vector3d& kR, const Vector3d& kOmega) {
  using namespace so3;
  const Matrix3d RtRd = tmul(R, Rd);
  const Vector3d e_R = 0.5 * vee(tmul(Rd, R) - RtRd);
  const Vector3d Omega_ref = mul(RtRd, Omega_d);
  const Vector3d e_Omega = Omega - Omega_ref;
  return -kR.cwiseProduct(e_R) - kOmega.cwiseProduct(e_Omega) - Omega.cross(Omega_ref) +
         mul(RtRd, dOmega_d);
}

}  // namespace quadbench::geo_loops
