// geo in the batched kernel: GeoRun::step (control/geo.cpp) for W lanes, with Eigen's order
// of sums in its products. Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/rotation.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
struct GeoLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using R3 = Rotation<V>;

  enum : int {
    kFy = 0,    // 4 filter outputs: d phi_c, d theta_c, dd phi_c, dd theta_c
    kFu = 4,    // 4 their previous inputs
    kC1 = 8,    // 2 filter coefficients c1: phi, theta
    kC2 = 10,   // 2 filter coefficients c2
    kDbY = 12,  // 3 filter outputs: the desired body rates' derivative (rigid body)
    kDbU = 15,  // 3 their previous inputs
    kCount = 18
  };

  // phi.N and theta.N (gains 8 and 11).
  static void init(const LawInit& in) {
    in.filter_coeffs(kC1, kC2, in.corner_scale * in.gains[8]);
    in.filter_coeffs(kC1 + 1, kC2 + 1, in.corner_scale * in.gains[11]);
  }

  static LawOut<V> step(LawIO<Arch>& io, const LawIn<V, M>& in) {
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Trig<V>& tr = in.trig;
    const Ref<V>& r = in.r;
    const M& first = in.first;
    const V& wr = in.wr_prev;
    auto g = [&](int i) { return io.gain(i); };
    V a[3];
    for (int i = 0; i < 3; ++i) {
      const V e_x = s[i] - r.pos[i], e_v = s[6 + i] - r.vel[i];
      a[i] = -(g(2 * i) * e_x) - g(2 * i + 1) * e_v + r.acc[i];
    }
    a[2] = a[2] + p.g;
    a[2] = max_of(a[2], p.floor);
    const V a_xy = xsimd::sqrt(a[0] * a[0] + a[1] * a[1]);
    const M tilted = xsimd::atan2(a_xy, a[2]) > p.tilt;
    const V f = a[2] * p.tan_tilt / a_xy;
    a[0] = xsimd::select(tilted, a[0] * f, a[0]);
    a[1] = xsimd::select(tilted, a[1] * f, a[1]);
    const V norm = xsimd::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    const V b3d[3] = {a[0] / norm, a[1] / norm, a[2] / norm};
    const typename R3::M3 R = R3::rotation(tr.sphi, tr.cphi, tr.sth, tr.cth, tr.spsi, tr.cpsi);
    LawOut<V> out;
    const V Rz[3] = {R.a[0][2], R.a[1][2], R.a[2][2]};
    out.U[0] = p.m * R3::dot(a, Rz);

    const V cps = r.cpsi, sps = r.spsi;
    const V h[3] = {cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]};
    const V phi_c = xsimd::atan2(-h[1], xsimd::sqrt(h[0] * h[0] + h[2] * h[2]));
    const V theta_c = xsimd::atan2(h[0], h[2]);
    V sphc, cphc, sthc, cthc;
    sincos(phi_c, sphc, cphc);
    sincos(theta_c, sthc, cthc);
    const typename R3::M3 Rd = R3::rotation(sphc, cphc, sthc, cthc, sps, cps);
    V Om_d[3] = {io.filter(kFy, kFu, io.ld(kC1), io.ld(kC2), phi_c, first),
                 io.filter(kFy + 1, kFu + 1, io.ld(kC1 + 1), io.ld(kC2 + 1), theta_c, first),
                 r.dpsi};
    V dOm_d[3] = {io.filter(kFy + 2, kFu + 2, io.ld(kC1), io.ld(kC2), Om_d[0], first),
                  io.filter(kFy + 3, kFu + 3, io.ld(kC1 + 1), io.ld(kC2 + 1), Om_d[1], first),
                  r.ddpsi};

    V Om[3] = {s[9], s[10], s[11]};
    V gyro[3] = {p.Jr * wr * s[10], (-p.Jr) * wr * s[9], V(0.0)};
    if (in.job.rigid) {
      // body_rates (geo.cpp) of the state and of the command; the command's through the
      // filters (roll's corner for yaw); the rigid body's gyroscopic sign.
      R3::body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], Om);
      R3::body_rates(sphc, cphc, sthc, cthc, Om_d[0], Om_d[1], Om_d[2], Om_d);
      for (int i = 0; i < 3; ++i) {
        const int c = i < 2 ? i : 0;
        dOm_d[i] = io.filter(kDbY + i, kDbU + i, io.ld(kC1 + c), io.ld(kC2 + c), Om_d[i], first);
      }
      gyro[0] = (-p.Jr) * wr * Om[1];
      gyro[1] = p.Jr * wr * Om[0];
    }
    const typename R3::M3 RtRd = R3::tmul(R, Rd);
    const typename R3::M3 RdtR = R3::tmul(Rd, R);
    // vee(Rd^T R - R^T Rd) / 2
    const V e_R[3] = {V(0.5) * (RdtR.a[2][1] - RtRd.a[2][1]),
                      V(0.5) * (RdtR.a[0][2] - RtRd.a[0][2]),
                      V(0.5) * (RdtR.a[1][0] - RtRd.a[1][0])};
    const typename R3::V3 Om_ref = R3::mul(RtRd, Om_d);
    const V e_Om[3] = {Om[0] - Om_ref.x[0], Om[1] - Om_ref.x[1], Om[2] - Om_ref.x[2]};
    const typename R3::V3 c1 = R3::cross(Om, Om_ref.x);
    const typename R3::V3 ff = R3::mul(RtRd, dOm_d);
    const V J[3] = {p.Jxx, p.Jyy, p.Jzz};
    const V JOm[3] = {J[0] * Om[0], J[1] * Om[1], J[2] * Om[2]};
    const typename R3::V3 c2 = R3::cross(Om, JOm);
    constexpr int kAtt[3] = {6, 9, 12};  // kR of phi, theta, psi; kOmega follows each
    for (int i = 0; i < 3; ++i) {
      const V kR = g(kAtt[i]), kO = g(kAtt[i] + 1);
      const V v = -(kR * e_R[i]) - kO * e_Om[i] - c1.x[i] + ff.x[i];
      out.U[1 + i] = J[i] * v + c2.x[i] + gyro[i];
    }
    out.phi_d = phi_c;
    out.theta_d = theta_c;
    return out;
  }
};

}  // namespace
}  // namespace quadbench::batch
