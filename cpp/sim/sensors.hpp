// What the controller sees: the plant state sampled at the sensors' rates, late by
// their measurement delays, with a constant bias and white noise per sample. Two groups,
// each with its own timing: the position group (x, y, z and their rates, as motion
// capture or GNSS gives them) and the IMU group (the attitude and its rates, as the flight
// controller's IMU and estimator give them).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sim/random.hpp"

namespace quadbench {

struct SensorTiming {
  long delay_steps = 0;   // the measurement of step k reaches the controller at k + delay
  long sample_steps = 1;  // a new sample every this many control steps, held in between
};

struct SensorConfig {
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  // Per state component (x, y, z, phi, theta, psi, then their rates), SI units.
  Vec12 noise_std = Vec12::Zero();
  Vec12 bias = Vec12::Zero();
  SensorTiming position, imu;

  // Component i's group: the IMU's for the attitude (3, 4, 5) and its rates (9, 10, 11).
  static bool is_imu(int i) { return (i % 6) >= 3; }
  const SensorTiming& timing(int i) const { return is_imu(i) ? imu : position; }
  // Both groups alike (the single [sensors] table of a scenario file).
  void set_timing(long delay_steps, long sample_steps) {
    position = imu = SensorTiming{delay_steps, sample_steps};
  }
  long max_delay() const {
    return position.delay_steps > imu.delay_steps ? position.delay_steps : imu.delay_steps;
  }
  // Whether component i takes a new sample at step k: at k = 0, and when the sample of a
  // step j = k - delay with j a positive multiple of sample_steps arrives.
  bool event(int i, long k) const {
    const SensorTiming& g = timing(i);
    const long j = k - g.delay_steps;
    return k == 0 || (j > 0 && j % g.sample_steps == 0);
  }
  bool ideal() const {
    return max_delay() == 0 && position.sample_steps == 1 && imu.sample_steps == 1 &&
           noise_std.isZero(0.0) && bias.isZero(0.0);
  }
};

// Step k's view, component by component: the latest sample j <= k - delay of its group
// with j a multiple of the group's sample_steps (sample 0 before the first delayed sample
// arrives), as true state(j) + bias + noise_std * n_j, n_j ~ N(0, 1) drawn once per sample
// (the draws of one step in component order).
class SensorModel {
 public:
  using Vec12 = SensorConfig::Vec12;
  SensorModel(const SensorConfig& cfg, std::uint64_t seed);

  // The true state at control step k (k = 0, 1, ... in order) -> what the controller sees.
  const Vec12& measure(long k, const Vec12& truth);

 private:
  SensorConfig cfg_;
  Stream noise_;
  std::vector<Vec12> ring_;  // the last max_delay + 1 true states
  Vec12 held_ = Vec12::Zero();
};

}  // namespace quadbench
