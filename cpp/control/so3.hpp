// Rotations as the full-state laws compute them (geo, indi; the error model's body rates),
// each sum written out in the batched kernel's order so that its lanes
// (batch/lanes/rotation.hpp) round alike.
#pragma once

#include <Eigen/Core>

#include "model/plant.hpp"

namespace quadbench::so3 {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// vee of a (near) skew-symmetric matrix: hat(vee(M)) = M.
inline Vector3d vee(const Matrix3d& M) { return {M(2, 1), M(0, 2), M(1, 0)}; }

// A^T B, A v and a . b summed in the batched kernel's order, each product rounded on
// its own: Eigen's matrix products use fused multiply-add where the CPU has it in
// its baseline (AArch64), the kernel never does.
inline Matrix3d tmul(const Matrix3d& A, const Matrix3d& B) {
  Matrix3d C;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) C(i, k) = A(0, i) * B(0, k) + A(1, i) * B(1, k) + A(2, i) * B(2, k);
  return C;
}
inline Vector3d mul(const Matrix3d& A, const Vector3d& v) {
  Vector3d o;
  for (int i = 0; i < 3; ++i) o[i] = A(i, 0) * v[0] + A(i, 1) * v[1] + A(i, 2) * v[2];
  return o;
}
// Body rates of ZYX Euler angles (sines and cosines in t) moving at their rates:
// p = phi' - psi' sin theta, q = theta' cos phi + psi' cos theta sin phi,
// r = -theta' sin phi + psi' cos theta cos phi.
inline Vector3d body_rates(const AngleTrig& t, double dphi, double dth, double dpsi) {
  return {dphi - t.sth * dpsi, t.cphi * dth + t.cth * t.sphi * dpsi,
          -t.sphi * dth + t.cth * t.cphi * dpsi};
}

inline double dot(const Vector3d& a, const Vector3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// R = Rz(psi) Ry(theta) Rx(phi), the plant's convention (its thrust direction is R e3).
inline Matrix3d rotation(const AngleTrig& t) {
  Matrix3d R;
  R << t.cpsi * t.cth, t.cpsi * t.sth * t.sphi - t.spsi * t.cphi,
      t.cpsi * t.sth * t.cphi + t.spsi * t.sphi,  //
      t.spsi * t.cth, t.spsi * t.sth * t.sphi + t.cpsi * t.cphi,
      t.spsi * t.sth * t.cphi - t.cpsi * t.sphi,  //
      -t.sth, t.cth * t.sphi, t.cth * t.cphi;
  return R;
}

}  // namespace quadbench::so3
