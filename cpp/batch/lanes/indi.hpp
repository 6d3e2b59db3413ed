// indi in the batched kernel: IndiRun::step (control/indi.cpp) for W lanes: geo's outer
// loop and attitude error (lanes/geo.hpp) for the desired angular acceleration nu, then
// the increment on the measured angular acceleration and the rotors' torque, each through
// LowPass2 (control/filter.hpp). Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/geo_loops.hpp"
#include "batch/lanes/rotation.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
struct IndiLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using R3 = Rotation<V>;

  enum : int {
    kFy = 0,       // 4 filter outputs: d phi_c, d theta_c, dd phi_c, dd theta_c
    kFu = 4,       // 4 their previous inputs
    kC1 = 8,       // 3 FilteredDerivative coefficients c1: phi, theta, psi
    kC2 = 11,      // 3 their c2
    kDbY = 14,     // 3 filter outputs: the desired body rates' derivative (rigid body)
    kDbU = 17,     // 3 their previous inputs
    kB0 = 20,      // 3 LowPass2 coefficients b0, per axis
    kA1 = 23,      // 3 a1
    kA2 = 26,      // 3 a2
    kRate = 29,    // 12 the angular acceleration's LowPass2: u1, u2, y1, y2 (3 each)
    kTorque = 41,  // 12 the rotors' torque's LowPass2, alike
    kOmPrev = 53,  // 3 the previous step's rates
    kInvDt = 56,   // 1 / dt
    kCount = 57
  };
  static constexpr int kU1 = 0, kU2 = 3, kY1 = 6, kY2 = 9;  // within kRate, kTorque

  // N of phi, theta, psi (gains 8, 11, 14): the differentiators' and the low-passes'
  // corners, as IndiRun's constructor computes them.
  static void init(const LawInit& in) {
    for (int i = 0; i < 3; ++i) {
      const double corner = in.corner_scale * in.gains[8 + 3 * i];
      in.filter_coeffs(kC1 + i, kC2 + i, corner);
      // LowPass2(corner, dt)
      const double c = 2.0 / in.dt, n2 = corner * corner, c2 = c * c;
      const double cs = 1.4142135623730951 * corner * c;
      const double a0 = c2 + cs + n2;
      in.set(kB0 + i, n2 / a0);
      in.set(kA1 + i, 2.0 * (n2 - c2) / a0);
      in.set(kA2 + i, (c2 - cs + n2) / a0);
    }
    in.set(kInvDt, 1.0 / in.dt);
  }

  // LowPass2::update of axis i of the filter at field base: at rest at the first sample.
  static V lowpass2(LawIO<Arch>& io, int base, int i, const V& u, const M& first) {
    const V u1 = io.ld(base + kU1 + i), u2 = io.ld(base + kU2 + i);
    const V y1 = io.ld(base + kY1 + i), y2 = io.ld(base + kY2 + i);
    const V y = io.ld(kB0 + i) * (u + V(2.0) * u1 + u2) - io.ld(kA1 + i) * y1 -
                io.ld(kA2 + i) * y2;
    const V out = xsimd::select(first, u, y);
    io.st(base + kU2 + i, xsimd::select(first, u, u1));
    io.st(base + kU1 + i, u);
    io.st(base + kY2 + i, xsimd::select(first, u, y1));
    io.st(base + kY1 + i, out);
    return out;
  }

  static LawOut<V> step(LawIO<Arch>& io, const LawIn<V, M>& in) {
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Trig<V>& tr = in.trig;
    const Ref<V>& r = in.r;
    const M& first = in.first;

    // Position and desired attitude (geo's).
    const typename GeoLoops<Arch>::Outer o = GeoLoops<Arch>::outer(io, in);
    LawOut<V> out;
    out.U[0] = o.thrust;
    V Om_d[3] = {io.filter(kFy, kFu, io.ld(kC1), io.ld(kC2), o.phi_c, first),
                 io.filter(kFy + 1, kFu + 1, io.ld(kC1 + 1), io.ld(kC2 + 1), o.theta_c, first),
                 r.dpsi};
    V dOm_d[3] = {io.filter(kFy + 2, kFu + 2, io.ld(kC1), io.ld(kC2), Om_d[0], first),
                  io.filter(kFy + 3, kFu + 3, io.ld(kC1 + 1), io.ld(kC2 + 1), Om_d[1], first),
                  r.ddpsi};
    V Om[3] = {s[9], s[10], s[11]};
    if (in.job.rigid) {  // the body's rates; the command's, each axis through its own corner
      R3::body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], Om);
      R3::body_rates(o.sphc, o.cphc, o.sthc, o.cthc, Om_d[0], Om_d[1], Om_d[2], Om_d);
      for (int i = 0; i < 3; ++i)
        dOm_d[i] = io.filter(kDbY + i, kDbU + i, io.ld(kC1 + i), io.ld(kC2 + i), Om_d[i], first);
    }

    // The attitude loop: nu (geo's, without the model).
    V nu[3];
    GeoLoops<Arch>::attitude_accel(io, o.R, o.Rd, Om, Om_d, dOm_d, nu);

    // The increment.
    const V* w = in.w_prev;
    const V w2[4] = {w[0] * w[0], w[1] * w[1], w[2] * w[2], w[3] * w[3]};
    const V lkt = p.l * p.kt;
    const V tau[3] = {lkt * (w2[3] - w2[1]), lkt * (w2[2] - w2[0]),
                      p.km * (w2[1] + w2[3] - w2[0] - w2[2])};
    const V inv_dt = io.ld(kInvDt);
    const V J[3] = {p.Jxx, p.Jyy, p.Jzz};
    for (int i = 0; i < 3; ++i) {
      const V prev = xsimd::select(first, Om[i], io.ld(kOmPrev + i));
      const V domega_f = lowpass2(io, kRate, i, (Om[i] - prev) * inv_dt, first);
      const V tau_f = lowpass2(io, kTorque, i, tau[i], first);
      out.U[1 + i] = tau_f + J[i] * (nu[i] - domega_f);
      io.st(kOmPrev + i, Om[i]);
    }
    out.phi_d = o.phi_c;
    out.theta_d = o.theta_c;
    return out;
  }
};

}  // namespace
}  // namespace quadbench::batch
