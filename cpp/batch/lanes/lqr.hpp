// lqr in the batched kernel: LqrRun::step (control/lqr.cpp) for W lanes - error_model's
// feedforward, error_state and feedback (control/error_model.cpp), each operation in the
// scalar code's order. The gain matrix K is a lane constant (lane_consts.cpp): designed per
// row by lqr_design for the row's model and step, outside the kernel, and copied into the
// lane's fields at its start. Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/rotation.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
struct LqrLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using R3 = Rotation<V>;

  static constexpr int kStates = 12, kInputs = 4;
  enum : int {
    kK = 0,  // 48: K(i, j) at kK + i * 12 + j (the lane constants' row-major order)
    kCount = kK + kInputs * kStates
  };

  static void init(const LawInit& in) {
    for (int i = 0; i < kInputs * kStates; ++i) in.set(kK + i, in.consts[i]);
  }

  static LawOut<V> step(LawIO<Arch>& io, const LawIn<V, M>& in) {
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Ref<V>& r = in.r;

    // feedforward
    const V a[3] = {r.acc[0], r.acc[1], max_of(r.acc[2] + p.g, p.floor)};
    const V norm = xsimd::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    const V U_ff[4] = {p.m * norm, V(0.0), V(0.0), p.Jzz * r.ddpsi};
    const V c = r.cpsi, sn = r.spsi;  // std::cos, std::sin of psi_ref (tables.hpp)
    const V b[3] = {a[0] / norm, a[1] / norm, a[2] / norm};
    const V h[3] = {c * b[0] + sn * b[1], c * b[1] - sn * b[0], b[2]};
    const V lim = p.tilt, nlim = -p.tilt;
    const V phi = clamp(xsimd::atan2(-h[1], xsimd::sqrt(h[0] * h[0] + h[2] * h[2])), nlim, lim);
    const V theta = clamp(xsimd::atan2(h[0], h[2]), nlim, lim);

    // error_state
    V dx[kStates];
    const V ex = s[0] - r.pos[0], ey = s[1] - r.pos[1];
    const V evx = s[6] - r.vel[0], evy = s[7] - r.vel[1];
    dx[0] = c * ex + sn * ey;
    dx[1] = c * ey - sn * ex;
    dx[2] = s[2] - r.pos[2];
    dx[6] = c * evx + sn * evy;
    dx[7] = c * evy - sn * evx;
    dx[8] = s[8] - r.vel[2];
    dx[3] = s[3] - phi;
    dx[4] = s[4] - theta;
    dx[5] = s[5] - r.psi;
    if (in.job.rigid) {
      const Trig<V>& tr = in.trig;
      V w[3], wf[3];
      R3::body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], w);
      V sphf, cphf, sthf, cthf;
      sincos(phi, sphf, cphf);
      sincos(theta, sthf, cthf);
      R3::body_rates(sphf, cphf, sthf, cthf, V(0.0), V(0.0), r.dpsi, wf);
      for (int i = 0; i < 3; ++i) dx[9 + i] = w[i] - wf[i];
    } else {
      dx[9] = s[9];
      dx[10] = s[10];
      dx[11] = s[11] - r.dpsi;
    }

    // feedback: u = U_ff - K dx, each sum from 0.0 in index order
    LawOut<V> out;
    for (int i = 0; i < kInputs; ++i) {
      V sum(0.0);
      for (int j = 0; j < kStates; ++j) sum = sum + io.ld(kK + i * kStates + j) * dx[j];
      out.U[i] = U_ff[i] - sum;
    }
    out.phi_d = phi;
    out.theta_d = theta;
    return out;
  }
};

}  // namespace
}  // namespace quadbench::batch
