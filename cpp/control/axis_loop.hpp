// The loop of Sec. 3 (Eqs. 2-13) that runs every AxisController: one run's filters
// and integrators. In a header so that the simulator can step it by its concrete
// type, inlined, as the paper's five laws' hot path.
#pragma once

#include <array>

#include "control/axis_controller.hpp"
#include "control/filter.hpp"

namespace quadbench {

// One run of an AxisController: the filters and integrators of every axis. The
// order within a step is the one docs/model.md states (position errors, their
// derivatives and integrals; ux, uy, uz; commanded attitude and its filtered
// derivatives; attitude errors and laws; U1 of Eq. 12; torques).
// ExactRates: the position axes' de from the measured velocity (a reading of the
// paper, docs/scenarios.md) - a template argument, so that the usual filtered loop
// carries no test for it.
template <bool ExactRates>
class BasicAxisLoop final : public ControlRun {
 public:
  BasicAxisLoop(const AxisController& ctrl, const ControlContext& ctx) : ctrl_(ctrl), ctx_(ctx) {
    const double dt = ctx.dt, k = ctx.corner_scale;
    for (int a = 0; a < kAxes; ++a) d_err_[a] = FilteredDerivative(k * ctrl.corner(a), dt);
    d_phi_ = dd_phi_ = FilteredDerivative(k * ctrl.corner(kPhi), dt);
    d_theta_ = dd_theta_ = FilteredDerivative(k * ctrl.corner(kTheta), dt);
  }

  ControlOutput step(const ControlInput& in) override { return advance(in); }

  // step() without the virtual call, inlined where the simulator knows the type: the
  // returned U then stays in registers (the paper's five laws' hot path).
  [[gnu::always_inline]] inline ControlOutput advance(const ControlInput& in) {
    const State& s = in.state;
    const ReferenceSample& r = in.ref;
    const QuadParams& p = ctx_.params;
    const double dt = ctx_.dt;
    std::array<double, kAxes> e;
    e[kX] = r.pos[0] - s[0];
    e[kY] = r.pos[1] - s[1];
    e[kZ] = r.pos[2] - s[2];
    e[kPsi] = r.psi - s[5];

    auto signals = [&](int a, double dd_ref) {
      // Trapezoidal integral of e, zero at t = 0.
      if (started_) xi_[a] += 0.5 * dt * (e[a] + e_prev_[a]);
      e_prev_[a] = e[a];
      // The position axes' de exactly from the measured velocity, if the reading says so.
      const double de =
          (ExactRates && a < kPhi) ? r.vel[a] - s[6 + a] : d_err_[a].update(e[a]);
      return AxisSignals{e[a], de, xi_[a], dd_ref};
    };

    // Outer loop: position laws give the virtual accelerations (Eq. 2).
    const double ux = ctrl_.law(kX, signals(kX, r.acc[0]));
    const double uy = ctrl_.law(kY, signals(kY, r.acc[1]));
    const double uz = ctrl_.law(kZ, signals(kZ, r.acc[2]));
    const AttitudeCommand cmd = attitude_command(ux, uy, uz, r.psi, p, ctx_.outer);
    // Second derivatives of the commanded attitude: the filter applied twice.
    const double phi_d2 = dd_phi_.update(d_phi_.update(cmd.phi));
    const double theta_d2 = dd_theta_.update(d_theta_.update(cmd.theta));

    // Inner loop: attitude laws.
    e[kPhi] = cmd.phi - s[3];
    e[kTheta] = cmd.theta - s[4];
    const double v_phi = ctrl_.law(kPhi, signals(kPhi, phi_d2));
    const double v_theta = ctrl_.law(kTheta, signals(kTheta, theta_d2));
    const double v_psi = ctrl_.law(kPsi, signals(kPsi, r.ddpsi));
    started_ = true;

    const double dphi = s[9], dth = s[10], dpsi = s[11];
    const double wr = in.wr_prev;
    ControlOutput out;
    out.phi_d = cmd.phi;
    out.theta_d = cmd.theta;
    out.U[0] = cmd.lift * p.m / (in.trig.cphi * in.trig.cth);  // Eq. 12, as total_thrust()
    if (ctrl_.torque_output()) {
      out.U[1] = v_phi;
      out.U[2] = v_theta;
      out.U[3] = v_psi;
    } else {
      // U = J (law) minus the plant's own coupling and gyroscopic terms (Eq. 33 etc.).
      out.U[1] = p.Jxx * v_phi - (p.Jyy - p.Jzz) * dth * dpsi + p.Jr * wr * dth;
      out.U[2] = p.Jyy * v_theta - (p.Jzz - p.Jxx) * dphi * dpsi - p.Jr * wr * dphi;
      out.U[3] = p.Jzz * v_psi - (p.Jxx - p.Jyy) * dphi * dth;
    }
    return out;
  }

 private:
  const AxisController& ctrl_;
  const ControlContext ctx_;
  std::array<FilteredDerivative, kAxes> d_err_;
  FilteredDerivative d_phi_, dd_phi_, d_theta_, dd_theta_;
  std::array<double, kAxes> xi_{}, e_prev_{};
  bool started_ = false;
};

using AxisLoop = BasicAxisLoop<false>;
using ExactRatesAxisLoop = BasicAxisLoop<true>;

}  // namespace quadbench
