// The batched SIMD engine against the scalar simulate(), on every instruction set this
// CPU has: the example gains of every law (well-conditioned runs) on the paper's
// scenarios and on one with every feature, with and without a rotor cap; lane refill
// under early abandon; a row's result independent of its batch.
#include <gtest/gtest.h>

#include <cmath>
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


// Rotor lag, drag, gusts on top of the paper's disturbance, noisy delayed sensors.
Scenario featured() {
  Scenario sc = featured_case();
  EXPECT_TRUE(sc.featured());
  return sc;
}

class EveryTarget : public ::testing::Test {
 protected:
  void SetUp() override { before_ = simd_target(); }
  void TearDown() override { set_simd_target(before_); }
  std::string before_;
};

void expect_agreement(const std::string& law, const Scenario& sc, const SimConfig& cfg) {
  const std::vector<double> gains = test::example_gains(law);
  const SpiralReference ref;
  const SimSummary one = simulate(*make_controller(law, gains), sc, cfg, ref);
  const std::vector<SimSummary> many = simulate_batch(law, gains.data(), 1, sc, cfg, ref, nullptr);
  ASSERT_EQ(many.size(), 1u);
  const SimSummary& b = many[0];
  EXPECT_EQ(b.status, one.status) << law << " " << simd_target();
  EXPECT_EQ(b.steps, one.steps) << law;
  EXPECT_EQ(b.reason, one.reason) << law;
  // The engines share their arithmetic (model/kmath.hpp): bit for bit.
  EXPECT_EQ(b.itse, one.itse) << law << " " << simd_target();
  EXPECT_EQ(b.t_end, one.t_end) << law;
  EXPECT_EQ(b.effort.peak_thrust, one.effort.peak_thrust) << law;
  EXPECT_EQ(b.effort.rotor_energy, one.effort.rotor_energy) << law;
}

TEST_F(EveryTarget, ExampleGainsAgreeWithTheScalarEngine) {
  ASSERT_FALSE(simd_targets().empty()) << "no SIMD kernel for this CPU";
  SimConfig cfg;
  cfg.duration = 2.0;
  for (const std::string& target : simd_targets()) {
    set_simd_target(target);
    for (const std::string& law : test::batched_laws()) {
      expect_agreement(law, make_scenario("nominal"), cfg);
      expect_agreement(law, make_scenario("robust", 1), cfg);
      expect_agreement(law, featured(), cfg);
    }
  }
}

TEST_F(EveryTarget, RotorCapAgreesWithTheScalarEngine) {
  SimConfig cfg;
  cfg.duration = 2.0;
  Scenario sc = make_scenario("nominal");
  sc.max_rotor_speed = 1500.0;  // above hover, below what the example gains ask for
  for (const std::string& target : simd_targets()) {
    set_simd_target(target);
    for (const char* law : {"bsc", "geo"}) expect_agreement(law, sc, cfg);
  }
}

TEST(Batch, RefilledLanesEndAsTheirScalarRuns) {
  // Many rows, most of them abandoned early, so that lanes are refilled at every step.
  const std::string law = "bsc";
  const ParamSpec& spec = param_spec(law);
  const std::vector<double> base = test::example_gains(law);
  std::vector<double> rows, limits;
  const int n = 37;
  for (int i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < base.size(); ++j) {
      const double f = 0.2 + 0.15 * ((i * 7 + static_cast<int>(j) * 3) % 11);
      rows.push_back(std::clamp(base[j] * f, spec.lower[j], spec.upper[j]));
    }
    limits.push_back(i % 4 == 0 ? INFINITY : 1e-3 * (1 + i % 5));
  }
  SimConfig cfg;
  cfg.duration = 3.0;
  const Scenario sc = make_scenario("robust", 2);
  const SpiralReference ref;
  const std::vector<SimSummary> got =
      simulate_batch(law, rows.data(), n, sc, cfg, ref, limits.data());
  int abandoned = 0;
  for (int i = 0; i < n; ++i) {
    SimConfig one = cfg;
    one.itse_threshold = limits[i];
    const std::vector<double> g(rows.begin() + i * base.size(), rows.begin() + (i + 1) * base.size());
    const SimSummary want = simulate(*make_controller(law, g), sc, one, ref);
    EXPECT_EQ(got[i].status, want.status) << i;
    EXPECT_EQ(got[i].steps, want.steps) << i;
    EXPECT_EQ(got[i].t_end, want.t_end) << i;
    EXPECT_EQ(got[i].itse, want.itse) << i;  // bit for bit
    abandoned += want.status == Status::kAbandoned;
  }
  EXPECT_GE(abandoned, n / 3);
}

TEST(Batch, ARowsResultDoesNotDependOnItsBatch) {
  const std::string law = "smc";
  const std::vector<double> g = test::example_gains(law);
  std::vector<double> rows;
  for (int i = 0; i < 5; ++i)
    for (double v : g) rows.push_back(v * (1.0 + 0.1 * i));
  SimConfig cfg;
  cfg.duration = 1.0;
  const Scenario sc = make_scenario("robust", 1);
  const SpiralReference ref;
  const std::vector<SimSummary> all = simulate_batch(law, rows.data(), 5, sc, cfg, ref, nullptr);
  for (int i = 0; i < 5; ++i) {
    const std::vector<SimSummary> one =
        simulate_batch(law, rows.data() + i * g.size(), 1, sc, cfg, ref, nullptr);
    EXPECT_EQ(one[0].itse, all[i].itse) << i;  // bit for bit
    EXPECT_EQ(one[0].effort.peak_thrust, all[i].effort.peak_thrust) << i;
  }
}

TEST(Batch, RefusesWhatItCannotFly) {
  const std::vector<double> g = test::example_gains("bsc");
  const SpiralReference ref;
  EXPECT_THROW(simulate_batch("nope", g.data(), 1, make_scenario("nominal"), SimConfig(), ref,
                              nullptr),
               std::invalid_argument);
  EXPECT_FALSE(batch_supported("python-law"));
  EXPECT_THROW(set_simd_target("mmx"), std::invalid_argument);
}

}  // namespace
}  // namespace quadbench
