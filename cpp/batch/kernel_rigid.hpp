// The batched kernel's rigid-body plant (model/rigid_body.cpp, docs/model.md "The
// rigid-body plant"): rigid_derivative, rk4_rigid_step with its renormalisation, and
// state_from_rigid, each in the scalar code's order of operations, so that a lane flies
// as the scalar engine's featured loop does, bit for bit. The scalar side computes atan2,
// asin, sin and cos as one lane of these (model/kmath.hpp); the one std::round (the yaw's
// unwrapping) is libm's, lane by lane, in both.
//
// A lane's rigid state x[17] = position 0..2, velocity 3..5, quaternion 6..9 (w, x, y, z),
// body rates 10..12, rotor speeds 13..16, as RigidState.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cmath>

#include "batch/job.hpp"
#include "batch/kernel_fields.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

constexpr int kRigidStates = 17;

template <class V>
class RigidPlant {
 public:
  static constexpr int W = static_cast<int>(V::size);

  RigidPlant(const Job& job, const PlantConsts<V>& c) : j_(job), c_(c) {}

  // rigid_derivative: the step's held input (U, wr, the disturbance's acceleration dist,
  // the air's velocity wind, the rotor commands w_cmd) -> dx.
  void derivative(const V* x, const V* U_in, const V& wr_in, const V* dist, const V* wind,
                  const V* w_cmd, V* dx) const {
    const PlantConsts<V>& p = c_;
    V U[4] = {U_in[0], U_in[1], U_in[2], U_in[3]};
    V wr = wr_in;
    if (j_.lag) {
      V w2[4];
      for (int i = 0; i < 4; ++i) w2[i] = x[13 + i] * x[13 + i];
      inputs_from(p, w2, U);
      wr = -x[13] + x[14] - x[15] + x[16];
    }
    const V mass = p.mass;
    const V w = x[6], qx = x[7], qy = x[8], qz = x[9];
    const V om0 = x[10], om1 = x[11], om2 = x[12];
    for (int i = 0; i < 3; ++i) dx[i] = x[3 + i];
    const V a = U[0] / mass;
    dx[3] = V(2.0) * (qx * qz + w * qy) * a + dist[0];
    dx[4] = V(2.0) * (qy * qz - w * qx) * a + dist[1];
    dx[5] = (V(1.0) - V(2.0) * (qx * qx + qy * qy)) * a - p.g + dist[2];
    for (int i = 0; i < 3; ++i)
      dx[3 + i] = dx[3 + i] - p.drag[i] * (x[3 + i] - wind[i]) / mass;
    dx[6] = V(-0.5) * (qx * om0 + qy * om1 + qz * om2);
    dx[7] = V(0.5) * (w * om0 + qy * om2 - qz * om1);
    dx[8] = V(0.5) * (w * om1 + qz * om0 - qx * om2);
    dx[9] = V(0.5) * (w * om2 + qx * om1 - qy * om0);
    const V J[3] = {p.Jxx, p.Jyy, p.Jzz};
    const V L0 = J[0] * om0, L1 = J[1] * om1, L2 = J[2] * om2 + (-p.Jr) * wr;
    const V gyro[3] = {om1 * L2 - om2 * L1, om2 * L0 - om0 * L2, om0 * L1 - om1 * L0};
    for (int i = 0; i < 3; ++i) dx[10 + i] = (U[1 + i] - gyro[i]) / J[i];
    for (int i = 0; i < 4; ++i)
      dx[13 + i] = j_.lag ? (w_cmd[i] - x[13 + i]) / p.tau : V(0.0);
  }

  // rk4_rigid_step, in place: rk4_step, then q / |q| with |q|^2 summed as Eigen sums it.
  void step(V* x, const V* U, const V& wr, const V* dist, const V* wind, const V* w_cmd) const {
    const V dt(j_.dt), h(0.5 * j_.dt);
    V k1[kRigidStates], k2[kRigidStates], k3[kRigidStates], k4[kRigidStates], y[kRigidStates];
    derivative(x, U, wr, dist, wind, w_cmd, k1);
    for (int i = 0; i < kRigidStates; ++i) y[i] = x[i] + h * k1[i];
    derivative(y, U, wr, dist, wind, w_cmd, k2);
    for (int i = 0; i < kRigidStates; ++i) y[i] = x[i] + h * k2[i];
    derivative(y, U, wr, dist, wind, w_cmd, k3);
    for (int i = 0; i < kRigidStates; ++i) y[i] = x[i] + dt * k3[i];
    derivative(y, U, wr, dist, wind, w_cmd, k4);
    const V c(j_.dt / 6.0);
    for (int i = 0; i < kRigidStates; ++i)
      x[i] = x[i] + c * (k1[i] + V(2.0) * k2[i] + V(2.0) * k3[i] + k4[i]);
    const V z = (x[6] * x[6] + x[8] * x[8]) + (x[7] * x[7] + x[9] * x[9]);
    const auto positive = z > V(0.0);
    const V n = xsimd::sqrt(z);
    for (int i = 6; i < 10; ++i) x[i] = xsimd::select(positive, x[i] / n, x[i]);
  }

  // state_from_rigid: the 12-state a law sees of x, psi unwrapped to the branch nearest
  // psi_prev.
  static void euler(const V* x, const V& psi_prev, V* s) {
    constexpr double kTwoPi = 2.0 * 3.141592653589793;
    const V w = x[6], qx = x[7], qy = x[8], qz = x[9];
    const V phi = xsimd::atan2(V(2.0) * (w * qx + qy * qz), V(1.0) - V(2.0) * (qx * qx + qy * qy));
    const V sin_th = V(2.0) * (w * qy - qz * qx);
    const V theta = xsimd::asin(
        xsimd::select(sin_th > V(1.0), V(1.0), xsimd::select(sin_th < V(-1.0), V(-1.0), sin_th)));
    const V yaw = xsimd::atan2(V(2.0) * (w * qz + qx * qy), V(1.0) - V(2.0) * (qy * qy + qz * qz));
    // unwrap: yaw + 2 pi round((psi_prev - yaw) / 2 pi), with std::round's halfway cases.
    alignas(64) double turns[W];
    ((psi_prev - yaw) / V(kTwoPi)).store_aligned(turns);
    for (int l = 0; l < W; ++l) turns[l] = std::round(turns[l]);
    const V psi = yaw + V(kTwoPi) * V::load_aligned(turns);
    V sphi, cphi, sth, cth;
    sincos(phi, sphi, cphi);
    sincos(theta, sth, cth);
    const V tth = sth / cth;
    const V p = x[10], q = x[11], rr = x[12];
    const V qs = q * sphi + rr * cphi;
    for (int i = 0; i < 3; ++i) {
      s[i] = x[i];
      s[6 + i] = x[3 + i];
    }
    s[3] = phi;
    s[4] = theta;
    s[5] = psi;
    s[9] = p + tth * qs;
    s[10] = q * cphi - rr * sphi;
    s[11] = qs / cth;
  }

 private:
  const Job& j_;
  const PlantConsts<V>& c_;
};

}  // namespace
}  // namespace quadbench::batch
