// The outer loop (Eqs. 10-12): commanded attitude and thrust give back ux, uy, uz.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "control/outer_loop.hpp"
#include "model/plant.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

TEST(OuterLoop, CommandThroughThePlantGivesBackTheVirtualAccelerations) {
  const QuadParams p;
  const OuterLoopConfig cfg;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> acc(-4.0, 4.0), yaw(-3.1, 3.1);
  for (int i = 0; i < 200; ++i) {
    const double ux = acc(rng), uy = acc(rng), uz = acc(rng), psi = yaw(rng);
    const AttitudeCommand cmd = attitude_command(ux, uy, uz, psi, p, cfg);
    ASSERT_LT(std::abs(cmd.phi), cfg.tilt_limit);  // no saturation in this range
    ASSERT_LT(std::abs(cmd.theta), cfg.tilt_limit);
    State s = State::Zero();
    s[3] = cmd.phi;
    s[4] = cmd.theta;
    s[5] = psi;
    PlantInput in;
    in.U[0] = total_thrust(cmd.lift, cmd.phi, cmd.theta, p.m);
    const State ds = plant_derivative(p, p.m, s, in);
    EXPECT_EIGEN_NEAR(ds.segment<3>(6), Eigen::Vector3d(ux, uy, uz), 1e-10);
  }
}

TEST(OuterLoop, AgreesWithEquationsEightAndNineWhereDefined) {
  const QuadParams p;
  const OuterLoopConfig cfg;
  const double ux = 1.3, uy = -0.7, uz = 0.4, psi = 0.6;
  const AttitudeCommand cmd = attitude_command(ux, uy, uz, psi, p, cfg);
  const double A = ux / (uz + p.g), B = uy / (uz + p.g);
  const double th = std::atan(A * std::cos(psi) + B * std::sin(psi));  // Eq. 10
  const double phi8 = std::atan((A - std::tan(th) * std::cos(psi)) * std::cos(th) / std::sin(psi));
  const double phi9 = std::atan((std::tan(th) * std::sin(psi) - B) * std::cos(th) / std::cos(psi));
  EXPECT_NEAR(cmd.theta, th, 1e-14);
  EXPECT_NEAR(cmd.phi, phi8, 1e-12);
  EXPECT_NEAR(cmd.phi, phi9, 1e-12);
}

TEST(OuterLoop, YawZeroIsNotSingular) {
  // psi_d = 0 makes Eq. 8 divide by zero; the engine's form does not.
  const QuadParams p;
  const AttitudeCommand cmd = attitude_command(0.5, 0.8, 0.0, 0.0, p, OuterLoopConfig());
  EXPECT_NEAR(cmd.phi, std::atan(-0.8 / p.g * std::cos(cmd.theta)), 1e-14);
  EXPECT_NEAR(cmd.theta, std::atan(0.5 / p.g), 1e-14);
}

TEST(OuterLoop, TiltIsSaturatedAndLiftFloored) {
  const QuadParams p;
  OuterLoopConfig cfg;
  const AttitudeCommand big = attitude_command(100.0, -1000.0, 0.0, 0.0, p, cfg);
  EXPECT_DOUBLE_EQ(big.theta, cfg.tilt_limit);
  EXPECT_DOUBLE_EQ(big.phi, cfg.tilt_limit);
  const AttitudeCommand down = attitude_command(0.0, 0.0, -3.0 * p.g, 0.0, p, cfg);
  EXPECT_DOUBLE_EQ(down.lift, cfg.thrust_floor);
  EXPECT_GT(total_thrust(down.lift, 0.0, 0.0, p.m), 0.0);
}

}  // namespace
}  // namespace quadbench
