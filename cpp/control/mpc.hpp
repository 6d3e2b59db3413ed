// Constrained linear MPC on the lqr's error model, beyond the paper's five laws. At 100 Hz
// (sample-and-hold between solves on the 1 kHz loop) it minimises, over N = 10 steps,
//   sum_k dx_k^T Q dx_k + du_k^T R du_k + dx_N^T P dx_N,   P the DARE's solution at 100 Hz,
// subject to the rotors' input bounds (a rotor cap) and U1 >= 0, and the tilt limit on the
// predicted attitude. With diagonal Q and R the hover model is block-diagonal, so the QP
// splits exactly into four (forward, lateral, vertical, yaw), each condensed to N variables
// and solved by the own ADMM solver (qp.hpp). The law as implemented is in docs/model.md
// ("mpc").
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "control/controller.hpp"
#include "control/error_model.hpp"
#include "control/qp.hpp"

namespace quadbench {

// One of the four independent subsystems, condensed over the horizon.
struct MpcSubsystem {
  std::vector<int> states;  // its error-state indices (error_model order)
  int input = 0;            // its input (0..3: U1..U4)
  int attitude = -1;        // the index in `states` of a tilt-limited angle, -1: none
  Eigen::MatrixXd A, B;     // discrete model (ns x ns, ns x 1), step h
  Eigen::MatrixXd P;        // terminal cost (ns x ns): its block of the DARE's solution
  Eigen::MatrixXd H;        // N x N: 2 (Gamma^T Qbar Gamma + R I)
  Eigen::MatrixXd F;        // N x ns: f = F dx_0
  Eigen::MatrixXd Phi_att;  // N x ns: the predicted angle's free response (attitude >= 0)
  Eigen::MatrixXd G_att;    // N x N: its forced response (the QP's general rows)
  qp::QpMatrices qp;        // A_qp = [I; G_att] (or I), built once
};

// Everything a run uses, for one model and control step.
struct MpcDesign {
  double dt = 0.0;    // the control step
  int hold = 1;       // control steps per solve: round(kPeriod / dt), at least 1
  double h = 0.0;     // hold * dt, the model's step
  error_model::LinearModel model;  // discrete, step h (12 states)
  error_model::Weights weights;
  error_model::StateMatrix P;      // the DARE's solution at step h
  error_model::GainMatrix K;       // the infinite-horizon LQR gain at step h
  std::array<MpcSubsystem, 4> sub;  // forward, lateral, vertical, yaw
};

class MpcController final : public Controller {
 public:
  static constexpr int kHorizon = 10;      // N
  static constexpr double kPeriod = 0.01;  // s, the solve period (100 Hz)
  static constexpr int kForward = 0, kLateral = 1, kVertical = 2, kYaw = 3;

  // The 11 log10 weights of error_model::weight_names() (as lqr's); the design is built here
  // for the nominal model and step (QuadParams(), 0.001 s) and anew in start() for others.
  explicit MpcController(const std::vector<double>& gains);
  static const ParamSpec& Spec();
  const ParamSpec& spec() const override { return Spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override;

  const MpcDesign& design() const { return *design_; }

 private:
  std::vector<double> gains_;
  std::shared_ptr<const MpcDesign> design_;  // shared with the runs on its model and step
};

// The design for log10 weights `gains` (checked against Spec()'s bounds), model p and
// control step dt, with the QP settings `settings`. Throws std::invalid_argument for bad
// gains, a bad dt or a DARE that cannot be solved.
MpcDesign mpc_design(const std::vector<double>& gains, const QuadParams& p, double dt,
                     const qp::Settings& settings = qp::Settings());

// The input bounds on U (N, N m) for the model p and rotor cap w_max (inf: none):
// U1 in [0, 4 kt w_max^2], |U2|, |U3| <= l kt w_max^2, |U4| <= 2 km w_max^2.
void mpc_input_bounds(const QuadParams& p, double w_max, double lower[4], double upper[4]);

}  // namespace quadbench
