#include "control/lqr.hpp"

#include <Eigen/Core>

#include "control/riccati.hpp"

namespace quadbench {

namespace {

namespace em = error_model;

// The model's numbers the design depends on.
bool same_model(const QuadParams& a, const QuadParams& b) {
  return a.m == b.m && a.g == b.g && a.Jxx == b.Jxx && a.Jyy == b.Jyy && a.Jzz == b.Jzz;
}

class LqrRun final : public ControlRun {
 public:
  LqrRun(const em::GainMatrix& K, const ControlContext& ctx) : K_(K), ctx_(ctx) {}

  ControlOutput step(const ControlInput& in) override {
    const em::Feedforward ff = em::feedforward(in, ctx_);
    const em::ErrorState dx = em::error_state(in, ff, ctx_);
    ControlOutput out;
    out.U = em::feedback(ff, K_, dx);
    // A pure LQR commands no attitude: the one it regulates about (the feed-forward attitude,
    // tilt-limited) is what the ITSE and the recording take as the command.
    out.phi_d = ff.phi;
    out.theta_d = ff.theta;
    return out;
  }

 private:
  const em::GainMatrix K_;
  const ControlContext ctx_;
};

}  // namespace

LqrDesign lqr_design(const std::vector<double>& gains, const QuadParams& p, double dt) {
  check_gains(LqrController::Spec(), gains);
  LqrDesign d;
  d.dt = dt;
  d.model = em::discretise(em::continuous_model(p), dt);
  d.weights = em::weights_from_log10(gains);
  const DareSolution s = solve_dare(d.model.A, d.model.B, d.weights.Q, d.weights.R);
  d.K = s.K;
  d.P = s.P;
  d.iterations = s.iterations;
  d.residual = s.residual;
  d.spectral_radius = s.spectral_radius;
  return d;
}

LqrController::LqrController(const std::vector<double>& gains)
    : gains_(gains), design_(lqr_design(gains, QuadParams(), ControlContext().dt)) {}

const ParamSpec& LqrController::Spec() {
  // log10 of the diagonal weights: each in [-4, 6] (docs/model.md says why).
  static const ParamSpec spec = [] {
    const std::vector<std::string>& names = em::weight_names();
    return spec_from_names("lqr", names, std::vector<double>(names.size(), em::kLogLower),
                           std::vector<double>(names.size(), em::kLogUpper));
  }();
  return spec;
}

std::unique_ptr<ControlRun> LqrController::start(const ControlContext& ctx) const {
  if (ctx.dt == design_.dt && same_model(ctx.params, QuadParams()))
    return std::make_unique<LqrRun>(design_.K, ctx);
  return std::make_unique<LqrRun>(lqr_design(gains_, ctx.params, ctx.dt).K, ctx);
}

}  // namespace quadbench
