#include "control/riccati.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <stdexcept>
#include <string>

namespace quadbench {

namespace {

using Eigen::MatrixXd;

[[noreturn]] void fail(const std::string& why) {
  throw std::invalid_argument("solve_dare: " + why);
}

double max_abs(const MatrixXd& M) { return M.size() ? M.cwiseAbs().maxCoeff() : 0.0; }

void check_symmetric(const MatrixXd& M, const char* name) {
  if (max_abs(M - M.transpose()) > 1e-12 * std::max(1.0, max_abs(M)))
    fail(std::string(name) + " is not symmetric");
}

// PBH: (A, B) is stabilisable iff rank [A - lambda I, B] = n for every eigenvalue lambda of A
// with |lambda| >= 1. A rank below n (relative to the largest singular value) names the mode.
void check_stabilisable(const MatrixXd& A, const MatrixXd& B) {
  const Eigen::Index n = A.rows(), m = B.cols();
  const Eigen::EigenSolver<MatrixXd> es(A, false);
  if (es.info() != Eigen::Success) fail("the eigenvalues of A did not converge");
  const Eigen::VectorXcd& ev = es.eigenvalues();
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::complex<double> lambda = ev[i];
    if (std::abs(lambda) < 1.0 - 1e-10) continue;
    bool seen = false;  // a repeated eigenvalue (the hover model's are all 1) is tested once
    for (Eigen::Index j = 0; j < i && !seen; ++j) seen = ev[j] == lambda;
    if (seen) continue;
    Eigen::VectorXd sv;
    if (lambda.imag() == 0.0) {
      MatrixXd M(n, n + m);
      M << A - lambda.real() * MatrixXd::Identity(n, n), B;
      sv = Eigen::JacobiSVD<MatrixXd>(M).singularValues();
    } else {
      Eigen::MatrixXcd M(n, n + m);
      M.leftCols(n) = A.cast<std::complex<double>>();
      M.leftCols(n).diagonal().array() -= lambda;
      M.rightCols(m) = B.cast<std::complex<double>>();
      sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues();
    }
    if (sv[n - 1] <= 1e-10 * sv[0]) {
      std::ostringstream msg;
      msg << "the pair (A, B) is not stabilisable: the mode at eigenvalue " << lambda.real()
          << (lambda.imag() < 0 ? " - " : " + ") << std::abs(lambda.imag())
          << "i (|lambda| = " << std::abs(lambda) << " >= 1) is not controllable";
      fail(msg.str());
    }
  }
}

// X = Acl^T X Acl + F for a stable Acl (spectral radius rho < 1), by Smith's doubling:
// X_k = sum_{j < 2^k} (Acl^T)^j F Acl^j, X_k+1 = X_k + (A^(2^k))^T X_k A^(2^k); the terms left
// out after step k are O(rho^(2^k)). A Newton step's F is small, so X is accurate relative to
// P even where the sum converges slowly.
MatrixXd solve_stein(const MatrixXd& Acl, const MatrixXd& F) {
  MatrixXd X = F, Ak = Acl;
  for (int k = 0; k < 64; ++k) {
    const MatrixXd dX = Ak.transpose() * X * Ak;
    X += dX;
    if (max_abs(dX) <= 1e-17 * max_abs(X)) break;
    Ak = Ak * Ak;
  }
  return X;
}

}  // namespace

MatrixXd dare_gain(const MatrixXd& A, const MatrixXd& B, const MatrixXd& R, const MatrixXd& P) {
  const MatrixXd BtP = B.transpose() * P;
  const MatrixXd S = R + BtP * B;
  return S.llt().solve(BtP * A);
}

double dare_residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                     const MatrixXd& P) {
  const MatrixXd K = dare_gain(A, B, R, P);
  const MatrixXd BtPA = B.transpose() * P * A;
  const MatrixXd F = A.transpose() * P * A - BtPA.transpose() * K + Q - P;
  return max_abs(F) / std::max({max_abs(P), max_abs(Q), 1e-300});
}

// The structured doubling algorithm (Chu, Fan and Lin, "A structure-preserving doubling
// algorithm for continuous-time algebraic Riccati equations", LAA 2005; its discrete form,
// e.g. Huang, Li and Lin, "Structure-Preserving Doubling Algorithms for Nonlinear Matrix
// Equations", SIAM 2018, Ch. 3):
//   A_0 = A, G_0 = B R^-1 B^T, H_0 = Q, and with W_k = I + G_k H_k,
//   A_k+1 = A_k W_k^-1 A_k,  G_k+1 = G_k + A_k W_k^-1 G_k A_k^T,  H_k+1 = H_k + A_k^T H_k W_k^-1 A_k.
// H_k is the cost of the LQR over a horizon of 2^k steps (from a terminal weight of 0) and
// increases to P, with |H_k - P| = O(rho^(2^(k+1))), rho the spectral radius of A - B K: the
// error squares at each step. W_k is invertible because G_k and H_k are positive
// semi-definite (the eigenvalues of G H are those of G^1/2 H G^1/2, >= 0).
DareSolution solve_dare(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                        const MatrixXd& R, const DareOptions& options) {
  const Eigen::Index n = A.rows(), m = B.cols();
  if (n == 0 || A.cols() != n) fail("A must be square and not empty");
  if (B.rows() != n || m == 0) fail("B must have as many rows as A and at least one column");
  if (Q.rows() != n || Q.cols() != n) fail("Q must be n x n, as A");
  if (R.rows() != m || R.cols() != m) fail("R must be m x m, m the columns of B");
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite())
    fail("A, B, Q and R must be finite");
  check_symmetric(Q, "Q");
  check_symmetric(R, "R");
  const Eigen::SelfAdjointEigenSolver<MatrixXd> qe(Q, Eigen::EigenvaluesOnly);
  if (qe.eigenvalues().minCoeff() < -1e-12 * std::max(1.0, qe.eigenvalues().cwiseAbs().maxCoeff()))
    fail("Q is not positive semi-definite");
  const Eigen::LLT<MatrixXd> rl(R);
  const Eigen::SelfAdjointEigenSolver<MatrixXd> re(R, Eigen::EigenvaluesOnly);
  if (rl.info() != Eigen::Success || re.eigenvalues().minCoeff() <= 0.0)
    fail("R is not positive definite");
  check_stabilisable(A, B);

  // G_0 = B R^-1 B^T = (L^-1 B^T)^T (L^-1 B^T), R = L L^T.
  const MatrixXd LiBt = rl.matrixL().solve(B.transpose());
  MatrixXd Ak = A, Gk = LiBt.transpose() * LiBt, Hk = 0.5 * (Q + Q.transpose());
  const MatrixXd I = MatrixXd::Identity(n, n);
  DareSolution sol;
  bool converged = false;
  for (int k = 1; k <= options.max_iterations && !converged; ++k) {
    const Eigen::PartialPivLU<MatrixXd> W(I + Gk * Hk);
    const MatrixXd WiA = W.solve(Ak), WiG = W.solve(Gk);
    MatrixXd G = Gk + Ak * WiG * Ak.transpose();
    MatrixXd H = Hk + Ak.transpose() * Hk * WiA;
    Ak = Ak * WiA;
    Gk = 0.5 * (G + G.transpose());
    H = 0.5 * (H + H.transpose()).eval();  // eval: H is on both sides
    if (!H.allFinite() || !Gk.allFinite() || !Ak.allFinite()) {
      std::ostringstream msg;
      msg << "the doubling overflowed at step " << k
          << " ((A, Q) may not be detectable, or the problem is too badly scaled)";
      fail(msg.str());
    }
    const double change = max_abs(H - Hk);
    Hk = std::move(H);
    sol.iterations = k;
    converged = change <= options.tolerance * max_abs(Hk);
  }
  if (!converged) {
    std::ostringstream msg;
    msg << "the doubling did not converge in " << options.max_iterations
        << " steps (the closed loop would decay too slowly, or (A, Q) is not detectable)";
    fail(msg.str());
  }
  // Newton's method from the doubling's P: the doubling loses accuracy when W_k is badly
  // conditioned (large Q against small R), Newton's step gains it back quadratically.
  // F(P) = A^T P A - A^T P B K(P) + Q - P has the derivative X -> Acl^T X Acl - X at P
  // (Acl = A - B K(P); the terms in dK cancel because K minimises), so the step X solves the
  // Stein equation X = Acl^T X Acl + F(P). A step is kept while it lowers the residual.
  sol.P = Hk;
  sol.residual = dare_residual(A, B, Q, R, sol.P);
  for (int k = 0; k < options.newton_steps && sol.residual > 0.0; ++k) {
    const MatrixXd K = dare_gain(A, B, R, sol.P);
    const MatrixXd Acl = A - B * K;
    const MatrixXd F =
        A.transpose() * sol.P * A - (B.transpose() * sol.P * A).transpose() * K + Q - sol.P;
    MatrixXd P = sol.P + solve_stein(Acl, 0.5 * (F + F.transpose()));
    P = 0.5 * (P + P.transpose()).eval();
    const double residual = dare_residual(A, B, Q, R, P);
    if (!P.allFinite() || !(residual < sol.residual)) break;
    sol.P = std::move(P);
    sol.residual = residual;
    ++sol.newton_steps;
  }
  sol.K = dare_gain(A, B, R, sol.P);
  const MatrixXd Acl = A - B * sol.K;
  sol.spectral_radius = Eigen::EigenSolver<MatrixXd>(Acl, false).eigenvalues().cwiseAbs().maxCoeff();
  if (!(sol.spectral_radius < 1.0)) {
    std::ostringstream msg;
    msg << "the solution does not stabilise A - B K (spectral radius " << sol.spectral_radius
        << "; (A, Q) may not be detectable)";
    fail(msg.str());
  }
  return sol;
}

}  // namespace quadbench
