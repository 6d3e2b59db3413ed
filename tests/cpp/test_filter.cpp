// The filtered differentiator N s / (s + N) and indi's Butterworth low-pass against their
// analytic responses.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "control/filter.hpp"

namespace quadbench {
namespace {

// Response to a unit step applied at sample 1 (sample 0 starts the filter at rest).
std::vector<double> step_response(double N, double dt, int n) {
  FilteredDerivative d(N, dt);
  std::vector<double> y;
  for (int k = 0; k <= n; ++k) y.push_back(d.update(k == 0 ? 0.0 : 1.0));
  return y;
}

// max over samples of |y_k - N exp(-N (t_k - t_step))| relative to N.
double step_error(double N, double dt) {
  const int n = static_cast<int>(std::lround(5.0 / (N * dt)));
  const std::vector<double> y = step_response(N, dt, n);
  double worst = 0.0;
  for (int k = 1; k <= n; ++k)
    worst = std::max(worst, std::abs(y[k] - N * std::exp(-N * (k - 1) * dt)) / N);
  return worst;
}

TEST(Filter, StepResponseMatchesNExpMinusNt) {
  for (double N : {10.0, 50.0, 100.0}) {
    // At the engine's step the sampled response is within ~N dt / 2 of the analytic one ...
    EXPECT_LT(step_error(N, 1e-3), 0.6 * N * 1e-3) << "N = " << N;
    // ... and converges to it as dt shrinks (first order at the step's first sample).
    const double e1 = step_error(N, 1e-3), e2 = step_error(N, 5e-4);
    EXPECT_GT(e1 / e2, 1.8) << "N = " << N;
  }
}

TEST(Filter, StepResponseAreaEqualsStepHeight) {
  // The integral of the derivative of a unit step is 1.
  const double N = 100.0, dt = 1e-3;
  const std::vector<double> y = step_response(N, dt, 5000);
  double area = 0.0;
  for (double v : y) area += v * dt;
  EXPECT_NEAR(area, 1.0, 1e-12);
}

TEST(Filter, StartsAtRestWithoutDerivativeKick) {
  FilteredDerivative d(100.0, 1e-3);
  EXPECT_EQ(d.update(5.0), 0.0);  // a non-zero first sample is not a step
  EXPECT_EQ(d.update(5.0), 0.0);
}

TEST(Filter, RampSlopeIsExactInSteadyState) {
  for (double N : {10.0, 100.0}) {
    FilteredDerivative d(N, 1e-3);
    double y = 0.0;
    for (int k = 0; k < 5000; ++k) y = d.update(3.0 * k * 1e-3);
    EXPECT_NEAR(y, 3.0, 1e-9) << "N = " << N;
  }
}

TEST(Filter, SineGainMatchesFrequencyResponse) {
  // |H(jw)| = N w / sqrt(N^2 + w^2) for the derivative of sin(w t).
  const double N = 50.0, w = 10.0, dt = 1e-3;
  FilteredDerivative d(N, dt);
  double peak = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double y = d.update(std::sin(w * k * dt));
    if (k > 10000) peak = std::max(peak, std::abs(y));
  }
  EXPECT_NEAR(peak, N * w / std::sqrt(N * N + w * w), 2e-3 * w);
}

// The Butterworth low-pass N^2 / (s^2 + sqrt(2) N s + N^2): unit step response
// 1 - e^(-N t / sqrt 2) (cos(N t / sqrt 2) + sin(N t / sqrt 2)).
TEST(LowPass2, StepResponseMatchesTheAnalyticOne) {
  for (double N : {10.0, 50.0, 100.0}) {
    const double dt = 1e-3, a = N / std::sqrt(2.0);
    LowPass2 f(N, dt);
    EXPECT_EQ(f.update(0.0), 0.0);  // starts at rest at its first sample
    double worst = 0.0, y = 0.0;
    // The step at sample 1; Tustin reads the held step as its mean over the first
    // step, so the discrete response trails the analytic one by dt / 2.
    for (int k = 1; k <= static_cast<int>(20.0 / (N * dt)); ++k) {
      y = f.update(1.0);
      const double t = (k - 0.5) * dt;
      const double truth = 1.0 - std::exp(-a * t) * (std::cos(a * t) + std::sin(a * t));
      worst = std::max(worst, std::abs(y - truth));
    }
    EXPECT_LT(worst, 0.05 * N * dt) << "N = " << N;  // 0.5 % at N = 100
    EXPECT_NEAR(y, 1.0, 1e-3) << "N = " << N;
  }
}

TEST(LowPass2, ConstantFirstSamplePassesUnchangedAndSineGainIsButterworths) {
  LowPass2 c(50.0, 1e-3);
  for (int k = 0; k < 100; ++k) EXPECT_NEAR(c.update(2.5), 2.5, 1e-12);
  // |H(jw)| = 1 / sqrt(1 + (w/N)^4); at the corner, 1/sqrt(2) (-3 dB).
  const double N = 50.0, dt = 1e-3;
  for (double w : {10.0, 50.0, 200.0}) {
    LowPass2 f(N, dt);
    double peak = 0.0;
    for (int k = 0; k < 20000; ++k) {
      const double y = f.update(std::sin(w * k * dt));
      if (k > 10000) peak = std::max(peak, std::abs(y));
    }
    EXPECT_NEAR(peak, 1.0 / std::sqrt(1.0 + std::pow(w / N, 4)), 3e-3) << "w = " << w;
  }
}

}  // namespace
}  // namespace quadbench
