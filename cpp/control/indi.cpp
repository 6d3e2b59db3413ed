#include "control/indi.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "control/filter.hpp"
#include "control/geo_loops.hpp"
#include "control/so3.hpp"
#include "model/kmath.hpp"

namespace quadbench {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using namespace so3;  // geo's rotations, the same arithmetic

class IndiRun final : public ControlRun {
 public:
  IndiRun(const IndiController& c, const ControlContext& ctx)
      : c_(c), ctx_(ctx), inv_dt_(1.0 / ctx.dt) {
    for (int i = 0; i < 3; ++i) {
      const double corner = ctx.corner_scale * c.N[i];
      d_[i] = dd_[i] = db_[i] = FilteredDerivative(corner, ctx.dt);
      rate_lp_[i] = torque_lp_[i] = LowPass2(corner, ctx.dt);
    }
  }

  ControlOutput step(const ControlInput& in) override {
    const State& s = in.state;
    const ReferenceSample& r = in.ref;
    const QuadParams& p = ctx_.params;

    // Position and the desired attitude (geo's: geo_loops.hpp).
    const geo_loops::Outer o = geo_loops::outer(in, c_.kx, c_.kv, p, ctx_.outer);
    ControlOutput out;
    out.U[0] = o.thrust;  // the thrust: the outer loop's, not incremental
    Vector3d Omega_d(d_[0].update(o.phi_c), d_[1].update(o.theta_c), r.dpsi);
    Vector3d dOmega_d(dd_[0].update(Omega_d[0]), dd_[1].update(Omega_d[1]), r.ddpsi);
    Vector3d Omega = s.tail<3>();  // Eq. 1's plant: the Euler rates act as body rates
    if (ctx_.rigid_body) {         // the body's rates, as a gyro reads them
      Omega = body_rates(in.trig, s[9], s[10], s[11]);
      Omega_d = body_rates(o.td, Omega_d[0], Omega_d[1], Omega_d[2]);
      for (int i = 0; i < 3; ++i) dOmega_d[i] = db_[i].update(Omega_d[i]);
    }

    // The attitude loop: the desired angular acceleration nu (geo's, without the model).
    const Vector3d nu =
        geo_loops::attitude_accel(o.R, o.Rd, Omega, Omega_d, dOmega_d, c_.kR, c_.kOmega);

    // The increment. The measured angular acceleration: the rates' backward difference
    // (the mean acceleration over the last step, which the rotors reported now drove),
    // low-passed; the rotors' torque through the nominal effectiveness, low-passed alike.
    std::array<double, 4> w2;
    for (int i = 0; i < 4; ++i) w2[i] = in.w_prev[i] * in.w_prev[i];
    const double lkt = p.l * p.kt;
    const double tau[3] = {lkt * (w2[3] - w2[1]), lkt * (w2[2] - w2[0]),
                           p.km * (w2[1] + w2[3] - w2[0] - w2[2])};
    if (!started_) {
      started_ = true;
      Omega_prev_ = Omega;
    }
    const double J[3] = {p.Jxx, p.Jyy, p.Jzz};
    for (int i = 0; i < 3; ++i) {
      const double domega_f = rate_lp_[i].update((Omega[i] - Omega_prev_[i]) * inv_dt_);
      const double tau_f = torque_lp_[i].update(tau[i]);
      out.U[1 + i] = tau_f + J[i] * (nu[i] - domega_f);
    }
    Omega_prev_ = Omega;
    out.phi_d = o.phi_c;
    out.theta_d = o.theta_c;
    return out;
  }

 private:
  const IndiController& c_;
  const ControlContext ctx_;
  const double inv_dt_;
  std::array<FilteredDerivative, 3> d_, dd_;  // phi_c, theta_c (psi's unused)
  std::array<FilteredDerivative, 3> db_;      // the desired body rates (rigid body)
  std::array<LowPass2, 3> rate_lp_;           // the angular acceleration, per axis
  std::array<LowPass2, 3> torque_lp_;         // the rotors' torque, per axis
  Vector3d Omega_prev_ = Vector3d::Zero();
  bool started_ = false;
};

}  // namespace

IndiController::IndiController(const std::vector<double>& g) {
  for (int i = 0; i < 3; ++i) {
    kx[i] = g[2 * i];
    kv[i] = g[2 * i + 1];
    kR[i] = g[6 + 3 * i];
    kOmega[i] = g[7 + 3 * i];
    N[i] = g[8 + 3 * i];
  }
}

const ParamSpec& IndiController::Spec() {
  // Position and attitude gains as geo's (the stiffness and damping BSC can reach under
  // Table 2's bounds); N as Table 2's corners (docs/model.md, "indi").
  static const ParamSpec spec = [] {
    const std::vector<SymbolBounds> pos = {{"kx", 0.0, 1e4}, {"kv", 0.0, 200.0}};
    const std::vector<SymbolBounds> att = {
        {"kR", 0.0, 1e4}, {"kOmega", 0.0, 200.0}, {"N", 10.0, 100.0}};
    return build_spec("indi", {pos, pos, pos, att, att, att});
  }();
  return spec;
}

std::unique_ptr<ControlRun> IndiController::start(const ControlContext& ctx) const {
  return std::make_unique<IndiRun>(*this, ctx);
}

}  // namespace quadbench
