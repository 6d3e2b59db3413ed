// The scenario with every feature that the batched engine's tests and
// benchmarks/dump_batch.cpp fly: rotor lag, drag, gusts on top of the paper's
// disturbance, noisy delayed sample-and-hold sensors.
#pragma once

#include <Eigen/Core>

#include "sim/scenario.hpp"

namespace quadbench {

inline Scenario featured_case() {
  Scenario sc = make_scenario("robust", 3);
  sc.extras.motor_tau = 0.01;
  sc.extras.drag = Eigen::Vector3d(0.2, 0.2, 0.4);
  DisturbanceSpec gust;
  gust.kind = DisturbanceSpec::Kind::kGust;
  gust.intensity.setConstant(1.0);
  gust.length_scale.setConstant(50.0);
  gust.airspeed = 5.0;
  gust.mean_wind = Eigen::Vector3d(1.0, 0.0, 0.0);
  DisturbanceSpec paper;
  paper.amplitude = 2.0;
  paper.frequency = 5.0;
  sc.disturbances = {paper, gust};
  sc.sensors.noise_std.setConstant(1e-4);
  sc.sensors.position = {2, 3};
  sc.sensors.imu = {1, 2};  // the groups' own timings
  return sc;
}

}  // namespace quadbench
