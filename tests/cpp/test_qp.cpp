// The mpc's QP solver (cpp/control/qp.hpp) against closed-form truths: the unconstrained
// minimiser -H^-1 f, and the box-only QP of a diagonal H, whose solution is the projection
// of -f_i / H_ii onto [l_i, h_i]. tests/python/test_qp.py compares it with OSQP.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "control/qp.hpp"

namespace quadbench {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::MatrixXd random_spd(int n, std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = N(rng);
  return M * M.transpose() + n * Eigen::MatrixXd::Identity(n, n);
}

Eigen::VectorXd random_vector(int n, std::mt19937& rng, double scale = 1.0) {
  std::normal_distribution<double> N(0.0, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = N(rng);
  return v;
}

Eigen::VectorXd run(const qp::QpMatrices& q, qp::QpWarm& w, const Eigen::VectorXd& f,
                    const Eigen::VectorXd& l, const Eigen::VectorXd& h,
                    Eigen::VectorXd* y = nullptr) {
  Eigen::VectorXd u(q.n()), yy(q.m());
  qp::solve(q, w, f.data(), l.data(), h.data(), u.data(), yy.data());
  if (y) *y = yy;
  return u;
}

TEST(Qp, UnconstrainedInstanceIsHInverseF) {
  std::mt19937 rng(1);
  for (int n : {1, 4, 10, 40}) {
    const Eigen::MatrixXd H = random_spd(n, rng);
    const Eigen::VectorXd f = random_vector(n, rng);
    const Eigen::VectorXd truth = -H.llt().solve(f);
    // No rows at all, and rows whose sides are all infinite: the unconstrained check takes
    // -H^-1 f at once.
    const Eigen::MatrixXd G = Eigen::MatrixXd::Random(3, n);
    Eigen::MatrixXd A(n + 3, n);
    A << Eigen::MatrixXd::Identity(n, n), G;
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(n + 3, -kInf);
    const Eigen::VectorXd hi = Eigen::VectorXd::Constant(n + 3, kInf);
    for (const Eigen::MatrixXd& Am : {Eigen::MatrixXd(0, n), A}) {
      const qp::QpMatrices q(H, Am);
      qp::QpWarm w(q);
      Eigen::VectorXd y;
      const Eigen::VectorXd u =
          run(q, w, f, lo.head(Am.rows()), hi.head(Am.rows()), &y);
      EXPECT_LE((u - truth).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + truth.cwiseAbs().maxCoeff()))
          << "n = " << n << ", m = " << Am.rows();
      if (Am.rows() > 0) EXPECT_EQ(y.cwiseAbs().maxCoeff(), 0.0);
    }
    // Without the check, the ADMM iterations themselves converge to it.
    qp::Settings s;
    s.unconstrained_check = false;
    s.iterations = 2000;
    const qp::QpMatrices q(H, A, s);
    qp::QpWarm w(q);
    const Eigen::VectorXd u = run(q, w, f, lo, hi);
    EXPECT_LE((u - truth).cwiseAbs().maxCoeff(), 1e-8 * (1.0 + truth.cwiseAbs().maxCoeff()))
        << "n = " << n;
  }
}

TEST(Qp, BoxOnlyDiagonalHIsTheProjection) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> U(0.1, 10.0);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 10;
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) d[i] = U(rng);
    const Eigen::MatrixXd H = d.asDiagonal();
    const Eigen::VectorXd f = random_vector(n, rng, 3.0);
    Eigen::VectorXd l(n), h(n);
    for (int i = 0; i < n; ++i) {  // some sides missing, some active, some not
      l[i] = i % 4 == 0 ? -kInf : -U(rng) / 10.0;
      h[i] = i % 5 == 1 ? kInf : U(rng) / 10.0;
    }
    Eigen::VectorXd truth(n), ytruth(n);
    for (int i = 0; i < n; ++i) {
      truth[i] = std::min(std::max(-f[i] / d[i], l[i]), h[i]);
      ytruth[i] = -(d[i] * truth[i] + f[i]);  // H u + f + y = 0
    }
    const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
    // At the documented iteration count, and converged with many.
    for (int iterations : {qp::Settings().iterations, 1000}) {
      qp::Settings s;
      s.iterations = iterations;
      const qp::QpMatrices q(H, A, s);
      qp::QpWarm w(q);
      Eigen::VectorXd y;
      const Eigen::VectorXd u = run(q, w, f, l, h, &y);
      const double tol = iterations == 1000 ? 1e-9 : 1e-4;
      EXPECT_LE((u - truth).cwiseAbs().maxCoeff(), tol) << "trial " << trial << ", "
                                                        << iterations << " iterations";
      EXPECT_LE((y - ytruth).cwiseAbs().maxCoeff(), tol * (1.0 + ytruth.cwiseAbs().maxCoeff()))
          << "trial " << trial << ", " << iterations << " iterations";
    }
  }
}

TEST(Qp, WarmStartFromTheSolutionStaysThereAndSolvesAreDeterministic) {
  std::mt19937 rng(3);
  const int n = 10;
  const Eigen::MatrixXd H = random_spd(n, rng);
  Eigen::MatrixXd A(2 * n, n);
  A << Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Random(n, n);
  const Eigen::VectorXd f = random_vector(n, rng, 10.0);
  const Eigen::VectorXd l = Eigen::VectorXd::Constant(2 * n, -1.0);
  const Eigen::VectorXd h = Eigen::VectorXd::Constant(2 * n, 1.0);
  qp::Settings many;
  many.iterations = 5000;
  const qp::QpMatrices qm(H, A, many);
  qp::QpWarm wm(qm);
  const Eigen::VectorXd truth = run(qm, wm, f, l, h);
  const qp::QpMatrices q(H, A);
  qp::QpWarm cold(q), again(q);
  const Eigen::VectorXd u1 = run(q, cold, f, l, h);
  const Eigen::VectorXd u2 = run(q, again, f, l, h);
  EXPECT_EQ((u1 - u2).cwiseAbs().maxCoeff(), 0.0);  // bit for bit
  // Warm-started from the converged iterates, a solve stays at the solution.
  qp::QpWarm warm(q);
  warm.x = wm.x;
  warm.z = wm.z;
  warm.y = wm.y;
  const Eigen::VectorXd uw = run(q, warm, f, l, h);
  EXPECT_LE((uw - truth).cwiseAbs().maxCoeff(), 1e-10);
  // Repeated warm-started solves of one problem converge to it.
  qp::QpWarm chain(q);
  Eigen::VectorXd uc;
  for (int i = 0; i < 100; ++i) uc = run(q, chain, f, l, h);
  EXPECT_LE((uc - truth).cwiseAbs().maxCoeff(), 1e-8);
  chain.reset();
  EXPECT_EQ((run(q, chain, f, l, h) - u1).cwiseAbs().maxCoeff(), 0.0);
}

// The products take 4 outputs at a time on an AVX2 CPU and 2 elsewhere (every width
// adding each output's products in index order): both give the same doubles, on sizes
// that fill the vectors and sizes that leave padding, with active and missing sides, over
// warm-started sequences. (On a CPU without AVX2 both calls take the narrow width.)
TEST(Qp, BothVectorWidthsGiveTheSameDoubles) {
  std::mt19937 rng(4);
  for (int n : {1, 2, 3, 4, 5, 10, 13}) {
    for (int extra : {0, 3, n}) {
      const int m = n + extra;
      const Eigen::MatrixXd H = random_spd(n, rng);
      Eigen::MatrixXd A(m, n);
      A << Eigen::MatrixXd::Identity(n, n), Eigen::MatrixXd::Random(extra, n);
      Eigen::VectorXd l(m), h(m);
      for (int k = 0; k < m; ++k) {
        l[k] = k % 4 == 3 ? -kInf : -0.3;
        h[k] = k % 5 == 4 ? kInf : 0.2;
      }
      const qp::QpMatrices q(H, A);
      qp::QpWarm wide(q), narrow(q);
      Eigen::VectorXd uw(n), un(n), yw(m), yn(m);
      for (int solve = 0; solve < 20; ++solve) {
        const Eigen::VectorXd f = random_vector(n, rng, 10.0);
        qp::solve(q, wide, f.data(), l.data(), h.data(), uw.data(), yw.data());
        qp::solve_narrow(q, narrow, f.data(), l.data(), h.data(), un.data(), yn.data());
        ASSERT_EQ(std::memcmp(uw.data(), un.data(), sizeof(double) * n), 0)
            << "n = " << n << ", m = " << m << ", solve " << solve;
        ASSERT_EQ(std::memcmp(yw.data(), yn.data(), sizeof(double) * m), 0)
            << "n = " << n << ", m = " << m << ", solve " << solve;
        ASSERT_EQ(std::memcmp(wide.x.data(), narrow.x.data(), sizeof(double) * n), 0);
      }
      EXPECT_GT(yw.cwiseAbs().maxCoeff(), 0.0) << "no side active: n = " << n;
    }
  }
}

TEST(Qp, RejectsBadProblems) {
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(qp::QpMatrices(-I, I), std::invalid_argument);  // not positive definite
  Eigen::MatrixXd N = I;
  N(0, 1) = 0.5;
  EXPECT_THROW(qp::QpMatrices(N, I), std::invalid_argument);  // not symmetric
  EXPECT_THROW(qp::QpMatrices(I, Eigen::MatrixXd::Identity(2, 2)), std::invalid_argument);
  qp::Settings s;
  s.alpha = 2.0;
  EXPECT_THROW(qp::QpMatrices(I, I, s), std::invalid_argument);
  s = qp::Settings();
  s.rho = 0.0;
  EXPECT_THROW(qp::QpMatrices(I, I, s), std::invalid_argument);
  Eigen::MatrixXd B = I;
  B(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(qp::QpMatrices(B, I), std::invalid_argument);
}

}  // namespace
}  // namespace quadbench
