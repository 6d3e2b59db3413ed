// Motor lag and drag against their closed-form solutions.
#include <gtest/gtest.h>

#include <cmath>

#include "model/plant_ext.hpp"

namespace quadbench {
namespace {

TEST(PlantExt, RotorSpeedStepFollowsOneMinusExp) {
  const QuadParams p;
  PlantExtras x;
  x.motor_tau = 0.05;
  ExtState s = ExtState::Zero();
  s.tail<4>().setConstant(500.0);
  ExtInput in;
  in.w_cmd.setConstant(700.0);
  const double dt = 0.001;
  for (int k = 1; k <= 300; ++k) {
    s = rk4_ext_step(p, 5.2, x, s, in, dt);
    const double t = k * dt;
    const double truth = 700.0 - 200.0 * std::exp(-t / x.motor_tau);
    // RK4's local error for this linear ODE is (dt/tau)^5 / 120 of the gap: ~3e-9 rad/s.
    for (int i = 0; i < 4; ++i) ASSERT_NEAR(s[12 + i], truth, 1e-7) << "t " << t;
  }
}

TEST(PlantExt, InstantRotorsReproduceThePapersPlant) {
  const QuadParams p;
  ExtState s = ExtState::Zero();
  s.head<12>() << 1, 2, 3, 0.1, -0.2, 0.3, 0.5, -0.4, 0.2, 0.3, 0.1, -0.2;
  ExtInput in;
  in.w_cmd << 600, 650, 640, 610;
  in.dist << 0.1, -0.2, 0.3;
  PlantInput pin;
  pin.U = inputs_from_speeds_squared(p, in.w_cmd.cwiseAbs2());
  pin.wr = -in.w_cmd[0] + in.w_cmd[1] - in.w_cmd[2] + in.w_cmd[3];
  pin.dist = in.dist;
  in.U = pin.U;
  in.wr = pin.wr;
  const State s12 = s.head<12>();
  const State want = rk4_step([&](const State& v) { return plant_derivative(p, 6.0, v, pin); },
                              s12, 0.001);
  const ExtState got = rk4_ext_step(p, 6.0, PlantExtras{}, s, in, 0.001);
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(got[i], want[i], 1e-15 * (1 + std::abs(want[i])));
}

TEST(PlantExt, DragGivesTheTerminalVelocityOfAConstantForce) {
  // Level hover thrust (U1 = m g) and a constant 3 N push along x
  // against 1.5 N/(m/s) of drag: v(t) = (F/c)(1 - exp(-c t / m)), terminal 2 m/s.
  const QuadParams p;
  const double mass = 5.2, F = 3.0, c = 1.5;
  PlantExtras x;
  x.drag.setConstant(c);
  ExtInput in;
  in.U << mass * p.g, 0.0, 0.0, 0.0;  // level hover thrust
  in.dist << F / mass, 0.0, 0.0;
  ExtState s = ExtState::Zero();
  const double dt = 0.001;
  for (int k = 1; k <= 20000; ++k) {
    s = rk4_ext_step(p, mass, x, s, in, dt);
    if (k % 1000 == 0) {
      const double t = k * dt;
      EXPECT_NEAR(s[6], F / c * (1.0 - std::exp(-c * t / mass)), 1e-9) << "t " << t;
      EXPECT_NEAR(s[8], 0.0, 1e-9);  // hover thrust holds the height
    }
  }
  EXPECT_NEAR(s[6], F / c, 0.01);
}

TEST(PlantExt, WindMovesTheVehicleWithTheAir) {
  // In a steady 4 m/s wind a hovering vehicle drifts up to the wind's speed.
  const QuadParams p;
  PlantExtras x;
  x.drag.setConstant(2.0);
  ExtInput in;
  in.U << 5.2 * p.g, 0.0, 0.0, 0.0;
  in.wind << 0.0, 4.0, 0.0;
  ExtState s = ExtState::Zero();
  for (int k = 0; k < 60000; ++k) s = rk4_ext_step(p, 5.2, x, s, in, 0.001);
  EXPECT_NEAR(s[7], 4.0, 1e-4);
}

}  // namespace
}  // namespace quadbench
