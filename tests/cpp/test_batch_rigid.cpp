// The batched engine on the rigid-body plant against the scalar simulate(), on every
// instruction set this CPU has: random gains rows of every law (many of them diverging,
// some abandoned by a threshold) on rigid-body scenarios with and without rotor lag, a
// rotor cap, drag, gusts and sensors with per-group rates, delays, bias and noise. Every
// field of every run bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "batch/batch.hpp"
#include "batch_compare.hpp"
#include "control/registry.hpp"
#include "featured_case.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

using test::expect_same_run;
using test::same;

// The shipped `realistic` airframe: a 5 kg class frame's inertia, which the laws know.
QuadParams airframe() {
  QuadParams p;
  p.Jxx = 0.0682;
  p.Jyy = 0.0682;
  p.Jzz = 0.129;
  p.Jr = 4.2e-4;
  return p;
}

struct Case {
  std::string name;
  Scenario sc;
  SimConfig cfg;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  SimConfig cfg;
  cfg.duration = 1.5;
  {  // the paper's vehicle as a rigid body, nothing else
    Scenario sc = make_scenario("nominal");
    sc.extras.rigid_body = true;
    out.push_back({"plain", sc, cfg});
  }
  {  // `realistic`: airframe inertia, lag, cap, motion capture and IMU at their own timings
    Scenario sc = make_scenario("nominal");
    sc.extras.rigid_body = true;
    sc.plant = airframe();
    sc.custom_model = true;
    sc.max_rotor_speed = 1277.0;
    sc.extras.motor_tau = 0.05;
    sc.sensors.position = {5, 4};
    sc.sensors.imu = {1, 1};
    for (int i = 0; i < 12; ++i) {
      const bool imu = SensorConfig::is_imu(i);
      const bool rate = i >= 6;
      sc.sensors.noise_std[i] = imu ? (rate ? 0.0055 : 0.002) : (rate ? 0.02 : 0.0005);
    }
    sc.seed = 7;
    SimConfig c = cfg;
    c.params = airframe();
    out.push_back({"realistic", sc, c});
  }
  {  // featured_case on the rigid body: fast lag, drag, gusts, paper disturbance, sensors
    Scenario sc = featured_case();
    sc.extras.rigid_body = true;
    sc.sensors.bias[3] = 0.01;
    sc.sensors.bias[7] = -0.02;
    out.push_back({"gusty-lag", sc, cfg});
  }
  {  // a cap without lag, drag without sensors, the robust disturbance and mass
    Scenario sc = make_scenario("robust", 4);
    sc.extras.rigid_body = true;
    sc.max_rotor_speed = 1500.0;
    sc.extras.drag = Eigen::Vector3d(0.3, 0.1, 0.5);
    out.push_back({"capped-drag", sc, cfg});
  }
  {  // lag without a cap, delayed sensors without noise
    Scenario sc = make_scenario("nominal");
    sc.extras.rigid_body = true;
    sc.extras.motor_tau = 0.02;
    sc.sensors.position = {3, 2};
    sc.sensors.imu = {2, 3};
    out.push_back({"lag-delay", sc, cfg});
  }
  return out;
}

using RigidEveryTarget = test::EveryTargetTest;

TEST_F(RigidEveryTarget, RandomRowsAgreeWithTheScalarEngineBitForBit) {
  ASSERT_FALSE(simd_targets().empty()) << "no SIMD kernel for this CPU";
  const SpiralReference ref;
  int ok = 0, diverged = 0, abandoned = 0, runs = 0;
  std::uint64_t seed = 11;
  for (const Case& c : cases()) {
    for (const std::string& law : test::batched_laws()) {
      std::vector<double> rows, limits;
      const int n = 18;
      std::mt19937_64 rng(seed++);
      test::draw_rows(law, n, rng, 1, rows, limits);
      const std::size_t np = param_spec(law).size();
      std::vector<SimSummary> want(n);
      for (int i = 0; i < n; ++i) {
        SimConfig one = c.cfg;
        one.itse_threshold = limits[i];
        const std::vector<double> g(rows.begin() + i * np, rows.begin() + (i + 1) * np);
        want[i] = simulate(*make_controller(law, g), c.sc, one, ref);
        ok += want[i].status == Status::kOk;
        diverged += want[i].status == Status::kDiverged;
        abandoned += want[i].status == Status::kAbandoned;
      }
      for (const std::string& target : simd_targets()) {
        set_simd_target(target);
        const std::vector<SimSummary> got =
            simulate_batch(law, rows.data(), n, c.sc, c.cfg, ref, limits.data());
        ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
          ++runs;
          expect_same_run(got[i], want[i], c.name + " " + law + " row " + std::to_string(i) +
                                               " " + target);
        }
      }
    }
  }
  // The rows cover every way a run ends.
  EXPECT_GT(ok, 20);
  EXPECT_GT(diverged, 20);
  EXPECT_GT(abandoned, 20);
  EXPECT_GT(runs, 0);
}

TEST_F(RigidEveryTarget, ExampleGainsFlyTheRigidBodyAsTheScalarEngine) {
  // The example gains over a longer run on the `realistic`-like case, one row per law.
  const SpiralReference ref;
  Case c = cases()[1];
  c.cfg.duration = 4.0;
  for (const std::string& target : simd_targets()) {
    set_simd_target(target);
    for (const std::string& law : test::batched_laws()) {
      const std::vector<double> g = test::example_gains(law);
      const SimSummary s = simulate(*make_controller(law, g), c.sc, c.cfg, ref);
      const SimSummary b = simulate_batch(law, g.data(), 1, c.sc, c.cfg, ref, nullptr)[0];
      EXPECT_EQ(b.status, s.status) << law << " " << target;
      EXPECT_EQ(b.steps, s.steps) << law << " " << target;
      EXPECT_TRUE(same(b.itse, s.itse)) << law << " " << target << ": " << b.itse << " vs "
                                        << s.itse;
      EXPECT_TRUE(same(b.effort.rotor_energy, s.effort.rotor_energy)) << law << " " << target;
    }
  }
}

}  // namespace
}  // namespace quadbench
