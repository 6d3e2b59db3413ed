// What the batched engine's tests share: the laws it flies, the bit-for-bit comparison of a
// batched run with its scalar one, and random gains rows.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "batch/batch.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench::test {

// The registry's laws that have a batched kernel (batch/lanes/list.hpp): a law gets these
// tests as soon as its lane is listed.
inline std::vector<std::string> batched_laws() {
  std::vector<std::string> out;
  for (const std::string& name : controller_names())
    if (batch_supported(name)) out.push_back(name);
  return out;
}

inline bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every field of a batched run b against its scalar run s, bit for bit.
inline void expect_same_run(const SimSummary& b, const SimSummary& s, const std::string& at) {
  EXPECT_EQ(b.status, s.status) << at;
  EXPECT_EQ(b.reason, s.reason) << at;
  EXPECT_EQ(b.steps, s.steps) << at;
  EXPECT_TRUE(same(b.t_end, s.t_end)) << at << ": " << b.t_end << " vs " << s.t_end;
  EXPECT_TRUE(same(b.itse, s.itse)) << at << ": " << b.itse << " vs " << s.itse;
  EXPECT_TRUE(same(b.cost, s.cost)) << at;
  EXPECT_TRUE(same(b.effort.peak_thrust, s.effort.peak_thrust)) << at;
  EXPECT_TRUE(same(b.effort.peak_rotor_speed, s.effort.peak_rotor_speed)) << at;
  EXPECT_TRUE(same(b.effort.thrust_dev_sq, s.effort.thrust_dev_sq)) << at;
  EXPECT_TRUE(same(b.effort.rotor_energy, s.effort.rotor_energy)) << at;
}

// n random rows of law's gains: near_of_3 rows of every 3 around its example gains (x 0.7 to
// 1.3: most fly), the others anywhere in its bounds (most diverge); a quarter with a finite
// ITSE threshold.
inline void draw_rows(const std::string& law, int n, std::mt19937_64& rng, int near_of_3,
                      std::vector<double>& rows, std::vector<double>& limits) {
  const ParamSpec& spec = param_spec(law);
  const std::vector<double> base = example_gains(law);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < base.size(); ++j) {
      const double lo = spec.lower[j], hi = spec.upper[j];
      const double v =
          i % 3 < near_of_3 ? base[j] * (0.7 + 0.6 * u(rng)) : lo + (hi - lo) * u(rng);
      rows.push_back(std::clamp(v, lo, hi));
    }
    limits.push_back(i % 4 == 1 ? 1e-4 + 1e-2 * u(rng) : INFINITY);
  }
}

// Restores the SIMD target a test changes.
class EveryTargetTest : public ::testing::Test {
 protected:
  void SetUp() override { before_ = simd_target(); }
  void TearDown() override { set_simd_target(before_); }
  std::string before_;
};

}  // namespace quadbench::test
