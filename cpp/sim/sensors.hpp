// What the controller sees: the plant state sampled at the sensors' rate, late by
// the measurement delay, with a constant bias and white noise per sample.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sim/random.hpp"

namespace quadbench {

struct SensorConfig {
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  // Per state component (x, y, z, phi, theta, psi, then their rates), SI units.
  Vec12 noise_std = Vec12::Zero();
  Vec12 bias = Vec12::Zero();
  long delay_steps = 0;   // the measurement of step k reaches the controller at k + delay
  long sample_steps = 1;  // a new sample every this many control steps, held in between
  bool ideal() const {
    return delay_steps == 0 && sample_steps == 1 && noise_std.isZero(0.0) && bias.isZero(0.0);
  }
};

// Step k's view: the latest sample j <= k - delay with j a multiple of sample_steps
// (sample 0 before the first delayed sample arrives), as true state(j) + bias +
// noise_std * n_j, n_j ~ N(0, 1) drawn once per sample, component by component.
class SensorModel {
 public:
  using Vec12 = SensorConfig::Vec12;
  SensorModel(const SensorConfig& cfg, std::uint64_t seed);

  // The true state at control step k (k = 0, 1, ... in order) -> what the controller sees.
  const Vec12& measure(long k, const Vec12& truth);

 private:
  Vec12 sample(const Vec12& truth);

  SensorConfig cfg_;
  Stream noise_;
  std::vector<Vec12> ring_;  // the last delay + 1 true states
  Vec12 held_ = Vec12::Zero();
};

}  // namespace quadbench
