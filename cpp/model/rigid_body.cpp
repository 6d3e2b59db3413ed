#include "model/rigid_body.hpp"

#include <cmath>

#include "model/kmath.hpp"
#include "model/mixing.hpp"
#include "model/rk4.hpp"

namespace quadbench {

namespace {

constexpr double kPi = 3.141592653589793;

// The angle nearest `near` of the set {a + 2 pi k}.
double unwrap(double a, double near) {
  return a + 2.0 * kPi * std::round((near - a) / (2.0 * kPi));
}

}  // namespace

Eigen::Matrix3d rotation_of(const Eigen::Vector4d& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Eigen::Matrix3d R;
  R << 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
      2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
      2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y);
  return R;
}

RigidState rigid_derivative(const QuadParams& p, double mass, const PlantExtras& x,
                            const RigidState& s, const ExtInput& in) {
  Inputs U = in.U;
  double wr = in.wr;
  if (x.motor_tau > 0.0) {
    const Eigen::Vector4d w = s.tail<4>();
    U = inputs_from_speeds_squared(p, w.cwiseAbs2());
    wr = -w[0] + w[1] - w[2] + w[3];
  }
  const Eigen::Vector4d q = s.segment<4>(6);
  const Eigen::Vector3d v = s.segment<3>(3), om = s.segment<3>(10);
  RigidState ds;
  ds.head<3>() = v;
  // Thrust along the body z axis, R e3 U1 / m; gravity; the disturbance; drag on the
  // air-relative velocity (world axes, as in the extended paper plant).
  const double a = U[0] / mass;
  const double w = q[0], qx = q[1], qy = q[2], qz = q[3];
  ds[3] = 2.0 * (qx * qz + w * qy) * a + in.dist[0];
  ds[4] = 2.0 * (qy * qz - w * qx) * a + in.dist[1];
  ds[5] = (1.0 - 2.0 * (qx * qx + qy * qy)) * a - p.g + in.dist[2];
  ds.segment<3>(3) -= (x.drag.array() * (v - in.wind).array()).matrix() / mass;
  // q' = q (x) (0, omega) / 2.
  ds[6] = -0.5 * (qx * om[0] + qy * om[1] + qz * om[2]);
  ds[7] = 0.5 * (w * om[0] + qy * om[2] - qz * om[1]);
  ds[8] = 0.5 * (w * om[1] + qz * om[0] - qx * om[2]);
  ds[9] = 0.5 * (w * om[2] + qx * om[1] - qy * om[0]);
  // J omega' = tau - omega x (J omega + h e3), h = Jr sum(spin_i w_i) = -Jr Wr.
  const Eigen::Vector3d J(p.Jxx, p.Jyy, p.Jzz);
  Eigen::Vector3d L = J.cwiseProduct(om);
  L[2] += -p.Jr * wr;
  const Eigen::Vector3d tau(U[1], U[2], U[3]);
  const Eigen::Vector3d gyro(om[1] * L[2] - om[2] * L[1], om[2] * L[0] - om[0] * L[2],
                             om[0] * L[1] - om[1] * L[0]);  // omega x L
  ds.segment<3>(10) = (tau - gyro).cwiseQuotient(J);
  if (x.motor_tau > 0.0)
    ds.tail<4>() = (in.w_cmd - s.tail<4>()) / x.motor_tau;
  else
    ds.tail<4>().setZero();
  return ds;
}

RigidState rk4_rigid_step(const QuadParams& p, double mass, const PlantExtras& x,
                          const RigidState& s, const ExtInput& in, double dt) {
  RigidState out =
      rk4_step([&](const RigidState& v) { return rigid_derivative(p, mass, x, v, in); }, s, dt);
  // RK4 keeps |q| = 1 to O(dt^5) a step; this keeps it exact. Eigen's normalize() written
  // out in its own order of sums (two packets of two), which the batched kernel repeats.
  const double q0 = out[6], q1 = out[7], q2 = out[8], q3 = out[9];
  const double z = (q0 * q0 + q2 * q2) + (q1 * q1 + q3 * q3);
  if (z > 0.0) {
    const double n = std::sqrt(z);
    for (int i = 6; i < 10; ++i) out[i] = out[i] / n;
  }
  return out;
}

RigidState rigid_from_state(const State& s, double rotor_speed) {
  const double hphi = 0.5 * s[3], hth = 0.5 * s[4], hpsi = 0.5 * s[5];
  const double cr = std::cos(hphi), sr = std::sin(hphi), cp = std::cos(hth), sp = std::sin(hth);
  const double cy = std::cos(hpsi), sy = std::sin(hpsi);
  RigidState r;
  r.head<3>() = s.head<3>();
  r.segment<3>(3) = s.segment<3>(6);
  // q = qz(psi) (x) qy(theta) (x) qx(phi): the ZYX Euler angles' rotation.
  r[6] = cr * cp * cy + sr * sp * sy;
  r[7] = sr * cp * cy - cr * sp * sy;
  r[8] = cr * sp * cy + sr * cp * sy;
  r[9] = cr * cp * sy - sr * sp * cy;
  const double sphi = std::sin(s[3]), cphi = std::cos(s[3]);
  const double sth = std::sin(s[4]), cth = std::cos(s[4]);
  const double dphi = s[9], dth = s[10], dpsi = s[11];
  r[10] = dphi - sth * dpsi;
  r[11] = cphi * dth + sphi * cth * dpsi;
  r[12] = -sphi * dth + cphi * cth * dpsi;
  r.tail<4>().setConstant(rotor_speed);
  return r;
}

State state_from_rigid(const RigidState& r, double psi_prev) {
  // atan2, asin, sin and cos as the batched kernel computes them (kmath.hpp), and
  // tan theta as sin theta / cos theta.
  const double w = r[6], x = r[7], y = r[8], z = r[9];
  const double phi = kmath::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double sin_th = 2.0 * (w * y - z * x);
  const double theta = kmath::asin(sin_th > 1.0 ? 1.0 : (sin_th < -1.0 ? -1.0 : sin_th));
  const double psi = unwrap(kmath::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
                            psi_prev);
  double sphi, cphi, sth, cth;
  kmath::sincos2(phi, theta, sphi, cphi, sth, cth);
  const double tth = sth / cth;
  const double p = r[10], q = r[11], rr = r[12];
  const double qs = q * sphi + rr * cphi;  // the body rates' part about the yawed vertical
  State s;
  s.head<3>() = r.head<3>();
  s[3] = phi;
  s[4] = theta;
  s[5] = psi;
  s.segment<3>(6) = r.segment<3>(3);
  s[9] = p + tth * qs;
  s[10] = q * cphi - rr * sphi;
  s[11] = qs / cth;
  return s;
}

}  // namespace quadbench
