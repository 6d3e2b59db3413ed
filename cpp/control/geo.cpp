#include "control/geo.hpp"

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
using namespace so3;

class GeoRun final : public ControlRun {
 public:
  GeoRun(const GeoController& c, const ControlContext& ctx) : c_(c), ctx_(ctx) {
    for (int i = 0; i < 2; ++i)
      d_[i] = dd_[i] = FilteredDerivative(ctx.corner_scale * c.N[i], ctx.dt);
    for (int i = 0; i < 3; ++i)  // the body rates' derivative, rigid body only (roll's N for yaw)
      db_[i] = FilteredDerivative(ctx.corner_scale * c.N[i < 2 ? i : 0], ctx.dt);
  }

  ControlOutput step(const ControlInput& in) override {
    const State& s = in.state;
    const ReferenceSample& r = in.ref;
    const QuadParams& p = ctx_.params;

    // Position and the desired attitude (geo_loops.hpp).
    const geo_loops::Outer o = geo_loops::outer(in, c_.kx, c_.kv, p, ctx_.outer);
    ControlOutput out;
    out.U[0] = o.thrust;
    // The desired attitude's rates (Euler rates, which Eq. 1's plant treats as body rates):
    // phi_c and theta_c through the filtered differentiator twice; psi_d's are the
    // reference's own.
    Vector3d Omega_d(d_[0].update(o.phi_c), d_[1].update(o.theta_c), r.dpsi);
    Vector3d dOmega_d(dd_[0].update(Omega_d[0]), dd_[1].update(Omega_d[1]), r.ddpsi);
    Vector3d Omega = s.tail<3>();
    Vector3d gyro(p.Jr * in.wr_prev * s[10], -p.Jr * in.wr_prev * s[9], 0.0);
    if (ctx_.rigid_body) {
      // On a rigid body the rates are the body's: Omega from the state's Euler rates,
      // Omega_d from the command's (its derivative through the filters once more), and the
      // rotors' moment omega x (h e3), h = -Jr Wr, with the rigid body's sign.
      Omega = body_rates(in.trig, s[9], s[10], s[11]);
      Omega_d = body_rates(o.td, Omega_d[0], Omega_d[1], Omega_d[2]);
      for (int i = 0; i < 3; ++i) dOmega_d[i] = db_[i].update(Omega_d[i]);
      gyro = Vector3d(-p.Jr * in.wr_prev * Omega[1], p.Jr * in.wr_prev * Omega[0], 0.0);
    }

    // The attitude loop and the torque: M = J v + Omega x J Omega + the rotors' moment.
    const Vector3d J(p.Jxx, p.Jyy, p.Jzz);
    const Vector3d v =
        geo_loops::attitude_accel(o.R, o.Rd, Omega, Omega_d, dOmega_d, c_.kR, c_.kOmega);
    const Vector3d M = J.cwiseProduct(v) + Omega.cross(J.cwiseProduct(Omega)) + gyro;
    out.U.tail<3>() = M;
    out.phi_d = o.phi_c;
    out.theta_d = o.theta_c;
    return out;
  }

 private:
  const GeoController& c_;
  const ControlContext ctx_;
  std::array<FilteredDerivative, 2> d_, dd_;  // phi_c, theta_c
  std::array<FilteredDerivative, 3> db_;      // the desired body rates (rigid body)
};

}  // namespace

GeoController::GeoController(const std::vector<double>& g) {
  for (int i = 0; i < 3; ++i) {
    kx[i] = g[2 * i];
    kv[i] = g[2 * i + 1];
  }
  for (int i = 0; i < 2; ++i) {  // phi, theta: kR, kOmega, N
    kR[i] = g[6 + 3 * i];
    kOmega[i] = g[7 + 3 * i];
    N[i] = g[8 + 3 * i];
  }
  kR[2] = g[12];  // psi: kR, kOmega (its rates are the reference's, no filter)
  kOmega[2] = g[13];
}

const ParamSpec& GeoController::Spec() {
  // Stiffness and damping as BSC can reach under Table 2's bounds (its closed loop
  // e'' + (a1 + a2) e' + (1 + a1 a2) e = 0 with a1, a2 in [0, 100]); N as Table 2.
  static const ParamSpec spec = [] {
    const std::vector<SymbolBounds> pos = {{"kx", 0.0, 1e4}, {"kv", 0.0, 200.0}};
    const std::vector<SymbolBounds> att = {
        {"kR", 0.0, 1e4}, {"kOmega", 0.0, 200.0}, {"N", 10.0, 100.0}};
    const std::vector<SymbolBounds> yaw = {{"kR", 0.0, 1e4}, {"kOmega", 0.0, 200.0}};
    return build_spec("geo", {pos, pos, pos, att, att, yaw});
  }();
  return spec;
}

std::unique_ptr<ControlRun> GeoController::start(const ControlContext& ctx) const {
  return std::make_unique<GeoRun>(*this, ctx);
}

}  // namespace quadbench
