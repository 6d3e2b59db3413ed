#include "control/qp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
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

// Row-major copy of a dense matrix.
std::vector<double> rows_of(const Eigen::MatrixXd& M) {
  std::vector<double> v(static_cast<std::size_t>(M.rows() * M.cols()));
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) v[i * M.cols() + j] = M(i, j);
  return v;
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
  As_ = rows_of(As);

  Eigen::MatrixXd K = Hs + s.sigma * Eigen::MatrixXd::Identity(n, n);
  if (m > 0) K += s.rho * As.transpose() * As;
  const Eigen::MatrixXd Kinv = K.llt().solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::MatrixXd Hinv = Hs.llt().solve(Eigen::MatrixXd::Identity(n, n));
  Hinv_ = rows_of(Hinv);
  Mk_ = rows_of(Kinv);
  Ms_ = rows_of(s.sigma * Kinv);
  Ma_ = m > 0 ? rows_of(Kinv * As.transpose()) : std::vector<double>();
}

void QpWarm::reset() {
  std::fill(x.begin(), x.end(), 0.0);
  std::fill(z.begin(), z.end(), 0.0);
  std::fill(y.begin(), y.end(), 0.0);
}

void solve(const QpMatrices& q, QpWarm& w, const double* f, const double* l, const double* h,
           double* u, double* y_out) {
  const int n = q.n_, m = q.m_;
  const Settings& s = q.settings_;
  const double* As = q.As_.data();
  double* x = w.x.data();
  double* z = w.z.data();
  double* y = w.y.data();
  double* g = w.g_.data();
  double* xt = w.xt_.data();
  double* zw = w.w_.data();
  // The scaled sides are formed on the fly: E_k l_k (an infinite side stays infinite).
  auto lo = [&](int k) { return q.E_[k] * l[k]; };
  auto hi = [&](int k) { return q.E_[k] * h[k]; };

  // g = scaled f (c D f), kept in g until it is consumed.
  for (int i = 0; i < n; ++i) g[i] = q.c_ * q.D_[i] * f[i];

  if (s.unconstrained_check) {
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) sum += q.Hinv_[i * n + j] * g[j];
      xt[i] = -sum;
    }
    bool feasible = true;
    for (int k = 0; k < m; ++k) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) sum += As[k * n + j] * xt[j];
      zw[k] = sum;
      if (!(sum >= lo(k) && sum <= hi(k))) feasible = false;
    }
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

  // -K^-1 f_s, once per solve (into xt, then back to g).
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j) sum += q.Mk_[i * n + j] * g[j];
    xt[i] = -sum;
  }
  for (int i = 0; i < n; ++i) g[i] = xt[i];

  const double rho = s.rho, a = s.alpha, b = 1.0 - s.alpha;
  for (int it = 0; it < s.iterations; ++it) {
    // x~ = K^-1 (sigma x - f_s + A_s^T (rho z - y))
    for (int k = 0; k < m; ++k) zw[k] = rho * z[k] - y[k];
    for (int i = 0; i < n; ++i) {
      double sum = g[i];
      for (int j = 0; j < n; ++j) sum += q.Ms_[i * n + j] * x[j];
      for (int k = 0; k < m; ++k) sum += q.Ma_[i * m + k] * zw[k];
      xt[i] = sum;
    }
    // z~ = A_s x~, relaxed; z = the projection onto [l_s, h_s]; y the dual ascent.
    for (int k = 0; k < m; ++k) {
      double zt = 0.0;
      for (int j = 0; j < n; ++j) zt += As[k * n + j] * xt[j];
      const double zr = a * zt + b * z[k];
      const double zn = std::min(std::max(zr + y[k] / rho, lo(k)), hi(k));
      y[k] += rho * (zr - zn);
      z[k] = zn;
    }
    for (int i = 0; i < n; ++i) x[i] = a * xt[i] + b * x[i];
  }
  for (int i = 0; i < n; ++i) u[i] = q.D_[i] * x[i];
  if (y_out)
    for (int k = 0; k < m; ++k) y_out[k] = q.E_[k] * y[k] / q.c_;
}

}  // namespace quadbench::qp
