// The discrete algebraic Riccati equation (DARE) of an infinite-horizon LQR,
//   P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q,
//   K = (R + B^T P B)^-1 B^T P A   (u_k = -K x_k minimises sum x^T Q x + u^T R u),
// solved for its stabilising solution by the structured doubling algorithm, then refined by
// Newton's method (docs/model.md, "lqr"). Used once per controller (lqr's constructor, a
// later mpc's terminal cost), never per step.
#pragma once

#include <Eigen/Core>

namespace quadbench {

struct DareOptions {
  int max_iterations = 100;  // doubling steps; each squares the closed loop's decay
  double tolerance = 1e-14;  // converged when |H_k+1 - H_k| <= tolerance |H_k+1| (max norm)
  int newton_steps = 3;      // at most, after the doubling, each kept only if it lowers the residual
};

struct DareSolution {
  Eigen::MatrixXd P;   // n x n, the stabilising solution, symmetric
  Eigen::MatrixXd K;   // m x n, the optimal gain
  int iterations = 0;    // doubling steps taken
  int newton_steps = 0;  // Newton steps kept
  double residual = 0.0;         // dare_residual(A, B, Q, R, P)
  double spectral_radius = 0.0;  // of A - B K, < 1
};

// Throws std::invalid_argument with the reason when the shapes do not match, an entry is not
// finite, Q is not symmetric positive semi-definite, R not symmetric positive definite, the
// pair (A, B) is not stabilisable (a mode with |lambda| >= 1 that B cannot move, PBH test),
// the doubling does not converge within max_iterations (e.g. (A, Q) not detectable on the
// unit circle) or its result does not stabilise A - B K.
DareSolution solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                        const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                        const DareOptions& options = DareOptions());

// |A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q - P| / max(|P|, |Q|), max norms.
double dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                     const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                     const Eigen::MatrixXd& P);

// K = (R + B^T P B)^-1 B^T P A.
Eigen::MatrixXd dare_gain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                          const Eigen::MatrixXd& R, const Eigen::MatrixXd& P);

}  // namespace quadbench
