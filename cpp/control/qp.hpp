// A small dense QP solver for the condensed QPs of the mpc law (n <= ~40 variables):
//
//   minimise 1/2 u^T H u + f^T u   subject to   l <= A u <= h,
//
// H symmetric positive definite, A = [I; G] in the mpc (a box on the inputs, then general
// rows for state constraints; any dense A works), sides l, h infinite where a row has none.
//
// The algorithm is OSQP's ADMM (Stellato et al., "OSQP: an operator splitting solver for
// quadratic programs", Math. Prog. Comp. 2020, Algorithm 1) with a fixed rho, sigma and
// relaxation alpha and no rho adaptation, on the problem equilibrated by Ruiz's scaling
// (OSQP's: u = D u_s, rows E, cost c). Everything that depends on H and A alone - the
// scaling, the inverse of (H_s + sigma I + rho A_s^T A_s) and its products - is built once,
// in QpMatrices' constructor (for the mpc: at the Controller's construction, from the
// candidate's weights); a solve takes f, l, h and a warm start.
//
// A solve runs a FIXED number of iterations (Settings::iterations, no termination test), so
// that its cost and its result are deterministic; its per-solve code is plain loops, each
// sum in index order with every product rounded on its own (no Eigen product), so that a
// port to SIMD lanes can reproduce it bit for bit. The matrices are stored column by
// column, each column padded with zeros to a multiple of 4 rows, so that a matrix-vector
// product computes 4 outputs at once (one AVX2 vector where the CPU has AVX2, else two
// SSE2 or NEON ones), each output's sum still adding its products in index order, one
// rounding each: the results are those of a plain row-by-row loop to the last bit.
// Before the iterations a solve checks the
// unconstrained minimiser -H^-1 f (one matrix-vector product and one of A): when it
// satisfies every row it is the solution, returned exactly with zero duals (the common case
// of a tracking MPC, and then the mpc's first input is exactly its LQR's). docs/model.md
// ("mpc") gives the settings' reasons and the accuracy measured against OSQP.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace quadbench::qp {

struct Settings {
  double rho = 0.4;      // ADMM penalty, in the scaled problem (docs/model.md: why)
  double sigma = 1e-6;   // the x-update's proximal term (OSQP's default)
  double alpha = 1.6;    // over-relaxation, in (0, 2) (OSQP's default)
  int iterations = 50;   // per solve, fixed
  int scaling = 10;      // Ruiz equilibration passes at construction (0: none; OSQP's 10)
  bool unconstrained_check = true;  // return -H^-1 f when it is feasible
};

struct QpWarm;
class QpMatrices;
// solve()'s body for a vector type V of the compiler's vector extension (qp.cpp).
template <class V>
void solve_with(const QpMatrices&, QpWarm&, const double*, const double*, const double*,
                double*, double*);

// What a solve needs of H and A: built once, immutable (shared read-only across runs).
class QpMatrices {
 public:
  QpMatrices() = default;
  // H (n x n) symmetric positive definite, A (m x n), m >= 0. Throws std::invalid_argument
  // for mismatched shapes, entries not finite, H not symmetric positive definite or
  // settings out of range (rho, sigma > 0, alpha in (0, 2), iterations >= 0, scaling >= 0).
  QpMatrices(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A,
             const Settings& settings = Settings());

  int n() const { return n_; }
  int m() const { return m_; }
  // r rounded up to a multiple of 4: the stored columns' length for r rows.
  static int padded(int r) { return (r + 3) / 4 * 4; }
  const Settings& settings() const { return settings_; }

 private:
  template <class V>
  friend void solve_with(const QpMatrices&, QpWarm&, const double*, const double*,
                         const double*, double*, double*);
  int n_ = 0, m_ = 0;
  Settings settings_;
  std::vector<double> D_, E_;  // variable scaling (n), row scaling (m)
  double c_ = 1.0;             // cost scaling
  // Each stored column by column: entry (i, j) of an r x c matrix at j * padded(r) + i,
  // rows r..padded(r)-1 of each column zero.
  std::vector<double> As_;     // E A D, m x n
  std::vector<double> Hinv_;   // H_s^-1, n x n (the unconstrained check)
  std::vector<double> Ms_;     // sigma K^-1, n x n, K = H_s + sigma I + rho A_s^T A_s
  std::vector<double> Mk_;     // K^-1, n x n (for -K^-1 f_s once per solve)
  std::vector<double> Ma_;     // K^-1 A_s^T, n x m
};

// One run's warm start: the previous solve's scaled iterates (zero at the start: a cold
// start). solve() reads and updates it.
struct QpWarm {
  QpWarm() = default;
  explicit QpWarm(const QpMatrices& q)
      : x(q.n(), 0.0),
        z(q.m(), 0.0),
        y(q.m(), 0.0),
        g_(q.n()),
        xt_(QpMatrices::padded(q.n())),
        w_(QpMatrices::padded(q.m())),
        zt_(QpMatrices::padded(q.m())) {}
  void reset();  // back to a cold start
  std::vector<double> x, z, y;  // scaled: u = D x, z = E A u, duals = E y / c

 private:
  template <class V>
  friend void solve_with(const QpMatrices&, QpWarm&, const double*, const double*,
                         const double*, double*, double*);
  std::vector<double> g_, xt_, w_, zt_;  // a solve's scratch (xt_, w_, zt_ padded)
};

// Solves for f (n), l and h (m; -inf / +inf for a missing side, l <= h), warm-started from
// and updating `warm`; writes the solution u (n) and, if y is not null, the duals y (m: < 0
// where a lower side is active, > 0 an upper side, OSQP's sign). Allocates nothing.
void solve(const QpMatrices& q, QpWarm& warm, const double* f, const double* l, const double* h,
           double* u, double* y = nullptr);

// solve() with two-double vectors whatever the CPU (the width solve() takes on a CPU
// without AVX2): for the test that both widths give the same doubles.
void solve_narrow(const QpMatrices& q, QpWarm& warm, const double* f, const double* l,
                  const double* h, double* u, double* y = nullptr);

}  // namespace quadbench::qp
