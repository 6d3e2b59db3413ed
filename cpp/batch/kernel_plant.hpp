// The batched kernel's Eq. 1 plant (plant.hpp, rk4.hpp), its extension with rotor lag and
// drag (plant_ext.hpp) and the rotor mixing and allocation (mixing.cpp), for W lanes, in
// the scalar code's order of operations (its divisions by constants as products with the
// reciprocals, as the scalar code computes them). Included only by kernel_*.cpp (through
// kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/job.hpp"
#include "batch/kernel_fields.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

template <class V>
class PaperPlant {
 public:
  using M = typename V::batch_bool_type;
  using Trig = batch::Trig<V>;
  using Input = batch::Input<V>;

  // The lanes' constants c, loaded for the step.
  PaperPlant(const Job& job, const PlantConsts<V>& c) : j_(job), c_(c) {}

  // plant_derivative (plant.hpp).
  void derivative(const V* s, const Trig& tr, const Input& in, V* ds) const {
    const PlantConsts<V>& p = c_;
    const V a = in.U[0] * p.inv_mass;
    const V dphi = s[9], dth = s[10], dpsi = s[11];
    for (int i = 0; i < 6; ++i) ds[i] = s[6 + i];
    ds[6] = (tr.spsi * tr.sphi + tr.cpsi * tr.sth * tr.cphi) * a + in.dist[0];
    ds[7] = (tr.spsi * tr.sth * tr.cphi - tr.cpsi * tr.sphi) * a + in.dist[1];
    ds[8] = (-p.g) + tr.cth * tr.cphi * a + in.dist[2];
    ds[9] = (p.dyz * dth * dpsi - p.Jr * in.wr * dth + in.U[1]) * p.inv_J[0];
    ds[10] = (p.dzx * dphi * dpsi + p.Jr * in.wr * dphi + in.U[2]) * p.inv_J[1];
    ds[11] = (p.dxy * dphi * dth + in.U[3]) * p.inv_J[2];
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

  void inputs_from(const V* w2, V* U) const { batch::inputs_from(c_, w2, U); }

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
      dx[6 + i] = dx[6 + i] - c_.drag[i] * (x[6 + i] - wind[i]) * c_.inv_mass;
    for (int i = 0; i < 4; ++i)
      dx[12 + i] = j_.lag ? (w_cmd[i] - x[12 + i]) / c_.tau : V(0.0);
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
    const PlantConsts<V>& p = c_;
    const V S = U[0] / p.kt, a = U[1] / p.lkt, b = U[2] / p.lkt, c = U[3] / p.km;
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
    const V cap = p.cap;
    const V collective = V(0.25) * U[0] / p.kt;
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

 private:
  const Job& j_;
  const PlantConsts<V>& c_;  // with the reciprocals, for products instead of divisions
};

}  // namespace
}  // namespace quadbench::batch
