// The loops geo and indi share, for W lanes: control/geo_loops.hpp's geo_outer (the
// flatness outer loop and the desired attitude) and attitude_accel (the attitude loop's
// desired angular acceleration), operation for operation. Position gains 0..5 (kx, kv per
// axis), attitude gains kR and kOmega of axis i at 6 + 3 i and 7 + 3 i, in both laws.
// Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/rotation.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
struct GeoLoops {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using R3 = Rotation<V>;

  // The desired acceleration (floored, tilt-limited), the thrust along the body's axis, the
  // desired attitude with the reference's heading and its sines and cosines, R and Rd.
  struct Outer {
    V a[3], thrust, phi_c, theta_c, sphc, cphc, sthc, cthc;
    typename R3::M3 R, Rd;
  };

  static Outer outer(LawIO<Arch>& io, const LawIn<V, M>& in) {
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Trig<V>& tr = in.trig;
    const Ref<V>& r = in.r;
    Outer o;
    V* a = o.a;
    for (int i = 0; i < 3; ++i) {
      const V e_x = s[i] - r.pos[i], e_v = s[6 + i] - r.vel[i];
      a[i] = -(io.gain(2 * i) * e_x) - io.gain(2 * i + 1) * e_v + r.acc[i];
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
    o.R = R3::rotation(tr.sphi, tr.cphi, tr.sth, tr.cth, tr.spsi, tr.cpsi);
    const V Rz[3] = {o.R.a[0][2], o.R.a[1][2], o.R.a[2][2]};
    o.thrust = p.m * R3::dot(a, Rz);
    // psi's sine and cosine are std::sin/std::cos of r.psi (the reference table's).
    const V cps = r.cpsi, sps = r.spsi;
    const V h[3] = {cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]};
    o.phi_c = xsimd::atan2(-h[1], xsimd::sqrt(h[0] * h[0] + h[2] * h[2]));
    o.theta_c = xsimd::atan2(h[0], h[2]);
    sincos(o.phi_c, o.sphc, o.cphc);
    sincos(o.theta_c, o.sthc, o.cthc);
    o.Rd = R3::rotation(o.sphc, o.cphc, o.sthc, o.cthc, sps, cps);
    return o;
  }

  // nu = -kR e_R - kOmega e_Omega - Omega x Omega_ref + RtRd dOmega_d, with
  // e_R = vee(Rd^T R - R^T Rd) / 2, Omega_ref = RtRd Omega_d, e_Omega = Omega - Omega_ref.
  static void attitude_accel(const LawIO<Arch>& io, const typename R3::M3& R,
                             const typename R3::M3& Rd, const V* Om, const V* Om_d,
                             const V* dOm_d, V* nu) {
    const typename R3::M3 RtRd = R3::tmul(R, Rd);
    const typename R3::M3 RdtR = R3::tmul(Rd, R);
    const V e_R[3] = {V(0.5) * (RdtR.a[2][1] - RtRd.a[2][1]),
                      V(0.5) * (RdtR.a[0][2] - RtRd.a[0][2]),
                      V(0.5) * (RdtR.a[1][0] - RtRd.a[1][0])};
    const typename R3::V3 Om_ref = R3::mul(RtRd, Om_d);
    const V e_Om[3] = {Om[0] - Om_ref.x[0], Om[1] - Om_ref.x[1], Om[2] - Om_ref.x[2]};
    const typename R3::V3 cr = R3::cross(Om, Om_ref.x);
    const typename R3::V3 ff = R3::mul(RtRd, dOm_d);
    for (int i = 0; i < 3; ++i) {
      const V kR = io.gain(6 + 3 * i), kO = io.gain(7 + 3 * i);
      nu[i] = -(kR * e_R[i]) - kO * e_Om[i] - cr.x[i] + ff.x[i];
    }
  }
};

}  // namespace
}  // namespace quadbench::batch
