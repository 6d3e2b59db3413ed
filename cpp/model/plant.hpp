// The plant of SPEC.md: Eq. 1 with its first three lines read as accelerations.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "model/kmath.hpp"
#include "model/params.hpp"

namespace quadbench {

// s = [x, y, z, phi, theta, psi, dx, dy, dz, dphi, dtheta, dpsi] (SI, rad).
using State = Eigen::Matrix<double, 12, 1>;
// U = [U1 thrust (N), U2 roll, U3 pitch, U4 yaw torque (N m)].
using Inputs = Eigen::Vector4d;

// Everything the plant sees over one step, held constant by the zero-order hold.
struct PlantInput {
  Inputs U = Inputs::Zero();
  double wr = 0.0;                                 // rotor relative speed, rad/s
  Eigen::Vector3d dist = Eigen::Vector3d::Zero();  // added to ddx, ddy, ddz (m/s^2)
};

// Sines and cosines of phi, theta, psi: all the trigonometry the plant needs, as the
// batched kernel computes them (kmath.hpp).
struct AngleTrig {
  double sphi, cphi, sth, cth, spsi, cpsi;
  static AngleTrig of(const State& s) {
    AngleTrig t;
    kmath::sincos2(s[3], s[4], t.sphi, t.cphi, t.sth, t.cth);
    kmath::sincos(s[5], t.spsi, t.cpsi);
    return t;
  }
};

// ds/dt for a plant of mass `mass` (which may differ from p.m: mass uncertainty),
// with the trigonometry of s's angles given.
inline State plant_derivative(const QuadParams& p, double mass, const State& s, const AngleTrig& tr,
                              const PlantInput& in) {
  // Products with reciprocals where the physics divides, as the batched kernel computes.
  const double a = in.U[0] * (1.0 / mass);
  const double dphi = s[9], dth = s[10], dpsi = s[11];

  State ds;
  ds.head<6>() = s.tail<6>();
  ds[6] = (tr.spsi * tr.sphi + tr.cpsi * tr.sth * tr.cphi) * a + in.dist[0];
  ds[7] = (tr.spsi * tr.sth * tr.cphi - tr.cpsi * tr.sphi) * a + in.dist[1];
  ds[8] = -p.g + tr.cth * tr.cphi * a + in.dist[2];
  ds[9] = ((p.Jyy - p.Jzz) * dth * dpsi - p.Jr * in.wr * dth + in.U[1]) * (1.0 / p.Jxx);
  ds[10] = ((p.Jzz - p.Jxx) * dphi * dpsi + p.Jr * in.wr * dphi + in.U[2]) * (1.0 / p.Jyy);
  ds[11] = ((p.Jxx - p.Jyy) * dphi * dth + in.U[3]) * (1.0 / p.Jzz);
  return ds;
}

inline State plant_derivative(const QuadParams& p, double mass, const State& s,
                              const PlantInput& in) {
  return plant_derivative(p, mass, s, AngleTrig::of(s), in);
}

}  // namespace quadbench
