// Error-state LQR about the reference, beyond the paper's five laws: the hover
// linearisation in the reference's heading frame (error_model.hpp), discretised exactly at
// the control step, its gain from the discrete algebraic Riccati equation (riccati.hpp),
// and U = U_ff - K dx with the feed-forward of the reference's flat outputs. The law as
// implemented is in docs/model.md ("lqr").
#pragma once

#include <vector>

#include "control/controller.hpp"
#include "control/error_model.hpp"

namespace quadbench {

// Everything the gain is made of, for one model and control step.
struct LqrDesign {
  error_model::LinearModel model;  // discrete, step dt
  error_model::Weights weights;    // Q, R
  error_model::GainMatrix K;       // u = -K dx minimises sum dx^T Q dx + du^T R du
  error_model::StateMatrix P;      // the DARE's stabilising solution
  double dt = 0.0;
  int iterations = 0;  // the doubling's steps
  double residual = 0.0;         // the DARE's relative residual
  double spectral_radius = 0.0;  // of A - B K
};

// The design for log10 weights `gains` (LqrController::Spec() order, checked against its
// bounds), model p and control step dt. Throws std::invalid_argument for bad gains, a bad dt
// or a DARE that cannot be solved.
LqrDesign lqr_design(const std::vector<double>& gains, const QuadParams& p, double dt);

class LqrController final : public Controller {
 public:
  // The 11 log10 weights of error_model::weight_names(); the gain is designed here for the
  // nominal model and step (QuadParams(), 0.001 s) and anew in start() for any other.
  explicit LqrController(const std::vector<double>& gains);
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

  const LqrDesign& design() const { return design_; }

 private:
  std::vector<double> gains_;
  LqrDesign design_;
};

}  // namespace quadbench
