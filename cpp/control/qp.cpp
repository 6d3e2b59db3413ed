#include "control/qp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace quadbench::qp {

namespace {

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument("qp: " + msg); }

// OSQP's limits on one scaling factor: a norm below 1e-4 (an empty column or row) is left
// unscaled, one above 1e4 is scaled as 1e4.
double limited(double norm) {
  if (norm < 1e-4) return 1.0;
  return std::min(norm, 1e4);
}

// A dense matrix column by column, each column padded with zeros to QpMatrices::padded
// rows: entry (i, j) at j * padded(rows) + i.
std::vector<double> columns_of(const Eigen::MatrixXd& M) {
  const Eigen::Index r = QpMatrices::padded(static_cast<int>(M.rows()));
  std::vector<double> v(static_cast<std::size_t>(r * M.cols()), 0.0);
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i) v[j * r + i] = M(i, j);
  return v;
}

// Two or four doubles as one value of the compiler's vector extension: an SSE2 (or NEON)
// register, an AVX2 one; + and * act lane by lane, each rounded as the scalar operation is.
typedef double V2 __attribute__((vector_size(16)));
typedef double V4 __attribute__((vector_size(32)));

// acc[i] += sum over j of M(i, j) v[j] for the K * W outputs i from i0 (W: V's lanes),
// M stored as columns_of stores it with r rows per column: K vectors of sums in registers,
// so that the K additions of a column are independent (the loop is not one chain of
// dependent additions).
template <class V, int K>
[[gnu::always_inline]] inline void add_columns(const double* __restrict M, int r, int i0,
                                               int cols, const double* __restrict v,
                                               double* __restrict acc) {
  constexpr int W = sizeof(V) / sizeof(double);
  V a[K];
#pragma GCC unroll 5
  for (int b = 0; b < K; ++b) std::memcpy(&a[b], acc + i0 + b * W, sizeof(V));
  for (int j = 0; j < cols; ++j) {
    const double* col = M + static_cast<std::ptrdiff_t>(j) * r + i0;
#pragma GCC unroll 5
    for (int b = 0; b < K; ++b) {
      V c;
      std::memcpy(&c, col + b * W, sizeof c);
      a[b] += c * v[j];
    }
  }
#pragma GCC unroll 5
  for (int b = 0; b < K; ++b) std::memcpy(acc + i0 + b * W, &a[b], sizeof(V));
}

// acc[i] += sum over j of M(i, j) v[j] for i < padded(rows), M (rows x cols) stored as
// columns_of stores it, acc padded(rows) long, V's lanes at a time: each output's products
// added in the order j = 0, 1, ..., each rounded on its own (no fused multiply-add: the
// build contracts none), as a row-by-row loop adds them; the padding rows add zeros.
template <class V>
[[gnu::always_inline]] inline void add_product(const double* __restrict M, int rows, int cols,
                                               const double* __restrict v,
                                               double* __restrict acc) {
  constexpr int W = sizeof(V) / sizeof(double);
  const int r = QpMatrices::padded(rows);
  int i = 0;
  for (; i + 5 * W <= r; i += 5 * W) add_columns<V, 5>(M, r, i, cols, v, acc);
  switch ((r - i) / W) {
    case 4: add_columns<V, 4>(M, r, i, cols, v, acc); break;
    case 3: add_columns<V, 3>(M, r, i, cols, v, acc); break;
    case 2: add_columns<V, 2>(M, r, i, cols, v, acc); break;
    case 1: add_columns<V, 1>(M, r, i, cols, v, acc); break;
    default: break;
  }
}

}  // namespace

QpMatrices::QpMatrices(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const Settings& s)
    : settings_(s) {
  const Eigen::Index n = H.rows(), m = A.rows();
  if (n < 1 || H.cols() != n) bad("H must be square with at least one row");
  if (m > 0 && A.cols() != n) bad("A must have as many columns as H");
  if (!H.allFinite() || !A.allFinite()) bad("H and A must be finite");
  if (!(s.rho > 0.0) || !(s.sigma > 0.0) || !(s.alpha > 0.0 && s.alpha < 2.0) ||
      s.iterations < 0 || s.scaling < 0 || !std::isfinite(s.rho) || !std::isfinite(s.sigma)) {
    std::ostringstream msg;
    msg << "settings rho = " << s.rho << ", sigma = " << s.sigma << ", alpha = " << s.alpha
        << ", iterations = " << s.iterations << ", scaling = " << s.scaling
        << " are not allowed; allowed: rho, sigma > 0, alpha in (0, 2), iterations >= 0, "
           "scaling >= 0";
    throw std::invalid_argument("qp: " + msg.str());
  }
  const double hmax = H.cwiseAbs().maxCoeff();
  if ((H - H.transpose()).cwiseAbs().maxCoeff() > 1e-12 * hmax) bad("H must be symmetric");
  if (Eigen::LLT<Eigen::MatrixXd>(H).info() != Eigen::Success)
    bad("H must be positive definite");
  n_ = static_cast<int>(n);
  m_ = static_cast<int>(m);

  // Ruiz equilibration of the KKT matrix [H A^T; A 0], then the cost (OSQP's scale_data,
  // without q: the scaling must not depend on the state).
  Eigen::MatrixXd Hs = 0.5 * (H + H.transpose());
  Eigen::MatrixXd As = A;
  Eigen::VectorXd D = Eigen::VectorXd::Ones(n), E = Eigen::VectorXd::Ones(m);
  double c = 1.0;
  for (int pass = 0; pass < s.scaling; ++pass) {
    Eigen::VectorXd dn(n), en(m);
    for (Eigen::Index j = 0; j < n; ++j) {
      double norm = Hs.col(j).cwiseAbs().maxCoeff();
      if (m > 0) norm = std::max(norm, As.col(j).cwiseAbs().maxCoeff());
      dn[j] = 1.0 / std::sqrt(limited(norm));
    }
    for (Eigen::Index i = 0; i < m; ++i)
      en[i] = 1.0 / std::sqrt(limited(As.row(i).cwiseAbs().maxCoeff()));
    Hs = dn.asDiagonal() * Hs * dn.asDiagonal();
    As = en.asDiagonal() * As * dn.asDiagonal();
    D = D.cwiseProduct(dn);
    E = E.cwiseProduct(en);
    double mean = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) mean += Hs.col(j).cwiseAbs().maxCoeff();
    const double ct = 1.0 / limited(mean / static_cast<double>(n));
    Hs *= ct;
    c *= ct;
  }
  D_.assign(D.data(), D.data() + n);
  E_.assign(E.data(), E.data() + m);
  c_ = c;
  As_ = columns_of(As);

  Eigen::MatrixXd K = Hs + s.sigma * Eigen::MatrixXd::Identity(n, n);
  if (m > 0) K += s.rho * As.transpose() * As;
  const Eigen::MatrixXd Kinv = K.llt().solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd Hinv = Hs.llt().solve(Eigen::MatrixXd::Identity(n, n));
  Hinv_ = columns_of(Hinv);
  Mk_ = columns_of(Kinv);
  Ms_ = columns_of(s.sigma * Kinv);
  Ma_ = m > 0 ? columns_of(Kinv * As.transpose()) : std::vector<double>();
}

void QpWarm::reset() {
  std::fill(x.begin(), x.end(), 0.0);
  std::fill(z.begin(), z.end(), 0.0);
  std::fill(y.begin(), y.end(), 0.0);
}

// One solve, V's lanes at a time in the products (solve() picks V for the CPU).
template <class V>
[[gnu::always_inline]] inline void solve_with(const QpMatrices& q, QpWarm& w, const double* f,
                                              const double* l, const double* h, double* u,
                                              double* y_out) {
  const int n = q.n_, m = q.m_;
  const Settings& s = q.settings_;
  const double* As = q.As_.data();
  double* x = w.x.data();
  double* z = w.z.data();
  double* y = w.y.data();
  double* g = w.g_.data();
  double* xt = w.xt_.data();
  double* zw = w.w_.data();
  double* zt = w.zt_.data();
  const double* E = q.E_.data();

  // g = scaled f (c D f), kept in g until it is consumed.
  for (int i = 0; i < n; ++i) g[i] = q.c_ * q.D_[i] * f[i];

  if (s.unconstrained_check) {
    // xt = -H_s^-1 g, zw = A_s xt, each sum from 0.0 in index order; feasible when every
    // row lies within its scaled sides E_k l_k, E_k h_k (an infinite side stays infinite).
    std::fill(xt, xt + QpMatrices::padded(n), 0.0);
    add_product<V>(q.Hinv_.data(), n, n, g, xt);
    for (int i = 0; i < n; ++i) xt[i] = -xt[i];
    std::fill(zw, zw + QpMatrices::padded(m), 0.0);
    add_product<V>(As, m, n, xt, zw);
    bool feasible = true;
    for (int k = 0; k < m; ++k)
      if (!(zw[k] >= E[k] * l[k] && zw[k] <= E[k] * h[k])) feasible = false;
    if (feasible) {
      for (int i = 0; i < n; ++i) {
        x[i] = xt[i];
        u[i] = q.D_[i] * xt[i];
      }
      for (int k = 0; k < m; ++k) {
        z[k] = zw[k];
        y[k] = 0.0;
        if (y_out) y_out[k] = 0.0;
      }
      return;
    }
  }

  // g = -K^-1 f_s, once per solve.
  std::fill(xt, xt + QpMatrices::padded(n), 0.0);
  add_product<V>(q.Mk_.data(), n, n, g, xt);
  for (int i = 0; i < n; ++i) g[i] = -xt[i];

  const double rho = s.rho, a = s.alpha, b = 1.0 - s.alpha;
  for (int it = 0; it < s.iterations; ++it) {
    // x~ = K^-1 (sigma x - f_s + A_s^T (rho z - y)): from g[i], the Ms terms, then Ma's.
    for (int k = 0; k < m; ++k) zw[k] = rho * z[k] - y[k];
    for (int i = 0; i < n; ++i) xt[i] = g[i];
    add_product<V>(q.Ms_.data(), n, n, x, xt);
    add_product<V>(q.Ma_.data(), n, m, zw, xt);
    // z~ = A_s x~, relaxed; z = the projection onto [l_s, h_s]; y the dual ascent.
    std::fill(zt, zt + QpMatrices::padded(m), 0.0);
    add_product<V>(As, m, n, xt, zt);
    for (int k = 0; k < m; ++k) {
      const double zr = a * zt[k] + b * z[k];
      const double zn = std::min(std::max(zr + y[k] / rho, E[k] * l[k]), E[k] * h[k]);
      y[k] += rho * (zr - zn);
      z[k] = zn;
    }
    for (int i = 0; i < n; ++i) x[i] = a * xt[i] + b * x[i];
  }
  for (int i = 0; i < n; ++i) u[i] = q.D_[i] * x[i];
  if (y_out)
    for (int k = 0; k < m; ++k) y_out[k] = E[k] * y[k] / q.c_;
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void solve_avx2(const QpMatrices& q, QpWarm& w, const double* f,
                                                const double* l, const double* h, double* u,
                                                double* y) {
  solve_with<V4>(q, w, f, l, h, u, y);
}
#endif

// The same operations in the same order with either vector width, so the same doubles.
void solve(const QpMatrices& q, QpWarm& w, const double* f, const double* l, const double* h,
           double* u, double* y) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return solve_avx2(q, w, f, l, h, u, y);
#endif
  solve_with<V2>(q, w, f, l, h, u, y);
}

void solve_narrow(const QpMatrices& q, QpWarm& w, const double* f, const double* l,
                  const double* h, double* u, double* y) {
  solve_with<V2>(q, w, f, l, h, u, y);
}

}  // namespace quadbench::qp
