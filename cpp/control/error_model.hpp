// The error model of the linear laws (lqr, and a later mpc): the plant linearised about
// hover, in the reference's heading frame, its exact zero-order-hold discretisation, the
// feed-forward from the reference's flat outputs, the error state a law feeds back, and the
// diagonal weights from log10 gains. docs/model.md, "lqr", states it all.
//
// Error state (12), measured minus feed-forward:
//   dx[0..2]  position error, rotated into the heading frame Rz(-psi_ref)
//   dx[3..5]  (phi - phi_ff, theta - theta_ff, psi - psi_ref)
//   dx[6..8]  velocity error, heading frame
//   dx[9..11] rate error: (dphi, dtheta, dpsi - dpsi_ref), or on the rigid body the body
//             rates minus those of the feed-forward attitude turning at dpsi_ref
// in the plant state's order, so that the hover model's A and B read as the plant's.
// Input (4): U - U_ff, U = [U1 N, U2, U3, U4 N m].
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "control/controller.hpp"

namespace quadbench::error_model {

inline constexpr int kStates = 12;
inline constexpr int kInputs = 4;
using StateMatrix = Eigen::Matrix<double, kStates, kStates>;
using InputMatrix = Eigen::Matrix<double, kStates, kInputs>;
using GainMatrix = Eigen::Matrix<double, kInputs, kStates>;
using InputWeight = Eigen::Matrix<double, kInputs, kInputs>;
using ErrorState = Eigen::Matrix<double, kStates, 1>;

// dx/dt = A dx + B du (continuous) or dx_k+1 = A dx_k + B du_k (discrete, step h).
struct LinearModel {
  StateMatrix A;
  InputMatrix B;
};

// The hover linearisation of Eq. 1 (and of the rigid body: at hover the Euler rates are the
// body rates) for the model p: d(pos) = vel, d(att) = rates, ddx = g theta, ddy = -g phi,
// ddz = dU1/m, ddphi = U2/Jxx, ddtheta = U3/Jyy, ddpsi = U4/Jzz.
LinearModel continuous_model(const QuadParams& p);

// The exact zero-order-hold discretisation for a step h > 0 of a model whose A is nilpotent
// (the hover model's A^4 = 0): A_d = sum_k (A h)^k / k!, B_d = sum_k A^k h^(k+1)/(k+1)! B,
// both sums ending at the first power of A that is exactly zero. Throws std::invalid_argument
// for h <= 0 or not finite, or an A that is not nilpotent.
LinearModel discretise(const LinearModel& continuous, double h);

// The 11 weights, in the order of the lqr's gains: log10 of the diagonal entries of Q (per
// state group) and R (per input group).
enum Weight : int {
  kQPosXY = 0,
  kQPosZ,
  kQVelXY,
  kQVelZ,
  kQAttRP,
  kQAttYaw,
  kQRateRP,
  kQRateYaw,
  kRThrust,
  kRTorqueRP,
  kRTorqueYaw,
  kWeights
};
// "log10_Q.pos_xy", ..., "log10_R.torque_yaw".
const std::vector<std::string>& weight_names();
// Their bounds (log10): every weight in [kLogLower, kLogUpper].
inline constexpr double kLogLower = -4.0;
inline constexpr double kLogUpper = 6.0;

struct Weights {
  StateMatrix Q;  // diagonal, error-state order
  InputWeight R;  // diagonal, U1..U4
};
// Q and R from kWeights log10 values (weight_names() order): 10^value on the diagonal.
Weights weights_from_log10(const double* log10_weights);
Weights weights_from_log10(const std::vector<double>& log10_weights);  // checks the count

// The feed-forward of one control step, from the reference's flat outputs.
struct Feedforward {
  Inputs U = Inputs::Zero();  // U1 = m |a|, 0, 0, Jzz ddpsi_ref (a = acc_ref + g e3, floored)
  double phi = 0.0;           // the attitude at heading psi_ref whose thrust axis is a,
  double theta = 0.0;         //   each angle clipped to the tilt limit
  double psi = 0.0;           // psi_ref
  double dpsi = 0.0;          // dpsi_ref, the yaw-rate feed-forward (roll and pitch: 0)
  double cpsi = 1.0, spsi = 0.0;  // cos and sin of psi_ref: the heading frame
};
// For the model ctx.params and the outer loop's thrust floor and tilt limit.
Feedforward feedforward(const ControlInput& in, const ControlContext& ctx);

// dx of the header's comment; ctx.rigid_body selects body rates for the rate error.
ErrorState error_state(const ControlInput& in, const Feedforward& ff, const ControlContext& ctx);

// u = U_ff - K dx, each input's sum over dx in index order, each product rounded on its own
// (no Eigen product: the batched kernel must round as this does).
Inputs feedback(const Feedforward& ff, const GainMatrix& K, const ErrorState& dx);

}  // namespace quadbench::error_model
