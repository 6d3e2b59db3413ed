#include "sim/paths.hpp"

#include <algorithm>
#include <cmath>

namespace quadbench {

namespace {

ReferenceSample at_height(double x, double y, double dx, double dy, double ddx, double ddy,
                          double h) {
  ReferenceSample ref;
  ref.pos = {x, y, h};
  ref.vel = {dx, dy, 0.0};
  ref.acc = {ddx, ddy, 0.0};
  return ref;
}

// Clamped cubic spline (first derivative zero at both ends) through (t_i, y_i):
// the knots' second derivatives M_i from the tridiagonal system
//   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),
// d_i = (y_{i+1} - y_i) / h_i, with the end rows 2 h_0 M_0 + h_0 M_1 = 6 d_0 and
// h_{n-2} M_{n-2} + 2 h_{n-2} M_{n-1} = -6 d_{n-2}; solved by the Thomas algorithm
// (the matrix is strictly diagonally dominant, so no pivoting is needed).
std::vector<double> clamped_second_derivatives(const std::vector<double>& t,
                                               const std::vector<double>& y) {
  const std::size_t n = t.size();
  std::vector<double> h(n - 1), d(n - 1);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    h[i] = t[i + 1] - t[i];
    d[i] = (y[i + 1] - y[i]) / h[i];
  }
  std::vector<double> lower(n, 0.0), diag(n), upper(n, 0.0), rhs(n);
  diag[0] = 2.0 * h[0];
  upper[0] = h[0];
  rhs[0] = 6.0 * d[0];
  for (std::size_t i = 1; i + 1 < n; ++i) {
    lower[i] = h[i - 1];
    diag[i] = 2.0 * (h[i - 1] + h[i]);
    upper[i] = h[i];
    rhs[i] = 6.0 * (d[i] - d[i - 1]);
  }
  lower[n - 1] = h[n - 2];
  diag[n - 1] = 2.0 * h[n - 2];
  rhs[n - 1] = -6.0 * d[n - 2];
  for (std::size_t i = 1; i < n; ++i) {
    const double w = lower[i] / diag[i - 1];
    diag[i] -= w * upper[i - 1];
    rhs[i] -= w * rhs[i - 1];
  }
  std::vector<double> m(n);
  m[n - 1] = rhs[n - 1] / diag[n - 1];
  for (std::size_t i = n - 1; i-- > 0;) m[i] = (rhs[i] - upper[i] * m[i + 1]) / diag[i];
  return m;
}

}  // namespace

ReferenceSample CircleReference::at(double t) const {
  const double c = std::cos(w_ * t), s = std::sin(w_ * t);
  return at_height(r_ * c, r_ * s, -r_ * w_ * s, r_ * w_ * c, -r_ * w_ * w_ * c,
                   -r_ * w_ * w_ * s, h_);
}

ReferenceSample LemniscateReference::at(double t) const {
  const double s1 = std::sin(w_ * t), c1 = std::cos(w_ * t);
  const double s2 = std::sin(2.0 * w_ * t), c2 = std::cos(2.0 * w_ * t);
  return at_height(a_ * s1, 0.5 * a_ * s2, a_ * w_ * c1, a_ * w_ * c2, -a_ * w_ * w_ * s1,
                   -2.0 * a_ * w_ * w_ * s2, h_);
}

ReferenceSample RampedReference::at(double t) const {
  if (t >= T_) return inner_->at(t - 0.5 * T_);
  const double tau = t / T_, tau2 = tau * tau, tau3 = tau2 * tau;
  const double s = T_ * tau2 * tau2 * (2.5 - 3.0 * tau + tau2);  // the warped time
  const double ds = tau3 * (10.0 - 15.0 * tau + 6.0 * tau2);      // s'
  const double dds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / T_; // s'' = 30 tau^2 (1-tau)^2 / T
  const ReferenceSample p = inner_->at(s);
  ReferenceSample ref;
  ref.pos = p.pos;
  ref.vel = p.vel * ds;
  ref.acc = p.acc * (ds * ds) + p.vel * dds;
  ref.psi = p.psi;
  ref.dpsi = p.dpsi * ds;
  ref.ddpsi = p.ddpsi * (ds * ds) + p.dpsi * dds;
  return ref;
}

ReferenceSample StepReference::at(double t) const {
  const SetPoint* sp = &start_;
  for (const SetPoint& s : steps_)
    if (t >= s.t) sp = &s;
  ReferenceSample ref;
  ref.pos = sp->pos;
  ref.vel.setZero();
  ref.acc.setZero();
  ref.psi = sp->psi;
  return ref;
}

WaypointReference::WaypointReference(const std::vector<std::array<double, 5>>& rows) {
  for (const auto& r : rows) {
    t_.push_back(r[0]);
    for (int c = 0; c < 4; ++c) y_[c].push_back(r[c + 1]);
  }
  for (int c = 0; c < 4; ++c) m_[c] = clamped_second_derivatives(t_, y_[c]);
}

ReferenceSample WaypointReference::at(double t) const {
  std::array<double, 4> v{}, dv{}, ddv{};
  const std::size_t n = t_.size();
  if (t <= t_.front() || t >= t_.back()) {
    const std::size_t i = t <= t_.front() ? 0 : n - 1;
    for (int c = 0; c < 4; ++c) v[c] = y_[c][i];
  } else {
    // The interval [t_i, t_{i+1}) holding t.
    const std::size_t i = static_cast<std::size_t>(
        std::upper_bound(t_.begin(), t_.end(), t) - t_.begin() - 1);
    const double h = t_[i + 1] - t_[i];
    const double a = (t_[i + 1] - t) / h, b = (t - t_[i]) / h;
    for (int c = 0; c < 4; ++c) {
      const double y0 = y_[c][i], y1 = y_[c][i + 1], m0 = m_[c][i], m1 = m_[c][i + 1];
      v[c] = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
      dv[c] = (y1 - y0) / h - (3.0 * a * a - 1.0) * h / 6.0 * m0 +
              (3.0 * b * b - 1.0) * h / 6.0 * m1;
      ddv[c] = a * m0 + b * m1;
    }
  }
  ReferenceSample ref;
  ref.pos = {v[0], v[1], v[2]};
  ref.vel = {dv[0], dv[1], dv[2]};
  ref.acc = {ddv[0], ddv[1], ddv[2]};
  ref.psi = v[3];
  ref.dpsi = dv[3];
  ref.ddpsi = ddv[3];
  return ref;
}

}  // namespace quadbench
