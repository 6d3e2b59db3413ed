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

DrydenGust::DrydenGust(const Eigen::Vector3d& sigma, const Eigen::Vector3d& length_scale,
                       double dt, std::uint64_t seed)
    : sigma_(sigma), length_(length_scale), dt_(dt), noise_(seed) {
  if (!((sigma.array() >= 0.0).all() && (length_scale.array() > 0.0).all() && dt > 0.0))
    throw std::invalid_argument("gust: needs intensities >= 0, length scales and dt > 0");
  // Stationary start: u ~ N(0, 1); (y1, y2) ~ N(0, [[1, 1/2], [1/2, 1/2]]).
  Eigen::Matrix2d p;
  p << 1.0, 0.5, 0.5, 0.5;
  const Eigen::Matrix2d lp = p.llt().matrixL();
  u_ = noise_.normal();
  // The two draws are named so that their order is fixed: as constructor arguments it is
  // the compiler's choice (GCC takes them right to left on x86-64, left to right on
  // AArch64), and the platforms flew different gusts. The order is x86-64 GCC's.
  for (auto& y : y_) {
    const double second = noise_.normal();
    const double first = noise_.normal();
    y = lp * Eigen::Vector2d(first, second);
  }
}

void DrydenGust::set_airspeed(double airspeed) {
  airspeed_ = airspeed;
  const double tau_u = length_[0] / airspeed;
  phi_u_ = std::exp(-dt_ / tau_u);
  q_u_ = std::sqrt(-std::expm1(-2.0 * dt_ / tau_u));  // unit stationary variance
  for (int i = 0; i < 2; ++i) {
    const double tau = length_[i + 1] / airspeed;
    const double e = std::exp(-dt_ / tau);
    f_[i] << e, 0.0, e * dt_ / tau, e;
    double i0, i1, i2;
    exp_moments(2.0 / tau, dt_, i0, i1, i2);
    const double t2 = tau * tau;
    Eigen::Matrix2d q;  // the covariance of z's step noise, times 2 tau for y
    q << i0 / t2, i1 / (t2 * tau), i1 / (t2 * tau), i2 / (t2 * t2);
    c_[i] = (2.0 * tau * q).llt().matrixL();
  }
}

Eigen::Vector3d DrydenGust::sample(double airspeed) {
  if (!(airspeed > 0.0 && std::isfinite(airspeed)))
    throw std::invalid_argument("gust: the airspeed must be finite and > 0");
  if (airspeed != airspeed_) set_airspeed(airspeed);
  const double k = 1.0 / std::sqrt(2.0);
  Eigen::Vector3d g;
  g[0] = sigma_[0] * u_;
  for (int i = 0; i < 2; ++i)
    g[i + 1] = sigma_[i + 1] * k * (kSqrt3 * y_[i][0] + (1.0 - kSqrt3) * y_[i][1]);
  u_ = phi_u_ * u_ + q_u_ * noise_.normal();
  for (int i = 0; i < 2; ++i) {  // the draws' order fixed, as in the constructor
    const double second = noise_.normal();
    const double first = noise_.normal();
    y_[i] = f_[i] * y_[i] + c_[i] * Eigen::Vector2d(first, second);
  }
  return g;
}

}  // namespace quadbench
