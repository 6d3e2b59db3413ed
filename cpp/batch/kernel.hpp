// The batched closed loop: W candidates (the vector width in doubles) stepped in
// lockstep, one per SIMD lane, through the reference, the law, the outer loop, the
// mixing, the ITSE, the effort and RK4 - the scalar engine's run_loop (simulator.cpp)
// written once for xsimd::batch<double, Arch>. Every expression keeps the scalar
// engine's order of operations, and the scalar engine computes the transcendental
// functions as one lane of these (model/kmath.hpp), with the same reciprocal products
// and clamps: the two engines agree bit for bit. A change of arithmetic here must be
// made there too (tests/python/test_batched.py fails otherwise).
//
// A lane whose run ends (diverged, abandoned, done) is refilled at once with the next
// candidate, which starts at its own step 0: lanes run at different steps, so the
// reference and the disturbance are read from tables by each lane's step.
//
// Included only by kernel_*.cpp, each compiled for one instruction set. Everything
// here has internal linkage, so no two targets' copies of a function can be merged.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cmath>
#include <cstdint>

#include "batch/job.hpp"
#include "batch/kernel_math.hpp"
#include "batch/kernel_rigid.hpp"

namespace quadbench::batch {
namespace {

constexpr double kHalfPi = 1.5707963267948966;

// Per-lane fields, each an aligned row of W doubles.
enum Field : int {
  kS = 0,            // 12 plant states
  kRotor = 12,       // 4 rotor speeds (featured: rotor lag)
  kWrPrev = 16,      // the previous step's Wr
  kStep = 17,        // the lane's step k, as a double
  kItse, kPeakThrust, kPeakSpeed, kDevSq, kEnergy, kThreshold,
  kXi = 24,          // 6 integrals of e (axis laws)
  kEPrev = 30,       // 6 previous e
  kFy = 36,          // 6 filter outputs (axis laws: de; geo: 0, 1 d, 2, 3 dd)
  kFu = 42,          // 6 filter previous inputs
  kC1 = 48,          // 6 filter coefficients c1 (axis laws: per axis; geo: phi, theta)
  kC2 = 54,          // 6 filter coefficients c2
  kAy = 60,          // 4 attitude command filters: d phi, dd phi, d theta, dd theta
  kAu = 64,          // 4 their previous inputs
  kGain = 68,        // up to 36 gains (axis laws: axis * per_axis + i; geo: 14)
  kHeld = 104,       // 12: the sensors' held view
  kQuat = 116,       // 4: the rigid body's attitude quaternion (w, x, y, z)
  kOmega = 120,      // 3: the rigid body's body rates
  kDbY = 123,        // 3 filter outputs: geo's desired body rates' derivative (rigid body)
  kDbU = 126,        // 3 their previous inputs
  kFields = 129
};

template <class Arch>
class Lanes {
 public:
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  using I = xsimd::batch<std::int64_t, Arch>;
  static constexpr int W = static_cast<int>(V::size);

  explicit Lanes(const Job& job)
      : j_(job),
        inv_mass_(1.0 / job.mass),
        inv_J_{1.0 / job.plant.Jxx, 1.0 / job.plant.Jyy, 1.0 / job.plant.Jzz} {}

  void run() {
    if (j_.count <= 0) return;
    ring_size_ = j_.sensing ? j_.max_delay + 1 : 0;
    ring_ = ring_size_ ? new double[static_cast<std::size_t>(ring_size_) * 12 * W] : nullptr;
    for (int l = 0; l < W; ++l) {
      if (next_ < j_.count)
        fill(l, next_++);
      else
        park(l);
    }
    switch (j_.law) {
      case Law::kPid:
        loop<Law::kPid>();
        break;
      case Law::kBsc:
        loop<Law::kBsc>();
        break;
      case Law::kIbsc:
        loop<Law::kIbsc>();
        break;
      case Law::kSmc:
        loop<Law::kSmc>();
        break;
      case Law::kIsmc:
        loop<Law::kIsmc>();
        break;
      case Law::kGeo:
        loop<Law::kGeo>();
        break;
    }
    delete[] ring_;
  }

 private:
  // ---- lane bookkeeping -------------------------------------------------------

  V ld(int f) const { return V::load_aligned(f_[f]); }
  void st(int f, const V& v) { v.store_aligned(f_[f]); }

  int live() const {
    int n = 0;
    for (int l = 0; l < W; ++l) n += cand_[l] >= 0;
    return n;
  }

  // Lane l starts candidate c at rest, as the scalar loop starts a run.
  void fill(int l, long c) {
    for (int f = 0; f < kFields; ++f) f_[f][l] = 0.0;
    cand_[l] = c;
    k_[l] = 0;
    for (int i = 0; i < 12; ++i) f_[kS + i][l] = j_.s0[i];
    for (int i = 0; i < 4; ++i) f_[kRotor + i][l] = j_.w0;
    if (j_.rigid) {
      for (int i = 0; i < 4; ++i) f_[kQuat + i][l] = j_.q0[i];
      for (int i = 0; i < 3; ++i) f_[kOmega + i][l] = j_.om0[i];
    }
    f_[kThreshold][l] = j_.thresholds[c];
    const double* g = j_.gains + c * j_.n_params;
    for (std::size_t i = 0; i < j_.n_params; ++i) f_[kGain + i][l] = g[i];
    const double dt = j_.dt, cs = j_.corner_scale;
    auto coeffs = [&](int slot, double corner) {  // FilteredDerivative(corner, dt)
      f_[kC1 + slot][l] = 2.0 * corner / (2.0 + corner * dt);
      f_[kC2 + slot][l] = (2.0 - corner * dt) / (2.0 + corner * dt);
    };
    if (j_.law == Law::kGeo) {
      coeffs(0, cs * g[8]);
      coeffs(1, cs * g[11]);
    } else {
      for (int a = 0; a < 6; ++a) coeffs(a, cs * g[a * j_.per_axis + j_.per_axis - 1]);
    }
  }

  // A lane with no candidate left mirrors a live one, so that it never feeds the
  // vector functions a value no live lane has.
  void park(int l) {
    if (l < 0 || l >= W) return;
    int src = -1;
    for (int m = 0; m < W; ++m)
      if (m != l && cand_[m] >= 0) src = m;
    cand_[l] = -1;
    if (src < 0) return;
    for (int f = 0; f < kFields; ++f) f_[f][l] = f_[f][src];
    k_[l] = k_[src];
    for (long r = 0; r < ring_size_ * 12; ++r) ring_[r * W + l] = ring_[r * W + src];
  }

  // Lane l's run is over: record it (if it is a candidate's) and refill the lane.
  void end(int l, int status, int reason, double t_end, long steps) {
    if (cand_[l] >= 0) {
      LaneResult& r = j_.out[cand_[l]];
      r.itse = f_[kItse][l];
      r.status = status;
      r.reason = reason;
      r.t_end = t_end;
      r.steps = steps;
      r.peak_thrust = f_[kPeakThrust][l];
      r.peak_rotor_speed = f_[kPeakSpeed][l];
      r.thrust_dev_sq = f_[kDevSq][l];
      r.rotor_energy = f_[kEnergy][l];
    }
    if (next_ < j_.count)
      fill(l, next_++);
    else
      park(l);
  }

  // The scalar engine's divergence() for lane l, with the reference at row k.
  int divergence(int l, long k) const {
    const double* r = j_.ref + k * kRefCols;
    double s[12];
    for (int i = 0; i < 12; ++i) s[i] = f_[kS + i][l];
    for (double v : s)
      if (!std::isfinite(v)) return kNotFinite;
    if (std::abs(s[3]) >= kHalfPi) return kPhi;
    if (std::abs(s[4]) >= kHalfPi) return kTheta;
    const double ex = r[kPos] - s[0], ey = r[kPos + 1] - s[1], ez = r[kPos + 2] - s[2];
    const double pos_err = std::sqrt(ex * ex + ey * ey + ez * ez);
    if (!(pos_err <= j_.pos_bound)) return kPosition;
    if (!(std::abs(r[kPsi] - s[5]) <= j_.yaw_bound)) return kYaw;
    return kNone;
  }

  // Column c of a per-step table (rows of `cols`) at each lane's step.
  V gather(const double* table, int cols, int c) const {
    if (synced_) return V(table[k_[0] * cols + c]);
    const I rows = I::load_aligned(cols == kRefCols ? ref_row_ : dist_row_);
    return V::gather(table + c, rows);
  }

  // ---- numerics (kernel_math.hpp: sincos, max_of, min_of, clamp, inputs_from) ----

  // FilteredDerivative::update: y = c1 (u - u_prev) + c2 y, 0 on a lane's first step.
  V filter(int y_field, int u_field, const V& c1, const V& c2, const V& u, const M& first) {
    const V y = xsimd::select(first, V(0.0), c1 * (u - ld(u_field)) + c2 * ld(y_field));
    st(y_field, y);
    st(u_field, u);
    return y;
  }

  struct Trig {
    V sphi, cphi, sth, cth, spsi, cpsi;
  };
  struct Input {
    V U[4], wr, dist[3];
  };

  static Trig trig_of(const V* s) {
    Trig t;
    sincos(s[3], t.sphi, t.cphi);
    sincos(s[4], t.sth, t.cth);
    sincos(s[5], t.spsi, t.cpsi);
    return t;
  }

  // plant_derivative (plant.hpp).
  void derivative(const V* s, const Trig& tr, const Input& in, V* ds) const {
    const Consts& p = j_.plant;
    const V a = in.U[0] * V(inv_mass_);
    const V dphi = s[9], dth = s[10], dpsi = s[11];
    for (int i = 0; i < 6; ++i) ds[i] = s[6 + i];
    ds[6] = (tr.spsi * tr.sphi + tr.cpsi * tr.sth * tr.cphi) * a + in.dist[0];
    ds[7] = (tr.spsi * tr.sth * tr.cphi - tr.cpsi * tr.sphi) * a + in.dist[1];
    ds[8] = V(-p.g) + tr.cth * tr.cphi * a + in.dist[2];
    ds[9] = (V(p.Jyy - p.Jzz) * dth * dpsi - V(p.Jr) * in.wr * dth + in.U[1]) * V(inv_J_[0]);
    ds[10] = (V(p.Jzz - p.Jxx) * dphi * dpsi + V(p.Jr) * in.wr * dphi + in.U[2]) * V(inv_J_[1]);
    ds[11] = (V(p.Jxx - p.Jyy) * dphi * dth + in.U[3]) * V(inv_J_[2]);
  }

  // detail::shift (rk4.hpp): sin, cos of a + d from those of a.
  static void shift(const V& a, const V& d, const V& sa, const V& ca, V& s, V& c) {
    const M small = xsimd::abs(d) < V(0.05);
    // The scalar series' divisions by constants as products with their reciprocals (a
    // vector division costs as much as a dozen products); the difference is far below
    // the series' last bit.
    const V d2 = d * d;
    const V sd = d * (V(1.0) - d2 * V(1.0 / 6.0) *
                                   (V(1.0) - d2 * V(1.0 / 20.0) * (V(1.0) - d2 * V(1.0 / 42.0))));
    const V cd = V(1.0) - d2 * V(0.5) *
                              (V(1.0) - d2 * V(1.0 / 12.0) *
                                            (V(1.0) - d2 * V(1.0 / 30.0) *
                                                          (V(1.0) - d2 * V(1.0 / 56.0))));
    s = sa * cd + ca * sd;
    c = ca * cd - sa * sd;
    if (!xsimd::all(small)) {
      V sx, cx;
      sincos(xsimd::select(small, a, a + d), sx, cx);
      s = xsimd::select(small, s, sx);
      c = xsimd::select(small, c, cx);
    }
  }

  static Trig shifted(const V* s, const Trig& t, const V* k, const V& h) {
    Trig o;
    shift(s[3], h * k[3], t.sphi, t.cphi, o.sphi, o.cphi);
    shift(s[4], h * k[4], t.sth, t.cth, o.sth, o.cth);
    shift(s[5], h * k[5], t.spsi, t.cpsi, o.spsi, o.cpsi);
    return o;
  }

  // rk4_plant_step (rk4.hpp), in place.
  void rk4_plant(V* s, const Trig& tr, const Input& in) const {
    const V dt(j_.dt), h(0.5 * j_.dt);
    V k1[12], k2[12], k3[12], k4[12], x[12];
    derivative(s, tr, in, k1);
    for (int i = 0; i < 12; ++i) x[i] = s[i] + h * k1[i];
    derivative(x, shifted(s, tr, k1, h), in, k2);
    for (int i = 0; i < 12; ++i) x[i] = s[i] + h * k2[i];
    derivative(x, shifted(s, tr, k2, h), in, k3);
    for (int i = 0; i < 12; ++i) x[i] = s[i] + dt * k3[i];
    derivative(x, shifted(s, tr, k3, dt), in, k4);
    const V c(j_.dt / 6.0);
    for (int i = 0; i < 12; ++i) s[i] = s[i] + c * (k1[i] + V(2.0) * k2[i] + V(2.0) * k3[i] + k4[i]);
  }

  void inputs_from(const V* w2, V* U) const { batch::inputs_from(j_.plant, w2, U); }

  // ext_derivative (plant_ext.hpp): rotor lag and drag.
  void ext_derivative(const V* x, const Input& in, const V* w_cmd, const V* wind, V* dx) const {
    Input pin = in;
    if (j_.lag) {
      V w2[4];
      for (int i = 0; i < 4; ++i) w2[i] = x[12 + i] * x[12 + i];
      inputs_from(w2, pin.U);
      pin.wr = -x[12] + x[13] - x[14] + x[15];
    }
    derivative(x, trig_of(x), pin, dx);
    for (int i = 0; i < 3; ++i)
      dx[6 + i] = dx[6 + i] - V(j_.drag[i]) * (x[6 + i] - wind[i]) * V(inv_mass_);
    for (int i = 0; i < 4; ++i)
      dx[12 + i] = j_.lag ? (w_cmd[i] - x[12 + i]) / V(j_.motor_tau) : V(0.0);
  }

  // rk4_ext_step: rk4_step on the 16-state plant, in place.
  void rk4_ext(V* x, const Input& in, const V* w_cmd, const V* wind) const {
    const V dt(j_.dt), h(0.5 * j_.dt);
    V k1[16], k2[16], k3[16], k4[16], y[16];
    ext_derivative(x, in, w_cmd, wind, k1);
    for (int i = 0; i < 16; ++i) y[i] = x[i] + h * k1[i];
    ext_derivative(y, in, w_cmd, wind, k2);
    for (int i = 0; i < 16; ++i) y[i] = x[i] + h * k2[i];
    ext_derivative(y, in, w_cmd, wind, k3);
    for (int i = 0; i < 16; ++i) y[i] = x[i] + dt * k3[i];
    ext_derivative(y, in, w_cmd, wind, k4);
    const V c(j_.dt / 6.0);
    for (int i = 0; i < 16; ++i)
      x[i] = x[i] + c * (k1[i] + V(2.0) * k2[i] + V(2.0) * k3[i] + k4[i]);
  }

  // rotors_for (mixing.cpp): the rotor speeds for U, and U itself limited to them.
  void rotors(V* U, V* w) const {
    const Consts& p = j_.plant;
    const V S = U[0] / V(p.kt), a = U[1] / V(p.l * p.kt), b = U[2] / V(p.l * p.kt),
            c = U[3] / V(p.km);
    V w2[4] = {V(0.25) * (S - c) - V(0.5) * b, V(0.25) * (S + c) - V(0.5) * a,
               V(0.25) * (S - c) + V(0.5) * b, V(0.25) * (S + c) + V(0.5) * a};
    if (!j_.limited) {
      for (int i = 0; i < 4; ++i) w[i] = xsimd::sqrt(max_of(w2[i], V(0.0)));
      if (j_.rigid) {  // the rigid body receives the U of its clamped rotors
        for (int i = 0; i < 4; ++i) w2[i] = w[i] * w[i];
        inputs_from(w2, U);
      }
      return;
    }
    // allocate_speeds_squared
    const V cap(j_.max_rotor_speed * j_.max_rotor_speed);
    const V collective = V(0.25) * U[0] / V(p.kt);
    V torque[4];
    for (int i = 0; i < 4; ++i) torque[i] = w2[i] - collective;
    V lo = xsimd::min(xsimd::min(torque[0], torque[1]), xsimd::min(torque[2], torque[3]));
    V hi = xsimd::max(xsimd::max(torque[0], torque[1]), xsimd::max(torque[2], torque[3]));
    const M wide = hi - lo > cap;
    const V scale = cap / (hi - lo);
    for (int i = 0; i < 4; ++i) torque[i] = xsimd::select(wide, torque[i] * scale, torque[i]);
    lo = xsimd::select(wide, lo * scale, lo);
    hi = xsimd::select(wide, hi * scale, hi);
    const V base = clamp(collective, -lo, cap - hi);
    for (int i = 0; i < 4; ++i)
      w[i] = xsimd::sqrt(min_of(max_of(torque[i] + base, V(0.0)), cap));
    for (int i = 0; i < 4; ++i) w2[i] = w[i] * w[i];
    inputs_from(w2, U);
  }

  // ---- the laws -------------------------------------------------------------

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
    const Consts& p = j_.model;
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
    const V lift = max_of(uz + V(p.g), V(j_.thrust_floor));
    const V A = ux / lift, B = uy / lift;
    const M level = r.psi == V(0.0);
    const V sp = xsimd::select(level, V(0.0), r.spsi);
    const V cp = xsimd::select(level, V(1.0), r.cpsi);
    const V tan_theta = A * cp + B * sp;
    const V theta = xsimd::atan(tan_theta);
    const V phi = xsimd::atan((A * sp - B * cp) / xsimd::sqrt(V(1.0) + tan_theta * tan_theta));
    Out out;
    out.theta_d = clamp(theta, V(-j_.tilt_limit), V(j_.tilt_limit));
    out.phi_d = clamp(phi, V(-j_.tilt_limit), V(j_.tilt_limit));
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
    out.U[0] = lift * V(p.m) / (tr.cphi * tr.cth);
    if constexpr (L == Law::kPid) {
      out.U[1] = v_phi;
      out.U[2] = v_theta;
      out.U[3] = v_psi;
    } else {
      out.U[1] = V(p.Jxx) * v_phi - V(p.Jyy - p.Jzz) * dth * dpsi + V(p.Jr) * wr * dth;
      out.U[2] = V(p.Jyy) * v_theta - V(p.Jzz - p.Jxx) * dphi * dpsi - V(p.Jr) * wr * dphi;
      out.U[3] = V(p.Jzz) * v_psi - V(p.Jxx - p.Jyy) * dphi * dth;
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
    const Consts& p = j_.model;
    auto g = [&](int i) { return ld(kGain + i); };
    V a[3];
    for (int i = 0; i < 3; ++i) {
      const V e_x = s[i] - r.pos[i], e_v = s[6 + i] - r.vel[i];
      a[i] = -(g(2 * i) * e_x) - g(2 * i + 1) * e_v + r.acc[i];
    }
    a[2] = a[2] + V(p.g);
    a[2] = max_of(a[2], V(j_.thrust_floor));
    const V a_xy = xsimd::sqrt(a[0] * a[0] + a[1] * a[1]);
    const M tilted = xsimd::atan2(a_xy, a[2]) > V(j_.tilt_limit);
    const V f = a[2] * V(j_.tan_tilt) / a_xy;
    a[0] = xsimd::select(tilted, a[0] * f, a[0]);
    a[1] = xsimd::select(tilted, a[1] * f, a[1]);
    const V norm = xsimd::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    const V b3d[3] = {a[0] / norm, a[1] / norm, a[2] / norm};
    const M3 R = rotation(tr.sphi, tr.cphi, tr.sth, tr.cth, tr.spsi, tr.cpsi);
    Out out;
    const V Rz[3] = {R.a[0][2], R.a[1][2], R.a[2][2]};
    out.U[0] = V(p.m) * dot(a, Rz);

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
    V gyro[3] = {V(p.Jr) * wr * s[10], V(-p.Jr) * wr * s[9], V(0.0)};
    if (j_.rigid) {
      // body_rates (geo.cpp) of the state and of the command; the command's through the
      // filters (roll's corner for yaw); the rigid body's gyroscopic sign.
      body_rates(tr.sphi, tr.cphi, tr.sth, tr.cth, s[9], s[10], s[11], Om);
      body_rates(sphc, cphc, sthc, cthc, Om_d[0], Om_d[1], Om_d[2], Om_d);
      for (int i = 0; i < 3; ++i) {
        const int c = i < 2 ? i : 0;
        dOm_d[i] = filter(kDbY + i, kDbU + i, ld(kC1 + c), ld(kC2 + c), Om_d[i], first);
      }
      gyro[0] = V(-p.Jr) * wr * Om[1];
      gyro[1] = V(p.Jr) * wr * Om[0];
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
    const V J[3] = {V(p.Jxx), V(p.Jyy), V(p.Jzz)};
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

  // ---- one step of every lane ------------------------------------------------

  void sense(V* seen) {
    if (synced_) {  // every lane at step k: the same slots and events, a vector per component
      const long k = k_[0];
      double* slot = ring_ + (k % ring_size_) * 12 * W;
      for (int i = 0; i < 12; ++i) ld(kS + i).store_unaligned(slot + i * W);
      for (int i = 0; i < 12; ++i) {
        if (!j_.event[k * 12 + i]) continue;
        const long src = k == 0 ? 0 : k - j_.delay[i];
        V v = V::load_unaligned(ring_ + (src % ring_size_) * 12 * W + i * W) + V(j_.bias[i]);
        if (j_.noise_std[i] > 0.0) v = v + V(j_.noise[k * 12 + i]);
        st(kHeld + i, v);
      }
      for (int i = 0; i < 12; ++i) seen[i] = ld(kHeld + i);
      return;
    }
    for (int l = 0; l < W; ++l) {
      const long k = k_[l];
      double* slot = ring_ + (k % ring_size_) * 12 * W;
      for (int i = 0; i < 12; ++i) slot[i * W + l] = f_[kS + i][l];
      for (int i = 0; i < 12; ++i) {
        if (!j_.event[k * 12 + i]) continue;
        const long src = k == 0 ? 0 : k - j_.delay[i];
        double v = ring_[(src % ring_size_) * 12 * W + i * W + l] + j_.bias[i];
        if (j_.noise_std[i] > 0.0) v += j_.noise[k * 12 + i];
        f_[kHeld + i][l] = v;
      }
    }
    for (int i = 0; i < 12; ++i) seen[i] = ld(kHeld + i);
  }

  template <Law L>
  void step_law() {
    // The tables' rows up to every lane's step (the end check reads row n).
    long need = 0;
    for (int l = 0; l < W; ++l) need = k_[l] > need ? k_[l] : need;
    if (need >= ready_) ready_ = j_.extend(j_.tables, need);
    // Lanes whose run reached t = duration: the last state must be a valid flight too.
    for (int l = 0; l < W; ++l) {
      if (k_[l] < j_.n) continue;
      const double T = static_cast<double>(j_.n) * j_.dt;
      const int why = divergence(l, j_.n);
      end(l, why == kNone ? 0 : 1, why, T, j_.n);
    }
    if (live() == 0) return;

    synced_ = true;
    for (int l = 1; l < W; ++l) synced_ = synced_ && k_[l] == k_[0];
    if (!synced_)
      for (int l = 0; l < W; ++l) {
        ref_row_[l] = k_[l] * kRefCols;
        dist_row_[l] = k_[l] * 6;
      }
    V s[12];
    for (int i = 0; i < 12; ++i) s[i] = ld(kS + i);
    const V kd = ld(kStep);
    const V t = kd * V(j_.dt);
    Ref r;
    for (int i = 0; i < 3; ++i) {
      r.pos[i] = gather(j_.ref, kRefCols, kPos + i);
      r.vel[i] = gather(j_.ref, kRefCols, kVel + i);
      r.acc[i] = gather(j_.ref, kRefCols, kAcc + i);
    }
    r.psi = gather(j_.ref, kRefCols, kPsi);
    r.dpsi = gather(j_.ref, kRefCols, kDpsi);
    r.ddpsi = gather(j_.ref, kRefCols, kDdpsi);
    r.spsi = gather(j_.ref, kRefCols, kSinPsi);
    r.cpsi = gather(j_.ref, kRefCols, kCosPsi);

    V e[6];
    e[0] = r.pos[0] - s[0];
    e[1] = r.pos[1] - s[1];
    e[2] = r.pos[2] - s[2];
    e[5] = r.psi - s[5];
    const V pos_err = xsimd::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    // A sum of the states is finite only if every state is (or it overflowed: then the
    // lane by lane check below finds nothing and the step goes on).
    V sum = s[0];
    for (int i = 1; i < 12; ++i) sum = sum + s[i];
    const M fine = xsimd::abs(s[3]) < V(kHalfPi) && xsimd::abs(s[4]) < V(kHalfPi) &&
                   pos_err <= V(j_.pos_bound) && xsimd::abs(e[5]) <= V(j_.yaw_bound) &&
                   xsimd::isfinite(sum);
    if (!xsimd::all(fine)) {
      bool ended = false;
      for (int l = 0; l < W; ++l) {
        const int why = divergence(l, k_[l]);
        if (why == kNone) continue;
        end(l, 1, why, static_cast<double>(k_[l]) * j_.dt, k_[l]);
        ended = true;
      }
      if (ended) return;  // the refilled lanes start over with the rest
    }

    const M first = kd == V(0.0);
    // The true state's trigonometry: for the laws (unless they see the sensors' view) and
    // the paper plant's RK4 (unless it is the extended or rigid plant, which take their own).
    Trig trig;
    if (!j_.featured || !j_.sensing || !(j_.rigid || j_.extended)) trig = trig_of(s);
    V wr_prev = ld(kWrPrev);
    Out u;
    if (j_.featured) {
      V seen_buf[12];
      const V* seen = s;
      if (j_.sensing) {
        sense(seen_buf);
        seen = seen_buf;
      }
      if (j_.lag) wr_prev = -ld(kRotor) + ld(kRotor + 1) - ld(kRotor + 2) + ld(kRotor + 3);
      const Trig seen_trig = j_.sensing ? trig_of(seen) : trig;
      if constexpr (L == Law::kGeo)
        u = geo(seen, seen_trig, r, wr_prev, first);
      else
        u = axis_loop<L>(seen, seen_trig, r, wr_prev, first);
    } else {
      if constexpr (L == Law::kGeo)
        u = geo(s, trig, r, wr_prev, first);
      else
        u = axis_loop<L>(s, trig, r, wr_prev, first);
    }
    e[3] = u.phi_d - s[3];
    e[4] = u.theta_d - s[4];

    Input in;
    for (int i = 0; i < 4; ++i) in.U[i] = u.U[i];
    V w[4];
    rotors(in.U, w);
    in.wr = -w[0] + w[1] - w[2] + w[3];
    st(kWrPrev, in.wr);
    V wind[3] = {V(0.0), V(0.0), V(0.0)};
    for (int i = 0; i < 3; ++i) in.dist[i] = j_.dist ? gather(j_.dist, 6, i) : V(0.0);
    V w_cmd[4] = {w[0], w[1], w[2], w[3]};
    if (j_.featured) {
      if (j_.dist)
        for (int i = 0; i < 3; ++i) wind[i] = gather(j_.dist, 6, 3 + i);
      if (j_.lag) {
        V w2[4];
        for (int i = 0; i < 4; ++i) {
          w[i] = ld(kRotor + i);
          w2[i] = w[i] * w[i];
        }
        inputs_from(w2, in.U);
      }
    }

    // itse_term and Effort::add (cost.hpp, simulator.hpp).
    V sq(0.0);
    for (int i = 0; i < 6; ++i) sq = sq + e[i] * e[i];
    const V itse = ld(kItse) + t * sq * V(j_.dt);
    st(kItse, itse);
    const V u1 = in.U[0];
    const V peak_t = ld(kPeakThrust);
    st(kPeakThrust, xsimd::select(u1 > peak_t, u1, peak_t));
    V peak_w = ld(kPeakSpeed), cubes(0.0);
    for (int i = 0; i < 4; ++i) {
      peak_w = xsimd::select(w[i] > peak_w, w[i], peak_w);
      cubes = cubes + w[i] * w[i] * w[i];
    }
    st(kPeakSpeed, peak_w);
    const V dev = u1 - V(j_.mass * j_.plant.g);
    st(kDevSq, ld(kDevSq) + dev * dev);
    st(kEnergy, ld(kEnergy) + V(j_.plant.km) * cubes * V(j_.dt));
    const M over = itse > ld(kThreshold);

    if (j_.featured && j_.rigid) {
      V x[kRigidStates];
      for (int i = 0; i < 3; ++i) {
        x[i] = s[i];
        x[3 + i] = s[6 + i];
        x[10 + i] = ld(kOmega + i);
      }
      for (int i = 0; i < 4; ++i) {
        x[6 + i] = ld(kQuat + i);
        x[13 + i] = j_.lag ? ld(kRotor + i) : w_cmd[i];
      }
      RigidPlant<V>(j_).step(x, in.U, in.wr, in.dist, wind, w_cmd);
      V next[12];
      RigidPlant<V>::euler(x, s[5], next);
      for (int i = 0; i < 12; ++i) st(kS + i, next[i]);
      for (int i = 0; i < 4; ++i) {
        st(kQuat + i, x[6 + i]);
        st(kRotor + i, x[13 + i]);
      }
      for (int i = 0; i < 3; ++i) st(kOmega + i, x[10 + i]);
    } else if (j_.featured && j_.extended) {
      V x[16];
      for (int i = 0; i < 12; ++i) x[i] = s[i];
      for (int i = 0; i < 4; ++i) x[12 + i] = j_.lag ? ld(kRotor + i) : w_cmd[i];
      rk4_ext(x, in, w_cmd, wind);
      for (int i = 0; i < 16; ++i) st(kS + i, x[i]);
    } else {
      rk4_plant(s, trig, in);
      for (int i = 0; i < 12; ++i) st(kS + i, s[i]);
    }
    st(kStep, kd + V(1.0));
    for (int l = 0; l < W; ++l) ++k_[l];

    if (xsimd::any(over)) {
      alignas(64) double o[W];
      xsimd::select(over, V(1.0), V(0.0)).store_aligned(o);
      for (int l = 0; l < W; ++l)
        if (o[l] != 0.0) end(l, 2, Reason::kThreshold, static_cast<double>(k_[l] - 1) * j_.dt, k_[l]);
    }
  }

  template <Law L>
  void loop() {
    while (live() > 0) step_law<L>();
  }

  const Job& j_;
  const double inv_mass_, inv_J_[3];  // the plant's, for products instead of divisions
  alignas(64) double f_[kFields][W] = {};
  long cand_[W] = {};
  long k_[W] = {};
  long next_ = 0;
  long ready_ = 0;  // the first step whose table rows are not drawn yet
  bool synced_ = false;  // every lane at the same step: the tables' rows are broadcast
  alignas(64) std::int64_t ref_row_[W] = {}, dist_row_[W] = {};  // else gathered from these
  long ring_size_ = 0;
  double* ring_ = nullptr;  // ring_size x 12 x W: the sensors' last true states
};

}  // namespace
}  // namespace quadbench::batch
