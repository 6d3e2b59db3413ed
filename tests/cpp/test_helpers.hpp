// Shared test helpers: Eigen comparisons that print both sides, and the
// shipped example gains read from the package's JSON files.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "control/registry.hpp"

#define EXPECT_EIGEN_NEAR(a, b, tol)                                                           \
  do {                                                                                         \
    const auto& qb_a = (a);                                                                    \
    const auto& qb_b = (b);                                                                    \
    const double qb_d = (qb_a - qb_b).cwiseAbs().maxCoeff();                                   \
    EXPECT_LE(qb_d, (tol)) << "left:  " << qb_a.transpose() << "\nright: " << qb_b.transpose() \
                           << "\nmax |difference| " << qb_d;                                   \
  } while (0)

namespace quadbench::test {

// The example gains of pyquad/data/example_gains/<name>.json, in param_spec order.
inline std::vector<double> example_gains(const std::string& name) {
  const std::string path =
      std::string(QUADBENCH_SOURCE_DIR) + "/pyquad/data/example_gains/" + name + ".json";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::stringstream buf;
  buf << in.rdbuf();
  const std::string text = buf.str();
  const ParamSpec& spec = param_spec(name);
  std::vector<double> gains;
  for (const auto& n : spec.names) {
    const std::regex entry("\"" + std::regex_replace(n, std::regex("\\."), "\\.") +
                           "\"\\s*:\\s*([-+0-9.eE]+)");
    std::smatch m;
    if (!std::regex_search(text, m, entry)) {
      ADD_FAILURE() << path << " has no value for " << n;
      gains.push_back(0.0);
      continue;
    }
    gains.push_back(std::stod(m[1]));
  }
  return gains;
}

}  // namespace quadbench::test
