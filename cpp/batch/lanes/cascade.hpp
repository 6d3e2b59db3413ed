// cascade in the batched kernel: CascadeRun::step (control/cascade.cpp) for W lanes, each
// product in the scalar law's written order, its branches as selects with both sides
// computed (the side not taken never reaches the result). Its constants are the scalar
// law's own (control/cascade_consts.hpp, no Eigen). Included only by kernel_*.cpp (through
// kernel.hpp).
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/kernel_law_io.hpp"
#include "batch/kernel_math.hpp"
#include "batch/lanes/rotation.hpp"
#include "control/cascade_consts.hpp"

namespace quadbench::batch {
namespace {

template <class Arch>
struct CascadeLane {
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using R3 = Rotation<V>;

  enum : int {
    kVelInt = 0,    // 3 velocity integrators (x, y, z)
    kRateInt = 3,   // 3 rate integrators (roll, pitch, yaw)
    kDvY = 6,       // 3 velocity derivative filters' outputs
    kDvU = 9,       // 3 their previous inputs
    kDrY = 12,      // 3 rate derivative filters' outputs
    kDrU = 15,      // 3 their previous inputs
    kCv1 = 18,      // velocity filters' c1, c2 (MPC_VELD_LP)
    kCv2,           //
    kCr1,           // rate filters' c1, c2 (IMU_DGYRO_CUTOFF)
    kCr2,           //
    kYawGain,       // MC_YAW_P, divided by MC_YAW_WEIGHT (CascadeRun's yaw_gain_)
    kArw,           // the horizontal anti-windup gain 2 / MPC_XY_VEL_P_ACC, or 0
    kCount
  };

  struct Quat {
    V w, x, y, z;
  };

  static Quat mul(const Quat& a, const Quat& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
  }
  static Quat conj(const Quat& q) { return {q.w, -q.x, -q.y, -q.z}; }
  static Quat canonical(const Quat& q) {
    const M neg = q.w < V(0.0);
    return {xsimd::select(neg, -q.w, q.w), xsimd::select(neg, -q.x, q.x),
            xsimd::select(neg, -q.y, q.y), xsimd::select(neg, -q.z, q.z)};
  }
  static Quat from_euler(const V& phi, const V& theta, const V& psi) {
    V sp, cp, st, ct, sy, cy;
    sincos(V(0.5) * phi, sp, cp);
    sincos(V(0.5) * theta, st, ct);
    sincos(V(0.5) * psi, sy, cy);
    return {cy * ct * cp + sy * st * sp, cy * ct * sp - sy * st * cp,
            cy * st * cp + sy * ct * sp, sy * ct * cp - cy * st * sp};
  }
  static Quat shortest_arc(const V* u, const V* v) {
    const Quat q{V(1.0) + (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]), u[1] * v[2] - u[2] * v[1],
                 u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const V n = xsimd::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    return {q.w / n, q.x / n, q.y / n, q.z / n};
  }

  static void init(const LawInit& in) {
    using namespace cascade;
    const double* g = in.gains;
    in.filter_coeffs(kCv1, kCv2, kTwoPi * kVelDerivCutoffHz);
    in.filter_coeffs(kCr1, kCr2, kTwoPi * g[kImuDgyroCutoff]);
    const double yaw_p = g[kMcYawP], weight = g[kMcYawWeight];
    in.set(kYawGain, weight > kYawWeightMin ? yaw_p / weight : yaw_p);
    in.set(kArw, g[kMpcXyVelP] > 0.0 ? 2.0 / g[kMpcXyVelP] : 0.0);
  }

  static LawOut<V> step(LawIO<Arch>& io, const LawIn<V, M>& in) {
    using namespace cascade;
    const ModelConsts<V>& p = in.mc;
    const V* s = in.s;
    const Trig<V>& t = in.trig;
    const Ref<V>& r = in.r;
    const M& first = in.first;
    const V g = p.g, dt(in.job.dt);
    const V zero(0.0);

    // Position P and velocity PID.
    const int pos_p[3] = {kMpcXyP, kMpcXyP, kMpcZP};
    const int vel_p[3] = {kMpcXyVelP, kMpcXyVelP, kMpcZVelP};
    const int vel_i[3] = {kMpcXyVelI, kMpcXyVelI, kMpcZVelI};
    const int vel_d[3] = {kMpcXyVelD, kMpcXyVelD, kMpcZVelD};
    const V cv1 = io.ld(kCv1), cv2 = io.ld(kCv2);
    V e_v[3], a[3], vel_int[3];
    for (int i = 0; i < 3; ++i) {
      const V vel_sp = r.vel[i] + io.gain(pos_p[i]) * (r.pos[i] - s[i]);
      e_v[i] = vel_sp - s[6 + i];
      const V dvel = io.filter(kDvY + i, kDvU + i, cv1, cv2, s[6 + i], first);
      vel_int[i] = io.ld(kVelInt + i);
      a[i] = r.acc[i] + io.gain(vel_p[i]) * e_v[i] + vel_int[i] - io.gain(vel_d[i]) * dvel;
    }

    // Thrust vector: tilt limit, thrust floor.
    const V lift = a[2] + g;
    const M at_floor = lift <= p.floor;
    const V lift_f = xsimd::select(at_floor, p.floor, lift);
    const V a_xy = xsimd::sqrt(a[0] * a[0] + a[1] * a[1]);
    const V xy_max = g * p.tan_tilt;
    const M cut = a_xy > xy_max;
    const V f = xy_max / a_xy;  // inf or NaN where a_xy = 0: never taken (cut is false)
    const V ax = xsimd::select(cut, a[0] * f, a[0]);
    const V ay = xsimd::select(cut, a[1] * f, a[1]);
    const V len = xsimd::sqrt(ax * ax + ay * ay + g * g);
    const V b3d[3] = {ax / len, ay / len, g / len};
    LawOut<V> out;
    out.U[0] = p.m * (lift_f / b3d[2]);

    // Anti-windup and the velocity integrators.
    const V arw = io.ld(kArw);
    const V e_int[3] = {e_v[0] - arw * (a[0] - ax), e_v[1] - arw * (a[1] - ay),
                        xsimd::select(at_floor && e_v[2] <= zero, zero, e_v[2])};
    for (int i = 0; i < 3; ++i) vel_int[i] = vel_int[i] + io.gain(vel_i[i]) * e_int[i] * dt;
    vel_int[2] = clamp(vel_int[2], -g, g);
    for (int i = 0; i < 3; ++i) io.st(kVelInt + i, vel_int[i]);

    // Desired attitude from the reference's heading (its sine and cosine as the scalar law
    // computes them: the kernel's sincos, not the table's libm columns).
    V sps, cps;
    sincos(r.psi, sps, cps);
    const V h[3] = {cps * b3d[0] + sps * b3d[1], cps * b3d[1] - sps * b3d[0], b3d[2]};
    out.phi_d = xsimd::atan2(-h[1], xsimd::sqrt(h[0] * h[0] + h[2] * h[2]));
    out.theta_d = xsimd::atan2(h[0], h[2]);
    const Quat qd = from_euler(out.phi_d, out.theta_d, r.psi);
    const Quat q = from_euler(s[3], s[4], s[5]);

    // Attitude P: the reduced attitude, then the fraction MC_YAW_WEIGHT of the yaw.
    const V e_z[3] = {t.cpsi * t.sth * t.cphi + t.spsi * t.sphi,
                      t.spsi * t.sth * t.cphi - t.cpsi * t.sphi, t.cth * t.cphi};
    const Quat tilt = shortest_arc(e_z, b3d);
    const V lim(kOpposite);
    const M opposite = xsimd::abs(tilt.x) > lim || xsimd::abs(tilt.y) > lim;
    const Quat red = mul(tilt, q);
    const Quat qd_red{xsimd::select(opposite, qd.w, red.w), xsimd::select(opposite, qd.x, red.x),
                      xsimd::select(opposite, qd.y, red.y), xsimd::select(opposite, qd.z, red.z)};
    const Quat dyaw = canonical(mul(conj(qd_red), qd));
    V sy, cy;
    sincos(io.gain(kMcYawWeight) * xsimd::atan2(dyaw.z, dyaw.w), sy, cy);
    const Quat qe = canonical(mul(conj(q), mul(qd_red, Quat{cy, zero, zero, sy})));
    const V two(2.0);
    const V rate_sp[3] = {io.gain(kMcRollP) * two * qe.x - t.sth * r.dpsi,
                          io.gain(kMcPitchP) * two * qe.y + t.cth * t.sphi * r.dpsi,
                          io.ld(kYawGain) * two * qe.z + t.cth * t.cphi * r.dpsi};

    // Body rates (converted from the Euler rates on the rigid body).
    V omega[3] = {s[9], s[10], s[11]};
    if (in.job.rigid) R3::body_rates(t.sphi, t.cphi, t.sth, t.cth, s[9], s[10], s[11], omega);

    // Rate PID.
    const V cr1 = io.ld(kCr1), cr2 = io.ld(kCr2);
    const V torque_scale[3] = {p.Jxx * V(kAlphaRollPitch), p.Jyy * V(kAlphaRollPitch),
                               p.Jzz * V(kAlphaYaw)};
    const V i_lim(kRateIntLimit);
    for (int i = 0; i < 3; ++i) {
      const int b = kMcRollRateP + 4 * i;
      const V rp = io.gain(b), ri = io.gain(b + 1), rd = io.gain(b + 2), rk = io.gain(b + 3);
      const V e = rate_sp[i] - omega[i];
      const V domega = io.filter(kDrY + i, kDrU + i, cr1, cr2, omega[i], first);
      const V rate_int = io.ld(kRateInt + i);
      const V u = rk * rp * e + rate_int - rk * rd * domega;
      out.U[1 + i] = torque_scale[i] * u;
      const V ef = e / V(kRateIFactorRate);
      const V i_factor = max_of(zero, V(1.0) - ef * ef);
      io.st(kRateInt + i, clamp(rate_int + i_factor * rk * ri * e * dt, -i_lim, i_lim));
    }
    return out;
  }
};

}  // namespace
}  // namespace quadbench::batch
