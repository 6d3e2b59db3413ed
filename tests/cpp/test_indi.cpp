#include <gtest/gtest.h>

#include "control/indi.hpp"
#include "control/registry.hpp"
#include "sim/simulator.hpp"
#include "test_helpers.hpp"

namespace quadbench {
namespace {

TEST(Indi, Spiral) {
  const auto c = make_controller("indi", test::example_gains("indi"));
  const SimSummary s = simulate(*c, make_scenario("nominal"), SimConfig(), SpiralReference());
  std::printf("indi spiral: %s itse %.6g\n", status_name(s.status), s.itse);
  const auto g = make_controller("geo", test::example_gains("geo"));
  const SimSummary sg = simulate(*g, make_scenario("nominal"), SimConfig(), SpiralReference());
  std::printf("geo spiral: %s itse %.6g\n", status_name(sg.status), sg.itse);
}

}  // namespace
}  // namespace quadbench
