// The batched kernel's control laws (kernel.hpp): the five laws of the paper in their
// shared axis loop (axis_loop.hpp, outer_loop.cpp) and geo (geo.cpp), for W lanes, each
// lane's integrators and filters in its fields (kernel_fields.hpp). Included only by
// kernel_*.cpp (through kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/job.hpp"
#include "batch/kernel_fields.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
class LawLanes : protected LaneFields<Arch> {
 protected:
  using Base = LaneFields<Arch>;
  using V = typename Base::V;
  using M = typename Base::M;
  using Trig = batch::Trig<V>;
  using Base::filter;
  using Base::j_;
  using Base::ld;
  using Base::st;

  explicit LawLanes(const Job& job) : Base(job) {}

  // The lanes' model constants, loaded for the step (kernel.hpp).
  ModelConsts<V> mc_;

  V gain(int axis, int i) const { return ld(kGain + axis * static_cast<int>(j_.per_axis) + i); }

  template <Law L>
  V axis_law(int axis, const V& e, const V& de, const V& xi, const V& dd) const {
    if constexpr (L == Law::kPid) {
      return gain(axis, 0) * e + gain(axis, 1) * xi + gain(axis, 2) * de;
    } else if constexpr (L == Law::kBsc) {
      const V a1 = gain(axis, 0), a2 = gain(axis, 1);
      const V e2 = de + a1 * e;
      return e + dd + a1 * de + a2 * e2;
    } else if constexpr (L == Law::kIbsc) {
      const V b1 = gain(axis, 0), b2 = gain(axis, 1), lambda = gain(axis, 2);
      const V e2 = de + b1 * e + lambda * xi;
      return (V(1.0) + lambda - b1 * b1) * e + dd - b1 * lambda * xi + (b1 + b2) * e2;
    } else if constexpr (L == Law::kSmc) {
      const V gamma = gain(axis, 0), c1 = gain(axis, 1), c2 = gain(axis, 2), v = gain(axis, 3);
      const V sigma = gamma * e + de;
      return gamma * de + dd + c1 * xsimd::tanh(sigma / v) + c2 * sigma;
    } else {
      const V beta = gain(axis, 0), d1 = gain(axis, 1), d2 = gain(axis, 2), d3 = gain(axis, 3),
              v = gain(axis, 4);
      const V sigma = beta * e + de + d1 * xi;
      return beta * de + dd + d1 * e + d2 * xsimd::tanh(sigma / v) + d3 * sigma;
    }
  }

  struct Ref {
    V pos[3], vel[3], acc[3], psi, dpsi, ddpsi, spsi, cpsi;
  };
  struct Out {
    V U[4], phi_d, theta_d;
  };

  // BasicAxisLoop::advance (axis_loop.hpp) for the five laws of the paper.
  template <Law L>
  Out axis_loop(const V* s, const Trig& tr, const Ref& r, const V& wr, const M& first) {
    const ModelConsts<V>& p = mc_;
    const V half_dt(0.5 * j_.dt);
    V e[6];
    e[0] = r.pos[0] - s[0];
    e[1] = r.pos[1] - s[1];
    e[2] = r.pos[2] - s[2];
    e[5] = r.psi - s[5];
    auto law = [&](int a, const V& dd) {
      V xi = ld(kXi + a);
      xi = xsimd::select(first, xi, xi + half_dt * (e[a] + ld(kEPrev + a)));
      st(kXi + a, xi);
      st(kEPrev + a, e[a]);
      const V de = (j_.exact_rates && a < 3)
                       ? r.vel[a] - s[6 + a]
                       : filter(kFy + a, kFu + a, ld(kC1 + a), ld(kC2 + a), e[a], first);
      return axis_law<L>(a, e[a], de, xi, dd);
    };
    const V ux = law(0, r.acc[0]);
    const V uy = law(1, r.acc[1]);
    const V uz = law(2, r.acc[2]);
    // attitude_command (outer_loop.cpp); sin, cos of psi_d from the table.
    const V lift = max_of(uz + p.g, p.floor);
    const V A = ux / lift, B = uy / lift;
    const M level = r.psi == V(0.0);
    const V sp = xsimd::select(level, V(0.0), r.spsi);
    const V cp = xsimd::select(level, V(1.0), r.cpsi);
    const V tan_theta = A * cp + B * sp;
    const V theta = xsimd::atan(tan_theta);
    const V phi = xsimd::atan((A * sp - B * cp) / xsimd::sqrt(V(1.0) + tan_theta * tan_theta));
    Out out;
    out.theta_d = clamp(theta, -p.tilt, p.tilt);
    out.phi_d = clamp(phi, -p.tilt, p.tilt);
    const V c1p = ld(kC1 + 3), c2p = ld(kC2 + 3), c1t = ld(kC1 + 4), c2t = ld(kC2 + 4);
    const V phi_d2 =
        filter(kAy + 1, kAu + 1, c1p, c2p, filter(kAy, kAu, c1p, c2p, out.phi_d, first), first);
    const V theta_d2 = filter(kAy + 3, kAu + 3, c1t, c2t,
                              filter(kAy + 2, kAu + 2, c1t, c2t, out.theta_d, first), first);
    e[3] = out.phi_d - s[3];
    e[4] = out.theta_d - s[4];
    const V v_phi = law(3, phi_d2);
    const V v_theta = law(4, theta_d2);
    const V v_psi = law(5, r.ddpsi);
    const V dphi = s[9], dth = s[10], dpsi = s[11];
    out.U[0] = lift * p.m / (tr.cphi * tr.cth);
    if constexpr (L == Law::kPid) {
      out.U[1] = v_phi;
      out.U[2] = v_theta;
      out.U[3] = v_psi;
    } else {
      out.U[1] = p.Jxx * v_phi - p.dyz * dth * dpsi + p.Jr * wr * dth;
      out.U[2] = p.Jyy * v_theta - p.dzx * dphi * dpsi - p.Jr * wr * dphi;
      out.U[3] = p.Jzz * v_psi - p.dxy * dphi * dth;
    }
    return out;
  }

  // GeoRun::step (geo.cpp), with Eigen's order of sums in its products.
  struct V3 {
    V x[3];
  };
  struct M3 {
    V a[3][3];
  };
  static V dot(const V* u, const V* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }
  static V3 cross(const V* u, const V* v) {
    return {{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]}};
  }
  static M3 rotation(const V& sphi, const V& cphi, const V& sth, const V& cth, const V& spsi,
                     const V& cpsi) {
    M3 R;
    R.a[0][0] = cpsi * cth;
    R.a[0][1] = cpsi * sth * sphi - spsi * cphi;
    R.a[0][2] = cpsi * sth * cphi + spsi * sphi;
    R.a[1][0] = spsi * cth;
    R.a[1][1] = spsi * sth * sphi + cpsi * cphi;
    R.a[1][2] = spsi * sth * cphi - cpsi * sphi;
    R.a[2][0] = -sth;
    R.a[2][1] = cth * sphi;
    R.a[2][2] = cth * cphi;
    return R;
  }
  // A^T B and A v.
  static M3 tmul(const M3& A, const M3& B) {
    M3 C;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k)
        C.a[i][k] = A.a[0][i] * B.a[0][k] + A.a[1][i] * B.a[1][k] + A.a[2][i] * B.a[2][k];
    return C;
  }
  // p = phi' - psi' sin theta, q = theta' cos phi + psi' cos theta sin phi,
  // r = -theta' sin phi + psi' cos theta cos phi (out may alias the rates).
  static void body_rates(const V& sphi, const V& cphi, const V& sth, const V& cth,
                         const V& dphi, const V& dth, const V& dpsi, V* out) {
    const V p = dphi - sth * dpsi, q = cphi * dth + cth * sphi * dpsi,
            r = -sphi * dth + cth * cphi * dpsi;
    out[0] = p;
    out[1] = q;
    out[2] = r;
  }
  static V3 mul(const M3& A, const V* v) {
    V3 o;
    for (int i = 0; i < 3; ++i) o.x[i] = A.a[i][0] * v[0] + A.a[i][1] * v[1] + A.a[i][2] * v[2];
    return o;
  }

  Out geo(const V* s, const Trig& tr, const Ref& r, const V& wr, const M& first) {
    const ModelConsts<V>& p = mc_;
    auto g = [&](int i) { return ld(kGain + i); };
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
    const M3 R = rotation(tr.sphi, tr.cphi, tr.sth, tr.cth, tr.spsi, tr.cpsi);
    Out out;
    const V Rz[3] = {R.a[0][2], R.a[1][2], R.a[2][2]};
    out.U[0] = p.m * dot(a, Rz);

    const V cps = r.cpsi, sps = r.spsi;
    const V h[3] = {cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]};
    const V phi_c = xsimd::atan2(-h[1], xsimd::sqrt(h[0] * h[0] + h[2] * h[2]));
    const V theta_c = xsimd::atan2(h[0], h[2]);
    V sphc, cphc, sthc, cthc;
    sincos(phi_c, sphc, cphc);
    sincos(theta_c, sthc, cthc);
    const M3 Rd = rotation(sphc, cphc, sthc, cthc, sps, cps);
    V Om_d[3] = {filter(kFy, kFu, ld(kC1), ld(kC2), phi_c, first),
                 filter(kFy + 1, kFu + 1, ld(kC1 + 1), ld(kC2 + 1), theta_c, first), r.dpsi};
    V dOm_d[3] = {filter(kFy + 2, kFu + 2, ld(kC1), ld(kC2), Om_d[0], first),
                  filter(kFy + 3, kFu + 3, ld(kC1 + 1), ld(kC2 + 1), Om_d[1], first), r.ddpsi};

    V Om[3] = {s[9], s[10], s[11]};
    V gyro[3] = {p.Jr * wr * s[10], (-p.Jr) * wr * s[9], V(0.0)};
    if (j_.rigid) {
      // body_rates (geo.cpp) of the state and of the command; the command's through the
      // filters (roll's corner for yaw); the rigid body's gyroscopic sign.
      body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], Om);
      body_rates(sphc, cphc, sthc, cthc, Om_d[0], Om_d[1], Om_d[2], Om_d);
      for (int i = 0; i < 3; ++i) {
        const int c = i < 2 ? i : 0;
        dOm_d[i] = filter(kDbY + i, kDbU + i, ld(kC1 + c), ld(kC2 + c), Om_d[i], first);
      }
      gyro[0] = (-p.Jr) * wr * Om[1];
      gyro[1] = p.Jr * wr * Om[0];
    }
    const M3 RtRd = tmul(R, Rd);
    const M3 RdtR = tmul(Rd, R);
    // vee(Rd^T R - R^T Rd) / 2
    const V e_R[3] = {V(0.5) * (RdtR.a[2][1] - RtRd.a[2][1]),
                      V(0.5) * (RdtR.a[0][2] - RtRd.a[0][2]),
                      V(0.5) * (RdtR.a[1][0] - RtRd.a[1][0])};
    const V3 Om_ref = mul(RtRd, Om_d);
    const V e_Om[3] = {Om[0] - Om_ref.x[0], Om[1] - Om_ref.x[1], Om[2] - Om_ref.x[2]};
    const V3 c1 = cross(Om, Om_ref.x);
    const V3 ff = mul(RtRd, dOm_d);
    const V J[3] = {p.Jxx, p.Jyy, p.Jzz};
    const V JOm[3] = {J[0] * Om[0], J[1] * Om[1], J[2] * Om[2]};
    const V3 c2 = cross(Om, JOm);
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
