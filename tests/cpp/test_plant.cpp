// The plant and RK4 against analytic truths.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "model/mixing.hpp"
#include "model/plant.hpp"
#include "model/rk4.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

State rest_at(double x, double y, double z) {
  State s = State::Zero();
  s.head<3>() << x, y, z;
  return s;
}

// Last row of integrate_plant for n steps of a constant input.
State run_constant(const State& s0, const Inputs& U, int n, double dt, double mass = 5.2) {
  std::vector<double> u;
  for (int k = 0; k < n; ++k) u.insert(u.end(), U.data(), U.data() + 4);
  const std::vector<double> out = integrate_plant(s0, u, dt, mass, {});
  return Eigen::Map<const State>(out.data() + 12 * n);
}

TEST(Plant, FreeFallIsMinusHalfGTSquared) {
  const double dt = 1e-3, T = 2.0;
  const int n = static_cast<int>(T / dt);
  const State s = run_constant(rest_at(1.0, 2.0, 3.0), Inputs::Zero(), n, dt);
  // RK4 is exact for a constant acceleration, so only round-off remains.
  EXPECT_NEAR(s[2], 3.0 - 0.5 * 9.81 * T * T, 1e-9);
  EXPECT_NEAR(s[8], -9.81 * T, 1e-10);
  EXPECT_NEAR(s[0], 1.0, 1e-12);
  EXPECT_NEAR(s[1], 2.0, 1e-12);
}

TEST(Plant, HoverThrustHoldsStill) {
  const QuadParams p;
  const State s0 = rest_at(5.0, 0.0, 1.0);
  const State s = run_constant(s0, Inputs(p.m * p.g, 0, 0, 0), 5000, 1e-3);
  EXPECT_EIGEN_NEAR(s, s0, 1e-9);
}

TEST(Plant, HoverNeedsTheActualMass) {
  // Mass uncertainty: the nominal hover thrust on a 6.24 kg plant sinks at g (1 - 5.2/6.24).
  const QuadParams p;
  const double T = 1.0;
  const State s = run_constant(rest_at(0, 0, 0), Inputs(p.m * p.g, 0, 0, 0), 1000, 1e-3, 6.24);
  EXPECT_NEAR(s[2], -0.5 * p.g * (1.0 - 5.2 / 6.24) * T * T, 1e-9);
}

TEST(Plant, RollTorqueAloneGivesDdphiEqualsU2OverJxx) {
  const QuadParams p;
  const double U2 = 2e-3, T = 0.5;
  const State s = run_constant(rest_at(0, 0, 0), Inputs(p.m * p.g, U2, 0, 0), 500, 1e-3);
  const double ddphi = U2 / p.Jxx;
  EXPECT_NEAR(s[9], ddphi * T, 1e-10);
  EXPECT_NEAR(s[3], 0.5 * ddphi * T * T, 1e-10);
  // Pitch is excited only by the rotors' gyroscopic term Jr Wr dphi / Jyy (the roll
  // torque unbalances w2, w4 and so Wr), which is tiny here; yaw not at all.
  const double wr = rotors_for(p, Inputs(p.m * p.g, U2, 0, 0)).wr;
  const double theta_bound = p.Jr * std::abs(wr) * ddphi * T * T * T / (6 * p.Jyy);
  EXPECT_LE(std::abs(s[4]), 1.01 * theta_bound + 1e-15);
  EXPECT_LT(std::abs(s[4]), 1e-6);
  EXPECT_NEAR(s[5], 0.0, 1e-14);
}

TEST(Plant, DerivativeMatchesEquationOneTermByTerm) {
  const QuadParams p;
  State s;
  s << 1, 2, 3, 0.1, -0.2, 0.3, 0.4, 0.5, 0.6, 0.7, -0.8, 0.9;
  PlantInput in;
  in.U << 60.0, 0.01, -0.02, 0.003;
  in.wr = 120.0;
  in.dist << 0.1, -0.2, 0.3;
  const State ds = plant_derivative(p, 5.2, s, in);
  const double ph = 0.1, th = -0.2, ps = 0.3, a = 60.0 / 5.2;
  EXPECT_NEAR(ds[6],
              (std::sin(ps) * std::sin(ph) + std::cos(ps) * std::sin(th) * std::cos(ph)) * a + 0.1,
              1e-12);
  EXPECT_NEAR(ds[7],
              (std::sin(ps) * std::sin(th) * std::cos(ph) - std::cos(ps) * std::sin(ph)) * a - 0.2,
              1e-12);
  EXPECT_NEAR(ds[8], -9.81 + std::cos(th) * std::cos(ph) * a + 0.3, 1e-12);
  EXPECT_NEAR(ds[9], ((p.Jyy - p.Jzz) * -0.8 * 0.9 - p.Jr * 120.0 * -0.8 + 0.01) / p.Jxx, 1e-9);
  EXPECT_NEAR(ds[10], ((p.Jzz - p.Jxx) * 0.7 * 0.9 + p.Jr * 120.0 * 0.7 - 0.02) / p.Jyy, 1e-9);
  EXPECT_NEAR(ds[11], ((p.Jxx - p.Jyy) * 0.7 * -0.8 + 0.003) / p.Jzz, 1e-9);
  EXPECT_EIGEN_NEAR(ds.head<6>(), s.tail<6>(), 0.0);
}

TEST(Rk4, ErrorShrinksSixteenfoldWhenStepHalves) {
  // A coupled, non-polynomial motion: tilted thrust with torques on all three axes.
  const QuadParams p;
  State s0 = rest_at(0, 0, 0);
  s0.segment<3>(3) << 0.2, -0.1, 0.3;
  s0.tail<3>() << 1.0, -2.0, 0.5;
  const Inputs U(1.1 * p.m * p.g, 1e-3, -2e-3, 1e-3);
  const double T = 1.0;
  auto final_state = [&](double dt) {
    return run_constant(s0, U, static_cast<int>(std::lround(T / dt)), dt);
  };
  const State truth = final_state(1.0 / 1024);
  const double e1 = (final_state(0.05) - truth).norm();
  const double e2 = (final_state(0.025) - truth).norm();
  const double e3 = (final_state(0.0125) - truth).norm();
  EXPECT_GT(e1 / e2, 13.0);
  EXPECT_LT(e1 / e2, 19.0);
  EXPECT_GT(e2 / e3, 13.0);
  EXPECT_LT(e2 / e3, 19.0);
}

TEST(Rk4, IntegratesExponentialToFourthOrder) {
  // y' = -y, one step: RK4 reproduces the Taylor series of e^-h through h^4.
  using V = Eigen::Matrix<double, 1, 1>;
  const double h = 0.1;
  const V y = rk4_step([](const V& v) { return V(-v[0]); }, V(1.0), h);
  EXPECT_NEAR(y[0], 1 - h + h * h / 2 - h * h * h / 6 + h * h * h * h / 24, 1e-15);
}

TEST(Mixing, RoundTripsThroughRotorSpeeds) {
  const QuadParams p;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> speed(200.0, 900.0);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector4d w2 =
        Eigen::Vector4d(speed(rng), speed(rng), speed(rng), speed(rng)).cwiseAbs2();
    const Inputs U = inputs_from_speeds_squared(p, w2);
    EXPECT_EIGEN_NEAR(rotor_speeds_squared(p, U), w2, 1e-6 * w2.maxCoeff());
    const Rotors r = rotors_for(p, U);
    EXPECT_EIGEN_NEAR(r.w, w2.cwiseSqrt(), 1e-6);
    EXPECT_NEAR(r.wr, -r.w[0] + r.w[1] - r.w[2] + r.w[3], 1e-12);
  }
}

TEST(Mixing, HoverSpreadsThrustEvenlyAndClipsNegativeSquares) {
  const QuadParams p;
  const Rotors hover = rotors_for(p, Inputs(p.m * p.g, 0, 0, 0));
  const double w = std::sqrt(p.m * p.g / (4 * p.kt));
  EXPECT_EIGEN_NEAR(hover.w, Eigen::Vector4d::Constant(w), 1e-9);
  EXPECT_NEAR(hover.wr, 0.0, 1e-9);
  // A pure roll torque with no thrust asks w2^2 < 0: it is clipped to 0.
  const Rotors roll = rotors_for(p, Inputs(0, 1e-2, 0, 0));
  EXPECT_EQ(roll.w[1], 0.0);
  EXPECT_GT(roll.w[3], 0.0);
  // A rotor-speed limit clips every rotor.
  const Rotors capped = rotors_for(p, Inputs(p.m * p.g, 0, 0, 0), 100.0);
  EXPECT_EIGEN_NEAR(capped.w, Eigen::Vector4d::Constant(100.0), 0.0);
}

TEST(Mixing, LimitedAllocationKeepsFeasibleInputs) {
  const QuadParams p;
  const Inputs U(60.0, 0.05, -0.03, 0.002);
  const Eigen::Vector4d w2 = rotor_speeds_squared(p, U);
  ASSERT_GT(w2.minCoeff(), 0.0);
  const double cap = std::sqrt(w2.maxCoeff()) * 1.01;
  const Eigen::Vector4d got = allocate_speeds_squared(p, U, cap);
  EXPECT_EIGEN_NEAR(got, w2, 1e-9 * w2.maxCoeff());
}

TEST(Mixing, LimitedAllocationGivesUpThrustBeforeTorque) {
  const QuadParams p;
  const double cap = 1000.0;
  // Too much thrust: the rotors cannot all spin faster than 1000 rad/s.
  const Inputs high(4.5 * p.kt * cap * cap, 0.2, -0.1, 0.01);
  const Eigen::Vector4d a = allocate_speeds_squared(p, high, cap);
  EXPECT_LE(a.maxCoeff(), cap * cap);
  EXPECT_GE(a.minCoeff(), 0.0);
  const Inputs ua = inputs_from_speeds_squared(p, a);
  EXPECT_EIGEN_NEAR(ua.tail<3>(), high.tail<3>(), 1e-12);
  EXPECT_LT(ua[0], high[0]);
  // Too little thrust for the torque: collective thrust rises so no rotor turns backwards.
  const Inputs low(0.1, 0.3, 0.0, 0.0);
  const Eigen::Vector4d b = allocate_speeds_squared(p, low, cap);
  EXPECT_GE(b.minCoeff(), 0.0);
  const Inputs ub = inputs_from_speeds_squared(p, b);
  EXPECT_EIGEN_NEAR(ub.tail<3>(), low.tail<3>(), 1e-12);
  EXPECT_GT(ub[0], low[0]);
}

TEST(Mixing, LimitedAllocationScalesTorqueBeyondReach) {
  const QuadParams p;
  const double cap = 500.0;
  const Inputs U(50.0, 10.0, -4.0, 0.5);  // far more torque than 500 rad/s can give
  const Eigen::Vector4d w2 = allocate_speeds_squared(p, U, cap);
  EXPECT_LE(w2.maxCoeff(), cap * cap * (1 + 1e-15));
  EXPECT_GE(w2.minCoeff(), 0.0);
  EXPECT_NEAR(w2.maxCoeff() - w2.minCoeff(), cap * cap, 1e-9 * cap * cap);
  // The torque keeps its direction: one common factor k < 1 on U2..U4.
  const Inputs u = inputs_from_speeds_squared(p, w2);
  const double k = u[1] / U[1];
  EXPECT_GT(k, 0.0);
  EXPECT_LT(k, 1.0);
  EXPECT_NEAR(u[2], k * U[2], 1e-12);
  EXPECT_NEAR(u[3], k * U[3], 1e-12);
}

TEST(Disturbance, StreamIsTheStandardMt19937_64) {
  // The C++ standard fixes the 10000th output of a default-seeded mt19937_64;
  // the disturbance's uniform draw is that output's top 53 bits.
  Scenario sc = make_scenario("robust", 5489u);
  Disturbance d(sc);
  double u = 0.0;
  for (int i = 0; i < 10000; ++i) u = d.uniform();
  EXPECT_EQ(u, static_cast<double>(9981545732273789042ull >> 11) * 0x1.0p-53);
}

TEST(Disturbance, RobustIsTwoSinFiveTTimesUniform) {
  Scenario sc = make_scenario("robust", 3);
  Disturbance d(sc);
  double sum = 0.0;
  long count = 0;
  for (int k = 0; k < 20000; ++k) {
    const double t = 1e-3 * k;
    const Eigen::Vector3d v = d.sample(t);
    const double a = 2.0 * std::sin(5.0 * t);
    if (std::abs(a) < 0.5) continue;
    for (int i = 0; i < 3; ++i) {
      const double r = v[i] / a;  // the uniform draw behind this sample
      EXPECT_GE(r, 0.0);
      EXPECT_LT(r, 1.0);
      sum += r;
      ++count;
    }
  }
  // The mean of ~40,000 U[0,1) draws is 0.5 within a few 1/sqrt(12 n).
  EXPECT_NEAR(sum / count, 0.5, 5.0 / std::sqrt(12.0 * count));
  EXPECT_NEAR(make_scenario("robust").plant_mass, 6.24, 1e-12);
  EXPECT_EQ(make_scenario("nominal").dist_amplitude, 0.0);
  EXPECT_THROW(make_scenario("windy"), std::invalid_argument);
}

}  // namespace
}  // namespace quadbench
