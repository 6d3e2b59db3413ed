// geo in the batched kernel: GeoRun::step (control/geo.cpp) for W lanes, with Eigen's order
// of sums in its products. Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/geo_loops.hpp"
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
    V gyro[3] = {p.Jr * wr * s[10], (-p.Jr) * wr * s[9], V(0.0)};
    if (in.job.rigid) {
      // body_rates (geo.cpp) of the state and of the command; the command's through the
      // filters (roll's corner for yaw); the rigid body's gyroscopic sign.
      R3::body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], Om);
      R3::body_rates(o.sphc, o.cphc, o.sthc, o.cthc, Om_d[0], Om_d[1], Om_d[2], Om_d);
      for (int i = 0; i < 3; ++i) {
        const int c = i < 2 ? i : 0;
        dOm_d[i] = io.filter(kDbY + i, kDbU + i, io.ld(kC1 + c), io.ld(kC2 + c), Om_d[i], first);
      }
      gyro[0] = (-p.Jr) * wr * Om[1];
      gyro[1] = p.Jr * wr * Om[0];
    }
    V v[3];
    GeoLoops<Arch>::attitude_accel(io, o.R, o.Rd, Om, Om_d, dOm_d, v);
    const V J[3] = {p.Jxx, p.Jyy, p.Jzz};
    const V JOm[3] = {J[0] * Om[0], J[1] * Om[1], J[2] * Om[2]};
    const typename R3::V3 c2 = R3::cross(Om, JOm);
    for (int i = 0; i < 3; ++i) out.U[1 + i] = J[i] * v[i] + c2.x[i] + gyro[i];
    out.phi_d = o.phi_c;
    out.theta_d = o.theta_c;
    return out;
  }
};

}  // namespace
}  // namespace quadbench::batch
