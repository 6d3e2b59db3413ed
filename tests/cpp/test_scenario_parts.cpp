// The scenario features' building blocks against independent truths: trajectory
// derivatives against finite differences, waypoints passed exactly, the Dryden
// gusts' variance and autocorrelation, the sensors' noise, bias, delay and hold.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "sim/disturbances.hpp"
#include "sim/dryden.hpp"
#include "sim/paths.hpp"
#include "sim/random.hpp"
#include "sim/sensors.hpp"
#include "sim/trajectory.hpp"

namespace quadbench {
namespace {

// Central differences of pos/vel/psi against the analytic vel/acc/dpsi/ddpsi.
void expect_consistent_derivatives(const Reference& ref, double t0, double t1) {
  const double h = 1e-5;
  for (double t = t0; t <= t1; t += (t1 - t0) / 37.0) {
    const ReferenceSample a = ref.at(t), lo = ref.at(t - h), hi = ref.at(t + h);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(a.vel[i], (hi.pos[i] - lo.pos[i]) / (2 * h), 1e-6) << "t " << t << " axis " << i;
      EXPECT_NEAR(a.acc[i], (hi.vel[i] - lo.vel[i]) / (2 * h), 1e-6) << "t " << t << " axis " << i;
    }
    EXPECT_NEAR(a.dpsi, (hi.psi - lo.psi) / (2 * h), 1e-6) << "t " << t;
    EXPECT_NEAR(a.ddpsi, (hi.dpsi - lo.dpsi) / (2 * h), 1e-6) << "t " << t;
  }
}

TEST(Paths, CircleAndFigureEightDerivativesMatchFiniteDifferences) {
  expect_consistent_derivatives(CircleReference(2.0, 0.5, 1.0), 0.0, 20.0);
  expect_consistent_derivatives(LemniscateReference(3.0, 0.4, 1.5), 0.0, 20.0);
  const ReferenceSample c = CircleReference(2.0, 0.5, 1.0).at(0.0);
  EXPECT_DOUBLE_EQ(c.pos[0], 2.0);
  EXPECT_DOUBLE_EQ(c.pos[2], 1.0);
  // The figure eight crosses itself at the origin every half period.
  const ReferenceSample l = LemniscateReference(3.0, 0.4, 1.5).at(3.141592653589793 / 0.4);
  EXPECT_NEAR(l.pos[0], 0.0, 1e-12);
  EXPECT_NEAR(l.pos[1], 0.0, 1e-12);
}

// The smootherstep ramp against its definition: s(t) = T (2.5 tau^4 - 3 tau^5 + tau^6),
// s' = 10 tau^3 - 15 tau^4 + 6 tau^5, finite differences of the warped samples, rest at 0
// and the unramped reference at t - T / 2 from T on, exactly.
TEST(Paths, RampedReferenceStartsAtRestAndJoinsTheUnrampedOneAtT) {
  const double T = 3.0;
  const std::vector<std::shared_ptr<const Reference>> inners = {
      std::make_shared<CircleReference>(5.0, 0.4, 1.0),
      std::make_shared<LemniscateReference>(5.0, 0.5, 1.5),
      std::make_shared<SpiralReference>(),
      // a yawing reference for psi's chain rule
      std::make_shared<WaypointReference>(std::vector<std::array<double, 5>>{
          {0.0, 0, 0, 1, 0}, {2.0, 2, 1, 1.5, 0.8}, {4.0, 3, -1, 2, -0.4}, {9.0, 0, 0, 1, 0.2}})};
  for (const auto& inner : inners) {
    const RampedReference ramped(inner, T);
    expect_consistent_derivatives(ramped, 0.0, 8.0);
    expect_consistent_derivatives(ramped, T - 0.02, T + 0.02);  // across the joint
    const ReferenceSample r0 = ramped.at(0.0), p0 = inner->at(0.0);
    EXPECT_EQ(r0.pos, p0.pos);
    EXPECT_EQ(r0.psi, p0.psi);
    EXPECT_TRUE(r0.vel.isZero(0.0) && r0.acc.isZero(0.0));
    EXPECT_EQ(r0.dpsi, 0.0);
    EXPECT_EQ(r0.ddpsi, 0.0);
    // Half-way: tau = 0.5, s = 0.078125 T, s' = 0.5, s'' = 1.875 / T.
    const ReferenceSample h = ramped.at(0.5 * T), q = inner->at(0.078125 * T);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(h.pos[i], q.pos[i], 1e-12);
      EXPECT_NEAR(h.vel[i], 0.5 * q.vel[i], 1e-12);
      EXPECT_NEAR(h.acc[i], 0.25 * q.acc[i] + 1.875 / T * q.vel[i], 1e-12);
    }
    // The acceleration is continuous at T and the samples from T on are the unramped ones.
    EXPECT_TRUE(ramped.at(T - 1e-9).acc.isApprox(ramped.at(T).acc, 1e-6));
    for (double t : {T, T + 1e-9, 3.7, 10.0, 123.456}) {
      const ReferenceSample a = ramped.at(t), b = inner->at(t - 0.5 * T);
      EXPECT_EQ(a.pos, b.pos) << t;
      EXPECT_EQ(a.vel, b.vel) << t;
      EXPECT_EQ(a.acc, b.acc) << t;
      EXPECT_EQ(a.psi, b.psi) << t;
      EXPECT_EQ(a.dpsi, b.dpsi) << t;
      EXPECT_EQ(a.ddpsi, b.ddpsi) << t;
    }
  }
  // The circle's speed is r w s'(t): 0, rising monotonically, r w from T on.
  const RampedReference circle(std::make_shared<CircleReference>(5.0, 0.4, 1.0), T);
  double last = 0.0;
  for (double t = 0.01; t < T; t += 0.01) {
    const double v = circle.at(t).vel.norm(), tau = t / T;
    EXPECT_NEAR(v, 2.0 * tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau), 1e-12);
    EXPECT_GT(v, last);
    last = v;
  }
  EXPECT_NEAR(circle.at(T + 1.0).vel.norm(), 2.0, 1e-12);
}

TEST(Paths, StepsHoldEachSetPointFromItsTime) {
  StepReference ref({0.0, {0, 0, 1}, 0.0}, {{2.0, {1, 0, 1}, 0.0}, {5.0, {1, 2, 3}, 0.5}});
  EXPECT_EQ(ref.at(1.999).pos, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(ref.at(2.0).pos, Eigen::Vector3d(1, 0, 1));
  EXPECT_EQ(ref.at(7.0).pos, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(ref.at(7.0).psi, 0.5);
  EXPECT_TRUE(ref.at(3.0).vel.isZero(0.0) && ref.at(3.0).acc.isZero(0.0));
}

TEST(Paths, WaypointSplinePassesEveryWaypointWithContinuousDerivatives) {
  const std::vector<std::array<double, 5>> rows = {
      {0.0, 0, 0, 1, 0}, {2.0, 2, 1, 1.5, 0.3}, {3.5, 3, -1, 2, 0.1}, {6.0, 0, 0, 1, -0.2}};
  WaypointReference ref(rows);
  for (const auto& r : rows) {
    const ReferenceSample s = ref.at(r[0]);
    EXPECT_NEAR(s.pos[0], r[1], 1e-12);
    EXPECT_NEAR(s.pos[1], r[2], 1e-12);
    EXPECT_NEAR(s.pos[2], r[3], 1e-12);
    EXPECT_NEAR(s.psi, r[4], 1e-12);
  }
  expect_consistent_derivatives(ref, 0.01, 5.99);
  // Clamped: at rest at both ends; C2: the acceleration is continuous at an inner knot.
  EXPECT_NEAR(ref.at(0.0).vel.norm(), 0.0, 1e-12);
  EXPECT_NEAR(ref.at(6.0 - 1e-12).vel.norm(), 0.0, 1e-9);
  EXPECT_NEAR((ref.at(2.0 - 1e-9).acc - ref.at(2.0 + 1e-9).acc).norm(), 0.0, 1e-6);
  // A straight line through equally spaced collinear points stays straight.
  WaypointReference line({{0, 0, 0, 0, 0}, {1, 1, 0, 0, 0}, {2, 2, 0, 0, 0}});
  EXPECT_NEAR(line.at(1.0).pos[0], 1.0, 1e-12);
}

TEST(Random, StreamsAreSeededAndIndependentOfEachOther) {
  Stream a(7), b(7), c(stream_seed(7, 1));
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.normal(), b.normal());
  EXPECT_NE(Stream(stream_seed(7, 1)).uniform(), Stream(stream_seed(7, 2)).uniform());
  EXPECT_NE(Stream(stream_seed(7, 1)).uniform(), Stream(stream_seed(8, 1)).uniform());
  // Box-Muller normals: mean 0, variance 1 within 5 standard errors over 200k draws.
  const int n = 200000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = c.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
}

// Sample autocorrelation of component c of a long gust record at a lag (steps).
double autocorrelation(const std::vector<Eigen::Vector3d>& g, int c, long lag) {
  double s = 0;
  for (std::size_t i = 0; i + lag < g.size(); ++i) s += g[i][c] * g[i + lag][c];
  return s / static_cast<double>(g.size() - lag);
}

// The Dryden autocorrelation (the Fourier pair of its spectrum) at airspeed V: tau = L / V.
void expect_dryden_form(double V) {
  const double sigma = 1.5, L = 10.0, dt = 0.01;
  const double tau = L / V;
  DrydenGust gust(Eigen::Vector3d::Constant(sigma), Eigen::Vector3d::Constant(L), dt, 42);
  std::vector<Eigen::Vector3d> g(2000000);  // 20,000 s: about 20,000 tau at 10 m/s
  for (auto& v : g) v = gust.sample(V);
  // Standard error of a correlated variance estimate ~ sigma^2 sqrt(2 tau / T): ~1 %.
  const double tol = 5.0 * sigma * sigma * std::sqrt(2.0 * tau / (g.size() * dt));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(autocorrelation(g, c, 0), sigma * sigma, tol) << c;
  for (double lag_t : {0.25, 1.0, 2.0}) {
    const long lag = std::lround(lag_t / dt);
    const double ru = sigma * sigma * std::exp(-lag_t / tau);
    const double rv = sigma * sigma * std::exp(-lag_t / tau) * (1.0 - lag_t / (2.0 * tau));
    EXPECT_NEAR(autocorrelation(g, 0, lag), ru, tol) << "u, lag " << lag_t;
    EXPECT_NEAR(autocorrelation(g, 1, lag), rv, tol) << "v, lag " << lag_t;
    EXPECT_NEAR(autocorrelation(g, 2, lag), rv, tol) << "w, lag " << lag_t;
  }
}

TEST(Dryden, VarianceAndAutocorrelationMatchTheDrydenFormAtTwoAirspeeds) {
  expect_dryden_form(10.0);  // tau = 1 s
  expect_dryden_form(20.0);  // tau = 0.5 s: the same field carried past twice as fast
}

TEST(Dryden, AChangingAirspeedKeepsTheVarianceOfEachAxis) {
  const Eigen::Vector3d sigma(2.0, 1.0, 0.5);
  DrydenGust gust(sigma, Eigen::Vector3d(20.0, 20.0, 5.0), 0.01, 11);
  Eigen::Vector3d s2 = Eigen::Vector3d::Zero();
  const long n = 2000000;
  for (long i = 0; i < n; ++i) {
    const double V = 1.0 + 9.0 * (0.5 + 0.5 * std::sin(i * 1e-4));  // 1 .. 10 m/s
    s2 += gust.sample(V).cwiseAbs2();
  }
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(s2[c] / n, sigma[c] * sigma[c], 0.05 * sigma[c] * sigma[c]);
}

TEST(Dryden, SmallStepsKeepTheVariance) {
  // At dt = 1 ms and tau = 20 s the exact discretisation's tiny noise covariance is
  // taken from series, not the cancelling closed form: the variance must still hold.
  DrydenGust gust(Eigen::Vector3d::Ones(), Eigen::Vector3d::Constant(100.0), 0.001, 3);
  double s2 = 0;
  const long n = 4000000;  // 4,000 s = 200 tau
  for (long i = 0; i < n; ++i) s2 += gust.sample(5.0).squaredNorm();
  EXPECT_NEAR(s2 / n / 3.0, 1.0, 5.0 * std::sqrt(2.0 * 20.0 / 4000.0 / 3.0));
}

TEST(Sensors, IdealSensorsReturnTheTruth) {
  SensorModel s(SensorConfig{}, 1);
  SensorConfig::Vec12 x = SensorConfig::Vec12::LinSpaced(1.0, 12.0);
  EXPECT_EQ(s.measure(0, x), x);
  EXPECT_TRUE(SensorConfig{}.ideal());
}

TEST(Sensors, DelayShiftsByExactlyItsSteps) {
  SensorConfig cfg;
  cfg.set_timing(3, 1);
  SensorModel s(cfg, 1);
  for (long k = 0; k < 20; ++k) {
    const auto truth = SensorConfig::Vec12::Constant(static_cast<double>(k));
    const double seen = s.measure(k, truth)[0];
    EXPECT_EQ(seen, static_cast<double>(std::max(0L, k - 3))) << "step " << k;
  }
}

TEST(Sensors, SampleAndHoldAtTheSampleRate) {
  SensorConfig cfg;
  cfg.set_timing(1, 4);
  SensorModel s(cfg, 1);
  for (long k = 0; k < 20; ++k) {
    const double seen = s.measure(k, SensorConfig::Vec12::Constant(double(k)))[0];
    const long j = k < 1 ? 0 : ((k - 1) / 4) * 4;
    EXPECT_EQ(seen, static_cast<double>(j)) << "step " << k;
  }
}

TEST(Sensors, EachGroupHasItsOwnDelayAndRate) {
  // Motion capture late by 5 steps at every 4th step; the IMU late by 1 at every step.
  SensorConfig cfg;
  cfg.position = {5, 4};
  cfg.imu = {1, 1};
  SensorModel s(cfg, 1);
  for (long k = 0; k < 40; ++k) {
    const auto seen = s.measure(k, SensorConfig::Vec12::Constant(double(k)));
    const long pos = k < 5 + 4 ? 0 : ((k - 5) / 4) * 4;
    const long imu = std::max(0L, k - 1);
    for (int i : {0, 1, 2, 6, 7, 8}) EXPECT_EQ(seen[i], double(pos)) << "step " << k << " " << i;
    for (int i : {3, 4, 5, 9, 10, 11}) EXPECT_EQ(seen[i], double(imu)) << "step " << k << " " << i;
  }
}

TEST(Sensors, NoiseHasItsStdAndBiasItsMeanAndSeedsRepeat) {
  SensorConfig cfg;
  cfg.noise_std[0] = 0.02;
  cfg.noise_std[9] = 0.5;
  cfg.bias[9] = 0.1;
  SensorModel a(cfg, 5), b(cfg, 5), c(cfg, 6);
  const long n = 100000;
  double s0 = 0, q0 = 0, s9 = 0, q9 = 0;
  bool differs = false;
  const SensorConfig::Vec12 zero = SensorConfig::Vec12::Zero();
  for (long k = 0; k < n; ++k) {
    const auto m = a.measure(k, zero);
    EXPECT_EQ(m, b.measure(k, zero));
    differs |= (m != c.measure(k, zero));
    EXPECT_EQ(m[1], 0.0);  // a quiet component stays exact
    s0 += m[0], q0 += m[0] * m[0], s9 += m[9], q9 += (m[9] - 0.1) * (m[9] - 0.1);
  }
  EXPECT_TRUE(differs);
  EXPECT_NEAR(s0 / n, 0.0, 5 * 0.02 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(q0 / n), 0.02, 5 * 0.02 / std::sqrt(2.0 * n));
  EXPECT_NEAR(s9 / n, 0.1, 5 * 0.5 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(q9 / n), 0.5, 5 * 0.5 / std::sqrt(2.0 * n));
}

}  // namespace
}  // namespace quadbench

namespace quadbench {
namespace {

DisturbanceSpec paper(DrawMode draw) {
  DisturbanceSpec s;
  s.kind = DisturbanceSpec::Kind::kPaper;
  s.amplitude = 2.0;
  s.frequency = 5.0;
  s.draw = draw;
  return s;
}

TEST(Disturbances, PaperPerAxisStepIsTheRobustScenariosStream) {
  // The paper's robust disturbance, written out from SPEC.md: r per axis and step
  // from mt19937_64(seed) as (x >> 11) 2^-53, x then y then z.
  DisturbanceSet set({paper(DrawMode::kPerAxisStep)}, 6.24, 0.001, 11);
  std::mt19937_64 rng(11);
  for (int k = 0; k < 1000; ++k) {
    const double t = k * 0.001;
    Eigen::Vector3d r;
    for (int i = 0; i < 3; ++i) r[i] = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    const DisturbanceSample d = set.sample(t);
    ASSERT_EQ(d.accel, Eigen::Vector3d(2.0 * std::sin(5.0 * t) * r)) << "step " << k;
    ASSERT_TRUE(d.wind.isZero(0.0));
  }
}

TEST(Disturbances, SharedAndOnceDraws) {
  DisturbanceSet shared({paper(DrawMode::kSharedStep)}, 5.2, 0.001, 3);
  DisturbanceSet once({paper(DrawMode::kOnce)}, 5.2, 0.001, 3);
  std::mt19937_64 rng(3);
  Eigen::Vector3d r0;
  for (int i = 0; i < 3; ++i) r0[i] = static_cast<double>(rng() >> 11) * 0x1.0p-53;
  for (int k = 1; k < 500; ++k) {
    const double t = k * 0.001;
    const Eigen::Vector3d s = shared.sample(t).accel;
    EXPECT_EQ(s[0], s[1]);
    EXPECT_EQ(s[1], s[2]);
    EXPECT_EQ(once.sample(t).accel, Eigen::Vector3d(2.0 * std::sin(5.0 * t) * r0));
  }
}

TEST(Disturbances, ForcesActOnThePlantsMassAndImpulsesOnlyInTheirWindow) {
  DisturbanceSpec f;
  f.kind = DisturbanceSpec::Kind::kForce;
  f.force << 1.2, 0.0, -2.4;
  DisturbanceSpec imp;
  imp.kind = DisturbanceSpec::Kind::kImpulse;
  imp.force << 0.0, 6.0, 0.0;
  imp.start = 1.0;
  imp.duration = 0.5;
  DisturbanceSet set({f, imp}, 6.0, 0.001, 0);
  const Eigen::Vector3d steady = f.force / 6.0, pushed = steady + imp.force / 6.0;
  EXPECT_EQ(set.sample(0.999).accel, steady);
  EXPECT_EQ(set.sample(1.0).accel, pushed);
  EXPECT_EQ(set.sample(1.499).accel, pushed);
  EXPECT_EQ(set.sample(1.5).accel, steady);
  EXPECT_NEAR(steady[0], 0.2, 1e-15);
  EXPECT_NEAR(pushed[1], 1.0, 1e-15);
}

TEST(Disturbances, GustsComeOutAsWindAroundTheMean) {
  DisturbanceSpec g;
  g.kind = DisturbanceSpec::Kind::kGust;
  g.intensity.setConstant(1.0);
  g.length_scale.setConstant(5.0);
  g.airspeed = 5.0;
  g.mean_wind << 3.0, 0.0, 0.0;
  DisturbanceSet set({g}, 5.2, 0.01, 9);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const DisturbanceSample d = set.sample(k * 0.01);
    EXPECT_TRUE(d.accel.isZero(0.0));
    mean += d.wind / n;
  }
  EXPECT_NEAR(mean[0], 3.0, 0.05);
  EXPECT_NEAR(mean[1], 0.0, 0.05);
}

// Per-axis spread of the world-frame gust (the wind minus its mean) of a gust entry.
Eigen::Vector3d gust_spread(const DisturbanceSpec& g, const Reference* ref) {
  DisturbanceSet set({g}, 5.2, 0.01, 5, ref);
  Eigen::Vector3d s2 = Eigen::Vector3d::Zero();
  const int n = 400000;
  for (int k = 0; k < n; ++k) s2 += (set.sample(k * 0.01).wind - g.mean_wind).cwiseAbs2() / n;
  return s2.cwiseSqrt();
}

TEST(Disturbances, TheLongitudinalGustRunsAlongTheMeanWind) {
  DisturbanceSpec g;
  g.kind = DisturbanceSpec::Kind::kGust;
  g.intensity << 2.0, 0.5, 0.25;  // u, v, w
  g.length_scale.setConstant(5.0);
  g.mean_wind << 0.0, -4.0, 0.0;  // from the north: u is world -y
  const Eigen::Vector3d s = gust_spread(g, nullptr);
  EXPECT_NEAR(s[1], 2.0, 0.1);
  EXPECT_NEAR(s[0], 0.5, 0.03);
  EXPECT_NEAR(s[2], 0.25, 0.015);
}

TEST(Disturbances, StillAirGustsFollowThePathsAirspeed) {
  // No mean wind: the carrier is the path's own speed (floored); u along its heading.
  DisturbanceSpec g;
  g.kind = DisturbanceSpec::Kind::kGust;
  g.intensity << 2.0, 0.5, 0.25;
  g.length_scale.setConstant(5.0);
  const HoverReference hover(Eigen::Vector3d::Zero());
  const SpiralReference spiral;
  // At hover the floor sets tau = L / min_airspeed; the spread per axis is kept either way.
  const Eigen::Vector3d a = gust_spread(g, &hover), b = gust_spread(g, &spiral);
  EXPECT_NEAR(a[0], 2.0, 0.2);  // hover: u along world x
  EXPECT_NEAR(a[1], 0.5, 0.05);
  EXPECT_NEAR(std::hypot(b[0], b[1]), std::hypot(2.0, 0.5), 0.1);  // u turns with the path
  EXPECT_NEAR(b[2], 0.25, 0.015);
}

}  // namespace
}  // namespace quadbench
