// The five laws of the paper in the batched kernel: their shared axis loop
// (BasicAxisLoop::advance, control/axis_loop.hpp, with attitude_command of
// control/outer_loop.cpp) and each law's single-axis rule (pid.cpp ... ismc.cpp), for W
// lanes (kernel_law_io.hpp). Included only by kernel_*.cpp (through kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

enum class AxisRule : int { kPid, kBsc, kIbsc, kSmc, kIsmc };

template <class Arch, AxisRule L>
struct AxisLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;

  enum : int {
    kXi = 0,      // 6 integrals of e
    kEPrev = 6,   // 6 previous e
    kFy = 12,     // 6 filter outputs (de)
    kFu = 18,     // 6 filter previous inputs
    kC1 = 24,     // 6 filter coefficients c1, per axis
    kC2 = 30,     // 6 filter coefficients c2
    kAy = 36,     // 4 attitude command filters: d phi, dd phi, d theta, dd theta
    kAu = 40,     // 4 their previous inputs
    kCount = 44
  };

  // Each axis' filter corner is its last gain (N).
  static void init(const LawInit& in) {
    for (int a = 0; a < 6; ++a)
      in.filter_coeffs(kC1 + a, kC2 + a,
                       in.corner_scale * in.gains[a * in.per_axis + in.per_axis - 1]);
  }

  static V axis_law(const LawIO<Arch>& io, int axis, const V& e, const V& de, const V& xi,
                    const V& dd) {
    auto gain = [&](int i) { return io.gain(axis, i); };
    if constexpr (L == AxisRule::kPid) {
      return gain(0) * e + gain(1) * xi + gain(2) * de;
    } else if constexpr (L == AxisRule::kBsc) {
      const V a1 = gain(0), a2 = gain(1);
      const V e2 = de + a1 * e;
      return e + dd + a1 * de + a2 * e2;
    } else if constexpr (L == AxisRule::kIbsc) {
      const V b1 = gain(0), b2 = gain(1), lambda = gain(2);
      const V e2 = de + b1 * e + lambda * xi;
      return (V(1.0) + lambda - b1 * b1) * e + dd - b1 * lambda * xi + (b1 + b2) * e2;
    } else if constexpr (L == AxisRule::kSmc) {
      const V gamma = gain(0), c1 = gain(1), c2 = gain(2), v = gain(3);
      const V sigma = gamma * e + de;
      return gamma * de + dd + c1 * xsimd::tanh(sigma / v) + c2 * sigma;
    } else {
      const V beta = gain(0), d1 = gain(1), d2 = gain(2), d3 = gain(3), v = gain(4);
      const V sigma = beta * e + de + d1 * xi;
      return beta * de + dd + d1 * e + d2 * xsimd::tanh(sigma / v) + d3 * sigma;
    }
  }

  static LawOut<V> step(LawIO<Arch>& io, const LawIn<V, M>& in) {
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Ref<V>& r = in.r;
    const M& first = in.first;
    const V half_dt(0.5 * in.job.dt);
    V e[6];
    e[0] = r.pos[0] - s[0];
    e[1] = r.pos[1] - s[1];
    e[2] = r.pos[2] - s[2];
    e[5] = r.psi - s[5];
    auto law = [&](int a, const V& dd) {
      V xi = io.ld(kXi + a);
      xi = xsimd::select(first, xi, xi + half_dt * (e[a] + io.ld(kEPrev + a)));
      io.st(kXi + a, xi);
      io.st(kEPrev + a, e[a]);
      const V de = (in.job.exact_rates && a < 3)
                       ? r.vel[a] - s[6 + a]
                       : io.filter(kFy + a, kFu + a, io.ld(kC1 + a), io.ld(kC2 + a), e[a], first);
      return axis_law(io, a, e[a], de, xi, dd);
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
    LawOut<V> out;
    out.theta_d = clamp(theta, -p.tilt, p.tilt);
    out.phi_d = clamp(phi, -p.tilt, p.tilt);
    const V c1p = io.ld(kC1 + 3), c2p = io.ld(kC2 + 3), c1t = io.ld(kC1 + 4),
            c2t = io.ld(kC2 + 4);
    const V phi_d2 = io.filter(kAy + 1, kAu + 1, c1p, c2p,
                               io.filter(kAy, kAu, c1p, c2p, out.phi_d, first), first);
    const V theta_d2 = io.filter(kAy + 3, kAu + 3, c1t, c2t,
                                 io.filter(kAy + 2, kAu + 2, c1t, c2t, out.theta_d, first), first);
    e[3] = out.phi_d - s[3];
    e[4] = out.theta_d - s[4];
    const V v_phi = law(3, phi_d2);
    const V v_theta = law(4, theta_d2);
    const V v_psi = law(5, r.ddpsi);
    const V dphi = s[9], dth = s[10], dpsi = s[11];
    const V& wr = in.wr_prev;
    out.U[0] = lift * p.m / (in.trig.cphi * in.trig.cth);
    if constexpr (L == AxisRule::kPid) {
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
};

template <class Arch>
using PidLane = AxisLane<Arch, AxisRule::kPid>;
template <class Arch>
using BscLane = AxisLane<Arch, AxisRule::kBsc>;
template <class Arch>
using IbscLane = AxisLane<Arch, AxisRule::kIbsc>;
template <class Arch>
using SmcLane = AxisLane<Arch, AxisRule::kSmc>;
template <class Arch>
using IsmcLane = AxisLane<Arch, AxisRule::kIsmc>;

}  // namespace
}  // namespace quadbench::batch
