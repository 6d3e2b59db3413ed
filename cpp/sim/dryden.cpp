#include "sim/dryden.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>

namespace quadbench {

namespace {

constexpr double kSqrt3 = 1.7320508075688772;

// sum_{k>=k0} (-1)^k c(k) x^k / k! for small x, where the closed forms cancel badly.
template <class C>
double series(double x, int k0, C coeff) {
  double term = 1.0;  // x^k / k!
  for (int k = 1; k <= k0; ++k) term *= x / k;
  double sum = 0.0;
  for (int k = k0; k < k0 + 30; ++k) {
    sum += ((k % 2) ? -1.0 : 1.0) * coeff(k) * term;
    term *= x / (k + 1);
  }
  return sum;
}

// I_n = int_0^dt s^n exp(-beta s) ds for n = 0, 1, 2, with x = beta dt.
void exp_moments(double beta, double dt, double& i0, double& i1, double& i2) {
  const double x = beta * dt;
  i0 = -std::expm1(-x) / beta;
  double a, b;  // a = 1 - e^-x (1 + x), b = 2 - e^-x (2 + 2x + x^2)
  if (x < 0.5) {
    a = series(x, 2, [](int k) { return k - 1.0; });
    b = -series(x, 3, [](int k) { return (k - 1.0) * (k - 2.0); });
  } else {
    a = 1.0 - std::exp(-x) * (1.0 + x);
    b = 2.0 - std::exp(-x) * (2.0 + 2.0 * x + x * x);
  }
  i1 = a / (beta * beta);
  i2 = b / (beta * beta * beta);
}

}  // namespace

DrydenGust::DrydenGust(double sigma, double length_scale, double airspeed, double dt,
                       std::uint64_t seed)
    : sigma_(sigma), tau_(length_scale / airspeed), noise_(seed) {
  if (!(sigma >= 0.0 && length_scale > 0.0 && airspeed > 0.0 && dt > 0.0))
    throw std::invalid_argument("gust: needs intensity >= 0, length scale, airspeed and dt > 0");
  const double e = std::exp(-dt / tau_);
  phi_u_ = e;
  q_u_ = std::sqrt(-std::expm1(-2.0 * dt / tau_));  // unit stationary variance
  f_ << e, 0.0, e * dt / tau_, e;
  double i0, i1, i2;
  exp_moments(2.0 / tau_, dt, i0, i1, i2);
  const double t2 = tau_ * tau_;
  Eigen::Matrix2d q;
  q << i0 / t2, i1 / (t2 * tau_), i1 / (t2 * tau_), i2 / (t2 * t2);
  c_ = q.llt().matrixL();
  // Stationary start: x ~ N(0, 1) for the longitudinal state; for the cascade, the
  // stationary covariance of (z1, z2) is [[1, 1/2], [1/2, 1/2]] / (2 tau).
  Eigen::Matrix2d p;
  p << 1.0, 0.5, 0.5, 0.5;
  p /= 2.0 * tau_;
  const Eigen::Matrix2d lp = p.llt().matrixL();
  u_ = noise_.normal();
  // The two draws are named so that their order is fixed: as constructor arguments it is
  // the compiler's choice (GCC takes them right to left on x86-64, left to right on
  // AArch64), and the platforms flew different gusts. The order is x86-64 GCC's, which
  // every committed result was made with.
  for (auto& z : z_) {
    const double second = noise_.normal();
    const double first = noise_.normal();
    z = lp * Eigen::Vector2d(first, second);
  }
}

Eigen::Vector3d DrydenGust::sample() {
  const double k = sigma_ * std::sqrt(tau_);
  Eigen::Vector3d g;
  g[0] = sigma_ * u_;
  for (int i = 0; i < 2; ++i) g[i + 1] = k * (kSqrt3 * z_[i][0] + (1.0 - kSqrt3) * z_[i][1]);
  u_ = phi_u_ * u_ + q_u_ * noise_.normal();
  for (auto& z : z_) {  // the draws' order fixed, as in the constructor
    const double second = noise_.normal();
    const double first = noise_.normal();
    z = f_ * z + c_ * Eigen::Vector2d(first, second);
  }
  return g;
}

}  // namespace quadbench
